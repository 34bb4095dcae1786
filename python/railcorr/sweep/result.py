"""The result of a sweep: growth rates over the grid, the seed statistics, the sweep file.

``SWEEP.nc`` (:meth:`SweepResult.to_xarray`; NetCDF-4 via h5netcdf, written atomically):

* ``growth_rate``, ``wear_ratio`` over (``speed_kmh``, one dimension per ``--set`` key named
  by the key, [``seed``,] ``rail``, ``band``), coordinate ``band_centre_wavelength_m`` (band);
  NaN at a failed point and in bands without initial content (as in a RUN file);
* with seeds: ``growth_rate_mean``, ``growth_rate_p05``, ``growth_rate_p95`` over the seeds
  (linear-interpolated percentiles of the points that succeeded; ``seeds_ok`` counts them);
* per point: ``status`` ("ok"/"failed"), ``error`` (the message, "" when ok),
  ``wall_time_s``, ``point_file`` (the point's RUN file, relative to the sweep file);
* ``line_*`` over ``line``: the growth map's characteristic lines
  (:mod:`railcorr.sweep.lines`) per panel (``line_panel``: the flat index over the ``--set``
  dimensions of the case they were computed for);
* attributes ``config_toml`` (the base case), ``railcorr_version``, ``sweep`` (the grid as JSON,
  :meth:`SweepGrid.to_dict`, with the grid as given), ``versions``, ``points_dir``,
  ``wall_time_s``.
"""

from __future__ import annotations

import json
import math
import tomllib
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from railcorr._io import versions
from railcorr.case import Case
from railcorr.errors import ConfigError
from railcorr.sweep.grid import SEED_DIM, SPEED_DIM, SweepGrid
from railcorr.sweep.lines import CharacteristicLine

FloatArray = NDArray[np.float64]
SWEEP_FORMAT = "railcorr.Sweep/1"
#: Percentiles of the seed ensemble stored with the mean.
PERCENTILES = (5.0, 95.0)


def points_dir(out: str | Path) -> Path:
    """Where the points of the sweep writing ``out`` live: ``SWEEP.nc`` -> ``SWEEP.points/``."""
    p = Path(out)
    return p.with_name(p.stem + ".points")


def _coord(values: tuple[Any, ...]) -> np.ndarray:
    """A dimension's coordinate: numbers as numbers, anything else as its text."""
    if all(isinstance(x, int | float) and not isinstance(x, bool) for x in values):
        if all(isinstance(x, int) for x in values):
            return np.array(values, dtype=np.int64)
        return np.array(values, dtype=np.float64)
    return np.array([x if isinstance(x, str) else json.dumps(x) for x in values], dtype=str)


@dataclass(frozen=True, eq=False)
class SweepResult:
    """A finished sweep (module docstring): arrays over ``grid.shape`` + (rail, band)."""

    case: Case
    grid: SweepGrid
    band_centre_m: FloatArray  # (bands,)
    growth_rate: FloatArray  # (*grid.shape, 2, bands)
    wear_ratio: FloatArray
    status: NDArray[np.str_]  # grid.shape
    error: NDArray[np.str_]
    wall_time_s: FloatArray  # grid.shape, per point
    point_file: NDArray[np.str_]
    lines: tuple[tuple[int, CharacteristicLine], ...] = ()  # (panel, line)
    total_wall_time_s: float = math.nan
    points_dir: str = ""

    # ------------------------------------------------------------------ derived
    @property
    def has_seeds(self) -> bool:
        return self.grid.seeds is not None

    @property
    def n_failed(self) -> int:
        return int(np.count_nonzero(self.status != "ok"))

    def _seed_stats(self) -> dict[str, FloatArray]:
        """Mean and percentiles of the growth rate over the seeds (the NaN of failed points left
        out); empty without seeds."""
        if not self.has_seeds:
            return {}
        axis = len(self.grid.dims) - 1
        g = self.growth_rate
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN bands stay NaN
            mean = np.nanmean(g, axis=axis)
            p05, p95 = np.nanpercentile(g, PERCENTILES, axis=axis)
        return {"growth_rate_mean": mean, "growth_rate_p05": p05, "growth_rate_p95": p95}

    @property
    def growth_rate_mean(self) -> FloatArray | None:
        return self._seed_stats().get("growth_rate_mean")

    def panels(self) -> list[tuple[int, dict[str, Any]]]:
        """The combinations of the ``--set`` values (one map each): (flat index, values)."""
        import itertools

        keys = [k for k, _ in self.grid.sets]
        vals = [v for _, v in self.grid.sets]
        combos = list(itertools.product(*vals)) if keys else [()]
        return [(i, dict(zip(keys, c, strict=True))) for i, c in enumerate(combos)]

    def map_of(
        self, panel: int, rail: int
    ) -> tuple[FloatArray, FloatArray | None, FloatArray | None]:
        """The growth map (speed, band) of one panel and rail: the growth rate (the seed mean
        with seeds) and the seed percentiles p05, p95 (None without seeds)."""
        set_shape = self.grid.shape[1 : 1 + len(self.grid.sets)]
        sub: tuple[int, ...] = (
            tuple(int(i) for i in np.unravel_index(panel, set_shape)) if set_shape else ()
        )
        sel: tuple[Any, ...] = (slice(None), *sub, rail)
        stats = self._seed_stats()
        if stats:
            return (
                stats["growth_rate_mean"][sel],
                stats["growth_rate_p05"][sel],
                stats["growth_rate_p95"][sel],
            )
        return self.growth_rate[sel], None, None

    # ------------------------------------------------------------------ summary
    def to_dict(self) -> dict[str, Any]:
        """The ``railcorr sweep --json`` object: the grid, every point's status, and per rail the
        band of largest growth (of the seed mean, with seeds)."""
        pts = []
        for ix in self.grid.indices():
            pts.append(
                {
                    "name": str(self.point_file[ix]).rsplit("/", 1)[-1].removesuffix(".nc"),
                    "index": list(ix),
                    "values": self.grid.values(ix),
                    "status": str(self.status[ix]),
                    "error": str(self.error[ix]),
                    "wall_time_s": float(self.wall_time_s[ix]),
                }
            )
        stats = self._seed_stats()
        field = stats.get("growth_rate_mean", self.growth_rate)
        point_dims = [d for d in self.grid.dims if d != SEED_DIM or not stats]
        rails = []
        for r in (0, 1):
            g = field[..., r, :]
            entry: dict[str, Any] = {"rail": r, "largest_growth": None}
            if np.isfinite(g).any():
                at = np.unravel_index(int(np.nanargmax(g)), g.shape)
                *pix, b = at
                lam = float(self.band_centre_m[b])
                best: dict[str, Any] = {
                    "growth_rate": float(g[at]),
                    "band_centre_wavelength_m": lam,
                }
                coords = dict(zip(self.grid.dims, self.grid.coords, strict=True))
                for d, i in zip(point_dims, pix, strict=True):
                    best[d] = coords[d][i]
                best["band_centre_frequency_Hz"] = best[SPEED_DIM] / 3.6 / lam
                if stats:
                    best["growth_rate_p05"] = float(stats["growth_rate_p05"][..., r, :][at])
                    best["growth_rate_p95"] = float(stats["growth_rate_p95"][..., r, :][at])
                entry["largest_growth"] = best
            rails.append(entry)
        return {
            "grid": self.grid.to_dict(),
            "points": pts,
            "points_ok": int(self.status.size - self.n_failed),
            "points_failed": self.n_failed,
            "rails": rails,
            "wall_time_s": self.total_wall_time_s,
            "points_dir": self.points_dir,
        }

    # ------------------------------------------------------------------ the file
    def to_xarray(self) -> Any:
        import xarray as xr

        from railcorr import __version__

        dims = list(self.grid.dims)
        coords: dict[str, Any] = {
            d: (d, _coord(c), {"units": "km/h"} if d == SPEED_DIM else {})
            for d, c in zip(dims, self.grid.coords, strict=True)
        }
        coords["rail"] = ("rail", np.array([0, 1]))
        coords["band"] = ("band", np.arange(self.band_centre_m.size))
        coords["band_centre_wavelength_m"] = ("band", self.band_centre_m, {"units": "m"})
        full = (*dims, "rail", "band")
        data: dict[str, Any] = {
            "growth_rate": (
                full,
                self.growth_rate,
                {
                    "units": "1",
                    "long_name": "global corrugation growth rate per real passage (eq 21)",
                },
            ),
            "wear_ratio": (
                full,
                self.wear_ratio,
                {"units": "1", "long_name": "wear depth amplitude / initial roughness amplitude"},
            ),
            "status": (dims, self.status, {"long_name": "ok or failed"}),
            "error": (dims, self.error, {"long_name": "the failed point's error"}),
            "wall_time_s": (dims, self.wall_time_s, {"units": "s"}),
            "point_file": (dims, self.point_file, {"long_name": "the point's run file"}),
        }
        stats = self._seed_stats()
        if stats:
            no_seed = tuple(d for d in full if d != SEED_DIM)
            for name, arr in stats.items():
                what = name.removeprefix("growth_rate_")
                data[name] = (
                    no_seed,
                    arr,
                    {"units": "1", "long_name": f"growth rate, {what} over the seeds"},
                )
            ok = np.sum(self.status == "ok", axis=len(dims) - 1)
            data["seeds_ok"] = (
                tuple(dims[:-1]),
                ok.astype(np.int64),
                {"long_name": "seeds that ran"},
            )
        if self.lines:
            panel, lines = zip(*self.lines, strict=True)
            data.update(
                line_label=(("line",), np.array([ln.label for ln in lines], dtype=str)),
                line_kind=(("line",), np.array([ln.kind for ln in lines], dtype=str)),
                line_frequency_Hz=(("line",), np.array([ln.f_Hz for ln in lines]), {"units": "Hz"}),
                line_wavelength_m=(
                    ("line",),
                    np.array([ln.wavelength_m for ln in lines]),
                    {"units": "m"},
                ),
                line_speed_kmh=(
                    ("line",),
                    np.array([ln.speed_kmh for ln in lines]),
                    {"units": "km/h"},
                ),
                line_panel=(("line",), np.array(panel, dtype=np.int64)),
            )
        return xr.Dataset(
            data,
            coords=coords,
            attrs={
                "format": SWEEP_FORMAT,
                "config_toml": self.case.to_toml(),
                "railcorr_version": __version__,
                "sweep": json.dumps(self.grid.to_dict()),
                "versions": "; ".join(f"{k} {val}" for k, val in versions().items()),
                "points_dir": self.points_dir,
                "wall_time_s": self.total_wall_time_s,
                "rail_0": "low rail (inner wheel)",
                "rail_1": "high rail (outer wheel)",
            },
        )

    def save(self, path: str | Path) -> Path:
        """Write the sweep file (NetCDF-4, h5netcdf), atomically."""
        from railcorr.interaction.results import write_netcdf_atomic

        return write_netcdf_atomic(self.to_xarray(), path)

    @classmethod
    def load(cls, path: str | Path) -> SweepResult:
        """Read a sweep file written by :meth:`save` (a foreign file is a named error)."""
        from railcorr.interaction.results import open_dataset

        ds = open_dataset(path, ("growth_rate", "wear_ratio", "status"))
        a = ds.attrs
        if a.get("format") != SWEEP_FORMAT:
            raise ConfigError(str(path), f"not a railcorr sweep file (format {a.get('format')!r})")
        try:
            g = json.loads(a["sweep"])
            grid = SweepGrid(
                tuple(g["speed_kmh"]),
                tuple((k, tuple(v)) for k, v in g["set"].items()),
                None if g["seeds"] is None else tuple(g["seeds"]),
                given=g.get("given", {}),
            )
            case = Case.from_dict(tomllib.loads(a["config_toml"]))
        except (KeyError, TypeError, ValueError) as exc:
            if isinstance(exc, ConfigError):
                raise
            raise ConfigError(str(path), f"corrupt sweep file: {exc!r}") from None
        lines: list[tuple[int, CharacteristicLine]] = []
        if "line_label" in ds:
            for i in range(ds.sizes["line"]):
                lines.append(
                    (
                        int(ds["line_panel"].values[i]),
                        CharacteristicLine(
                            str(ds["line_label"].values[i]),
                            str(ds["line_kind"].values[i]),
                            f_Hz=float(ds["line_frequency_Hz"].values[i]),
                            wavelength_m=float(ds["line_wavelength_m"].values[i]),
                            speed_kmh=float(ds["line_speed_kmh"].values[i]),
                        ),
                    )
                )
        order = (*grid.dims, "rail", "band")
        return cls(
            case=case,
            grid=grid,
            band_centre_m=ds["band_centre_wavelength_m"].values,
            growth_rate=ds["growth_rate"].transpose(*order).values,
            wear_ratio=ds["wear_ratio"].transpose(*order).values,
            status=ds["status"].values.astype(str),
            error=ds["error"].values.astype(str),
            wall_time_s=ds["wall_time_s"].values,
            point_file=ds["point_file"].values.astype(str),
            lines=tuple(lines),
            total_wall_time_s=float(a.get("wall_time_s", math.nan)),
            points_dir=str(a.get("points_dir", "")),
        )

    # ------------------------------------------------------------------ the figure
    def plot(self, ax: Any = None, *, rail: int | None = None) -> Any:
        """The growth maps (:func:`railcorr.sweep.plot.draw_growth_map`): with ``ax=None`` a new
        figure, one map per rail (columns) and per combination of the ``--set`` values (rows),
        returned as a 2-D array of axes; with one ``ax``, the map of ``rail`` (default 0) of the
        first combination, returning ``ax``."""
        from railcorr.sweep.plot import draw_growth_map

        if ax is not None:
            draw_growth_map(ax, self, 0 if rail is None else rail, 0)
            return ax
        from railcorr.plotting import figure

        panels = self.panels()
        rails = (0, 1) if rail is None else (rail,)
        _, axs = figure(
            len(panels), len(rails), figsize=(6.4 * len(rails) + 0.6, 4.4 * len(panels))
        )
        for i, (p, _) in enumerate(panels):
            for j, r in enumerate(rails):
                draw_growth_map(axs[i, j], self, r, p)
        return axs


def assemble(
    case: Case,
    grid: SweepGrid,
    outcomes: dict[tuple[int, ...], Any],
    *,
    out: str | Path,
    lines: tuple[tuple[int, CharacteristicLine], ...] = (),
    total_wall_time_s: float = math.nan,
) -> SweepResult:
    """The sweep's arrays from its points' outcomes, placed by grid index (never by completion
    order: the arrays do not depend on who ran the points nor when they finished). Bands are
    the union of the points' bands (points with another track length or rail spacing have
    another band range of the same 1/24-octave series; missing bands are NaN)."""
    from railcorr.growth import growth_bands

    oks = [o for o in outcomes.values() if o.ok and o.band_centre_wavelength_m is not None]
    if oks:
        centres = np.unique(np.concatenate([o.band_centre_wavelength_m for o in oks]))
    else:
        centres = np.asarray(growth_bands(case.track.length_m, case.rail_spacing_m).centre_m)
    shape = grid.shape
    g = np.full((*shape, 2, centres.size), np.nan)
    w = np.full_like(g, np.nan)
    status = np.full(shape, "failed", dtype=object)
    error = np.full(shape, "not run", dtype=object)
    wall = np.full(shape, np.nan)
    files = np.full(shape, "", dtype=object)
    pdir = points_dir(out)
    for ix, o in outcomes.items():
        status[ix] = o.status
        error[ix] = o.error
        wall[ix] = o.wall_time_s
        files[ix] = f"{pdir.name}/{o.run_file.name}"
        if o.ok and o.growth_rate is not None:
            at = np.searchsorted(centres, o.band_centre_wavelength_m)
            g[ix][:, at] = o.growth_rate
            w[ix][:, at] = o.wear_ratio
    return SweepResult(
        case=case,
        grid=grid,
        band_centre_m=centres,
        growth_rate=g,
        wear_ratio=w,
        status=status.astype(str),
        error=error.astype(str),
        wall_time_s=wall,
        point_file=files.astype(str),
        lines=lines,
        total_wall_time_s=total_wall_time_s,
        points_dir=str(pdir),
    )


__all__ = ["SweepResult", "assemble", "points_dir"]
