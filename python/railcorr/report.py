"""The report of a growth run: the paper's Figures 8–13 and a short markdown summary.

``write_report(RUN.nc, DIR)`` reads a run file (:mod:`railcorr.growth`) and writes each figure
as PNG with an SVG (or PDF) beside it, in the paper's layout (both rails in every figure, the
paper's axes and units):

* ``wear_vs_irregularity`` — (a) low, (b) high rail: centre-line wear per passage against the
  initial irregularity (out of scale) with the sleepers marked (Figures 8, 9);
* ``wear_spectrum`` — Hann-windowed amplitude spectra of the wear over 30 m (or the lap)
  against frequency with f_sp, f_c and f_c ± n f_sp marked (Figure 10);
* ``growth_rate`` — growth rates per 1/24-octave band, both rails, reversed wavelength axis in
  mm, positive bands shaded (Figure 11);
* ``wear_ratio``, ``force_ratio`` — wear/roughness and (a) longitudinal, (b) normal
  force/roughness ratios (Figures 12, 13);

with the track's pinned–pinned and sleeper frequencies, the sleeper-passing frequency and the
wheelset's crossing modes at the run's speed marked, and ``summary.md``: on which rail which
wavelengths grow. A single-band run (a sinusoid) gets labelled bars of the band's γ, wear ratio
and force ratios instead of spectra with one point. :func:`report_figures` returns the figures
without writing them (the layout tests check them with :func:`railcorr.plotting.check_layout`).
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from railcorr import plotting
from railcorr.case import Case
from railcorr.results import jsonable

RAIL_NAMES = plotting.RAIL_LABELS


def _open(path: str | Path) -> Any:
    from railcorr.interaction.results import open_dataset

    return open_dataset(path, ("profile_m", "wear_depth_m", "growth_rate"))


def characteristic_frequencies(case: Case) -> dict[str, float]:
    """Frequencies that fix corrugation wavelengths: sleeper passing, the track's pinned–pinned
    and sleeper resonances (in phase and anti-phase), Hz."""
    from railcorr.track.modes import pinned_pinned_frequency_Hz

    tp = case.track
    return {
        "sleeper passing f_sp": case.vehicle.speed_m_s / tp.sleeper_spacing_m,
        "pinned-pinned": pinned_pinned_frequency_Hz(tp.rail, tp.sleeper_spacing_m),
        "sleeper (in phase)": tp.sleeper_frequency_Hz("symmetric"),
        "sleeper (anti-phase)": tp.sleeper_frequency_Hz("antisymmetric"),
    }


@dataclass(frozen=True, eq=False)
class RunData:
    """What the report's figures draw, read once from a run file (SI units, arrays by rail)."""

    case: Case
    x_m: np.ndarray
    z0_m: np.ndarray  # (2, nx) initial centre lines
    wear_m: np.ndarray  # (2, nx) mean wear depth per real passage
    band_centre_m: np.ndarray
    growth_rate: np.ndarray  # (2, bands)
    wear_ratio: np.ndarray
    normal_force_ratio_N_m: np.ndarray
    longitudinal_force_ratio_N_m: np.ndarray
    lines_Hz: dict[str, float]
    wheelset_lines_Hz: dict[str, float]
    passages: int
    passages_per_update: float
    corrugation: list[dict[str, float]] | None  # corrugation_growth per rail (sinusoid runs)
    f_c_Hz: float | None

    @property
    def speed_m_s(self) -> float:
        return float(self.case.vehicle.speed_m_s)

    @property
    def spacing_m(self) -> float:
        return float(self.x_m[1] - self.x_m[0])

    @property
    def band_count(self) -> int:
        """The most bands with a value on one rail (0: no initial roughness)."""
        return int(np.isfinite(self.growth_rate).sum(axis=1).max())

    @property
    def single_band(self) -> bool:
        """One corrugation band (a sinusoid): band values as bars, not spectra."""
        return self.corrugation is not None or 0 < self.band_count <= SINGLE_BAND_MAX


#: A run whose rails hold at most this many bands with initial content is drawn as bars.
SINGLE_BAND_MAX = 3


def read_run(run_path: str | Path) -> RunData:
    """The report's view of a run file (:mod:`railcorr.growth`)."""
    ds = _open(run_path)
    case = Case.from_dict(tomllib.loads(ds.attrs["config_toml"]))
    V = case.vehicle.speed_m_s
    L = case.track.length_m
    x = ds["x_m"].values
    wear = ds["wear_depth_m"].values.mean(axis=0)
    ws_lines = {}
    if "wheelset_line_frequency_Hz" in ds:
        for lab, f in zip(
            ds["wheelset_line_label"].values, ds["wheelset_line_frequency_Hz"].values, strict=True
        ):
            ws_lines[str(lab)] = float(f)
    irr = case.irregularity
    corr = f_c = None
    if irr.kind == "sinusoid":
        from railcorr.growth import corrugation_growth

        f_c = V / (L / max(1, round(L / irr.wavelength_m)))
        corr = corrugation_growth(
            ds["profile_m"].values[0],
            ds["profile_m"].values[-1],
            wear,
            float(x[1] - x[0]),
            L,
            irr.wavelength_m,
            int(ds.attrs["passages"]) * float(ds.attrs["passages_per_update"]),
        )
    return RunData(
        case=case,
        x_m=x,
        z0_m=ds["profile_m"].values[0],
        wear_m=wear,
        band_centre_m=ds["band_centre_wavelength_m"].values,
        growth_rate=ds["growth_rate"].values,
        wear_ratio=ds["wear_ratio"].values,
        normal_force_ratio_N_m=ds["normal_force_ratio_N_m"].values,
        longitudinal_force_ratio_N_m=ds["longitudinal_force_ratio_N_m"].values,
        lines_Hz=characteristic_frequencies(case),
        wheelset_lines_Hz=ws_lines,
        passages=int(ds.attrs["passages"]),
        passages_per_update=float(ds.attrs["passages_per_update"]),
        corrugation=corr,
        f_c_Hz=f_c,
    )


def _crossing_modes(ws_lines: dict[str, float]) -> dict[str, float]:
    """The wheelset lines of the corrugation mechanism: third bending and the (0,2) wheel
    modes (the crossing of the paper's B-F and B-B cases)."""
    return {k: f for k, f in ws_lines.items() if "bending 3" in k or "(0,2)" in k}


#: Short tags of the track's characteristic frequencies at their lines (the key names them).
_TAGS = {
    "sleeper passing f_sp": "$f_{sp}$",
    "pinned-pinned": "$f_{pp}$",
    "sleeper (in phase)": "$f_{s}$",
    "sleeper (anti-phase)": "$f_{s}'$",
}


def references(d: RunData) -> list[plotting.Reference]:
    """The lines the band figures carry: f_sp, the track's pinned–pinned and sleeper
    frequencies, and the wheelset's crossing modes at the run's speed (numbered)."""
    refs = [
        plotting.Reference(k.replace(" f_sp", ""), f, _TAGS.get(k, ""))
        for k, f in d.lines_Hz.items()
    ]
    refs += [
        plotting.Reference(f"wheelset: {k}", f)
        for k, f in _crossing_modes(d.wheelset_lines_Hz).items()
    ]
    return refs


def _rail_title(d: RunData, r: int) -> str:
    letter = "ab"[r]
    text = f"({letter}) {RAIL_NAMES[r]}"
    c = d.corrugation[r] if d.corrugation else None
    if c is not None and c["growth_rate"] is not None and np.isfinite(c["growth_rate"]):
        verdict = "grows" if c["growth_rate"] > 0 else "decays"
        text += f": wear phase {_deg(c['wear_phase_deg'])} to the corrugation, it {verdict}"
    return text


def _deg(angle: float) -> str:
    return f"{angle:.0f}°".replace("-", "−")


def figure_wear_vs_irregularity(d: RunData) -> Any:
    """Figures 8, 9: centre-line wear depth per passage over a few sleeper bays, with the
    initial irregularity out of scale (dash-dot) and the sleepers (dotted), one rail per
    panel."""
    from matplotlib.lines import Line2D

    tp = d.case.track
    fig, axs = plotting.figure(2, 1, figsize=(9.0, 6.0), sharex=True)
    x = d.x_m
    end = min(d.case.track.length_m, 3 * tp.sleeper_spacing_m)
    window = x <= end
    sleepers = (np.arange(tp.n_bays) + 0.5) * tp.sleeper_spacing_m
    sleepers = sleepers[sleepers <= x[window][-1]]
    amp_um = [float(np.ptp(d.z0_m[r, window]) / 2 * 1e6) for r in (0, 1)]
    for r in (0, 1):
        ax = axs[r, 0]
        w = d.wear_m[r, window] * 1e9
        ax.plot(x[window], w, color="k", lw=1.1, label="wear depth per passage")
        z = d.z0_m[r, window]
        if np.ptp(z) > 0.0:
            # out of scale: the irregularity's swing drawn as wide as the wear's, about its mean
            s = (np.ptp(w) / np.ptp(z)) if np.ptp(w) > 0 else 1e9
            ax.plot(
                x[window],
                w.mean() + (z - z.mean()) * s,
                color=plotting.COLOURS["vermillion"],
                lw=0.9,
                ls="-.",
                label=f"initial irregularity (out of scale, ±{max(amp_um):.3g} µm)",
            )
        for xs in sleepers:
            ax.axvline(xs, color="0.35", lw=1.0, ls=":", zorder=0.5)
        plotting.scaled_axis(ax, "y", quantity="wear depth", unit="nm", exponent=0)
        ax.set_title(_rail_title(d, r), loc="left")
        ax.grid(True, alpha=0.25)
    axs[1, 0].set_xlabel("position along the track x [m]")
    axs[1, 0].set_xlim(float(x[0]), end)
    sleeper = Line2D([], [], color="0.35", lw=1.0, ls=":", label="position of sleepers")
    handles, labels = axs[0, 0].get_legend_handles_labels()
    fig.legend(
        [*handles, sleeper],
        [*labels, "position of sleepers"],
        loc="outside lower center",
        ncols=3,
        fontsize=plotting.FONT["key"],
        frameon=False,
    )
    return fig


def _spectrum_references(d: RunData, f_max: float) -> list[plotting.Reference]:
    f_sp = d.lines_Hz["sleeper passing f_sp"]
    refs = [plotting.Reference("sleeper passing", f_sp, "$f_{sp}$")]
    refs += [plotting.Reference("harmonic", n * f_sp, f"${n}f_{{sp}}$") for n in (2, 3)]
    if d.f_c_Hz is not None:
        f_c = d.f_c_Hz
        refs.append(plotting.Reference("corrugation", f_c, "$f_c$"))
        refs.append(plotting.Reference("harmonic", 2 * f_c, "$2f_c$"))
        for n in (1, 2, 3):  # the sidebands the sleeper passing modulates f_c into
            k = "" if n == 1 else str(n)
            refs.append(plotting.Reference("sideband", f_c - n * f_sp, f"$f_c-{k}f_{{sp}}$"))
            refs.append(plotting.Reference("sideband", f_c + n * f_sp, f"$f_c+{k}f_{{sp}}$"))
    return [r for r in refs if 0.0 < r.f_Hz <= f_max]


def figure_wear_spectrum(d: RunData) -> Any:
    """Figure 10: Hann-windowed amplitude spectra of the wear depth over 30 m (or the lap)
    against frequency, both rails, f_sp, f_c and the sidebands f_c ± n f_sp marked."""
    from railcorr.spectra import amplitude_spectrum

    V, L, dx = d.speed_m_s, d.case.track.length_m, d.spacing_m
    record = min(30.0, L)
    fig, axs = plotting.figure(figsize=(9.0, 4.8))
    ax = axs[0, 0]
    f_max = min(1500.0, 0.45 * V / dx)
    top = 0.0
    for r in (0, 1):
        sp = amplitude_spectrum(d.wear_m[r], dx, record_m=record, window="hann", speed_m_s=V)
        f, a = sp.frequency_Hz, sp.amplitude_m * 1e9
        sel = (f > 0.0) & (f <= f_max)
        style = plotting.rail_style(r, int(sel.sum()))
        ax.plot(f[sel], a[sel], **style)
        if sel.any():
            top = max(top, float(a[sel].max()))
    plotting.log_axis(ax, "y", label="wear depth amplitude [nm]")
    if top > 0.0:
        lo = ax.get_ylim()[0]
        ax.set_ylim(max(lo, top * 1e-5), top * 2.0)
    ax.set_xlim(0.0, f_max)
    plotting.frequency_axis(ax, log=False, label="frequency f = V/λ")
    groups = plotting.mark_references(ax, _spectrum_references(d, f_max))
    ax.set_title(f"Fourier transform of the wear depth (Hann window, {record:g} m)", loc="left")
    ax.grid(True, which="major", alpha=0.25)
    plotting.add_key(ax, series_from=ax, groups=groups, title=_run_note(d))
    return fig


def _run_note(d: RunData) -> str:
    return (
        f"V = {d.case.vehicle.speed_kmh:g} km/h, {d.passages} × {d.passages_per_update:g} passages"
    )


def _band_axes(d: RunData, values: np.ndarray) -> tuple[Any, Any]:
    fig, axs = plotting.figure(figsize=(9.0, 4.8))
    ax = axs[0, 0]
    lam = d.band_centre_m
    for r in (0, 1):
        # bands without a spectral line (long wavelengths on a short lap) have no value: the
        # line joins the bands that have one (markers show them where they are few)
        ok = np.isfinite(values[r])
        ax.plot(lam[ok], values[r, ok], **plotting.rail_style(r, int(ok.sum())))
    ok = np.isfinite(values).any(axis=0)
    span = lam[ok] if ok.any() else lam
    ax.set_xlim(float(span.max()) * 1.04, float(span.min()) / 1.04)
    plotting.wavelength_axis(ax)
    return fig, ax


def figure_growth_rate(d: RunData) -> Any:
    """Figure 11: the global corrugation growth rate γ per 1/24-octave band (eq 21), both
    rails, reversed wavelength axis in mm, growing bands shaded, the wavelength-fixing
    frequencies marked; bars for a single-band run."""
    if d.band_count == 0:
        return _no_bands(d, "Global corrugation growth rate (eq 21)")
    if d.single_band:
        return _bars_growth_rate(d)
    fig, ax = _band_axes(d, d.growth_rate)
    lam, gr = d.band_centre_m, d.growth_rate
    for r in (0, 1):
        c = plotting.rail_style(r)["color"]
        ok = np.isfinite(gr[r])
        g = gr[r, ok]
        ax.fill_between(lam[ok], 0.0, g, where=g > 0, color=c, alpha=0.15, lw=0, interpolate=True)
    ax.axhline(0.0, color="k", lw=0.6)
    plotting.scaled_axis(
        ax, "y", quantity="growth rate γ", unit="per passage", values=gr[np.isfinite(gr)]
    )
    groups = plotting.mark_references(ax, references(d), speed_m_s=d.speed_m_s)
    ax.set_title("Global corrugation growth rate (eq 21)", loc="left")
    ax.grid(True, which="major", alpha=0.25)
    plotting.add_key(ax, series_from=ax, groups=groups, speed_m_s=d.speed_m_s, title=_run_note(d))
    return fig


def figure_wear_ratio(d: RunData) -> Any:
    """Figure 12: wear depth amplitude over initial roughness amplitude per band, both rails;
    bars for a single-band run."""
    if d.band_count == 0:
        return _no_bands(d, "Wear depth amplitude / initial roughness amplitude")
    if d.single_band:
        return _bars(
            d,
            [d.wear_ratio],
            ["wear depth / corrugation amplitude (per passage)"],
            [""],
            "",
            "Wear depth amplitude with respect to the corrugation amplitude",
        )
    fig, ax = _band_axes(d, d.wear_ratio)
    plotting.log_axis(ax, "y", label="wear depth / initial roughness (amplitudes)")
    groups = plotting.mark_references(ax, references(d), speed_m_s=d.speed_m_s)
    ax.set_title("Wear depth amplitude / initial roughness amplitude", loc="left")
    ax.grid(True, which="major", alpha=0.25)
    plotting.add_key(ax, series_from=ax, groups=groups, speed_m_s=d.speed_m_s, title=_run_note(d))
    return fig


def figure_force_ratio(d: RunData) -> Any:
    """Figure 13: (a) longitudinal and (b) normal contact force amplitude over roughness
    amplitude against the excitation frequency V/λ, both rails; bars for a single-band run."""
    names = ("longitudinal", "normal")
    data = [d.longitudinal_force_ratio_N_m, d.normal_force_ratio_N_m]
    if d.band_count == 0:
        return _no_bands(d, "Contact force amplitudes / initial roughness amplitude")
    if d.single_band:
        return _bars(
            d,
            data,
            ["force / corrugation amplitude"] * 2,
            [f"({'ab'[i]}) {n} force" for i, n in enumerate(names)],
            "N/m",
            "Contact force amplitudes with respect to the corrugation amplitude",
        )
    fig, axs = plotting.figure(2, 1, figsize=(9.0, 6.4), sharex=True)
    freq = d.speed_m_s / d.band_centre_m
    ok = np.isfinite(np.concatenate(data)).any(axis=0)
    span = freq[ok] if ok.any() else freq
    groups: list[plotting.ReferenceGroup] = []
    for i, (name, vals) in enumerate(zip(names, data, strict=True)):
        ax = axs[i, 0]
        for r in (0, 1):
            ok = np.isfinite(vals[r])
            ax.plot(freq[ok], vals[r, ok], **plotting.rail_style(r, int(ok.sum())))
        ax.set_xlim(float(span.min()) / 1.04, float(span.max()) * 1.04)
        plotting.frequency_axis(ax, label="excitation frequency V/λ" if i == 1 else None)
        plotting.log_axis(ax, "y", label=f"{name} force / roughness [N/m]")
        g = plotting.mark_references(ax, references(d), tags=i == 0)
        groups = groups or g
        ax.set_title(f"({'ab'[i]}) {name} force", loc="left")
        ax.grid(True, which="major", alpha=0.25)
    plotting.add_key(
        fig, series_from=axs[0, 0], groups=groups, speed_m_s=d.speed_m_s, title=_run_note(d)
    )
    return fig


def _no_bands(d: RunData, title: str) -> Any:
    """The figure of a band quantity for a run without initial roughness: it says so."""
    fig, axs = plotting.figure(figsize=(7.0, 3.0))
    ax = axs[0, 0]
    ax.set_axis_off()
    ax.text(
        0.5,
        0.5,
        f"{title}:\nno band holds initial roughness on either rail "
        f"(irregularity kind '{d.case.irregularity.kind}'),\nso there is no ratio to draw.",
        ha="center",
        va="center",
        fontsize=plotting.FONT["label"],
        transform=ax.transAxes,
    )
    return fig


def _band_value(d: RunData, values: np.ndarray, r: int) -> float:
    """A rail's value at its corrugation band (the finite band nearest λ_c), NaN if none."""
    ok = np.flatnonzero(np.isfinite(values[r]))
    if not ok.size:
        return math.nan
    if d.f_c_Hz is not None:
        lam_c = d.speed_m_s / d.f_c_Hz
        return float(values[r, ok[np.argmin(np.abs(np.log(d.band_centre_m[ok] / lam_c)))]])
    return float(values[r, ok[np.argmax(np.abs(values[r, ok]))]])


def _corrugation_note(d: RunData) -> str:
    if d.f_c_Hz is not None:
        lam = d.speed_m_s / d.f_c_Hz
        return f"λ = {lam * 1e3:.1f} mm, f_c = {d.f_c_Hz:.1f} Hz"
    ok = np.isfinite(d.growth_rate).any(axis=0)
    lam = d.band_centre_m[ok]
    return f"bands at {', '.join(f'{v * 1e3:.3g}' for v in lam)} mm"


def _bars_growth_rate(d: RunData) -> Any:
    if d.corrugation:  # the exact line of the corrugation, as the summary gives it
        gr = np.array(
            [[math.nan if c["growth_rate"] is None else c["growth_rate"]] for c in d.corrugation]
        )
    else:
        gr = np.array([[_band_value(d, d.growth_rate, r)] for r in (0, 1)])
    return _bars(
        d,
        [gr],
        ["growth rate γ"],
        [""],
        "per passage",
        "Corrugation growth rate (eq 21)",
        signed=True,
        phase=True,
    )


def _bars(
    d: RunData,
    data: Sequence[np.ndarray],
    quantities: Sequence[str],
    titles: Sequence[str],
    unit: str,
    title: str,
    *,
    signed: bool = False,
    phase: bool = False,
) -> Any:
    """One panel per quantity: a labelled bar per rail of its value at the corrugation band
    (``data`` arrays (2, bands), or (2, 1) values); with ``phase`` the wear phase under each
    rail's name."""
    n = len(data)
    fig, axs = plotting.figure(1, n, figsize=(4.4 * n + 1.4, 4.4))
    for i, (vals, q) in enumerate(zip(data, quantities, strict=True)):
        ax = axs[0, i]
        v = np.array(
            [vals[r, 0] if vals.shape[1] == 1 else _band_value(d, vals, r) for r in (0, 1)]
        )
        ok = np.isfinite(v)
        top = float(np.max(np.abs(v[ok]))) if ok.any() else 1.0
        top = top if top > 0.0 else 1.0
        e = plotting.scaled_axis(ax, "y", quantity=q, unit=unit, values=[top])
        for r in (0, 1):
            st = plotting.rail_style(r)
            if not ok[r]:
                ax.text(
                    r,
                    0.0,
                    "no corrugation\non this rail",
                    ha="center",
                    va="bottom",
                    fontsize=plotting.FONT["key"],
                    color="0.35",
                )
                continue
            ax.bar(r, v[r], width=0.55, color=st["color"], alpha=0.85, edgecolor="k", lw=0.6)
            value = v[r] / 10.0**e
            ax.annotate(
                (f"{value:+.3g}" if signed else f"{value:.3g}").replace("-", "−"),
                (r, v[r]),
                xytext=(0, 3 if v[r] >= 0 else -3),
                textcoords="offset points",
                ha="center",
                va="bottom" if v[r] >= 0 else "top",
                fontsize=plotting.FONT["label"],
            )
        ax.axhline(0.0, color="k", lw=0.6)
        ax.set_xlim(-0.6, 1.6)
        negative = ok.any() and float(np.nanmin(v)) < 0.0
        ax.set_ylim(-1.3 * top if negative else (-0.08 * top if signed else 0.0), 1.3 * top)
        ax.set_xticks([0, 1], [_bar_label(d, r, phase) for r in (0, 1)])
        ax.grid(True, axis="y", alpha=0.25)
        if titles[i]:
            ax.set_title(titles[i], loc="left")
    fig.suptitle(
        f"{title}\n{_corrugation_note(d)}; {_run_note(d)}", fontsize=plotting.FONT["title"]
    )
    return fig


def _bar_label(d: RunData, r: int, phase: bool) -> str:
    c = d.corrugation[r] if d.corrugation else None
    if phase and c is not None and c["wear_phase_deg"] is not None:
        if np.isfinite(c["wear_phase_deg"]):
            return f"{RAIL_NAMES[r]}\nwear phase {_deg(c['wear_phase_deg'])}"
    return RAIL_NAMES[r]


#: The report's figures: file stem → the function drawing it (paper figure in the docstring).
FIGURES: dict[str, Callable[[RunData], Any]] = {
    "wear_vs_irregularity": figure_wear_vs_irregularity,
    "wear_spectrum": figure_wear_spectrum,
    "growth_rate": figure_growth_rate,
    "wear_ratio": figure_wear_ratio,
    "force_ratio": figure_force_ratio,
}


def report_figures(run: str | Path | RunData) -> dict[str, Any]:
    """Every figure of the report of ``run`` (a run file or its :class:`RunData`), by file
    stem, as matplotlib figures (nothing written)."""
    d = run if isinstance(run, RunData) else read_run(run)
    return {name: draw(d) for name, draw in FIGURES.items()}


def write_report(
    run_path: str | Path, out_dir: str | Path, *, vector: str = "svg", dpi: int = 150
) -> dict[str, Any]:
    """Write the figures (PNG, and ``vector`` — "svg" or "pdf" — beside each) and
    ``summary.md`` of a run into ``out_dir``; returns the summary."""
    ds = _open(run_path)
    d = read_run(run_path)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files: list[Path] = []
    for name, fig in report_figures(d).items():
        files += plotting.save_figure(fig, out / f"{name}.png", dpi=dpi, vector=vector)
    summary = _summary(
        ds, d.case, d.band_centre_m, d.growth_rate, d.lines_Hz, d.wheelset_lines_Hz, d.f_c_Hz
    )
    (out / "summary.md").write_text(_markdown(summary, files), encoding="utf-8")
    summary["files"] = [str(f) for f in files] + [str(out / "summary.md")]
    return summary


def _summary(
    ds: Any,
    case: Case,
    lam: np.ndarray,
    gr: np.ndarray,
    lines: dict[str, float],
    ws_lines: dict[str, float],
    f_c: float | None,
) -> dict[str, Any]:
    V = case.vehicle.speed_m_s
    rails = []
    for r in (0, 1):
        ok = np.isfinite(gr[r]) & (gr[r] > 0)
        idx = np.flatnonzero(ok)
        top = idx[np.argsort(gr[r, idx])[::-1][:5]] if idx.size else idx
        rails.append(
            {
                "rail": r,
                "name": RAIL_NAMES[r],
                "growing_bands": int(ok.sum()),
                "bands": int(np.isfinite(gr[r]).sum()),
                "fastest_wavelengths_m": [float(lam[i]) for i in top],
                "fastest_growth_rates": [float(gr[r, i]) for i in top],
            }
        )
    out: dict[str, Any] = {
        "speed_kmh": case.vehicle.speed_kmh,
        "passages": int(ds.attrs["passages"]),
        "passages_per_update": float(ds.attrs["passages_per_update"]),
        "contact_model": case.contact.model,
        "wheelset": case.vehicle.wheelset,
        "rails": rails,
        "characteristic_frequencies_Hz": lines,
        "characteristic_wavelengths_m": {k: V / f for k, f in lines.items()},
    }
    if ws_lines:
        out["wheelset_lines_Hz"] = ws_lines
    if f_c is not None:
        from railcorr.growth import corrugation_growth

        x = ds["x_m"].values
        corr = corrugation_growth(
            ds["profile_m"].values[0],
            ds["profile_m"].values[-1],
            ds["wear_depth_m"].values.mean(axis=0),
            float(x[1] - x[0]),
            case.track.length_m,
            case.irregularity.wavelength_m,
            int(ds.attrs["passages"]) * float(ds.attrs["passages_per_update"]),
        )
        # as `railcorr run --json` gives it: the entry of a rail without the corrugation
        # holds nulls
        out["corrugation"] = jsonable(corr)
    return out


def _markdown(s: dict[str, Any], files: list[Path]) -> str:
    lines = [
        "# railcorr growth report",
        "",
        f"{s['passages']} simulated passages × {s['passages_per_update']:g} real passages each, "
        f"{s['speed_kmh']:g} km/h, contact model `{s['contact_model']}`, "
        f"{s['wheelset']} wheelset.",
        "",
    ]
    if s.get("corrugation"):
        lines += [
            "## The initial corrugation",
            "",
            "| rail | λ [mm] | γ per passage | wear phase | verdict |",
            "|---|---|---|---|---|",
        ]
        for r, c in enumerate(s["corrugation"]):
            if c["growth_rate"] is None:
                lines.append(f"| {RAIL_NAMES[r]} | — | — | — | no corrugation on this rail |")
                continue
            verdict = "**grows**" if c["growth_rate"] > 0 else "decays"
            lines.append(
                f"| {RAIL_NAMES[r]} | {c['wavelength_m'] * 1e3:.1f} | {c['growth_rate']:.3g} | "
                f"{c['wear_phase_deg']:.0f}° | {verdict} |"
            )
        lines += [
            "",
            "A wear phase near ±180° (wear in the troughs) makes the corrugation grow.",
            "",
        ]
    lines += ["## Which wavelengths grow (1/24-octave bands, eq 21)", ""]
    for rs in s["rails"]:
        if rs["bands"] == 0:
            lines.append(f"* {rs['name']}: no band with initial roughness.")
            continue
        tops = ", ".join(
            f"{w * 1e3:.0f} mm ({g:.2g})"
            for w, g in zip(rs["fastest_wavelengths_m"], rs["fastest_growth_rates"], strict=True)
        )
        lines.append(
            f"* {rs['name']}: {rs['growing_bands']} of {rs['bands']} bands grow"
            + (f"; fastest: {tops}" if tops else "")
        )
    lines += [
        "",
        "## Frequencies that fix wavelengths",
        "",
        "| | f [Hz] | λ = V/f [mm] |",
        "|---|---|---|",
    ]
    for k, f in s["characteristic_frequencies_Hz"].items():
        lines.append(f"| {k} | {f:.1f} | {s['characteristic_wavelengths_m'][k] * 1e3:.1f} |")
    if s.get("wheelset_lines_Hz"):
        V = s["speed_kmh"] / 3.6
        for k, f in s["wheelset_lines_Hz"].items():
            if "bending 3" in k or "(0,2)" in k:
                lines.append(f"| wheelset {k} | {f:.1f} | {V / f * 1e3:.1f} |")
    lines += ["", "## Figures", ""] + [f"* `{Path(f).name}`" for f in files]
    return "\n".join(lines) + "\n"
