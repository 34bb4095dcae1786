"""Hertz + FASTSIM: the simplified contact model the paper contrasts with (docs/fastsim.md).

* Normal: Hertz's ellipse for the approach at the contact centre and the nominal radii
  (:class:`HertzNormal`); with a series compliance c the approach applied is δ = δ₀ − c F_n,
  solved exactly within the step (the algebraic loop of the vehicle–track step).
* Tangential: Kalker's simplified theory (Kalker 1982) in its non-steady form (Shen & Li 1996) on
  a contact-fixed grid of strips whose element length is the rolling step: u = L p per direction
  with Kalker's three flexibilities L1 = 8a/(3 C11 G), L2 = 8a/(3 C22 G),
  L3 = π a √(a/b)/(4 C23 G); the traction bound is μ times the elliptic Hertz pressure averaged
  over each element (the bound CONTACT advises). Each element's previous tractions come from the
  element one step upstream at the previous step (material flows towards −x); where that
  material was not yet in contact, the stick ramp's extension stands in, so every element is
  updated independently (vectorised) and nothing jumps as the ellipse changes size.
  The transported displacement uses the same BDF schemes as the Kalker model
  (:mod:`railcorr.contact.schemes`); "paper" is Kalker's original one-element difference.

Sign conventions are those of :mod:`railcorr.contact` (tractions on the wheel; ξ > 0 gives
F_x < 0; local shift S = W + u − u′; in slip p = −μ p_n S/|S|).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from railcorr import _validation as v
from railcorr.contact.kernel import Geometry
from railcorr.contact.schemes import BDF_COEFFICIENTS, coefficients
from railcorr.contact.theory import HertzContact, hertz_contact, kalker_coefficients
from railcorr.errors import ConfigError
from railcorr.material import Material

FloatArray = NDArray[np.float64]


# --------------------------------------------------------------------------------------------
# Hertz normal contact with a series compliance
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class HertzState:
    """Hertz's solution for one step: force (N), effective approach (m), semi-axes (m), p0 (Pa)."""

    normal_force_N: float
    approach_m: float
    semi_axis_x_m: float
    semi_axis_y_m: float
    max_pressure_Pa: float

    @property
    def area_m2(self) -> float:
        """πab, m²."""
        return math.pi * self.semi_axis_x_m * self.semi_axis_y_m


class HertzNormal:
    """Hertz's elliptic contact of fixed shape: F = (δ/δ₁)^{3/2}, a = a₁F^{1/3}, b = b₁F^{1/3}.

    The unit-force constants come once from :func:`~railcorr.contact.theory.hertz_contact`.
    """

    def __init__(self, geometry: Geometry, material: Material) -> None:
        unit = hertz_contact(
            geometry.curvature_radius_x_m,
            geometry.curvature_radius_y_m,
            material.youngs_modulus_Pa,
            material.poisson_ratio,
            normal_force_N=1.0,
        )
        self.unit: HertzContact = unit
        self._a1 = unit.semi_axis_x_m
        self._b1 = unit.semi_axis_y_m
        self._d1 = unit.approach_m

    def state(self, normal_force_N: float) -> HertzState:
        """The ellipse carrying ``normal_force_N`` (≥ 0)."""
        f = max(float(normal_force_N), 0.0)
        s = f ** (1.0 / 3.0)
        a, b = self._a1 * s, self._b1 * s
        p0 = 1.5 * f / (math.pi * a * b) if f > 0.0 else 0.0
        return HertzState(f, self._d1 * s * s, a, b, p0)

    def solve(self, approach_m: float, compliance_m_N: float = 0.0) -> HertzState:
        """The force for a rigid approach δ₀ applied through a series compliance c:
        δ = δ₀ − c F, F = (δ/δ₁)^{3/2}. Newton on the convex, increasing
        f(δ) = δ + c (δ/δ₁)^{3/2} − δ₀ from δ = δ₀ (monotone). δ₀ ≤ 0: no contact."""
        d0 = float(approach_m)
        c = float(compliance_m_N)
        if not (math.isfinite(d0) and math.isfinite(c) and c >= 0.0):
            raise ConfigError("approach_m/compliance_m_N", f"bad values {d0!r}, {c!r}")
        if d0 <= 0.0:
            return self.state(0.0)
        d = d0
        for _ in range(60):
            r = d / self._d1
            f = d + c * r**1.5 - d0
            df = 1.0 + 1.5 * c * math.sqrt(r) / self._d1
            step = f / df
            d -= step
            if abs(step) <= 1e-15 * d0:
                break
        force = (max(d, 0.0) / self._d1) ** 1.5
        st = self.state(force)
        return HertzState(
            force, max(d, 0.0), st.semi_axis_x_m, st.semi_axis_y_m, st.max_pressure_Pa
        )


# --------------------------------------------------------------------------------------------
# FASTSIM on a contact-fixed strip grid
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class FastsimGrid:
    """Elements of length ``dx_m`` (the rolling step) in strips of width ``dy_m``, covering
    |x| ≤ half_length, |y| ≤ half_width; element centres ``x_m`` (nx,), ``y_m`` (ny,)."""

    dx_m: float
    dy_m: float
    x_m: FloatArray
    y_m: FloatArray

    @classmethod
    def around(
        cls, step_m: float, semi_axis_x_m: float, semi_axis_y_m: float, strips: int, margin: float
    ) -> FastsimGrid:
        """A grid holding the ellipse (a, b) scaled by ``margin``, ``strips`` strips across 2b."""
        dx = v.positive("run.step_m", step_m)
        dy = 2.0 * semi_axis_y_m / v.integer("contact.fastsim_strips", strips, minimum=4)
        nx = math.ceil(margin * semi_axis_x_m / dx) + 1
        ny = math.ceil(margin * semi_axis_y_m / dy)
        v.memory_budget("run.step_m", 8.0 * 20 * (2 * nx + 1) * 2 * ny, "the FASTSIM grid")
        x = np.arange(-nx, nx + 1, dtype=float) * dx
        y = (np.arange(-ny, ny, dtype=float) + 0.5) * dy
        return cls(dx, dy, x, y)

    @property
    def element_area_m2(self) -> float:
        return self.dx_m * self.dy_m


@dataclass(frozen=True, eq=False)
class FastsimStep:
    """One FASTSIM step: arrays (ny, nx) on the grid, forces on the wheel, and the Hertz state."""

    hertz: HertzState
    pressure_Pa: FloatArray
    traction_x_Pa: FloatArray
    traction_y_Pa: FloatArray
    slip_x_m: FloatArray
    slip_y_m: FloatArray
    force_x_N: float
    force_y_N: float
    spin_moment_Nm: float
    slip_fraction: float

    @property
    def slip_m(self) -> FloatArray:
        """|S| per element over the step, m."""
        return np.asarray(np.hypot(self.slip_x_m, self.slip_y_m))


class TransientFastsim:
    """Non-steady FASTSIM (Shen & Li 1996) with the BDF schemes of the Kalker model.

    Each :meth:`step` rolls the grid by one element (``grid.dx_m``) for the given ellipse and
    creepages; the state is the traction history. The first step starts from rest. The ellipse's
    shape a/b is that of ``hertz`` (fixed by the radii), so Kalker's coefficients are taken once.
    """

    def __init__(
        self,
        grid: FastsimGrid,
        material: Material,
        friction: float,
        scheme: str = "bdf3",
        *,
        ratio_ab: float,
    ) -> None:
        self.grid = grid
        self.material = material
        self.friction = v.positive("contact.friction", friction)
        self.scheme = v.choice("contact.scheme", scheme, tuple(BDF_COEFFICIENTS))
        self.ratio_ab = v.positive("ratio_ab", ratio_ab)
        self._X, self._Y = np.meshgrid(grid.x_m, grid.y_m)
        G = material.shear_modulus_Pa
        c = kalker_coefficients(self.ratio_ab, material.poisson_ratio)
        #: L_i / a (1/Pa): Kalker's flexibilities per unit semi-axis along x
        self._l_per_a = (
            8.0 / (3.0 * c.C11 * G),
            8.0 / (3.0 * c.C22 * G),
            math.pi * math.sqrt(self.ratio_ab) / (4.0 * c.C23 * G),
        )
        self._history: list[tuple[FloatArray, FloatArray, NDArray[np.bool_]]] = []
        self._steps = 0
        self._mark: tuple[list[tuple[FloatArray, FloatArray, NDArray[np.bool_]]], int] | None
        self._mark = None

    def reset(self) -> None:
        """Back to rest."""
        self._history.clear()
        self._steps = 0
        self._mark = None

    def mark(self) -> None:
        """Remembers the state the next step reads, so that :meth:`rewind` can retake it."""
        self._mark = (list(self._history), self._steps)

    def rewind(self) -> None:
        """Back to the state of the last :meth:`mark` (the steps since are forgotten)."""
        if self._mark is None:
            raise ConfigError("rewind", "no mark() since the start or reset()")
        self._history, self._steps = list(self._mark[0]), self._mark[1]

    def pressure(self, hertz: HertzState) -> FloatArray:
        """The elliptic Hertz pressure averaged over each element (ny, nx), Pa.

        Strip j (centre y_j) holds p_j √(1 − x²/a_j²) on |x| < a_j = a √(1 − y_j²/b²),
        p_j = p0 √(1 − y_j²/b²); its average over element i is p_j/dx times the exact integral
        a_j/2 [t√(1 − t²) + asin t] between the element's edges (t = x/a_j, clipped to ±1).
        Averages, not centre values: an element entering or leaving the ellipse as the load
        changes takes its pressure (and its wear) continuously, not by a jump. Scaled so that
        Σ p dA = F_n exactly (then full sliding gives μ F_n).
        """
        a, b = hertz.semi_axis_x_m, hertz.semi_axis_y_m
        g = self.grid
        half_x = float(g.x_m[-1]) + 0.5 * g.dx_m
        half_y = float(np.max(np.abs(g.y_m))) + 0.5 * g.dy_m
        if a > half_x or b > half_y:
            raise ConfigError(
                "contact.margin",
                f"the Hertz ellipse ({a * 1e3:.3g} × {b * 1e3:.3g} mm) outgrows the FASTSIM grid "
                f"(±{half_x * 1e3:.3g} × ±{half_y * 1e3:.3g} mm, sized for the static load): "
                "raise contact.margin",
            )
        rho = 1.0 - (g.y_m / b) ** 2
        inside = rho > 0.0
        aj = a * np.sqrt(np.where(inside, rho, 0.0))
        edges = np.concatenate([g.x_m - 0.5 * g.dx_m, [g.x_m[-1] + 0.5 * g.dx_m]])
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.clip(edges[None, :] / aj[:, None], -1.0, 1.0)
        t = np.where(inside[:, None], t, 0.0)
        F = 0.5 * aj[:, None] * (t * np.sqrt(1.0 - t * t) + np.arcsin(t))
        pn = (np.sqrt(np.where(inside, rho, 0.0))[:, None] / g.dx_m) * np.diff(F, axis=1)
        total = float(pn.sum()) * g.element_area_m2
        if total > 0.0:
            pn *= hertz.normal_force_N / total
        return np.asarray(pn)

    def flexibilities(self, a: float) -> tuple[float, float, float]:
        """Kalker's L1 = 8a/(3 C11 G), L2 = 8a/(3 C22 G), L3 = π a √(a/b)/(4 C23 G), m/Pa."""
        la = self._l_per_a
        return (a * la[0], a * la[1], a * la[2])

    def step(
        self,
        hertz: HertzState,
        *,
        creepage_x: float,
        creepage_y: float = 0.0,
        spin_per_m: float = 0.0,
    ) -> FastsimStep:
        """Roll one element: tractions and slips for the ellipse of ``hertz`` and the creepages."""
        X, Y = self._X, self._Y
        dx, dA = self.grid.dx_m, self.grid.element_area_m2
        a = hertz.semi_axis_x_m
        if hertz.normal_force_N <= 0.0:
            # no contact: no traction; the wheel leaves the rail, so it rolls on from rest
            self.reset()
            zero = np.zeros_like(X)
            return FastsimStep(hertz, zero, zero, zero, zero, zero, 0.0, 0.0, 0.0, 0.0)
        pn = self.pressure(hertz)
        L1, L2, L3 = self.flexibilities(a)
        coef = coefficients(self.scheme, self._steps)
        a0 = coef[0]
        nx = X.shape[1]
        # rigid shift per step in traction units, w = W/L (eq 9; spin with L1/L3, L2/L3)
        wx = dx * (creepage_x / L1 - spin_per_m * Y / L3)
        wy = dx * (creepage_y / L2 + spin_per_m * X / L3)
        # tau: steps since the material at the element's centre crossed the leading edge
        # x_le = a_j. An element holds pressure as soon as its extent reaches into the patch
        # (tau > −½); its material's mean time in contact T is tau for an element wholly
        # inside, (tau + ½)/2 for one the leading edge cuts (continuous at tau = ½)
        x_le = a * np.sqrt(np.clip(1.0 - (self.ratio_ab * Y / a) ** 2, 0.0, None))
        tau = (x_le - X) / dx
        T = np.where(tau >= 0.5, tau, 0.5 * (tau + 0.5))
        inside = pn > 0.0
        whole = inside & (tau >= 0.5)
        # trial = Σ_j (−a_j/a0) p_{n+1−j}(x + j dx) − w/a0. A history value of material that was
        # not yet wholly inside is taken as the stick ramp's extension −(T − j) w: the
        # difference then reaches back over the same smooth function in every element, whatever
        # the order, and in stick p = −T w exactly (Σ a_j = 0, Σ j a_j = −1), continuous as
        # the edge moves. Before the first step the material in the patch was at rest.
        hx = -wx / a0
        hy = -wy / a0
        for j, aj in enumerate(coef[1:], start=1):
            before = np.where(tau - j >= 0.5, 0.0, j - T)
            ext_x = before * wx
            ext_y = before * wy
            if j <= len(self._history):
                px_j, py_j, whole_j = self._history[j - 1]
                have = np.zeros(X.shape, dtype=bool)
                vx = np.zeros_like(X)
                vy = np.zeros_like(X)
                have[:, : nx - j] = whole_j[:, j:]
                vx[:, : nx - j] = px_j[:, j:]
                vy[:, : nx - j] = py_j[:, j:]
                ext_x = np.where(have, vx, ext_x)
                ext_y = np.where(have, vy, ext_y)
            hx = hx - (aj / a0) * ext_x
            hy = hy - (aj / a0) * ext_y
        g = self.friction * pn
        mag = np.hypot(hx, hy)
        slip = mag > g
        scale = np.where(slip, g / np.where(mag > 0.0, mag, 1.0), 1.0)
        scale[~inside] = 0.0
        px = hx * scale
        py = hy * scale
        sx = (a0 * L1) * (px - hx)
        sy = (a0 * L2) * (py - hy)
        sx[~inside] = 0.0
        sy[~inside] = 0.0
        self._history.insert(0, (px, py, whole))
        del self._history[len(coef) - 1 :]
        self._steps += 1
        n_in = int(inside.sum())
        return FastsimStep(
            hertz=hertz,
            pressure_Pa=pn,
            traction_x_Pa=px,
            traction_y_Pa=py,
            slip_x_m=sx,
            slip_y_m=sy,
            force_x_N=float(px.sum() * dA),
            force_y_N=float(py.sum() * dA),
            spin_moment_Nm=float((X * py - Y * px).sum() * dA),
            slip_fraction=float(np.count_nonzero(slip & inside) / n_in) if n_in else 0.0,
        )
