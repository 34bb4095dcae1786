"""The Python face of the compiled contact kernel ``railcorr._core`` (paper §2.3, eqs 4–12, 18).

Parameter sets (:class:`Material`, :class:`Geometry`, :class:`Irregularity`,
:class:`PotentialArea`), the mesh with its influence tables (:class:`ContactMesh`), the solvers
(:func:`solve_normal`, :func:`solve_tangential`), the transient-rolling state machine
(:class:`TransientRolling`) and the result objects holding numpy arrays.

Conventions (docs/contact.md): x is the rolling direction, the contact moves over the rail in +x
and the leading edge is at +x; y is lateral; z points out of the rail into the wheel. Tractions,
forces and the spin moment are those exerted **on the wheel by the rail**; the pressure is ≥ 0 in
compression. Creepages ξ = (v_wheel,x − v_rail,x)/V, η likewise, spin φ = (ω_wheel,z − ω_rail,z)/V
(1/m); linear theory reads F_x = −G c² C11 ξ. SI units throughout.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import sparse
from scipy.sparse import csgraph

from railcorr import _core
from railcorr import _validation as v
from railcorr.contact.theory import HertzContact, hertz_contact
from railcorr.errors import ConfigError, ConvergenceError
from railcorr.material import Material

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: Margin of the automatic potential area over the Hertz ellipse (factor on the semi-axes). 1.3
#: leaves room for non-Hertzian patches (irregularities of ~10 µm on a ~100 µm approach) without
#: inflating N much (N grows with margin²).
DEFAULT_MARGIN = 1.3
# Iteration cap allowed for the kernel's solvers: larger values are a typo (and overflow i64).
MAX_ITERATIONS = 10_000_000
#: The transport schemes of the local shift (eq 8): the material derivative along the
#: characteristics by BDF3 (default), BDF2, or the paper's backward Euler (docs/contact.md §2).
SCHEMES = ("bdf3", "bdf2", "paper")
#: Earlier steps a transient step reads (BDF3's order).
_LEVELS = 3
#: Extra element sides added to the automatic sizes: the unknowns are the inner nodes (all six
#: neighbours in the area), and a contact node next to the boundary is flagged as touching it.
_EXTRA_ELEMENTS = 2.0

__all__ = [
    "DEFAULT_MARGIN",
    "SCHEMES",
    "ContactMesh",
    "Geometry",
    "Irregularity",
    "Material",
    "NormalResult",
    "PatchShape",
    "PotentialArea",
    "PotentialAreaError",
    "RollingStep",
    "TangentialResult",
    "TransientRolling",
    "hertz_for",
    "solve_normal",
    "solve_tangential",
    "undeformed_distance",
    "wear_depth",
]


class PotentialAreaError(ConfigError):
    """The contact set reaches the edge of the potential area: the area must be enlarged."""

    def __init__(self, area: PotentialArea) -> None:
        super().__init__(
            "mesh.half_length_m/half_width_m",
            "the contact set reaches the edge of the potential contact area "
            f"(half_length_m = {area.half_length_m:g}, half_width_m = {area.half_width_m:g}); "
            "enlarge it: set half_length_m/half_width_m larger or, where they are sized "
            "automatically from the Hertz ellipse, raise mesh.margin (a non-Hertzian contact, "
            "e.g. over an irregularity, can outgrow the Hertz ellipse)",
        )


# --------------------------------------------------------------------------------------------
# Parameter sets
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Geometry:
    """Combined radii of curvature of the undeformed surfaces, m (> 0).

    h(x, y) = x²/(2 Rx) + y²/(2 Ry) (+ irregularity) − approach (issue §4).
    """

    curvature_radius_x_m: float
    curvature_radius_y_m: float

    def __post_init__(self) -> None:
        v.positive("geometry.curvature_radius_x_m", self.curvature_radius_x_m)
        v.positive("geometry.curvature_radius_y_m", self.curvature_radius_y_m)


@dataclass(frozen=True)
class Irregularity:
    """A sinusoid along x added to the undeformed distance: z(x) = A sin(2πx/λ + φ), m.

    A positive z increases the distance between the bodies (a hollow in the rail). x = 0 is the
    centre of the potential area at travelled distance 0; in transient rolling the contact has
    moved by s over the rail, and the rail's irregularity under the patch is z(x + s).
    """

    wavelength_m: float
    amplitude_m: float
    phase_deg: float = 0.0

    def __post_init__(self) -> None:
        v.positive("irregularity.wavelength_m", self.wavelength_m)
        v.non_negative("irregularity.amplitude_m", self.amplitude_m)
        v.as_float("irregularity.phase_deg", self.phase_deg)

    def height(self, x: ArrayLike, distance_m: float = 0.0) -> FloatArray:
        """z(x + s) in m at the contact-frame abscissae x (m) after a travelled distance s (m)."""
        xs = np.asarray(x, dtype=float) + distance_m
        arg = 2.0 * math.pi * xs / self.wavelength_m + math.radians(self.phase_deg)
        return np.asarray(self.amplitude_m * np.sin(arg), dtype=float)


def undeformed_distance(
    x: ArrayLike,
    y: ArrayLike,
    geometry: Geometry,
    irregularity: Irregularity | None = None,
    distance_m: float = 0.0,
) -> FloatArray:
    """Undeformed distance without the approach, h = x²/(2Rx) + y²/(2Ry) + z(x + s), m."""
    xa = np.asarray(x, dtype=float)
    ya = np.asarray(y, dtype=float)
    h = xa**2 / (2.0 * geometry.curvature_radius_x_m) + ya**2 / (
        2.0 * geometry.curvature_radius_y_m
    )
    if irregularity is not None:
        h = h + irregularity.height(xa, distance_m)
    return np.ascontiguousarray(h, dtype=float)


@dataclass(frozen=True)
class PotentialArea:
    """Hexagonal potential contact area: |y| ≤ half_width_m, |x| + |y|/√3 ≤ half_length_m (m),
    tiled by equilateral triangles of side ``element_size_m`` (m)."""

    element_size_m: float
    half_length_m: float
    half_width_m: float

    def __post_init__(self) -> None:
        l_e = v.positive("mesh.element_size_m", self.element_size_m)
        hl = v.positive("mesh.half_length_m", self.half_length_m)
        hw = v.positive("mesh.half_width_m", self.half_width_m)
        # at least one inner node needs a full hexagon of neighbours around the centre
        if hl < 2.0 * l_e:
            raise ConfigError(
                "mesh.half_length_m", f"must be >= 2 element sizes ({2 * l_e:g} m), got {hl!r}"
            )
        if hw < math.sqrt(3.0) * l_e:
            raise ConfigError(
                "mesh.half_width_m",
                f"must be >= sqrt(3) element sizes ({math.sqrt(3) * l_e:g} m), got {hw!r}",
            )

    @classmethod
    def around_ellipse(
        cls,
        element_size_m: float,
        semi_axis_x_m: float,
        semi_axis_y_m: float,
        margin: float = DEFAULT_MARGIN,
    ) -> PotentialArea:
        """The smallest hexagon holding the ellipse (a, b) scaled by ``margin``, plus 2 elements.

        The ellipse x²/a² + y²/b² ≤ 1 lies in |x| + |y|/√3 ≤ L iff L ≥ √(a² + b²/3) (the maximum
        of x + y/√3 on the ellipse), and in |y| ≤ W iff W ≥ b.
        """
        l_e = v.positive("mesh.element_size_m", element_size_m)
        m = v.in_range("mesh.margin", margin, 1.0, 10.0)
        a = v.positive("semi_axis_x_m", semi_axis_x_m)
        b = v.positive("semi_axis_y_m", semi_axis_y_m)
        half_length = math.sqrt(a * a + b * b / 3.0) * m + _EXTRA_ELEMENTS * l_e
        half_width = b * m + _EXTRA_ELEMENTS * l_e
        return cls(l_e, half_length, half_width)

    @classmethod
    def from_hertz(
        cls, element_size_m: float, hertz: HertzContact, margin: float = DEFAULT_MARGIN
    ) -> PotentialArea:
        """Potential area around a Hertz ellipse (see :meth:`around_ellipse`)."""
        return cls.around_ellipse(
            element_size_m, hertz.semi_axis_x_m, hertz.semi_axis_y_m, margin=margin
        )


# --------------------------------------------------------------------------------------------
# Mesh
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)  # arrays inside: compare fields explicitly
class _Lattice:
    """All nodes of the area (inner first, then boundary) and its triangles, for patches/plots."""

    x: FloatArray  # (Na,) m
    y: FloatArray
    triangles: NDArray[np.intp]  # (M, 3) indices into x, y
    neighbours: NDArray[np.intp]  # (Na, 6) index of the neighbour in each lattice direction, -1


class ContactMesh:
    """The potential area on the lattice with its influence tables (wraps ``_core.ContactKernel``).

    Lattice (``_core.pyi``): node (i, j) at x = (i + j/2) l, y = j (√3/2) l. The influence tables
    are built once here (paper eq. 4).
    """

    def __init__(self, area: PotentialArea, material: Material) -> None:
        self.area = area
        self.material = material
        t0 = time.perf_counter()
        self.kernel = _core.ContactKernel(
            area.element_size_m,
            area.half_length_m,
            area.half_width_m,
            material.youngs_modulus_Pa,
            material.poisson_ratio,
        )
        #: wall time of the set-up (influence tables) measured from Python, s
        self.setup_time_s = time.perf_counter() - t0
        k = self.kernel
        self.n_nodes: int = int(k.n_nodes)
        self.node_area_m2: float = float(k.node_area_m2)
        self.x: FloatArray = np.asarray(k.node_x, dtype=float)
        self.y: FloatArray = np.asarray(k.node_y, dtype=float)
        self.boundary_x: FloatArray = np.asarray(k.boundary_x, dtype=float)
        self.boundary_y: FloatArray = np.asarray(k.boundary_y, dtype=float)

    @property
    def element_size_m(self) -> float:
        """Side l of the triangles, m."""
        return self.area.element_size_m

    def __repr__(self) -> str:
        a = self.area
        return (
            f"ContactMesh(N={self.n_nodes}, element_size_m={a.element_size_m:g}, "
            f"half_length_m={a.half_length_m:g}, half_width_m={a.half_width_m:g})"
        )

    def undeformed_distance(
        self,
        geometry: Geometry,
        irregularity: Irregularity | None = None,
        distance_m: float = 0.0,
    ) -> FloatArray:
        """h at the inner nodes for ``geometry`` (+ ``irregularity`` after travelling s), m.

        An irregularity shorter than two element sides is refused: the nodes would sample it
        aliased, as a longer wave or a constant (λ = l/2 puts every node on the same phase).
        """
        if irregularity is not None and irregularity.wavelength_m < 2.0 * self.element_size_m:
            raise ConfigError(
                "irregularity.wavelength_m",
                f"must be >= 2 element sizes ({2.0 * self.element_size_m:g} m) to be represented "
                f"on the mesh, got {irregularity.wavelength_m!r}",
            )
        return undeformed_distance(self.x, self.y, geometry, irregularity, distance_m)

    @cached_property
    def lattice(self) -> _Lattice:
        """All nodes (inner, then boundary) with lattice triangles and neighbour table."""
        l_e = self.element_size_m
        row = math.sqrt(3.0) / 2.0 * l_e
        xa = np.concatenate([self.x, self.boundary_x])
        ya = np.concatenate([self.y, self.boundary_y])
        j = np.rint(ya / row).astype(np.intp)
        i = np.rint(xa / l_e - 0.5 * j).astype(np.intp)
        # the lattice of _core.pyi: every node at ((i + j/2) l, j √3/2 l) — checked, not assumed
        off = np.hypot(xa - (i + 0.5 * j) * l_e, ya - j * row)
        if off.size and float(off.max()) > 1e-6 * l_e:
            raise RuntimeError(
                f"kernel nodes are off the documented lattice by {float(off.max()):.3e} m"
            )
        i0, j0 = int(i.min()), int(j.min())
        ni, nj = int(i.max()) - i0 + 1, int(j.max()) - j0 + 1
        grid = np.full((ni + 2, nj + 2), -1, dtype=np.intp)  # padded by one on each side
        grid[i - i0 + 1, j - j0 + 1] = np.arange(xa.size)
        mi, mj = np.meshgrid(np.arange(1, ni + 1), np.arange(1, nj + 1), indexing="ij")
        ci, cj = mi.ravel(), mj.ravel()
        up = np.stack([grid[ci, cj], grid[ci + 1, cj], grid[ci, cj + 1]], axis=1)
        down = np.stack([grid[ci + 1, cj], grid[ci + 1, cj + 1], grid[ci, cj + 1]], axis=1)
        tri = np.concatenate([up, down])
        tri = tri[(tri >= 0).all(axis=1)]
        gi, gj = i - i0 + 1, j - j0 + 1
        offsets = ((1, 0), (-1, 0), (0, 1), (0, -1), (1, -1), (-1, 1))
        nb = np.stack(
            [grid[np.clip(gi + di, 0, ni + 1), np.clip(gj + dj, 0, nj + 1)] for di, dj in offsets],
            axis=1,
        )
        return _Lattice(x=xa, y=ya, triangles=tri, neighbours=nb)


# --------------------------------------------------------------------------------------------
# Results
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class PatchShape:
    """The contact patch with its edge interpolated between nodes (see :func:`_patch_shape`)."""

    area_m2: float
    half_length_m: float  # half the x extent of the patch, m
    half_width_m: float  # half the y extent, m
    n_patches: int  # connected groups of contact nodes (lattice neighbours)


def _level_function(mesh: ContactMesh, pressure: FloatArray, contact: BoolArray) -> FloatArray:
    """A level function f on all nodes whose zero set is the interpolated patch edge.

    Inside f = (p/p_max)²: for a Hertz-like field p² is linear across the edge (p ∝ √distance),
    so its linear interpolation locates the edge to O(l²). Outside, f is the linear extrapolation
    of p² along each lattice line from the two nearest contact nodes (2 f_I − f_K), averaged over
    the directions that reach the patch and clipped below zero (the node is known to be outside).
    """
    lat = mesh.lattice
    n_all = lat.x.size
    f = np.full(n_all, -1.0)
    pmax = float(pressure.max()) if pressure.size else 0.0
    if pmax <= 0.0:
        return f
    f_in = np.zeros(n_all)
    f_in[: pressure.size] = (pressure / pmax) ** 2
    inside = np.zeros(n_all, dtype=bool)
    inside[: pressure.size] = contact
    f[inside] = f_in[inside]
    nb = lat.neighbours  # (Na, 6): -1 = no node
    outside = ~inside
    est_sum = np.zeros(n_all)
    est_cnt = np.zeros(n_all)
    for d in range(6):
        first = nb[:, d]
        ok1 = (first >= 0) & outside
        first_c = np.where(ok1, first, 0)
        ok1 &= inside[first_c]
        second = np.where(ok1, nb[first_c, d], -1)
        ok2 = ok1 & (second >= 0)
        second_c = np.where(ok2, second, 0)
        ok2 &= inside[second_c]
        est = np.where(ok2, 2.0 * f[first_c] - f[second_c], -f[first_c])
        est_sum += np.where(ok1, est, 0.0)
        est_cnt += ok1
    near = outside & (est_cnt > 0)
    f[near] = np.minimum(est_sum[near] / est_cnt[near], -1e-12)
    return f


def _patch_shape(mesh: ContactMesh, pressure: FloatArray, contact: BoolArray) -> PatchShape:
    """Area and extent of the region f > 0, f linear on each lattice triangle (exact for linear f).

    A triangle with one vertex a inside and b, c outside contributes A·t_ab·t_ac with
    t = f_a/(f_a − f_b); with one vertex a outside, A·(1 − t_ab t_ac). The extent is taken over the
    edge crossings and the contact nodes.
    """
    if not contact.any():
        return PatchShape(0.0, 0.0, 0.0, 0)
    lat = mesh.lattice
    f = _level_function(mesh, pressure, contact)
    tri = lat.triangles
    ft = f[tri]
    pos = ft > 0.0
    npos = pos.sum(axis=1)
    area_tri = math.sqrt(3.0) / 4.0 * mesh.element_size_m**2
    area = area_tri * float((npos == 3).sum())
    for target in (1, 2):
        sel = npos == target
        if not sel.any():
            continue
        fs = ft[sel]
        # the odd vertex: the positive one when one is positive, the negative one when two are
        odd = np.argmax(pos[sel] if target == 1 else ~pos[sel], axis=1)
        fa = np.take_along_axis(fs, odd[:, None], axis=1)[:, 0]
        fb = np.take_along_axis(fs, ((odd + 1) % 3)[:, None], axis=1)[:, 0]
        fc = np.take_along_axis(fs, ((odd + 2) % 3)[:, None], axis=1)[:, 0]
        frac = (fa / (fa - fb)) * (fa / (fa - fc))
        area += area_tri * float(frac.sum() if target == 1 else (1.0 - frac).sum())
    # edge crossings: on every lattice edge with a sign change, the zero of the linear f
    edges = np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]])
    fe = f[edges]
    cross = (fe[:, 0] > 0.0) != (fe[:, 1] > 0.0)
    e = edges[cross]
    t = fe[cross, 0] / (fe[cross, 0] - fe[cross, 1])
    px = np.concatenate([lat.x[e[:, 0]] + t * (lat.x[e[:, 1]] - lat.x[e[:, 0]]), mesh.x[contact]])
    py = np.concatenate([lat.y[e[:, 0]] + t * (lat.y[e[:, 1]] - lat.y[e[:, 0]]), mesh.y[contact]])
    return PatchShape(
        area_m2=area,
        half_length_m=0.5 * float(px.max() - px.min()),
        half_width_m=0.5 * float(py.max() - py.min()),
        n_patches=_count_patches(mesh, contact),
    )


def _count_patches(mesh: ContactMesh, contact: BoolArray) -> int:
    """Connected groups of contact nodes under lattice adjacency (scipy's connected components)."""
    nb = mesh.lattice.neighbours[: contact.size]
    src = np.repeat(np.arange(contact.size), 6)
    dst = nb.ravel()
    ok = (dst >= 0) & (dst < contact.size)
    src, dst = src[ok], dst[ok]
    keep = contact[src] & contact[dst]
    idx = np.flatnonzero(contact)
    remap = np.full(contact.size, -1, dtype=np.intp)
    remap[idx] = np.arange(idx.size)
    graph = sparse.coo_matrix(
        (np.ones(int(keep.sum())), (remap[src[keep]], remap[dst[keep]])),
        shape=(idx.size, idx.size),
    )
    n, _ = csgraph.connected_components(graph, directed=False)
    return int(n)


@dataclass(frozen=True, eq=False)  # arrays inside: compare fields explicitly
class NormalResult:
    """Solution of the normal problem (paper eqs 5–7, 12) at the inner nodes of ``mesh``.

    pressure_Pa (N,) ≥ 0; contact (N,) bool; gap_m (N,) deformed distance e (≥ 0 outside, ~0 in
    contact), or None where a transient step was asked not to compute it; approach_m;
    normal_force_N (eq 12); max_pressure_Pa; node_contact_area_m2 (node count × √3/2 l²);
    iterations; residual (the kernel's dimensionless complementarity residual,
    max |min(p, e/D_self)|/max p); solve_time_s (wall time of the kernel call, s).
    """

    mesh: ContactMesh = field(repr=False)
    pressure_Pa: FloatArray
    contact: BoolArray
    gap_m: FloatArray | None
    approach_m: float
    normal_force_N: float
    max_pressure_Pa: float
    node_contact_area_m2: float
    iterations: int
    residual: float
    touches_boundary: bool
    solve_time_s: float

    @cached_property
    def patch(self) -> PatchShape:
        """Area and extent of the patch with its edge interpolated (second order in l)."""
        return _patch_shape(self.mesh, self.pressure_Pa, self.contact)

    @property
    def contact_area_m2(self) -> float:
        """Contact area with the patch edge interpolated between nodes, m²."""
        return self.patch.area_m2


@dataclass(frozen=True, eq=False)  # arrays inside: compare fields explicitly
class TangentialResult:
    """Solution of one transient step, or of steady rolling (paper eqs 8–11).

    traction_x_Pa, traction_y_Pa (N,) on the wheel; slip_x_m, slip_y_m (N,) local shift S over the
    step (eq 8 with the transport scheme of the solve; steady: over a rolling distance l); stick
    (N,) bool; force_x_N, force_y_N, spin_moment_Nm (M_z = Σ A (x p_y − y p_x)); stick_fraction;
    iterations; residual (dimensionless, see ``_core.pyi``); solve_time_s; history: the
    tractions (x, y) of the steps before this one, most recent first, as far as a transient step
    continuing from this result needs them (``previous=`` of :func:`solve_tangential`): empty
    for a step from rest, a steady result's own tractions (the state is stationary).
    """

    traction_x_Pa: FloatArray
    traction_y_Pa: FloatArray
    slip_x_m: FloatArray
    slip_y_m: FloatArray
    stick: BoolArray
    force_x_N: float
    force_y_N: float
    spin_moment_Nm: float
    stick_fraction: float
    iterations: int
    residual: float
    solve_time_s: float
    history: tuple[tuple[FloatArray, FloatArray], ...] = field(default=(), repr=False)

    @property
    def slip_m(self) -> FloatArray:
        """|S| per node, m."""
        return np.asarray(np.hypot(self.slip_x_m, self.slip_y_m), dtype=float)

    @property
    def traction_Pa(self) -> FloatArray:
        """|p_t| per node, Pa."""
        return np.asarray(np.hypot(self.traction_x_Pa, self.traction_y_Pa), dtype=float)


# --------------------------------------------------------------------------------------------
# Solvers
# --------------------------------------------------------------------------------------------
def _vector(name: str, value: ArrayLike, n: int) -> FloatArray:
    arr = np.ascontiguousarray(value, dtype=float)
    if arr.shape != (n,):
        raise ConfigError(name, f"expected an array of shape ({n},), got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise ConfigError(name, "contains NaN or infinite values")
    return arr


def _normal_from_core(mesh: ContactMesh, sol: Any, elapsed: float) -> NormalResult:
    return NormalResult(
        mesh=mesh,
        pressure_Pa=sol.pressure,
        contact=sol.contact,
        gap_m=sol.gap if sol.gap.size == sol.pressure.size else None,
        approach_m=float(sol.approach_m),
        normal_force_N=float(sol.normal_force_N),
        max_pressure_Pa=float(sol.max_pressure_Pa),
        node_contact_area_m2=float(sol.contact_area_m2),
        iterations=int(sol.iterations),
        residual=float(sol.residual),
        touches_boundary=bool(sol.touches_boundary),
        solve_time_s=elapsed,
    )


def _tolerance(tol: Any) -> float:
    """A solver tolerance: a relative residual in (0, 1)."""
    return v.in_range("tol", tol, 0.0, 1.0, low_open=True, high_open=True)


def _compliance(
    compliance_m_N: float | None, approach_m: float | None, normal_force_N: float | None
) -> float | None:
    """A series compliance c ≥ 0 (m/N), which goes with a prescribed approach only."""
    if compliance_m_N is None:
        return None
    if approach_m is None:
        raise ConfigError(
            "compliance_m_N",
            "a series compliance goes with approach_m (the free approach δ₀ of δ = δ₀ − c Fn)"
            + (", not with normal_force_N" if normal_force_N is not None else ", got none"),
        )
    return v.non_negative("compliance_m_N", compliance_m_N)


def solve_normal(
    mesh: ContactMesh,
    h: ArrayLike,
    *,
    approach_m: float | None = None,
    normal_force_N: float | None = None,
    compliance_m_N: float | None = None,
    initial: NormalResult | ArrayLike | None = None,
    tol: float = 1e-10,
    max_iter: int = 1000,
    allow_boundary_contact: bool = False,
) -> NormalResult:
    """Normal contact problem (eqs 5–7): e = D33 p + h − δ ≥ 0, p ≥ 0, p e = 0; Fn by eq 12.

    ``h`` (N,) is the undeformed distance at the inner nodes without the approach, m. Exactly one
    of ``approach_m`` (δ, m) and ``normal_force_N`` (N; δ is then found). With
    ``compliance_m_N`` = c ≥ 0 (m/N, only with ``approach_m`` = δ₀) the approach applied is
    δ = δ₀ − c Fn, Fn the solution's own force (a contact in series with the compliance of the
    structures, solved exactly; ``approach_m`` of the result is that δ). ``initial`` warm-starts
    the iteration (a previous result or a pressure array, Pa). No contact → zero pressure. Raises
    :class:`PotentialAreaError` when the contact set reaches the edge of the potential area (unless
    ``allow_boundary_contact``) and :class:`~railcorr.errors.ConvergenceError` without convergence.
    """
    if compliance_m_N is not None and approach_m is None:
        _compliance(compliance_m_N, approach_m, normal_force_N)
    if (approach_m is None) == (normal_force_N is None):
        raise ConfigError(
            "load",
            "give exactly one of normal_force_N and approach_m (got "
            f"normal_force_N={normal_force_N!r}, approach_m={approach_m!r})",
        )
    if approach_m is not None:
        approach_m = v.as_float("approach_m", approach_m)
    if normal_force_N is not None:
        normal_force_N = v.non_negative("normal_force_N", normal_force_N)
    compliance = _compliance(compliance_m_N, approach_m, normal_force_N)
    hv = _vector("h", h, mesh.n_nodes)
    p0: FloatArray | None = None
    if isinstance(initial, NormalResult):
        p0 = initial.pressure_Pa
    elif initial is not None:
        p0 = _vector("initial_pressure", initial, mesh.n_nodes)
    t0 = time.perf_counter()
    sol = mesh.kernel.solve_normal(
        hv,
        approach_m=approach_m,
        normal_force_N=normal_force_N,
        compliance_m_N=compliance,
        initial_pressure=p0,
        tol=_tolerance(tol),
        max_iter=v.integer("max_iter", max_iter, minimum=1, maximum=MAX_ITERATIONS),
    )
    res = _normal_from_core(mesh, sol, time.perf_counter() - t0)
    if res.touches_boundary and not allow_boundary_contact:
        raise PotentialAreaError(mesh.area)
    return res


def _tangential_from_core(
    sol: Any, elapsed: float, history: tuple[tuple[FloatArray, FloatArray], ...] = ()
) -> TangentialResult:
    return TangentialResult(
        traction_x_Pa=sol.traction_x,
        traction_y_Pa=sol.traction_y,
        slip_x_m=sol.slip_x,
        slip_y_m=sol.slip_y,
        stick=sol.stick,
        force_x_N=float(sol.force_x_N),
        force_y_N=float(sol.force_y_N),
        spin_moment_Nm=float(sol.spin_moment_Nm),
        stick_fraction=float(sol.stick_fraction),
        iterations=int(sol.iterations),
        residual=float(sol.residual),
        solve_time_s=elapsed,
        history=history[: _LEVELS - 1],
    )


def _scheme(scheme: Any) -> str:
    return v.choice("scheme", scheme, SCHEMES)


def solve_tangential(
    mesh: ContactMesh,
    normal: NormalResult | ArrayLike,
    *,
    friction: float,
    creepage_x: float = 0.0,
    creepage_y: float = 0.0,
    spin_per_m: float = 0.0,
    steady: bool = False,
    previous: TangentialResult | Sequence[TangentialResult] | None = None,
    initial: TangentialResult | None = None,
    scheme: str = "bdf3",
    tol: float = 1e-10,
    max_iter: int = 1000,
) -> TangentialResult:
    """Tangential problem (eqs 8–11) for the pressure of ``normal`` (a result or an (N,) array).

    Transient (``steady=False``): one step of Δx = l with rigid shift W = Δx(ξ − yφ, η + xφ)
    (eq 9); ``previous`` is the result of the previous step (None: start from rest), whose
    tractions, and those of the steps before it that it carries (``history``), the kernel
    carries with the material to form the transported displacement of the local shift (eq 8):
    ``scheme`` "bdf3" (default) or "bdf2" take the material derivative along the characteristics
    by BDF3 / BDF2 over the last three / two steps, "paper" is the paper's S = W + u − u′
    (backward Euler, first order in l/a: it dissipates creep work numerically); the order ramps
    up from rest. ``previous`` may also be a sequence of results, most recent first (the steps
    since rest, or at least the scheme's order of them). Steady (``steady=True``): the
    stationary limit of those steps. Coulomb friction μ = ``friction`` (> 0). ``initial``
    warm-starts the iteration.
    """
    sch = _scheme(scheme)
    mu = v.positive("friction", friction)
    cx = v.as_float("creepage_x", creepage_x)
    cy = v.as_float("creepage_y", creepage_y)
    sp = v.as_float("spin_per_m", spin_per_m)
    if isinstance(normal, NormalResult):
        p = normal.pressure_Pa
    else:
        p = _vector("pressure", normal, mesh.n_nodes)
    init_x = init_y = None
    levels: tuple[tuple[FloatArray, FloatArray], ...] = ()
    if previous is not None and not steady:
        if isinstance(previous, TangentialResult):
            levels = ((previous.traction_x_Pa, previous.traction_y_Pa), *previous.history)
        else:
            levels = tuple((r.traction_x_Pa, r.traction_y_Pa) for r in previous)
        levels = levels[:_LEVELS]
    if initial is not None:
        init_x, init_y = initial.traction_x_Pa, initial.traction_y_Pa
    t0 = time.perf_counter()
    sol = mesh.kernel.solve_tangential(
        p,
        creepage_x=cx,
        creepage_y=cy,
        spin_per_m=sp,
        friction=mu,
        previous_tx=levels[0][0] if levels else None,
        previous_ty=levels[0][1] if levels else None,
        older_tx=[lv[0] for lv in levels[1:]] or None,
        older_ty=[lv[1] for lv in levels[1:]] or None,
        steady=bool(steady),
        initial_tx=init_x,
        initial_ty=init_y,
        scheme=sch,
        tol=_tolerance(tol),
        max_iter=v.integer("max_iter", max_iter, minimum=1, maximum=MAX_ITERATIONS),
    )
    elapsed = time.perf_counter() - t0
    if steady:
        own = (sol.traction_x, sol.traction_y)
        return _tangential_from_core(sol, elapsed, (own, own))
    return _tangential_from_core(sol, elapsed, levels)


def wear_depth(
    normal: NormalResult,
    tangential: TangentialResult,
    wear_coefficient: float = 1.09e-4,
    hardness_Pa: float = 3.2e9,
) -> FloatArray:
    """Archard wear depth per node for the step, Δz_I = (k_w/H) p_I |S_I| (paper eq 18), m.

    Defaults are the paper's (§3.1): k_w = 1.09e-4, H = 3.2 GPa.
    """
    kw = v.positive("wear_coefficient", wear_coefficient)
    hv = v.positive("hardness_Pa", hardness_Pa)
    return np.asarray(
        _core.archard_wear(normal.pressure_Pa, tangential.slip_x_m, tangential.slip_y_m, kw, hv),
        dtype=float,
    )


# --------------------------------------------------------------------------------------------
# Transient rolling
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)  # arrays inside: compare fields explicitly
class RollingStep:
    """One step of transient rolling: its index (1-based), the travelled distance s = step·l (m)
    at the end of the step, and the normal and tangential solutions there."""

    step: int
    distance_m: float
    normal: NormalResult
    tangential: TangentialResult

    def wear_depth_m(
        self, wear_coefficient: float = 1.09e-4, hardness_Pa: float = 3.2e9
    ) -> FloatArray:
        """Archard wear depth per node over this step (eq 18), m; see :func:`wear_depth`."""
        return wear_depth(self.normal, self.tangential, wear_coefficient, hardness_Pa)


#: Largest potential area (nodes) for which ``TransientRolling(solver="auto")`` uses the
#: active-set stepper: beyond it the stepper's first step from rest and its N² memory cost more
#: than the iterative solvers save (measured in docs/benchmarks.md, "Rust contact kernel");
#: ``solver="active-set"`` can still be asked for.
ACTIVE_SET_MAX_NODES = 6000
#: Each step's tangential problem (:class:`TransientRolling`'s ``rolling``).
ROLLING_MODES = ("transient", "steady")


class TransientRolling:
    """Non-steady rolling, one element side l per step (Δx = l, Δt = l/V; paper eqs 8–11).

    Carries the state from one step to the next; the first step starts from rest (zero
    tractions). Each step solves the normal problem for the given h and load, then the
    tangential one with the previous tractions carried by one element (u′ of eq 8). Two solvers,
    equal to the tolerance (docs/contact-kernel.md):

    * ``"active-set"``: the compiled stepper (``_core.TransientStepper``), which keeps the contact
      and stick sets with Cholesky factors, so a step is a few direct solves (5–9× faster than
      the iterative one on a corrugated rail, 1–5× on a smooth one, 1.6–3.7× in a start-up from
      rest on large areas: docs/benchmarks.md), with memory growing as N²;
    * ``"iterative"``: PK conjugate gradients + projected Gauss–Seidel, warm-started from the
      previous step (O(N) memory);
    * ``"auto"`` (default): active-set up to :data:`ACTIVE_SET_MAX_NODES` nodes, else iterative.

    ``compute_gap=False`` (active-set only) skips the gap at every node (one product per step;
    the results' ``gap_m`` is then None). ``scheme``: the transport of the local shift (eq 8),
    "bdf3" (default), "bdf2" or the paper's "paper" (see :func:`solve_tangential`); its order
    ramps up from rest, so the first step from rest is the same for all three.

    ``rolling="steady"`` poses each step's tangential problem as steady rolling for the step's
    own pressure and creepages (the fixed point of the transient step, started from the last
    step's tractions): the quasi-steady contact, with the non-steady term switched off, that
    the paper argues against (§2.3). ``"transient"`` (default) is the non-steady step.
    """

    def __init__(
        self,
        mesh: ContactMesh,
        *,
        friction: float,
        tol: float = 1e-10,
        max_iter: int = 1000,
        compute_gap: bool = True,
        solver: str = "auto",
        scheme: str = "bdf3",
        rolling: str = "transient",
    ) -> None:
        self.mesh = mesh
        self.friction = v.positive("friction", friction)
        self.tol = _tolerance(tol)
        self.max_iter = v.integer("max_iter", max_iter, minimum=1, maximum=MAX_ITERATIONS)
        self.compute_gap = bool(compute_gap)
        choice = v.choice("solver", solver, ("auto", "active-set", "iterative"))
        if choice == "auto":
            choice = "active-set" if mesh.n_nodes <= ACTIVE_SET_MAX_NODES else "iterative"
        self.solver = choice
        self.scheme = _scheme(scheme)
        self.rolling = v.choice("rolling", rolling, ROLLING_MODES)
        self._stepper = (
            _core.TransientStepper(mesh.kernel, scheme=self.scheme, rolling=self.rolling)
            if choice == "active-set"
            else None
        )
        self._normal: NormalResult | None = None
        self._tangential: TangentialResult | None = None
        # The iterative solver's warm start (the last pressure), and the tractions of the last
        # steps, most recent first (the iterative solver's history; the results' `history`):
        # copies, so that a caller writing into the arrays of a returned result does not change
        # the next step.
        self._carry: FloatArray | None = None
        self._levels: tuple[tuple[FloatArray, FloatArray], ...] = ()
        self._failed: str | None = None
        self._step = 0
        self._mark: tuple[Any, ...] | None = None

    @property
    def step_count(self) -> int:
        """Steps taken since the start (or the last :meth:`reset`)."""
        return self._step

    @property
    def distance_m(self) -> float:
        """Distance rolled since the start, m."""
        return self._step * self.mesh.element_size_m

    @property
    def last(self) -> RollingStep | None:
        """The latest step, or None before the first."""
        if self._normal is None or self._tangential is None:
            return None
        return RollingStep(self._step, self.distance_m, self._normal, self._tangential)

    @property
    def solver_stats(self) -> dict[str, int]:
        """The active-set stepper's counters (passes, factor updates, fallbacks); empty for the
        iterative solver."""
        return {} if self._stepper is None else dict(self._stepper.stats)

    def reset(self) -> None:
        """Back to rest: zero tractions, no warm start."""
        if self._stepper is not None:
            self._stepper.reset()
        self._normal = None
        self._tangential = None
        self._carry = None
        self._levels = ()
        self._failed = None
        self._step = 0
        self._mark = None

    def mark(self) -> None:
        """Remembers the state the next step reads (the earlier steps' tractions), so that the
        step can be solved again, with other inputs, after :meth:`rewind` (the vehicle–track
        step's implicit coupling)."""
        if self._stepper is not None:
            self._stepper.mark()
        self._mark = (self._normal, self._tangential, self._carry, self._levels, self._step)

    def rewind(self) -> None:
        """Back to the state of the last :meth:`mark`: the next step is solved as if the steps
        since had not been taken (to the tolerance: the solvers' warm starts are kept)."""
        if self._mark is None:
            raise ConfigError("rewind", "no mark() since the start or reset()")
        if self._stepper is not None:
            self._stepper.rewind()
        self._normal, self._tangential, self._carry, self._levels, self._step = self._mark

    def step(
        self,
        h: ArrayLike,
        *,
        normal_force_N: float | None = None,
        approach_m: float | None = None,
        compliance_m_N: float | None = None,
        creepage_x: float = 0.0,
        creepage_y: float = 0.0,
        spin_per_m: float = 0.0,
    ) -> RollingStep:
        """Advance by one element side: normal problem for ``h`` (m) and the load, then the
        tangential step with the creepages (ξ, η dimensionless; φ in 1/m).

        The load: ``normal_force_N``, or ``approach_m``, or ``approach_m`` = δ₀ with
        ``compliance_m_N`` = c ≥ 0 (m/N), the approach applied being δ = δ₀ − c Fn with the
        step's own force (the vehicle–track step's algebraic loop, solved exactly within the
        step; see :func:`solve_normal`).

        The hot path of the corrugation simulation (~36 000 calls per passage): the scalars are
        type-checked here (a number, not a bool) and the kernel validates the rest itself
        (array length, NaN, exactly one of force and approach), raising ConfigError naming the
        argument; μ, tol and max_iter were validated once in the constructor.

        A step that fails after the solve has begun — the contact reaching the edge of the
        potential area (:class:`PotentialAreaError`) or a solver that does not converge
        (:class:`~railcorr.errors.ConvergenceError`) — leaves no valid state to roll on from:
        the next call raises until :meth:`reset` (both solvers alike).
        """
        if self._failed is not None:
            raise ConfigError(
                "TransientRolling.step",
                f"an earlier step failed ({self._failed}); call reset() to roll from rest again "
                "(or build a larger mesh)",
            )
        try:
            hv = np.ascontiguousarray(h, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ConfigError("h", f"expected an array of N numbers: {exc}") from None
        if hv.ndim != 1:
            raise ConfigError("h", f"expected a 1-D array of N node values, got shape {hv.shape}")
        force = None if normal_force_N is None else v.as_float("normal_force_N", normal_force_N)
        approach = None if approach_m is None else v.as_float("approach_m", approach_m)
        compliance = (
            None if compliance_m_N is None else v.as_float("compliance_m_N", compliance_m_N)
        )
        xi = v.as_float("creepage_x", creepage_x)
        eta = v.as_float("creepage_y", creepage_y)
        phi = v.as_float("spin_per_m", spin_per_m)
        try:
            if self._stepper is not None:
                ns, ts = self._stepper.step(
                    hv,
                    approach_m=approach,
                    normal_force_N=force,
                    compliance_m_N=compliance,
                    creepage_x=xi,
                    creepage_y=eta,
                    spin_per_m=phi,
                    friction=self.friction,
                    tol=self.tol,
                    max_iter=self.max_iter,
                    want_gap=self.compute_gap,
                )
                t_normal, t_tang = self._stepper.last_times_s
                normal = _normal_from_core(self.mesh, ns, t_normal)
                if normal.touches_boundary:
                    raise PotentialAreaError(self.mesh.area)
                tang = _tangential_from_core(ts, t_tang, self._levels)
            else:
                normal, tang = self._iterative_step(hv, force, approach, compliance, xi, eta, phi)
                self._carry = normal.pressure_Pa.copy()
        except (PotentialAreaError, ConvergenceError) as exc:
            # (the stepper has already moved its sets and factors at this point)
            self._failed = f"{type(exc).__name__}: {exc}"
            raise
        own = (tang.traction_x_Pa.copy(), tang.traction_y_Pa.copy())
        self._levels = (own, *self._levels)[:_LEVELS]
        self._normal, self._tangential = normal, tang
        self._step += 1
        return RollingStep(self._step, self.distance_m, normal, tang)

    def _iterative_step(
        self,
        h: FloatArray,
        normal_force_N: float | None,
        approach_m: float | None,
        compliance_m_N: float | None,
        creepage_x: float,
        creepage_y: float,
        spin_per_m: float,
    ) -> tuple[NormalResult, TangentialResult]:
        """One step by the iterative kernel calls, warm-started from the previous step."""
        kern = self.mesh.kernel
        carry, levels = self._carry, self._levels
        t0 = time.perf_counter()
        ns = kern.solve_normal(
            h,
            approach_m=approach_m,
            normal_force_N=normal_force_N,
            compliance_m_N=compliance_m_N,
            initial_pressure=carry,
            tol=self.tol,
            max_iter=self.max_iter,
        )
        t1 = time.perf_counter()
        normal = _normal_from_core(self.mesh, ns, t1 - t0)
        if normal.touches_boundary:
            raise PotentialAreaError(self.mesh.area)
        if self.rolling == "steady":  # the fixed point, started from the last step
            ts = kern.solve_tangential(
                normal.pressure_Pa,
                creepage_x=creepage_x,
                creepage_y=creepage_y,
                spin_per_m=spin_per_m,
                friction=self.friction,
                steady=True,
                initial_tx=levels[0][0] if levels else None,
                initial_ty=levels[0][1] if levels else None,
                scheme=self.scheme,
                tol=self.tol,
                max_iter=self.max_iter,
            )
            return normal, _tangential_from_core(ts, time.perf_counter() - t1, ())
        ts = kern.solve_tangential(
            normal.pressure_Pa,
            creepage_x=creepage_x,
            creepage_y=creepage_y,
            spin_per_m=spin_per_m,
            friction=self.friction,
            previous_tx=levels[0][0] if levels else None,
            previous_ty=levels[0][1] if levels else None,
            older_tx=[lv[0] for lv in levels[1:]] or None,
            older_ty=[lv[1] for lv in levels[1:]] or None,
            scheme=self.scheme,
            tol=self.tol,
            max_iter=self.max_iter,
        )
        return normal, _tangential_from_core(ts, time.perf_counter() - t1, levels)


def hertz_for(
    geometry: Geometry,
    material: Material,
    *,
    normal_force_N: float | None = None,
    approach_m: float | None = None,
) -> HertzContact:
    """Hertz's solution for ``geometry`` and ``material`` (see :func:`theory.hertz_contact`)."""
    return hertz_contact(
        geometry.curvature_radius_x_m,
        geometry.curvature_radius_y_m,
        material.youngs_modulus_Pa,
        material.poisson_ratio,
        normal_force_N=normal_force_N,
        approach_m=approach_m,
    )
