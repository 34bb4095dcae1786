"""The time-domain vehicle–track interaction, checked against independent numbers.

Most cases use the Hertz + FASTSIM contact and a short cyclic track (5 bays, 3 m) so that a
passage takes seconds; the Kalker contact and the full track run in the slow cases and the
benchmark.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import xarray as xr

from railcorr import contact as rc
from railcorr.case import Case
from railcorr.cli import main
from railcorr.contact.fastsim import HertzNormal
from railcorr.errors import ConfigError, ConvergenceError, RailcorrError
from railcorr.interaction import WHEEL_OF_RAIL, Passage, PassageResult, initial_surfaces
from railcorr.interaction import passage as passage_module
from railcorr.interaction.vehicle import rigid_wheelset
from railcorr.surface import IrregularitySpec
from railcorr.wheelset import WheelsetConfig, build_wheelset

SHORT = {
    "vehicle": {"wheelset": "rigid", "speed_kmh": 100.0},
    "track": {"n_bays": 5},
    "contact": {"model": "hertz-fastsim", "element_size_m": 2e-3},
    "run": {"run_in_m": 9.0},
    "irregularity": {"kind": "none"},
}
COARSE_WHEELSET = {
    "max_harmonic": 2,
    "mesh_size_m": 0.04,
    "corner_mesh_size_m": 0.01,
    "max_frequency_Hz": 1500.0,
}


def _case(**sections: dict[str, Any]) -> Case:
    doc = {k: dict(val) for k, val in SHORT.items()}
    for name, table in sections.items():
        doc[name] = {**doc.get(name, {}), **table}
        if name == "irregularity":
            doc[name] = dict(table)
    return Case.from_dict(doc)


def _run(case: Case, **kw: Any) -> PassageResult:
    return Passage(case, **kw).run(initial_surfaces(case))


@pytest.fixture(scope="module")
def coarse_wheelset() -> Any:
    return build_wheelset(WheelsetConfig.from_dict(COARSE_WHEELSET))


def _harmonic(signal: np.ndarray, k: int) -> complex:
    """Complex amplitude of the k-th harmonic of a lap-periodic record."""
    n = signal.size
    return complex(2.0 * np.mean(signal * np.exp(-2j * np.pi * k * np.arange(n) / n)))


# ------------------------------------------------------------------ statics and symmetry
@pytest.mark.parametrize("wheelset", ["rigid", "flexible"])
def test_mean_normal_force_is_the_static_wheel_load(wheelset: str, coarse_wheelset: Any) -> None:
    """On a smooth rail at low speed the lap mean of N is axle_load/2 within 0.1 % (the issue's
    bar): over a lap-periodic motion the wheelset's vertical momentum returns, so the mean
    contact forces carry the static load exactly, whatever the sleeper-passing ripple."""
    # (the flexible wheelset at 2 mm needs 90 km/h: below its loop-gain bound, docs/interaction.md)
    speed = 30.0 if wheelset == "rigid" else 90.0
    case = _case(vehicle={"wheelset": wheelset, "speed_kmh": speed}, run={"run_in_m": 6.0})
    res = _run(case, wheelset=coarse_wheelset if wheelset == "flexible" else None)
    N = res["normal_force_N"]
    assert np.all(np.abs(N.mean(axis=1) / 100e3 - 1.0) < 1e-3)
    assert np.ptp(N) > 100.0  # the sleeper passing is there (not a trivially constant force)
    assert res.contact_loss_steps == (0, 0)


def test_identical_rails_and_opposite_creepages_give_identical_vertical_histories() -> None:
    """Rigid wheelset: the vertical problem is mirror-symmetric and the creepages enter only the
    tangential one, so N, w, u_z are the same on both rails to round-off — while the creep
    forces differ in sign (and, by the rail-bending creepage, slightly in size)."""
    case = _case(irregularity={"kind": "sinusoid", "wavelength_m": 0.11, "amplitude_m": 10e-6})
    res = _run(case)
    for name in ("normal_force_N", "rail_deflection_m", "wheel_displacement_m", "approach_m"):
        a, b = res[name]
        assert np.max(np.abs(a - b)) <= 1e-9 * np.max(np.abs(a)), name
    fx = res["force_x_N"]
    assert fx[0].mean() < 0.0 < fx[1].mean()  # ξ > 0 (low rail) pulls the wheel back


def test_mirrored_creepages_mirror_the_flexible_wheelset(coarse_wheelset: Any) -> None:
    """Flexible wheelset: swapping the creepages between the rails is the mirror image y → −y of
    the whole system (the spin Ω about y is unchanged by that mirror), so rail 0 of one run is
    rail 1 of the other."""
    irr = {"kind": "sinusoid", "wavelength_m": 0.11, "amplitude_m": 10e-6}
    a = _run(_case(vehicle={"wheelset": "flexible"}, irregularity=irr), wheelset=coarse_wheelset)
    b = _run(
        _case(
            vehicle={"wheelset": "flexible"},
            irregularity=irr,
            rails={"mean_creepage_x": [-0.002, 0.002]},
        ),
        wheelset=coarse_wheelset,
    )
    for name in ("normal_force_N", "force_x_N", "wheel_displacement_m"):
        scale = np.max(np.abs(a[name]))
        assert np.max(np.abs(a[name][0] - b[name][1])) <= 1e-7 * scale, name
        assert np.max(np.abs(a[name][1] - b[name][0])) <= 1e-7 * scale, name
    # lateral forces change sign under the mirror
    fy = np.max(np.abs(a["force_y_N"])) + 1.0
    assert np.max(np.abs(a["force_y_N"][0] + b["force_y_N"][1])) <= 1e-6 * fy


def test_rail_0_meets_the_wheel_on_its_side(coarse_wheelset: Any) -> None:
    """Rail 0 sits on the +y side (+d/2 in the track's sleeper roll); its wheel is the wheelset's
    contact at y = +y_c, in both wheelset models; a load on rail 0 rolls the sleepers with the
    rail-0 seat down and the wheelset about +x (M_x = y F_z > 0)."""
    from railcorr.interaction.vehicle import flexible_wheelset
    from railcorr.track import CyclicTrack, TrackParameters

    veh = _case().vehicle
    for ws in (flexible_wheelset(coarse_wheelset, veh), rigid_wheelset(veh, (-0.75, 0.75), 0.5)):
        assert ws.contact_y_m[WHEEL_OF_RAIL[0]] > 0.0 > ws.contact_y_m[WHEEL_OF_RAIL[1]]
    rigid = rigid_wheelset(veh, (-0.75, 0.75), 0.5)
    F = np.zeros(6)
    F[3 * WHEEL_OF_RAIL[0] + 2] = 1.0  # up on the wheel of rail 0
    assert (rigid.B @ F)[1] > 0.0  # roll about +x: the +y side rises
    track = CyclicTrack(TrackParameters(n_bays=5))
    y = track.static_state([1e5], [0.3], [0])
    _, theta = track.sleeper_bounce_roll(y)
    assert theta[0] > 0.0  # rail-0 seat down
    # an irregularity on rail 0 only shows up in rail 0's records
    res = _run(
        _case(
            irregularity={
                "kind": "sinusoid",
                "wavelength_m": 0.12,
                "amplitude_m": 5e-6,
                "same_on_both_rails": False,
            }
        )
    )
    k = round(3.0 / 0.12)
    n0, n1 = (abs(_harmonic(res["normal_force_N"][r], k)) for r in (0, 1))
    assert n0 > 2.5 * n1  # the other wheel feels it through the axle and the sleepers
    assert abs(_harmonic(res["irregularity_m"][0], k)) == pytest.approx(5e-6, rel=1e-6)
    assert np.all(res["irregularity_m"][1] == 0.0)


# ------------------------------------------------------------------ linear check
@pytest.mark.parametrize("wavelength_m", [0.05, 0.11, 0.3])
def test_small_sinusoid_matches_the_receptance_coupling(wavelength_m: float) -> None:
    """A 0.1 µm sinusoid: the normal force at the corrugation frequency against the coupled
    frequency-domain estimate N = z/(1/k_H + α_w + ᾱ_r) with the rigid wheelset's receptance
    α_w = −2/(mω²) (both wheels in phase), the track's symmetric point receptance averaged over
    a bay (the contact moves through it) and Hertz's tangent stiffness k_H = 1.5 N/δ.

    Tolerance 5 % in magnitude and 3° in phase: the receptance varies by ±15 % over a bay
    (mid-span vs above a sleeper), and the average misses its second-order (modulation) effect,
    measured here at ≤ 2 %."""
    irr = {"kind": "sinusoid", "wavelength_m": wavelength_m, "amplitude_m": 1e-7}
    case = _case(irregularity=irr)
    passage = Passage(case)
    surf = initial_surfaces(case)
    res = passage.run(surf)
    smooth = passage.run(initial_surfaces(case.replace(irregularity=IrregularitySpec("none"))))
    lam = surf[0].metadata["snapped_wavelength_m"]
    k = round(case.track.length_m / lam)
    dN = res["normal_force_N"][0] - smooth["normal_force_N"][0]
    td = _harmonic(dN, k) / _harmonic(res["irregularity_m"][0], k)
    f = case.vehicle.speed_m_s / lam
    w = 2.0 * math.pi * f
    st = HertzNormal(case.contact.geometry, case.contact.material).state(100e3)
    k_h = 1.5 * st.normal_force_N / st.approach_m
    alpha_w = -2.0 / (case.vehicle.wheelset_mass_kg * w * w)
    xs = np.arange(12) * 0.05
    alpha_r = np.mean(
        [passage.track.receptance([f], [x], [x], load="symmetric")[0, 0, 0] for x in xs]
    )
    fd = 1.0 / (1.0 / k_h + alpha_w + alpha_r)
    assert abs(td) / abs(fd) == pytest.approx(1.0, abs=0.05)
    assert abs(np.angle(td / fd, deg=True)) < 3.0


@pytest.mark.parametrize(
    ("wavelength_m", "vertical_only", "tol"), [(0.3, True, 0.01), (0.11, False, 0.05)]
)
def test_flexible_wheelset_matches_its_rotating_receptance(
    wavelength_m: float, vertical_only: bool, tol: float, coarse_wheelset: Any
) -> None:
    """The same check with the flexible rotating wheelset, α_w = H_zz(0,0) + H_zz(0,1) of its
    Eulerian receptance at speed (both wheels in phase). Near its low modes (92.6 Hz here) the
    creep forces couple torsion and bending into the vertical response (measured +20 % on |N|),
    which the vertical estimate leaves out: without the tangential coupling the time domain
    equals it to 0.2 %; with it, at 250 Hz, to 0.2 % too (bar 5 %)."""
    irr = {"kind": "sinusoid", "wavelength_m": wavelength_m, "amplitude_m": 1e-7}
    case = _case(irregularity=irr, vehicle={"wheelset": "flexible"})
    passage = Passage(case, wheelset=coarse_wheelset)
    if vertical_only:
        passage.use_wheelset(passage.wheelset.vertical_only())
    surf = initial_surfaces(case)
    res = passage.run(surf)
    smooth = passage.run(initial_surfaces(case.replace(irregularity=IrregularitySpec("none"))))
    lam = surf[0].metadata["snapped_wavelength_m"]
    k = round(case.track.length_m / lam)
    dN = res["normal_force_N"][0] - smooth["normal_force_N"][0]
    td = _harmonic(dN, k) / _harmonic(res["irregularity_m"][0], k)
    f = case.vehicle.speed_m_s / lam
    st = HertzNormal(case.contact.geometry, case.contact.material).state(100e3)
    H = coarse_wheelset.model.receptance(np.array([f]), case.vehicle.speed_kmh)[0]
    alpha_r = np.mean(
        [
            passage.track.receptance([f], [x], [x], load="symmetric")[0, 0, 0]
            for x in np.arange(12) * 0.05
        ]
    )
    fd = 1.0 / (st.approach_m / (1.5 * st.normal_force_N) + H[2, 2] + H[2, 5] + alpha_r)
    assert abs(td) / abs(fd) == pytest.approx(1.0, abs=tol)
    assert abs(np.angle(td / fd, deg=True)) < 3.0


# ------------------------------------------------------------------ rail-bending creepage
def test_rail_bending_creepage_is_the_beam_on_foundation_curvature_at_any_cut_off() -> None:
    """Rolling over the bent rail moves its running surface by h ψ̇ = −h V ψ′: the creepage
    shifts by h w″(x_c) = −h F/(4 β EI), β⁴ = k_f/(4 EI), for a Winkler beam on the pads and
    ballast in series (k_f per metre). The kept modes alone reach it only as 1/cut-off (77 %
    at 2.5 kHz); with the truncated modes' quasi-static rotation (−V Q′(0) F) the shift must
    match the beam within 5 % (discrete supports) and not depend on the cut-off (1 %)."""
    offsets = []
    for cutoff in (1500.0, 5000.0):
        case = _case(track={"n_bays": 10, "rail_mode_cutoff_Hz": cutoff})
        res = _run(case)
        off = np.mean(res["creepage_x"], axis=1) - np.array(case.rails.mean_creepage_x)
        p = case.track
        kp, kb = p.railpad_stiffness_N_m, p.ballast_stiffness_N_m
        k_f = kp * kb / (kp + kb) / p.sleeper_spacing_m
        EI = p.rail.bending_stiffness_N_m2
        beta = (k_f / (4.0 * EI)) ** 0.25
        beam = -p.rail_head_height_m * np.mean(res["normal_force_N"], axis=1) / (4.0 * beta * EI)
        np.testing.assert_allclose(off, beam, rtol=0.05)
        offsets.append(off)
    np.testing.assert_allclose(offsets[0], offsets[1], rtol=0.01)


# ------------------------------------------------------------------ power balance
def _energy_ratio(scheme: str, element_m: float) -> float:
    """Frictional dissipation over the creep forces' work, per metre, over a lap (smooth rail)."""
    case = _case(contact={"scheme": scheme, "element_size_m": element_m})
    passage = Passage(case)
    wheel = passage.wheels[0]
    dA = wheel.grid.element_area_m2
    H_over_k = 1.0 / case.wear.coefficient_per_Pa
    diss = np.zeros(2)

    def hook(j: int, ic: int, outs: Any) -> None:
        for r in (0, 1):
            diss[r] += case.contact.friction * H_over_k * float(outs[r].wear_m.sum()) * dA

    res = passage.run(initial_surfaces(case), on_step=hook)
    work = (
        -np.sum(res["force_x_N"] * res["creepage_x"] + res["force_y_N"] * res["creepage_y"], axis=1)
        * res.step_m
    )
    return float(np.max(np.abs(diss / work - 1.0)))


def test_power_balance_converges_in_the_step() -> None:
    """Creep work per metre = frictional dissipation summed over the patch (every slipping point
    carries μ p_n), Hertz + FASTSIM over a lap: the paper's one-element difference falls short at
    first order in the step (measured 43 % at 2 mm, 27 % at 1 mm, 16 % at 0.5 mm; docs/fastsim.md),
    BDF3 by far less (6.8 %, 1.9 %)."""
    coarse, fine = _energy_ratio("paper", 2e-3), _energy_ratio("paper", 1e-3)
    assert 0.3 < coarse < 0.55 and 0.5 * coarse < fine < 0.7 * coarse
    bdf3_coarse, bdf3_fine = _energy_ratio("bdf3", 2e-3), _energy_ratio("bdf3", 1e-3)
    assert bdf3_coarse < 0.2 * coarse and bdf3_fine < 0.4 * bdf3_coarse


# ------------------------------------------------------------------ time step, loss of contact
def test_hertz_passage_converges_in_the_time_step() -> None:
    """The trapezoidal rule with the contact solved in the step: halving the step reduces the
    difference of the normal-force history at the same positions by about 4 (second order)."""
    irr = {"kind": "sinusoid", "wavelength_m": 0.11, "amplitude_m": 10e-6}
    hist = []
    for step in (2e-3, 1e-3, 0.5e-3):
        res = _run(_case(irregularity=irr, run={"step_m": step, "run_in_m": 6.0}))
        n = round(2e-3 / step)
        hist.append(res["normal_force_N"][0][n - 1 :: n])
    e1 = np.max(np.abs(hist[0] - hist[1]))
    e2 = np.max(np.abs(hist[1] - hist[2]))
    assert e1 / e2 > 2.8, (e1, e2)


def test_loss_of_contact_gives_zero_force_and_is_counted() -> None:
    irr = {"kind": "sinusoid", "wavelength_m": 0.05, "amplitude_m": 200e-6}
    # the peaks reach 2.3 times the static load: the grid must hold their ellipse
    case = _case(
        irregularity=irr,
        vehicle={"speed_kmh": 150.0},
        run={"run_in_m": 3.0},
        contact={"margin": 1.8},
    )
    res = _run(case)
    lost = res.contact_loss_steps
    assert lost[0] > 0 and lost[0] == int(np.sum(res["normal_force_N"][0] == 0.0))
    assert np.all(res["normal_force_N"] >= 0.0)


def test_an_ellipse_outgrowing_the_fastsim_grid_is_refused_by_name() -> None:
    irr = {"kind": "sinusoid", "wavelength_m": 0.05, "amplitude_m": 200e-6}
    case = _case(irregularity=irr, vehicle={"speed_kmh": 150.0}, run={"run_in_m": 3.0})
    with pytest.raises(ConfigError, match="outgrows the FASTSIM grid") as err:
        _run(case)
    assert err.value.field == "contact.margin"


# ------------------------------------------------------------------ low speeds
def test_a_slow_vehicle_runs_at_the_static_load_or_is_refused_by_name() -> None:
    """At 20 km/h (rigid wheelset, 2 mm) the step's explicit loop gain is about 0.2: the passage
    runs explicitly and the smooth rail carries the static load. At 1 km/h the gain is ~90 (the
    creep damping on the wheelset within a 7 ms step): "auto" takes the implicit step, and the
    explicit one asked for is refused before anything runs, naming the key and what would run."""
    slow = _case(vehicle={"speed_kmh": 20.0}, run={"run_in_m": 3.0})
    p = Passage(slow)
    assert 0.1 < p.cross_gain < 0.4  # measured 0.21
    assert p.coupling == "explicit"
    res = p.run(initial_surfaces(slow))
    N = res["normal_force_N"]
    # the mean is the static load; the sleepers modulate it (with a kink at each: the point
    # supports under a Timoshenko rail), with no numerical ringing: the periods under 4 steps
    # hold a small share of the variance (measured 1e-3; a step-to-step instability puts most
    # of it there)
    np.testing.assert_allclose(N.mean(axis=1), res.static_normal_force_N, rtol=1e-4)
    for n in N:
        power = np.abs(np.fft.rfft(n - n.mean())) ** 2
        assert power[n.size // 4 :].sum() < 1e-2 * power.sum()
    assert Passage(_case(vehicle={"speed_kmh": 1.0})).coupling == "implicit"
    with pytest.raises(
        ConfigError, match=r"set run.coupling = .*shorten run.step_m to about .* or run above"
    ) as e:
        Passage(_case(vehicle={"speed_kmh": 1.0}, run={"coupling": "explicit"}))
    assert e.value.field == "run.coupling"


def test_the_rigid_slip_takes_the_transports_difference_or_the_wheel_rings(
    coarse_wheelset: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The flexible wheelset at 40 km/h on a smooth rail, FASTSIM with BDF3 at 1 mm: the lateral
    force is the sleeper-passing ripple, ~60 N rms (no lateral creepage). With the structures'
    motion entering the local shift as its last increment alone (BDF1 against the BDF3
    transport: the stick force half a step late, a negative damping ωΔt/4) the wheel's axial
    mode on the contact's stiffness settles into a limit cycle near 900 Hz with F_y ~10 kN rms,
    the defect behind the old low-speed bound (docs/interaction.md, "Low speeds")."""
    case = _case(
        vehicle={"wheelset": "flexible", "speed_kmh": 40.0},
        contact={"element_size_m": 1e-3},
        run={"run_in_m": 3.0},
    )
    p = Passage(case, wheelset=coarse_wheelset)
    assert p.coupling == "explicit"  # gain 0.39: below the automatic switch
    clean = p.run(initial_surfaces(case))["force_y_N"]
    assert np.max(np.std(clean, axis=1)) < 500.0
    import railcorr.interaction.compiled as compiled_module

    for mod in (passage_module, compiled_module):
        monkeypatch.setattr(mod, "increment_weights", lambda scheme: (1.0,))
    ringing = Passage(case, wheelset=coarse_wheelset).run(initial_surfaces(case))["force_y_N"]
    assert np.min(np.std(ringing, axis=1)) > 5e3


def test_the_implicit_step_equals_the_explicit_one_where_both_run(
    coarse_wheelset: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    """At 40 km/h (flexible, FASTSIM, 1 mm, a 40 mm corrugation; gain 0.39) the implicit step
    iterated to 1e-6 of the wheel load gives every force history of the explicit step to 1e-4
    of the wheel load (measured 1.4, 1.2 and 4.3 N on N, F_x, F_y, 14–43 % of the bar: the
    explicit step's extrapolated coupling terms, falling 6–10× at half the step), in 1–3 solves
    a step; cut at one solve, it fails by name."""
    doc = dict(
        vehicle={"wheelset": "flexible", "speed_kmh": 40.0},
        contact={"element_size_m": 1e-3},
        run={"run_in_m": 3.0},
        irregularity={"kind": "sinusoid", "wavelength_m": 0.04, "amplitude_m": 5e-6},
    )
    ex = Passage(_case(**doc), wheelset=coarse_wheelset)
    res_ex = ex.run(initial_surfaces(ex.case))
    doc["run"] = {"run_in_m": 3.0, "coupling": "implicit"}
    im = Passage(_case(**doc), wheelset=coarse_wheelset)
    res_im = im.run(initial_surfaces(im.case))
    assert 1.0 < im.solves_per_step < 3.0
    load = float(np.mean(res_ex["normal_force_N"]))
    for name in ("normal_force_N", "force_x_N", "force_y_N"):
        assert np.max(np.abs(res_ex[name] - res_im[name])) < 1e-4 * load, name
    monkeypatch.setattr(passage_module, "MAX_COUPLING_SOLVES", 1)
    with pytest.raises(
        ConvergenceError, match=r"implicit vehicle–track step at step 1 .*run\.coupling"
    ):
        Passage(_case(**doc), wheelset=coarse_wheelset).run(initial_surfaces(im.case))


@pytest.fixture(scope="module")
def default_wheelset() -> Any:
    return build_wheelset(WheelsetConfig.from_dict({}))


@pytest.mark.parametrize("wheelset", ["rigid", "flexible"])
def test_slow_rolling_gives_the_quasi_static_creep_forces(
    wheelset: str, default_wheelset: Any
) -> None:
    """Metro and tram speeds, 5, 10 and 20 km/h on a smooth rail (Kalker, 1 mm, the default
    step), with the rigid and the default flexible wheelset (explicit gains 1.5, 0.39, 0.10 and
    20, 7.5, 2.5: "auto" takes the implicit step from 1 on): the lap's mean F_x is steady
    rolling (an independent steady solve for the lap's mean normal force and creepage) to 1e-6,
    1e-6, 2e-4 (rigid; measured 2e-8, 1e-7, 6e-5) and 1e-5, 1e-4, 5e-4 (flexible; measured
    4.5e-6, 3.9e-5, 2.2e-4: the implicit step's tolerance, 1e-6 of the load, is ~5e-6 of F_x),
    departing as the speed grows (the non-steady terms), with no lateral force beyond the
    sleepers' ripple. The creepage is the prescribed one
    shifted by the rail's bending under the load (the head's surface strain, ~8 % of 0.2 %:
    both rails alike)."""
    worst = []
    bars = (1e-6, 1e-6, 2e-4) if wheelset == "rigid" else (1e-5, 1e-4, 5e-4)
    for v, tol in zip((5.0, 10.0, 20.0), bars, strict=True):
        case = _case(
            vehicle={"speed_kmh": v, "wheelset": wheelset},
            contact={"model": "kalker", "element_size_m": 1e-3},
            run={"run_in_m": 3.0},
        )
        p = Passage(case, wheelset=default_wheelset if wheelset == "flexible" else None)
        res = p.run(initial_surfaces(case))
        err = 0.0
        for r in (0, 1):
            w = p.wheels[r]
            n = rc.solve_normal(
                w.mesh, w._h_geo, normal_force_N=float(res["normal_force_N"][r].mean()), tol=1e-10
            )
            qs = rc.solve_tangential(
                w.mesh,
                n,
                friction=case.contact.friction,
                steady=True,
                creepage_x=float(res["creepage_x"][r].mean()),
                creepage_y=float(res["creepage_y"][r].mean()),
                spin_per_m=case.rails.spin_per_m[r],
                tol=1e-9,
            )
            err = max(err, abs(res["force_x_N"][r].mean() / qs.force_x_N - 1.0))
            fy_bar = 1e-3 if wheelset == "rigid" else 1e-2
            assert np.std(res["force_y_N"][r]) < fy_bar * abs(qs.force_x_N), (v, r)
            if wheelset == "rigid":
                shift = res["creepage_x"][r].mean() - case.rails.mean_creepage_x[r]
                assert -3e-4 < shift < -1e-4, shift
        assert err < tol, (v, err)
        worst.append(err)
    assert worst[2] > worst[0]


def test_the_loop_gain_follows_the_step_and_the_speed() -> None:
    """The explicit loop's gain grows like Δx/V² (the wheel's compliance within a step ∝ Δt²,
    the creepage = displacement/Δx): halving the step halves it, doubling the speed quarters it
    (within 15 %: the track's and the modes' share scale differently)."""
    g = Passage(_case(vehicle={"speed_kmh": 20.0})).cross_gain
    g_half = Passage(
        _case(vehicle={"speed_kmh": 20.0}, contact={"element_size_m": 1e-3})
    ).cross_gain
    g_fast = Passage(_case(vehicle={"speed_kmh": 40.0})).cross_gain
    assert g_half / g == pytest.approx(0.5, rel=0.15)
    assert g_fast / g == pytest.approx(0.25, rel=0.15)


# ------------------------------------------------------------------ the file and the command
def test_passage_command_writes_the_file_other_tools_read(tmp_path: Path, capsys: Any) -> None:
    case_file = tmp_path / "case.toml"
    case_file.write_text(
        "[vehicle]\nwheelset = 'rigid'\n[track]\nn_bays = 5\n[contact]\n"
        "model = 'hertz-fastsim'\nelement_size_m = 2e-3\n[run]\nrun_in_m = 3.0\n",
        encoding="utf-8",
    )
    out = tmp_path / "p.nc"
    args = ["passage", str(case_file), "--out", str(out), "--json", "--no-progress"]
    assert main(args) == 0
    import json

    summary = json.loads(capsys.readouterr().out)
    assert set(summary) == {
        "steps",
        "time_step_s",
        "wall_time_s",
        "contact_time_s",
        "build_time_s",
        "loop_time_s",
        "rails",
    }
    # the models' build and the time loop reported apart: each a real, positive part of the
    # run (the loop within the run's wall time, the contact within the loop)
    build, loop = summary["build_time_s"], summary["loop_time_s"]
    assert build > 0.0 and 0.0 < loop < summary["wall_time_s"]
    assert summary["contact_time_s"] < loop
    assert set(summary["rails"][0]) == {
        "mean_normal_force_N",
        "min_normal_force_N",
        "max_normal_force_N",
        "mean_force_x_N",
        "contact_loss_steps",
        "wear_volume_m3",  # the wear of the passage (docs/growth.md)
        "max_wear_depth_m",
    }
    ds = xr.open_dataset(out, engine="h5netcdf")
    assert dict(ds.sizes) == {"rail": 2, "step": 1500, "x_m": 1500, "y_m": 61}
    assert ds["wear_depth_m"].dims == ("rail", "x_m", "y_m") == ds["surface_height_m"].dims
    assert float(ds["wear_depth_m"].min()) >= 0.0
    for name in (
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
    ):
        assert ds[name].dims == ("rail", "step"), name
    assert ds["position_m"].dims == ("step",)
    assert float(ds["position_m"].min()) >= 0.0 and float(ds["position_m"].max()) < 3.0
    for attr in (
        "config_toml",
        "speed_kmh",
        "time_step_s",
        "track_length_m",
        "contact_model",
        "wheelset",
        "railcorr_version",
        "wall_time_s",
        "contact_time_s",
        "build_time_s",
        "loop_time_s",
        "lap_periodicity",
    ):
        assert attr in ds.attrs, attr
    assert (ds.attrs["build_time_s"], ds.attrs["loop_time_s"]) == (build, loop)
    back = PassageResult.load(out)
    assert (back.build_time_s, back.loop_time_s) == (build, loop)
    echo = Case.from_dict(__import__("tomllib").loads(ds.attrs["config_toml"]))
    assert echo == Case.from_toml(case_file)
    ds.close()


def test_a_failed_run_leaves_no_file_and_names_the_step(tmp_path: Path) -> None:
    """A Kalker potential area sized for the static load, overrun by a deep irregularity: the
    error names the step and the position, and no partial passage file is written."""
    case = _case(
        contact={"model": "kalker", "element_size_m": 2e-3, "margin": 1.0},
        irregularity={"kind": "sinusoid", "wavelength_m": 0.3, "amplitude_m": 120e-6},
    )
    out = tmp_path / "p.nc"
    with pytest.raises(RailcorrError, match=r"step \d+ \(x = "):
        res = _run(case)
        res.save(out)
    assert not out.exists() and not list(tmp_path.iterdir())


def test_bad_surfaces_are_refused() -> None:
    case = _case()
    other = _case(track={"n_bays": 6})
    with pytest.raises(ConfigError, match="covers"):
        Passage(case).run(initial_surfaces(other))
