"""Why the wear at a corrugation has the phase it has: the wear at f_c split into its parts.

One passage over a sinusoidal corrugation z(x) = Re(Ẑ e^{ikx}). The centre-line wear of the rail
is the sum over the steps t of the step's wear Δz_I(t) (eq 18) laid at x_c(t) + x_I (eq 19), so
its Fourier coefficient at the corrugation's line is exactly (docs/paper.md, "The mechanism")

    Ŵ = (2/n) Σ_t e^{−ik x_c(t)} P_t(k),   P_t(k) = Σ_I ω_I Δz_I(t) e^{−ik x_I},          (M1)

with ω_I the weight of node I on the rail's centre line (the lateral interpolation of the wear
mapping) and n the steps of the lap (one rail node per step). Writing P_t = V_t e^{−ik c_t} φ_t —
the step's amount V_t = Σ ω_I Δz_I, its centroid c_t and its shape φ_t — and linearising about the
lap's means V̄, c̄, φ̄ gives three parts of W = Ŵ/Ẑ (the placement is where the step lays its
wear, the amount how much):

    amount     (2/n) Σ_t e^{−ik x_c} (V_t − V̄) · e^{−ik c̄} φ̄ / Ẑ                          (M2)
    placement  (2/n) Σ_t e^{−ik x_c} V̄ (−ik)(c_t − c̄) · e^{−ik c̄} φ̄ / Ẑ                   (M3)
    shape      W − amount − placement (the change of the shape, and second order)        (M4)

Both are split further with the contact's own steady sensitivities of the amount and of the
centroid, ∂V/∂N, ∂V/∂ξ, ∂c/∂N, ∂c/∂ξ (steady rolling on a smooth rail at the lap's mean force and
creepage, central differences), into what the normal force and the creepage do quasi-statically
(the slip zone grows and shrinks), the non-steady rest of the amount, and the patch shift:

    normal     (∂V/∂N − ik V̄ ∂c/∂N) N̂ e^{−ik c̄} φ̄ / Ẑ                                     (M5)
    creepage   (∂V/∂ξ − ik V̄ ∂c/∂ξ) ξ̂ e^{−ik c̄} φ̄ / Ẑ                                     (M6)
    patch shift −ik V̄ ĉ_p e^{−ik c̄} φ̄ / Ẑ                                                (M7)
    non-steady amount + placement − normal − creepage − patch shift                      (M8)

with ĉ_p the line of the normal force's centroid: the shift of the patch over the corrugated
surface, which carries the whole wear distribution with it. The wheel touches a rail of height z
where (x − x_c)/R = z′, so the patch leads by s = R z′ (Ẑ·ikR) and lays the lap's mean wear denser
over the crests, W ≈ V̄ R k² (in phase: it wears the crests); Hertz's ellipse placed at the
contact centre cannot shift. The non-steady part is what the quasi-steady sensitivities leave:
the creep force's and the slip zone's lag behind the fluctuating force and creepage. The parts
sum to W exactly. The passage runs on the compiled loop, whose step hook carries the wear and
the pressure centroid (the Python reference loop gives the same parts to round-off).

The phase of every part is that of the growth report (:func:`railcorr.spectra.phase_at_wavelength`):
0° wear on the crests (decay), ±180° wear in the troughs (growth); γ ≈ −Re W per real passage.
"""

from __future__ import annotations

import cmath
import json
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from railcorr._io import write_atomic
from railcorr.case import Case
from railcorr.errors import ConfigError
from railcorr.interaction import Passage, initial_surfaces
from railcorr.interaction.contacts import ContactOutcome, HertzFastsimWheel, KalkerWheel
from railcorr.results import jsonable
from railcorr.surface import RailSurface

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]

#: The parts of W drawn head to tail in the phasor figure, in this order (they sum to W).
PARTS = ("normal", "creepage", "nonsteady", "patch_shift", "shape")
#: Relative step of the central differences of the steady sensitivities.
SENSITIVITY_STEP = 0.02
#: Patch lengths rolled to reach steady rolling in a sensitivity solve (×10 decay per length).
STEADY_PATCH_LENGTHS = 8.0


@dataclass(frozen=True)
class RailMechanism:
    """The wear at the corrugation's line on one rail, and its parts (all per unit Ẑ).

    ``total``, ``amount``, ``placement`` and the parts :data:`PARTS` (``normal``, ``creepage``,
    ``nonsteady``, ``patch_shift``, ``shape``; they sum to ``total``): wear per simulated passage
    per corrugation amplitude (–, complex);
    ``normal_force_N_m``, ``force_x_N_m``: N̂/Ẑ, F̂_x/Ẑ; ``creepage_per_m``: ξ̂/Ẑ;
    ``centroid_shift``: ĉ/Ẑ, the measured lead of the wear's centroid; ``pressure_shift``:
    ĉ_p/Ẑ, the normal force's, beside ``geometric_shift`` = ikR, the rigid wheel's contact
    point; ``mean_wear_m``: V̄, the
    centre-line wear of a step; ``dV_dN_m_N``, ``dV_dxi_m``, ``dc_dN_m_N``, ``dc_dxi_m``: the
    steady sensitivities; the ``mean_*`` fields the lap's means they were taken at.
    """

    rail: int
    wavelength_m: float
    frequency_Hz: float
    corrugation_m: complex
    total: complex
    amount: complex
    placement: complex
    normal: complex
    creepage: complex
    nonsteady: complex
    patch_shift: complex
    shape: complex
    normal_force_N_m: complex
    creepage_per_m: complex
    force_x_N_m: complex
    centroid_shift: complex
    pressure_shift: complex
    geometric_shift: complex
    mean_wear_m: float
    mean_centroid_m: float
    dV_dN_m_N: float
    dV_dxi_m: float
    dc_dN_m_N: float
    dc_dxi_m: float
    mean_normal_force_N: float
    mean_creepage_x: float
    mean_force_x_N: float

    @property
    def growth_rate(self) -> float:
        """γ per simulated passage of unit weight, ln|1 − W| (≈ −Re W)."""
        return math.log(abs(1.0 - self.total))

    def phase_deg(self, part: str = "total") -> float:
        """The part's phase against the corrugation, degrees in (−180, 180]."""
        return _deg(getattr(self, part))

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for k, val in asdict(self).items():
            if isinstance(val, complex):
                out[k] = {"abs": abs(val), "phase_deg": _deg(val), "re": val.real, "im": val.imag}
            else:
                out[k] = val
        out["growth_rate"] = self.growth_rate
        return out


@dataclass(frozen=True)
class MechanismResult:
    """The wear mechanism of one passage, both rails (module docs)."""

    case: Case
    rails: tuple[RailMechanism, RailMechanism]
    closure: tuple[float, float]  # |shape| / |total| per rail

    def to_dict(self) -> dict[str, Any]:
        return {
            "contact_model": self.case.contact.model,
            "speed_kmh": self.case.vehicle.speed_kmh,
            "wheelset": self.case.vehicle.wheelset,
            "rails": [r.to_dict() for r in self.rails],
            "shape_share": list(self.closure),
        }

    def save(self, path: str | Path) -> Path:
        doc = {"config_toml": self.case.to_toml(), **self.to_dict()}
        write_atomic(path, json.dumps(jsonable(doc), indent=2).encode())
        return Path(path)

    def plot(self, ax: Any = None) -> Any:
        """Phasor diagrams of W's parts, head to tail, one per rail (``ax``: two axes or None)."""
        from railcorr.study.figures import plot_mechanism

        return plot_mechanism(self, ax=ax)


# ------------------------------------------------------------------ the mathematics
def _deg(c: complex) -> float:
    d = math.degrees(cmath.phase(c))
    return 180.0 if d <= -180.0 else d


def line_coefficient(signal: FloatArray, position_m: FloatArray, wavelength_m: float) -> complex:
    """(2/n) Σ s_t e^{−ik x_t}: the amplitude of a real lap-periodic record at one line (the
    same normalisation as a profile's cosine amplitude)."""
    s = np.asarray(signal, dtype=float)
    if s.shape != np.shape(position_m):
        raise ConfigError("signal", f"has shape {s.shape}, the positions {np.shape(position_m)}")
    k = 2.0 * math.pi / wavelength_m
    return complex(2.0 / s.size * np.sum(s * np.exp(-1j * k * np.asarray(position_m))))


def decompose(
    amount_t: FloatArray,
    centroid_t: FloatArray,
    position_m: FloatArray,
    mean_filter: complex,
    wavelength_m: float,
    corrugation_m: complex,
) -> tuple[complex, complex]:
    """The amount (M2) and placement (M3) parts of W from the steps' centre-line wear amount
    V_t and centroid c_t; ``mean_filter`` = e^{−ik c̄} φ̄, the mean patch's transform per V̄."""
    k = 2.0 * math.pi / wavelength_m
    V = np.asarray(amount_t, dtype=float)
    c = np.asarray(centroid_t, dtype=float)
    amount = line_coefficient(V - V.mean(), position_m, wavelength_m) * mean_filter  # eq M2
    placement = (
        V.mean()
        * (-1j * k)
        * line_coefficient(c - c.mean(), position_m, wavelength_m)  # eq M3
        * mean_filter
    )
    return amount / corrugation_m, placement / corrugation_m


def centre_line_weights(x_m: FloatArray, y_m: FloatArray, row_spacing_m: float) -> FloatArray:
    """Weight of each contact point's wear on the rail's centre line: the lateral linear
    interpolation of the wear mapping (1 on y = 0, 0 beyond one row)."""
    return np.clip(1.0 - np.abs(np.asarray(y_m)) / row_spacing_m, 0.0, None) * np.ones_like(x_m)


# ------------------------------------------------------------------ the measurement
@dataclass
class _Collector:
    """Per step and rail: the centre-line wear amount, centroid and mean transform."""

    x: list[FloatArray]
    w: list[FloatArray]
    n: int
    k: float

    def __post_init__(self) -> None:
        self.V = np.zeros((2, self.n))
        self.C = np.zeros((2, self.n))
        self.Cp = np.zeros((2, self.n))
        self.P = np.zeros(2, dtype=complex)

    def __call__(self, j: int, ic: int, outs: tuple[ContactOutcome, ContactOutcome]) -> None:
        for r, o in enumerate(outs):
            assert o.wear_m is not None and o.pressure_centroid_m is not None
            self.Cp[r, j] = o.pressure_centroid_m
            wc = self.w[r] * np.asarray(o.wear_m).ravel()
            s = float(wc.sum())
            self.V[r, j] = s
            self.C[r, j] = float(wc @ self.x[r]) / s if s > 0.0 else 0.0
            self.P[r] += complex(np.sum(wc * np.exp(-1j * self.k * self.x[r])))


def _points(wheel: KalkerWheel | HertzFastsimWheel) -> tuple[FloatArray, FloatArray, float]:
    if isinstance(wheel, KalkerWheel):
        x, y = np.asarray(wheel.mesh.x), np.asarray(wheel.mesh.y)
        return x, y, math.sqrt(3.0) / 2.0 * wheel.settings.element_size_m
    g = wheel.grid
    X, Y = np.meshgrid(g.x_m, g.y_m)
    return X.ravel(), Y.ravel(), g.dy_m


def steady_centre_wear(
    wheel: KalkerWheel | HertzFastsimWheel,
    weights: FloatArray,
    surface: RailSurface,
    *,
    normal_force_N: float,
    creepage_x: float,
    creepage_y: float,
    spin_per_m: float,
    step_m: float,
) -> tuple[float, float, float]:
    """Steady rolling on a smooth ``surface``: the centre line's wear per step, its centroid
    along x (m) and F_x."""
    wheel.attach(surface)
    wheel.reset()
    n = math.ceil(STEADY_PATCH_LENGTHS * 2.0 * wheel.semi_axis_x_m(normal_force_N) / step_m) + 1
    o = None
    for _ in range(n):
        o = wheel.step(
            0,
            0.0,
            approach_m=None,
            normal_force_N=normal_force_N,
            creepage_x=creepage_x,
            creepage_y=creepage_y,
            spin_per_m=spin_per_m,
            want_wear=True,
        )
    assert o is not None and o.wear_m is not None
    wc = weights * np.asarray(o.wear_m).ravel()
    V = float(wc.sum())
    x = _points(wheel)[0]
    return V, float(wc @ x) / V if V > 0.0 else 0.0, o.force_x_N


def wear_mechanism(
    case: Case, *, passage: Passage | None = None, engine: str = "compiled"
) -> MechanismResult:
    """Run one passage of a sinusoid case and split its wear at f_c into parts (module docs);
    ``engine`` as in :meth:`railcorr.interaction.Passage.run`."""
    irr = case.irregularity
    if irr.kind != "sinusoid":
        raise ConfigError("irregularity.kind", f"the mechanism needs a sinusoid, got {irr.kind!r}")
    p = Passage(case) if passage is None else passage
    surfaces = initial_surfaces(case)
    L = case.track.length_m
    lam = L / max(1, round(L / irr.wavelength_m))
    k = 2.0 * math.pi / lam
    pts = [_points(w) for w in p.wheels]
    weights = [centre_line_weights(x, y, dy) for x, y, dy in pts]
    col = _Collector([x for x, _, _ in pts], weights, p.n_lap, k)
    res = p.run(surfaces, on_step=col, engine=engine)
    flat = tuple(
        RailSurface(L, np.zeros_like(s.z_m), s.y_m, {"origin": "smooth"}) for s in surfaces
    )
    rails = []
    closure = []
    V_kmh = case.vehicle.speed_kmh
    for r in (0, 1):
        z0 = surfaces[r].z_m[int(np.argmin(np.abs(surfaces[r].y_m)))]
        xg = np.arange(z0.size) * (L / z0.size)
        Z = line_coefficient(z0, xg, lam)
        W = line_coefficient(res.centre_line("wear_depth_m")[r], xg, lam) / Z
        V, C = col.V[r], col.C[r]
        Vbar = float(V.mean())
        mean_filter = complex(col.P[r] / p.n_lap / Vbar) if Vbar > 0 else 1.0 + 0j
        pos = res.position_m
        amount, placement = decompose(V, C, pos, mean_filter, lam, Z)
        N = res["normal_force_N"][r]
        xi = res["creepage_x"][r]
        Fx = res["force_x_N"][r]
        Nh = line_coefficient(N, pos, lam)
        xih = line_coefficient(xi, pos, lam)
        rails_cfg = case.rails
        sens = []
        for dN, dxi in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            sens.append(
                steady_centre_wear(
                    p.wheels[r],
                    weights[r],
                    flat[r],
                    normal_force_N=float(N.mean()) * (1 + SENSITIVITY_STEP * dN),
                    creepage_x=float(xi.mean()) * (1 + SENSITIVITY_STEP * dxi),
                    creepage_y=rails_cfg.mean_creepage_y[r],
                    spin_per_m=rails_cfg.spin_per_m[r],
                    step_m=case.step_m,
                )
            )
        hN = 2 * SENSITIVITY_STEP * float(N.mean())
        hxi = 2 * SENSITIVITY_STEP * float(xi.mean())
        dV_dN, dc_dN = (sens[0][0] - sens[1][0]) / hN, (sens[0][1] - sens[1][1]) / hN
        dV_dxi, dc_dxi = (sens[2][0] - sens[3][0]) / hxi, (sens[2][1] - sens[3][1]) / hxi
        f = mean_filter / Z
        ik = 1j * k
        normal = (dV_dN - ik * Vbar * dc_dN) * Nh * f  # eq M5
        creep = (dV_dxi - ik * Vbar * dc_dxi) * xih * f  # eq M6
        patch = -ik * Vbar * line_coefficient(col.Cp[r], pos, lam) * f  # eq M7
        nonsteady = amount + placement - normal - creep - patch  # eq M8
        shape = W - amount - placement  # eq M4
        rails.append(
            RailMechanism(
                rail=r,
                wavelength_m=lam,
                frequency_Hz=V_kmh / 3.6 / lam,
                corrugation_m=Z,
                total=W,
                amount=amount,
                placement=placement,
                normal=normal,
                creepage=creep,
                nonsteady=nonsteady,
                patch_shift=patch,
                shape=shape,
                normal_force_N_m=Nh / Z,
                creepage_per_m=xih / Z,
                force_x_N_m=line_coefficient(Fx, pos, lam) / Z,
                centroid_shift=line_coefficient(C, pos, lam) / Z,
                pressure_shift=line_coefficient(col.Cp[r], pos, lam) / Z,
                geometric_shift=1j * k * case.contact.geometry.curvature_radius_x_m,
                mean_wear_m=Vbar,
                mean_centroid_m=float(C.mean()),
                dV_dN_m_N=dV_dN,
                dV_dxi_m=dV_dxi,
                dc_dN_m_N=dc_dN,
                dc_dxi_m=dc_dxi,
                mean_normal_force_N=float(N.mean()),
                mean_creepage_x=float(xi.mean()),
                mean_force_x_N=float(Fx.mean()),
            )
        )
        closure.append(abs(shape) / abs(W) if W != 0 else math.nan)
    return MechanismResult(case, (rails[0], rails[1]), (closure[0], closure[1]))


def phasor_table(results: Sequence[tuple[str, MechanismResult]]) -> str:
    """A markdown table of every part's magnitude and phase, per result and rail."""
    head = "| case | rail | W | " + " | ".join(PARTS) + " | γ |\n"
    head += "|---" * (len(PARTS) + 4) + "|\n"
    rows = []
    for name, m in results:
        for rm in m.rails:
            cells = [f"{abs(getattr(rm, p)):.2e} ∠{rm.phase_deg(p):+.0f}°" for p in PARTS]
            rows.append(
                f"| {name} | {rm.rail} | {abs(rm.total):.2e} ∠{rm.phase_deg():+.0f}° | "
                + " | ".join(cells)
                + f" | {-rm.total.real:+.2e} |"
            )
    return head + "\n".join(rows) + "\n"
