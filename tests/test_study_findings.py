"""The judges of the paper's findings (railcorr.study.findings): criteria on known inputs."""

from __future__ import annotations

import numpy as np
import pytest

from railcorr.study.findings import (
    Ensemble,
    finding_1,
    finding_4,
    peak_near,
    phase_class,
)


@pytest.mark.parametrize(
    ("phase", "cls"),
    [
        (180.0, "anti-phase"),
        (-140.0, "anti-phase"),
        (0.0, "in phase"),
        (-44.0, "in phase"),
        (69.0, "out of phase"),
        (-106.0, "out of phase"),
    ],
)
def test_phase_classes(phase: float, cls: str) -> None:
    assert phase_class(phase) == cls


def test_a_peak_is_found_where_it_is_and_only_there() -> None:
    f = np.linspace(10.0, 1000.0, 2000)
    a = 1.0 + 4.0 * np.exp(-0.5 * ((f - 360.0) / 3.0) ** 2)  # a line at 360 Hz, +14 dB
    hit = peak_near(f, a, 358.0, window=0.03)
    assert hit is not None and hit["x"] == pytest.approx(360.0, abs=1.0)
    assert hit["prominence_dB"] == pytest.approx(20 * np.log10(5.0), abs=0.1)
    assert peak_near(f, a, 300.0, window=0.03) is None  # 20 % away
    assert peak_near(f, a, 360.0, window=0.03, min_db=15.0) is None  # not that prominent


def test_finding_1_needs_growth_on_the_low_rail_and_decay_on_the_high() -> None:
    paper = [
        {"growth_rate": 1e-6, "wear_phase_deg": 170.0},
        {"growth_rate": -1e-6, "wear_phase_deg": 10.0},
    ]
    assert finding_1(paper).verdict == "reproduced"
    assert finding_1(paper).numbers["phases_as_paper"]
    railcorr_bf = [
        {"growth_rate": -1.09e-6, "wear_phase_deg": 69.0},
        {"growth_rate": -1.15e-6, "wear_phase_deg": -56.0},
    ]
    f = finding_1(railcorr_bf)
    assert f.verdict == "differs"
    assert "decays" in f.reason and "+69°" in f.reason


def _ensemble(sign_of_band: np.ndarray, spread: float) -> Ensemble:
    lam = 0.00315 * 2.0 ** (np.arange(200) / 24.0)
    lam = lam[lam <= 0.63]
    rng = np.random.default_rng(3)
    g = np.stack(
        [
            np.stack([sign_of_band(lam) * 1e-6 + spread * rng.standard_normal(lam.size)] * 2)
            for _ in range(8)
        ]
    )
    return Ensemble(g, lam)


def test_finding_4_holds_for_the_papers_pattern_and_not_for_its_opposite() -> None:
    def paper142(lam: np.ndarray) -> np.ndarray:
        return np.where(lam < 0.1, -1.0, np.where(lam > 0.125, 1.0, 1.0))

    def paper198(lam: np.ndarray) -> np.ndarray:
        return np.where(lam > 0.19, 1.0, np.where(np.abs(lam - 0.156) < 0.01, 1.0, -1.0))

    e142, e198 = _ensemble(paper142, 1e-8), _ensemble(paper198, 1e-8)
    # the paper's "no growth on the high rail at 110 / 156 mm": flip those bands on rail 1
    for e, lam0 in ((e142, 0.110), (e198, 0.156)):
        i = int(np.argmin(np.abs(np.log(e.band_centre_m / lam0))))
        e.growth_rate[:, 1, i] = -1e-6
    f = finding_4(e142, e198)
    assert f.verdict == "reproduced", f.reason
    g = finding_4(_ensemble(lambda lam: -paper142(lam), 1e-8), e198)
    assert g.verdict == "differs"
    assert "142: growth 130-500 mm, low rail" in g.reason


def test_ensemble_significance_is_the_sign_of_p05_and_p95() -> None:
    g = np.zeros((8, 2, 3))
    g[:, :, 0] = np.linspace(1, 2, 8)[:, None]  # all positive
    g[:, :, 1] = np.linspace(-1, 1, 8)[:, None]  # straddles zero
    g[:, :, 2] = -np.linspace(1, 2, 8)[:, None]
    e = Ensemble(g, np.array([0.1, 0.2, 0.3]))
    assert e.significant[0].tolist() == [True, False, True]
    assert e.mean[0, 0] == pytest.approx(1.5)
    # one seed has no spread: nothing is significant, whatever its sign
    assert not Ensemble(g[:1], e.band_centre_m).significant.any()
