"""The cyclic track in the time loop: trapezoidal steps under the moving contact forces.

The assembled M, C, K of :class:`~railcorr.track.CyclicTrack` (rail modes of both rails and the
sleepers' seat displacements; with the static correction its pad matrix) are advanced by
:class:`~railcorr.interaction.newmark.Newmark`. A vertical force N (down +) on rail r at x enters
as the generalised force g_r(x) = [w_n(x) on rail r's modes] − Eᵀ k_p A R(x_s − x) (the
truncated modes' quasi-static deflection loading the pads, docs/track.md); the new state is
affine in N: d_{n+1} = d* + Σ_r S⁻¹ g_r(x) N_r, and so are the rail's deflection and rotation
rate at the contact (the compiled ``rail_kinematics``, which also adds the truncated modes'
R(0) N under the load).

The compiled loop steps the same trapezoidal rule in the basis where the track is block
diagonal (:class:`TrackBlocks`): the track is invariant under a shift by one bay, so in a real
Fourier basis of the sleepers each sleeper harmonic couples only to the rail modes of the
harmonics that alias onto it at the seats — blocks of at most six coordinates at the default
cut-off instead of one dense 338 × 338 system (docs/interaction.md, "The track's step").
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from railcorr.interaction.newmark import BLOCK_TOL, BlockPropagator, Newmark, block_propagator
from railcorr.track import CyclicTrack

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
_RAILS = np.array([0, 1], dtype=np.int64)


def sleeper_fourier_basis(n_sleepers: int) -> FloatArray:
    """Orthonormal real Fourier basis (columns) of a function of the sleeper index s.

    With θ_p = 2πp(s + ½)/n (the seats at x_s = (s + ½)·spacing): 1/√n; √(2/n) cos θ_p and
    √(2/n) sin θ_p for p = 1 … ⌈n/2⌉ − 1; for even n the alternating (−1)^s/√n (the cos of
    p = n/2 vanishes at the seats). A rail mode of harmonic j is, at the seats, a multiple of
    the column of p = ±j mod n of its own parity: the rail couples to one column per mode.
    """
    n = int(n_sleepers)
    s = np.arange(n) + 0.5
    cols = [np.full(n, 1.0 / np.sqrt(n))]
    for p in range(1, (n + 1) // 2):
        th = 2.0 * np.pi * p * s / n
        cols += [np.sqrt(2.0 / n) * np.cos(th), np.sqrt(2.0 / n) * np.sin(th)]
    if n % 2 == 0:
        cols.append((-1.0) ** np.arange(n) / np.sqrt(n))
    return np.ascontiguousarray(np.array(cols).T)


@dataclass(frozen=True, eq=False)
class TrackBlocks:
    """The track's trapezoidal step by blocks, for the compiled loop.

    Coordinates: d̃ = [q₀, q₁, Fᵀu₀, Fᵀu₁] (the rail modes as they are, each rail's seat
    displacements in the sleeper Fourier basis F, :func:`sleeper_fourier_basis`), numbered in
    the propagator's internal order: coordinate i of d̃ is internal coordinate ``position[i]``.
    ``phi_hat`` = FᵀΦ_s (n_s × n_modes), the rail modes at the seats in that basis, with its
    entries below :data:`~railcorr.interaction.newmark.BLOCK_TOL` of the largest dropped (one
    per mode: the basis column its harmonic aliases onto).
    """

    propagator: BlockPropagator
    basis: FloatArray
    position: IntArray
    phi_hat: FloatArray

    @property
    def n_blocks(self) -> int:
        return int(self.propagator.sizes.size)

    def _full_basis(self, d: FloatArray, transpose: bool) -> FloatArray:
        ns = self.basis.shape[0]
        nq = d.size - 2 * ns
        out = np.array(d, dtype=np.float64)
        F = self.basis.T if transpose else self.basis
        for r in (0, 1):
            sl = slice(nq + r * ns, nq + (r + 1) * ns)
            out[sl] = F @ d[sl]
        return out

    def to_internal(self, d: FloatArray) -> FloatArray:
        """The internal coordinates of track displacements d (or velocities)."""
        return np.ascontiguousarray(self._full_basis(d, True)[self.propagator.order])

    def from_internal(self, y: FloatArray) -> FloatArray:
        """Track displacements d from internal coordinates (inverse of :meth:`to_internal`)."""
        return self._full_basis(np.asarray(y)[self.position], False)

    def phi_hat_csr(self) -> tuple[IntArray, IntArray, FloatArray]:
        """FᵀΦ_s by mode (the columns) as CSR: (pointers, basis columns, values)."""
        ptr, idx, val = [0], [], []
        for col in self.phi_hat.T:
            (nz,) = np.nonzero(col)
            idx.extend(nz.tolist())
            val.extend(col[nz].tolist())
            ptr.append(len(idx))
        return (
            np.asarray(ptr, dtype=np.int64),
            np.asarray(idx, dtype=np.int64),
            np.asarray(val, dtype=np.float64),
        )


@dataclass(frozen=True, eq=False)
class ContactMaps:
    """Linear maps of the track at the contact position x for one step, per rail r:

    ``U[r]`` = S⁻¹ g_r(x), the new displacements per newton on rail r; the rail deflection under
    the contact w_r = ``row_d[r]``·d + ``row_v[r]``·v + ``c_ff`` F_r (the truncated modes'
    local compliance R(0) less what the pads take of it; 0 without the static correction) and
    its section rotation rate ψ̇_r = ``psi_row[r]``·v + ``c_psi`` F_r (the truncated modes'
    quasi-static rotation carried along by the load, −V Q′(0); 0 without the correction).
    """

    U: FloatArray
    row_d: FloatArray
    row_v: FloatArray
    psi_row: FloatArray
    c_ff: float
    c_psi: float


class TrackDynamics:
    """Trapezoidal stepping of the track with two contact forces at one position x (both rails)."""

    def __init__(self, track: CyclicTrack, dt_s: float, speed_m_s: float = 0.0) -> None:
        self.track = track
        self.dt_s = float(dt_s)
        self.speed_m_s = float(speed_m_s)
        lay = track.layout
        self.n = lay.n_dof
        self.nm = Newmark(track.M, track.C, track.K, dt_s)
        m, ns = lay.n_modes, lay.n_sleepers
        S_inv = self.nm.S_inv
        # S⁻¹ restricted to each rail's modal rows: the modal part of S⁻¹ g_r(x) is B_r φ(x)
        self._B = [np.ascontiguousarray(S_inv[:, r * m : (r + 1) * m]) for r in (0, 1)]
        md = track.modes
        self._k = md.k_rad_m
        self._phase = md.phase_rad
        self._W = md.W
        self._Psi = md.Psi
        self._corr = track.static_correction
        if self._corr:
            self._kp = track.params.railpad_stiffness_N_m
            self._cp = track.params.railpad_damping_Ns_m
            rel = track._rel_ops  # (2 ns, n_dof): pad compression operators, rail-major
            self._rel = [np.ascontiguousarray(rel[r * ns : (r + 1) * ns]) for r in (0, 1)]
            self._A = track._pad_a
            self._T = [
                np.ascontiguousarray(-S_inv @ self._rel[r].T @ (self._kp * self._A)) for r in (0, 1)
            ]
            self._r_grid = track._r_grid
            self._r_table = track._r_table
            self._r0 = float(track.residual_m_N(0.0))
        # the truncated modes' rotation Q(x − Vt) F travels with the load: at the contact
        # ψ̇ = −V Q′(0) F (Q(0) = 0, so no Ḟ term); it completes the rail-bending creepage h ψ̇/V
        # that the kept modes converge to only as 1/cut-off (docs/interaction.md)
        self.c_psi = (
            -self.speed_m_s * md.residual_rotation_slope(track.params.rail) if self._corr else 0.0
        )
        self._xs = track.sleeper_x_m
        self._L = track.length_m
        self._ystar = np.empty(2 * self.n)
        self._yunit = np.empty(2 * self.n)

    @cached_property
    def blocks(self) -> TrackBlocks:
        """The step by blocks in the sleeper Fourier basis (see :class:`TrackBlocks`)."""
        lay = self.track.layout
        ns, nq = lay.n_sleepers, lay.n_q
        F = sleeper_fourier_basis(ns)
        Q = np.eye(self.n)
        for r in (0, 1):
            sl = slice(nq + r * ns, nq + (r + 1) * ns)
            Q[sl, sl] = F
        tr = self.track
        prop = block_propagator(tr.M, tr.C, tr.K, self.dt_s, basis=Q)
        position = np.empty(self.n, dtype=np.int64)
        position[prop.order] = np.arange(self.n)
        phi_hat = F.T @ tr.phi_seat
        phi_hat[np.abs(phi_hat) <= BLOCK_TOL * np.max(np.abs(phi_hat))] = 0.0
        return TrackBlocks(prop, F, position, phi_hat)

    def contact_maps(self, x_m: float) -> ContactMaps:
        """The linear maps of one step with both contacts at x (see :class:`ContactMaps`)."""
        n = self.n
        m = len(self._W)
        arg = self._k * x_m - self._phase
        phi = self._W * np.cos(arg)  # w_n(x)
        psi = self._Psi * np.sin(arg)  # ψ_n(x)
        U = np.empty((2, n))
        row_d = np.zeros((2, n))
        row_v = np.zeros((2, n))
        psi_row = np.zeros((2, n))
        c_ff = 0.0
        for r in (0, 1):
            U[r] = self._B[r] @ phi
            row_d[r, r * m : (r + 1) * m] = phi
            psi_row[r, r * m : (r + 1) * m] = psi
        if self._corr:
            rho = np.interp(np.mod(x_m - self._xs, self._L), self._r_grid, self._r_table)
            alpha = self._A @ rho  # A R(x − x_s): how the pads carry the truncated deflection
            c_ff = self._r0 - self._kp * float(rho @ alpha)
            for r in (0, 1):
                U[r] += self._T[r] @ rho
                rel_alpha = alpha @ self._rel[r]
                row_d[r] -= self._kp * rel_alpha
                row_v[r] -= self._cp * rel_alpha
        return ContactMaps(U, row_d, row_v, psi_row, c_ff, self.c_psi)

    def kinematics(
        self, d: FloatArray, v: FloatArray, x_m: float, forces_N: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """(w, ψ̇) of both rails at x from the compiled operator (checks and the start)."""
        y = self._ystar
        y[: self.n] = d
        y[self.n :] = v
        kin = self.track.rail_kinematics(
            y, np.array([x_m, x_m]), _RAILS, forces_N=forces_N, validate=False
        )
        return kin.w_m, kin.psi_dot_rad_s

    def static(self, x_m: float, normal_forces_N: FloatArray) -> FloatArray:
        """Static displacements d under the normal forces (2,) on both rails at x."""
        y = self.track.static_state(normal_forces_N, [x_m, x_m], [0, 1])
        return np.asarray(y[: self.n])
