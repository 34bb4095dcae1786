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


def _norm(values: FloatArray) -> Any:
    from matplotlib.colors import SymLogNorm

    m = float(np.nanmax(np.abs(values))) if np.isfinite(values).any() else 1.0
    m = m if m > 0.0 else 1.0
    return SymLogNorm(linthresh=1e-2 * m, vmin=-m, vmax=m, base=10)


def _edges(x: FloatArray) -> FloatArray:
    if x.size == 1:
        return np.array([x[0] - 1.0, x[0] + 1.0])
    mid = 0.5 * (x[1:] + x[:-1])
    return np.concatenate([[2 * x[0] - mid[0]], mid, [2 * x[-1] - mid[-1]]])


def draw_map(res: ScreenResult, ax: Any, *, rail: int = 0, overlay: Overlay | None = None) -> Any:
    """Growth map of ``rail`` (see :meth:`ScreenResult.plot`)."""
    from railcorr import plotting

    ax = plotting.axes(ax, figsize=(8.0, 5.5))
    g = res.growth_rate[:, rail, :]
    vals = (
        res.growth_rate
        if overlay is None
        else np.concatenate([res.growth_rate.ravel(), overlay.growth_rate])
    )
    norm = _norm(vals)
    mesh = ax.pcolormesh(
        _edges(res.speed_kmh), res.band_edges_m, g.T, cmap="RdBu_r", norm=norm, shading="flat"
    )
    ax.set_yscale("log")
    ax.figure.colorbar(mesh, ax=ax, label="growth rate γ per passage (red: grows)")
    v = np.linspace(res.speed_kmh.min(), res.speed_kmh.max(), 200)
    if v[-1] == v[0]:
        v = np.array([v[0] - 1.0, v[0] + 1.0])
    lo, hi = float(res.band_edges_m[0]), float(res.band_edges_m[-1])
    L = res.lines

    def curve(f_Hz: float, label: str, **kw: Any) -> None:
        lam = v / 3.6 / f_Hz
        ok = (lam >= lo) & (lam <= hi)
        if not ok.any():
            return
        ax.plot(v[ok], lam[ok], lw=0.9, **kw)
        i = int(np.flatnonzero(ok)[-1])
        ax.annotate(
            label, (v[i], lam[i]), fontsize=7, ha="right", va="bottom", color=kw.get("color")
        )

    d = L.get("sleeper_spacing_m")
    if d:
        for n in (1, 2, 3):
            if lo <= d / n <= hi:
                ax.axhline(d / n, color="k", lw=0.8, ls=":")
                ax.annotate(
                    "f_sp" if n == 1 else f"{n} f_sp",
                    (v[0], d / n),
                    fontsize=7,
                    va="bottom",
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
    for c in L.get("campbell_crossings", []):
        curve(
            c["f_Hz"], f"{c['label'].split(' ')[0]} {c['f_Hz']:.0f} Hz", color="tab:green", ls="--"
        )
        if lo <= c["wavelength_m"] <= hi:
            ax.plot([c["speed_kmh"]], [c["wavelength_m"]], "o", mfc="none", mec="tab:green", ms=7)
    if "corrugation_wavelength_m" in L:
        ax.axhline(L["corrugation_wavelength_m"], color="tab:orange", lw=0.6, ls="-")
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
            ax.legend(loc="lower right", fontsize=7)
    ax.set_ylim(lo, hi)
    ax.set_xlabel("speed V [km/h]")
    ax.set_ylabel("wavelength λ [m]")
    ax.set_title(
        f"{RAIL_NAMES[rail]}: linear screen, {res.case.contact.model}, "
        f"{res.case.vehicle.wheelset} wheelset",
        fontsize=9,
    )
    return ax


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


def write_set(res: ScreenResult, path: Path, *, overlay: Overlay | None = None) -> list[Path]:
    """The figure set of :meth:`ScreenResult.plot_set`."""
    from railcorr import plotting
    from railcorr.screening.model import WEAR_TERMS

    out = []
    fig, axs = plotting.figure(1, 2, figsize=(14.0, 5.5))
    for r in (0, 1):
        draw_map(res, axs[0, r], rail=r, overlay=overlay)
    out.append(plotting.save_png(fig, path))
    stem = path.with_suffix("")
    lam = res.band_centre_m
    # γ and phase against wavelength at a few speeds
    fig, axs = plotting.figure(2, 2, figsize=(12.0, 7.5), sharex=True)
    for iv in _speed_choice(res):
        for r in (0, 1):
            lab = f"{res.speed_kmh[iv]:.0f} km/h"
            axs[0, r].semilogx(lam, res.growth_rate[iv, r], lw=1.0, label=lab)
            axs[1, r].semilogx(lam, res.wear_phase_deg[iv, r], ".", ms=3, label=lab)
    for r in (0, 1):
        axs[0, r].axhline(0.0, color="k", lw=0.6)
        axs[0, r].set_ylabel("γ per passage")
        axs[0, r].set_title(RAIL_NAMES[r], fontsize=9)
        axs[1, r].set_ylabel("wear phase [°] (±180 = troughs: growth)")
        axs[1, r].set_yticks([-180, -90, 0, 90, 180])
        axs[1, r].axhspan(90, 180, color="tab:red", alpha=0.08)
        axs[1, r].axhspan(-180, -90, color="tab:red", alpha=0.08)
        axs[1, r].set_xlabel("wavelength λ [m] (reversed)")
        for a in axs[:, r]:
            a.grid(True, which="both", alpha=0.3)
            a.legend(fontsize=7)
    if not axs[0, 0].xaxis_inverted():
        axs[0, 0].invert_xaxis()
    out.append(plotting.save_png(fig, f"{stem}_bands.png"))
    # every transfer function at the case's speed
    iv = _case_speed_index(res)
    rows = [
        ("contact_filter", "contact filter f"),
        ("normal_force", "ΔN/r [N/m]"),
        ("tangential_normal", "ΔF_x/ΔN"),
        ("creepage_x", "Δξ/r [1/m]"),
        ("wear", "W = ŵ/r per passage"),
        ("tangential_per_creepage", "contact T_ξ [N]"),
        ("tangential_per_normal", "contact T_N"),
        ("wear_per_normal", "contact W_N [m/N]"),
    ]
    fig, axs = plotting.figure(len(rows), 2, figsize=(12.0, 2.2 * len(rows)), sharex=True)
    for i, (key, name) in enumerate(rows):
        z = res.complex_[key][iv]
        for r, style in ((0, "-"), (1, "--")):
            axs[i, 0].loglog(lam, np.abs(z[r]), style, lw=1.0, label=RAIL_NAMES[r])
            axs[i, 1].semilogx(lam, np.degrees(np.angle(z[r])), style, lw=1.0)
        axs[i, 0].set_ylabel(f"|{name}|", fontsize=8)
        axs[i, 1].set_ylabel("phase [°]", fontsize=8)
        axs[i, 1].set_yticks([-180, -90, 0, 90, 180])
        for a in axs[i]:
            a.grid(True, which="both", alpha=0.3)
    axs[0, 0].legend(fontsize=7)
    axs[0, 0].set_title(f"transfer functions at {res.speed_kmh[iv]:.0f} km/h", fontsize=9)
    if not axs[0, 0].xaxis_inverted():
        axs[0, 0].invert_xaxis()
    axs[-1, 0].set_xlabel("wavelength λ [m] (reversed)")
    axs[-1, 1].set_xlabel("wavelength λ [m] (reversed)")
    out.append(plotting.save_png(fig, f"{stem}_transfer.png"))
    # the parts of W as phasors at the focus band
    ib = _focus_band(res, iv)
    fig, axs = plotting.figure(1, 2, figsize=(11.0, 5.0))
    for r in (0, 1):
        ax = axs[0, r]
        parts = res.wear_terms[iv, r, ib]
        total = res.complex_["wear"][iv, r, ib]
        scale = max(float(np.max(np.abs(parts))), abs(total), 1e-300)
        ax.axvspan(-1.3 * scale, 0.0, color="tab:red", alpha=0.07, label="growth (Re W < 0)")
        for j, name in enumerate(WEAR_TERMS):
            z = parts[j]
            if abs(z) < 1e-6 * scale:
                continue
            ax.annotate(
                "",
                (z.real, z.imag),
                (0.0, 0.0),
                arrowprops={"arrowstyle": "->", "color": f"C{j}", "lw": 1.5},
            )
            ax.plot([z.real], [z.imag], "o", color=f"C{j}", ms=3, label=name)
        ax.annotate(
            "", (total.real, total.imag), (0.0, 0.0), arrowprops={"arrowstyle": "->", "lw": 2.5}
        )
        ax.plot([total.real], [total.imag], "ko", ms=4, label=f"W (γ = {-total.real:.3g})")
        ax.set_xlim(-1.3 * scale, 1.3 * scale)
        ax.set_ylim(-1.3 * scale, 1.3 * scale)
        ax.set_aspect("equal")
        ax.axhline(0.0, color="k", lw=0.5)
        ax.axvline(0.0, color="k", lw=0.5)
        ax.set_xlabel("Re (wear per roughness, in phase)")
        ax.set_ylabel("Im")
        ax.set_title(
            f"{RAIL_NAMES[r]}: parts of W at {lam[ib] * 1e3:.1f} mm, {res.speed_kmh[iv]:.0f} km/h",
            fontsize=9,
        )
        ax.legend(fontsize=7, loc="upper right")
    out.append(plotting.save_png(fig, f"{stem}_terms.png"))
    return out


__all__ = ["Overlay", "draw_map", "write_set"]
del math
