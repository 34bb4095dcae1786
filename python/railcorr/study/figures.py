"""The study's own figures: the wear mechanism's phasors, speed scans, contrasts, sensitivities."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from railcorr.plotting import figure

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
        span = max(max(xs) - min(xs), max(ys) - min(ys), 1e-3) * 0.15
        a.set_xlim(min(xs) - span, max(xs) + span)
        a.set_ylim(min(ys) - span, max(ys) + span)
        lo = a.get_xlim()[0]
        if lo < 0:
            a.axvspan(lo, 0.0, color="#009E73", alpha=0.08, lw=0)
        a.axhline(0.0, color="0.6", lw=0.6)
        a.axvline(0.0, color="0.6", lw=0.6)
        a.set_aspect("equal", adjustable="datalim")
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
    title: str = "",
    ax: Any = None,
) -> Any:
    """γ and wear phase against speed, both rails (arrays (rail, speed))."""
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
        axs[0].plot(v, growth[r] * 1e6, color=c, ls=ls, marker=mk, ms=3, label=RAIL_NAMES[r])
        axs[1].plot(v, phase_deg[r], color=c, ls=ls, marker=mk, ms=3, label=RAIL_NAMES[r])
    axs[0].axhline(0.0, color="0.5", lw=0.8)
    axs[0].set_ylabel("γ [10⁻⁶ per passage]")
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
    ylabel: str,
    title: str = "",
    ax: Any = None,
) -> Any:
    """Grouped bars per named variant, one bar per rail (e.g. γ at the corrugation)."""
    if ax is None:
        fig, grid = figure(1, 1, figsize=(max(6.0, 0.9 * len(values) + 2.0), 4.5))
        ax = grid[0, 0]
    else:
        fig = ax.figure
    names = list(values)
    x = np.arange(len(names))
    for r, colour in ((0, "#0072B2"), (1, "#D55E00")):
        ax.bar(
            x + (r - 0.5) * 0.38,
            [values[n][r] for n in names],
            width=0.38,
            color=colour,
            label=RAIL_NAMES[r],
        )
    ax.axhline(0.0, color="0.4", lw=0.8)
    ax.set_xticks(x)
    ax.set_xticklabels(names, rotation=30, ha="right", fontsize=8)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.legend(fontsize=8)
    return fig
