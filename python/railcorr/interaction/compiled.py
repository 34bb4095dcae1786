"""The passage's time loop compiled (``railcorr._core.PassageLoop``, ``rust/interaction/``).

:meth:`Passage.run <railcorr.interaction.passage.Passage.run>` with ``engine="compiled"`` (the
default) does the start in Python — the surfaces attached, the contacts pre-rolled, the static
equilibrium — and hands the loop to Rust: the arrays are taken once per passage from the
:class:`~railcorr.interaction.passage.Passage` (its ``track_dyn``, ``ws_nm``, ``_Uw``, ``_Cw``,
``wheels`` and wear mappers: the very matrices the Python loop multiplies by; the track and the
wheelset stepped by blocks, :attr:`TrackDynamics.blocks
<railcorr.interaction.track_dynamics.TrackDynamics.blocks>` and ``Passage.ws_blocks``, the same
step in another basis), the Kalker wheels'
compiled ``TransientStepper``\\ s are borrowed with their pre-rolled state, and the loop runs
with the GIL released, in chunks (for the progress bar). The result is the same
:class:`~railcorr.interaction.results.PassageResult` as the Python loop's, to round-off
(``tests/test_interaction_compiled.py``).

``threads``: solve the two wheels' contacts concurrently (a second thread for rail 1, one
hand-off per step; the numbers are the serial loop's, bit for bit); ``None`` chooses it where
it pays (:func:`auto_threads`: the Kalker model on a machine with two idle CPUs;
docs/benchmarks.md).
"""

from __future__ import annotations

import os
import re
import time
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from railcorr import _core
from railcorr.contact.kernel import PotentialAreaError
from railcorr.contact.schemes import BDF_COEFFICIENTS, increment_weights
from railcorr.errors import ConfigError
from railcorr.interaction.contacts import ContactOutcome, HertzFastsimWheel, KalkerWheel
from railcorr.interaction.results import PassageResult
from railcorr.surface import RailSurface
from railcorr.wear.mapping import GridToRail, LatticeToRail

if TYPE_CHECKING:
    from railcorr.interaction.passage import Passage, StepHook
    from railcorr.interaction.track_dynamics import TrackDynamics

FloatArray = NDArray[np.float64]
#: Steps per call into the compiled loop (the progress bar's granularity).
CHUNK_STEPS = 2000
#: The field of the potential area's overrun (``PotentialAreaError``, rust/interaction/kalker.rs).
AREA_FIELD = "mesh.half_length_m/half_width_m"


def _f(a: Any) -> FloatArray:
    return np.ascontiguousarray(a, dtype=np.float64)


def _i(a: Any) -> NDArray[np.int64]:
    return np.ascontiguousarray(a, dtype=np.int64)


def supported(passage: Passage) -> bool:
    """Whether the compiled loop can run this passage: the explicit step (the implicit one,
    for low speeds, runs in the reference loop) and every Kalker wheel on the compiled
    active-set stepper (the iterative solver of very large meshes stays in Python)."""
    return passage.coupling == "explicit" and all(
        not isinstance(w, KalkerWheel) or getattr(w.rolling, "_stepper", None) is not None
        for w in passage.wheels
    )


def auto_threads(passage: Passage) -> bool:
    """Whether two threads pay: the Kalker contact (a solve is ~250 µs, the hand-off a few µs)
    and two CPUs idle for them by the last minute's load average. On a loaded machine the second
    thread waits for a core and the passage gets slower (docs/benchmarks.md)."""
    if not any(isinstance(w, KalkerWheel) for w in passage.wheels):
        return False  # FASTSIM's solves are too short to outweigh the hand-off
    cpus = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return (cpus or 1) - os.getloadavg()[0] >= 2.0


def track_setup(td: TrackDynamics, d: FloatArray) -> dict[str, Any]:
    """The track's part of the compiled loop's set-up (``_core.PassageLoop``,
    ``_core.TrackStepper``): its step by blocks (:attr:`TrackDynamics.blocks`), the maps' data
    and the start at rest in the displacements ``d``."""
    corr = bool(td._corr)
    blocks = td.blocks
    sizes, P, S_inv = blocks.propagator.flat()
    out: dict[str, Any] = {
        "dt_s": td.dt_s,
        "track_sizes": sizes,
        "track_P": P,
        "track_S_inv": S_inv,
        "position": _i(blocks.position),
        "d": blocks.to_internal(_f(d)),
        "static_correction": corr,
        "k_rad": _f(td._k),
        "phase": _f(td._phase),
        "W": _f(td._W),
        "Psi": _f(td._Psi),
        "length_m": td.track.length_m,
        # the truncated modes' rotation rate under the load per newton
        "c_psi": float(td.c_psi),
    }
    if corr:
        ptr, col, val = blocks.phi_hat_csr()
        out.update(
            sleeper_x=_f(td._xs),
            r_grid=_f(td._r_grid),
            r_table=_f(td._r_table),
            pad_a=_f(td._A),
            basis_t=_f(blocks.basis.T),
            phi_ptr=ptr,
            phi_col=col,
            phi_val=val,
            kp=float(td._kp),
            cp=float(td._cp),
            r0=float(td._r0),
        )
    return out


def _rail_setup(
    passage: Passage, r: int, surface: RailSurface, mapper: LatticeToRail | GridToRail | None
) -> dict[str, Any]:
    wheel = passage.wheels[r]
    out: dict[str, Any] = {"wear_ny": surface.ny, "wear_nx": surface.nx, "mapper": None}
    if isinstance(wheel, HertzFastsimWheel):
        hn, fs, g = wheel.hertz, wheel.fastsim, wheel.grid
        out.update(
            model="hertz-fastsim",
            a1=hn._a1,
            b1=hn._b1,
            d1=hn._d1,
            x_el=_f(g.x_m),
            y_el=_f(g.y_m),
            dx=g.dx_m,
            dA=g.element_area_m2,
            friction=fs.friction,
            order=len(BDF_COEFFICIENTS[fs.scheme]) - 1,
            ratio_ab=fs.ratio_ab,
            l_per_a=_f(fs._l_per_a),
            history=[(_f(h[0]).ravel(), _f(h[1]).ravel()) for h in fs._history],
            # which elements were in contact over each of those steps (fastsim.py)
            history_inside=[np.ascontiguousarray(h[2], dtype=bool).ravel() for h in fs._history],
            steps=fs._steps,
            kw=wheel._kw,
            z_centre=_f(wheel._z_centre),
            spacing=surface.spacing_m,
        )
        if isinstance(mapper, GridToRail):
            out["mapper"] = {
                "x0": mapper._x0,
                "dxe": mapper._dxe,
                "nxp": mapper._nxp,
                "rows": _i(mapper._rows),
                "j0": _i(mapper._j0),
                "wy": _f(mapper._wy.ravel()),
                "spacing": mapper._s,
                "dy": mapper._dyr,
            }
    else:
        sm = wheel._sampler
        assert sm is not None
        roll = wheel.rolling
        out.update(
            model="kalker",
            stepper=roll._stepper,
            scheme=roll.scheme,
            h_geo=_f(wheel._h_geo),
            i0=_i(sm._i0),
            wx=_f(sm._wx),
            r0=_i(sm._r0),
            r1=_i(sm._r1),
            wy=_f(sm._wy),
            z=_f(wheel._z),
            friction=roll.friction,
            tol=roll.tol,
            max_iter=roll.max_iter,
            kw=wheel._kw,
            area_message=str(PotentialAreaError(wheel.mesh.area)).split(": ", 1)[1],
        )
        if isinstance(mapper, LatticeToRail):
            m = mapper.matrix
            out["mapper"] = {
                "indptr": _i(m.indptr),
                "indices": _i(m.indices),
                "data": _f(m.data),
                "dix": _i(mapper._dix),
                "iy": _i(mapper._iy),
                "cell_area": mapper.cell_area_m2,
                "node_area": mapper.node_area_m2,
            }
    return out


def _same_class(passage: Passage, exc: ConfigError) -> ConfigError:
    """The compiled loop's error as the Python loop raises it: the potential area's overrun as
    :class:`PotentialAreaError` of the wheel it names (its message already names the step)."""
    found = re.search(r"rail ([01])\)", str(exc))
    if exc.field != AREA_FIELD or found is None:
        return exc
    wheel = passage.wheels[int(found.group(1))]
    if not isinstance(wheel, KalkerWheel):
        return exc
    out = PotentialAreaError(wheel.mesh.area)
    out.args = exc.args
    return out


def _outcomes(
    passage: Passage, loop: _core.PassageLoop
) -> tuple[int, tuple[ContactOutcome, ContactOutcome]]:
    """The last step's (rail node of the centre, outcomes by rail) for an ``on_step`` hook."""
    last = loop.last_outcomes()
    assert last is not None
    ic, rails = last
    outs = []
    for wheel, (n, fx, fy, mz, approach, area, xp, dz) in zip(passage.wheels, rails, strict=True):
        if dz is not None and isinstance(wheel, HertzFastsimWheel):
            dz = dz.reshape(wheel.grid.y_m.size, wheel.grid.x_m.size)
        outs.append(ContactOutcome(n, fx, fy, mz, approach, area, dz, pressure_centroid_m=xp))
    return ic, (outs[0], outs[1])


def run_loop(
    passage: Passage,
    surfaces: tuple[RailSurface, RailSurface],
    *,
    start: dict[str, FloatArray],
    x0: float,
    ic0: int,
    mappers: list[LatticeToRail | GridToRail],
    wear: bool,
    progress: bool,
    threads: bool | None,
    t_wall: float,
    on_step: StepHook | None = None,
) -> PassageResult:
    """The loop of :meth:`Passage.run` from the static start ``start`` (the Python loop's
    arrays d, q, qd, qdd, F6, psid0, q_const, N) at x0, rail node ic0, compiled; see the
    module doc. With ``on_step`` the recorded lap goes one step per call, the hook called after
    each with the outcomes (the same arithmetic: the numbers do not depend on the hook)."""
    from railcorr.interaction.passage import RECORDED, _lap_periodicity

    case = passage.case
    rails = case.rails
    ws = passage.wheelset
    setup = track_setup(passage.track_dyn, start["d"])
    # the wheelset by blocks: its coordinates in the propagator's internal order
    wb = passage.ws_blocks
    order = wb.order
    sizes, P, S_inv = wb.flat()
    setup.update(
        ws_sizes=sizes,
        ws_P=P,
        ws_S_inv=S_inv,
        q_const=_f(start["q_const"][order]),
        Uw=_f(passage._Uw[order]),
        Cw=_f(passage._Cw),
        Phi=_f(ws.Phi[:, order]),
        Phi_conv=_f(ws.Phi_conv[:, order]),
        dx_m=passage.dx_m,
        x0=float(x0),
        ic0=int(ic0),
        nx=surfaces[0].nx,
        nodes_per_step=passage.nodes_per_step,
        n_run_in=passage.n_run_in,
        n_lap=passage.n_lap,
        mean_creepage_x=_f(rails.mean_creepage_x),
        mean_creepage_y=_f(rails.mean_creepage_y),
        spin_per_m=_f(rails.spin_per_m),
        rail_head_height_m=passage.rail_head_height_m,
        slip_weights=_f(np.array(increment_weights(passage.case.contact.scheme))),
        wear=wear or on_step is not None,
        q=_f(start["q"][order]),
        qd=_f(start["qd"][order]),
        qdd=_f(start["qdd"][order]),
        F6=_f(start["F6"]),
        psid=_f(start["psid0"]),
    )
    rail_setups = [
        _rail_setup(passage, r, s, mappers[r] if wear else None) for r, s in enumerate(surfaces)
    ]
    if threads is None:
        threads = auto_threads(passage)
    loop = _core.PassageLoop(setup, rail_setups)
    total = loop.steps_total
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=total, unit="step", desc="passage", leave=False, mininterval=0.5)
    done = 0
    rec_start = passage.n_run_in
    t_loop = time.perf_counter()
    while done < total:
        hooked = on_step is not None and done >= rec_start
        chunk = 1 if hooked else CHUNK_STEPS
        if on_step is not None and not hooked:
            chunk = min(chunk, rec_start - done)
        try:
            now = loop.advance(chunk, threads=bool(threads))
        except ConfigError as exc:
            raise _same_class(passage, exc) from None
        if hooked and on_step is not None:
            on_step(now - rec_start - 1, *_outcomes(passage, loop))
        if bar is not None:
            bar.update(now - done)
        done = now
    loop_time = time.perf_counter() - t_loop
    if bar is not None:
        bar.close()
    rec = loop.record()
    position = rec["position_m"]
    data: dict[str, FloatArray] = {name: rec[name] for name in RECORDED if name in rec}
    data["irregularity_m"] = np.stack(
        [np.interp(position, s.x_m, s.profile(0.0), period=passage.length_m) for s in surfaces]
    )
    data = {name: data[name] for name in RECORDED}
    times = dict(loop.times())
    loss = rec["contact_loss_steps"]
    wall = time.perf_counter() - t_wall
    # as the Python loop's: "rest" is all the wall time the four parts leave (the start too)
    times["rest"] = wall - (times["contact"] + times["track"] + times["wheelset"] + times["wear"])
    N = start["N"]
    return PassageResult(
        case=case,
        time_step_s=passage.dt_s,
        step_m=passage.dx_m,
        track_length_m=passage.length_m,
        position_m=position,
        data=data,
        contact_loss_steps=(int(loss[0]), int(loss[1])),
        wall_time_s=wall,
        contact_time_s=times["contact"],
        lap_periodicity=_lap_periodicity(data["normal_force_N"], rec["previous_normal_force_N"]),
        loop_residual_m=float(rec["loop_residual_m"]),
        static_normal_force_N=(float(N[0]), float(N[1])),
        timings_s=times,
        wear_depth_m=None if not wear else np.stack([loop.wear_depth(r) for r in (0, 1)]),
        surface_height_m=None if not wear else np.stack([s.z_m for s in surfaces]),
        x_m=surfaces[0].x_m,
        y_m=surfaces[0].y_m,
        build_time_s=passage.build_time_s,
        loop_time_s=loop_time,
    )
