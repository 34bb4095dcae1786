"""Every figure railcorr draws, held to one standard by :func:`railcorr.plotting.check_layout`:
no two texts overlap, no text leaves the figure, every axes keeps a third of the figure's
height, every wavelength axis carries at least four labelled ticks, no offset text.

The runs are small and synthetic where a simulation would only slow the suite down: a growth
run is built from arrays (a sinusoid run and a broadband ISO 3095 run, with wear that follows a
resonant transfer function), a passage from analytic force histories. The figures are drawn at a
low dpi (the layout is in points: the dpi changes no placement decision).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from railcorr import plotting
from railcorr.case import Case
from railcorr.plotting import LayoutError, Reference, assert_layout, check_layout

DPI = 50


def _ok(fig: Any, **kw: Any) -> None:
    assert_layout(fig, dpi=DPI, **kw)


# --------------------------------------------------------------------------- the checker


def test_check_layout_finds_overlaps_offsets_small_axes_and_sparse_wavelength_ticks() -> None:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(4.0, 6.0))
    axs = fig.subplots(4, 1)  # four stacked rows: each well under a third of the height
    axs[0].text(0.5, 0.5, "overlapping text", transform=axs[0].transAxes)
    axs[0].text(0.52, 0.5, "overlapping text", transform=axs[0].transAxes)
    axs[1].plot([0.0, 1.0], [2.516e8, 2.528e8])  # an offset text "1e8" / "+2.5e8"
    axs[2].semilogx([0.005, 0.5], [1.0, 2.0])  # labels only at the decades, as issue 26 saw
    axs[2].set_xlabel("wavelength λ [m]")  # fewer than four labelled ticks
    axs[3].text(1.2, 0.5, "outside", transform=axs[3].transAxes)
    fig.set_dpi(DPI)
    problems = check_layout(fig)
    text = "\n".join(problems)
    assert "'overlapping text' and 'overlapping text' overlap" in text
    assert "offset text" in text
    assert "wavelength x axis" in text and "labelled ticks" in text
    assert "'outside' reaches outside the figure" in text
    assert sum("of the figure's height" in p for p in problems) == 4
    # assert_layout: the same problems as one failure naming the figure, the dpi restored
    fig.set_dpi(72.0)
    with pytest.raises(LayoutError) as err:
        assert_layout({"bad": fig, "clean": plotting.figure()[0]}, dpi=DPI)
    assert list(err.value.problems) == ["bad"] and err.value.problems["bad"] == problems
    assert isinstance(err.value, AssertionError)
    assert "bad: texts 'overlapping text'" in str(err.value)
    assert fig.dpi == 72.0
    with pytest.raises(LayoutError, match="#1"):
        assert_layout([plotting.figure()[0], axs[2]], dpi=DPI)  # an axes: its figure
    with pytest.raises(ValueError, match="no figure"):
        assert_layout({})


def test_check_layout_passes_a_clean_figure_and_the_tags_keep_clear() -> None:
    fig, axs = plotting.figure(figsize=(6.0, 4.0))
    ax = axs[0, 0]
    lam = np.geomspace(0.01, 0.6, 40)
    ax.plot(lam, np.sin(np.log(lam)), **plotting.rail_style(0, lam.size))
    ax.set_xlim(0.63, 0.0095)
    plotting.wavelength_axis(ax)
    ax.set_title("a title above the tags")
    # nine lines, three of them within 3 % (one tag), the rest close enough to need rows
    refs = [Reference(f"line {k}", f) for k, f in enumerate((100, 101, 102.5, 130, 160))]
    refs += [Reference("long named line", 190.0, "long tag one")]
    refs += [Reference("other", 200.0, "long tag two"), Reference("f", 210.0, "$f_{sp}$")]
    groups = plotting.mark_references(ax, refs, speed_m_s=40.0)
    assert next(len(g.members) for g in groups) == 3  # 100, 101, 102.5 Hz share a tag
    plotting.add_key(ax, series_from=ax, groups=groups, speed_m_s=40.0)
    _ok(fig)
    # ... and without the layout the same tags would overlap: the rows are what keeps them apart
    art = next(a for a in ax.artists if hasattr(a, "xs"))
    ys = {round(t.get_position()[1], 3) for t in art.texts if t.get_visible()}
    assert len(ys) >= 2


def test_group_references_merges_within_tolerance_and_numbers_the_untagged() -> None:
    g = plotting.group_references(
        [("a", 100.0), ("b", 102.0), ("c", 110.0), Reference("d", 300.0, "x")], tolerance=0.03
    )
    assert [m.name for m in g[0].members] == ["a", "b"] and g[0].tag == "1"
    assert g[1].tag == "2" and g[2].tag == "x"
    assert g[0].name == "a / b"
    assert plotting.group_references([("nan", math.nan), ("neg", -1.0)]) == []


def test_spread_keeps_order_separation_and_bounds() -> None:
    targets = [5.0, 5.1, 5.2, 9.0, 0.1]
    y = plotting.spread(targets, [1.0] * 5, 0.0, 10.0)
    order = np.argsort(targets)
    assert np.all(np.diff(y[order]) >= 1.0 - 1e-12)
    assert y.min() >= 0.5 - 1e-12 and y.max() <= 9.5 + 1e-12
    assert abs(np.mean(y[:3]) - 5.1) < 1e-12  # a cluster centred on its targets
    assert plotting.spread([3.0], [1.0], 0.0, 10.0).tolist() == [3.0]  # a lone label stays


@pytest.mark.parametrize(
    ("lo", "hi", "expect"),
    [
        (0.0095, 0.63, [0.01, 0.02, 0.05, 0.1, 0.2, 0.5]),
        (0.105, 0.115, None),  # narrower than any 1-2-5 set: linear steps
        (1e-6, 1e6, None),  # twelve decades: decades only
    ],
)
def test_nice_log_ticks(lo: float, hi: float, expect: list[float] | None) -> None:
    t = plotting.nice_log_ticks(lo, hi)
    assert len(t) >= 4 and np.all((t >= lo * (1 - 1e-9)) & (t <= hi * (1 + 1e-9)))
    if expect is not None:
        np.testing.assert_allclose(t, expect)
    assert len(t) <= 12


def test_scaled_axis_puts_the_power_into_the_label() -> None:
    fig, axs = plotting.figure()
    ax = axs[0, 0]
    ax.plot([0, 1], [-3.2e-6, 7.5e-6])
    e = plotting.scaled_axis(ax, "y", quantity="growth rate γ", unit="per passage")
    assert e == -6 and ax.get_ylabel() == "growth rate γ [10⁻⁶ per passage]"
    fig.canvas.draw()
    labels = [t.get_text() for t in ax.get_yticklabels() if t.get_text()]
    assert "6" in labels and "−2" in labels and all("e" not in s for s in labels)
    _ok(fig)


def test_save_figure_writes_png_and_svg(tmp_path: Path) -> None:
    fig, _ = plotting.figure()
    paths = plotting.save_figure(fig, tmp_path / "sub" / "f.png", dpi=DPI)
    assert [p.name for p in paths] == ["f.png", "f.svg"]
    assert paths[0].read_bytes()[:4] == b"\x89PNG"
    assert b"<svg" in paths[1].read_bytes()[:400]
    assert plotting.save_figure(fig, tmp_path / "g.pdf")[0].read_bytes()[:4] == b"%PDF"
    assert len(plotting.save_figure(fig, tmp_path / "h.png", vector=None)) == 1


# --------------------------------------------------------------------------- the report


def _growth_run(tmp_path: Path, kind: str) -> Path:
    """A run file from arrays: 3 passages × 100 on a 6 m lap at 142 km/h, wear from a resonant
    transfer function of the profile (peaks at f_sp and near 360 Hz), wheelset lines."""
    from railcorr.growth import GrowthResult, GrowthState

    doc: dict[str, Any] = {
        "vehicle": {"wheelset": "rigid", "speed_kmh": 142.0},
        "track": {"n_bays": 10},
        "run": {"passages": 3, "passages_per_update": 100},
        "irregularity": (
            {"kind": "sinusoid", "wavelength_m": 0.11, "amplitude_m": 1e-5}
            if kind == "sinusoid"
            else {"kind": "iso3095", "seed": 2}
        ),
    }
    case = Case.from_dict(doc)
    L, dx = case.track.length_m, 1e-3
    x = np.arange(round(L / dx)) * dx
    V = case.vehicle.speed_m_s
    if kind == "sinusoid":
        k = round(L / 0.11)
        z = 1e-5 * np.sin(2 * np.pi * k * x / L)
        z0 = np.stack([z, z])
    else:
        from railcorr.surface import broadband_roughness

        r = broadband_roughness(L, dx, 2)
        z0 = np.stack([r.z_m, np.roll(r.z_m, 1234)])
    f = np.fft.rfftfreq(x.size, dx) * V
    # |H|: a resonance near 360 Hz and a peak at f_sp; wear in the troughs of rail 0 (−H, the
    # corrugation grows) and on the crests of rail 1 (+H, it decays), as the paper's Figure 8
    H = 2e-4 / np.abs(1 - (f / 360.0) ** 2 + 0.3j * f / 360.0)
    H += 1e-4 * np.exp(-(((f - 65.7) / 8) ** 2))
    sp = np.abs(np.sin(np.pi * x / case.track.sleeper_spacing_m))
    wear = []
    for r in (0, 1):
        w = np.fft.irfft(np.fft.rfft(z0[r]) * H * (-1.0 if r == 0 else 0.6), n=x.size)
        wear.append(np.abs(w).max() * 1.5 + w + 2e-11 * sp)
    wear_a = np.array(wear)
    Nu, n = 100.0, 3
    profiles = [z0 - j * Nu * wear_a for j in range(n + 1)]
    F = 4e8 * (1 + (f / 250.0) ** 2) / np.abs(1 - (f / 1050.0) ** 2 + 0.2j * f / 1050.0)
    N = 1e5 + np.fft.irfft(np.fft.rfft(z0) * F, n=x.size)
    Fx = 0.3 * N + 0.1 * np.fft.irfft(np.fft.rfft(z0) * F * (f / 400.0), n=x.size)
    st = GrowthState(
        case_toml=case.to_toml(),
        identity="synthetic",
        surfaces_z=np.zeros((2, 1, x.size)),
        profiles=profiles,
        wear=[wear_a] * n,
        wear_volume_m3=[np.ones(2)] * n,
        mean_normal_force_N=[np.full(2, 1e5)] * n,
        mean_force_x_N=[np.full(2, 3e4)] * n,
        first_forces=np.stack([N, Fx]),
        first_position_m=x,
    )
    lines = (
        ("bending 3 forward", 361.0),
        ("wheel (0,2) backward", 360.4),
        ("wheel (0,2) forward", 402.0),
        ("bending 3 backward", 330.0),
    )
    result = GrowthResult.from_state(case, st, x, lines)
    return result.save(tmp_path / f"{kind}.nc")


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("runs")
    return {kind: _growth_run(d, kind) for kind in ("sinusoid", "broadband")}


@pytest.mark.parametrize("kind", ["sinusoid", "broadband"])
def test_report_figures_pass_the_layout_check(runs: dict[str, Path], kind: str) -> None:
    from railcorr.report import FIGURES, read_run, report_figures

    d = read_run(runs[kind])
    assert d.single_band == (kind == "sinusoid")
    figs = report_figures(d)
    assert list(figs) == list(FIGURES)
    assert_layout(figs, dpi=DPI)


def test_report_draws_the_papers_layout(runs: dict[str, Path]) -> None:
    from railcorr.report import read_run, report_figures

    figs = report_figures(read_run(runs["broadband"]))
    # Figures 8/9: one rail per panel, (a) low and (b) high; wear solid, irregularity dash-dot
    fig = figs["wear_vs_irregularity"]
    titles = [a.get_title(loc="left") for a in fig.axes]
    assert titles[0].startswith("(a) rail 0 (low)") and titles[1].startswith("(b) rail 1 (high)")
    assert [ln.get_linestyle() for ln in fig.axes[0].get_lines()][:2] == ["-", "-."]
    # Figure 11: γ in scaled units on a reversed wavelength axis in mm, both rails
    ax = figs["growth_rate"].axes[0]
    assert ax.xaxis_inverted() and ax.get_xscale() == "log"
    assert ax.get_xlabel() == "wavelength λ [mm]"
    assert ax.get_ylabel().startswith("growth rate γ [10") and "per passage" in ax.get_ylabel()
    assert {ln.get_label() for ln in ax.get_lines()} >= set(plotting.RAIL_LABELS)
    figs["growth_rate"].canvas.draw()
    ticks = {t.get_text() for t in ax.get_xticklabels()}
    assert {"20", "50", "100", "200", "500"} <= ticks
    # Figure 13: (a) longitudinal, (b) normal, against frequency in Hz
    f13 = figs["force_ratio"]
    axs = [a for a in f13.axes if a.get_title(loc="left")]
    assert [a.get_title(loc="left") for a in axs] == ["(a) longitudinal force", "(b) normal force"]
    assert axs[1].get_xlabel() == "excitation frequency V/λ [Hz]"


def test_single_band_run_gets_labelled_bars(runs: dict[str, Path]) -> None:
    from railcorr.report import read_run, report_figures

    d = read_run(runs["sinusoid"])
    figs = report_figures(d)
    ax = figs["growth_rate"].axes[0]
    bars = ax.patches
    assert len(bars) == 2  # one bar per rail
    g = [c["growth_rate"] for c in d.corrugation or []]
    scale = 10.0 ** -int(
        ax.get_ylabel()
        .split("[10")[1]
        .split()[0]
        .translate(str.maketrans("⁻⁰¹²³⁴⁵⁶⁷⁸⁹", "-0123456789"))
    )
    np.testing.assert_allclose([b.get_height() for b in bars], g)
    shown = [t.get_text() for t in ax.texts]
    assert shown == [f"{v * scale:+.3g}".replace("-", "−") for v in g]
    assert g[0] > 0 > g[1]  # the synthetic wear: in the troughs on rail 0, on the crests on 1
    assert len(figs["force_ratio"].axes) == 2 and len(figs["wear_ratio"].axes[0].patches) == 2


def test_write_report_writes_svg_beside_every_png(runs: dict[str, Path], tmp_path: Path) -> None:
    from railcorr.report import FIGURES, write_report

    s = write_report(runs["sinusoid"], tmp_path / "rep", dpi=DPI)
    for name in FIGURES:
        assert (tmp_path / "rep" / f"{name}.png").stat().st_size > 1000
        assert b"<svg" in (tmp_path / "rep" / f"{name}.svg").read_bytes()[:400]
    assert str(tmp_path / "rep" / "growth_rate.svg") in s["files"]
    assert "`growth_rate.svg`" in (tmp_path / "rep" / "summary.md").read_text()


# --------------------------------------------------------------------------- the other plots


def test_passage_figure(tmp_path: Path) -> None:
    from railcorr.interaction import PassageResult
    from railcorr.interaction.results import VARIABLES

    case = Case.from_dict({"vehicle": {"wheelset": "rigid"}, "track": {"n_bays": 60}})
    L, ds = case.track.length_m, 1e-3
    x = np.arange(round(L / ds)) * ds
    V = case.vehicle.speed_m_s
    N = 1e5 + 5e3 * np.sin(2 * np.pi * 60.0 * x / V) + 2e3 * np.sin(2 * np.pi * 360.0 * x / V)
    data = {name: np.zeros((2, x.size)) for name in VARIABLES}
    data["normal_force_N"] = np.stack([N, 0.98 * N])
    data["force_x_N"] = np.stack([-0.1 * N, 0.1 * N])
    p = PassageResult(case, ds / V, ds, L, x, data, (0, 0), 1.0, 0.5, 0.0, 0.0, (1e5, 1e5))
    fig = p.figure()
    assert len(fig.axes) == 6
    lo, hi = p.window_m()
    assert hi - lo == pytest.approx(2 * case.track.sleeper_spacing_m)
    win = fig.axes[1]
    assert win.get_xlim() == pytest.approx((lo, hi))
    _ok(fig)
    assert p.plot() is not None and p.plot_spectrum() is not None
    with pytest.raises(Exception, match="variable"):
        p.plot(variable="nope")


def test_receptance_figure() -> None:
    from railcorr.track import CyclicTrack, TrackParameters
    from railcorr.track.results import Receptance

    track = CyclicTrack(TrackParameters(n_bays=10))
    f = np.geomspace(20.0, 3000.0, 120)
    H = track.point_receptance(f, [0.0, 0.3], load="single")
    rec = Receptance(f, ("0.0", "0.3"), np.array([0.0, 0.3]), H, "single", track.summary())
    fig = rec.figure()  # what `railcorr track receptance --plot` writes
    assert len(fig.axes) == 2 and fig.axes[1].get_ylabel() == "phase [deg]"
    _ok(fig)
    _ok(rec.plot().get_figure())


@pytest.fixture(scope="module")
def coarse_wheelset() -> Any:
    from railcorr.wheelset import build_wheelset

    return build_wheelset(
        mesh_size=0.06, corner_mesh_size=0.03, max_harmonic=2, max_frequency_Hz=2000.0
    )


def test_wheelset_modes_and_campbell_figures(coarse_wheelset: Any) -> None:
    from railcorr.wheelset import campbell, list_modes

    _ok(list_modes(coarse_wheelset).plot().get_figure())
    cb = campbell(coarse_wheelset.model, np.arange(0.0, 251.0, 25.0))
    _ok(cb.plot(wavelengths_m=(0.11, 0.156)).get_figure())
    zoom = cb.plot(f_range_Hz=(300.0, 420.0), wavelengths_m=(0.11,), crossings=cb.crossings())
    _ok(zoom.get_figure())


def test_roughness_and_spectrum_figures(tmp_path: Path) -> None:
    from railcorr.cli.surface import plot_band_spectrum, plot_roughness
    from railcorr.spectra import amplitude_spectrum, band_spectrum
    from railcorr.surface import broadband_roughness

    r = broadband_roughness(6.0, 1e-3, 1)
    sp = amplitude_spectrum(r.z_m, 1e-3)
    _ok(plot_roughness(str(tmp_path / "r.png"), r, band_spectrum(sp, 3)))
    assert (tmp_path / "r.svg").exists()
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fine = band_spectrum(sp, 24)
    _ok(plot_band_spectrum(str(tmp_path / "s.png"), fine, title="a profile"))


def test_contact_figures(tmp_path: Path) -> None:
    from railcorr.contact.case import load_case, run_case
    from railcorr.contact.plot import plot_contact

    case, completed = load_case(None)
    res = run_case(case, completed)
    _ok(plot_contact(res.normal, res.tangential, title="railcorr: the default contact"))
    _ok(res.plot().get_figure())
    _ok(plot_contact(res.normal))


def test_growth_result_plot(runs: dict[str, Path]) -> None:
    from railcorr.growth import GrowthResult

    _ok(GrowthResult.load(runs["broadband"]).plot().get_figure())


@pytest.mark.parametrize("kind", ["sinusoid", "iso3095", "none"])
def test_report_of_a_real_run_passes_the_layout_check(tmp_path: Path, kind: str) -> None:
    """A real (short, coarse) growth run, not arrays: NaN bands, real spectra, real lines."""
    from railcorr.growth import run_growth
    from railcorr.report import report_figures

    case = Case.from_dict(
        {
            "vehicle": {"wheelset": "rigid", "speed_kmh": 100.0},
            "track": {"n_bays": 5},
            "contact": {"model": "hertz-fastsim", "element_size_m": 2e-3},
            "rails": {"nodes_per_element": 2},  # 1 mm rail grid: the ISO bands down to 3.15 mm
            "irregularity": {"kind": kind},
            "run": {"run_in_m": 3.0, "passages": 1, "passages_per_update": 10},
        }
    )
    run_growth(case, tmp_path / "run.nc")
    figs = report_figures(tmp_path / "run.nc")
    assert_layout(figs, dpi=DPI)
    if kind == "none":  # smooth rails: the band figures say why they are empty
        assert "no band holds initial roughness" in figs["growth_rate"].axes[0].texts[0].get_text()


# --------------------------------------------------------------------------- the study's figures
def _rail_mechanism(rail: int, rng: np.random.Generator) -> Any:
    from railcorr.study.mechanism import PARTS, RailMechanism

    parts = {p: complex(*rng.normal(0.0, 2e-6, 2)) for p in PARTS}
    c = complex(1e-5, 0.0)
    fields: dict[str, Any] = dict(
        rail=rail,
        wavelength_m=0.11,
        frequency_Hz=358.6,
        corrugation_m=c,
        total=sum(parts.values()),
        amount=parts["normal"],
        placement=parts["patch_shift"],
        normal_force_N_m=2.4e8 + 1e8j,
        creepage_per_m=7e-5j,
        force_x_N_m=1e7j,
        centroid_shift=1e-3j,
        pressure_shift=1e-3j,
        geometric_shift=1e-3j,
        mean_wear_m=6e-10,
        mean_centroid_m=-5e-3,
        dV_dN_m_N=1e-14,
        dV_dxi_m=1e-7,
        dc_dN_m_N=1e-9,
        dc_dxi_m=1e-2,
        mean_normal_force_N=1e5,
        mean_creepage_x=2e-3,
        mean_force_x_N=2e4,
    )
    fields.update(parts)
    return RailMechanism(**fields)


def test_study_figures_pass_the_layout_check() -> None:
    """The paper study's scan, bars, ensemble and mechanism phasors (railcorr.study.figures)."""
    from railcorr.study.figures import plot_bars, plot_ensemble, plot_mechanism, plot_scan
    from railcorr.study.mechanism import MechanismResult

    rng = np.random.default_rng(3)
    v = np.arange(125.0, 161.0, 5.0)
    g = 1e-6 * np.vstack([np.sin(v / 7.0), np.cos(v / 5.0)])
    p = np.vstack([150.0 * np.sin(v / 9.0), 90.0 * np.cos(v / 4.0)])
    _ok(plot_scan(v, g, p, crossing_kmh=142.0, title="B-F: speed scan"))
    w = np.arange(125.0, 161.0, 1.0)
    witness = (w, 1e-6 * np.vstack([np.sin(w / 7.0), np.cos(w / 5.0)]), np.vstack([w, -w]))
    _ok(plot_scan(v, g, p, crossing_kmh=142.0, witness=witness, title="B-F: with the screen"))
    variants = ["paper case", "hertz-fastsim", "rigid wheelset", "scheme paper"]
    variants += [f"track.rail_damping_ratio = {x}" for x in (0, 0.02)]
    bars = {n: (float(rng.normal(0, 1e-6)), float(rng.normal(0, 1e-6))) for n in variants}
    _ok(plot_bars(bars, quantity="γ", unit="per passage", title="B-F: contrasts"))
    phases = {n: (float(rng.uniform(-180, 180)), float(rng.uniform(-180, 180))) for n in variants}
    _ok(plot_bars(phases, quantity="wear phase", unit="°", scaled=False, title="B-F"))
    lam = 0.6 * 2.0 ** (-np.arange(0, 120) / 24.0)
    lam = lam[lam > 0.02]
    mean = 1e-6 * np.vstack([np.sin(np.log(lam) * 3), np.cos(np.log(lam) * 2)])
    _ok(plot_ensemble(lam, mean, mean - 5e-7, mean + 5e-7, title="ISO-142: 8 seeds"))
    m = MechanismResult(
        Case.from_dict({}), (_rail_mechanism(0, rng), _rail_mechanism(1, rng)), (0.01, 0.02)
    )
    _ok(plot_mechanism(m))


def _screen_result() -> Any:
    """A small ScreenResult from made-up smooth arrays (no simulation): 5 speeds, the growth
    bands of a 36 m lap, resonant-looking transfer functions, the parts of W summing to W."""
    from railcorr.growth import growth_bands
    from railcorr.screening.model import WEAR_TERMS
    from railcorr.screening.results import COMPLEX, ScreenResult

    case = Case.from_dict({})
    grid = growth_bands(36.0, 1e-3)
    edges = np.asarray(grid.edges_m, dtype=float)
    lam = np.sqrt(edges[:-1] * edges[1:])
    v = np.linspace(100.0, 180.0, 5)
    f = (v[:, None, None] / 3.6) / lam[None, None, :]  # (speed, 1, band)
    rail = np.array([0.0, 1.0])[None, :, None]
    # a damped resonance near 400 Hz (rail 1 a little higher), and its phase swing
    f0 = 400.0 * (1.0 + 0.1 * rail)
    h = 1.0 / (1.0 - (f / f0) ** 2 + 0.2j * f / f0)
    cplx = {}
    for i, key in enumerate(COMPLEX):
        cplx[key] = (10.0 ** (i - 4)) * h * np.exp(1j * 0.3 * i)
    terms = np.stack(
        [0.3 * (j + 1) * 1e-6 * h * np.exp(1j * (0.9 * j + 0.4)) for j in range(len(WEAR_TERMS))],
        axis=-1,
    )
    cplx["wear"] = terms.sum(axis=-1)
    growth = np.log(np.abs(1.0 - cplx["wear"]))  # eq S1 for one wavelength per band
    shape = (v.size, 2)
    return ScreenResult(
        case=case,
        speed_kmh=v,
        band_centre_m=lam,
        band_edges_m=edges,
        growth_rate=growth,
        complex_=cplx,
        wear_terms=terms,
        operating_normal_force_N=np.full(shape, 1e5),
        operating_creepage_x=np.full(shape, 2e-3),
        settings={},
        lines={
            "sleeper_spacing_m": 0.6,
            "pinned_pinned_Hz": 1050.0,
            "sleeper_Hz": 380.0,
            "campbell_crossings": [
                {
                    "label": "B-F (wheel (0,2) × bending 3)",
                    "modes": ["wheel (0,2) sym backward", "bending 3 forward"],
                    "speed_kmh": 140.0,
                    "f_Hz": 520.0,
                    "wavelength_m": 140.0 / 3.6 / 520.0,
                },
                {
                    "label": "F-B (wheel (0,3) × bending 4)",
                    "modes": ["wheel (0,3) sym forward", "bending 4 backward"],
                    "speed_kmh": 160.0,
                    "f_Hz": 540.0,
                    "wavelength_m": 160.0 / 3.6 / 540.0,
                },
            ],
        },
    )


def test_screening_figures_pass_the_layout_check(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Every figure ``railcorr screen --plot`` writes (caught on their way into save_figure, so
    the very figures of the files are checked), the growth map of ScreenResult.plot, and the
    map and phasors of a sinusoid case (its corrugation line and band)."""
    from railcorr.screening.figures import Overlay, figure_set

    saved: dict[str, Any] = {}

    def fake_save(fig: Any, path: Any, **_kw: Any) -> tuple[Path, ...]:
        saved[Path(path).name] = fig
        return (Path(path), Path(path).with_suffix(".svg"))

    monkeypatch.setattr(plotting, "save_figure", fake_save)
    res = _screen_result()
    overlay = Overlay(
        np.array([120.0, 140.0, 160.0]),
        np.array([0.05, 0.08, 0.12]),
        np.array([0, 1, 0], dtype=np.int64),
        np.array([2e-7, -1e-7, 5e-8]),
        "sweep.nc",
    )
    written = res.plot_set(tmp_path / "screen.png", overlay=overlay)
    names = [f"screen_{k}.png" for k in figure_set(res) if k != "map"]
    assert sorted(saved) == sorted(["screen.png", *names])
    assert {"screen.svg", "screen_bands.svg", "screen_terms.svg"} <= {p.name for p in written}
    assert sum(n.startswith("screen_transfer") for n in saved) >= 2
    _ok(saved)
    _ok(res.plot(rail=1))
    sinusoid = _screen_result()
    object.__setattr__(sinusoid, "lines", {"corrugation_wavelength_m": 0.05})
    figs = figure_set(sinusoid)
    _ok({k: figs[k] for k in ("map", "terms")})
