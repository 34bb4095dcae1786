"""The screen's figures: the growth map with its constant-frequency curves and time-domain points,
and the band, transfer-function and wear-phasor figures of ``railcorr screen --plot``."""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from railcorr.errors import ConfigError

if TYPE_CHECKING:
    from railcorr.screening.results import ScreenResult

FloatArray = NDArray[np.float64]
RAIL_NAMES = ("rail 0 (low)", "rail 1 (high)")


@dataclass(frozen=True)
class Overlay:
    """Time-domain growth rates to draw on the map: one point per (speed, rail, band)."""

    speed_kmh: FloatArray
    wavelength_m: FloatArray
    rail: NDArray[np.int64]
    growth_rate: FloatArray
    source: str

    @classmethod
    def read(cls, paths: list[str] | tuple[str, ...]) -> Overlay:
        """Points from sweep files (``growth_rate`` over speed_kmh, …, rail, band; with seeds
        their ``growth_rate_mean``) and run files (``growth_rate`` over rail, band at the
        case's speed); NaN bands (a sinusoid's empty bands) are left out."""
        sp, lam, rail, g = [], [], [], []
        for p in paths:
            s, l_, r, gg = _points(p)
            sp.append(s)
            lam.append(l_)
            rail.append(r)
            g.append(gg)
        return cls(
            np.concatenate(sp),
            np.concatenate(lam),
            np.concatenate(rail).astype(np.int64),
            np.concatenate(g),
            ", ".join(Path(p).name for p in paths),
        )


def _points(path: str) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    from railcorr.interaction.results import open_dataset

    ds = open_dataset(path, ("growth_rate", "band_centre_wavelength_m"))
    var = ds["growth_rate_mean"] if "growth_rate_mean" in ds else ds["growth_rate"]
    extra = [d for d in var.dims if d not in ("speed_kmh", "rail", "band")]
    for d in extra:
        if var.sizes[d] == 1:
            var = var.isel({d: 0})
        elif d == "seed":
            var = var.mean("seed")
        else:
            raise ConfigError(
                "--overlay",
                f"{path}: the sweep varies {d!r} ({var.sizes[d]} values) besides the speed; "
                "a growth map has one value per speed and band",
            )
    if "speed_kmh" in var.dims:
        var = var.transpose("speed_kmh", "rail", "band")
        speeds = np.asarray(var["speed_kmh"].values, dtype=float)
        vals = np.asarray(var.values, dtype=float)
    else:
        cfg = tomllib.loads(ds.attrs["config_toml"])
        speeds = np.array([float(cfg["vehicle"]["speed_kmh"])])
        vals = np.asarray(var.transpose("rail", "band").values, dtype=float)[None]
    lam = np.asarray(ds["band_centre_wavelength_m"].values, dtype=float)
    S, R, B = np.meshgrid(np.arange(speeds.size), np.arange(2), np.arange(lam.size), indexing="ij")
    ok = np.isfinite(vals)
    return speeds[S[ok]], lam[B[ok]], R[ok].astype(float), vals[ok]


def _nice_max(values: FloatArray) -> float:
    """The largest finite magnitude of ``values`` rounded up to 1, 2 or 5 × 10ⁿ (1 if none)."""
    v = np.abs(values[np.isfinite(values)])
    m = float(v.max()) if v.size else 0.0
    if m <= 0.0:
        return 1.0
    e = math.floor(math.log10(m))
    for k in (1.0, 2.0, 5.0, 10.0):
        if m <= k * 10.0**e * (1.0 + 1e-9):
            return k * 10.0**e
    return 10.0 ** (e + 1)


def _scaled_text(v: float) -> str:
    """−2.02×10⁻⁶: a value in text, three significant digits (0 and non-finite plain)."""
    if v == 0.0 or not math.isfinite(v):
        return f"{v:g}"
    e = math.floor(math.log10(abs(v)))
    sup = str(e).translate(str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹"))
    text = f"{v / 10.0**e:.3g}" if e else f"{v:.3g}"
    return (f"{text}×10{sup}" if e else text).replace("-", "−")


def _norm(m: float) -> Any:
    """Symmetric-log colours from −m to m: zero white, two decades of linear range each side."""
    from matplotlib.colors import SymLogNorm

    return SymLogNorm(linthresh=1e-2 * m, vmin=-m, vmax=m, base=10)


def _edges(x: FloatArray) -> FloatArray:
    if x.size == 1:
        return np.array([x[0] - 1.0, x[0] + 1.0])
    mid = 0.5 * (x[1:] + x[:-1])
    return np.concatenate([[2 * x[0] - mid[0]], mid, [2 * x[-1] - mid[-1]]])


def _map_scale(res: ScreenResult, overlay: Overlay | None) -> float:
    vals = (
        res.growth_rate.ravel()
        if overlay is None
        else np.concatenate([res.growth_rate.ravel(), overlay.growth_rate])
    )
    return _nice_max(np.asarray(vals, dtype=float))


def _colorbar(fig: Any, mesh: Any, axs: Any, m: float) -> Any:
    """The map's colour bar in γ [10⁻ⁿ per passage], ticks at 0, ±m/100, ±m/10, ±m."""
    from railcorr import plotting

    cb = fig.colorbar(mesh, ax=axs)
    cb.set_ticks([s * m * k for s in (-1.0, 1.0) for k in (1.0, 0.1, 0.01)] + [0.0])
    cb.minorticks_off()
    plotting.scaled_axis(
        cb.ax, "y", quantity="growth rate γ (red: grows)", unit="per passage", values=[m]
    )
    cb.ax.tick_params(labelsize=plotting.FONT["tick"])
    return cb


def _map_axes(res: ScreenResult, ax: Any, rail: int, overlay: Overlay | None, m: float) -> Any:
    """Draw one rail's map on ``ax`` (colours normed to ±m); returns the mesh."""
    from railcorr import plotting

    C = plotting.COLOURS
    norm = _norm(m)
    mesh = ax.pcolormesh(
        _edges(res.speed_kmh),
        res.band_edges_m,
        res.growth_rate[:, rail, :].T,
        cmap="RdBu_r",
        norm=norm,
        shading="flat",
    )
    v = np.linspace(res.speed_kmh.min(), res.speed_kmh.max(), 200)
    if v[-1] == v[0]:
        v = np.array([v[0] - 1.0, v[0] + 1.0])
    lo, hi = float(res.band_edges_m[0]), float(res.band_edges_m[-1])
    L = res.lines

    def curve(f_Hz: float, label: str, **kw: Any) -> None:
        lam = v / 3.6 / f_Hz
        ok = (lam >= lo) & (lam <= hi)
        if ok.any():
            ax.plot(v[ok], lam[ok], lw=1.0, label=label, **kw)

    d = L.get("sleeper_spacing_m")
    if d:
        shown = [n for n in (1, 2, 3) if lo <= d / n <= hi]
        for j, n in enumerate(shown):
            ax.axhline(
                d / n,
                color="k",
                lw=0.8,
                ls=":",
                label=f"λ = d/n, n = {', '.join(map(str, shown))} (d = {d * 1e3:.0f} mm)"
                if j == 0
                else None,
            )
    if L.get("pinned_pinned_Hz"):
        curve(
            L["pinned_pinned_Hz"],
            f"pinned–pinned {L['pinned_pinned_Hz']:.0f} Hz",
            color="k",
            ls="--",
        )
    if L.get("sleeper_Hz"):
        curve(L["sleeper_Hz"], f"sleeper {L['sleeper_Hz']:.0f} Hz", color="0.35", ls="-.")
    colours = (C["green"], C["purple"], C["orange"], C["sky"], C["vermillion"], C["blue"])
    for j, c in enumerate(L.get("campbell_crossings", [])):
        col = colours[j % len(colours)]
        curve(c["f_Hz"], f"{c['label']}: {c['f_Hz']:.0f} Hz", color=col, ls=(0, (5, 2)))
        if lo <= c["wavelength_m"] <= hi:
            ax.plot([c["speed_kmh"]], [c["wavelength_m"]], "o", mfc="none", mec=col, ms=7)
    lam_c = L.get("corrugation_wavelength_m")
    if lam_c and lo <= lam_c <= hi:
        ax.axhline(
            lam_c, color=C["orange"], lw=1.0, ls="-", label=f"corrugation λ {lam_c * 1e3:.0f} mm"
        )
    if overlay is not None:
        sel = overlay.rail == rail
        if sel.any():
            ax.scatter(
                overlay.speed_kmh[sel],
                overlay.wavelength_m[sel],
                c=overlay.growth_rate[sel],
                cmap="RdBu_r",
                norm=norm,
                s=28,
                edgecolors="k",
                linewidths=0.7,
                label=f"time domain ({overlay.source})",
                zorder=5,
            )
    ax.set_ylim(lo, hi)
    ax.set_xlim(float(_edges(res.speed_kmh)[0]), float(_edges(res.speed_kmh)[-1]))
    plotting.wavelength_axis(ax, "y")
    ax.set_xlabel("speed V [km/h]")
    return mesh


def _case_title(res: ScreenResult) -> str:
    return f"linear screen, {res.case.contact.model}, {res.case.vehicle.wheelset} wheelset"


def draw_map(res: ScreenResult, ax: Any, *, rail: int = 0, overlay: Overlay | None = None) -> Any:
    """Growth map of ``rail`` (see :meth:`ScreenResult.plot`), with its colour bar and a key of
    the constant-frequency curves below it; returns the axes."""
    from railcorr import plotting

    ax = plotting.axes(ax, figsize=(8.0, 6.5))
    m = _map_scale(res, overlay)
    mesh = _map_axes(res, ax, rail, overlay, m)
    _colorbar(ax.figure, mesh, ax, m)
    ax.set_title(f"{RAIL_NAMES[rail]}: {_case_title(res)}", fontsize=plotting.FONT["title"])
    if ax.get_legend_handles_labels()[1]:
        plotting.add_key(ax, series_from=ax, where="below", ncols=2)
    return ax


def _map_figure(res: ScreenResult, overlay: Overlay | None) -> Any:
    from railcorr import plotting

    fig, axs = plotting.figure(1, 2, figsize=(13.0, 6.5), sharey=True)
    m = _map_scale(res, overlay)
    mesh = None
    for r in (0, 1):
        mesh = _map_axes(res, axs[0, r], r, overlay, m)
        axs[0, r].set_title(RAIL_NAMES[r], fontsize=plotting.FONT["title"])
    axs[0, 1].set_ylabel("")
    _colorbar(fig, mesh, axs[0, :], m)
    fig.suptitle(_case_title(res), fontsize=plotting.FONT["title"])
    if axs[0, 0].get_legend_handles_labels()[1] or axs[0, 1].get_legend_handles_labels()[1]:
        plotting.add_key(fig, series_from=[axs[0, 0], axs[0, 1]], where="below", ncols=3)
    return fig


def _speed_choice(res: ScreenResult, k: int = 4) -> list[int]:
    idx = np.unique(np.linspace(0, res.speed_kmh.size - 1, min(k, res.speed_kmh.size)).round())
    return [int(i) for i in idx]


def _case_speed_index(res: ScreenResult) -> int:
    return int(np.argmin(np.abs(res.speed_kmh - res.case.vehicle.speed_kmh)))


def _focus_band(res: ScreenResult, iv: int) -> int:
    """The band of the case's corrugation, else the band growing fastest on rail 0."""
    lam = res.lines.get("corrugation_wavelength_m")
    if lam:
        return int(np.argmin(np.abs(np.log(res.band_centre_m / lam))))
    g = res.growth_rate[iv, 0]
    return int(np.nanargmax(g)) if np.isfinite(g).any() else 0


def _phase_axis(ax: Any) -> None:
    ax.set_ylim(-180.0, 180.0)
    ax.set_yticks([-180, -90, 0, 90, 180])


def _bands_figure(res: ScreenResult) -> Any:
    from railcorr import plotting

    lam = res.band_centre_m
    fig, axs = plotting.figure(2, 2, figsize=(12.0, 7.5), sharex=True)
    for iv in _speed_choice(res):
        lab = f"{res.speed_kmh[iv]:.0f} km/h"
        for r in (0, 1):
            g = res.growth_rate[iv, r]
            axs[0, r].plot(lam, g, lw=1.2, label=lab, **plotting.series_markers(g))
            axs[1, r].plot(lam, res.wear_phase_deg[iv, r], ".", ms=3, label=lab)
    for r in (0, 1):
        axs[0, r].axhline(0.0, color="k", lw=0.6)
        plotting.scaled_axis(
            axs[0, r], "y", quantity="growth rate γ", unit="per passage", values=res.growth_rate
        )
        axs[0, r].set_title(RAIL_NAMES[r], fontsize=plotting.FONT["title"])
        axs[1, r].set_ylabel("wear phase [°] (±180: wear in troughs)")
        _phase_axis(axs[1, r])
        axs[1, r].axhspan(90, 180, color=plotting.COLOURS["vermillion"], alpha=0.08)
        axs[1, r].axhspan(-180, -90, color=plotting.COLOURS["vermillion"], alpha=0.08)
        plotting.wavelength_axis(axs[0, r], label=None)
        plotting.wavelength_axis(axs[1, r])
        for a in axs[:, r]:
            a.grid(True, which="both", alpha=0.3)
    if len(lam):
        axs[0, 0].set_xlim(float(res.band_edges_m[-1]), float(res.band_edges_m[0]))
    plotting.add_key(fig, series_from=axs[0, 0], title="speed")
    fig.suptitle(
        f"growth rate and wear phase per band: {_case_title(res)}", fontsize=plotting.FONT["title"]
    )
    return fig


#: The transfer-function figures: file suffix → (title, [(COMPLEX key, axis label)]), each a
#: row of magnitude panels over a row of phase panels.
TRANSFER_FIGURES: dict[str, tuple[str, tuple[tuple[str, str], ...]]] = {
    "transfer": (
        "the track–wheel loop's response to roughness",
        (
            ("contact_filter", "contact filter |f|"),
            ("normal_force", "|ΔN/r| [N/m]"),
            ("force_x", "|ΔF_x/r| [N/m]"),
        ),
    ),
    "transfer_creep": (
        "creep and wear",
        (
            ("tangential_normal", "|ΔF_x/ΔN|"),
            ("creepage_x", "|Δξ/r| [1/m]"),
            ("wear", "|W| = |ŵ/r| per passage"),
        ),
    ),
    "transfer_contact": (
        "the non-steady contact",
        (
            ("tangential_per_normal", "|T_N|"),
            ("tangential_per_creepage", "|T_ξ| [N]"),
            ("normal_stiffness", "|dN/dδ| [N/m]"),
        ),
    ),
    "transfer_contact_wear": (
        "the contact's wear",
        (
            ("wear_per_normal", "|W_N| [m/N]"),
            ("wear_per_creepage", "|W_ξ| [m]"),
        ),
    ),
}


def _transfer_figure(
    res: ScreenResult, iv: int, title: str, rows: tuple[tuple[str, str], ...]
) -> Any:
    from railcorr import plotting

    lam = res.band_centre_m
    n = len(rows)
    fig, axs = plotting.figure(2, n, figsize=(4.2 * n + 1.8, 6.5), sharex=True)
    for j, (key, name) in enumerate(rows):
        z = res.complex_[key][iv]
        for r in (0, 1):
            st = plotting.rail_style(r, lam.size)
            axs[0, j].plot(lam, np.abs(z[r]), **st)
            axs[1, j].plot(lam, np.degrees(np.angle(z[r])), **st)
        plotting.log_axis(axs[0, j], "y", label=name)
        axs[1, j].set_ylabel("phase [°]")
        _phase_axis(axs[1, j])
        plotting.wavelength_axis(axs[0, j], label=None)
        plotting.wavelength_axis(axs[1, j])
        for a in axs[:, j]:
            a.grid(True, which="both", alpha=0.3)
    if len(lam):
        axs[0, 0].set_xlim(float(res.band_edges_m[-1]), float(res.band_edges_m[0]))
    plotting.add_key(fig, series_from=axs[0, 0])
    fig.suptitle(f"{title} at {res.speed_kmh[iv]:.0f} km/h", fontsize=plotting.FONT["title"])
    return fig


def _terms_figure(res: ScreenResult, iv: int) -> Any:
    from railcorr import plotting
    from railcorr.screening.model import WEAR_TERMS

    ib = _focus_band(res, iv)
    fig, axs = plotting.figure(1, 2, figsize=(12.0, 5.5))
    for r in (0, 1):
        ax = axs[0, r]
        parts = res.wear_terms[iv, r, ib]
        total = res.complex_["wear"][iv, r, ib]
        # each rail on its own scale: the parts' directions are what the figure shows
        lim = 1.3 * max(float(np.max(np.abs(parts))), abs(total), 1e-300)
        ax.axvspan(
            -lim, 0.0, color=plotting.COLOURS["vermillion"], alpha=0.07, label="growth (Re W < 0)"
        )
        for j, name in enumerate(WEAR_TERMS):
            z = parts[j]
            col = plotting.CYCLE[j % len(plotting.CYCLE)]
            ax.annotate(
                "",
                (z.real, z.imag),
                (0.0, 0.0),
                arrowprops={"arrowstyle": "->", "color": col, "lw": 1.5},
            )
            ax.plot([z.real], [z.imag], "o", color=col, ms=3, label=name)
        ax.annotate(
            "", (total.real, total.imag), (0.0, 0.0), arrowprops={"arrowstyle": "->", "lw": 2.5}
        )
        ax.plot([total.real], [total.imag], "ko", ms=4, label="W (their sum)")
        ax.set_xlim(-lim, lim)
        ax.set_ylim(-lim, lim)
        ax.set_aspect("equal")
        ax.axhline(0.0, color="k", lw=0.5)
        ax.axvline(0.0, color="k", lw=0.5)
        e = plotting.scaled_axis(ax, "x", quantity="Re W (in phase with roughness)", values=[lim])
        plotting.scaled_axis(ax, "y", quantity="Im W", exponent=e)
        ax.set_title(
            f"{RAIL_NAMES[r]}: γ = {_scaled_text(float(res.growth_rate[iv, r, ib]))} per passage",
            fontsize=plotting.FONT["title"],
        )
        ax.grid(True, alpha=0.3)
    plotting.add_key(fig, series_from=axs[0, 0], title="parts of W")
    fig.suptitle(
        f"the parts of W at λ = {res.band_centre_m[ib] * 1e3:.1f} mm, {res.speed_kmh[iv]:.0f} km/h",
        fontsize=plotting.FONT["title"],
    )
    return fig


def figure_set(res: ScreenResult, *, overlay: Overlay | None = None) -> dict[str, Any]:
    """The figures of :meth:`ScreenResult.plot_set`, unsaved, by file suffix: ``map`` (both
    rails' growth maps), ``bands`` (γ and wear phase against wavelength at a few speeds),
    ``transfer_*`` (every transfer function at the case's speed, :data:`TRANSFER_FIGURES`) and
    ``terms`` (the parts of W as phasors)."""
    iv = _case_speed_index(res)
    figs: dict[str, Any] = {"map": _map_figure(res, overlay), "bands": _bands_figure(res)}
    for name, (title, rows) in TRANSFER_FIGURES.items():
        figs[name] = _transfer_figure(res, iv, title, rows)
    figs["terms"] = _terms_figure(res, iv)
    return figs


def write_set(res: ScreenResult, path: Path, *, overlay: Overlay | None = None) -> list[Path]:
    """Write :func:`figure_set` as ``FILE.png`` (the map) and ``FILE_<name>.png``, each with an
    SVG beside it (:func:`railcorr.plotting.save_figure`); returns the paths written."""
    from railcorr import plotting

    path = Path(path)
    stem = path.with_suffix("")
    out: list[Path] = []
    for name, fig in figure_set(res, overlay=overlay).items():
        target = path if name == "map" else Path(f"{stem}_{name}{path.suffix or '.png'}")
        out.extend(plotting.save_figure(fig, target))
    return out


__all__ = ["TRANSFER_FIGURES", "Overlay", "draw_map", "figure_set", "write_set"]
