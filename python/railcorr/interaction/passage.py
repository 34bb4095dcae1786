"""One wheelset passage over the cyclic track, both wheels, the contact solved in every step.

The heart of the tool (paper §2, §2.3, §4; docs/interaction.md). Per step of Δx along the track
(Δt = Δx/V; Δx = the contact element side for the Kalker model):

1. **Predict** both linear substructures by the trapezoidal rule without the new contact forces
   (track: :class:`TrackDynamics`; wheelset: :class:`WheelsetDynamics`), and their responses per
   unit contact force (the instantaneous compliances, including the track's residual
   flexibility under the load).
2. **Contact**: for each wheel the free approach δ₀ = −u_z,wheel − w_rail and the compliance c of
   its own normal force; the contact is solved with δ = δ₀ − c F_n, so force and structures
   agree within the step (not lagged). The creepages are the prescribed means plus the dynamic
   part, (Δu_wheel − Δu_rail)/Δx over the step: the wheel's material displacement at the fixed
   contact point (with the convective ΩΦ_θ q term) minus the rail surface's longitudinal motion
   h ψ (h the rail head height). The small coupling terms (the other wheel's force, the
   tangential forces' effect on the approach, every force's effect on the creepages) use forces
   extrapolated from the last two steps (their loop gain is measured, docs/interaction.md).
3. **Correct** both substructures with the actual contact forces.

Start: the static equilibrium of the whole system under the static loads with the steady
rolling tractions (the contacts pre-rolled on the spot), then ``run_in_m`` and one recorded lap.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from railcorr.contact.fastsim import FastsimGrid, HertzNormal, HertzState, TransientFastsim
from railcorr.contact.schemes import increment_weights
from railcorr.contact.theory import kalker_coefficients
from railcorr.errors import ConfigError, ConvergenceError, RailcorrError
from railcorr.interaction.contacts import ContactOutcome, HertzFastsimWheel, KalkerWheel
from railcorr.interaction.newmark import BlockPropagator, Newmark, block_propagator
from railcorr.interaction.results import PassageResult
from railcorr.interaction.track_dynamics import TrackDynamics
from railcorr.interaction.vehicle import (
    RAIL_OF_WHEEL,
    WHEEL_OF_RAIL,
    WheelsetDynamics,
    flexible_wheelset,
    rigid_wheelset,
)
from railcorr.surface import RailSurface
from railcorr.track import CyclicTrack
from railcorr.wear.mapping import GridToRail, LatticeToRail, RailWear
from railcorr.wheelset import BuiltWheelset, build_wheelset

if TYPE_CHECKING:
    from railcorr.case import Case
    from railcorr.contact.settings import ContactSettings

FloatArray = NDArray[np.float64]
Wheel = KalkerWheel | HertzFastsimWheel
#: Called after every recorded step with (record index, rail node of the centre, outcomes by
#: rail): the wear loop's hook (railcorr.wear).
StepHook = Callable[[int, int, tuple[ContactOutcome, ContactOutcome]], None]

#: Patch lengths (2a) rolled on the spot to reach the steady tractions before the run: the
#: transient start-up decays ×10 per patch length (docs/contact.md), so 4 give 1e-4.
PRE_ROLL_PATCH_LENGTHS = 4.0
#: Largest loop gain of the explicit step (:meth:`Passage._cross_gain`) accepted. Measured on a
#: smooth rail with the rigid and the default flexible wheelset (docs/interaction.md, "Low
#: speeds"): clean up to 1.5 (rigid) and 3.6 (flexible); the rigid wheelset diverges at 3.0,
#: the flexible one misses the loop's tolerance at 5.7.
MAX_EXPLICIT_GAIN = 2.0
#: ``run.coupling = "auto"`` takes the implicit step from this explicit loop gain on (where the
#: explicit step still agrees with it to 1e-4 of the creep force).
AUTO_IMPLICIT_GAIN = 1.0
#: The implicit step's bar: every contact force within this share of the static wheel load of
#: the structures' response to it (0.1 N on a 100 kN wheel), ...
COUPLING_TOLERANCE = 1e-6
#: ... in at most this many solves per wheel and step.
MAX_COUPLING_SOLVES = 40
#: Largest mismatch of approach and displacements after a step, per mean approach: ~1.5 % of
#: the normal force at that step.
LOOP_TOLERANCE = 1e-2
#: The variables recorded over (rail, step), in the passage file's order.
RECORDED = (
    "normal_force_N",
    "force_x_N",
    "force_y_N",
    "creepage_x",
    "creepage_y",
    "spin_per_m",
    "approach_m",
    "contact_area_m2",
    "rail_deflection_m",
    "wheel_displacement_m",
    "irregularity_m",
)


@dataclass(frozen=True)
class StaticState:
    """The start of a passage: forces on the wheels (by rail) and the substructures' states."""

    normal_force_N: FloatArray
    force_x_N: FloatArray
    force_y_N: FloatArray
    approach_m: FloatArray


class Passage:
    """The models of a case, built once and reused for every passage of a growth run."""

    def __init__(self, case: Case, *, wheelset: BuiltWheelset | None = None) -> None:
        t_build = time.perf_counter()
        self.case = case
        veh = case.vehicle
        self.speed_m_s = veh.speed_m_s
        self.dx_m = case.step_m
        self.dt_s = self.dx_m / self.speed_m_s
        self.track = CyclicTrack(case.track)
        self.length_m = self.track.length_m
        self.n_lap = round(self.length_m / self.dx_m)
        self.n_run_in = round(case.run.run_in_m / self.dx_m)
        if case.contact.model == "kalker":
            self.nodes_per_step = case.rails.nodes_per_element
        else:
            self.nodes_per_step = 0  # off the rail mesh: the centre height is interpolated
        # the wheelset
        self.built_wheelset: BuiltWheelset | None = None
        if veh.wheelset == "flexible":
            built = wheelset if wheelset is not None else build_wheelset(case.wheelset)
            self.built_wheelset = built
            self.wheelset: WheelsetDynamics = flexible_wheelset(built, veh)
        else:
            cy, _, _ = case.wheelset.positions()
            self.wheelset = rigid_wheelset(veh, (-cy, cy), case.wheelset.rolling_radius)
        self.use_wheelset(self.wheelset)
        self.track_dyn = TrackDynamics(self.track, self.dt_s, self.speed_m_s)
        # the contacts, sized for the static wheel load
        n_static = self.wheelset.static_normal_forces(np.zeros(6))
        self.wheels: list[Wheel] = []
        for r in (0, 1):
            n_r = float(n_static[WHEEL_OF_RAIL[r]])
            if case.contact.model == "kalker":
                self.wheels.append(KalkerWheel(case.contact, n_r, case.wear))
            else:
                self.wheels.append(HertzFastsimWheel(case.contact, n_r, case.wear, self.dx_m))
        self.rail_head_height_m = case.track.rail_head_height_m
        self._n_static = n_static
        self._set_coupling()
        self._mappers: dict[tuple[int, float, bytes], LatticeToRail | GridToRail] = {}
        #: Wall time (s) this passage's models took to build: the track, the wheelset (its
        #: finite-element build too unless one was given), the contacts; every result of the
        #: passage reports it (``PassageResult.build_time_s``).
        self.build_time_s = time.perf_counter() - t_build

    def _set_coupling(self) -> None:
        self.cross_gain = self._cross_gain(self._n_static)
        veh = self.case.vehicle
        choice = self.case.run.coupling
        if choice == "auto":
            choice = "implicit" if self.cross_gain > AUTO_IMPLICIT_GAIN else "explicit"
        #: "explicit" or "implicit": how this passage's steps couple the forces.
        self.coupling = choice
        if choice == "explicit" and self.cross_gain > MAX_EXPLICIT_GAIN:
            ratio = self.cross_gain / MAX_EXPLICIT_GAIN
            raise ConfigError(
                "run.coupling",
                f'"explicit" with run.step_m = {self.dx_m:g} m at vehicle.speed_kmh = '
                f"{veh.speed_kmh:g}: the forces the step takes from the previous steps (the "
                "wheels' creep damping, the other wheel's load) would feed back with a loop gain "
                f"of {self.cross_gain:.2f}, above {MAX_EXPLICIT_GAIN:g}, where the step diverges "
                "(docs/interaction.md, low speeds); the gain grows like Δx/V²: set "
                'run.coupling = "implicit" or "auto", shorten run.step_m to about '
                f"{0.9 * self.dx_m / ratio:.2g} m (contact.element_size_m for the Kalker model) "
                f"or run above about {1.1 * veh.speed_kmh * math.sqrt(ratio):.3g} km/h",
            )

    def _check_loop(self, res: PassageResult) -> PassageResult:
        """The contacts' approach against the structures' displacements after the step, per
        Hertz's static approach."""
        hz = HertzNormal(self.case.contact.geometry, self.case.contact.material)
        approach = hz.state(float(np.min(self._n_static))).approach_m  # Hertz, static load
        tol = LOOP_TOLERANCE * approach
        if res.loop_residual_m > tol:
            raise ConvergenceError(
                "the vehicle–track step (vehicle.speed_kmh = "
                f"{self.case.vehicle.speed_kmh:g}, run.step_m = {self.dx_m:g}; a shorter "
                "run.step_m tightens it)",
                self.n_run_in + self.n_lap,
                res.loop_residual_m,
                tol,
            )
        return res

    def _cross_gain(self, n_static: FloatArray) -> float:
        """Spectral radius of the step's explicit loop, linearised at the static load.

        Within a step the wheel's own normal force is implicit (its compliance is in the
        contact's solve); everything else — the other contact's normal force, every tangential
        force's effect on the creepages — uses predicted forces. A force error e then returns
        as G e: tangential rows −K_d Cw[d, :]/Δx (K_x = G a b C11, K_y = G a b C22, Kalker's
        linear theory, the steepest slope), normal rows −(C_zz + c_Hertz)⁻¹ × the compliances to
        the other forces. For a pure one-step recursion extrapolated forces would need
        ρ < 1/3; the tractions' memory makes the passage more tolerant (measured thresholds at
        :data:`MAX_EXPLICIT_GAIN`), so ρ serves as a predictor of the low-speed limit.
        """
        maps = self.track_dyn.contact_maps(0.0)
        Uv = (2.0 / self.dt_s) * maps.U
        Ct = maps.row_d @ maps.U.T + maps.row_v @ Uv.T + maps.c_ff * np.eye(2)
        Cpsi = maps.psi_row @ Uv.T + maps.c_psi * np.eye(2)
        contact = self.case.contact
        hz = HertzNormal(contact.geometry, contact.material)
        C = self._Cw.copy()  # (6, 6) wheel contact displacements per force
        for r in (0, 1):
            for rp in (0, 1):
                C[3 * WHEEL_OF_RAIL[r] + 2, 3 * WHEEL_OF_RAIL[rp] + 2] += Ct[r, rp]
        loop = np.zeros((6, 6))
        rails = self.case.rails
        for r in (0, 1):
            i = WHEEL_OF_RAIL[r]
            st = hz.state(float(n_static[i]))
            slopes = _creep_slopes(
                contact,
                st,
                rails.mean_creepage_x[r],
                rails.mean_creepage_y[r],
                rails.spin_per_m[r],
            )
            for d in (0, 1):
                row = 3 * i + d
                loop[row] = -(slopes[d] / self.dx_m) * C[row]
            # the rail's surface moves by h ψ̇ Δt/2 with the predicted normal forces
            for rp in (0, 1):
                loop[3 * i, 3 * WHEEL_OF_RAIL[rp] + 2] += (
                    slopes[0] / self.dx_m * self.rail_head_height_m * 0.5 * self.dt_s * Cpsi[r, rp]
                )
            z = 3 * i + 2
            own = C[z, z] + st.approach_m / (1.5 * st.normal_force_N)
            loop[z] = -C[z] / own
            loop[z, z] = 0.0
        return float(np.max(np.abs(np.linalg.eigvals(loop))))

    def use_wheelset(self, ws: WheelsetDynamics) -> None:
        """Run with the wheelset ``ws`` (e.g. :meth:`WheelsetDynamics.vertical_only`)."""
        self.wheelset = ws
        self.ws_nm = Newmark(ws.M, ws.C, ws.K, self.dt_s)
        # the same step by blocks, for the compiled loop (the wheelset's harmonics decouple)
        self.ws_blocks: BlockPropagator = block_propagator(ws.M, ws.C, ws.K, self.dt_s)
        self._Uw = self.ws_nm.response(ws.B)  # (n_w, 6): per unit contact force
        self._Cw = ws.Phi @ self._Uw  # (6, 6): contact displacements per unit contact force
        if hasattr(self, "_n_static"):
            self._set_coupling()

    def _mapper(self, r: int, surface: RailSurface) -> LatticeToRail | GridToRail:
        """The wear mapping of rail r's contact onto its surface grid (built once per grid)."""
        key = (r, surface.spacing_m, surface.y_m.tobytes())
        if key not in self._mappers:
            wheel = self.wheels[r]
            if isinstance(wheel, KalkerWheel):
                self._mappers[key] = LatticeToRail(wheel.mesh, surface.spacing_m, surface.y_m)
            else:
                g = wheel.grid
                self._mappers[key] = GridToRail(
                    g.x_m, g.y_m, g.element_area_m2, surface.spacing_m, surface.y_m
                )
        return self._mappers[key]

    # ------------------------------------------------------------------ the start
    def _pre_roll(self, ic: int, x_m: float, normal_N: FloatArray) -> list[ContactOutcome]:
        rails = self.case.rails
        out = []
        for r, wheel in enumerate(self.wheels):
            wheel.reset()
            a = wheel.semi_axis_x_m(float(normal_N[r]))
            n_pre = math.ceil(PRE_ROLL_PATCH_LENGTHS * 2.0 * a / self.dx_m) + 1
            try:
                for _ in range(n_pre):
                    o = wheel.step(
                        ic,
                        x_m,
                        approach_m=None,
                        normal_force_N=float(normal_N[r]),
                        creepage_x=rails.mean_creepage_x[r],
                        creepage_y=rails.mean_creepage_y[r],
                        spin_per_m=rails.spin_per_m[r],
                        want_wear=False,
                    )
            except RailcorrError as exc:
                raise _at_step(exc, 0, x_m, r, "the start's steady rolling") from None
            out.append(o)
        return out

    def _forces6(self, by_rail: list[ContactOutcome] | tuple[ContactOutcome, ...]) -> FloatArray:
        """Contact forces on the wheelset (6: x, y, z per contact index) from outcomes by rail."""
        F = np.zeros(6)
        for r, o in enumerate(by_rail):
            i = WHEEL_OF_RAIL[r]
            F[3 * i : 3 * i + 3] = (o.force_x_N, o.force_y_N, o.normal_force_N)
        return F

    # ------------------------------------------------------------------ one passage
    def run(
        self,
        surfaces: tuple[RailSurface, RailSurface],
        *,
        progress: bool = False,
        on_step: StepHook | None = None,
        wear: bool = True,
        engine: str = "compiled",
        threads: bool | None = None,
    ) -> PassageResult:
        """Run-in plus one recorded lap on ``surfaces`` (rail 0, rail 1); see the module doc.

        With ``wear`` each recorded step's Archard wear (eq 18) is mapped onto the rails'
        surface grids and summed over the lap (eq 19; :mod:`railcorr.wear.mapping`).
        ``on_step(j, ic, outcomes)`` is called after every recorded step.

        ``engine``: "compiled" runs the time loop in Rust
        (:mod:`railcorr.interaction.compiled`; ``threads`` solves the two contacts
        concurrently, None = where it pays), "python" the loop of :class:`_ReferenceLoop`
        (the reference). The stages: set-up (:meth:`_set_up`), the static start with the
        pre-rolled contacts (:meth:`_static_start`), the loop, the records (:meth:`_result`)."""
        if engine not in ("compiled", "python"):
            raise ConfigError("engine", f"expected 'compiled' or 'python', got {engine!r}")
        t_wall = time.perf_counter()
        mappers, worn = self._set_up(surfaces, wear)
        start = self._static_start(x0_m=0.0, ic0=0)
        if engine == "compiled":
            from railcorr.interaction import compiled

            if compiled.supported(self):
                return self._check_loop(
                    compiled.run_loop(
                        self,
                        surfaces,
                        start=start.as_dict(),
                        x0=start.x0_m,
                        ic0=start.ic0,
                        mappers=mappers,
                        wear=wear,
                        progress=progress,
                        threads=threads,
                        t_wall=t_wall,
                        on_step=on_step,
                    )
                )
        loop = _ReferenceLoop(self, surfaces, start, mappers, worn, wear or on_step is not None)
        out = loop.run(progress=progress, on_step=on_step)
        #: Contact solves per wheel and step of the last passage (1 for the explicit step).
        self.solves_per_step = max(loop.coupling_solves, loop.n_total) / max(loop.n_total, 1)
        return self._check_loop(self._result(surfaces, start, out, worn if wear else None, t_wall))

    def _set_up(
        self, surfaces: tuple[RailSurface, RailSurface], wear: bool
    ) -> tuple[list[LatticeToRail | GridToRail], list[RailWear]]:
        """The surfaces attached to the wheels; the wear mappers and the lap's wear sums."""
        for r, (wheel, s) in enumerate(zip(self.wheels, surfaces, strict=True)):
            if abs(s.length_m - self.length_m) > 1e-9 * self.length_m:
                raise ConfigError(
                    f"surface of rail {r}",
                    f"covers {s.length_m:g} m, the track {self.length_m:g} m",
                )
            wheel.attach(s)
        if not wear:
            return [], []
        mappers = [self._mapper(r, s) for r, s in enumerate(surfaces)]
        return mappers, [RailWear(s.ny, s.nx) for s in surfaces]

    def _static_start(self, x0_m: float, ic0: int) -> PassageStart:
        """The static equilibrium of the whole system with the steady rolling tractions (the
        contacts pre-rolled on the spot at x0, rail node ic0; three rounds at most)."""
        ws, tdyn = self.wheelset, self.track_dyn
        N = ws.static_normal_forces(np.zeros(6))[list(WHEEL_OF_RAIL)]
        for _ in range(3):
            pre = self._pre_roll(ic0, x0_m, N)
            F6 = self._forces6(pre)
            N_new = ws.static_normal_forces(F6)[list(WHEEL_OF_RAIL)]
            if np.max(np.abs(N_new - N)) <= 1e-6 * np.max(N):
                break
            N = N_new
        N = N_new
        F6 = self._forces6(pre)
        F6[[2, 5]] = N[list(RAIL_OF_WHEEL)]
        d = tdyn.static(x0_m, N)
        w0, psid0 = tdyn.kinematics(d, np.zeros_like(d), x0_m, N)
        psid0 = psid0 + tdyn.c_psi * N
        delta0 = np.array([pre[r].approach_m for r in (0, 1)])
        target = np.empty(2)
        for r in (0, 1):
            target[WHEEL_OF_RAIL[r]] = -delta0[r] - w0[r]  # δ = −u_z − w
        f_const = ws.f0 + ws.balancing_force(F6)
        q = ws.static_state(F6, target)
        qdd = np.asarray(np.linalg.solve(ws.M, f_const + ws.B @ F6 - ws.K @ q), dtype=np.float64)
        return PassageStart(
            x0_m=x0_m,
            ic0=ic0,
            N=N,
            F6=F6,
            d=d,
            q=q,
            qd=np.zeros_like(q),
            qdd=qdd,
            psid0=psid0,
            q_const=self.ws_nm.response(f_const),
        )

    def _result(
        self,
        surfaces: tuple[RailSurface, RailSurface],
        start: PassageStart,
        out: LoopOutput,
        worn: list[RailWear] | None,
        t_wall: float,
    ) -> PassageResult:
        """The records of the reference loop as the passage's result."""
        rec, position = out.data, out.position_m
        for r, s in enumerate(surfaces):
            zc = s.profile(0.0)
            rec["irregularity_m"][r] = np.interp(position, s.x_m, zc, period=self.length_m)
        wall = time.perf_counter() - t_wall
        timings = dict(out.timings_s)
        timings["rest"] = wall - sum(timings.values())
        return PassageResult(
            case=self.case,
            time_step_s=self.dt_s,
            step_m=self.dx_m,
            track_length_m=self.length_m,
            position_m=position,
            data=rec,
            contact_loss_steps=out.contact_loss_steps,
            wall_time_s=wall,
            contact_time_s=timings["contact"],
            lap_periodicity=_lap_periodicity(rec["normal_force_N"], out.previous_normal_force_N),
            loop_residual_m=out.loop_residual_m,
            static_normal_force_N=(float(start.N[0]), float(start.N[1])),
            timings_s=timings,
            wear_depth_m=None if worn is None else np.stack([w.depth_m for w in worn]),
            surface_height_m=None if worn is None else np.stack([s.z_m for s in surfaces]),
            x_m=surfaces[0].x_m,
            y_m=surfaces[0].y_m,
            build_time_s=self.build_time_s,
            loop_time_s=out.loop_time_s,
        )


@dataclass(frozen=True)
class PassageStart:
    """The static start of a passage at x0 (rail node ic0): the normal forces N by rail and the
    contact forces F6 on the wheelset, the track at rest in its static deflection d, the
    wheelset's q, q̇ (0), q̈ and its constant loads' response q_const = S_w⁻¹ f_const, the
    rails' section rotation rates ψ̇₀."""

    x0_m: float
    ic0: int
    N: FloatArray
    F6: FloatArray
    d: FloatArray
    q: FloatArray
    qd: FloatArray
    qdd: FloatArray
    psid0: FloatArray
    q_const: FloatArray

    def as_dict(self) -> dict[str, FloatArray]:
        """The arrays by the names :func:`railcorr.interaction.compiled.run_loop` takes."""
        names = ("N", "F6", "d", "q", "qd", "qdd", "psid0", "q_const")
        return {k: getattr(self, k) for k in names}


@dataclass(frozen=True)
class LoopOutput:
    """What the time loop records: the lap's histories (``irregularity_m`` still empty), the
    lap before's normal forces, the diagnostics, the wall time per part of the step and the
    loop's own wall time (the steps only)."""

    data: dict[str, FloatArray]
    position_m: FloatArray
    previous_normal_force_N: FloatArray
    contact_loss_steps: tuple[int, int]
    loop_residual_m: float
    timings_s: dict[str, float]
    loop_time_s: float


class _ReferenceLoop:
    """The Python time loop (the specification of the compiled one): per step the
    predictors (:meth:`_predict`), the contacts (:meth:`_contacts`), the corrections
    (:meth:`_correct`) and the records (:meth:`_record`); see the module doc."""

    def __init__(
        self,
        p: Passage,
        surfaces: tuple[RailSurface, RailSurface],
        start: PassageStart,
        mappers: list[LatticeToRail | GridToRail],
        worn: list[RailWear],
        want_wear: bool,
    ) -> None:
        self.p, self.mappers, self.worn, self.want_wear = p, mappers, worn, want_wear
        self.nx = surfaces[0].nx
        self.x0, self.ic0 = start.x0_m, start.ic0
        self.n_total = p.n_run_in + p.n_lap
        self.rec_start = p.n_run_in
        self.prev_start = max(self.rec_start - p.n_lap, 0)
        self.rec = {name: np.zeros((2, p.n_lap)) for name in RECORDED}
        self.prev_N = np.zeros((2, self.rec_start - self.prev_start))
        self.position = np.zeros(p.n_lap)
        # the state: track (d, v, a), wheelset (q, q̇, q̈), forces, the rails' rotation rates
        self.d, self.q, self.qd, self.qdd = start.d, start.q, start.qd, start.qdd
        self.vt, self.at = np.zeros_like(start.d), np.zeros_like(start.d)
        self.q_const = start.q_const
        self.F, self.F_old = start.F6.copy(), start.F6.copy()
        self.psid = start.psid0.copy()
        self.loss = np.zeros(2, dtype=np.int64)
        self.loop_residual = 0.0
        # the implicit step's inverse Jacobian (carried from step to step) and its solve count
        self.inv_jacobian = -np.eye(6)
        self.coupling_solves = 0
        # the rigid slip's weights over the last increments of the structures' relative motion
        # at the contacts (the transport's own difference), and those increments (lag, rail,
        # x/y), most recent first: zero before the start, which is at rest
        self.beta = increment_weights(p.case.contact.scheme)
        self.slip_history = np.zeros((len(self.beta) - 1, 2, 2))
        self.times = dict.fromkeys(("contact", "track", "wheelset", "wear"), 0.0)

    def run(self, *, progress: bool, on_step: StepHook | None) -> LoopOutput:
        bar = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(
                total=self.n_total, unit="step", desc="passage", leave=False, mininterval=0.5
            )
        t0 = time.perf_counter()
        for k in range(1, self.n_total + 1):
            x_c = (self.x0 + k * self.p.dx_m) % self.p.length_m
            ic = (self.ic0 + k * self.p.nodes_per_step) % self.nx
            pred = self._predict(x_c)
            outs, creep = self._contacts(k, ic, x_c, pred)
            uz, w, Nr = self._correct(pred, outs)
            self._check_gap(k, outs, uz, w)
            if self.prev_start < k <= self.rec_start:
                self.prev_N[:, k - self.prev_start - 1] = Nr
            if k > self.rec_start:
                j = k - self.rec_start - 1
                self._record(j, ic, x_c, outs, creep, uz, w)
                if on_step is not None:
                    on_step(j, ic, (outs[0], outs[1]))
            if bar is not None and k % 500 == 0:
                bar.update(500)
        loop_time = time.perf_counter() - t0
        if bar is not None:
            bar.close()
        return LoopOutput(
            data=self.rec,
            position_m=self.position,
            previous_normal_force_N=self.prev_N,
            contact_loss_steps=(int(self.loss[0]), int(self.loss[1])),
            loop_residual_m=self.loop_residual,
            timings_s=dict(self.times),
            loop_time_s=loop_time,
        )

    def _predict(self, x_c: float) -> dict[str, Any]:
        """Step 1: both substructures predicted without the new forces, and their responses
        per unit contact force; the small coupling terms from extrapolated forces."""
        p, dt = self.p, self.p.dt_s
        clock = time.perf_counter
        t0 = clock()
        tdyn = p.track_dyn
        d_star = tdyn.nm.predict(self.d, self.vt, self.at)
        maps = tdyn.contact_maps(x_c)
        U = maps.U
        v_star = (2.0 / dt) * (d_star - self.d) - self.vt
        Uv = (2.0 / dt) * U
        eye2 = np.eye(2)
        pred: dict[str, Any] = dict(
            d_star=d_star,
            U=U,
            w_star=maps.row_d @ d_star + maps.row_v @ v_star,
            psid_star=maps.psi_row @ v_star,
            # Ct[r, r']: deflection of rail r per newton on rail r' within the step
            Ct=maps.row_d @ U.T + maps.row_v @ Uv.T + maps.c_ff * eye2,
            Cpsi=maps.psi_row @ Uv.T + maps.c_psi * eye2,
        )
        t1 = clock()
        ws, q = p.wheelset, self.q
        q_star = p.ws_nm.predict(q, self.qd, self.qdd) + self.q_const
        pred.update(
            q_star=q_star,
            uc_star=ws.Phi @ q_star,
            Fp=2.0 * self.F - self.F_old,  # extrapolated forces for the small coupling terms
        )
        self.times["track"] += t1 - t0
        self.times["wheelset"] += clock() - t1
        return pred

    def _coupled(self, pred: dict[str, Any], F: FloatArray) -> dict[str, Any]:
        """What the contacts take from the forces F (6, by wheel) besides their own normal
        force: the wheel's contact displacements over the step and the rails' section rotation
        rates, with the wheelset and the track loaded by F."""
        p, q = self.p, self.q
        ws = p.wheelset
        Np = F[[3 * WHEEL_OF_RAIL[0] + 2, 3 * WHEEL_OF_RAIL[1] + 2]]
        q_pred = pred["q_star"] + p._Uw @ F
        return dict(
            F=F,
            Np=Np,
            du_w=ws.Phi @ (q_pred - q) + ws.Phi_conv @ (q + q_pred) * (0.5 * p.dt_s),
            psid_pred=pred["psid_star"] + pred["Cpsi"] @ Np,
        )

    def _contacts(
        self, k: int, ic: int, x_c: float, pred: dict[str, Any]
    ) -> tuple[list[ContactOutcome], list[tuple[float, float]]]:
        """Step 2: both contacts solved with their own normal force implicit, the other forces
        extrapolated (explicit) or iterated to agreement (implicit, :meth:`_implicit`);
        returns the outcomes and the creepages (x, y) by rail."""
        t0 = time.perf_counter()
        if self.p.coupling == "implicit":
            outs, creep, inc = self._implicit(k, ic, x_c, pred)
        else:
            outs, creep, inc = self._solve(k, ic, x_c, pred, self._coupled(pred, pred["Fp"]))
        if self.slip_history.shape[0]:
            self.slip_history = np.concatenate([inc[None], self.slip_history[:-1]])
        self.times["contact"] += time.perf_counter() - t0
        return outs, creep

    def _implicit(
        self, k: int, ic: int, x_c: float, pred: dict[str, Any]
    ) -> tuple[list[ContactOutcome], list[tuple[float, float]], FloatArray]:
        """The implicit step: the contact forces F (6) such that the contacts, solved with the
        structures loaded by F, give F again, R(F) = G(F) − F = 0. Broyden's method on R with
        the inverse Jacobian kept from step to step (it changes little), started at the
        extrapolated forces; each trial solve is retaken from the same contact state."""
        p = self.p
        tol = COUPLING_TOLERANCE * float(np.max(p._n_static))
        F = pred["Fp"].copy()
        H = self.inv_jacobian
        for w in p.wheels:
            w.mark()
        s = R_old = None
        worst = math.inf
        for solves in range(1, MAX_COUPLING_SOLVES + 1):
            outs, creep, inc = self._solve(k, ic, x_c, pred, self._coupled(pred, F))
            R = p._forces6(outs) - F
            worst = float(np.max(np.abs(R)))
            if worst <= tol:
                self.coupling_solves += solves
                self.inv_jacobian = H
                return outs, creep, inc
            if s is not None and R_old is not None:
                y = R - R_old
                Hy = H @ y
                denom = float(s @ Hy)
                if abs(denom) > 1e-300:
                    H = H + np.outer(s - Hy, s @ H) / denom  # "good" Broyden update
            s = -H @ R
            F, R_old = F + s, R
            for w in p.wheels:
                w.rewind()
        raise ConvergenceError(
            f"the implicit vehicle–track step at step {k} (x = {x_c:.4f} m; run.coupling, "
            "vehicle.speed_kmh, run.step_m)",
            MAX_COUPLING_SOLVES,
            worst,
            tol,
        )

    def _solve(
        self, k: int, ic: int, x_c: float, pred: dict[str, Any], cpl: dict[str, Any]
    ) -> tuple[list[ContactOutcome], list[tuple[float, float]], FloatArray]:
        """Both contacts solved once with the coupling terms ``cpl`` (:meth:`_coupled`);
        returns the outcomes, the creepages and the step's increments of the relative motion
        (rail, x/y)."""
        p = self.p
        rails = p.case.rails
        Cw, Ct, Fp, Np, du_w = p._Cw, pred["Ct"], cpl["F"], cpl["Np"], cpl["du_w"]
        psid_pred = cpl["psid_pred"]
        h, dt, dx = p.rail_head_height_m, p.dt_s, p.dx_m
        want = self.want_wear and k > self.rec_start
        inc = np.zeros((2, 2))
        hist = self.slip_history
        outs: list[ContactOutcome] = []
        creep: list[tuple[float, float]] = []
        for r in (0, 1):
            i = WHEEL_OF_RAIL[r]
            zi = 3 * i + 2
            cross = Cw[zi] @ Fp - Cw[zi, zi] * Fp[zi] + Ct[r] @ Np - Ct[r, r] * Np[r]
            du_rail = h * 0.5 * dt * (self.psid[r] + psid_pred[r])
            inc[r] = (du_w[3 * i] - du_rail, du_w[3 * i + 1])
            # eq 9: the rigid shift W = Δx ξ, the structures' part of ξ by the transport's own
            # difference of their relative motion (increment_weights), as u − u' in eq 8
            slip = self.beta[0] * inc[r] + np.einsum("l,lc->c", self.beta[1:], hist[:, r])
            cx = rails.mean_creepage_x[r] + slip[0] / dx
            cy = rails.mean_creepage_y[r] + slip[1] / dx
            try:
                o = p.wheels[r].step(
                    ic,
                    x_c,
                    approach_m=-pred["uc_star"][zi] - pred["w_star"][r] - cross,
                    compliance_m_N=Cw[zi, zi] + Ct[r, r],
                    creepage_x=cx,
                    creepage_y=cy,
                    spin_per_m=rails.spin_per_m[r],
                    want_wear=want,
                )
            except RailcorrError as exc:
                raise _at_step(exc, k, x_c, r) from None
            outs.append(o)
            creep.append((cx, cy))
        return outs, creep, inc

    def _correct(
        self, pred: dict[str, Any], outs: list[ContactOutcome]
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Step 3: both substructures corrected with the actual forces; returns the wheels'
        vertical displacements uz (by wheel), the rails' deflections w and normal forces."""
        p = self.p
        clock = time.perf_counter
        t0 = clock()
        self.F_old = self.F
        self.F = p._forces6(outs)
        q_new = pred["q_star"] + p._Uw @ self.F
        self.qd, self.qdd = p.ws_nm.finish(q_new, self.q, self.qd, self.qdd)
        self.q = q_new
        uz = p.wheelset.Phi[[2, 5]] @ self.q
        t1 = clock()
        Nr = np.array([outs[0].normal_force_N, outs[1].normal_force_N])
        d_new = pred["d_star"] + Nr @ pred["U"]
        self.vt, self.at = p.track_dyn.nm.finish(d_new, self.d, self.vt, self.at)
        self.d = d_new
        w = pred["w_star"] + pred["Ct"] @ Nr
        self.psid = pred["psid_star"] + pred["Cpsi"] @ Nr
        self.times["wheelset"] += t1 - t0
        self.times["track"] += clock() - t1
        return uz, w, Nr

    def _check_gap(self, k: int, outs: list[ContactOutcome], uz: FloatArray, w: FloatArray) -> None:
        """Contact losses (counted on the recorded lap) and the loop's residual."""
        for r in (0, 1):
            if outs[r].normal_force_N <= 0.0:
                self.loss[r] += k > self.rec_start
            else:
                gap = -uz[WHEEL_OF_RAIL[r]] - w[r] - outs[r].approach_m
                self.loop_residual = max(self.loop_residual, abs(gap))

    def _record(
        self,
        j: int,
        ic: int,
        x_c: float,
        outs: list[ContactOutcome],
        creep: list[tuple[float, float]],
        uz: FloatArray,
        w: FloatArray,
    ) -> None:
        """Recorded step j: the histories, and the wear mapped onto the rails' grids."""
        rec = self.rec
        self.position[j] = x_c
        spin = self.p.case.rails.spin_per_m
        for r in (0, 1):
            o = outs[r]
            rec["normal_force_N"][r, j] = o.normal_force_N
            rec["force_x_N"][r, j] = o.force_x_N
            rec["force_y_N"][r, j] = o.force_y_N
            rec["creepage_x"][r, j] = creep[r][0]
            rec["creepage_y"][r, j] = creep[r][1]
            rec["spin_per_m"][r, j] = spin[r]
            rec["approach_m"][r, j] = o.approach_m
            rec["contact_area_m2"][r, j] = o.area_m2
            rec["rail_deflection_m"][r, j] = w[r]
            rec["wheel_displacement_m"][r, j] = uz[WHEEL_OF_RAIL[r]]
        t0 = time.perf_counter()
        for r, mp in enumerate(self.mappers):
            dz = outs[r].wear_m
            if dz is not None:
                if isinstance(mp, LatticeToRail):
                    mp.add(self.worn[r], ic, dz)
                else:
                    mp.add(self.worn[r], x_c, dz)
        self.times["wear"] += time.perf_counter() - t0


def _creep_slopes(
    contact: ContactSettings, hertz: HertzState, xi: float, eta: float, phi: float
) -> tuple[float, float]:
    """−∂F_x/∂ξ and −∂F_y/∂η of steady rolling at the prescribed creepages (N per unit
    creepage): Hertz + FASTSIM at a/10, central differences of ±10 % of Kalker's linear
    saturation creepage 3μF_n/(G a b C11) around the operating point."""
    a, b = hertz.semi_axis_x_m, hertz.semi_axis_y_m
    grid = FastsimGrid.around(a / 10.0, a, b, 20, 1.3)
    G = contact.material.shear_modulus_Pa
    kc = kalker_coefficients(a / b, contact.material.poisson_ratio)
    h = 0.1 * 3.0 * contact.friction * hertz.normal_force_N / (G * a * b * kc.C11)

    def force(dxi: float, deta: float) -> tuple[float, float]:
        fs = TransientFastsim(grid, contact.material, contact.friction, "bdf3", ratio_ab=a / b)
        o = None
        for _ in range(30):
            o = fs.step(hertz, creepage_x=xi + dxi, creepage_y=eta + deta, spin_per_m=phi)
        assert o is not None
        return o.force_x_N, o.force_y_N

    kx = (force(-h, 0.0)[0] - force(h, 0.0)[0]) / (2.0 * h)
    ky = (force(0.0, -h)[1] - force(0.0, h)[1]) / (2.0 * h)
    return kx, ky


def _at_step(
    exc: RailcorrError, k: int, x_m: float, rail: int, phase: str | None = None
) -> RailcorrError:
    """The same error (same class, same field), saying where in the passage it happened."""
    where = f"step {k} (x = {x_m:.4f} m, rail {rail}{'' if phase is None else ', ' + phase})"
    if isinstance(exc, ConfigError):
        exc.args = (f"{exc.field}: {where}: {str(exc).split(': ', 1)[-1]}",)
    elif isinstance(exc, ConvergenceError):
        exc.solver = f"{where}: {exc.solver}"
        exc.args = (f"{where}: {exc}",)
    else:
        exc.args = (f"{where}: {exc}",)
    return exc


def _lap_periodicity(N_rec: FloatArray, N_prev: FloatArray) -> float:
    """How periodic the recorded lap is: the largest over the rails of rms(N_lap − N_lap before)
    over rms(N_lap − mean) on the steps both laps hold (0 = periodic; NaN without a lap before)."""
    n = N_prev.shape[1]
    if n == 0:
        return math.nan
    worst = 0.0
    for r in (0, 1):
        a = N_rec[r, -n:] if n < N_rec.shape[1] else N_rec[r]
        b = N_prev[r, -a.size :]
        fluct = float(np.sqrt(np.mean((a - a.mean()) ** 2)))
        diff = float(np.sqrt(np.mean((a - b) ** 2)))
        worst = max(worst, diff / fluct if fluct > 0.0 else (0.0 if diff == 0.0 else math.inf))
    return worst


def run_passage(
    case: Case,
    *,
    surfaces: tuple[RailSurface, RailSurface] | None = None,
    progress: bool = False,
) -> PassageResult:
    """One passage of ``case`` on its initial irregularity (or on the given ``surfaces``)."""
    passage = Passage(case)
    if surfaces is None:
        surfaces = initial_surfaces(case)
    return passage.run(surfaces, progress=progress)


def initial_surfaces(case: Case) -> tuple[RailSurface, RailSurface]:
    """The rails' initial running surfaces: the case's irregularity on the rail mesh."""
    return case.irregularity.surfaces(
        case.track.length_m,
        case.rail_spacing_m,
        case.rails.lateral_nodes_m,
        base_dir=case.base_dir,
    )
