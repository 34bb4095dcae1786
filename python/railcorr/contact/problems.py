"""Random valid contact problems: a seeded generator for the kernel's reliability checks and
for benchmarks (docs/reliability.md, "Random contact problems").

A :class:`ContactProblem` is everything one solve of the public API needs — material, combined
curvature radii, element size and potential area, load, friction, creepages (longitudinal,
lateral, spin), the running surface (smooth, a sinusoidal corrugation, or a random rough field),
steady or transient rolling with its transport scheme, and the solvers' tolerance — drawn over
the ranges a wheel–rail (or twin-disc) contact can take. Problem ``index`` of a ``seed`` comes
from its own stream, ``numpy.random.SeedSequence(seed, spawn_key=(index,))``, so it is the same
whatever the sample size and order: a failure is reproduced from ``problem(index, seed)`` alone.

The problems are *valid* by construction: the potential area holds the contact for sure (for an
irregular surface it is sized on the region where the rigid interpenetration can be positive,
see :meth:`ContactProblem.area`), the element size resolves the patch, and the mirror images
(:meth:`ContactProblem.mirrored_y`, :meth:`ContactProblem.mirrored_x`) are problems of the same
lattice (the lattice and the hexagonal area are symmetric in x and in y), whose nodes
:func:`mirror_permutation` pairs. Only the public API of :mod:`railcorr.contact` is used, so the
same problems run unchanged on whatever solvers the kernel holds.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from railcorr.contact.kernel import (
    SCHEMES,
    ContactMesh,
    Geometry,
    Irregularity,
    PotentialArea,
    hertz_for,
    undeformed_distance,
)
from railcorr.contact.theory import HertzContact, kalker_coefficients
from railcorr.material import Material

FloatArray = NDArray[np.float64]

#: Running surfaces of the problems.
SURFACES = ("smooth", "corrugated", "rough")
#: Rolling of the problems: the steady limit, or steps from rest.
ROLLING = ("steady", "transient")
#: The seed of the published figures (docs/reliability.md).
DEFAULT_SEED = 20_231_223
#: Node counts aimed at (log-uniform): large enough for a resolved patch, small enough that
#: thousands of problems run in minutes.
NODES_RANGE = (60, 1500)
#: Nodes across the smaller semi-axis at least (the patch must be resolved).
MIN_NODES_PER_SEMI_AXIS = 3.0


@dataclass(frozen=True)
class Roughness:
    """A random rough field as a sum of plane waves, z(x, y) = Σ_k a_k cos(k_x x + k_y y + φ_k)
    (m; z > 0 a hollow in the rail, as :class:`~railcorr.contact.kernel.Irregularity`).

    Analytic, so that it can be read at any point, after any rolled distance (the rail moves
    under the patch: z(x + s, y)) and mirrored exactly (k_y → −k_y, or k_x → −k_x)."""

    amplitude_m: tuple[float, ...]
    kx_per_m: tuple[float, ...]
    ky_per_m: tuple[float, ...]
    phase_rad: tuple[float, ...]

    def height(self, x: ArrayLike, y: ArrayLike, distance_m: float = 0.0) -> FloatArray:
        """z(x + s, y), m."""
        xa = np.asarray(x, dtype=float)[..., None] + distance_m
        ya = np.asarray(y, dtype=float)[..., None]
        arg = xa * np.asarray(self.kx_per_m) + ya * np.asarray(self.ky_per_m)
        z = np.asarray(self.amplitude_m) * np.cos(arg + np.asarray(self.phase_rad))
        return np.asarray(z.sum(axis=-1), dtype=float)

    @property
    def bound_m(self) -> float:
        """max |z| ≤ Σ |a_k|, m."""
        return float(sum(abs(a) for a in self.amplitude_m))

    def mirrored_y(self) -> Roughness:
        return replace(self, ky_per_m=tuple(-k for k in self.ky_per_m))

    def mirrored_x(self) -> Roughness:
        return replace(self, kx_per_m=tuple(-k for k in self.kx_per_m))


@dataclass(frozen=True)
class ContactProblem:
    """One random contact problem (module docstring); SI units in the names.

    ``steps``: transient steps from rest (each moves the patch by one element side); a steady
    problem also rolls ``steps`` transient steps, for the comparison of the solvers.
    """

    seed: int
    index: int
    material: Material
    geometry: Geometry
    element_size_m: float
    normal_force_N: float
    friction: float
    creepage_x: float
    creepage_y: float
    spin_per_m: float
    surface: str
    corrugation: Irregularity | None
    roughness: Roughness | None
    rolling: str
    steps: int
    scheme: str
    tol: float
    max_iter: int = 5000

    # ------------------------------------------------------------------ derived
    def hertz(self) -> HertzContact:
        """Hertz's solution of the smooth problem (the scale of everything)."""
        return hertz_for(self.geometry, self.material, normal_force_N=self.normal_force_N)

    @property
    def irregularity_bound_m(self) -> float:
        """The largest |z| of the surface's irregularity, m (0 when smooth)."""
        z = 0.0
        if self.corrugation is not None:
            z += self.corrugation.amplitude_m
        if self.roughness is not None:
            z += self.roughness.bound_m
        return z

    def area(self) -> PotentialArea:
        """The potential area. Smooth: the Hertz ellipse with the default margin. Irregular:
        the region where the rigid interpenetration can be positive, x²/2Rx + y²/2Ry <
        δ_H + 2 z_max (under force control the approach is at most δ_H + z_max, the body
        pressed on the surface raised by z_max everywhere, and the contact lies where
        h − z_max < δ), so no irregularity can push the patch onto the edge."""
        hz = self.hertz()
        if self.irregularity_bound_m == 0.0:
            return PotentialArea.from_hertz(self.element_size_m, hz)
        reach = hz.approach_m + 2.0 * self.irregularity_bound_m
        gx = math.sqrt(2.0 * self.geometry.curvature_radius_x_m * reach)
        gy = math.sqrt(2.0 * self.geometry.curvature_radius_y_m * reach)
        return PotentialArea.around_ellipse(self.element_size_m, gx, gy, margin=1.05)

    def mesh(self) -> ContactMesh:
        """The potential area's mesh with its influence tables (built by the kernel)."""
        return ContactMesh(self.area(), self.material)

    def height(self, mesh: ContactMesh, distance_m: float = 0.0) -> FloatArray:
        """h at the mesh's nodes without the approach after rolling ``distance_m``, m."""
        if self.corrugation is not None:
            h = mesh.undeformed_distance(self.geometry, self.corrugation, distance_m)
        else:
            h = undeformed_distance(mesh.x, mesh.y, self.geometry)
        if self.roughness is not None:
            h = h + self.roughness.height(mesh.x, mesh.y, distance_m)
        return np.ascontiguousarray(h, dtype=float)

    # ------------------------------------------------------------------ mirror images
    def mirrored_y(self) -> ContactProblem:
        """The problem seen in a mirror y → −y: the surface mirrored, η and φ change sign.
        Its solution: p_z(x, −y) = p_z, p_x(x, −y) = p_x, p_y(x, −y) = −p_y; F_y, M_z change
        sign (W_x = Δx(ξ − yφ) is even, W_y = Δx(η + xφ) odd under the mirror)."""
        return replace(
            self,
            creepage_y=-self.creepage_y,
            spin_per_m=-self.spin_per_m,
            roughness=None if self.roughness is None else self.roughness.mirrored_y(),
        )

    def mirrored_x(self) -> ContactProblem:
        """The normal problem seen in a mirror x → −x (the surface at rest mirrored; rolling
        has a direction, so only the normal problem at distance 0 is the mirror image):
        p_z(−x, y) = p_z. A sinusoid A sin(kx + φ) becomes A sin(kx + π − φ)."""
        corr = self.corrugation
        if corr is not None:
            corr = replace(corr, phase_deg=180.0 - corr.phase_deg)
        return replace(
            self,
            corrugation=corr,
            roughness=None if self.roughness is None else self.roughness.mirrored_x(),
        )

    def describe(self) -> dict[str, Any]:
        """The problem as plain data (a failure's report)."""
        out = asdict(self)
        out["hertz"] = asdict(self.hertz())
        return out


def mirror_permutation(mesh: ContactMesh, axis: str) -> NDArray[np.intp]:
    """perm with node perm[I] at the mirror image of node I (``axis`` "y": y → −y, "x": x → −x);
    the lattice and the hexagonal area are symmetric in both, so every node has its image."""
    l_e = mesh.element_size_m
    row = math.sqrt(3.0) / 2.0 * l_e
    j = np.rint(mesh.y / row).astype(np.int64)
    i2 = np.rint(2.0 * mesh.x / l_e).astype(np.int64)  # 2x/l = 2i + j: an integer on the lattice
    key = {(int(a), int(b)): n for n, (a, b) in enumerate(zip(i2, j, strict=True))}
    if axis == "y":
        target = zip(i2, -j, strict=True)
    elif axis == "x":
        target = zip(-i2, j, strict=True)
    else:
        raise ValueError(f"axis must be 'x' or 'y', got {axis!r}")
    try:
        return np.array([key[(int(a), int(b))] for a, b in target], dtype=np.intp)
    except KeyError as exc:  # pragma: no cover - the area is symmetric by construction
        raise RuntimeError(f"the potential area is not symmetric in {axis}: {exc}") from None


# ---------------------------------------------------------------------------------------------
# The draw
# ---------------------------------------------------------------------------------------------
def _log_uniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(math.exp(rng.uniform(math.log(lo), math.log(hi))))


def _creepage(rng: np.random.Generator, saturation: float) -> float:
    """0 (a fifth of the draws), else ±r × the saturation scale, r log-uniform in [1e-3, 3]:
    from the linear range through partial slip to full sliding."""
    if rng.uniform() < 0.2:
        return 0.0
    return float(rng.choice((-1.0, 1.0)) * _log_uniform(rng, 1e-3, 3.0) * saturation)


def problem(index: int, seed: int = DEFAULT_SEED) -> ContactProblem:
    """Problem ``index`` of ``seed`` (reproducible from these two numbers alone)."""
    if index < 0:
        raise ValueError(f"index must be >= 0, got {index}")
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(index,)))
    material = Material(
        youngs_modulus_Pa=_log_uniform(rng, 70e9, 300e9),
        poisson_ratio=float(rng.uniform(0.2, 0.45)),
    )
    rx = _log_uniform(rng, 0.1, 1.0)
    ry = rx * _log_uniform(rng, 0.1, 10.0)  # a/b from about 0.25 to 4
    geometry = Geometry(rx, ry)
    force = _log_uniform(rng, 1e3, 250e3)
    friction = float(rng.uniform(0.05, 0.8))
    surface = str(rng.choice(SURFACES))
    rolling = str(rng.choice(ROLLING))
    scheme = str(rng.choice(SCHEMES))
    tol = float(rng.choice((1e-6, 1e-8, 1e-10)))
    hz = hertz_for(geometry, material, normal_force_N=force)
    a, b = hz.semi_axis_x_m, hz.semi_axis_y_m
    # the irregularity, relative to the Hertz approach
    corrugation = roughness = None
    delta = hz.approach_m
    # the element size: a node count aimed at, the patch resolved across its smaller axis
    n_target = _log_uniform(rng, *NODES_RANGE)
    if surface == "corrugated":
        amp = delta * _log_uniform(rng, 0.02, 0.5)
        lam_over_a = _log_uniform(rng, 0.5, 8.0)
        corrugation = Irregularity(
            wavelength_m=lam_over_a * a, amplitude_m=amp, phase_deg=float(rng.uniform(0, 360))
        )
    elif surface == "rough":
        k = int(rng.integers(3, 13))
        rms = delta * _log_uniform(rng, 0.02, 0.3)
        share = rng.dirichlet(np.ones(k))
        amps = rms * np.sqrt(2.0 * share)  # Σ a²/2 = rms²
        lam = np.exp(rng.uniform(0.0, math.log(4.0), k)) * min(a, b)
        ang = rng.uniform(0.0, 2.0 * math.pi, k)
        roughness = Roughness(
            amplitude_m=tuple(float(x) for x in amps),
            kx_per_m=tuple(float(x) for x in 2.0 * math.pi / lam * np.cos(ang)),
            ky_per_m=tuple(float(x) for x in 2.0 * math.pi / lam * np.sin(ang)),
            phase_rad=tuple(float(x) for x in rng.uniform(0.0, 2.0 * math.pi, k)),
        )
    # Kalker's linear saturation scale 3 μ Fn / (G a b C11) for the creepages, / c for the spin
    G = material.shear_modulus_Pa
    kc = kalker_coefficients(a / b, material.poisson_ratio)
    sat = 3.0 * friction * force / (G * a * b * kc.C11)
    xi = _creepage(rng, sat)
    eta = _creepage(rng, sat)
    phi = _creepage(rng, sat / math.sqrt(a * b))
    steps = int(rng.integers(2, 9))
    draft = ContactProblem(
        seed=seed,
        index=index,
        material=material,
        geometry=geometry,
        element_size_m=min(a, b) / MIN_NODES_PER_SEMI_AXIS,
        normal_force_N=force,
        friction=friction,
        creepage_x=xi,
        creepage_y=eta,
        spin_per_m=phi,
        surface=surface,
        corrugation=corrugation,
        roughness=roughness,
        rolling=rolling,
        steps=steps,
        scheme=scheme,
        tol=tol,
    )
    # hexagon area 4 L W − 2 W²/√3 (|y| ≤ W, |x| + |y|/√3 ≤ L) over √3/2 l² per node, for the
    # area at the largest element allowed; then l shrinks to reach n_target (never coarser)
    area = draft.area()
    L, W = area.half_length_m, area.half_width_m
    hexagon = 4.0 * L * W - 2.0 * W * W / math.sqrt(3.0)
    l_target = math.sqrt(hexagon / (n_target * math.sqrt(3.0) / 2.0))
    l_e = min(draft.element_size_m, l_target)
    if corrugation is not None:  # at least 2.5 elements per wavelength (the mesh refuses < 2)
        l_e = min(l_e, corrugation.wavelength_m / 2.5)
    return replace(draft, element_size_m=l_e)


def problems(count: int, seed: int = DEFAULT_SEED, start: int = 0) -> Iterator[ContactProblem]:
    """Problems ``start`` … ``start + count − 1`` of ``seed``."""
    for i in range(start, start + count):
        yield problem(i, seed)


__all__ = [
    "DEFAULT_SEED",
    "ROLLING",
    "SURFACES",
    "ContactProblem",
    "Roughness",
    "mirror_permutation",
    "problem",
    "problems",
]
