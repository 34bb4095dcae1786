"""The linear screening model (railcorr.screening): each transfer function against a closed form
in a limit, a sign/factor test, and the screening W against `railcorr run` (docs/screening.md)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from railcorr.case import Case
from railcorr.contact.fastsim import HertzNormal
from railcorr.contact.kernel import ContactMesh, PotentialArea, hertz_for, solve_normal
from railcorr.errors import ConfigError
from railcorr.interaction.vehicle import flexible_wheelset
from railcorr.screening import Cache, Screen, ScreenSettings, Terms, single_threaded_blas
from railcorr.screening.contact import OperatingPoint, measure_contact
from railcorr.screening.crosscheck import check_lines, multisine_case, time_domain_W
from railcorr.screening.filters import WEIGHTS, ellipse_average, ellipse_average_numeric
from railcorr.screening.model import growth_rate, solve_loop
from railcorr.screening.track import MovingTrack
from railcorr.screening.wheelset import WheelsetReceptance, at_speed
from railcorr.track import CyclicTrack, TrackParameters
from railcorr.wheelset import WheelsetConfig, build_wheelset

#: A short, fast case: rigid wheelset, Hertz + FASTSIM at 2 mm, four bays (2.4 m).
SHORT = {
    "vehicle": {"wheelset": "rigid", "speed_kmh": 100.0},
    "track": {"n_bays": 4},
    "contact": {"model": "hertz-fastsim", "element_size_m": 2e-3},
    "run": {"run_in_m": 7.2, "passages": 1},
}
COARSE_WHEELSET = {
    "max_harmonic": 2,
    "mesh_size_m": 0.04,
    "corner_mesh_size_m": 0.01,
    "max_frequency_Hz": 1500.0,
}

#: Coarser still (n = 0, 1; 3.5 s to build on the loaded VM): the receptance's algebra only.
TINY_WHEELSET = {
    "max_harmonic": 1,
    "mesh_size_m": 0.06,
    "corner_mesh_size_m": 0.02,
    "max_frequency_Hz": 1500.0,
}


def _case(**sections: dict[str, Any]) -> Case:
    doc: dict[str, dict[str, Any]] = {k: dict(v) for k, v in SHORT.items()}
    for name, table in sections.items():
        doc[name] = {**doc.get(name, {}), **table}
    return Case.from_dict(doc)


@pytest.fixture(scope="module")
def coarse_wheelset() -> Any:
    return build_wheelset(WheelsetConfig.from_dict(COARSE_WHEELSET))


@pytest.fixture(scope="module")
def tiny_wheelset() -> Any:
    return build_wheelset(WheelsetConfig.from_dict(TINY_WHEELSET))


# ------------------------------------------------------------------ the contact filter
@pytest.mark.parametrize("weight", list(WEIGHTS))
def test_contact_filter_closed_forms_are_the_ellipse_averages(weight: str) -> None:
    """Eqs S2a–S2c against quadrature over the ellipse (any a/b: the average depends on ka)."""
    for ka in (0.05, 0.7, 2.0, math.pi, 5.5, 11.0):
        for ratio in (0.4, 1.0, 2.5):
            exact = ellipse_average_numeric(ka, weight, semi_axis_ratio=ratio)
            assert ellipse_average(ka, weight) == pytest.approx(exact, abs=1e-10)
    assert ellipse_average(0.0, weight) == 1.0


def test_kalker_normal_force_filters_the_roughness_with_the_punch_weight() -> None:
    """Kalker's normal solution (the kernel, static) under a small sinusoid at fixed approach:
    ΔN = −k_N sinc(ka) r̂ (eq S2a, the flat punch's weight by reciprocity), not the Hertz
    pressure's nor the area's weight. Measured within 1.5 % of k_N r̂ for ka ≤ 2."""
    case = Case.from_toml(None)
    c = case.contact
    hz = hertz_for(c.geometry, c.material, normal_force_N=100e3)
    mesh = ContactMesh(PotentialArea.from_hertz(0.5e-3, hz, margin=1.3), c.material)
    h0 = mesh.undeformed_distance(c.geometry)
    base = solve_normal(mesh, h0, normal_force_N=100e3, tol=1e-10)
    delta = base.approach_m
    dd = 1e-8
    kN = (
        solve_normal(mesh, h0, approach_m=delta + dd, tol=1e-10).normal_force_N
        - solve_normal(mesh, h0, approach_m=delta - dd, tol=1e-10).normal_force_N
    ) / (2 * dd)
    a = hz.semi_axis_x_m
    amp = 5e-9
    for lam in (0.12, 0.06, 0.035, 0.025):
        k = 2 * math.pi / lam
        got = 0j
        for phase, w in ((0.0, 1.0), (0.5 * math.pi, 1j)):
            # a crest (z > 0) reduces the undeformed distance: h = h0 − z
            h = h0 - amp * np.cos(k * mesh.x + phase)
            dN = solve_normal(mesh, h, approach_m=delta, tol=1e-10).normal_force_N
            got += w * (dN - base.normal_force_N)
        f = got / (kN * amp)
        punch = float(ellipse_average(k * a, "punch"))
        assert abs(f - punch) < 0.015 * abs(punch), (lam, f, punch)
        if k * a > 0.8:
            assert abs(f - float(ellipse_average(k * a, "pressure"))) > 0.03


# ------------------------------------------------------------------ the contact's response
@pytest.fixture(scope="module")
def fastsim_transfer() -> Any:
    case = _case()
    op = OperatingPoint(100e3, 0.002, 0.0, 0.0)
    return case, op, measure_contact(case, op, 0.02, run_length_m=1.0)


def _steady_fastsim(case: Case, N: float, xi: float, grid_N: float = 100e3) -> float:
    """F_x of steady rolling on the grid the time domain builds for ``grid_N`` (the grid is
    fixed by the static load, as in `railcorr run`: a load change moves the ellipse over it)."""
    from railcorr.interaction.contacts import HertzFastsimWheel
    from railcorr.surface import RailSurface

    w = HertzFastsimWheel(case.contact, grid_N, case.wear, case.step_m)
    w.attach(RailSurface.flat(1.0, case.rail_spacing_m, case.rails.lateral_nodes_m))
    o = None
    for _ in range(80):
        o = w.step(
            0,
            0.0,
            approach_m=None,
            normal_force_N=N,
            creepage_x=xi,
            creepage_y=0.0,
            spin_per_m=0.0,
            want_wear=False,
        )
    assert o is not None
    return float(o.force_x_N)


def test_non_steady_response_tends_to_the_steady_creep_curve_slope(fastsim_transfer: Any) -> None:
    """T_ξ and T_N at the longest line (λ = 1 m, ka = 0.047) against central differences of the
    steady creep curve F_x(ξ, N) on the same grid: magnitudes within 0.1 %, the phase lag under
    2° (it is O(ka): 1.0° measured) and growing towards short wavelengths."""
    case, op, ct = fastsim_transfer
    i = int(np.argmax(ct.wavelength_m))
    h = 5e-6  # FASTSIM's creep curve is piecewise smooth: a local slope needs a small step
    dFdxi = (
        _steady_fastsim(case, op.normal_force_N, op.creepage_x + h)
        - _steady_fastsim(case, op.normal_force_N, op.creepage_x - h)
    ) / (2 * h)
    dN = 200.0
    dFdN = (
        _steady_fastsim(case, op.normal_force_N + dN, op.creepage_x)
        - _steady_fastsim(case, op.normal_force_N - dN, op.creepage_x)
    ) / (2 * dN)
    assert abs(ct.force[i, 0, 1]) == pytest.approx(abs(dFdxi), rel=1e-3)
    assert abs(ct.force[i, 0, 0]) == pytest.approx(abs(dFdN), rel=1e-3)
    assert dFdxi < 0.0 and dFdN < 0.0  # ξ > 0 pulls the wheel back, harder under more load
    ph = np.degrees(np.angle(ct.force[:, 0, :2]))
    assert np.all(np.abs(np.abs(ph[i]) - 180.0) < 2.0), ph[i]
    # the lag grows with ka: the phase moves away from 180° towards shorter wavelengths
    assert abs(abs(ph[-1, 1]) - 180.0) > 20.0


def test_hertz_contact_sees_the_rail_at_its_centre(fastsim_transfer: Any) -> None:
    """Hertz's normal compliance is 2δ/(3N) (k_H = 3N/(2δ)) at every wavelength, its filter
    exactly 1 (the time domain reads z at the centre), and it has no direct rail term."""
    case, op, ct = fastsim_transfer
    hz = HertzNormal(case.contact.geometry, case.contact.material).state(op.normal_force_N)
    kH = 1.5 * op.normal_force_N / hz.approach_m
    np.testing.assert_allclose(1.0 / ct.approach[:, 0], kH, rtol=2e-4)
    assert np.all(ct.approach[:, 3] == -1.0)
    assert np.all(ct.force[:, :, 3] == 0.0) and np.all(ct.wear[:, 3] == 0.0)


def test_zero_creepage_gives_no_tangential_wear(fastsim_transfer: Any) -> None:
    """Rolling without creepage: no slip, hence no Archard wear to first order (the slip of a
    perturbation around ξ = 0 is |Δξ|-like: its wear has no fundamental), no creep force from
    the load; with ξ = 0.2 % the same runs wear."""
    case, op, ct = fastsim_transfer
    zero = measure_contact(case, OperatingPoint(100e3, 0.0, 0.0, 0.0), 0.02, run_length_m=1.0)
    scale = np.abs(ct.wear[:, :3] * np.array([op.normal_force_N, 1e-3, 1e-3])).max()
    assert scale > 0.0
    got = np.abs(zero.wear[:, :3] * np.array([op.normal_force_N, 1e-3, 1e-3])).max()
    assert got < 1e-6 * scale
    assert zero.mean_wear_m == 0.0 and abs(zero.mean_force_x_N) < 1e-6
    assert np.abs(zero.force[:, 0, 0]).max() < 1e-9


# ------------------------------------------------------------------ the structures
def test_moving_track_at_rest_is_the_bay_average_of_the_receptance() -> None:
    """Eq S8 at V = 0 against the track's own receptance averaged over 192 positions of a bay
    (load on rail 0, response on both rails): with 6 periods of truncated harmonics summed,
    within 1e-5 of the point receptance (measured ≤ 4.7e-6, the positions' midpoint rule);
    the default (one period) within 5e-4 (measured 2.6e-4 at 1500 Hz, 1e-4 at 700 Hz)."""
    tr = CyclicTrack(TrackParameters())
    f = np.array([30.0, 77.0, 268.0, 700.0, 1500.0])
    xs = (np.arange(192) + 0.5) / 192 * tr.params.sleeper_spacing_m
    ref = [
        np.diagonal(tr.receptance(f, xs, xs, load="single", response_rail=rr), 0, 1, 2).mean(1)
        for rr in (0, 1)
    ]
    for periods, tol in ((6, 1e-5), (1, 5e-4)):
        got = MovingTrack(tr, extra_periods=periods).receptance(2 * np.pi * f, 0.0).alpha
        for rr in (0, 1):
            err = np.abs(got[:, rr, 0] - ref[rr]) / np.abs(got[:, 0, 0])
            assert np.all(err < tol), (periods, rr, err)


def test_rail_bending_creepage_of_the_moving_load_has_the_beam_sign_and_size() -> None:
    """The sign/factor test of the creepage loop's rail term: under the moving static loads the
    rail surface's motion −h ψ̇/V (eqs S9, S16) is h w″ at the load, negative (the compressed top
    fibre moves back towards the load) and within 3 % of the beam on pads and ballast in series,
    −hF/(4βEI) (the time domain: −2.2 % of it, docs/interaction.md). A lost factor ½ on the
    modal flexibilities or a wrong sign of the convective term would miss by far."""
    p = TrackParameters()
    tr = CyclicTrack(p)
    mt = MovingTrack(tr)
    V = 142.0 / 3.6
    F = 100e3
    rec = mt.receptance(np.array([2 * np.pi * 1e-3]), V)
    xi = -p.rail_head_height_m * float(np.real(rec.psi_dot[0, 0, :].sum())) * F / V
    kp, kb = p.railpad_stiffness_N_m, p.ballast_stiffness_N_m
    k_f = kp * kb / (kp + kb) / p.sleeper_spacing_m
    EI = p.rail.bending_stiffness_N_m2
    beta = (k_f / (4 * EI)) ** 0.25
    ref = -p.rail_head_height_m * F / (4 * beta * EI)
    assert xi < 0.0
    assert xi == pytest.approx(ref, rel=0.03)
    # it grows with the head height, not with the speed (−h ψ̇/V = h w″)
    rec2 = mt.receptance(np.array([2 * np.pi * 1e-3]), 2 * V)
    xi2 = -p.rail_head_height_m * float(np.real(rec2.psi_dot[0, 0, :].sum())) * F / (2 * V)
    assert xi2 == pytest.approx(xi, rel=0.02)


def test_wheelset_receptance_and_speed_shift(tiny_wheelset: Any) -> None:
    """The eigen-decomposition equals direct solves of s²M + sC + K; the wheelset moved to
    another speed (eq 3's Ω terms) equals railcorr's own at that speed."""
    case = _case(vehicle={"wheelset": "flexible"})
    v1 = case.vehicle
    v2 = type(v1)(**{**v1.to_dict(), "speed_kmh": 190.0})
    ws1, ws2 = flexible_wheelset(tiny_wheelset, v1), flexible_wheelset(tiny_wheelset, v2)
    moved = at_speed(ws1, tiny_wheelset.model, v1.speed_kmh, 190.0)
    for name in ("C", "K", "f0", "Phi_conv"):
        np.testing.assert_allclose(
            getattr(moved, name), getattr(ws2, name), atol=1e-9 * np.abs(getattr(ws2, name)).max()
        )
    wr = WheelsetReceptance(moved)
    s = 2j * np.pi * np.array([33.0, 361.0, 1200.0])
    Hu, Hc = wr.receptance(s)
    for j, sj in enumerate(s):
        Z = sj * sj * ws2.M + sj * ws2.C + ws2.K
        q = np.linalg.solve(Z, ws2.B)
        np.testing.assert_allclose(Hu[j], ws2.Phi @ q, atol=1e-6 * np.abs(ws2.Phi @ q).max())
        np.testing.assert_allclose(
            Hc[j], ws2.Phi_conv @ q, atol=1e-6 * np.abs(ws2.Phi_conv @ q).max()
        )


# ------------------------------------------------------------------ the loop
def test_rigid_structures_leave_the_hertz_contact_alone() -> None:
    """With a rigid track and a rigid wheelset (zero receptances) the loop is the contact alone:
    ΔN = k_N f r̂ (eq S13), no creepage, ΔF_x = T_N ΔN + T_r r̂ and ŵ = W_N ΔN + W_r r̂; with
    independent rails nothing crosses."""
    n = 3
    rng = np.random.default_rng(0)
    contact = []
    for _ in (0, 1):
        force = rng.normal(size=(n, 2, 4)) + 1j * rng.normal(size=(n, 2, 4))
        wear = rng.normal(size=(n, 4)) + 1j * rng.normal(size=(n, 4))
        appr = np.zeros((n, 4), dtype=complex)
        appr[:, 0] = 1.0 / 1.46e9
        appr[:, 3] = -(0.5 + 0.1j * rng.normal(size=n))
        contact.append((force, wear, appr))
    z6 = np.zeros((n, 6, 6), dtype=complex)
    z2 = np.zeros((n, 2, 2), dtype=complex)
    ones = np.ones(n, dtype=complex)
    for ex in ("same", "independent"):
        res = solve_loop(
            z6,
            z6,
            z2,
            z2,
            contact,
            Dop=1j * ones,
            Aop=ones,
            speed_m_s=30.0,
            head_height_m=0.09,
            excitation=ex,
        )
        for r in (0, 1):
            force, wear, appr = contact[r]
            N = -appr[:, 3] / appr[:, 0]
            np.testing.assert_allclose(res["normal_force"][r], N, rtol=1e-12)
            np.testing.assert_allclose(res["creepage_x"][r], 0.0, atol=1e-20)
            np.testing.assert_allclose(
                res["force_x"][r], force[:, 0, 0] * N + force[:, 0, 3], rtol=1e-12
            )
            np.testing.assert_allclose(res["wear"][r], wear[:, 0] * N + wear[:, 3], rtol=1e-12)


def test_the_wear_phase_convention() -> None:
    """W in anti-phase with the roughness (wear in the troughs, ±180°) grows: γ = ln|1 − W| ≈
    −Re W > 0; in phase (0°) decays; a quadrature W (±90°) only travels, γ = |W|²/2 (second
    order). The band's γ is the energetic mean (docs/conventions.md; railcorr run's reading)."""
    from railcorr.screening.results import _deg

    W = np.array([-1e-6, 1e-6, 1e-6j, -1e-6 + 1e-6j, -0.5])
    exact = np.log(np.abs(1.0 - W))
    np.testing.assert_allclose(growth_rate(W), exact, rtol=1e-9, atol=1e-15)
    assert growth_rate(W)[0] == pytest.approx(1e-6, rel=1e-5)
    assert growth_rate(W)[1] == pytest.approx(-1e-6, rel=1e-5)
    assert growth_rate(W)[2] == pytest.approx(0.5e-12, rel=1e-5)
    band = growth_rate(np.array([[-1e-6, -3e-6]]), axis=1)
    assert band[0] == pytest.approx(0.5 * math.log(0.5 * ((1 + 1e-6) ** 2 + (1 + 3e-6) ** 2)))
    assert abs(_deg(np.array([-1e-6]))[0]) == 180.0
    assert _deg(np.array([1e-6]))[0] == 0.0


# ------------------------------------------------------------------ against the time domain
def _multisine_case(tmp: Path, lines: list[int], amp: float, **sections: dict[str, Any]) -> Case:
    """The short case with a sum of sinusoids of amplitude ``amp`` on the lines (both rails)."""
    return multisine_case(_case(**sections), lines, amp, tmp)


#: Lines of the 2.4 m track: 267, 104 and 38.7 mm, none on (or beating with each other through)
#: a sleeper harmonic (m ≡ 0 mod 4 and pairwise differences ≢ 0 mod 4).
LINES = [9, 23, 62]


@pytest.mark.parametrize(
    ("bay_loads", "tol", "tol_deg"),
    [(1, 0.05, 3.0), pytest.param(5, 0.03, 1.0, marks=pytest.mark.slow)],
)
def test_screening_W_against_railcorr_run_hertz_fastsim(
    tmp_path: Path, bay_loads: int, tol: float, tol_deg: float
) -> None:
    """W of the linear model against one passage of `railcorr run` (rigid wheelset, Hertz +
    FASTSIM at l = 2 mm, 2.4 m track, run-in 3 laps, 0.1 µm on three lines at 100 km/h), both
    rails: with the contact at the mean load (default suite, 6 s) magnitude within 5 % and phase
    within 3° (measured 25 Dec with the rigid slip by the scheme's difference: 0.1–3.0 %,
    ≤ 0.33°; with the old last-increment slip in the time domain alone, 38.7 mm was 12 % and
    3.6° off); averaged over the bay's load cycle at 5 loads (slow) within 3 % and 1°
    (measured 0.3–1.9 %, ≤ 0.24°)."""
    case = _multisine_case(tmp_path, LINES, 1e-7)
    with single_threaded_blas():
        Wtd = time_domain_W(case, tmp_path / "run.nc", LINES)
        scr = Screen(
            case,
            np.array([case.vehicle.speed_kmh]),
            cache=Cache(tmp_path / "c"),
            shortest_m=0.03,
            contact_run_length_m=0.5,
            settings=ScreenSettings(bay_loads=bay_loads),
        )
        Ws = scr.transfer(np.array([case.track.length_m / m for m in LINES])).wear[0]
    ratio = Ws / Wtd
    assert np.all(np.abs(np.abs(ratio) - 1.0) < tol), np.abs(ratio)
    assert np.all(np.abs(np.degrees(np.angle(ratio))) < tol_deg), np.degrees(np.angle(ratio))
    # the linear model's parts: switching off the rail's rotation moves W (it is in the loop)
    scr2 = Screen(
        case,
        np.array([case.vehicle.speed_kmh]),
        cache=Cache(tmp_path / "c"),
        shortest_m=0.03,
        contact_run_length_m=0.5,
        settings=ScreenSettings(bay_loads=bay_loads, terms=Terms(rail_rotation=False)),
    )
    W2 = scr2.transfer(np.array([case.track.length_m / m for m in LINES])).wear[0]
    assert np.max(np.abs(W2 / Ws - 1.0)) > 0.01


def test_cross_check_lines_avoid_the_sleeper_harmonics() -> None:
    """A line on a sleeper harmonic, or two lines beating through one, is refused by name."""
    check_lines(LINES, 4)
    for bad in ([8, 9], [9, 13]):
        with pytest.raises(ConfigError, match="lines"):
            check_lines(bad, 4)


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    reason="Kalker at l = 1 mm with the flexible wheelset misses 8 % / 5° at these lines even "
    "with the bay-averaged contact (docs/screening.md §8, §10: pinned–pinned and the low "
    "rail's small residual); mean-load: ×0.5–3.8",
)
def test_screening_W_against_railcorr_run_kalker_flexible(
    tmp_path: Path, coarse_wheelset: Any
) -> None:
    """The same with Kalker's contact (1 mm) and the flexible rotating (coarse) wheelset: the
    non-Hertzian patch's direct terms and the wheel's longitudinal motion are in the loop."""
    case = _multisine_case(
        tmp_path,
        LINES,
        1e-7,
        vehicle={"wheelset": "flexible"},
        contact={"model": "kalker", "element_size_m": 1e-3},
        run={"run_in_m": 12.0},
    )
    with single_threaded_blas():
        Wtd = time_domain_W(case, tmp_path / "run.nc", LINES, coarse_wheelset)
        scr = Screen(
            case,
            np.array([case.vehicle.speed_kmh]),
            cache=Cache(tmp_path / "c"),
            wheelset=coarse_wheelset,
            shortest_m=0.03,
            contact_run_length_m=0.5,
        )
        Ws = scr.transfer(np.array([case.track.length_m / m for m in LINES])).wear[0]
    ratio = Ws / Wtd
    assert np.all(np.abs(np.abs(ratio) - 1.0) < 0.08), np.abs(ratio)
    assert np.all(np.abs(np.degrees(np.angle(ratio))) < 5.0), np.degrees(np.angle(ratio))


def test_rigid_structures_and_measured_hertz_contact_give_the_hertz_stiffness(
    fastsim_transfer: Any,
) -> None:
    """A rigid track and a rigid wheelset (zero receptances) with railcorr's own Hertz + FASTSIM
    contact: ΔN/r̂ is Hertz's linearised stiffness 3N/(2δ) at every wavelength (closed form,
    within 2e-4: the measurement's nonlinearity), no creepage, and the wear follows the load
    alone, ŵ = W_N ΔN."""
    case, op, ct = fastsim_transfer
    lam = ct.wavelength_m[(ct.wavelength_m > 0.025) & (ct.wavelength_m < 0.9)]
    contact = [ct.at(lam)] * 2
    n = lam.size
    z6 = np.zeros((n, 6, 6), dtype=complex)
    z2 = np.zeros((n, 2, 2), dtype=complex)
    k = 2 * np.pi / lam
    res = solve_loop(
        z6,
        z6,
        z2,
        z2,
        contact,
        Dop=1j * k,
        Aop=np.ones(n, dtype=complex),
        speed_m_s=40.0,
        head_height_m=0.09,
        excitation="independent",
    )
    hz = HertzNormal(case.contact.geometry, case.contact.material).state(op.normal_force_N)
    kH = 1.5 * op.normal_force_N / hz.approach_m
    for r in (0, 1):
        np.testing.assert_allclose(res["normal_force"][r], kH, rtol=2e-4)
        assert np.all(res["creepage_x"][r] == 0.0)
        np.testing.assert_allclose(res["wear"][r], contact[r][1][:, 0] * res["normal_force"][r])


@pytest.mark.slow
def test_screen_file_names_and_figures(tmp_path: Path) -> None:
    """`railcorr screen` on a short case: SCREEN.nc holds growth_rate and wear_phase_deg over
    (speed_kmh, rail, band) with band_centre_wavelength_m (the sweep's names) and every transfer
    function; it loads back; the figure set is written; --json is one object; a bad speed is a
    named error. Slow: 70 s on the loaded VM (the contacts' harmonic runs at 9 loads down to
    6 mm, the four figures)."""
    import json
    import os
    import subprocess
    import sys

    import xarray as xr

    from railcorr.screening.results import COMPLEX, ScreenResult

    case_path = tmp_path / "case.toml"
    case_path.write_text(_case().to_toml())
    out = tmp_path / "SCREEN.nc"
    env = {"RAILCORR_CACHE_DIR": str(tmp_path / "cache")}
    cmd = [
        sys.executable,
        "-m",
        "railcorr",
        "screen",
        str(case_path),
        "--speed-kmh",
        "80:120:20",
        "--out",
        str(out),
        "--plot",
        str(tmp_path / "s.png"),
        "--json",
        "--subpoints",
        "1",
    ]
    p = subprocess.run(cmd, capture_output=True, text=True, env={**os.environ, **env}, check=False)
    assert p.returncode == 0, p.stderr
    d = json.loads(p.stdout)
    assert d["speed_kmh"] == [80.0, 100.0, 120.0] and len(d["rails"]) == 2
    ds = xr.open_dataset(out, engine="h5netcdf")
    for name in ("growth_rate", "wear_phase_deg"):
        assert ds[name].dims == ("speed_kmh", "rail", "band")
    assert ds["band_centre_wavelength_m"].dims == ("band",)
    nb = ds.sizes["band"]
    assert ds.sizes["speed_kmh"] == 3 and ds.sizes["rail"] == 2 and nb > 100
    for mag, ph, _, _ in COMPLEX.values():
        assert ds[mag].dims == ds[ph].dims == ("speed_kmh", "rail", "band")
        assert np.all(np.isfinite(ds[mag].values))
    ds.close()
    back = ScreenResult.load(out)
    for r in (0, 1):
        np.testing.assert_allclose(back.growth_rate[:, r], d["rails"][r]["growth_rate"])
        np.testing.assert_allclose(back.wear_phase_deg[:, r], d["rails"][r]["wear_phase_deg"])
    for f in ("s.png", "s_bands.png", "s_transfer.png", "s_terms.png"):
        assert (tmp_path / f).stat().st_size > 10_000
    bad = subprocess.run(
        [*cmd[:6], "-5:10:5"],
        capture_output=True,
        text=True,
        env={**os.environ, **env},
        check=False,
    )
    assert bad.returncode != 0 and "--speed-kmh" in bad.stderr


def _rolled_W(
    case: Case, op: OperatingPoint, lines: list[int], L: float, comp: float, xi_per_r: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A standalone wheel of the case rolled at a fixed approach with a structure-like
    compliance ``comp`` over a cyclic rail of length L carrying 0.1 µm on ``lines``, its creepage
    varying by ``xi_per_r`` per unit roughness: (ΔN/r̂, ŵ/r̂ per line, the input Δξ/r̂)."""
    from railcorr.interaction.contacts import KalkerWheel
    from railcorr.screening.contact import _wheel
    from railcorr.surface import RailSurface
    from railcorr.wear.mapping import GridToRail, LatticeToRail, RailWear

    step, dx = case.step_m, case.rail_spacing_m
    nx, P = round(L / dx), round(L / step)
    y = np.asarray(case.rails.lateral_nodes_m)
    j0 = int(np.argmin(np.abs(y)))
    m = np.asarray(lines)
    coef = 1e-7 * np.exp(0.3j * m)
    x = np.arange(nx) * dx
    z = np.real(np.exp(2j * np.pi * np.outer(x, m) / L) @ coef)
    w = _wheel(case, op.normal_force_N)
    w.attach(RailSurface.from_profile(np.zeros(nx), L, y))
    for _ in range(80):
        o = w.step(
            0,
            0.0,
            approach_m=None,
            normal_force_N=op.normal_force_N,
            creepage_x=op.creepage_x,
            creepage_y=0.0,
            spin_per_m=0.0,
            want_wear=False,
        )
    d0 = o.approach_m
    w.attach(RailSurface.from_profile(z, L, y))
    if isinstance(w, KalkerWheel):
        mapper: Any = LatticeToRail(w.mesh, dx, y)
        nodes = case.rails.nodes_per_element
    else:
        mapper, nodes = GridToRail(w.grid.x_m, w.grid.y_m, w.grid.element_area_m2, dx, y), 0
    worn = RailWear(y.size, nx)
    n_warm = 100
    xs, Ns = [], []
    for k in range(n_warm + P):
        ic = ((k + 1) * nodes) % nx if nodes else 0
        xc = ((k + 1) * step) % L
        dxi = xi_per_r * float(np.real(np.exp(2j * np.pi * m * xc / L) @ coef))
        o = w.step(
            ic,
            xc,
            approach_m=d0 + comp * op.normal_force_N,
            compliance_m_N=comp,
            creepage_x=op.creepage_x + dxi,
            creepage_y=0.0,
            spin_per_m=0.0,
            want_wear=k >= n_warm,
        )
        if k >= n_warm:
            xs.append(xc)
            Ns.append(o.normal_force_N)
            mapper.add(worn, ic if nodes else xc, o.wear_m)
    E = np.exp(-2j * np.pi * np.outer(m, xs) / L)
    Nh = (2 / P) * (E @ np.asarray(Ns)) / coef
    Wh = (2 / nx) * (np.exp(-2j * np.pi * np.outer(m, x) / L) @ worn.depth_m[j0]) / coef
    return Nh, Wh, np.full(m.size, xi_per_r)


def _check_rolled(ct: Any, rolled: tuple[np.ndarray, ...], lam: np.ndarray, comp: float) -> None:
    N, W, xi = rolled
    _, wear, appr = ct.at(lam)
    Npred = -appr[:, 3] / (appr[:, 0] + comp)  # eq S13 with the compliance
    Wpred = wear[:, 0] * Npred + wear[:, 1] * xi + wear[:, 3]  # eq S12
    np.testing.assert_allclose(N, Npred, rtol=1e-4)
    np.testing.assert_allclose(W, Wpred, rtol=1e-2)


def test_contact_linearisation_reproduces_approach_controlled_rolling(
    fastsim_transfer: Any,
) -> None:
    """An independent computation of the contact's part of the loop: the wheel rolled at fixed
    approach (with compliance, as the time domain's step has it) over a rough rail with a
    creepage multisine lays the wear the measured (force-controlled, one input at a time)
    transfer functions predict: ΔN within 1e-4, ŵ within 1 %."""
    case, op, ct = fastsim_transfer
    lines, L = [3, 7, 13], 1.0
    rolled = _rolled_W(case, op, lines, L, 2e-9, -5.0)
    _check_rolled(ct, rolled, L / np.asarray(lines, dtype=float), 2e-9)


def test_kalker_linearisation_reproduces_approach_controlled_rolling() -> None:
    """The same for Kalker at l = 2 mm: the non-Hertzian filter and the patch terms T_r, W_r
    measured at fixed load reproduce rolling at fixed approach (measured: ΔN to 5 digits, ŵ
    within 0.5 %; docs/screening.md §10)."""
    case = _case(contact={"model": "kalker", "element_size_m": 2e-3})
    op = OperatingPoint(100e3, -0.00221277, 0.0, 0.0)
    ct = measure_contact(case, op, 0.03, run_length_m=0.5)
    lines, L = [3, 7, 13], 0.5
    rolled = _rolled_W(case, op, lines, L, 2e-9, -5.0)
    _check_rolled(ct, rolled, L / np.asarray(lines, dtype=float), 2e-9)


def _replay_W(case: Case, res: Any, surface: Any, r: int, N: Any, xi: Any, lines: list[int]) -> Any:
    """Rail r's contact alone, force-controlled along the passage's positions with the load and
    creepage series N, ξ (two laps, the second recorded): W per line."""
    from railcorr.interaction.contacts import KalkerWheel
    from railcorr.screening.contact import _wheel
    from railcorr.wear.mapping import GridToRail, LatticeToRail, RailWear

    y = surface.y_m
    j0 = int(np.argmin(np.abs(y)))
    nx, dx, L = surface.nx, case.rail_spacing_m, case.track.length_m
    pos = res.position_m
    w = _wheel(case, float(np.mean(N)))
    w.attach(surface)
    if isinstance(w, KalkerWheel):
        mapper: Any = LatticeToRail(w.mesh, dx, y)
    else:
        mapper = GridToRail(w.grid.x_m, w.grid.y_m, w.grid.element_area_m2, dx, y)
    worn = RailWear(y.size, nx)
    for lap in (0, 1):
        for k in range(pos.size):
            ic = round(pos[k] / dx) % nx
            o = w.step(
                ic,
                float(pos[k]),
                approach_m=None,
                normal_force_N=float(N[k]),
                creepage_x=float(xi[k]),
                creepage_y=0.0,
                spin_per_m=0.0,
                want_wear=lap == 1,
            )
            if lap == 1:
                mapper.add(worn, ic if isinstance(w, KalkerWheel) else float(pos[k]), o.wear_m)
    x = np.arange(nx) * dx
    E = np.exp(-2j * np.pi * np.outer(lines, x) / L)
    return (E @ worn.depth_m[j0]) / (E @ surface.z_m[j0])


@pytest.mark.slow
def test_the_l1mm_gap_is_the_sleeper_periodic_load_through_the_contact(tmp_path: Path) -> None:
    """Where the screen and `railcorr run` part at l = 1 mm (FASTSIM, 100 km/h; Kalker alike,
    docs/screening.md §10): replaying the passage's own N(x), ξ(x) into the contact alone gives
    the passage's W (within 2 %); replaying only their mean and line content, the sleeper-
    periodic swing of the load (std 4.2 kN) removed, gives the mean-load screen's W (within 5 %
    at 267 and 104 mm): that screen misses the load cycle over the bay acting through the
    contact's nonlinearity, not a transfer function. The default screen, its contact averaged
    over its own predicted load cycle (eq S17), meets the passage within 5 %."""
    from railcorr.interaction import Passage
    from railcorr.interaction.passage import initial_surfaces

    lines = [9, 23]
    case = _multisine_case(
        tmp_path, lines, 1e-7, contact={"model": "hertz-fastsim", "element_size_m": 1e-3}
    )
    surf = initial_surfaces(case)
    with single_threaded_blas():
        res = Passage(case).run(surf)
        lam = np.array([case.track.length_m / m for m in lines])
        kw: dict[str, Any] = {"cache": Cache(tmp_path / "c"), "shortest_m": 0.03}
        speed = np.array([case.vehicle.speed_kmh])
        Ws = Screen(case, speed, settings=ScreenSettings(bay_loads=1), **kw).transfer(lam).wear[0]
        Wbay = Screen(case, speed, **kw).transfer(lam).wear[0]
    r = 1
    N = np.asarray(res.data["normal_force_N"][r])
    xi = np.asarray(res.data["creepage_x"][r])
    L, pos = case.track.length_m, res.position_m

    def lines_only(sig: Any) -> Any:
        E = np.exp(-2j * np.pi * np.outer(lines, pos) / L)
        c = (2 / pos.size) * (E @ sig)
        return sig.mean() + np.real(np.exp(2j * np.pi * np.outer(pos, lines) / L) @ c)

    y = surf[r].y_m
    j0 = int(np.argmin(np.abs(y)))
    E = np.exp(-2j * np.pi * np.outer(lines, np.arange(surf[r].nx) * case.rail_spacing_m) / L)
    Wtd = (E @ res.wear_depth_m[r][j0]) / (E @ surf[r].z_m[j0])
    full = _replay_W(case, res, surf[r], r, N, xi, lines)
    only = _replay_W(case, res, surf[r], r, lines_only(N), lines_only(xi), lines)
    assert N.std() > 1e3  # the load does swing over the bay
    np.testing.assert_allclose(full, Wtd, rtol=0.02)
    np.testing.assert_allclose(only, Ws[r], rtol=0.05)
    assert np.max(np.abs(Wtd / Ws[r] - 1.0)) > 0.2  # and that swing is the gap
    # the screen's own load cycle (eq S17) closes it
    np.testing.assert_allclose(Wbay[r], Wtd, rtol=0.05)
