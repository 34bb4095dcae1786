"""The study's own figures: the wear mechanism's phasors, speed scans, contrasts, sensitivities."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from railcorr.plotting import figure, save_figure, scaled_axis, wavelength_axis

if TYPE_CHECKING:
    from railcorr.study.mechanism import MechanismResult

RAIL_NAMES = ("rail 0 (low)", "rail 1 (high)")
#: Okabe–Ito colours (safe for colour-blind readers), one per part of the wear.
PART_COLOURS = {
    "normal": "#0072B2",
    "creepage": "#E69F00",
    "nonsteady": "#009E73",
    "patch_shift": "#D55E00",
    "shape": "#999999",
}
PART_LABELS = {
    "normal": "normal force (quasi-steady)",
    "creepage": "creepage (quasi-steady)",
    "nonsteady": "non-steady rest",
    "patch_shift": "patch shift over the surface",
    "shape": "shape (rest)",
}


def _axes_pair(ax: Any, title: str) -> tuple[Any, Sequence[Any]]:
    if ax is None:
        fig, axs = figure(1, 2, figsize=(10.0, 4.8))
        fig.suptitle(title)
        return fig, list(axs.ravel())
    axs = list(ax) if isinstance(ax, Sequence | np.ndarray) else [ax]
    return axs[0].figure, axs


def plot_mechanism(m: MechanismResult, ax: Any = None) -> Any:
    """Per rail, W = Ŵ/Ẑ as the head-to-tail sum of its parts (10⁻⁶ per simulated passage);
    the half-plane Re W < 0 (wear in the troughs: growth) shaded."""
    from railcorr.study.mechanism import PARTS

    title = (
        f"Wear at the corrugation, {m.case.contact.model}, {m.case.vehicle.speed_kmh:g} km/h, "
        f"λ = {m.rails[0].wavelength_m * 1e3:.1f} mm"
    )
    fig, axs = _axes_pair(ax, title)
    scale = 1e6
    for a, rm in zip(axs, m.rails, strict=False):
        tip = 0j
        pts = [0j]
        for part in PARTS:
            c = getattr(rm, part) * scale
            a.annotate(
                "",
                xy=(tip.real + c.real, tip.imag + c.imag),
                xytext=(tip.real, tip.imag),
                arrowprops={"arrowstyle": "->", "color": PART_COLOURS[part], "lw": 1.8},
            )
            a.plot([], [], color=PART_COLOURS[part], lw=1.8, label=PART_LABELS[part])
            tip += c
            pts.append(tip)
        W = rm.total * scale
        a.annotate(
            "",
            xy=(W.real, W.imag),
            xytext=(0, 0),
            arrowprops={"arrowstyle": "->", "color": "black", "lw": 2.2},
        )
        a.plot([], [], color="black", lw=2.2, label=f"W (γ = {-rm.total.real * scale:+.2f})")
        xs = [p.real for p in pts] + [W.real, 0.0]
        ys = [p.imag for p in pts] + [W.imag, 0.0]
        # one span on both axes, so that the equal aspect keeps every arrow in view
        half = 0.6 * max(max(xs) - min(xs), max(ys) - min(ys), 1e-3)
        cx, cy = 0.5 * (max(xs) + min(xs)), 0.5 * (max(ys) + min(ys))
        a.set_xlim(cx - half, cx + half)
        a.set_ylim(cy - half, cy + half)
        lo = a.get_xlim()[0]
        if lo < 0:
            a.axvspan(lo, 0.0, color="#009E73", alpha=0.08, lw=0)
        a.axhline(0.0, color="0.6", lw=0.6)
        a.axvline(0.0, color="0.6", lw=0.6)
        a.set_aspect("equal", adjustable="box")
        a.set_xlabel("Re W [10⁻⁶ per passage] (< 0: growth)")
        a.set_ylabel("Im W [10⁻⁶ per passage]")
        a.set_title(f"{RAIL_NAMES[rm.rail]}: W ∠{rm.phase_deg():+.0f}°")
        a.legend(fontsize=7, loc="best")
    return fig


def plot_scan(
    speeds_kmh: Sequence[float],
    growth: np.ndarray,
    phase_deg: np.ndarray,
    *,
    crossing_kmh: float | None = None,
    witness: tuple[Sequence[float], np.ndarray, np.ndarray] | None = None,
    title: str = "",
    ax: Any = None,
) -> Any:
    """γ and wear phase against speed, both rails (arrays (rail, speed)); ``witness``:
    (speeds, γ, phase) of the linear screen, drawn as thin lines beside the points."""
    if ax is None:
        fig, grid = figure(2, 1, figsize=(7.0, 6.0), sharex=True)
        axs = list(grid.ravel())
        fig.suptitle(title)
    else:
        axs = list(ax)
        fig = axs[0].figure
    styles = (("#0072B2", "-", "o"), ("#D55E00", "--", "s"))
    v = np.asarray(speeds_kmh, dtype=float)
    for r in (0, 1):
        c, ls, mk = styles[r]
        axs[0].plot(v, growth[r], color=c, ls=ls, marker=mk, ms=3, label=RAIL_NAMES[r])
        axs[1].plot(v, phase_deg[r], color=c, ls=ls, marker=mk, ms=3, label=RAIL_NAMES[r])
    if witness is not None:
        wv, wg, wp = witness
        for r in (0, 1):
            c = styles[r][0]
            axs[0].plot(wv, wg[r], color=c, lw=0.9, alpha=0.6, label=f"{RAIL_NAMES[r]}, screen")
            axs[1].plot(wv, wp[r], color=c, lw=0.9, alpha=0.6)
    axs[0].axhline(0.0, color="0.5", lw=0.8)
    values = np.ravel(growth) if witness is None else np.r_[np.ravel(growth), np.ravel(witness[1])]
    scaled_axis(axs[0], "y", quantity="γ", unit="per passage", values=values)
    axs[1].set_ylabel("wear phase [°]")
    axs[1].set_yticks([-180, -90, 0, 90, 180])
    for y in (-90, 90):
        axs[1].axhline(y, color="0.7", lw=0.6, ls=":")
    axs[1].set_xlabel("speed [km/h]")
    if crossing_kmh is not None and math.isfinite(crossing_kmh):
        for a in axs:
            a.axvline(crossing_kmh, color="0.4", lw=0.8, ls=(0, (2, 2)))
        axs[0].annotate(
            "crossing",
            (crossing_kmh, 1.0),
            xycoords=("data", "axes fraction"),
            xytext=(3, -3),
            textcoords="offset points",
            va="top",
            fontsize=7,
            color="0.3",
        )
    axs[0].legend(fontsize=8)
    return fig


def plot_bars(
    values: Mapping[str, tuple[float, float]],
    *,
    quantity: str,
    unit: str = "",
    scaled: bool = True,
    title: str = "",
    ax: Any = None,
) -> Any:
    """Grouped bars per named variant, one bar per rail (e.g. γ at the corrugation, SI values);
    ``scaled``: the axis labelled "quantity [10⁻⁶ unit]" rather than an offset."""
    names = list(values)
    if ax is None:
        fig, grid = figure(1, 1, figsize=(7.5, max(3.0, 0.42 * len(names) + 1.6)))
        ax = grid[0, 0]
    else:
        fig = ax.figure
    # horizontal bars: the variants' names read along their own lines, never over each other
    y = np.arange(len(names))[::-1]
    for r, colour in ((0, "#0072B2"), (1, "#D55E00")):
        ax.barh(
            y + (0.5 - r) * 0.38,
            [values[n][r] for n in names],
            height=0.38,
            color=colour,
            label=RAIL_NAMES[r],
        )
    ax.axvline(0.0, color="0.4", lw=0.8)
    ax.set_yticks(y)
    ax.set_yticklabels(names, fontsize=7)
    if scaled:
        scaled_axis(ax, "x", quantity=quantity, unit=unit, values=list(values.values()))
    else:
        ax.set_xlabel(f"{quantity} [{unit}]" if unit else quantity)
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7, loc="best")
    return fig


def plot_ensemble(
    band_centre_m: np.ndarray,
    mean: np.ndarray,
    p05: np.ndarray,
    p95: np.ndarray,
    *,
    title: str = "",
    ax: Any = None,
) -> Any:
    """An ensemble's band growth rates against wavelength, both rails (arrays (rail, band)):
    the mean as a line, p05..p95 as a band; bands whose spread straddles zero are not
    significant."""
    if ax is None:
        fig, grid = figure(2, 1, figsize=(7.0, 6.0), sharex=True)
        axs = list(grid.ravel())
        fig.suptitle(title)
    else:
        axs = list(ax)
        fig = axs[0].figure
    lam = np.asarray(band_centre_m)
    for r, colour in ((0, "#0072B2"), (1, "#D55E00")):
        a = axs[r]
        ok = np.isfinite(mean[r])
        a.fill_between(
            lam[ok],
            p05[r, ok],
            p95[r, ok],
            color=colour,
            alpha=0.25,
            lw=0,
            label="p05..p95 over the seeds",
        )
        a.plot(lam[ok], mean[r, ok], color=colour, lw=1.2, marker=".", ms=3, label="mean")
        a.axhline(0.0, color="0.4", lw=0.8)
        scaled_axis(a, "y", quantity="γ", unit="per passage", values=[p05[r, ok], p95[r, ok]])
        a.set_title(RAIL_NAMES[r], fontsize=9)
        a.legend(fontsize=7, loc="best")
        wavelength_axis(a, label="wavelength λ" if r == 1 else None)
    return fig


def _at_corrugation(rows: Sequence[Mapping[str, Any]], what: str) -> dict[str, Any]:
    return {
        r["variant"]: (r["corrugation"][0][what], r["corrugation"][1][what])
        for r in rows
        if r.get("corrugation") is not None
    }


def write_study_figures(result: Any, out_dir: Any) -> list[Any]:
    """Every figure of a :class:`~railcorr.study.paper.StudyResult` in ``out_dir``: per crossing
    the contrasts and sensitivities (γ and wear phase at the corrugation) and the speed scan;
    per broadband simulation the ensemble; and the report of each simulation (Figures 8–13)."""
    from pathlib import Path

    import matplotlib.pyplot as plt

    from railcorr.report import write_report
    from railcorr.study.paper import CROSSINGS, SIMULATIONS

    d = Path(out_dir)
    d.mkdir(parents=True, exist_ok=True)
    files: list[Any] = []

    def save(fig: Any, name: str) -> None:
        files.extend(save_figure(fig, d / name))
        plt.close(fig)

    tags = {"B-F": "bf", "B-B": "bb", "ISO-142": "iso142", "ISO-198": "iso198"}
    for sim in CROSSINGS:
        base = [r for r in result.rows_of("simulations", sim)]
        for group in ("contrasts", "sensitivities"):
            rows = base + result.rows_of(group, sim)
            if len(rows) < 2:
                continue
            for what, quantity, unit, scaled in (
                ("growth_rate", "γ", "per passage", True),
                ("wear_phase_deg", "wear phase", "°", False),
            ):
                vals = _at_corrugation(rows, what)
                if vals:
                    fig = plot_bars(
                        vals, quantity=quantity, unit=unit, scaled=scaled, title=f"{sim}: {group}"
                    )
                    save(fig, f"{tags[sim]}_{group}_{what}.png")
        scan = sorted(
            (r for r in result.rows_of("scans", sim) if r.get("corrugation") is not None),
            key=lambda r: r["speed_kmh"],
        )
        if len(scan) >= 2:
            v = [r["speed_kmh"] for r in scan]
            g = np.array([[r["corrugation"][k]["growth_rate"] for r in scan] for k in (0, 1)])
            p = np.array([[r["corrugation"][k]["wear_phase_deg"] for r in scan] for k in (0, 1)])
            crossing = float(base[0]["speed_kmh"]) if base else None
            w = result.screen.get(sim)
            witness = (
                None
                if w is None
                else (
                    w["speed_kmh"],
                    np.array([rr["growth_rate"] for rr in w["rails"]]),
                    np.array([rr["wear_phase_deg"] for rr in w["rails"]]),
                )
            )
            fig = plot_scan(
                v, g, p, crossing_kmh=crossing, witness=witness, title=f"{sim}: speed scan"
            )
            save(fig, f"{tags[sim]}_scan.png")
    for sim in ("ISO-142", "ISO-198"):
        from railcorr.growth import GrowthResult

        members = sorted(
            {
                r["run_file"]
                for r in result.rows
                if r["simulation"] == sim
                and r["status"] == "ok"
                and r["group"] in ("simulations", "ensembles")
                and not set(r["values"]) - {"irregularity.seed"}
            }
        )
        if len(members) >= 2:
            runs = [GrowthResult.load(m) for m in members]
            gr = np.stack([g.growth_rate for g in runs])
            with np.errstate(all="ignore"):
                mean = np.nanmean(gr, axis=0)
                p05, p95 = np.nanpercentile(gr, [5, 95], axis=0)
            fig = plot_ensemble(
                runs[0].band_centre_m,
                mean,
                p05,
                p95,
                title=f"{sim}: growth rate over {len(runs)} seeds",
            )
            save(fig, f"{tags[sim]}_ensemble.png")
    for sim in SIMULATIONS:
        for r in result.rows_of("simulations", sim):
            if r["status"] == "ok":
                write_report(r["run_file"], d / f"report-{tags[sim]}")
                files.append(d / f"report-{tags[sim]}")
    return files
