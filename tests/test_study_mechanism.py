"""The wear mechanism's decomposition (railcorr.study.mechanism; docs/paper.md, "The mechanism")."""

from __future__ import annotations

import math

import numpy as np
import pytest

from railcorr.case import Case
from railcorr.contact.settings import ContactSettings
from railcorr.errors import ConfigError
from railcorr.interaction.contacts import HertzFastsimWheel, KalkerWheel
from railcorr.study.mechanism import (
    centre_line_weights,
    decompose,
    line_coefficient,
    steady_centre_wear,
    wear_mechanism,
)
from railcorr.surface import RailSurface
from railcorr.wear.archard import WearParameters


def test_line_coefficient_is_the_cosine_amplitude_and_phase() -> None:
    x = np.arange(1000) * 1e-3
    lam = 0.1
    c = line_coefficient(3.0 * np.cos(2 * np.pi * x / lam + 0.4), x, lam)
    assert abs(c - 3.0 * np.exp(0.4j)) < 1e-12
    with pytest.raises(ConfigError, match="signal"):
        line_coefficient(np.zeros(3), x, lam)


def _synthetic(a: float, alpha: float, s: float, beta: float) -> tuple[complex, complex, complex]:
    """A lap of steps whose Gaussian wear patch has amount V̄(1 + a cos(kx + α)) and lead
    c̄ + s cos(kx + β), laid on a rail grid node by node (eq 19): (W, amount, placement)."""
    dx, n, lam = 1e-3, 2000, 0.1
    k = 2 * np.pi / lam
    xc = np.arange(n) * dx
    xi = np.arange(-15, 16) * dx  # the patch's points, on the rail's nodes
    Vbar, cbar, sigma = 6e-10, -5e-3, 2.5e-3
    rail = np.zeros(n)
    V = np.empty(n)
    C = np.empty(n)
    P = 0j
    for t in range(n):
        shape = np.exp(-0.5 * ((xi - cbar - s * np.cos(k * xc[t] + beta)) / sigma) ** 2)
        w = Vbar * (1 + a * np.cos(k * xc[t] + alpha)) * shape / shape.sum()
        np.add.at(rail, (t + np.arange(-15, 16)) % n, w)
        V[t] = w.sum()
        C[t] = (w * xi).sum() / V[t]
        P += np.sum(w * np.exp(-1j * k * xi))
    Z = 1e-5 + 0j
    W = line_coefficient(rail, xc, lam) / Z
    amount, placement = decompose(V, C, xc, P / n / V.mean(), lam, Z)
    return W, amount, placement


def test_decompose_recovers_the_amount_and_the_placement_it_was_given() -> None:
    a, alpha, s, beta = 0.04, 2.0, 2e-4, 1.1
    W, amount, placement = _synthetic(a, alpha, s, beta)
    k = 2 * np.pi / 0.1
    filt = np.exp(-1j * k * -5e-3) * np.exp(-0.5 * (k * 2.5e-3) ** 2)  # the mean Gaussian's
    want_amount = 6e-10 * a * np.exp(1j * alpha) * filt / 1e-5
    want_place = 6e-10 * (-1j * k) * s * np.exp(1j * beta) * filt / 1e-5
    assert abs(amount - want_amount) < 2e-3 * abs(want_amount)
    assert abs(placement - want_place) < 2e-2 * abs(want_place)
    # the parts close: what is left is second order in a and k s
    assert abs(W - amount - placement) < 1e-2 * abs(W)


def test_a_placement_alone_wears_the_crests() -> None:
    """A patch that leads by s = R z′ lays the mean wear denser over the crests: W ≈ V̄ R k²
    (in phase, decay); leading the other way would put it in the troughs."""
    k = 2 * np.pi / 0.1
    R = 0.5
    Z = 1e-5
    s = R * k * Z  # z = Z cos kx, s = R z′ = −R k Z sin kx = R k Z cos(kx + π/2)
    W, amount, _ = _synthetic(0.0, 0.0, s, math.pi / 2)
    filt = np.exp(1j * k * 5e-3) * np.exp(-0.5 * (k * 2.5e-3) ** 2)
    assert abs(amount) < 1e-6 * abs(W)
    assert abs(W / filt - 6e-10 * R * k**2) < 0.02 * 6e-10 * R * k**2
    W_back, _, _ = _synthetic(0.0, 0.0, s, -math.pi / 2)
    assert (W_back / filt).real < 0


def test_centre_line_weights_interpolate_across_one_row() -> None:
    w = centre_line_weights(np.zeros(5), np.array([-1.0, -0.5, 0.0, 0.25, 2.0]), 1.0)
    assert np.allclose(w, [0.0, 0.5, 1.0, 0.75, 0.0])


@pytest.mark.parametrize(
    ("model", "l"), [("kalker", 1e-3), ("kalker", 0.5e-3), ("hertz-fastsim", 0.5e-3)]
)
def test_steady_wear_sensitivities_in_full_slip(model: str, l: float) -> None:
    """In full slip every node slides by ≈ ξ l: the centre line's wear per step is
    Σ_row (k/H) p ξ l ≈ (k/H) ξ (π/2) a p₀ (eq 18; Hertz: ∫ p dx on y = 0 is (π/2) a p₀),
    ∝ N^{2/3} ξ (p₀, a ∝ N^{1/3}). A factor of 2 (or of μ) or a wrong exponent fails."""
    from railcorr.contact.kernel import hertz_for

    settings = ContactSettings.from_dict({"model": model, "element_size_m": l})
    wear = WearParameters.from_dict({})
    N0, xi0 = 100e3, 0.2
    wheel: KalkerWheel | HertzFastsimWheel
    if model == "kalker":
        wheel = KalkerWheel(settings, N0, wear)
        x, y = np.asarray(wheel.mesh.x), np.asarray(wheel.mesh.y)
        row = math.sqrt(3) / 2 * l
    else:
        wheel = HertzFastsimWheel(settings, N0, wear, l)
        X, Y = np.meshgrid(wheel.grid.x_m, wheel.grid.y_m)
        x, y, row = X.ravel(), Y.ravel(), wheel.grid.dy_m
    weights = centre_line_weights(x, y, row)
    flat = RailSurface(1.0, np.zeros((61, round(1.0 / l))), np.linspace(-0.015, 0.015, 61))

    def V(N: float, xi: float) -> tuple[float, float, float]:
        return steady_centre_wear(
            wheel,
            weights,
            flat,
            normal_force_N=N,
            creepage_x=xi,
            creepage_y=0.0,
            spin_per_m=0.0,
            step_m=l,
        )

    v0, c0, Fx = V(N0, xi0)
    e_xi = math.log(V(N0, 1.1 * xi0)[0] / V(N0, xi0 / 1.1)[0]) / math.log(1.21)
    e_N = math.log(V(1.1 * N0, xi0)[0] / V(0.9 * N0, xi0)[0]) / math.log(1.1 / 0.9)
    assert e_xi == pytest.approx(1.0, abs=0.01)
    assert e_N == pytest.approx(2 / 3, abs=0.02)
    hz = hertz_for(settings.geometry, settings.material, normal_force_N=N0)
    want = wear.coefficient_per_Pa * xi0 * (math.pi / 2) * hz.semi_axis_x_m * hz.max_pressure_Pa
    assert v0 == pytest.approx(want, rel=0.03)
    assert Fx == pytest.approx(-0.35 * N0, rel=0.03)  # saturated, opposing ξ > 0
    assert -0.1 * hz.semi_axis_x_m < c0 < 0.1 * hz.semi_axis_x_m  # full slip: the whole patch


def _short_case(model: str) -> Case:
    return Case.from_dict(
        {
            "vehicle": {"wheelset": "rigid", "speed_kmh": 100.0},
            "track": {"n_bays": 4},
            "contact": {"model": model},
            "irregularity": {"kind": "sinusoid", "wavelength_m": 0.1, "amplitude_m": 10e-6},
            "run": {"run_in_m": 2.4},
        }
    )


def test_kalker_patch_shift_is_the_rigid_wheels_contact_point_shift() -> None:
    """On a 100 mm, 10 µm sinusoid the Kalker patch's normal force leads by R z′ (its centroid's
    line is ikR Ẑ: +90°, towards the crest ahead), so it lays the lap's mean wear denser over the
    crests: W_shift = V̄ R k² in phase with them once the wear's lag k c̄ behind the centre is
    taken out. A patch shifting the wrong way, or by 2R, fails; the parts sum to W."""
    m = wear_mechanism(_short_case("kalker"))
    for rm in m.rails:
        k = 2 * np.pi / rm.wavelength_m
        ratio = rm.pressure_shift / rm.geometric_shift
        assert abs(ratio) == pytest.approx(1.0, abs=0.05)
        assert abs(math.degrees(np.angle(ratio))) < 1.0
        lag = np.exp(1j * k * rm.mean_centroid_m)
        want = rm.mean_wear_m * k**2 * 0.5
        assert abs(rm.patch_shift) == pytest.approx(want, rel=0.05)
        assert abs(math.degrees(np.angle(rm.patch_shift * lag))) < 3.0
        parts = rm.normal + rm.creepage + rm.nonsteady + rm.patch_shift + rm.shape
        assert abs(parts - rm.total) < 1e-12 * abs(rm.total)
    assert max(m.closure) < 0.05


def test_fastsim_decomposes_without_a_patch_shift() -> None:
    """Hertz's ellipse sits at the contact centre: no patch shift; the rest still closes."""
    m = wear_mechanism(_short_case("hertz-fastsim"))
    for rm in m.rails:
        assert rm.patch_shift == 0
        assert rm.pressure_shift == 0
    assert max(m.closure) < 0.1


def test_the_mechanism_needs_a_sinusoid() -> None:
    case = Case.from_dict({"irregularity": {"kind": "none"}, "track": {"n_bays": 4}})
    with pytest.raises(ConfigError, match=r"irregularity\.kind"):
        wear_mechanism(case)


@pytest.mark.parametrize("model", ["kalker", "hertz-fastsim"])
def test_the_compiled_loop_gives_the_reference_loops_mechanism(model: str) -> None:
    """The mechanism's passage runs on the compiled loop, whose step hook carries the pressure
    centroid: every part, the pressure's shift included, is the Python reference loop's to
    round-off (the loops agree to 1e-9, tests/test_interaction_compiled.py). A centroid taken
    about the wrong origin, or with the wear's weights, moves the patch shift by far more."""
    case = _short_case(model)
    fast = wear_mechanism(case)
    ref = wear_mechanism(case, engine="python")
    for a, b in zip(fast.rails, ref.rails, strict=True):
        for name in ("total", "normal", "creepage", "nonsteady", "patch_shift", "shape"):
            x, y = getattr(a, name), getattr(b, name)
            assert abs(x - y) <= 1e-9 * abs(b.total), (model, a.rail, name, x, y)
        assert abs(a.pressure_shift - b.pressure_shift) <= 1e-9 * abs(b.geometric_shift)
        assert a.mean_centroid_m == pytest.approx(b.mean_centroid_m, rel=1e-9, abs=1e-15)
    with pytest.raises(ConfigError, match="engine"):
        wear_mechanism(case, engine="fortran")
