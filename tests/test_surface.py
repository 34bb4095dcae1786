"""Rail surface, sinusoidal corrugation, ISO 3095 roughness (docs/surface.md; eqs 13–17, 20)."""

from __future__ import annotations

import json
import math
import pickle
from pathlib import Path
from typing import Literal

import numpy as np
import pytest

from railcorr.cli import main
from railcorr.errors import ConfigError
from railcorr.spectra import amplitude_spectrum, band_spectrum, fractional_octave_bands
from railcorr.surface import (
    BroadbandRoughness,
    RailSurface,
    RoughnessSpectrum,
    SinusoidalCorrugation,
    broadband_roughness,
    iso3095_limit,
    node_count,
    read_profile_csv,
    snap_wavelength,
    spectrum_by_name,
    third_octave_edges_m,
    write_profile_csv,
)

L36 = 36.0
DX = 0.001

# docs/physics.md §1 table: k = -5..18 -> level dB (22 ISO 3095:2013 values + 2 CNOSSOS-EU bands).
# fmt: off
PAPER_LEVELS = [-11.0, -10.4, -9.8, -9.2, -8.6, -8.0, -7.4, -6.8, -6.2, -5.6, -5.0, -3.2,
                -1.1, 0.9, 2.9, 4.9, 7.0, 9.0, 11.0, 13.0, 15.0, 17.1, 17.1, 17.1]
# fmt: on


@pytest.fixture(scope="module")
def iso36() -> BroadbandRoughness:
    return broadband_roughness(L36, DX, 1)


# --- sinusoidal corrugation -------------------------------------------------------------------


def test_snap_wavelength_paper_values() -> None:
    lam, k = snap_wavelength(36.0, 0.110)
    assert k == 327 and lam == pytest.approx(36.0 / 327, rel=1e-15)
    assert lam * 1e3 == pytest.approx(110.09, abs=0.005)
    lam2, k2 = snap_wavelength(36.0, 0.156)  # B-B case: 36/0.156 = 230.77 -> 231
    assert k2 == 231 and lam2 == pytest.approx(36.0 / 231)


def test_corrugation_surface_values_periodicity_and_report() -> None:
    c = SinusoidalCorrugation(36.0, 0.110, 10e-6, phase_rad=0.3)
    s = c.surface(DX, y_m=[-0.01, 0.0, 0.01])
    assert s.metadata["snapped_wavelength_m"] == pytest.approx(36.0 / 327)
    assert s.metadata["requested_wavelength_m"] == 0.110
    x = s.x_m
    expected = 10e-6 * np.sin(2 * np.pi * x / (36.0 / 327) + 0.3)
    # Uniform across y; nodes equal the analytic sinusoid to round-off of the phase argument
    # (|arg| <= 2*pi*327, eps ~ 1e-13 rad -> 1e-18 m).
    for row in s.z_m:
        np.testing.assert_allclose(row, expected, rtol=0, atol=1e-16)
    # Exactly periodic: the snapped period divides the track.
    np.testing.assert_allclose(c.evaluate(x + 36.0), c.evaluate(x), rtol=0, atol=1e-16)


def test_corrugation_bad_input() -> None:
    with pytest.raises(ConfigError, match="wavelength_m"):
        SinusoidalCorrugation(36.0, -0.1, 1e-5)
    with pytest.raises(ConfigError, match="wavelength_m"):
        SinusoidalCorrugation(1.0, 2.0, 1e-5)
    with pytest.raises(ConfigError, match="amplitude_m"):
        SinusoidalCorrugation(36.0, 0.1, -1e-5)


# --- rail surface: mesh, interpolation --------------------------------------------------------


def test_mesh_checks() -> None:
    assert node_count(36.0, 0.001) == 36000
    with pytest.raises(ConfigError, match="length_m"):
        RailSurface.flat(-36.0, 0.001)
    with pytest.raises(ConfigError, match="spacing_m"):
        RailSurface.flat(36.0, -0.001)
    with pytest.raises(ConfigError, match=r"spacing_m.*divide"):
        RailSurface.flat(36.0, 0.0007)
    with pytest.raises(ConfigError, match="y_m"):
        RailSurface(1.0, np.zeros((2, 10)), np.array([0.0, 0.0]))
    with pytest.raises(ConfigError, match="z_m"):
        RailSurface(1.0, np.array([[0.0, np.nan, 0.0]]))


def _wavy(nx: int, y: np.ndarray, L: float = 1.0) -> RailSurface:
    x = np.arange(nx) * L / nx
    z = np.sin(2 * np.pi * 3 * x / L)[None, :] * (1.0 + 0.5 * y[:, None] / 0.02)
    return RailSurface(L, z, y)


def test_interpolation_exact_at_nodes_and_linear_in_y() -> None:
    y = np.array([-0.02, -0.005, 0.02])
    s = _wavy(200, y)
    X, Y = np.meshgrid(s.x_m, y)
    for method in ("linear", "cubic"):
        np.testing.assert_allclose(s.height(X, Y, method=method), s.z_m, rtol=0, atol=1e-15)
    # z is linear in y between nodes, so lateral interpolation is exact at any y (at a node x).
    yq = np.linspace(-0.02, 0.02, 17)
    xq = np.full_like(yq, s.x_m[37])
    expected = np.sin(2 * np.pi * 3 * xq) * (1.0 + 0.5 * yq / 0.02)
    np.testing.assert_allclose(s.height(xq, yq), expected, rtol=0, atol=1e-14)


def test_interpolation_wraps_modulo_length() -> None:
    s = _wavy(64, np.array([0.0, 0.01]))
    x = np.linspace(0.0, 1.0, 101)
    for method in ("linear", "cubic"):
        base = s.height(x, 0.004, method=method)
        for shift in (1.0, -1.0, 7.0):
            np.testing.assert_allclose(
                s.height(x + shift, 0.004, method=method), base, rtol=0, atol=1e-12
            )


@pytest.mark.parametrize(("method", "order"), [("linear", 2.0), ("cubic", 3.0)])
def test_interpolation_convergence_order(method: Literal["linear", "cubic"], order: float) -> None:
    # Sinusoid of 3 periods per metre sampled at random off-node points; max error vs nx.
    rng = np.random.default_rng(7)
    xq = rng.uniform(-1.0, 2.0, 4000)
    exact = np.sin(2 * np.pi * 3 * xq)
    errs = []
    ns = [64, 128, 256, 512]
    for nx in ns:
        s = _wavy(nx, np.array([0.0]))
        errs.append(np.max(np.abs(s.height(xq, 0.0, method=method) - exact)))
    p = np.polyfit(np.log(ns), np.log(errs), 1)[0]
    # Bilinear is O(dx^2), Keys cubic convolution O(dx^3); 0.15 covers the pre-asymptotic drift.
    assert -p == pytest.approx(order, abs=0.15)
    if method == "linear":
        # Leading term of linear interpolation of sin(kx): k^2 dx^2 / 8 (max of t(1-t)/2 * z'').
        k = 2 * np.pi * 3
        assert errs[-1] == pytest.approx(k**2 * (1 / ns[-1]) ** 2 / 8, rel=0.02)


def test_interpolation_outside_band_is_an_error() -> None:
    s = _wavy(32, np.array([-0.01, 0.01]))
    with pytest.raises(ConfigError, match=r"^y:"):
        s.height([0.1], [0.02])
    with pytest.raises(ConfigError, match="method"):
        s.height([0.1], [0.0], method="spline")  # type: ignore[arg-type]


# --- copy-on-update, persistence ----------------------------------------------------------------


def test_add_wear_is_eq20_and_copy_on_update() -> None:
    s0 = _wavy(50, np.array([0.0, 0.01]))
    dz = np.full(s0.z_m.shape, 2e-9)
    s1 = s0.add_wear(dz)
    np.testing.assert_array_equal(s1.z_m, s0.z_m - dz)
    assert s1 is not s0 and s1.metadata["passages"] == 1
    assert s1.add_wear(dz).metadata["passages"] == 2
    assert "passages" not in s0.metadata  # the original is untouched
    with pytest.raises(ValueError, match="read-only"):
        s0.z_m[0, 0] = 1.0
    with pytest.raises(ConfigError, match="dz_nodes"):
        s0.add_wear(np.zeros((3, 50)))
    with pytest.raises(ConfigError, match="dz_nodes"):
        s0.add_wear(np.full(s0.z_m.shape, np.nan))


def test_surface_pickles_for_process_pools() -> None:
    s = SinusoidalCorrugation(1.0, 0.1, 1e-5).surface(0.01, y_m=[0.0, 0.01])
    t = pickle.loads(pickle.dumps(s))
    np.testing.assert_array_equal(t.z_m, s.z_m)
    assert dict(t.metadata) == dict(s.metadata) and not t.z_m.flags.writeable
    r = broadband_roughness(2.0, DX, 1)
    np.testing.assert_array_equal(pickle.loads(pickle.dumps(r)).z_m, r.z_m)


def test_save_load_round_trip(tmp_path: Path) -> None:
    s = SinusoidalCorrugation(36.0, 0.156, 1e-5).surface(0.002, y_m=[-0.01, 0.0, 0.01])
    s = s.add_wear(np.full(s.z_m.shape, 1e-9))
    p = tmp_path / "rail.npz"
    s.save(p)
    t = RailSurface.load(p)
    np.testing.assert_array_equal(t.z_m, s.z_m)
    np.testing.assert_array_equal(t.y_m, s.y_m)
    assert t.length_m == s.length_m and dict(t.metadata) == dict(s.metadata)
    assert not list(tmp_path.glob(".*tmp"))  # atomic write leaves no temporary behind
    with pytest.raises(ConfigError, match="not found"):
        RailSurface.load(tmp_path / "missing.npz")
    (tmp_path / "empty.npz").write_bytes(b"")
    (tmp_path / "text.npz").write_text("garbage")
    for name in ("empty.npz", "text.npz"):
        with pytest.raises(ConfigError, match=name.replace(".", r"\.")):
            RailSurface.load(tmp_path / name)
    np.savez(tmp_path / "other.npz", a=np.zeros(3))
    with pytest.raises(ConfigError, match=r"other\.npz"):
        RailSurface.load(tmp_path / "other.npz")


# --- the ISO 3095 limit as data -----------------------------------------------------------------


def test_iso3095_data_levels_and_source() -> None:
    spec = iso3095_limit()
    np.testing.assert_array_equal(spec.band_k, np.arange(-5, 19))
    np.testing.assert_allclose(spec.level_dB, PAPER_LEVELS, rtol=0, atol=1e-12)
    np.testing.assert_allclose(spec.centre_wavelength_m, 0.01 * 10 ** (np.arange(-5, 19) / 10))
    text = (
        Path(__file__).parents[1] / "python/railcorr/data/iso3095_rail_roughness_limit.csv"
    ).read_text()
    assert "ISO 3095:2013" in text and "CNOSSOS" in text and "2021/1226" in text


def test_third_octave_edges_agree_with_spectra_grid() -> None:
    k = np.arange(-5, 19)
    lo, hi = third_octave_edges_m(k)
    g = fractional_octave_bands(3, 0.00315, 0.63)
    np.testing.assert_allclose(g.lower_m, lo, rtol=1e-14)
    np.testing.assert_allclose(g.upper_m, hi, rtol=1e-14)
    np.testing.assert_allclose(hi[:-1], lo[1:], rtol=1e-15)  # no gaps, no overlaps


# --- broadband roughness (eqs 13-17) ----------------------------------------------------------


def test_roughness_harmonics_distinct_in_band_none_lost(iso36: BroadbandRoughness) -> None:
    r = iso36
    assert np.unique(r.harmonic).size == r.harmonic.size  # none doubled
    lo, hi = third_octave_edges_m(r.spectrum.band_k)
    lam = r.wavelength_m
    assert np.all((lam >= lo[r.band]) & (lam < hi[r.band]))
    # Independent count of available harmonics per band: integers m with L/hi < m <= L/lo.
    m = np.arange(1, 36000 // 2)
    avail = np.array([np.sum((L36 / m >= a) & (L36 / m < b)) for a, b in zip(lo, hi, strict=True)])
    np.testing.assert_array_equal(r.sinusoids_per_band, np.minimum(100, avail))
    # Where a band has more than N harmonics they are spread evenly over it (eq 16): every gap is
    # floor or ceil of count/N.
    i = 0
    gaps = np.diff(r.harmonic[r.band == i])
    assert set(np.unique(gaps)) <= {math.floor(avail[i] / 100), math.ceil(avail[i] / 100)}


def test_roughness_total_rms_equals_sum_of_band_powers(iso36: BroadbandRoughness) -> None:
    r = iso36
    # Distinct harmonics below Nyquist are orthogonal on the grid: mean z^2 = sum a^2/2 exactly
    # = sum of band powers 10^(L/10) um^2 (eq 15). Round-off only.
    ms = float(np.mean(r.z_m**2))
    assert ms == pytest.approx(float(np.sum(r.spectrum.rms_m**2)), rel=1e-12)
    assert ms == pytest.approx(float(np.sum(r.amplitude_m**2) / 2), rel=1e-12)
    # The analysed band powers (rectangular window over the full cyclic period: no leakage) sum
    # to the same total.
    bands = band_spectrum(amplitude_spectrum(r.z_m, DX, window="rect"), 3, (0.00315, 0.63))
    assert float(np.sum(bands.rms_m**2)) == pytest.approx(ms, rel=1e-10)


def test_roughness_fft_synthesis_matches_direct_sum(iso36: BroadbandRoughness) -> None:
    r = iso36
    idx = np.arange(0, 36000, 37)
    direct = r.evaluate(r.x_m[idx])  # eq 14 summed term by term: independent of the irfft path
    np.testing.assert_allclose(r.z_m[idx], direct, rtol=0, atol=1e-12 * float(np.std(r.z_m)))


def test_roughness_levels_exact_over_full_period_rect(iso36: BroadbandRoughness) -> None:
    r = iso36
    bands = band_spectrum(amplitude_spectrum(r.z_m, DX, window="rect"), 3, (0.00315, 0.63))
    np.testing.assert_allclose(bands.level_dB, PAPER_LEVELS, rtol=0, atol=1e-9)


def test_roughness_hann_band_levels_within_half_dB() -> None:
    # The analysis of docs/surface.md: 36 m, Hann window, one-third-octave bands.
    grid = fractional_octave_bands(3, 0.00315, 0.63)
    r1 = broadband_roughness(L36, DX, 1)
    one = band_spectrum(amplitude_spectrum(r1.z_m, DX), grid=grid)
    # Short bands: N = 100 sinusoids spread over > 2N lines, Hann lobes barely overlap -> one seed.
    # (bands 3.15-25 mm: their 100 sinusoids lie >= 3 lines apart, so Hann lobes do not overlap)
    err1 = one.level_dB - np.array(PAPER_LEVELS)
    assert np.all(np.abs(err1[:10]) < 0.5)
    # Long bands hold all n adjacent harmonics; each Hann line mixes three random phases, so a
    # single record's band power has a relative standard deviation ~ 0.97/sqrt(n) (sum of
    # 2n cos(dphi) cross terms, variance 2.125 n, over mean 1.5 n). The 630 mm band has n = 14:
    # 26 %. Averaging the power over S = 48 seeds brings it to 3.7 %; 0.5 dB = 12 % is > 3 sigma.
    seeds = range(1, 49)
    power = np.zeros(24)
    for s in seeds:
        r = broadband_roughness(L36, DX, s)
        power += band_spectrum(amplitude_spectrum(r.z_m, DX), grid=grid).rms_m ** 2
    level = 10 * np.log10(power / len(seeds) / 1e-12)
    err = level - np.array(PAPER_LEVELS)
    assert np.all(np.abs(err) < 0.5), np.round(err, 2)


def test_same_seed_identical_different_seeds_uncorrelated() -> None:
    a = broadband_roughness(L36, DX, 11)
    b = broadband_roughness(L36, DX, 11)
    c = broadband_roughness(L36, DX, 12)
    assert a.z_m.tobytes() == b.z_m.tobytes()  # bit-identical
    assert a.phase_rad.tobytes() == b.phase_rad.tobytes()
    n = a.phase_rad.size
    # Rayleigh statistic: for independent uniform phases |mean e^{i(pa-pc)}|^2 ~ Exp(1/n), so
    # P(|R| > 4/sqrt(n)) = e^-16; a shared or shifted phase stream gives |R| = 1.
    R = abs(np.mean(np.exp(1j * (a.phase_rad - c.phase_rad))))
    assert R < 4 / math.sqrt(n)
    assert abs(np.mean(np.exp(1j * a.phase_rad))) < 4 / math.sqrt(n)  # uniform on [0, 2pi)
    assert np.all((a.phase_rad >= 0) & (a.phase_rad < 2 * np.pi))


def test_offset_dB_scales_amplitudes() -> None:
    a = broadband_roughness(L36, DX, 3)
    b = broadband_roughness(L36, DX, 3, offset_dB=20 * math.log10(2))
    # FFT round-off is relative to the largest sample, not to each sample.
    np.testing.assert_allclose(b.z_m, 2 * a.z_m, rtol=0, atol=1e-12 * np.max(np.abs(a.z_m)))
    np.testing.assert_allclose(b.spectrum.level_dB, a.spectrum.level_dB + 6.0206, atol=1e-4)


def test_user_spectrum_csv(tmp_path: Path) -> None:
    p = tmp_path / "spec.csv"
    p.write_text("# my rail\nwavelength_m,level_dB\n0.0315,0.0\n0.04,3.0\n0.05,-2.0\n")
    spec = RoughnessSpectrum.from_csv(p)
    np.testing.assert_array_equal(spec.band_k, [5, 6, 7])
    r = broadband_roughness(10.0, DX, 1, spectrum=spec)
    bands = band_spectrum(amplitude_spectrum(r.z_m, DX, window="rect"), 3, (0.0315, 0.05))
    np.testing.assert_allclose(bands.level_dB, [0.0, 3.0, -2.0], atol=1e-9)
    assert spectrum_by_name(str(p)).source == str(p)


@pytest.mark.parametrize(
    ("text", "where"),
    [
        ("", "empty"),
        ("wavelength_m,level_dB\n", "no data"),
        ("lambda,level_dB\n0.01,1\n", ":1"),
        ("wavelength_m,level_dB\n0.01,1\n0.0125,abc\n", ":3"),
        ("wavelength_m,level_dB\n0.01,nan\n", ":2"),
        ("wavelength_m,level_dB\n0.011,1\n", ":2"),  # between two band centres
        ("wavelength_m,level_dB\n0.01,1\n0.01,2\n", ":3"),  # repeated band
        ("wavelength_m,level_dB\n-0.01,1\n", ":2"),
    ],
)
def test_user_spectrum_csv_errors_name_file_and_line(tmp_path: Path, text: str, where: str) -> None:
    p = tmp_path / "bad.csv"
    p.write_text(text)
    with pytest.raises(ConfigError) as exc:
        RoughnessSpectrum.from_csv(p)
    assert str(p) in str(exc.value) and where in str(exc.value)


def test_roughness_bad_input() -> None:
    with pytest.raises(ConfigError, match="length_m"):
        broadband_roughness(-36.0, DX, 1)
    with pytest.raises(ConfigError, match="spacing_m"):
        broadband_roughness(36.0, -DX, 1)
    with pytest.raises(ConfigError, match="spacing_m"):
        broadband_roughness(36.0, 0.0007, 1)  # does not divide 36 m
    with pytest.raises(ConfigError, match=r"spacing_m.*coarse"):
        broadband_roughness(36.0, 0.002, 1)  # 3.15 mm band needs < 1.4 mm
    with pytest.raises(ConfigError, match=r"length_m.*no harmonic"):
        broadband_roughness(0.5, DX, 1)  # 630 mm band does not fit
    with pytest.raises(ConfigError, match="seed"):
        broadband_roughness(36.0, DX, -1)
    with pytest.raises(ConfigError, match="n_per_band"):
        broadband_roughness(36.0, DX, 1, n_per_band=0)
    with pytest.raises(ConfigError, match="spectrum"):
        spectrum_by_name("iso3096")


# --- profile files ----------------------------------------------------------------------------


def test_profile_csv_round_trip(tmp_path: Path, iso36: BroadbandRoughness) -> None:
    p = tmp_path / "z.csv"
    write_profile_csv(p, iso36.x_m, iso36.z_m)
    assert p.read_text().splitlines()[0] == "x_m,z_m"
    x, z = read_profile_csv(p)
    np.testing.assert_allclose(x, iso36.x_m, rtol=0, atol=1e-12)
    np.testing.assert_allclose(z, iso36.z_m, rtol=1e-10, atol=0)  # 11 significant digits


@pytest.mark.parametrize(
    ("text", "where"),
    [
        ("", "empty"),
        ("x_m,z_m\n", "no data"),
        ("x,z\n0,0\n", ":1"),
        ("x_m,z_m\n0,0\n0.001,0\n0.002,nan\n0.003,0\n", ":4"),
        ("x_m,z_m\n0,0\n0.001,0\n0.0025,0\n0.003,0\n0.004,0\n", ":4"),  # non-uniform
        ("x_m,z_m\n0,0\n0.001,0\n", "at least 4"),
        ("x_m,z_m\n0,0\n0.001\n", ":3"),
    ],
)
def test_profile_csv_errors(tmp_path: Path, text: str, where: str) -> None:
    p = tmp_path / "bad.csv"
    p.write_text(text)
    with pytest.raises(ConfigError) as exc:
        read_profile_csv(p)
    assert str(p) in str(exc.value) and where in str(exc.value)


def test_profile_csv_missing_file(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="not found"):
        read_profile_csv(tmp_path / "nope.csv")


# --- CLI --------------------------------------------------------------------------------------


def test_cli_roughness_writes_profile_and_plot(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    csv, png = tmp_path / "r.csv", tmp_path / "r.png"
    rc = main(
        [
            "roughness",
            "--length-m",
            "36",
            "--spacing-m",
            "0.001",
            "--seed",
            "1",
            "--csv",
            str(csv),
            "--plot",
            str(png),
            "--json",
        ]
    )
    assert rc == 0
    out = json.loads(capsys.readouterr().out)  # exactly one JSON object on stdout
    assert out["seed"] == 1 and out["nodes"] == 36000
    _, z = read_profile_csv(csv)
    ref = broadband_roughness(36.0, 0.001, 1)
    np.testing.assert_allclose(z, ref.z_m, rtol=1e-10)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_cli_roughness_offset_and_user_spectrum(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    spec = tmp_path / "s.csv"
    spec.write_text("wavelength_m,level_dB\n0.01,0\n0.0125,0\n")
    rc = main(
        [
            "roughness",
            "--spectrum",
            str(spec),
            "--offset-dB",
            "-10",
            "--length-m",
            "2",
            "--spacing-m",
            "0.001",
            "--json",
        ]
    )
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    assert out["band_level_dB"] == [-10.0, -10.0]
    assert out["rms_m"] == pytest.approx(math.sqrt(2) * 1e-6 * 10 ** (-0.5), rel=1e-12)


@pytest.mark.parametrize(
    ("args", "field"),
    [
        (["--length-m", "-36"], "--length-m"),
        (["--spacing-m", "-0.001"], "--spacing-m"),
        (["--spacing-m", "0.0007"], "spacing_m"),
        (["--length-m", "nan"], "--length-m"),
        (["--seed", "-3"], "seed"),
        (["--spectrum", "pink"], "spectrum"),
        (["--spectrum", "missing.csv"], "missing.csv"),
    ],
)
def test_cli_roughness_bad_input_exit_2(
    args: list[str], field: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["roughness", *args]) == 2
    err = capsys.readouterr().err
    assert field in err and "Traceback" not in err
