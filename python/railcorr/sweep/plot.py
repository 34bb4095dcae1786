"""The growth map of a sweep: growth rate over speed and wavelength, one rail, one panel.

All of the drawing is :func:`draw_growth_map` (one function, so that it can take up the
project's figure style in one place).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from railcorr.sweep.lines import CharacteristicLine
    from railcorr.sweep.result import SweepResult

RAIL_NAMES = ("rail 0 (low)", "rail 1 (high)")
#: Line styles by kind of characteristic line.
_STYLE = {
    "crossing": {"color": "k", "ls": "-", "lw": 1.0},
    "track": {"color": "0.25", "ls": (0, (5, 2)), "lw": 0.9},
    "sleeper passing": {"color": "0.25", "ls": (0, (1, 1.5)), "lw": 1.0},
}
LABEL_FONTSIZE = 6.5
#: The colour range's end, as a percentile of |growth rate| over the map.
CLIP_PERCENTILE = 98.0


def _edges(centres: np.ndarray, *, log: bool) -> np.ndarray:
    """Cell edges around ``centres``: midpoints (geometric on a log axis), the ends mirrored."""
    c = np.log(centres) if log else np.asarray(centres, dtype=float)
    if c.size == 1:
        half = 0.5 * (abs(c[0]) * 0.05 or 1.0) if not log else np.log(2.0) / 48.0
        e = np.array([c[0] - half, c[0] + half])
    else:
        mid = 0.5 * (c[1:] + c[:-1])
        e = np.concatenate([[2 * c[0] - mid[0]], mid, [2 * c[-1] - mid[-1]]])
    return np.exp(e) if log else e


def _spread(pos: list[float], gap: float, lo: float, hi: float) -> list[float]:
    """Positions moved apart to at least ``gap`` (in order), kept inside [lo, hi]."""
    if not pos:
        return []
    order = np.argsort(pos)
    p = np.asarray(pos, dtype=float)[order]
    for i in range(1, p.size):
        p[i] = max(p[i], p[i - 1] + gap)
    if p[-1] > hi:
        p[-1] = hi
        for i in range(p.size - 2, -1, -1):
            p[i] = min(p[i], p[i + 1] - gap)
    p = np.maximum(p, lo)  # too many labels for the room: the lowest ones touch
    out = np.empty_like(p)
    out[order] = p
    return out.tolist()


def _merged(result: SweepResult, panel: int) -> list[tuple[CharacteristicLine, str]]:
    """The panel's lines, those of one kind within 1 % of each other (the two sleeper modes)
    drawn once with their labels joined; crossings stay apart (each has its own speed)."""
    out: list[tuple[CharacteristicLine, list[str]]] = []
    for pnl, line in result.lines:
        if pnl != panel:
            continue
        for first, labels in out:
            same = (
                first.kind == line.kind != "crossing"
                and np.isclose(first.f_Hz, line.f_Hz, rtol=0.01, equal_nan=True)
                and np.isclose(first.wavelength_m, line.wavelength_m, rtol=0.01, equal_nan=True)
            )
            if same:
                labels.append(line.label)
                break
        else:
            out.append((line, [line.label]))
    return [(line, _join(labels)) for line, labels in out]


def _join(labels: list[str]) -> str:
    """Labels joined: ``["sleeper (in phase)", "sleeper (anti-phase)"]`` -> ``"sleeper (in
    phase / anti-phase)"``."""
    if len(labels) == 1:
        return labels[0]
    stem = labels[0].split("(", 1)[0]
    if "(" in labels[0] and all(lab.startswith(stem + "(") for lab in labels):
        inner = [lab[len(stem) + 1 :].rstrip(")") for lab in labels]
        return f"{stem}({' / '.join(inner)})"
    return " / ".join(labels)


def draw_growth_map(ax: Any, result: SweepResult, rail: int, panel: int = 0) -> Any:
    """Draw the growth map of ``rail`` for the panel ``panel`` (a combination of the ``--set``
    values, :meth:`SweepResult.panels`) on ``ax``.

    Colours: the growth rate per passage (the seed mean with seeds) on a diverging map centred on
    zero (white; red grows, blue decays), each side to the 98th percentile of its own values
    (beyond: the end colours); grey where there is no value (a failed point, a band
    without initial content). Hatched: bands whose seed percentiles p05..p95 straddle zero (the
    sign is not settled by the ensemble). Lines: λ = V/f for the characteristic frequencies
    (Campbell crossings solid, with their crossing speed marked; the track's pinned–pinned and
    sleeper resonances dashed) and the sleeper spacing (f_sp, dotted), labelled at the edge
    where they leave the map. Returns ``ax``.
    """
    from matplotlib.collections import PatchCollection
    from matplotlib.colors import TwoSlopeNorm
    from matplotlib.patches import Rectangle
    from matplotlib.ticker import FuncFormatter, LogLocator

    g, p05, p95 = result.map_of(panel, rail)
    speeds = np.asarray(result.grid.speed_kmh, dtype=float)
    lam_mm = np.asarray(result.band_centre_m) * 1e3
    xe = _edges(speeds, log=False)
    xe[0] = max(xe[0], 0.0)  # a sparse grid's first cell stops at standstill
    ye = _edges(lam_mm, log=True)
    # zero white, each side of it at the 98th percentile of its own values: the strong decay of
    # the shortest wavelengths (the contact filter) would otherwise wash out the growing bands;
    # values beyond take the end colours (the colour bar's arrows)
    finite = g[np.isfinite(g)]
    neg, pos = -finite[finite < 0.0], finite[finite > 0.0]
    lo = float(np.percentile(neg, CLIP_PERCENTILE)) if neg.size else 0.0
    hi = float(np.percentile(pos, CLIP_PERCENTILE)) if pos.size else 0.0
    scale = max(lo, hi) if max(lo, hi) > 0.0 else 1e-9
    lo, hi = max(lo, 1e-3 * scale), max(hi, 1e-3 * scale)  # a side with no values stays a side
    norm = TwoSlopeNorm(vmin=-lo, vcenter=0.0, vmax=hi)
    clipped = bool(finite.size) and bool(finite.max() > hi or finite.min() < -lo)
    ax.set_facecolor("0.82")
    mesh = ax.pcolormesh(
        xe, ye, np.ma.masked_invalid(g.T), cmap="RdBu_r", norm=norm, shading="flat"
    )
    cb = ax.get_figure().colorbar(
        mesh,
        ax=ax,
        location="bottom",
        pad=0.02,
        fraction=0.05,
        aspect=40,
        extend="both" if clipped else "neither",
    )
    cb.set_ticks([-lo, -0.5 * lo, 0.0, 0.5 * hi, hi])  # each side's own scale, read off
    cb.ax.xaxis.set_major_formatter(FuncFormatter(lambda x, _: f"{x:.2g}"))
    cb.set_label("growth rate γ per passage (eq 21); each side of 0 to its own scale", fontsize=8)
    cb.ax.tick_params(labelsize=7)
    if p05 is not None and p95 is not None:
        straddle = (p05 < 0.0) & (p95 > 0.0)
        rects = [
            Rectangle((xe[i], ye[j]), xe[i + 1] - xe[i], ye[j + 1] - ye[j])
            for i, j in zip(*np.nonzero(straddle), strict=True)
        ]
        if rects:
            ax.add_collection(
                PatchCollection(
                    rects, facecolor="none", edgecolor="0.45", hatch="///", linewidth=0.0
                )
            )
    ax.set_yscale("log")
    ax.set_xlim(xe[0], xe[-1])
    ax.set_ylim(ye[0], ye[-1])
    ax.yaxis.set_major_locator(LogLocator(base=10.0, subs=(1.0, 2.0, 5.0)))
    ax.yaxis.set_major_formatter(FuncFormatter(lambda y, _: f"{y:g}"))
    ax.yaxis.set_minor_formatter(FuncFormatter(lambda y, _: ""))
    ax.set_xlabel("speed V [km/h]")
    ax.set_ylabel("wavelength λ [mm]")
    ax.tick_params(labelsize=7)

    # -- the characteristic lines, labelled in the right margin, a leader to where they leave
    x0, x1 = xe[0], xe[-1]
    y0, y1 = ye[0], ye[-1]
    v = np.linspace(x0, x1, 400)
    ends: list[tuple[float, float, str, dict[str, Any]]] = []  # (x, axes-fraction y, text, style)
    ly0, ly1 = np.log(y0), np.log(y1)
    for line, label in _merged(result, panel):
        lam = line.wavelength_at(v) * 1e3
        inside = (lam >= y0) & (lam <= y1)
        if not inside.any():
            continue
        style = _STYLE.get(line.kind, _STYLE["track"])
        ax.plot(v[inside], lam[inside], **style)
        if line.kind == "crossing" and x0 <= line.speed_kmh <= x1:
            lc = line.speed_kmh / 3.6 / line.f_Hz * 1e3
            if y0 <= lc <= y1:
                ax.plot([line.speed_kmh], [lc], "o", ms=3.5, mfc="w", mec="k", mew=0.8)
        last = int(np.nonzero(inside)[0][-1])  # where the line leaves (right or top edge)
        ends.append(
            ((v[last] - x0) / (x1 - x0), (np.log(lam[last]) - ly0) / (ly1 - ly0), label, style)
        )
    fig = ax.get_figure()
    h_pt = ax.get_position().height * fig.get_figheight() * 72.0
    gap = 1.3 * LABEL_FONTSIZE / max(h_pt, 1.0)
    placed = _spread([e[1] for e in ends], gap, 0.0, 1.0)
    for (ex, ey, text, style), yy in zip(ends, placed, strict=True):
        # the leader a line of its own, the label a plain text: a text's extent is its words
        # (an annotation's would hold its leader, and neighbours' leaders would "overlap")
        ax.plot(
            [ex, 1.01, 1.025],
            [ey, ey, yy],
            transform=ax.transAxes,
            clip_on=False,
            color="0.45",
            lw=0.5,
        )
        ax.text(
            1.03,
            yy,
            text,
            transform=ax.transAxes,
            ha="left",
            va="center",
            fontsize=LABEL_FONTSIZE,
            color=style["color"],
            clip_on=False,
        )
    title = RAIL_NAMES[rail]
    values = dict(result.panels())[panel]
    if values:
        title += ", " + ", ".join(
            f"{k} = {val:g}" if isinstance(val, float) else f"{k} = {val}"
            for k, val in values.items()
        )
    if result.grid.seeds is not None:
        title += f"\nmean of {len(result.grid.seeds)} seeds; hatched: p05..p95 straddles 0"
    ax.set_title(title, fontsize=8)
    return ax


__all__ = ["draw_growth_map"]
