"""The trapezoidal rule (Newmark γ = ½, β = ¼) for the linear substructures.

M ẍ + C ẋ + K x = f(t) is advanced over Δt by

    x_{n+1} = S⁻¹ [f_{n+1} + M (4/Δt² x_n + 4/Δt v_n + a_n) + C (2/Δt x_n + v_n)],
    S = K + 2/Δt C + 4/Δt² M,
    v_{n+1} = 2/Δt (x_{n+1} − x_n) − v_n,   a_{n+1} = 4/Δt² (x_{n+1} − x_n) − 4/Δt v_n − a_n.

Second order, unconditionally stable for linear systems with M > 0, C + Cᵀ ≥ 0, K ≥ 0
(and for the gyroscopic, skew part of C), no numerical damping; the period error is
(ωΔt)²/12 (0.03 % at 360 Hz and Δt = 25 µs, 0.46 % at 1.5 kHz). x_{n+1} is affine in the
force of the new step, x_{n+1} = x*_{n+1} + S⁻¹ f_{n+1}: that is what lets the contact force of
the step be solved together with the structures (docs/interaction.md).

The propagators are precomputed as dense matrices (a few hundred DOFs): one step is a couple
of matrix–vector products. :func:`block_propagator` gives the same step in a basis where M, C
and K are block diagonal (the compiled loop's form, docs/interaction.md): the dense products
become many small ones.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse
import scipy.sparse.csgraph
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

#: Couplings below this, relative to the geometric mean of the two coordinates' diagonal terms
#: of S = K + 2/Δt C + 4/Δt² M, count as zero when the blocks are found: round-off of the
#: basis change (the track's: 5e-15; its genuine couplings are 1e-6 and above).
BLOCK_TOL = 1e-12


class Newmark:
    """Trapezoidal propagator of M ẍ + C ẋ + K x = f for a fixed step Δt (s)."""

    def __init__(self, M: FloatArray, C: FloatArray, K: FloatArray, dt_s: float) -> None:
        n = M.shape[0]
        self.n = n
        self.dt_s = float(dt_s)
        dt = self.dt_s
        S = K + (2.0 / dt) * C + (4.0 / dt**2) * M
        self.S_inv: FloatArray = np.asarray(np.linalg.inv(S), dtype=np.float64)
        Ax = (4.0 / dt**2) * M + (2.0 / dt) * C
        Av = (4.0 / dt) * M + C
        # x* = P @ [x; v; a] + S⁻¹ f  (one product per step)
        self.P: FloatArray = np.ascontiguousarray(self.S_inv @ np.hstack([Ax, Av, M]))
        self._buf = np.empty(3 * n)

    def predict(self, x: FloatArray, v: FloatArray, a: FloatArray) -> FloatArray:
        """x*_{n+1}: the new displacements without the new step's force."""
        b = self._buf
        n = self.n
        b[:n] = x
        b[n : 2 * n] = v
        b[2 * n :] = a
        return self.P @ b

    def response(self, f: FloatArray) -> FloatArray:
        """S⁻¹ f: the new displacements per unit of a force vector (or its columns) f."""
        return self.S_inv @ f

    def finish(
        self, x_new: FloatArray, x: FloatArray, v: FloatArray, a: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """(v_{n+1}, a_{n+1}) from the new displacements."""
        dt = self.dt_s
        dx = x_new - x
        v_new = (2.0 / dt) * dx - v
        a_new = (4.0 / dt**2) * dx - (4.0 / dt) * v - a
        return v_new, a_new

    def velocity(self, x_new: FloatArray, x: FloatArray, v: FloatArray) -> FloatArray:
        """v_{n+1} alone (the part of :meth:`finish` needed before the step is corrected)."""
        return (2.0 / self.dt_s) * (x_new - x) - v


@dataclass(frozen=True, eq=False)
class BlockPropagator:
    """The trapezoidal step of M, C, K in a basis where they are block diagonal.

    Coordinates are numbered in the internal order: internal coordinate i is coordinate
    ``order[i]`` of the basis, and the blocks are consecutive runs of ``sizes``. Per block b:
    ``P[b]`` = S_b⁻¹ [4/Δt² M_b + 2/Δt C_b, 4/Δt M_b + C_b, M_b] and ``S_inv[b]`` = S_b⁻¹, the
    dense :class:`Newmark`'s arrays restricted to the block. ``dropped`` is the largest
    coupling between blocks left out (relative, as :data:`BLOCK_TOL`).
    """

    dt_s: float
    order: IntArray
    sizes: IntArray
    P: tuple[FloatArray, ...]
    S_inv: tuple[FloatArray, ...]
    dropped: float

    @property
    def n(self) -> int:
        return int(self.order.size)

    def _blocks(self) -> list[slice]:
        ends = np.cumsum(self.sizes)
        return [slice(int(e - s), int(e)) for s, e in zip(self.sizes, ends, strict=True)]

    def predict(self, x: FloatArray, v: FloatArray, a: FloatArray) -> FloatArray:
        """x*_{n+1} (internal order), :meth:`Newmark.predict` block by block."""
        out = np.empty(self.n)
        for sl, P in zip(self._blocks(), self.P, strict=True):
            out[sl] = P @ np.concatenate([x[sl], v[sl], a[sl]])
        return out

    def response(self, f: FloatArray) -> FloatArray:
        """S⁻¹ f (internal order)."""
        out = np.empty(self.n)
        for sl, Si in zip(self._blocks(), self.S_inv, strict=True):
            out[sl] = Si @ f[sl]
        return out

    def flat(self) -> tuple[IntArray, FloatArray, FloatArray]:
        """(sizes, P, S_inv) as the compiled loop takes them: the blocks' row-major arrays
        concatenated."""
        return (
            np.ascontiguousarray(self.sizes, dtype=np.int64),
            np.concatenate([P.ravel() for P in self.P]),
            np.concatenate([S.ravel() for S in self.S_inv]),
        )


def block_propagator(
    M: FloatArray,
    C: FloatArray,
    K: FloatArray,
    dt_s: float,
    *,
    basis: FloatArray | None = None,
    tol: float = BLOCK_TOL,
) -> BlockPropagator:
    """The trapezoidal step of M, C, K by blocks (an exact reformulation, to round-off).

    The matrices are taken to ``basis`` (orthogonal, columns; None: the coordinates as they
    are), Bᵀ M B etc.; coordinates coupled by a term of 4/Δt² M, 2/Δt C or K above ``tol``
    (relative to √(S_ii S_jj)) share a block (the connected components of that graph). Any
    system is covered: without structure it is one dense block.
    """
    dt = float(dt_s)
    if basis is not None:
        M, C, K = (basis.T @ X @ basis for X in (M, C, K))
    terms = ((4.0 / dt**2) * M, (2.0 / dt) * C, K)
    S = terms[0] + terms[1] + K
    scale = np.sqrt(np.abs(np.diag(S)))
    scale = np.outer(scale, scale)
    scale[scale == 0.0] = 1.0
    rel = np.max([np.abs(X) for X in terms], axis=0) / scale
    linked = rel > tol
    n_blocks, label = scipy.sparse.csgraph.connected_components(
        scipy.sparse.csr_matrix(linked), directed=False
    )
    order = np.argsort(label, kind="stable").astype(np.int64)
    sizes = np.bincount(label, minlength=n_blocks).astype(np.int64)
    same = label[:, None] == label[None, :]
    dropped = float(np.max(rel[~same], initial=0.0))
    P: list[FloatArray] = []
    S_inv: list[FloatArray] = []
    start = 0
    for size in sizes:
        idx = order[start : start + size]
        start += size
        Mb, Cb, Kb = (X[np.ix_(idx, idx)] for X in (M, C, K))
        Sb_inv = np.asarray(np.linalg.inv(Kb + (2.0 / dt) * Cb + (4.0 / dt**2) * Mb), np.float64)
        S_inv.append(Sb_inv)
        P.append(
            Sb_inv @ np.hstack([(4.0 / dt**2) * Mb + (2.0 / dt) * Cb, (4.0 / dt) * Mb + Cb, Mb])
        )
    return BlockPropagator(dt, order, sizes, tuple(P), tuple(S_inv), dropped)
