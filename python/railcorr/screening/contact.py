"""The linearised non-steady contact of one wheel, measured on railcorr's own transient contact
(docs/screening.md §4).

About the operating point (N̄, ξ̄, η̄, φ̄) of a rail, the contact of the time domain — Kalker's
variational theory (:class:`~railcorr.interaction.contacts.KalkerWheel`, ``TransientRolling``)
or Hertz + non-steady FASTSIM (:class:`~railcorr.interaction.contacts.HertzFastsimWheel`) — is
rolled one step per element side over a cyclic rail of length L_run while one input varies as
a sum of small sinusoids on the lines k_m = 2πm/L_run (odd m, random phases: a multisine whose
second-order products fall on even lines, away from the ones read):

* ``N``: the normal force (force-controlled steps),
* ``xi``, ``eta``: the longitudinal and lateral creepages,
* ``r`` (Kalker only): the rail height under the patch, at fixed normal force — what the
  roughness does beyond changing the load (the non-Hertzian patch and its shift over the
  corrugation; Hertz's model sees the rail only at the centre, through the load).

After a warm-up the contact's answer is periodic; one lap gives per line the Fourier
coefficient of F_x, F_y, the approach δ and the centre-line wear that the lap lays on the rail
(Archard, eq 18, mapped by the time domain's own interpolation, eq 19). Their ratios to the
input's coefficient are the transfer functions (eqs S11–S12)

    ΔF = T_N ΔN + T_ξ Δξ + T_η Δη + T_r r̂,   ŵ = W_N ΔN + W_ξ Δξ + W_η Δη + W_r r̂,
    Δδ = C_N ΔN + C_r r̂,

functions of the wavelength only (the contact has no inertia: distance is its time), so one
set serves every speed. They are cached on disk (:mod:`railcorr.screening.cache`), keyed by
everything they depend on.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.interpolate import PchipInterpolator

from railcorr.contact.fastsim import HertzNormal
from railcorr.errors import ConfigError
from railcorr.interaction.contacts import HertzFastsimWheel, KalkerWheel
from railcorr.surface import RailSurface
from railcorr.wear.mapping import GridToRail, LatticeToRail, RailWear

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]

#: The inputs of the linearised contact, in the order of the transfer arrays' last axis.
INPUTS = ("N", "xi", "eta", "r")
#: Its outputs: the longitudinal and lateral creep forces on the wheel.
OUTPUTS = ("force_x", "force_y")
#: Version of the measurement (bump when the runs change: old cache entries are then unused).
METHOD = "railcorr.screening.contact/1"
#: Length of the cyclic rail the harmonic runs roll over, m: its lines reach λ = L_run/1.
RUN_LENGTH_M = 2.0
#: Steps rolled after the pre-roll before the lap is read (the transient start decays ×10 per
#: patch length, 2a ≈ 15 mm on the paper's case: 200 mm leave < 1e-12).
WARM_UP_M = 0.2
#: Amplitude of each line, relative to the input's scale (N̄; max(|ξ̄|, 1e-3); δ̄ for the rail).
LINE_AMPLITUDE = 1.5e-4
#: Spacing of the lines: relative in ka up to ka = 2, then at most 0.2 in ka.
LINE_RATIO = 1.1
LINE_DKA = 0.2


@dataclass(frozen=True)
class OperatingPoint:
    """The steady state a wheel's contact is linearised about (per rail)."""

    normal_force_N: float
    creepage_x: float
    creepage_y: float
    spin_per_m: float

    def rounded(self) -> OperatingPoint:
        """To 6 significant digits (the cache key: round-off must not miss the cache)."""

        def r(x: float) -> float:
            return float(f"{x:.6g}")

        return OperatingPoint(
            r(self.normal_force_N), r(self.creepage_x), r(self.creepage_y), r(self.spin_per_m)
        )


@dataclass(frozen=True, eq=False)
class ContactTransfer:
    """The measured transfer functions of one wheel's contact (module docs).

    ``wavelength_m`` (n,) the lines (descending); ``force`` (n, 2, 4): F_x, F_y per unit of
    each input (N, ξ, η, r); ``wear`` (n, 4): centre-line wear per passage per unit input;
    ``approach`` (n, 4): Δδ per unit input (C_N in column 0, C_r in column 3); a row of the
    inputs not excited (``r`` for FASTSIM) holds the model's exact value (Hertz sees the rail at
    the centre only: C_r = −1, T_r = W_r = 0). ``semi_axis_x_m`` a of the operating load;
    ``mean_force_x_N``, ``mean_force_y_N``, ``mean_wear_m`` the operating point's own values.
    """

    model: str
    operating_point: OperatingPoint
    wavelength_m: FloatArray
    force: ComplexArray
    wear: ComplexArray
    approach: ComplexArray
    semi_axis_x_m: float
    mean_force_x_N: float
    mean_force_y_N: float
    mean_wear_m: float
    run_length_m: float

    def to_arrays(self) -> dict[str, Any]:
        """The content as named arrays (the cache file)."""
        op = self.operating_point
        return {
            "model": np.array(self.model),
            "operating_point": np.array(
                [op.normal_force_N, op.creepage_x, op.creepage_y, op.spin_per_m]
            ),
            "wavelength_m": self.wavelength_m,
            "force": self.force,
            "wear": self.wear,
            "approach": self.approach,
            "scalars": np.array(
                [
                    self.semi_axis_x_m,
                    self.mean_force_x_N,
                    self.mean_force_y_N,
                    self.mean_wear_m,
                    self.run_length_m,
                ]
            ),
        }

    @classmethod
    def from_arrays(cls, a: dict[str, Any]) -> ContactTransfer:
        op = [float(x) for x in a["operating_point"]]
        sc = [float(x) for x in a["scalars"]]
        return cls(
            model=str(a["model"]),
            operating_point=OperatingPoint(*op),
            wavelength_m=np.asarray(a["wavelength_m"], dtype=float),
            force=np.asarray(a["force"], dtype=complex),
            wear=np.asarray(a["wear"], dtype=complex),
            approach=np.asarray(a["approach"], dtype=complex),
            semi_axis_x_m=sc[0],
            mean_force_x_N=sc[1],
            mean_force_y_N=sc[2],
            mean_wear_m=sc[3],
            run_length_m=sc[4],
        )

    def at(self, wavelength_m: FloatArray) -> tuple[ComplexArray, ComplexArray, ComplexArray]:
        """(force (n, 2, 4), wear (n, 4), approach (n, 4)) at the wavelengths, interpolated
        between the lines (PCHIP in ln λ on the real and imaginary parts)."""
        lam = np.atleast_1d(np.asarray(wavelength_m, dtype=float))
        lo, hi = float(self.wavelength_m.min()), float(self.wavelength_m.max())
        if np.any(lam < lo * (1 - 1e-9)) or np.any(lam > hi * (1 + 1e-9)):
            raise ConfigError(
                "wavelength_m",
                f"the contact's transfer functions were measured on {lo * 1e3:.3g}–"
                f"{hi * 1e3:.4g} mm; asked for {lam.min() * 1e3:.3g}–{lam.max() * 1e3:.4g} mm",
            )
        order = np.argsort(self.wavelength_m)
        x = np.log(self.wavelength_m[order])
        xq = np.log(np.clip(lam, lo, hi))

        def interp(y: ComplexArray) -> ComplexArray:
            yy = y[order]
            re = PchipInterpolator(x, yy.real, axis=0)(xq)
            im = PchipInterpolator(x, yy.imag, axis=0)(xq)
            return np.asarray(re + 1j * im)

        return interp(self.force), interp(self.wear), interp(self.approach)


def line_numbers(
    run_steps: int, step_m: float, shortest_m: float, semi_axis_m: float
) -> FloatArray:
    """Odd line numbers m of the multisine (λ = L_run/m ≥ ``shortest_m``), spaced by
    LINE_RATIO in ka up to ka = 2 and by at most LINE_DKA beyond."""
    L = run_steps * step_m
    m_max = math.floor(L / shortest_m)
    out: list[int] = []
    m = 1
    while m <= m_max:
        out.append(m)
        ka = 2.0 * math.pi * m / L * semi_axis_m
        dka = min(ka * (LINE_RATIO - 1.0), LINE_DKA)
        nxt = m + max(2, round(dka / (2.0 * math.pi / L * semi_axis_m)))
        m = nxt + (1 - nxt % 2)  # odd
    if not out or L / out[-1] > shortest_m * (1 + 1e-9):  # reach the shortest asked
        last = math.ceil(L / shortest_m)
        out.append(last + (1 - last % 2))
    return np.array(out, dtype=np.int64)


def _wheel(case: Any, normal_force_N: float) -> KalkerWheel | HertzFastsimWheel:
    c = case.contact
    if c.model == "kalker":
        return KalkerWheel(c, normal_force_N, case.wear)
    return HertzFastsimWheel(c, normal_force_N, case.wear, case.step_m)


def measure_contact(
    case: Any,
    op: OperatingPoint,
    shortest_m: float,
    *,
    run_length_m: float = RUN_LENGTH_M,
    amplitude: float = LINE_AMPLITUDE,
    seed: int = 0,
) -> ContactTransfer:
    """Harmonic runs of the case's contact at ``op`` (module docs): one run per input."""
    model = case.contact.model
    step = case.step_m
    nodes = case.rails.nodes_per_element if model == "kalker" else 0
    spacing = case.rail_spacing_m
    P = round(run_length_m / step)
    L = P * step
    hz = HertzNormal(case.contact.geometry, case.contact.material).state(op.normal_force_N)
    a = hz.semi_axis_x_m
    m = line_numbers(P, step, shortest_m, a)
    lam = L / m
    n_in = 4 if model == "kalker" else 3
    y = np.asarray(case.rails.lateral_nodes_m, dtype=float)
    j0 = int(np.argmin(np.abs(y)))
    nx = round(L / spacing)
    x_rail = np.arange(nx) * spacing
    rng = np.random.default_rng(seed)
    scales = (
        op.normal_force_N,
        max(abs(op.creepage_x), 1e-3),
        max(abs(op.creepage_x), 1e-3),
        hz.approach_m,
    )
    force = np.zeros((m.size, 2, 4), dtype=complex)
    wear = np.zeros((m.size, 4), dtype=complex)
    appr = np.zeros((m.size, 4), dtype=complex)
    n_warm = round(WARM_UP_M / step)
    means = (0.0, 0.0, 0.0)
    for i_in in range(n_in):
        phases = rng.uniform(0.0, 2.0 * math.pi, m.size)
        eps = amplitude * scales[i_in]
        coef = eps * np.exp(1j * phases)  # the input's Fourier coefficients at the lines

        def signal(x: FloatArray, coef: ComplexArray = coef) -> FloatArray:
            return np.asarray(np.real(np.exp(2j * math.pi * np.outer(x, m) / L) @ coef))

        z = signal(x_rail) if INPUTS[i_in] == "r" else np.zeros(nx)
        surface = RailSurface.from_profile(z, L, y)
        wheel = _wheel(case, op.normal_force_N)
        wheel.attach(surface)
        if isinstance(wheel, KalkerWheel):
            mapper: LatticeToRail | GridToRail = LatticeToRail(wheel.mesh, spacing, y)
        else:
            g = wheel.grid
            mapper = GridToRail(g.x_m, g.y_m, g.element_area_m2, spacing, y)
        worn = RailWear(y.size, nx)
        # pre-roll on the spot to the steady tractions, as the time domain's start does
        n_pre = math.ceil(4.0 * 2.0 * a / step) + 1
        for _ in range(n_pre):
            wheel.step(
                0,
                0.0,
                approach_m=None,
                normal_force_N=op.normal_force_N,
                creepage_x=op.creepage_x,
                creepage_y=op.creepage_y,
                spin_per_m=op.spin_per_m,
                want_wear=False,
            )
        n_total = n_warm + P
        x_steps = (np.arange(1, n_total + 1) * step) % L
        u = signal(x_steps)
        rec = np.zeros((3, P))
        for k in range(n_total):
            ic = ((k + 1) * nodes) % nx if nodes else 0
            x_c = float(x_steps[k])
            du = [0.0, 0.0, 0.0]
            if i_in < 3:
                du[i_in] = float(u[k])
            record = k >= n_warm
            o = wheel.step(
                ic,
                x_c,
                approach_m=None,
                normal_force_N=op.normal_force_N + du[0],
                creepage_x=op.creepage_x + du[1],
                creepage_y=op.creepage_y + du[2],
                spin_per_m=op.spin_per_m,
                want_wear=record,
            )
            if record:
                j = k - n_warm
                rec[:, j] = (o.force_x_N, o.force_y_N, o.approach_m)
                if o.wear_m is not None:
                    if isinstance(mapper, LatticeToRail):
                        mapper.add(worn, ic, o.wear_m)
                    else:
                        mapper.add(worn, x_c, o.wear_m)
        xr = x_steps[n_warm:]
        E = np.exp(-2j * math.pi * np.outer(m, xr) / L)  # (lines, P)
        F = (2.0 / P) * (E @ rec.T)  # (lines, 3)
        centre = worn.depth_m[j0]
        Ew = np.exp(-2j * math.pi * np.outer(m, x_rail) / L)
        Wc = (2.0 / nx) * (Ew @ centre)
        force[:, 0, i_in] = F[:, 0] / coef
        force[:, 1, i_in] = F[:, 1] / coef
        appr[:, i_in] = F[:, 2] / coef
        wear[:, i_in] = Wc / coef
        if i_in == 0:
            means = (float(rec[0].mean()), float(rec[1].mean()), float(centre.mean()))
    if n_in == 3:  # Hertz: the rail height enters the approach at the centre only
        appr[:, 3] = -1.0
    return ContactTransfer(
        model=model,
        operating_point=op,
        wavelength_m=lam,
        force=force,
        wear=wear,
        approach=appr,
        semi_axis_x_m=a,
        mean_force_x_N=means[0],
        mean_force_y_N=means[1],
        mean_wear_m=means[2],
        run_length_m=L,
    )
