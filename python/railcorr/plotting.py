"""The one plotting style of railcorr: object-oriented matplotlib, atomic PNG + SVG files.

Library functions never select a backend (no ``matplotlib.use``), never touch pyplot or
``rcParams``: they draw on an ``Axes`` they are given, or on a new
:class:`matplotlib.figure.Figure` that belongs to nobody else (constrained layout). Results
objects follow ROSS's pattern, ``plot(ax=None)`` returning the axes.

The style, in one place:

* colours from the Okabe–Ito palette (safe for the common colour-vision deficiencies); the low
  rail (rail 0) solid blue, the high rail (rail 1) dashed vermillion, as the paper's
  "—, low rail; ----, high rail" (:func:`rail_style`);
* wavelength axes in mm with labelled 1-2-5 ticks (20, 50, 100, 200, 500 mm), reversed as the
  field draws them, long wavelengths on the left (:func:`wavelength_axis`); frequency axes in
  Hz with plain labels (:func:`frequency_axis`); log axes of other quantities labelled
  20, 50, 100 or 2×10⁸ (:func:`log_axis`);
* scaled units in the label, never a detached offset text: "γ [10⁻⁶ per passage]"
  (:func:`scaled_axis`);
* markers where a series has few points (:func:`series_markers`);
* reference frequencies (f_sp, pinned–pinned, sleeper resonances, wheelset modes) as thin dashed
  lines tagged above the data area; lines within a few per cent share one tag, tags never
  overlap (they are laid out at draw time, in rows, from their measured sizes) and a key
  names them (:func:`mark_references`, :func:`add_key`);
* line labels (Campbell branches, mode names) in a column beside the data area, spread at draw
  time so that they never overlap, with leader lines to what they name (:func:`label_column`).

:func:`save_figure` writes a PNG and an SVG beside it, atomically; :func:`check_layout` measures a
drawn figure (text overlaps, text outside the figure, axes height, wavelength ticks) and returns
the problems it found, so that tests hold every figure railcorr draws to the same standard.
"""

from __future__ import annotations

import io
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

from railcorr._io import write_atomic

__all__ = [
    "COLOURS",
    "RAIL_LABELS",
    "LayoutError",
    "Reference",
    "ReferenceGroup",
    "add_key",
    "assert_layout",
    "axes",
    "check_layout",
    "figure",
    "frequency_axis",
    "group_references",
    "label_column",
    "log_axis",
    "mark_references",
    "nice_log_ticks",
    "rail_style",
    "save_figure",
    "save_png",
    "scaled_axis",
    "series_markers",
    "spread",
    "style_axes",
    "top_tags",
    "wavelength_axis",
]

#: Okabe & Ito (2008) colour-blind-safe palette, in the order series take them (yellow, too
#: light on white, last).
COLOURS: dict[str, str] = {
    "blue": "#0072B2",
    "vermillion": "#D55E00",
    "green": "#009E73",
    "orange": "#E69F00",
    "purple": "#CC79A7",
    "sky": "#56B4E9",
    "black": "#000000",
    "yellow": "#F0E442",
}
CYCLE: tuple[str, ...] = tuple(COLOURS.values())
#: Grey of reference lines and their tags.
REFERENCE_COLOUR = "0.45"
RAIL_LABELS = ("rail 0 (low)", "rail 1 (high)")
_RAIL_STYLES: tuple[dict[str, Any], ...] = (
    {"color": COLOURS["blue"], "ls": "-", "marker": "o"},
    {"color": COLOURS["vermillion"], "ls": "--", "marker": "s"},
)
#: Font sizes (points) of tick labels, axis labels, titles, keys and tags.
FONT = {"tick": 8.0, "label": 9.0, "title": 9.0, "key": 7.5, "tag": 7.0}
#: A series with at most this many points is drawn with markers.
FEW_POINTS = 60


# --------------------------------------------------------------------------- figures and files


def style_axes(ax: Any) -> Any:
    """The package's look on a new axes: colour cycle, tick label size, light grid."""
    from cycler import cycler

    ax.set_prop_cycle(cycler(color=CYCLE))
    ax.tick_params(labelsize=FONT["tick"])
    ax.xaxis.label.set_size(FONT["label"])
    ax.yaxis.label.set_size(FONT["label"])
    ax.title.set_size(FONT["title"])
    return ax


def axes(ax: Any = None, *, figsize: tuple[float, float] = (7.0, 4.5)) -> Any:
    """``ax`` itself, or the axes of a new stand-alone figure (constrained layout, the style)."""
    if ax is not None:
        return ax
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout="constrained")
    return style_axes(fig.add_subplot())


def figure(
    nrows: int = 1, ncols: int = 1, *, figsize: tuple[float, float] = (7.0, 4.5), **kw: Any
) -> tuple[Any, Any]:
    """A new stand-alone figure and its axes array (``Figure.subplots``, ``squeeze=False``)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout="constrained")
    axs = fig.subplots(nrows, ncols, squeeze=False, **kw)
    for a in axs.flat:
        style_axes(a)
    return fig, axs


def _figure_of(fig_or_ax: Any) -> Any:
    from matplotlib.figure import FigureBase

    fig = fig_or_ax if isinstance(fig_or_ax, FigureBase) else fig_or_ax.get_figure()
    return fig.get_figure(root=True) if hasattr(fig, "get_figure") else fig


def save_png(fig_or_ax: Any, path: str | Path, *, dpi: int = 150) -> Path:
    """Write the figure (or the figure of an axes) to ``path`` as PNG, atomically."""
    fig = _figure_of(fig_or_ax)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    write_atomic(path, buf.getvalue())
    return Path(path)


VECTOR_FORMATS = ("svg", "pdf")


def save_figure(
    fig_or_ax: Any, path: str | Path, *, dpi: int = 150, vector: str | None = "svg"
) -> tuple[Path, ...]:
    """Write the figure to ``path`` (format from its suffix, PNG if none) and, for a raster
    ``path``, the same figure as ``vector`` ("svg" or "pdf", None for none) beside it, each
    atomically. Returns the paths written (the raster first)."""
    fig = _figure_of(fig_or_ax)
    p = Path(path)
    fmt = p.suffix.lstrip(".").lower() or "png"
    if vector is not None and vector not in VECTOR_FORMATS:
        from railcorr.errors import ConfigError

        raise ConfigError("vector", f"must be one of {', '.join(VECTOR_FORMATS)}, got {vector!r}")
    targets = [(p, fmt)]
    if vector is not None and fmt not in VECTOR_FORMATS:
        targets.append((p.with_suffix("." + vector), vector))
    out = []
    for target, f in targets:
        buf = io.BytesIO()
        # no creation date in the vector files: the same run gives the same bytes
        meta = {"Date": None} if f in ("svg", "pdf") else None
        fig.savefig(buf, format=f, dpi=dpi, metadata=meta)
        write_atomic(target, buf.getvalue())
        out.append(target)
    return tuple(out)


# --------------------------------------------------------------------------- series


def rail_style(rail: int, n_points: int | None = None) -> dict[str, Any]:
    """Colour, line style and (for ``n_points`` at most :data:`FEW_POINTS`) marker of a rail's
    series, with its label: ``ax.plot(x, y, **rail_style(r, len(x)))``."""
    st: dict[str, Any] = dict(_RAIL_STYLES[rail])
    marker = st.pop("marker")
    st["label"] = RAIL_LABELS[rail]
    st["lw"] = 1.2
    if n_points is not None and n_points <= FEW_POINTS:
        st.update(marker=marker, ms=3.5 if n_points > 12 else 5.0)
    return st


def series_markers(y: Any, marker: str = "o") -> dict[str, Any]:
    """``{"marker", "ms"}`` for a series of few finite points (none for a dense one)."""
    n = int(np.count_nonzero(np.isfinite(np.asarray(y))))
    if n > FEW_POINTS:
        return {}
    return {"marker": marker, "ms": 3.5 if n > 12 else 5.0}


# --------------------------------------------------------------------------- axes


def _number(v: float) -> str:
    """A tick value as a plain number: 20, 0.5, 1500 (4 significant digits, no trailing 0)."""
    if v == 0.0:
        return "0"
    s = f"{v:.6g}"
    if "e" in s:  # only for values the plain formats cannot show
        return _sci(v, force=True)
    return s


_SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def _power(e: int) -> str:
    """10⁻⁶ as text (Unicode superscripts, no mathtext: SVG text stays plain)."""
    return "10" + str(e).translate(_SUPERSCRIPT)


def _sci(v: float, *, force: bool = False) -> str:
    """2×10⁸, 10⁻⁶, and (unless ``force``) 0.5, 200 plain: a log-axis tick label."""
    if v == 0.0 or not math.isfinite(v):
        return f"{v:g}"
    a = abs(v)
    if 1e-3 <= a < 1e4 and not force:
        return f"{v:.4g}"
    e = math.floor(math.log10(a) + 1e-9)
    m = v / 10.0**e
    if abs(abs(m) - 1.0) < 1e-6:
        return ("−" if v < 0 else "") + _power(e)
    return f"{m:.3g}×{_power(e)}".replace("-", "−")


def nice_log_ticks(vmin: float, vmax: float, min_ticks: int = 4, max_ticks: int = 10) -> np.ndarray:
    """Major ticks of a log axis over [vmin, vmax]: 1-2-5 multiples of the decades, denser
    (1-2-3-5-7, then every integer multiple) when the view holds fewer than ``min_ticks`` of
    them, plain linear steps for a very narrow view, and only (every k-th) decade when the
    1-2-5 ticks would be more than ``max_ticks``. A pure function."""
    lo, hi = sorted((float(vmin), float(vmax)))
    if not (math.isfinite(lo) and math.isfinite(hi)) or hi <= 0.0:
        return np.array([])
    lo = max(lo, hi * 1e-12)
    e0, e1 = math.floor(math.log10(lo)) - 1, math.ceil(math.log10(hi)) + 1
    tol = 1e-9

    def inside(t: Any) -> np.ndarray:
        return t[(t >= lo * (1 - tol)) & (t <= hi * (1 + tol))]

    for subs in ((1.0, 2.0, 5.0), (1.0, 2.0, 3.0, 5.0, 7.0), tuple(np.arange(1.0, 10.0))):
        t = inside(np.array([m * 10.0**e for e in range(e0, e1 + 1) for m in subs]))
        if t.size >= min_ticks:
            if t.size > max_ticks and len(subs) == 3:
                d = inside(np.array([10.0**e for e in range(e0, e1 + 1)]))
                if d.size >= min_ticks:
                    return d[:: max(1, math.ceil(d.size / max_ticks))]
            return t
    from matplotlib.ticker import MaxNLocator

    return inside(MaxNLocator(nbins=min_ticks + 1, steps=[1, 2, 2.5, 5, 10]).tick_values(lo, hi))


@cache
def _classes() -> dict[str, type]:
    """The matplotlib subclasses of this module, built on first use (importing railcorr does
    not import matplotlib)."""
    from matplotlib.artist import Artist
    from matplotlib.lines import Line2D
    from matplotlib.text import Text
    from matplotlib.ticker import Formatter, Locator
    from matplotlib.transforms import Bbox, IdentityTransform

    class LogLabels(Formatter):
        """Log-axis tick labels: plain numbers (0.5, 20, 1500) when every tick of the view can
        be written so, else powers of ten for all (10⁻⁴, 2×10⁸): one notation per axis."""

        def __init__(self, scale: float, plain_only: bool) -> None:
            self.scale = scale
            self.plain_only = plain_only
            self.tick_locs: list[float] = []

        def set_locs(self, locs: Any) -> None:
            self.tick_locs = [float(t) for t in locs]

        def __call__(self, x: float, pos: Any = None) -> str:
            v = x * self.scale
            if self.plain_only:
                return _number(v)
            axis: Any = self.axis
            lo, hi = sorted(axis.get_view_interval()) if axis is not None else (-np.inf, np.inf)
            inside = [
                t for t in self.tick_locs if t > 0 and lo * (1 - 1e-9) <= t <= hi * (1 + 1e-9)
            ]
            locs = [abs(t * self.scale) for t in inside] or [abs(v)]
            if all(1e-3 <= t < 1e4 for t in locs):
                return _number(v)
            return _sci(v, force=True)

    class NiceLogLocator(Locator):
        """:func:`nice_log_ticks` as a locator."""

        def __call__(self) -> Any:
            axis: Any = self.axis
            lo, hi = axis.get_view_interval()
            return self.tick_values(lo, hi)

        def tick_values(self, vmin: float, vmax: float) -> Any:
            return nice_log_ticks(vmin, vmax)

    class _LaidOut(Artist):
        """An artist of texts placed at draw time from their measured sizes (the placement
        runs again in every draw and layout pass, so it follows the final axes size)."""

        texts: list[Any]

        @property
        def _ax(self) -> Any:  # set by Axes.add_artist (typed Any: matplotlib's private parts)
            return self.axes

        def get_children(self) -> list[Any]:
            return list(self.texts)

        def _shown(self, renderer: Any) -> list[Any]:
            raise NotImplementedError

        def _prepare(self, t: Any) -> None:
            t.set_figure(self._ax.figure)
            t.set_transform(IdentityTransform())
            t.set_position((0.0, 0.0))

        def get_window_extent(self, renderer: Any = None) -> Any:
            renderer = _renderer(self._ax.figure, renderer)
            shown = self._shown(renderer) + self._also(renderer)
            if not shown:
                return Bbox.null()
            return Bbox.union([t.get_window_extent(renderer) for t in shown])

        def _also(self, renderer: Any) -> list[Any]:
            """Other texts whose place this artist decides (and so must claim in the layout)."""
            return []

        def get_tightbbox(self, renderer: Any = None) -> Any:
            return self.get_window_extent(renderer)

        def draw(self, renderer: Any) -> None:
            if not self.get_visible():
                return
            for a in self._shown(renderer):
                for extra in getattr(a, "_railcorr_leader", ()):
                    extra.draw(renderer)
                a.draw(renderer)
            self.stale = False

    class TagRows(_LaidOut):
        """Tags of reference lines above the top spine: each centred on its line(s), in the
        lowest row where it keeps clear of the tags there; the axes title moved above them."""

        def __init__(self, xs: list[list[float]], tags: list[str], fontsize: float) -> None:
            super().__init__()
            self.xs = xs
            self.texts = [
                Text(0, 0, t, fontsize=fontsize, color=REFERENCE_COLOUR, ha="center", va="bottom")
                for t in tags
            ]
            self._title_pad: float | None = None

        def _shown(self, renderer: Any) -> list[Any]:
            ax = self._ax
            bb = ax.bbox
            px = ax.figure.dpi / 72.0
            gap, pad = 3.0 * px, 2.0 * px
            shown = []
            for x_data, t in zip(self.xs, self.texts, strict=True):
                xd = [float(ax.transData.transform((x, 1.0))[0]) for x in x_data]
                xd = [x for x in xd if math.isfinite(x) and bb.x0 - 0.5 <= x <= bb.x1 + 0.5]
                t.set_visible(bool(xd))
                if not xd:
                    continue
                self._prepare(t)
                e = t.get_window_extent(renderer)
                c = float(np.clip(np.mean(xd), bb.x0 + e.width / 2, bb.x1 - e.width / 2))
                shown.append((c, e.width, e.height, t))
            shown.sort(key=lambda s: s[0])
            rows_right: list[float] = []
            height = 0.0
            for c, w, h, t in shown:
                row = next(
                    (k for k, right in enumerate(rows_right) if c - w / 2 >= right + gap),
                    len(rows_right),
                )
                if row == len(rows_right):
                    rows_right.append(-math.inf)
                rows_right[row] = c + w / 2
                t.set_position((c, bb.y1 + pad + row * (h + px)))
                height = max(height, pad + (row + 1) * (h + px))
            self._move_title(height / px)
            return [s[3] for s in shown]

        def _also(self, renderer: Any) -> list[Any]:
            # the titles moved above the tags: counted here too, so that the layout pass that
            # moved them already keeps them inside the figure
            ax = self._ax
            if not any(t.get_visible() for t in self.texts):
                return []
            return [t for t in (ax.title, ax._left_title, ax._right_title) if t.get_text()]

        def _move_title(self, height_pt: float) -> None:
            pad = height_pt + 3.0 if height_pt > 0 else 6.0
            if self._title_pad == pad:
                return
            self._title_pad = pad
            ax = self._ax
            for loc in ("center", "left", "right"):
                title = {"center": ax.title, "left": ax._left_title, "right": ax._right_title}[loc]
                if title.get_text():
                    ax.set_title(
                        title.get_text(),
                        loc=loc,
                        pad=pad,
                        fontsize=title.get_fontsize(),
                        fontweight=title.get_fontweight(),
                        color=title.get_color(),
                    )

    class LabelColumn(_LaidOut):
        """Labels in a column right of the data area (or right of data ``x``), spread so that
        none overlaps another, each with a leader to its y."""

        def __init__(
            self, items: Sequence[tuple[float, str, Any]], x: float | None, fontsize: float
        ) -> None:
            super().__init__()
            self.ys = [float(y) for y, _, _ in items]
            self.x = x
            self.texts = [
                Text(0, 0, s, fontsize=fontsize, color=c, ha="left", va="center")
                for _, s, c in items
            ]
            for t, (_, _, c) in zip(self.texts, items, strict=True):
                t._railcorr_leader = (Line2D([], [], lw=0.5, color=c, alpha=0.8),)

        def get_children(self) -> list[Any]:
            return [*self.texts, *(t._railcorr_leader[0] for t in self.texts)]

        def _shown(self, renderer: Any) -> list[Any]:
            ax = self._ax
            fig = ax.figure
            bb = ax.bbox
            px = fig.dpi / 72.0
            x0 = bb.x1 if self.x is None else float(ax.transData.transform((self.x, 1.0))[0])
            keep, y_disp, heights = [], [], []
            for y, t in zip(self.ys, self.texts, strict=True):
                yd = float(ax.transData.transform((1.0, y))[1])
                ok = math.isfinite(yd) and bb.y0 - 0.5 <= yd <= bb.y1 + 0.5
                t.set_visible(ok)
                if ok:
                    self._prepare(t)
                    keep.append(t)
                    y_disp.append(yd)
                    heights.append(t.get_window_extent(renderer).height + 0.8 * px)
            margin = 0.05 * bb.height
            lo = max(fig.bbox.y0 + px, bb.y0 - margin)
            hi = min(fig.bbox.y1 - px, bb.y1 + margin)
            x_text = x0 + 10.0 * px
            for t, yd, yl in zip(keep, y_disp, spread(y_disp, heights, lo, hi), strict=True):
                t.set_position((x_text, float(yl)))
                leader = t._railcorr_leader[0]
                leader.set_figure(fig)
                leader.set_transform(IdentityTransform())
                leader.set_data([x0 + 1.0 * px, x0 + 4.0 * px, x_text - 1.0 * px], [yd, yd, yl])
            return keep

    return {
        "LogLabels": LogLabels,
        "NiceLogLocator": NiceLogLocator,
        "TagRows": TagRows,
        "LabelColumn": LabelColumn,
    }


def _renderer(fig: Any, renderer: Any = None) -> Any:
    if renderer is not None:
        return renderer
    get = getattr(fig.canvas, "get_renderer", None)
    return get() if get is not None else fig._get_renderer()


def _axis(ax: Any, which: str) -> Any:
    if which not in ("x", "y"):
        raise ValueError(f"which must be 'x' or 'y', got {which!r}")
    return ax.xaxis if which == "x" else ax.yaxis


def _log_ticks(axis: Any, scale: float, *, plain: bool) -> None:
    from matplotlib.ticker import LogLocator, NullFormatter

    axis.set_major_locator(_classes()["NiceLogLocator"]())
    axis.set_major_formatter(_classes()["LogLabels"](scale, plain))
    axis.set_minor_locator(LogLocator(base=10.0, subs=tuple(np.arange(2.0, 10.0)), numticks=12))
    axis.set_minor_formatter(NullFormatter())


def wavelength_axis(
    ax: Any,
    which: str = "x",
    *,
    label: str | None = "wavelength λ",
    reverse: bool = True,
    log: bool = True,
) -> None:
    """Make ``which`` axis of ``ax`` a wavelength axis: data in metres, ticks labelled in mm
    (20, 50, 100, 200, 500), logarithmic, reversed (long wavelengths left) unless ``reverse``
    is False; ``label`` gets " [mm]" (None: no label, for an inner shared axis)."""
    from matplotlib.ticker import FuncFormatter

    axis = _axis(ax, which)
    if log:
        (ax.set_xscale if which == "x" else ax.set_yscale)("log")
        _log_ticks(axis, 1e3, plain=True)
    else:
        axis.set_major_formatter(FuncFormatter(lambda v, _pos: _number(v * 1e3)))
    inverted = ax.xaxis_inverted() if which == "x" else ax.yaxis_inverted()
    if reverse != inverted:
        (ax.invert_xaxis if which == "x" else ax.invert_yaxis)()
    if label is not None:
        (ax.set_xlabel if which == "x" else ax.set_ylabel)(f"{label} [mm]")


def frequency_axis(
    ax: Any, which: str = "x", *, label: str | None = "frequency f", log: bool = True
) -> None:
    """Make ``which`` axis a frequency axis in Hz: logarithmic with plain 1-2-5 labels
    (20, 50, 100, 200, 500, 1000 Hz) or linear; ``label`` gets " [Hz]"."""
    from matplotlib.ticker import ScalarFormatter

    axis = _axis(ax, which)
    if log:
        (ax.set_xscale if which == "x" else ax.set_yscale)("log")
        _log_ticks(axis, 1.0, plain=True)
    else:
        axis.set_major_formatter(ScalarFormatter(useOffset=False))
    if label is not None:
        (ax.set_xlabel if which == "x" else ax.set_ylabel)(f"{label} [Hz]")


def log_axis(ax: Any, which: str = "y", *, label: str | None = None) -> None:
    """A logarithmic axis of any quantity with 1-2-5 ticks labelled 20, 0.5 or 2×10⁸ (never an
    unlabelled axis for a view under a decade)."""
    axis = _axis(ax, which)
    (ax.set_xscale if which == "x" else ax.set_yscale)("log")
    _log_ticks(axis, 1.0, plain=False)
    if label is not None:
        (ax.set_xlabel if which == "x" else ax.set_ylabel)(label)


def scaled_axis(
    ax: Any,
    which: str = "y",
    *,
    quantity: str,
    unit: str = "",
    values: Any = None,
    exponent: int | None = None,
) -> int:
    """Label a linear axis "quantity [10⁻⁶ unit]" and its ticks in that scale, instead of an
    offset text. The exponent (a multiple of 3) is ``exponent``, or chosen from the largest
    finite magnitude of ``values`` (or of the axis limits). Returns the exponent."""
    from matplotlib.ticker import FuncFormatter

    if exponent is None:
        v = np.asarray(
            values if values is not None else (ax.get_xlim() if which == "x" else ax.get_ylim()),
            dtype=float,
        )
        v = np.abs(v[np.isfinite(v)])
        top = float(v.max()) if v.size else 0.0
        exponent = 3 * math.floor(math.log10(top) / 3.0) if top > 0.0 else 0
        if -3 < exponent < 3 and top >= 1e-2:
            exponent = 0
    e = int(exponent)
    scale = 10.0**-e
    axis = _axis(ax, which)
    axis.set_major_formatter(
        FuncFormatter(lambda val, _pos: _number(round(val * scale, 10)).replace("-", "−"))
    )
    unit_text = (f"{_power(e)} {unit}" if unit else _power(e)) if e else unit
    text = f"{quantity} [{unit_text}]" if unit_text else quantity
    (ax.set_xlabel if which == "x" else ax.set_ylabel)(text)
    return e


# --------------------------------------------------------------------------- reference lines


@dataclass(frozen=True)
class Reference:
    """A reference frequency drawn as a line: ``name`` (for the key), ``f_Hz`` and a short
    ``tag`` written at the line ("" → the group is numbered)."""

    name: str
    f_Hz: float
    tag: str = ""


@dataclass(frozen=True)
class ReferenceGroup:
    """References within ``tolerance`` of each other: one tag for them all."""

    members: tuple[Reference, ...]
    tag: str

    @property
    def f_Hz(self) -> float:
        """The geometric mean of the members' frequencies."""
        return float(np.exp(np.mean([math.log(m.f_Hz) for m in self.members])))

    @property
    def name(self) -> str:
        names: list[str] = []
        for m in self.members:
            if m.name not in names:
                names.append(m.name)
        return " / ".join(names)


def group_references(
    refs: Iterable[Reference | tuple[str, float]], tolerance: float = 0.03
) -> list[ReferenceGroup]:
    """Sort the positive, finite references by frequency and group each with the ones within
    ``tolerance`` (relative) of the group's lowest; tags: the members' own tags joined, or the
    group's number (1, 2, …) when a member has none. A pure function."""
    items = [r if isinstance(r, Reference) else Reference(str(r[0]), float(r[1])) for r in refs]
    items = sorted(
        (r for r in items if math.isfinite(r.f_Hz) and r.f_Hz > 0.0), key=lambda r: r.f_Hz
    )
    chunks: list[list[Reference]] = []
    for r in items:
        if chunks and r.f_Hz <= chunks[-1][0].f_Hz * (1.0 + tolerance):
            chunks[-1].append(r)
        else:
            chunks.append([r])
    out = []
    number = 0
    for c in chunks:
        if all(m.tag for m in c):
            tags: list[str] = []
            for m in c:
                if m.tag not in tags:
                    tags.append(m.tag)
            tag = ", ".join(tags)
        else:
            number += 1
            tag = str(number)
        out.append(ReferenceGroup(tuple(c), tag))
    return out


def mark_references(
    ax: Any,
    refs: Iterable[Reference | tuple[str, float]],
    *,
    speed_m_s: float | None = None,
    tolerance: float = 0.03,
    tags: bool = True,
) -> list[ReferenceGroup]:
    """Draw reference frequencies on ``ax`` as thin dashed vertical lines, at f (a frequency
    axis) or at λ = V/f with ``speed_m_s`` (a wavelength axis in m); references within
    ``tolerance`` share one tag, written above the data area (``tags``; the rows are laid out
    at draw time so that no tag overlaps another). Only the groups with a line inside the
    current x limits are drawn and returned, numbered in that order: pass them to
    :func:`add_key` (or :func:`key_entries`) for the key."""
    lo, hi = sorted(ax.get_xlim())
    groups = group_references(refs, tolerance)

    def pos(f: float) -> float:
        return speed_m_s / f if speed_m_s is not None else f

    visible = [g for g in groups if any(lo <= pos(m.f_Hz) <= hi for m in g.members)]
    renumbered = []
    number = 0
    for g in visible:
        if g.tag.isdigit():
            number += 1
            g = ReferenceGroup(g.members, str(number))
        renumbered.append(g)
    xs = []
    for g in renumbered:
        inside = [pos(m.f_Hz) for m in g.members if lo <= pos(m.f_Hz) <= hi]
        for x in inside:
            ax.axvline(x, color=REFERENCE_COLOUR, lw=0.7, ls=(0, (3, 2)), zorder=0.5)
        xs.append(inside)
    ax.set_xlim(*ax.get_xlim())  # the lines must not widen the view
    if tags and renumbered:
        top_tags(ax, xs, [g.tag for g in renumbered])
    return renumbered


def top_tags(
    ax: Any,
    xs: Sequence[Sequence[float]],
    tags: Sequence[str],
    *,
    fontsize: float | None = None,
    color: Any = REFERENCE_COLOUR,
) -> Any:
    """Short texts above the top spine, each centred on its data x values (``xs[i]``, those in
    view), in as many rows as they need not to overlap (laid out at draw time from their
    measured widths); the axes title moves above them. ``color``: one colour, or one per tag.
    Returns the artist."""
    art = _classes()["TagRows"]([list(x) for x in xs], list(tags), fontsize or FONT["tag"])
    colours = list(color) if isinstance(color, list | tuple) else [color] * len(art.texts)
    for t, c in zip(art.texts, colours, strict=True):
        t.set_color(c)
    ax.add_artist(art)
    art.set_clip_on(False)  # outside the data area; and so constrained layout counts it
    return art


def key_entries(
    groups: Sequence[ReferenceGroup], *, speed_m_s: float | None = None, width: int = 46
) -> tuple[list[Any], list[str]]:
    """Legend handles and labels for reference groups, "tag: name: f Hz, λ mm", wrapped at
    ``width`` characters."""
    from matplotlib.lines import Line2D

    handles, labels = [], []
    for g in groups:
        fs: list[str] = []
        for m in g.members:
            if f"{m.f_Hz:.0f}" not in fs:
                fs.append(f"{m.f_Hz:.0f}")
        f_txt = "/".join(fs) + " Hz"
        lam = f", λ {speed_m_s / g.f_Hz * 1e3:.0f} mm" if speed_m_s else ""
        handles.append(Line2D([], [], color=REFERENCE_COLOUR, lw=0.7, ls=(0, (3, 2))))
        labels.append(_wrap(f"{g.tag}: {g.name}: {f_txt}{lam}", width))
    return handles, labels


def _wrap(text: str, width: int) -> str:
    """``text`` broken into lines of at most ``width`` characters (mathtext kept whole)."""
    import textwrap

    return "\n".join(textwrap.wrap(text, width, break_long_words=False, subsequent_indent="   "))


def add_key(
    target: Any,
    *,
    series_from: Any = None,
    groups: Sequence[ReferenceGroup] = (),
    speed_m_s: float | None = None,
    title: str | None = None,
    where: str = "right",
    ncols: int = 1,
) -> Any:
    """One key beside the data: the labelled series of ``series_from`` (an axes, or a list of
    them; duplicates once) and then the reference groups. ``target`` is an axes (the key sits
    outside it, on the right, or below with ``where="below"``) or a figure (outside its axes,
    constrained layout). Returns the legend."""
    from matplotlib.figure import FigureBase

    handles: list[Any] = []
    labels: list[str] = []
    srcs = (
        []
        if series_from is None
        else (list(series_from) if isinstance(series_from, list | tuple) else [series_from])
    )
    for a in srcs:
        for h, lab in zip(*a.get_legend_handles_labels(), strict=True):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    rh, rl = key_entries(groups, speed_m_s=speed_m_s)
    handles += rh
    labels += rl
    kw: dict[str, Any] = {
        "fontsize": FONT["key"],
        "frameon": False,
        "title": title,
        "title_fontsize": FONT["key"],
        "ncols": ncols,
        "handlelength": 2.2,
        "alignment": "left",
    }
    if isinstance(target, FigureBase):
        loc: Any = "outside right upper" if where == "right" else "outside lower center"
        return target.legend(handles, labels, loc=loc, **kw)
    if where == "right":
        return target.legend(
            handles, labels, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0, **kw
        )
    return target.legend(
        handles, labels, loc="upper center", bbox_to_anchor=(0.5, -0.18), borderaxespad=0, **kw
    )


# --------------------------------------------------------------------------- label columns


def spread(targets: Sequence[float], sizes: Sequence[float], lo: float, hi: float) -> np.ndarray:
    """Centres near ``targets`` (any order) for items of extent ``sizes`` that do not overlap and
    stay inside [lo, hi] where they fit: overlapping items form clusters centred on the mean of
    their targets, merged until no two clusters overlap. A pure function."""
    t = np.asarray(targets, dtype=float)
    s = np.asarray(sizes, dtype=float)
    if t.size == 0:
        return t
    order = np.argsort(t, kind="stable")
    clusters: list[list[int]] = []

    def place(c: list[int]) -> tuple[float, float]:
        total = float(s[c].sum())
        # the stack's centre: the mean of (target − the member's offset from the centre)
        offsets = np.cumsum(s[c]) - s[c] / 2.0 - total / 2.0
        start = float(np.mean(t[c] - offsets)) - total / 2.0
        start = min(max(start, lo), hi - total) if total <= hi - lo else lo - (total - hi + lo) / 2
        return start, start + total

    for i in order.tolist():
        clusters.append([i])
        while len(clusters) > 1:
            _a0, a1 = place(clusters[-2])
            b0, _b1 = place(clusters[-1])
            if b0 < a1:
                last = clusters.pop()
                clusters[-1] += last
            else:
                break
    out = np.empty_like(t)
    for c in clusters:
        start, _ = place(c)
        edges = start + np.concatenate(([0.0], np.cumsum(s[c])))
        out[c] = (edges[:-1] + edges[1:]) / 2.0
    return out


def label_column(
    ax: Any,
    items: Sequence[tuple[float, str, Any]],
    *,
    x: float | None = None,
    fontsize: float = 6.5,
) -> Any:
    """Labels ``(y_data, text, colour)`` in a column beside the data area (right of the axes,
    or right of data ``x`` for a column of points), spread at draw time from their measured
    heights so that none overlaps another, each with a thin leader to its y. Returns the
    artist."""
    art = _classes()["LabelColumn"](items, x, fontsize)
    ax.add_artist(art)
    art.set_clip_on(False)
    return art


# --------------------------------------------------------------------------- the checker


def _drawn_ticks(axis: Any) -> list[Any]:
    """The ticks an axis draws (those inside its view)."""
    return list(axis._update_ticks())


def _texts(fig: Any, renderer: Any) -> list[tuple[Any, Any]]:
    """Every visible, non-empty text the figure draws, with its extent; of the tick labels only
    those of the ticks drawn."""
    from matplotlib.axis import Axis
    from matplotlib.text import Text

    tick_labels: set[int] = set()
    drawn: list[Any] = []
    for axis in fig.findobj(Axis):
        if axis.axes is not None and not axis.axes.get_visible():
            continue
        for tick in axis.get_major_ticks() + axis.get_minor_ticks():
            tick_labels.update((id(tick.label1), id(tick.label2)))
        if not axis.get_visible() or (axis.axes is not None and not axis.axes.axison):
            continue  # an axis switched off draws no tick label
        for tick in _drawn_ticks(axis):
            if tick.get_visible():
                drawn += [lab for lab in (tick.label1, tick.label2) if lab.get_visible()]
    hidden: set[int] = set()
    for axis in fig.findobj(Axis):
        if not axis.get_visible() or (axis.axes is not None and not axis.axes.axison):
            hidden.update(id(t) for t in axis.findobj(Text))
    candidates = [
        t for t in fig.findobj(Text) if id(t) not in tick_labels and id(t) not in hidden
    ] + drawn
    out, seen = [], set()
    for t in candidates:
        if id(t) in seen or not t.get_visible() or not t.get_text().strip():
            continue
        if t.get_alpha() == 0 or (t.axes is not None and not t.axes.get_visible()):
            continue
        seen.add(id(t))
        bb = t.get_window_extent(renderer)
        if bb.width > 0 and bb.height > 0:
            out.append((t, bb))
    return out


def _describe(t: Any) -> str:
    s = t.get_text().replace("\n", " ")
    return repr(s if len(s) <= 40 else s[:37] + "...")


def check_layout(
    fig_or_ax: Any,
    *,
    min_height_fraction: float = 1.0 / 3.0,
    min_wavelength_ticks: int = 4,
    tolerance_px: float = 0.5,
) -> list[str]:
    """Draw the figure and return the problems found (an empty list: none).

    * two texts (tick labels, labels, titles, legends, annotations, tags) overlap by more than
      ``tolerance_px`` in both directions;
    * a text reaches outside the figure;
    * an axes (colour bars excepted) is lower than ``min_height_fraction`` of the figure;
    * an axis labelled "wavelength" has fewer than ``min_wavelength_ticks`` labelled ticks;
    * an axis shows an offset or exponent text (scaled units belong in the label).
    """
    fig = _figure_of(fig_or_ax)
    if not hasattr(fig.canvas, "get_renderer"):  # a stand-alone Figure: measure with Agg
        from matplotlib.backends.backend_agg import FigureCanvasAgg

        FigureCanvasAgg(fig)
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    problems: list[str] = []
    texts = _texts(fig, renderer)
    fb = fig.bbox
    tol = tolerance_px
    for t, bb in texts:
        if bb.x0 < fb.x0 - tol or bb.y0 < fb.y0 - tol or bb.x1 > fb.x1 + tol or bb.y1 > fb.y1 + tol:
            problems.append(f"text {_describe(t)} reaches outside the figure")
    for i in range(len(texts)):
        ti, bi = texts[i]
        for j in range(i + 1, len(texts)):
            tj, bj = texts[j]
            dx = min(bi.x1, bj.x1) - max(bi.x0, bj.x0)
            dy = min(bi.y1, bj.y1) - max(bi.y0, bj.y0)
            if dx > tol and dy > tol:
                problems.append(f"texts {_describe(ti)} and {_describe(tj)} overlap")
    for ax in fig.get_axes():
        if not ax.get_visible():
            continue
        h = ax.get_window_extent(renderer).height / fb.height
        name = _axes_name(ax)
        if h < min_height_fraction - 1e-9 and not _is_colorbar(ax):
            problems.append(
                f"axes {name} is {h:.2f} of the figure's height (< {min_height_fraction:.2f})"
            )
        for which, axis in (("x", ax.xaxis), ("y", ax.yaxis)):
            if not axis.get_visible() or not ax.axison:
                continue
            if "wavelength" in axis.get_label_text().lower():
                n = sum(
                    1
                    for tick in _drawn_ticks(axis)
                    if tick.get_visible()
                    and any(
                        lab.get_visible() and lab.get_text().strip()
                        for lab in (tick.label1, tick.label2)
                    )
                )
                if n < min_wavelength_ticks:
                    problems.append(
                        f"wavelength {which} axis of axes {name} has {n} labelled ticks "
                        f"(< {min_wavelength_ticks})"
                    )
            off = axis.get_offset_text()
            if off.get_visible() and off.get_text().strip():
                problems.append(
                    f"{which} axis of axes {name} shows the offset text {off.get_text()!r}: "
                    "put the scale into the label"
                )
    return problems


class LayoutError(AssertionError):
    """Figures that fail :func:`check_layout`: ``problems`` maps each failing figure's name to
    its problems. An ``AssertionError``, so that a test reports it as a failure."""

    def __init__(self, problems: dict[str, list[str]]) -> None:
        self.problems = problems
        n = sum(len(p) for p in problems.values())
        lines = [f"{n} layout problem(s) in {len(problems)} figure(s):"]
        for name, found in problems.items():
            lines += [f"  {name}: {p}" for p in found]
        super().__init__("\n".join(lines))


def assert_layout(
    figures: Any,
    *,
    dpi: float | None = None,
    min_height_fraction: float = 1.0 / 3.0,
    min_wavelength_ticks: int = 4,
    tolerance_px: float = 0.5,
) -> None:
    """Run :func:`check_layout` on each figure and raise :class:`LayoutError` naming every
    figure with a problem (return None when all pass): the one-line check of a test.

    ``figures``: a figure, an axes (its figure is checked), a sequence of them (named by
    position, "#0", "#1", …) or a mapping name → figure or axes (as
    :func:`railcorr.report.report_figures` returns). ``dpi``: draw at this resolution (a
    low one is faster; the layout is in points, so placement does not change), the figure's
    own dpi restored afterwards. The keywords are :func:`check_layout`'s limits. An empty
    collection is an error (a test that checks nothing cannot fail)."""
    from collections.abc import Mapping

    if isinstance(figures, Mapping):
        items = [(str(k), v) for k, v in figures.items()]
    elif isinstance(figures, list | tuple):
        items = [(f"#{i}", v) for i, v in enumerate(figures)]
    else:
        items = [(_figure_name(figures), figures)]
    if not items:
        raise ValueError("assert_layout: no figure given (an empty collection checks nothing)")
    failed: dict[str, list[str]] = {}
    for name, f in items:
        fig = _figure_of(f)
        own = fig.dpi
        if dpi is not None:
            fig.set_dpi(dpi)
        try:
            found = check_layout(
                fig,
                min_height_fraction=min_height_fraction,
                min_wavelength_ticks=min_wavelength_ticks,
                tolerance_px=tolerance_px,
            )
        finally:
            if dpi is not None:
                fig.set_dpi(own)
        if found:
            failed[name] = found
    if failed:
        raise LayoutError(failed)


def _figure_name(fig_or_ax: Any) -> str:
    fig = _figure_of(fig_or_ax)
    title = fig._suptitle.get_text() if getattr(fig, "_suptitle", None) is not None else ""
    if not title:
        for ax in fig.get_axes():
            title = ax.get_title() or ax.get_title("left")
            if title:
                break
    return repr(title.replace("\n", " ")[:60]) if title else "the figure"


def _is_colorbar(ax: Any) -> bool:
    return ax.get_label() == "<colorbar>" or hasattr(ax, "_colorbar")


def _axes_name(ax: Any) -> str:
    title = ax.get_title() or ax.get_title("left") or ax.get_ylabel() or ax.get_xlabel()
    return (
        repr(title)
        if title
        else f"at {tuple(round(float(v), 2) for v in ax.get_position().bounds)}"
    )
