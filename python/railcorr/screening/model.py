"""The linear corrugation model: railcorr's vehicle–track–contact–wear loop linearised about
steady rolling, per wavenumber (docs/screening.md).

Per rail r (wheel i = WHEEL_OF_RAIL[r]), speed V and wavenumber k = 2π/λ (ω = kV), with all
quantities complex amplitudes of e^{ikx} along the rail (x = Vt the contact's position):

* the structures (eqs S3, S8, S9): the wheel's contact point moves by u = H_u F and its
  material by the convective c = H_c F (both wheels, every direction, the forces of both
  contacts F); the rail deflects by w = α N and turns at ψ̇ = β N under the moving contacts;
* the normal contact (eq S13): the approach δ_r = −u_z,r − w_r equals C_N ΔN_r + C_r r̂_r,
  i.e. ΔN_r = k_N (δ_r + f r̂_r) with k_N = 1/C_N and the contact filter f = −C_r;
* the creepages (eq S14), formed as the time domain forms them over a step of length l:
  ξ_r = D u_x,r + A (c_x,r − h ψ̇_r)/V, η_r = D u_y,r + A c_y,r/V, with D = B (1 − z)/l and
  A = B (1 + z)/2, z = e^{−ikl}, B = Σᵢ βᵢ z^{i−1} the weights of the step's increments in the
  rigid slip (the contact scheme's difference, :func:`railcorr.contact.schemes.increment_weights`;
  continuous time: D = ik, A = 1), the structures at the trapezoidal rule's s (eq S10);
* the tangential contact and the wear (eqs S11, S12), measured on railcorr's own transient
  contact (:mod:`railcorr.screening.contact`);
* per passage W = ŵ/r̂ and γ = ln|1 − W| (eq S1, Hempelmann & Knothe 1996), the wear phase
  arg W (±180° = wear in the troughs = growth, docs/conventions.md).

The six unknowns (ΔN, ΔF_x, ΔF_y on both rails) solve a 6 × 6 system per (V, k) for a unit
roughness on each rail (eq S15); ``excitation`` combines the two columns as the case's
irregularity does (the same profile on both rails: their sum; independent rails: the diagonal).
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from railcorr.case import Case
from railcorr.contact.schemes import increment_weights
from railcorr.errors import ConfigError
from railcorr.interaction.contacts import HertzFastsimWheel, KalkerWheel
from railcorr.interaction.vehicle import (
    WHEEL_OF_RAIL,
    WheelsetDynamics,
    flexible_wheelset,
    rigid_wheelset,
)
from railcorr.screening.cache import Cache, digest
from railcorr.screening.contact import (
    METHOD,
    RUN_LENGTH_M,
    ContactTransfer,
    OperatingPoint,
    measure_contact,
)
from railcorr.screening.track import MovingTrack, laplace
from railcorr.screening.wheelset import WheelsetReceptance, at_speed
from railcorr.track import CyclicTrack
from railcorr.wheelset import BuiltWheelset, build_wheelset

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]

DISCRETISATIONS = ("time-domain", "continuous")
#: Speed at which the flexible wheelset is built before being moved to the screened speeds.
REFERENCE_SPEED_KMH = 100.0
EXCITATIONS = ("case", "same", "independent")
#: Sleeper harmonics of the bay's load cycle (eq S17): λ = d/n for n = 1…5.
LOAD_CYCLE_HARMONICS = 5
#: The parts the wear at the corrugation is split into (docs/screening.md §6).
WEAR_TERMS = (
    "normal",
    "creepage_wheel",
    "creepage_convective",
    "creepage_rail",
    "lateral",
    "patch",
)


@dataclass(frozen=True)
class Terms:
    """Which couplings the linear model keeps (all by default; switch one off to see what it
    does): ``wheel_longitudinal`` the rate of the wheel's Eulerian displacement in the
    creepages, ``convective`` the wheel's convective velocity ΩΦ_θ q, ``rail_rotation`` the rail
    surface's motion h ψ̇, ``lateral`` the lateral creepage loop, ``patch`` Kalker's direct
    response to the rail under the patch at fixed load (T_r, W_r), ``tangential_forces`` the
    creep forces acting on the wheelset."""

    wheel_longitudinal: bool = True
    convective: bool = True
    rail_rotation: bool = True
    lateral: bool = True
    patch: bool = True
    tangential_forces: bool = True


@dataclass(frozen=True)
class ScreenSettings:
    """How the linear model is evaluated.

    ``discretisation``: "time-domain" forms creepages and structural responses as the time
    domain's step does (eqs S10, S14; the witness of `railcorr run`), "continuous" in continuous
    time. ``excitation``: "case" (from ``[irregularity] same_on_both_rails``), "same" (one
    profile on both rails, in phase) or "independent" (each rail's own roughness).
    ``band_subpoints``: wavelengths per 1/24-octave band (log-spaced; the band's γ is the
    energetic mean ½ ln⟨|1 − W|²⟩, its transfer functions the mean). ``bay_position_m``: None
    for the bay-averaged moving track (eq S8), or a position in the bay whose stationary
    receptance replaces α (the sensitivity to where in the bay the wheel is).
    ``bay_loads``: loads the contact is measured at across the bay's sleeper-periodic load
    cycle (eq S17: its transfer functions averaged over the cycle, docs/screening.md §10);
    1 = the mean load only.
    """

    discretisation: str = "time-domain"
    excitation: str = "case"
    band_subpoints: int = 4
    bay_position_m: float | None = None
    bay_loads: int = 9
    terms: Terms = field(default_factory=Terms)

    def __post_init__(self) -> None:
        if self.discretisation not in DISCRETISATIONS:
            raise ConfigError(
                "discretisation", f"must be one of {DISCRETISATIONS}, got {self.discretisation!r}"
            )
        if self.excitation not in EXCITATIONS:
            raise ConfigError(
                "excitation", f"must be one of {EXCITATIONS}, got {self.excitation!r}"
            )
        if not (isinstance(self.bay_loads, int) and 1 <= self.bay_loads <= 33):
            raise ConfigError("bay_loads", f"must be an integer in 1..33, got {self.bay_loads!r}")
        if not (isinstance(self.band_subpoints, int) and 1 <= self.band_subpoints <= 32):
            raise ConfigError(
                "band_subpoints", f"must be an integer in 1..32, got {self.band_subpoints!r}"
            )


@dataclass(frozen=True, eq=False)
class Transfer:
    """Every transfer function at (speed, rail, wavelength), per unit roughness r̂ combined as
    the excitation says (complex; see :func:`Screen.transfer`)."""

    speed_kmh: FloatArray
    wavelength_m: FloatArray
    wear: ComplexArray  # W = ŵ/r̂ per passage
    normal_force: ComplexArray  # ΔN/r̂, N/m
    force_x: ComplexArray  # ΔF_x/r̂, N/m
    force_y: ComplexArray
    creepage_x: ComplexArray  # Δξ/r̂, 1/m
    creepage_y: ComplexArray
    contact_filter: ComplexArray  # f (the roughness the normal contact sees per r̂)
    normal_stiffness: ComplexArray  # k_N, N/m
    tangential_per_normal: ComplexArray  # T_N = ∂F_x/∂N of the contact (non-steady)
    tangential_per_creepage: ComplexArray  # T_ξ, N
    wear_per_normal: ComplexArray  # W_N, m/N
    wear_per_creepage: ComplexArray  # W_ξ, m
    wear_terms: ComplexArray  # (speed, rail, wavelength, term) parts of W (WEAR_TERMS)


def growth_rate(W: ComplexArray, axis: int | None = None) -> FloatArray:
    """γ = ln|1 − W| per passage (eq S1); over ``axis`` the energetic mean ½ ln⟨|1 − W|²⟩ (a flat
    roughness density across a band). Computed as ½ log1p(−2 Re W + |W|²): W is ~1e-6."""
    z = np.asarray(W, dtype=complex)
    q = -2.0 * z.real + np.abs(z) ** 2
    if axis is not None:
        q = np.mean(q, axis=axis)
    return np.asarray(0.5 * np.log1p(q))


class Screen:
    """The models of a case built once — the cyclic track, the wheelset's modes, the contacts'
    transfer functions at each rail's operating point — for :meth:`transfer` at any speeds and
    wavelengths (module docs)."""

    def __init__(
        self,
        case: Case,
        speeds_kmh: FloatArray,
        *,
        settings: ScreenSettings | None = None,
        cache: Cache | None = None,
        wheelset: BuiltWheelset | None = None,
        shortest_m: float = 0.003,
        contact_run_length_m: float = RUN_LENGTH_M,
        progress: bool = False,
    ) -> None:
        self.case = case
        self.settings = settings if settings is not None else ScreenSettings()
        self.cache = cache if cache is not None else Cache()
        sp = np.atleast_1d(np.asarray(speeds_kmh, dtype=float))
        if sp.size == 0 or not np.all(np.isfinite(sp)) or np.any(sp <= 0.0):
            raise ConfigError("--speed-kmh", f"speeds must be finite and > 0 km/h, got {sp!r}")
        self.speeds_kmh = sp
        self.timings_s: dict[str, float] = {}
        t0 = time.perf_counter()
        self.track = CyclicTrack(case.track)
        self.moving_track = MovingTrack(self.track)
        self.timings_s["track"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        self.built_wheelset = self._wheelset(wheelset, progress)
        self.timings_s["wheelset_modes"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        self.wheelsets = self._dynamics(sp)
        # the decomposition checked against direct solves at the first speed (the matrices move
        # smoothly with Ω: the same eigenvector conditioning at every speed)
        self.receptances = [self._receptance(i) for i in range(sp.size)]
        self.timings_s["wheelset_receptance"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        self._mean_forces: FloatArray | None = None
        self.operating_points = [self._operating_point(i) for i in range(sp.size)]
        self.timings_s["operating_point"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        d = self.track.params.sleeper_spacing_m
        if self.settings.bay_loads > 1:  # the cycle's harmonics λ = d/n, n = 1…5 (eq S17)
            contact_run_length_m = max(contact_run_length_m, 1.05 * d)
            shortest_m = min(shortest_m, 0.99 * d / LOAD_CYCLE_HARMONICS)
        self._shortest_m, self._run_length_m = shortest_m, contact_run_length_m
        self.contacts = [
            self._contact(r, shortest_m, contact_run_length_m, progress) for r in (0, 1)
        ]
        # the contact at the bay's loads (eq S17): a grid of loads per rail, weights per speed
        self.load_cycles: FloatArray | None = None
        self.contact_grid: list[list[ContactTransfer]] = [[ct] for ct in self.contacts]
        self.load_weights = np.ones((sp.size, 2, 1))
        if self.settings.bay_loads > 1:
            self.load_cycles = self._load_cycles()
            self._bay_contacts(progress)
        self.timings_s["contact"] = time.perf_counter() - t0

    # ------------------------------------------------------------------ the models
    def _wheelset(self, given: BuiltWheelset | None, progress: bool) -> BuiltWheelset | None:
        if self.case.vehicle.wheelset != "flexible":
            return None
        if given is not None:
            return given
        key = digest({"wheelset": self.case.wheelset.to_dict(), "kind": "BuiltWheelset/1"})
        built = self.cache.load_object("wheelset", key)
        if isinstance(built, BuiltWheelset):
            return built
        built = build_wheelset(self.case.wheelset, progress=progress or None)
        self.cache.save_object("wheelset", key, built)
        return built

    def _receptance(self, i: int) -> WheelsetReceptance:
        """The wheelset's receptance at speed i; the flexible wheelset's eigen-decomposition is
        cached per speed (0.7 s each on the loaded VM: most of a warm screen otherwise)."""
        ws = self.wheelsets[i]
        if self.built_wheelset is None:
            return WheelsetReceptance(ws, check=i == 0)
        key = digest(
            {
                "kind": "WheelsetReceptance/1",
                "wheelset": self.case.wheelset.to_dict(),
                "vehicle": replace(self.case.vehicle, speed_kmh=REFERENCE_SPEED_KMH).to_dict(),
                "speed_kmh": float(self.speeds_kmh[i]),
            }
        )
        got = self.cache.load_object("wheelset_receptance", key)
        if isinstance(got, WheelsetReceptance):
            return got
        rec = WheelsetReceptance(ws, check=True)
        self.cache.save_object("wheelset_receptance", key, rec)
        return rec

    def _dynamics(self, speeds_kmh: FloatArray) -> list[WheelsetDynamics]:
        b = self.built_wheelset
        if b is None:
            veh = replace(self.case.vehicle, speed_kmh=float(speeds_kmh[0]))
            cy, _, _ = self.case.wheelset.positions()
            return [
                rigid_wheelset(veh, (-cy, cy), self.case.wheelset.rolling_radius)
                for _ in speeds_kmh
            ]
        # the time domain's own flexible wheelset at a reference speed (cached: building it
        # integrates the finite-element mass, seconds), moved to each speed (eq 3's Ω terms)
        veh = replace(self.case.vehicle, speed_kmh=REFERENCE_SPEED_KMH)
        key = digest(
            {
                "kind": "WheelsetDynamics/1",
                "wheelset": self.case.wheelset.to_dict(),
                "vehicle": veh.to_dict(),
            }
        )
        ref = self.cache.load_object("wheelset_dynamics", key)
        if not isinstance(ref, WheelsetDynamics):
            ref = flexible_wheelset(b, veh)
            self.cache.save_object("wheelset_dynamics", key, ref)
        return [at_speed(ref, b.model, REFERENCE_SPEED_KMH, float(v)) for v in speeds_kmh]

    def _steady_forces(self, normal_N: FloatArray, xi: FloatArray, eta: FloatArray) -> FloatArray:
        """Steady creep forces (2 rails × F_x, F_y) of the case's own contact, pre-rolled."""
        c = self.case
        out = np.zeros((2, 2))
        for r in (0, 1):
            N = float(normal_N[r])
            wheel: KalkerWheel | HertzFastsimWheel
            if c.contact.model == "kalker":
                wheel = KalkerWheel(c.contact, N, c.wear)
            else:
                wheel = HertzFastsimWheel(c.contact, N, c.wear, c.step_m)
            from railcorr.surface import RailSurface

            wheel.attach(RailSurface.flat(1.0, c.rail_spacing_m, c.rails.lateral_nodes_m))
            a = wheel.semi_axis_x_m(N)
            o = None
            for _ in range(math.ceil(8.0 * a / c.step_m) + 1):
                o = wheel.step(
                    0,
                    0.0,
                    approach_m=None,
                    normal_force_N=N,
                    creepage_x=float(xi[r]),
                    creepage_y=float(eta[r]),
                    spin_per_m=c.rails.spin_per_m[r],
                    want_wear=False,
                )
            assert o is not None
            out[r] = (o.force_x_N, o.force_y_N)
        return out

    def _operating_point(self, i: int) -> list[OperatingPoint]:
        """Each rail's steady rolling state at speed i (eq S16): the mean load, and the mean
        creepages with the static parts the time domain adds to the prescribed ones — the
        wheel's convective velocity of its static deformation and the rail-bending term
        −h ψ̇/V of the moving static loads."""
        c = self.case
        ws = self.wheelsets[i]
        V = float(self.speeds_kmh[i]) / 3.6
        rails = c.rails
        xi = np.array(rails.mean_creepage_x, dtype=float)
        eta = np.array(rails.mean_creepage_y, dtype=float)
        N = ws.static_normal_forces(np.zeros(6))[list(WHEEL_OF_RAIL)]
        tr = self.moving_track.receptance(np.array([2.0 * math.pi * 1e-3]), V)
        psi = np.real(tr.psi_dot[0])  # (2, 2): the moving static loads' rotation rate
        h = c.track.rail_head_height_m
        xi_op, eta_op = xi.copy(), eta.copy()
        for it in range(2):
            # the steady creep forces of the first speed's operating point serve every speed:
            # they move the static deformation (and so the creepages) at second order only
            if self._mean_forces is None or (i == 0 and it == 1):
                self._mean_forces = self._steady_forces(N, xi_op, eta_op)
            F = self._mean_forces
            F6 = np.zeros(6)
            for r in (0, 1):
                j = WHEEL_OF_RAIL[r]
                F6[3 * j : 3 * j + 2] = F[r]
            N = ws.static_normal_forces(F6)[list(WHEEL_OF_RAIL)]
            for r in (0, 1):
                F6[3 * WHEEL_OF_RAIL[r] + 2] = N[r]
            q = ws.static_state(F6, np.zeros(2))
            conv = ws.Phi_conv @ q / V
            for r in (0, 1):
                j = WHEEL_OF_RAIL[r]
                xi_op[r] = xi[r] + conv[3 * j] - h * float(psi[r] @ N) / V  # eq S16
                eta_op[r] = eta[r] + conv[3 * j + 1]
        return [
            OperatingPoint(float(N[r]), float(xi_op[r]), float(eta_op[r]), rails.spin_per_m[r])
            for r in (0, 1)
        ]

    def _contact(
        self,
        r: int,
        shortest_m: float,
        run_length_m: float,
        progress: bool,
        normal_force_N: float | None = None,
    ) -> ContactTransfer:
        ops = [o[r] for o in self.operating_points]
        mean_N = float(np.mean([o.normal_force_N for o in ops]))
        op = OperatingPoint(
            mean_N if normal_force_N is None else float(normal_force_N),
            float(np.mean([o.creepage_x for o in ops])),
            float(np.mean([o.creepage_y for o in ops])),
            float(np.mean([o.spin_per_m for o in ops])),
        ).rounded()
        c = self.case
        inputs = {
            "method": METHOD,
            "contact": c.contact.to_dict(),
            "wear": c.wear.to_dict(),
            "step_m": c.step_m,
            "nodes_per_element": c.rails.nodes_per_element,
            "lateral_nodes_m": list(c.rails.lateral_nodes_m),
            "operating_point": [op.normal_force_N, op.creepage_x, op.creepage_y, op.spin_per_m],
            "shortest_m": shortest_m,
            "run_length_m": run_length_m,
        }
        key = digest(inputs)
        got = self.cache.load_arrays("contact", key)
        if got is not None:
            return ContactTransfer.from_arrays(got)
        if progress:
            print(
                f"railcorr: measuring rail {r}'s {c.contact.model} contact by harmonic runs "
                "(cached for the next screens)",
                file=sys.stderr,
            )
        ct = measure_contact(c, op, shortest_m, run_length_m=run_length_m)
        self.cache.save_arrays("contact", key, ct.to_arrays())
        return ct

    def _load_cycles(self, n_x: int = 48, n_harm: int = 0) -> FloatArray:
        """Each rail's normal force over a bay at each speed (speed, rail, n_x), eq S17: the
        moving static loads' deflection swing over the bay, N̄ (α₀(x) − ⟨α₀⟩) (the track's
        stationary receptance near 0 Hz, both rails loaded), is an equivalent roughness whose
        sleeper harmonics (λ = d/n) the loop turns into the load's swing. Checked against the
        time domain's own bay profile (docs/screening.md §10)."""
        d = self.track.params.sleeper_spacing_m
        xs = (np.arange(n_x) + 0.5) / n_x * d
        ns = np.arange(1, (n_harm or LOAD_CYCLE_HARMONICS) + 1)
        # at λ = d/n exactly the harmonic n N_s of the moving track is static (Ω_p = 0), where
        # the rigid rail mode's term is singular: a relative 1e-4 off
        lam = d / ns * (1.0 + 1e-4)
        saved = self.load_weights if hasattr(self, "load_weights") else None
        self.load_weights = np.ones((self.speeds_kmh.size, 2, 1))
        self.contact_grid = [[ct] for ct in self.contacts]
        H = self.transfer(lam, _same=True).normal_force  # (speed, rail, n): ΔN per roughness
        if saved is not None:
            self.load_weights = saved
        out = np.empty((self.speeds_kmh.size, 2, n_x))
        for r in (0, 1):
            a0 = self.track.receptance(np.array([0.5]), xs, xs, load="symmetric", response_rail=r)
            a0 = np.real(np.diagonal(a0[0]))
            for iv, ops in enumerate(self.operating_points):
                Nbar = ops[r].normal_force_N
                req = -Nbar * (a0 - a0.mean())  # the deflection swing as a roughness
                c = 2.0 * np.fft.rfft(req)[ns] / n_x
                phase = np.exp(2j * math.pi * np.outer(xs, ns) / d)
                out[iv, r] = Nbar + np.real(phase @ (c * H[iv, r]))  # eq S17
        return out

    def _bay_contacts(self, progress: bool) -> None:
        """The contact measured at ``bay_loads`` loads spanning every speed's cycle, and per
        speed the weights that average it over the cycle (linear in the load between the
        grid's loads: the transfer functions are not smooth in N on a discrete contact)."""
        assert self.load_cycles is not None
        K = self.settings.bay_loads
        self.contact_grid = []
        weights = np.zeros((self.speeds_kmh.size, 2, K))
        for r in (0, 1):
            lo = float(self.load_cycles[:, r].min())
            hi = float(self.load_cycles[:, r].max())
            if hi - lo < 1e-6 * hi:
                hi = lo * (1 + 1e-3)
            grid = np.linspace(lo, hi, K)
            self.contact_grid.append(
                [
                    self._contact(r, self._shortest_m, self._run_length_m, progress, float(n))
                    for n in grid
                ]
            )
            for iv in range(self.speeds_kmh.size):
                u = np.interp(self.load_cycles[iv, r], grid, np.arange(K))
                j = np.minimum(np.floor(u).astype(int), K - 2)
                t = u - j
                np.add.at(weights[iv, r], j, 1.0 - t)
                np.add.at(weights[iv, r], j + 1, t)
        self.load_weights = weights / weights.sum(axis=2, keepdims=True)

    # ------------------------------------------------------------------ the linear model
    def transfer(self, wavelength_m: FloatArray, *, _same: bool = False) -> Transfer:
        """Every transfer function at the speeds of the screen and ``wavelength_m`` (n,)."""
        lam = np.atleast_1d(np.asarray(wavelength_m, dtype=float))
        if not np.all(np.isfinite(lam)) or np.any(lam <= 0):
            raise ConfigError("wavelength_m", "must be finite and > 0")
        nv, n = self.speeds_kmh.size, lam.size
        shape = (nv, 2, n)
        out = {
            name: np.zeros(shape, dtype=complex)
            for name in (
                "wear",
                "normal_force",
                "force_x",
                "force_y",
                "creepage_x",
                "creepage_y",
                "contact_filter",
                "normal_stiffness",
                "tangential_per_normal",
                "tangential_per_creepage",
                "wear_per_normal",
                "wear_per_creepage",
            )
        }
        terms_out = np.zeros((*shape, len(WEAR_TERMS)), dtype=complex)
        grid = [[ct.at(lam) for ct in self.contact_grid[r]] for r in (0, 1)]
        for iv in range(nv):
            contact = [_weighted(grid[r], self.load_weights[iv, r]) for r in (0, 1)]
            res = self._solve(iv, lam, contact, same=_same)
            for name, val in res.items():
                if name == "wear_terms":
                    terms_out[iv] = val
                else:
                    out[name][iv] = val
        return Transfer(self.speeds_kmh, lam, wear_terms=terms_out, **out)

    def _excitation(self) -> str:
        ex = self.settings.excitation
        if ex == "case":
            return "same" if self.case.irregularity.same_on_both_rails else "independent"
        return ex

    def _solve(
        self,
        iv: int,
        lam: FloatArray,
        contact: list[tuple[ComplexArray, ComplexArray, ComplexArray]],
        *,
        same: bool = False,
    ) -> dict[str, ComplexArray]:
        """The structures at speed iv and every wavelength, then :func:`solve_loop`."""
        st = self.settings
        c = self.case
        V = float(self.speeds_kmh[iv]) / 3.6
        k = 2.0 * math.pi / lam
        w = k * V
        n = lam.size
        if st.discretisation == "time-domain":
            l = c.step_m
            dt: float | None = l / V
            z = np.exp(-1j * k * l)
            # the increments' weights, the transport's own difference (increment_weights)
            B = sum(b * z**i for i, b in enumerate(increment_weights(c.contact.scheme)))
            Dop: ComplexArray = np.asarray(B * (1.0 - z) / l)  # eq S14: the step's difference
            Aop: ComplexArray = np.asarray(B * 0.5 * (1.0 + z))  # the step's mean of a velocity
        else:
            dt = None
            Dop = np.asarray(1j * k, dtype=complex)
            Aop = np.ones(n, dtype=complex)
        s = laplace(w, dt)
        Hu, Hc = self.receptances[iv].receptance(s)  # eq S3
        trk = self.moving_track.receptance(w, V, dt_s=dt)  # eqs S8, S9
        alpha = trk.alpha
        if st.bay_position_m is not None:
            alpha = self._stationary_alpha(w, st.bay_position_m)
        return solve_loop(
            Hu,
            Hc,
            alpha,
            trk.psi_dot,
            contact,
            Dop=Dop,
            Aop=Aop,
            speed_m_s=V,
            head_height_m=c.track.rail_head_height_m,
            terms=st.terms,
            excitation="same" if same else self._excitation(),
        )

    def _stationary_alpha(self, w: FloatArray, x_m: float) -> ComplexArray:
        """α at a fixed position of the bay (the stationary receptance, both rails)."""
        x = float(x_m) % self.track.params.sleeper_spacing_m
        f = w / (2.0 * math.pi)
        out = np.empty((w.size, 2, 2), dtype=complex)
        for rr in (0, 1):
            h = self.track.receptance(f, [x], [x], load="single", response_rail=rr)[:, 0, 0]
            out[:, rr, 0] = out[:, 1 - rr, 1] = h
        return out


def _weighted(
    at: list[tuple[ComplexArray, ComplexArray, ComplexArray]], w: FloatArray
) -> tuple[ComplexArray, ComplexArray, ComplexArray]:
    """The contact's arrays averaged with the weights ``w`` over the loads of the grid."""
    if len(at) == 1:
        return at[0]
    return (
        np.asarray(sum(wj * a[0] for wj, a in zip(w, at, strict=True))),
        np.asarray(sum(wj * a[1] for wj, a in zip(w, at, strict=True))),
        np.asarray(sum(wj * a[2] for wj, a in zip(w, at, strict=True))),
    )


def solve_loop(
    Hu: ComplexArray,
    Hc: ComplexArray,
    alpha: ComplexArray,
    psi_dot: ComplexArray,
    contact: list[tuple[ComplexArray, ComplexArray, ComplexArray]],
    *,
    Dop: ComplexArray,
    Aop: ComplexArray,
    speed_m_s: float,
    head_height_m: float,
    terms: Terms | None = None,
    excitation: str = "same",
) -> dict[str, ComplexArray]:
    """The linear loop at n wavenumbers (eq S15): the structures (``Hu``, ``Hc`` (n, 6, 6) of
    the wheelset, ``alpha``, ``psi_dot`` (n, 2, 2) of the track), the contacts per rail
    (``contact[r]`` = (force (n, 2, 4), wear (n, 4), approach (n, 4)) of
    :meth:`ContactTransfer.at`), the step's difference ``Dop`` and mean ``Aop`` (n,) (eq S14).

    Unknowns X = [N0, N1, Fx0, Fx1, Fy0, Fy1] for a unit roughness on rail 0 and on rail 1;
    returns per rail (2, n) the combined (``excitation``) transfer functions."""
    T = terms if terms is not None else Terms()
    V, h = float(speed_m_s), float(head_height_m)
    n = Dop.size
    beta = psi_dot if T.rail_rotation else np.zeros_like(psi_dot)
    # X → wheelset forces F6 (x, y, z per contact index)
    P = np.zeros((6, 6))
    for r in (0, 1):
        i = WHEEL_OF_RAIL[r]
        P[3 * i + 2, r] = 1.0
        if T.tangential_forces:
            P[3 * i, 2 + r] = 1.0
            P[3 * i + 1, 4 + r] = 1.0
    Su = Hu @ P  # (n, 6, 6): wheel contact displacements per unknown
    Sc = Hc @ P
    E = np.zeros((n, 6, 6), dtype=complex)
    R = np.zeros((n, 6, 2), dtype=complex)
    zero = np.zeros((n, 6), dtype=complex)
    Xi_rows, Eta_rows, parts = [], [], []
    for r in (0, 1):
        i = WHEEL_OF_RAIL[r]
        force, wear, appr = contact[r]
        CN, Cr = appr[:, 0], appr[:, 3]
        # normal: C_N N_r + u_z + Σ α N = −C_r r̂_r (eq S13)
        E[:, r, :] = Su[:, 3 * i + 2, :]
        E[:, r, r] += CN
        E[:, r, 0:2] += alpha[:, r, :]
        R[:, r, r] = -Cr
        # creepages as rows over X (eq S14)
        xw = Dop[:, None] * Su[:, 3 * i, :] if T.wheel_longitudinal else zero
        xc = (Aop / V)[:, None] * Sc[:, 3 * i, :] if T.convective else zero
        xr = zero.copy()
        xr[:, 0:2] = -(Aop * h / V)[:, None] * beta[:, r, :]
        Xi = xw + xc + xr
        Eta = zero
        if T.lateral:
            Eta = Dop[:, None] * Su[:, 3 * i + 1, :]
            if T.convective:
                Eta = Eta + (Aop / V)[:, None] * Sc[:, 3 * i + 1, :]
        Xi_rows.append(Xi)
        Eta_rows.append(Eta)
        parts.append((xw, xc, xr))
        for d, row in ((0, 2 + r), (1, 4 + r)):
            TN, Txi, Teta, Tr = (force[:, d, j] for j in range(4))
            # F = T_N N + T_ξ ξ + T_η η + T_r r̂ (eq S11)
            E[:, row, :] = -Txi[:, None] * Xi - Teta[:, None] * Eta
            E[:, row, r] -= TN
            E[:, row, row] += 1.0
            if T.patch:
                R[:, row, r] = Tr
    X: ComplexArray = np.asarray(
        np.linalg.solve(E, R), dtype=complex
    )  # eq S15: (n, 6, 2) per unit roughness on rail 0, 1

    def combine(a: ComplexArray) -> ComplexArray:
        """(n, 2 rails, 2 roughness columns) → (2, n) by the excitation."""
        if excitation == "same":
            return np.asarray(a.sum(axis=2).T)
        return np.asarray(np.stack([a[:, 0, 0], a[:, 1, 1]]))

    Nr = X[:, 0:2, :]
    xi = np.stack([_rowdot(Xi_rows[r], X) for r in (0, 1)], axis=1)
    eta = np.stack([_rowdot(Eta_rows[r], X) for r in (0, 1)], axis=1)
    eye = np.eye(2)[None]
    term = np.zeros((n, 2, 2, len(WEAR_TERMS)), dtype=complex)
    for r in (0, 1):
        wear = contact[r][1]
        WN, Wxi, Weta, Wr = (wear[:, j] for j in range(4))
        xw, xc, xr = parts[r]
        # ŵ = W_N N + W_ξ ξ + W_η η + W_r r̂ (eq S12), split by where ξ comes from
        term[:, r, :, 0] = WN[:, None] * Nr[:, r, :]
        term[:, r, :, 1] = Wxi[:, None] * _rowdot(xw, X)
        term[:, r, :, 2] = Wxi[:, None] * _rowdot(xc, X)
        term[:, r, :, 3] = Wxi[:, None] * _rowdot(xr, X)
        term[:, r, :, 4] = Weta[:, None] * eta[:, r, :]
        if T.patch:
            term[:, r, :, 5] = Wr[:, None] * eye[:, r, :]
    res: dict[str, ComplexArray] = {
        "wear": combine(term.sum(axis=-1)),
        "wear_terms": np.stack([combine(term[..., j]) for j in range(len(WEAR_TERMS))], -1),
        "normal_force": combine(Nr),
        "force_x": combine(X[:, 2:4, :]),
        "force_y": combine(X[:, 4:6, :]),
        "creepage_x": combine(xi),
        "creepage_y": combine(eta),
    }
    for name, val in (
        ("contact_filter", [-contact[r][2][:, 3] for r in (0, 1)]),
        ("normal_stiffness", [1.0 / contact[r][2][:, 0] for r in (0, 1)]),
        ("tangential_per_normal", [contact[r][0][:, 0, 0] for r in (0, 1)]),
        ("tangential_per_creepage", [contact[r][0][:, 0, 1] for r in (0, 1)]),
        ("wear_per_normal", [contact[r][1][:, 0] for r in (0, 1)]),
        ("wear_per_creepage", [contact[r][1][:, 1] for r in (0, 1)]),
    ):
        res[name] = np.stack(val)
    return res


def _rowdot(row: ComplexArray, X: ComplexArray) -> ComplexArray:
    """Σ_k row[n, k] X[n, k, c] → (n, c)."""
    return np.asarray((row[:, None, :] @ X)[:, 0, :])
