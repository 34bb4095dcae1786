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
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from railcorr.contact.fastsim import FastsimGrid, HertzNormal, HertzState, TransientFastsim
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
#: Largest loop gain of the step's explicit coupling (:meth:`Passage._cross_gain`) accepted.
#: Measured (smooth rail, 2 mm): the flexible wheelset runs clean at 0.34–1.3, rings at 2.8 and
#: diverges at 8.7; the rigid one runs at 0.37, diverges at 3.9 (docs/interaction.md).
MAX_CROSS_GAIN = 2.0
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

    def _set_coupling(self) -> None:
        self.cross_gain = self._cross_gain(self._n_static)
        if self.cross_gain > MAX_CROSS_GAIN:
            veh = self.case.vehicle
            ratio = self.cross_gain / MAX_CROSS_GAIN
            raise ConfigError(
                "run.step_m",
                f"{self.dx_m:g} m at vehicle.speed_kmh = {veh.speed_kmh:g}: the forces the step "
                "takes from the previous steps (the wheels' creep damping, the other wheel's "
                f"load) would feed back with a loop gain of {self.cross_gain:.2f}, above "
                f"{MAX_CROSS_GAIN}, where the step rings and then diverges (docs/interaction.md, "
                f"low speeds); the gain grows like Δx/V²: shorten run.step_m to about "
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
        :data:`MAX_CROSS_GAIN`), so ρ serves as a predictor of the low-speed limit.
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
        concurrently, None = where it pays), "python" the loop below (the reference)."""
        if engine not in ("compiled", "python"):
            raise ConfigError("engine", f"expected 'compiled' or 'python', got {engine!r}")
        case = self.case
        rails = case.rails
        t_wall = time.perf_counter()
        for r, (wheel, s) in enumerate(zip(self.wheels, surfaces, strict=True)):
            if abs(s.length_m - self.length_m) > 1e-9 * self.length_m:
                raise ConfigError(
                    f"surface of rail {r}",
                    f"covers {s.length_m:g} m, the track {self.length_m:g} m",
                )
            wheel.attach(s)
        nx = surfaces[0].nx
        dt, dx, L = self.dt_s, self.dx_m, self.length_m
        want_on = wear or on_step is not None
        mappers = [self._mapper(r, s) for r, s in enumerate(surfaces)] if wear else []
        worn = [RailWear(s.ny, s.nx) for s in surfaces] if wear else []
        ws, wnm, tdyn = self.wheelset, self.ws_nm, self.track_dyn
        tnm = tdyn.nm
        Uw, Cw = self._Uw, self._Cw
        x0, ic0 = 0.0, 0

        # -- static equilibrium with the steady rolling tractions
        N = ws.static_normal_forces(np.zeros(6))[list(WHEEL_OF_RAIL)]
        for _ in range(3):
            pre = self._pre_roll(ic0, x0, N)
            F6 = self._forces6(pre)
            N_new = ws.static_normal_forces(F6)[list(WHEEL_OF_RAIL)]
            if np.max(np.abs(N_new - N)) <= 1e-6 * np.max(N):
                break
            N = N_new
        N = N_new
        F6 = self._forces6(pre)
        F6[[2, 5]] = N[list(RAIL_OF_WHEEL)]
        d = tdyn.static(x0, N)
        vt = np.zeros_like(d)
        at = np.zeros_like(d)
        w0, psid0 = tdyn.kinematics(d, vt, x0, N)
        psid0 = psid0 + tdyn.c_psi * N
        delta0 = np.array([pre[r].approach_m for r in (0, 1)])
        target = np.empty(2)
        for r in (0, 1):
            target[WHEEL_OF_RAIL[r]] = -delta0[r] - w0[r]  # δ = −u_z − w
        f_const = ws.f0 + ws.balancing_force(F6)
        q = ws.static_state(F6, target)
        qd = np.zeros_like(q)
        qdd = np.asarray(np.linalg.solve(ws.M, f_const + ws.B @ F6 - ws.K @ q), dtype=np.float64)
        q_const = wnm.response(f_const)
        if engine == "compiled":
            from railcorr.interaction import compiled

            if compiled.supported(self):
                start = dict(d=d, q=q, qd=qd, qdd=qdd, F6=F6, psid0=psid0, q_const=q_const, N=N)
                return self._check_loop(
                    compiled.run_loop(
                        self,
                        surfaces,
                        start=start,
                        x0=x0,
                        ic0=ic0,
                        mappers=mappers,
                        wear=wear,
                        progress=progress,
                        threads=threads,
                        t_wall=t_wall,
                        on_step=on_step,
                    )
                )

        # -- the time loop
        n_total = self.n_run_in + self.n_lap
        rec_start = self.n_run_in
        prev_start = max(rec_start - self.n_lap, 0)
        n_prev = rec_start - prev_start
        rec = {name: np.zeros((2, self.n_lap)) for name in RECORDED}
        prev_N = np.zeros((2, n_prev))
        position = np.zeros(self.n_lap)
        F = F6.copy()
        F_old = F6.copy()
        psid = psid0.copy()
        h = self.rail_head_height_m
        eye2 = np.eye(2)
        z_idx = (2, 5)
        loss = np.zeros(2, dtype=np.int64)
        contact_time = 0.0
        loop_residual = 0.0
        bar = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=n_total, unit="step", desc="passage", leave=False, mininterval=0.5)
        mean_x, mean_y, spin = rails.mean_creepage_x, rails.mean_creepage_y, rails.spin_per_m
        m_nodes = self.nodes_per_step
        clock = time.perf_counter
        t_track = t_wheelset = t_wear = 0.0
        for k in range(1, n_total + 1):
            x_c = (x0 + k * dx) % L
            ic = (ic0 + k * m_nodes) % nx
            # 1. predictors and unit responses
            t0 = clock()
            d_star = tnm.predict(d, vt, at)
            maps = tdyn.contact_maps(x_c)
            U = maps.U
            v_star = (2.0 / dt) * (d_star - d) - vt
            w_star = maps.row_d @ d_star + maps.row_v @ v_star
            psid_star = maps.psi_row @ v_star
            Uv = (2.0 / dt) * U
            # Ct[r, r']: deflection of rail r per newton on rail r' within the step
            Ct = maps.row_d @ U.T + maps.row_v @ Uv.T + maps.c_ff * eye2
            Cpsi = maps.psi_row @ Uv.T + maps.c_psi * eye2
            t1 = clock()
            q_star = wnm.predict(q, qd, qdd) + q_const
            uc_star = ws.Phi @ q_star
            Fp = 2.0 * F - F_old  # extrapolated forces for the small coupling terms
            Np = Fp[[3 * WHEEL_OF_RAIL[0] + 2, 3 * WHEEL_OF_RAIL[1] + 2]]
            q_pred = q_star + Uw @ Fp
            du_w = ws.Phi @ (q_pred - q) + ws.Phi_conv @ (q + q_pred) * (0.5 * dt)
            psid_pred = psid_star + Cpsi @ Np
            t2 = clock()
            t_track += t1 - t0
            t_wheelset += t2 - t1
            # 2. contacts
            outs: list[ContactOutcome] = []
            want = want_on and k > rec_start
            creep_x = [0.0, 0.0]
            for r in (0, 1):
                i = WHEEL_OF_RAIL[r]
                zi = z_idx[i]
                cross = Cw[zi] @ Fp - Cw[zi, zi] * Fp[zi] + Ct[r] @ Np - Ct[r, r] * Np[r]
                du_rail = h * 0.5 * dt * (psid[r] + psid_pred[r])
                creep_x[r] = mean_x[r] + (du_w[3 * i] - du_rail) / dx
                try:
                    o = self.wheels[r].step(
                        ic,
                        x_c,
                        approach_m=-uc_star[zi] - w_star[r] - cross,
                        compliance_m_N=Cw[zi, zi] + Ct[r, r],
                        creepage_x=creep_x[r],
                        creepage_y=mean_y[r] + du_w[3 * i + 1] / dx,
                        spin_per_m=spin[r],
                        want_wear=want,
                    )
                except RailcorrError as exc:
                    raise _at_step(exc, k, x_c, r) from None
                outs.append(o)
            t3 = clock()
            contact_time += t3 - t2
            # 3. corrections
            F_old = F
            F = self._forces6(outs)
            q_new = q_star + Uw @ F
            qd, qdd = wnm.finish(q_new, q, qd, qdd)
            q = q_new
            uz = ws.Phi[[2, 5]] @ q
            t4 = clock()
            Nr = np.array([outs[0].normal_force_N, outs[1].normal_force_N])
            d_new = d_star + Nr @ U
            vt, at = tnm.finish(d_new, d, vt, at)
            d = d_new
            w = w_star + Ct @ Nr
            psid_new = psid_star + Cpsi @ Nr
            t5 = clock()
            t_wheelset += t4 - t3
            t_track += t5 - t4
            for r in (0, 1):
                if outs[r].normal_force_N <= 0.0:
                    loss[r] += k > rec_start  # counted on the recorded lap
                else:
                    gap = -uz[WHEEL_OF_RAIL[r]] - w[r] - outs[r].approach_m
                    loop_residual = max(loop_residual, abs(gap))
            if k > prev_start and k <= rec_start:
                prev_N[:, k - prev_start - 1] = Nr
            if k > rec_start:
                j = k - rec_start - 1
                position[j] = x_c
                for r in (0, 1):
                    o = outs[r]
                    i = WHEEL_OF_RAIL[r]
                    rec["normal_force_N"][r, j] = o.normal_force_N
                    rec["force_x_N"][r, j] = o.force_x_N
                    rec["force_y_N"][r, j] = o.force_y_N
                    rec["creepage_x"][r, j] = creep_x[r]
                    rec["creepage_y"][r, j] = mean_y[r] + du_w[3 * i + 1] / dx
                    rec["spin_per_m"][r, j] = spin[r]
                    rec["approach_m"][r, j] = o.approach_m
                    rec["contact_area_m2"][r, j] = o.area_m2
                    rec["rail_deflection_m"][r, j] = w[r]
                    rec["wheel_displacement_m"][r, j] = uz[i]
                t6 = clock()
                for r in range(len(mappers)):
                    dz = outs[r].wear_m
                    if dz is not None:
                        mp = mappers[r]
                        if isinstance(mp, LatticeToRail):
                            mp.add(worn[r], ic, dz)
                        else:
                            mp.add(worn[r], x_c, dz)
                t_wear += clock() - t6
                if on_step is not None:
                    on_step(j, ic, (outs[0], outs[1]))
            psid = psid_new
            if bar is not None and k % 500 == 0:
                bar.update(500)
        if bar is not None:
            bar.close()
        for r, s in enumerate(surfaces):
            zc = s.profile(0.0)
            rec["irregularity_m"][r] = np.interp(position, s.x_m, zc, period=self.length_m)
        periodicity = _lap_periodicity(rec["normal_force_N"], prev_N)
        return self._check_loop(
            PassageResult(
                case=case,
                time_step_s=dt,
                step_m=dx,
                track_length_m=L,
                position_m=position,
                data=rec,
                contact_loss_steps=(int(loss[0]), int(loss[1])),
                wall_time_s=time.perf_counter() - t_wall,
                contact_time_s=contact_time,
                lap_periodicity=periodicity,
                loop_residual_m=loop_residual,
                static_normal_force_N=(float(N[0]), float(N[1])),
                timings_s={
                    "contact": contact_time,
                    "track": t_track,
                    "wheelset": t_wheelset,
                    "wear": t_wear,
                    "rest": time.perf_counter()
                    - t_wall
                    - contact_time
                    - t_track
                    - t_wheelset
                    - t_wear,
                },
                wear_depth_m=None if not wear else np.stack([w.depth_m for w in worn]),
                surface_height_m=None if not wear else np.stack([s.z_m for s in surfaces]),
                x_m=surfaces[0].x_m,
                y_m=surfaces[0].y_m,
            )
        )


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
