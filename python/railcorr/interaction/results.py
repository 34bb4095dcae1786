"""The result of one passage: time histories over the recorded lap, by rail.

:meth:`PassageResult.to_xarray` builds the passage file's dataset (a contract other tools read):
dimensions ``rail`` (0 = low, 1 = high) and ``step`` (the recorded lap); variables over
(rail, step) — ``normal_force_N``, ``force_x_N``, ``force_y_N`` (on the wheel, the contact's
sign convention), ``creepage_x``, ``creepage_y``, ``spin_per_m`` (total: mean + dynamic),
``approach_m``, ``contact_area_m2``, ``rail_deflection_m`` (down +), ``wheel_displacement_m``
(vertical displacement of the wheel's contact point, up +), ``irregularity_m`` (rail height at
the contact centre); over step ``position_m`` (contact centre along the track, [0, L));
attributes ``config_toml`` (the full resolved case), ``speed_kmh``, ``time_step_s``,
``track_length_m``, ``contact_model``, ``wheelset``, ``railcorr_version``, ``wall_time_s``,
``contact_time_s``, ``build_time_s`` (the passage's models built, once per ``Passage``),
``loop_time_s`` (the time loop's steps alone), ``lap_periodicity``. Written as NetCDF-4 with
xarray's h5netcdf engine, atomically (a failed run leaves no partial file).
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from railcorr._io import fsync_path, publish_mode, versions
from railcorr.errors import ConfigError

if TYPE_CHECKING:
    import xarray as xr

    from railcorr.case import Case

FloatArray = NDArray[np.float64]

#: Units and meaning of every recorded variable (the attributes of the passage file).
VARIABLES: dict[str, tuple[str, str]] = {
    "normal_force_N": ("N", "normal contact force on the wheel (compressive +)"),
    "force_x_N": ("N", "longitudinal creep force on the wheel (contact sign convention)"),
    "force_y_N": ("N", "lateral creep force on the wheel"),
    "creepage_x": ("1", "longitudinal creepage, mean + dynamic"),
    "creepage_y": ("1", "lateral creepage, mean + dynamic"),
    "spin_per_m": ("1/m", "spin creepage"),
    "approach_m": ("m", "rigid approach of wheel and rail (nominal surfaces)"),
    "contact_area_m2": ("m2", "contact area"),
    "rail_deflection_m": ("m", "rail deflection under the contact (down +)"),
    "wheel_displacement_m": ("m", "vertical displacement of the wheel's contact point (up +)"),
    "irregularity_m": ("m", "rail running-surface height at the contact centre (up +)"),
}


#: Names of the recorded variables in figures.
_PLOT_NAMES = {
    "normal_force_N": "normal force N",
    "force_x_N": "longitudinal force F_x",
    "force_y_N": "lateral force F_y",
    "creepage_x": "longitudinal creepage ξ",
    "creepage_y": "lateral creepage η",
    "spin_per_m": "spin φ",
    "approach_m": "approach δ",
    "contact_area_m2": "contact area",
    "rail_deflection_m": "rail deflection w",
    "wheel_displacement_m": "wheel displacement",
    "irregularity_m": "irregularity z",
}


#: Above this many samples a curve is drawn as its min–max envelope.
_ENVELOPE_POINTS = 4000


def _envelope(
    x: FloatArray, y: FloatArray, width: float
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Centres, minimum, mean and maximum of ``y`` over consecutive bins of ``width`` along
    ascending ``x`` (the empty bins left out)."""
    k = np.floor((x - x[0]) / width).astype(np.int64)
    starts = np.flatnonzero(np.r_[True, k[1:] != k[:-1]])
    counts = np.diff(np.r_[starts, x.size])
    mean = np.add.reduceat(y, starts) / counts
    centre = x[0] + (k[starts] + 0.5) * width
    return centre, np.minimum.reduceat(y, starts), mean, np.maximum.reduceat(y, starts)


def open_dataset(path: str | Path, required: tuple[str, ...]) -> xr.Dataset:
    """Load a railcorr NetCDF file into memory; a missing or foreign file is a named error."""
    import xarray as xr

    p = Path(path)
    if not p.exists():
        raise ConfigError(str(p), "file not found")
    try:
        ds = xr.load_dataset(p, engine="h5netcdf")
    except (OSError, ValueError) as exc:
        raise ConfigError(str(p), f"not a readable NetCDF file: {exc}") from None
    missing = [name for name in required if name not in ds.variables]
    if missing or "config_toml" not in ds.attrs:
        raise ConfigError(
            str(p), f"not a railcorr file of this kind (no {missing or 'config_toml'})"
        )
    return ds


def write_netcdf_atomic(ds: xr.Dataset, path: str | Path) -> Path:
    """Write ``ds`` to ``path`` (h5netcdf) through a temporary file and a rename; the large
    surface fields are stored compressed (zlib)."""
    p = Path(path)
    encoding = {
        name: {"zlib": True, "complevel": 4} for name, var in ds.data_vars.items() if var.ndim >= 3
    }
    p.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=p.parent, prefix=f".{p.name}.", suffix=".tmp")
    os.close(fd)
    try:
        ds.to_netcdf(tmp, engine="h5netcdf", encoding=encoding)
        fsync_path(tmp)
        publish_mode(tmp)
        os.replace(tmp, p)
        fsync_path(p.parent)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return p


@dataclass(frozen=True, eq=False)
class PassageResult:
    """Time histories of one passage's recorded lap (arrays (2 rails, n steps)) and diagnostics.

    ``loop_residual_m`` is the largest mismatch, over the run, between the approach the contact
    was solved with and the one the corrected structures give (the small coupling terms taken
    from extrapolated forces); ``lap_periodicity`` compares the recorded lap with the lap before
    (see :func:`railcorr.interaction.passage._lap_periodicity`).
    """

    case: Case
    time_step_s: float
    step_m: float
    track_length_m: float
    position_m: FloatArray
    data: dict[str, FloatArray]
    contact_loss_steps: tuple[int, int]
    wall_time_s: float
    contact_time_s: float
    lap_periodicity: float
    loop_residual_m: float
    static_normal_force_N: tuple[float, float]
    timings_s: dict[str, float] = field(default_factory=dict)
    wear_depth_m: FloatArray | None = None
    surface_height_m: FloatArray | None = None
    x_m: FloatArray | None = None
    y_m: FloatArray | None = None
    extra: dict[str, Any] = field(default_factory=dict)
    #: Wall time (s) of building the passage's models (``Passage.build_time_s``: the track, the
    #: wheelset, the contacts; once per ``Passage``, the same on each of its results) and of
    #: the time loop's steps alone (without the static start and the records); NaN: not
    #: measured (a file written before they were).
    build_time_s: float = math.nan
    loop_time_s: float = math.nan

    @property
    def steps(self) -> int:
        return int(self.position_m.size)

    def __getitem__(self, name: str) -> FloatArray:
        return self.data[name]

    @property
    def cell_area_m2(self) -> float:
        """Area of one rail-grid cell (m²)."""
        assert self.x_m is not None and self.y_m is not None
        dy = float(self.y_m[1] - self.y_m[0]) if self.y_m.size > 1 else 1.0
        return float(self.x_m[1] - self.x_m[0]) * dy

    def wear_volume_m3(self) -> tuple[float, float]:
        """Worn volume of each rail over the lap, m³."""
        if self.wear_depth_m is None:
            raise ConfigError("wear", "the passage was run without wear")
        a = self.cell_area_m2
        return (float(self.wear_depth_m[0].sum() * a), float(self.wear_depth_m[1].sum() * a))

    def centre_line(self, field_name: str = "wear_depth_m") -> FloatArray:
        """(2, nx) values on the centre line y = 0 of ``wear_depth_m`` or ``surface_height_m``."""
        arr = getattr(self, field_name)
        if arr is None or self.y_m is None:
            raise ConfigError(field_name, "not recorded in this passage")
        j = int(np.argmin(np.abs(self.y_m)))
        return np.asarray(arr[:, j, :])

    def summary(self) -> dict[str, Any]:
        """The ``railcorr passage --json`` object."""
        N = self.data["normal_force_N"]
        vol = self.wear_volume_m3() if self.wear_depth_m is not None else None
        rails = []
        for r in (0, 1):
            entry: dict[str, Any] = {
                "mean_normal_force_N": float(N[r].mean()),
                "min_normal_force_N": float(N[r].min()),
                "max_normal_force_N": float(N[r].max()),
                "mean_force_x_N": float(self.data["force_x_N"][r].mean()),
                "contact_loss_steps": int(self.contact_loss_steps[r]),
            }
            if vol is not None and self.wear_depth_m is not None:
                entry["wear_volume_m3"] = vol[r]
                entry["max_wear_depth_m"] = float(self.wear_depth_m[r].max())
            rails.append(entry)
        return {
            "steps": self.steps,
            "time_step_s": self.time_step_s,
            "wall_time_s": self.wall_time_s,
            "contact_time_s": self.contact_time_s,
            "build_time_s": self.build_time_s,
            "loop_time_s": self.loop_time_s,
            "rails": rails,
        }

    def to_dict(self) -> dict[str, Any]:
        """Summary plus diagnostics (JSON-ready)."""
        out = self.summary()
        out["lap_periodicity"] = (
            None if not math.isfinite(self.lap_periodicity) else self.lap_periodicity
        )
        out["loop_residual_m"] = self.loop_residual_m
        out["timings_s"] = dict(self.timings_s)
        return out

    def to_xarray(self) -> xr.Dataset:
        """The passage file's dataset (names in the module docstring)."""
        import xarray as xr

        from railcorr import __version__

        case = self.case
        data_vars: dict[str, Any] = {}
        for name, arr in self.data.items():
            unit, desc = VARIABLES[name]
            data_vars[name] = (("rail", "step"), arr, {"units": unit, "long_name": desc})
        data_vars["position_m"] = (
            ("step",),
            self.position_m,
            {"units": "m", "long_name": "contact centre along the cyclic track, [0, L)"},
        )
        coords: dict[str, Any] = {
            "rail": ("rail", np.array([0, 1])),
            "step": ("step", np.arange(self.steps)),
        }
        if self.wear_depth_m is not None and self.surface_height_m is not None:
            coords["x_m"] = ("x_m", self.x_m, {"units": "m", "long_name": "along the track"})
            coords["y_m"] = (
                "y_m",
                self.y_m,
                {"units": "m", "long_name": "across the running band, 0 = centre line"},
            )
            data_vars["wear_depth_m"] = (
                ("rail", "x_m", "y_m"),
                np.transpose(self.wear_depth_m, (0, 2, 1)),
                {"units": "m", "long_name": "wear depth of this passage (unscaled, eq 19)"},
            )
            data_vars["surface_height_m"] = (
                ("rail", "x_m", "y_m"),
                np.transpose(self.surface_height_m, (0, 2, 1)),
                {"units": "m", "long_name": "running-surface height before the passage (up +)"},
            )
        for k, val in self.extra.items():
            data_vars[k] = val
        attrs: dict[str, Any] = {
            "config_toml": case.to_toml(),
            "speed_kmh": case.vehicle.speed_kmh,
            "time_step_s": self.time_step_s,
            "track_length_m": self.track_length_m,
            "contact_model": case.contact.model,
            "wheelset": case.vehicle.wheelset,
            "railcorr_version": __version__,
            "wall_time_s": self.wall_time_s,
            "contact_time_s": self.contact_time_s,
            "build_time_s": self.build_time_s,
            "loop_time_s": self.loop_time_s,
            "lap_periodicity": self.lap_periodicity,
            "loop_residual_m": self.loop_residual_m,
            "contact_loss_steps": np.array(self.contact_loss_steps, dtype=np.int64),
            "versions": "; ".join(f"{k} {val}" for k, val in versions().items()),
            "input_files_json": json.dumps(case.input_files()),
            "rail_0": "low rail (inner wheel)",
            "rail_1": "high rail (outer wheel)",
        }
        return xr.Dataset(data_vars, coords=coords, attrs=attrs)

    def save(self, path: str | Path) -> Path:
        """Write the passage file (NetCDF-4, h5netcdf), atomically."""
        return write_netcdf_atomic(self.to_xarray(), path)

    @classmethod
    def load(cls, path: str | Path) -> PassageResult:
        """Read a passage file written by :meth:`save` (a foreign file is a named error)."""
        import tomllib

        from railcorr.case import Case

        ds = open_dataset(path, ("normal_force_N", "position_m"))
        a = ds.attrs
        wear = "wear_depth_m" in ds
        return cls(
            case=Case.from_dict(tomllib.loads(a["config_toml"])),
            time_step_s=float(a["time_step_s"]),
            step_m=float(a["track_length_m"]) / ds.sizes["step"],
            track_length_m=float(a["track_length_m"]),
            position_m=ds["position_m"].values,
            data={name: ds[name].values for name in VARIABLES},
            contact_loss_steps=tuple(int(x) for x in np.atleast_1d(a["contact_loss_steps"])),  # type: ignore[arg-type]
            wall_time_s=float(a["wall_time_s"]),
            contact_time_s=float(a["contact_time_s"]),
            build_time_s=float(a.get("build_time_s", math.nan)),
            loop_time_s=float(a.get("loop_time_s", math.nan)),
            lap_periodicity=float(a["lap_periodicity"]),
            loop_residual_m=float(a.get("loop_residual_m", math.nan)),
            static_normal_force_N=(math.nan, math.nan),
            # C order, as the run held it: sums then add in the same order, bit for bit
            wear_depth_m=(
                np.ascontiguousarray(np.transpose(ds["wear_depth_m"].values, (0, 2, 1)))
                if wear
                else None
            ),
            surface_height_m=(
                np.ascontiguousarray(np.transpose(ds["surface_height_m"].values, (0, 2, 1)))
                if wear
                else None
            ),
            x_m=ds["x_m"].values if wear else None,
            y_m=ds["y_m"].values if wear else None,
        )

    def _check_variable(self, variable: str) -> None:
        if variable not in self.data:
            raise ConfigError(
                "variable", f"must be one of {', '.join(self.data)}, got {variable!r}"
            )

    def _sorted(self, variable: str) -> tuple[FloatArray, FloatArray, str, str]:
        """Positions (ascending), the variable (2, n) in plotting units, its name and unit
        (forces in kN)."""
        order = np.argsort(self.position_m, kind="stable")
        unit, _ = VARIABLES[variable]
        values = self.data[variable][:, order]
        name = _PLOT_NAMES.get(variable, variable)
        if unit == "N":
            return self.position_m[order], values / 1e3, name, "kN"
        return self.position_m[order], values, name, "" if unit == "1" else unit

    def _sleepers_m(self) -> FloatArray:
        tp = self.case.track
        return np.asarray((np.arange(tp.n_bays) + 0.5) * tp.sleeper_spacing_m)

    def window_m(self, bays: int = 2) -> tuple[float, float]:
        """``bays`` sleeper bays from a sleeper near the middle of the lap: (start, end), m."""
        tp = self.case.track
        k = max(0, min(tp.n_bays - bays, tp.n_bays // 2 - bays // 2))
        start = (k + 0.5) * tp.sleeper_spacing_m
        return start, min(start + bays * tp.sleeper_spacing_m, self.track_length_m)

    def plot(
        self,
        ax: Any = None,
        variable: str = "normal_force_N",
        *,
        window_m: tuple[float, float] | None = None,
    ) -> Any:
        """``variable`` of both rails against the position along the lap (forces in kN), or
        over ``window_m`` (start, end) with the sleepers marked; returns the axes."""
        from railcorr import plotting

        self._check_variable(variable)
        ax = plotting.axes(ax)
        x, y, name, unit = self._sorted(variable)
        sel = np.ones(x.size, dtype=bool)
        if window_m is not None:
            lo, hi = sorted(window_m)
            sel = (x >= lo) & (x <= hi)
            for s in self._sleepers_m():
                if lo <= s <= hi:
                    ax.axvline(s, color="0.55", lw=0.8, ls=":", zorder=0.5)
        n = int(sel.sum())
        for r in (0, 1):
            st = plotting.rail_style(r, n)
            if n > _ENVELOPE_POINTS and window_m is None:
                # a lap of many sleeper bays would alias into a solid block: each bay's range
                # (a band from its minimum to its maximum) and its mean
                xb, lo_b, mean_b, hi_b = _envelope(x, y[r], self.case.track.sleeper_spacing_m)
                ax.fill_between(xb, lo_b, hi_b, color=st["color"], alpha=0.3, lw=0, step="mid")
                ax.plot(xb, mean_b, color=st["color"], ls=st["ls"], lw=1.0, label=st["label"])
            else:
                ax.plot(x[sel], y[r, sel], **st)
        if window_m is not None:
            ax.set_xlim(*sorted(window_m))
        else:
            ax.set_xlim(0.0, self.track_length_m)
        ax.set_xlabel(
            "position along the track x [m]" + (" (dotted: sleepers)" if window_m else "")
        )
        plotting.scaled_axis(
            ax,
            "y",
            quantity=name,
            unit=unit,
            values=y[:, sel],
            exponent=0 if unit == "kN" else None,
        )
        ax.grid(True, alpha=0.25)
        return ax

    def reference_frequencies(self) -> list[Any]:
        """Sleeper passing f_sp and its harmonics, and the sinusoidal corrugation's f_c (Hz),
        as :class:`railcorr.plotting.Reference` lines."""
        from railcorr.plotting import Reference

        case = self.case
        V = case.vehicle.speed_m_s
        f_sp = V / case.track.sleeper_spacing_m
        refs = [Reference("sleeper passing", f_sp, "$f_{sp}$")]
        refs += [Reference(f"{n} × sleeper passing", n * f_sp, f"${n}f_{{sp}}$") for n in (2, 3)]
        irr = case.irregularity
        if irr.kind == "sinusoid":
            L = self.track_length_m
            f_c = V / (L / max(1, round(L / irr.wavelength_m)))
            refs.append(Reference("corrugation", f_c, "$f_c$"))
            refs.append(Reference("2 × corrugation", 2 * f_c, "$2f_c$"))
        return refs

    def plot_spectrum(
        self, ax: Any = None, variable: str = "normal_force_N", *, f_max_Hz: float = 1500.0
    ) -> Any:
        """Amplitude spectrum (Hann, over the lap, mean removed) of ``variable`` for both rails
        against frequency f = V/λ up to ``f_max_Hz``, with f_sp, its harmonics and f_c marked;
        returns the axes."""
        from railcorr import plotting
        from railcorr.spectra import amplitude_spectrum

        self._check_variable(variable)
        ax = plotting.axes(ax)
        _, y, name, unit = self._sorted(variable)
        V = self.case.vehicle.speed_m_s
        f_top = min(f_max_Hz, 0.45 * V / self.step_m)
        top = 0.0
        for r in (0, 1):
            sp = amplitude_spectrum(y[r], self.step_m, window="hann", speed_m_s=V)
            f, a = sp.frequency_Hz, sp.amplitude_m
            sel = (f > 0) & (f <= f_top)
            ax.plot(f[sel], a[sel], **plotting.rail_style(r, int(sel.sum())))
            if sel.any():
                top = max(top, float(a[sel].max()))
        plotting.log_axis(ax, "y", label=f"{name} amplitude" + (f" [{unit}]" if unit else ""))
        if top > 0.0:
            ax.set_ylim(max(ax.get_ylim()[0], top * 1e-5), top * 2.0)
        ax.set_xlim(0.0, f_top)
        plotting.frequency_axis(ax, log=False, label="frequency f = V/λ")
        plotting.mark_references(ax, self.reference_frequencies())
        ax.grid(True, alpha=0.25)
        return ax

    def figure(
        self, variables: tuple[str, ...] = ("normal_force_N", "force_x_N"), *, bays: int = 2
    ) -> Any:
        """The passage at a glance (``railcorr passage --plot``): for each variable a row with
        the whole lap, a window of ``bays`` sleeper bays (shaded on the lap) and the spectrum.
        Returns the figure."""
        from railcorr import plotting

        fig, axs = plotting.figure(
            len(variables),
            3,
            figsize=(13.0, 3.3 * len(variables) + 0.9),
            width_ratios=(1.25, 1.0, 1.1),
        )
        win = self.window_m(bays)
        for i, var in enumerate(variables):
            self.plot(axs[i, 0], var)
            axs[i, 0].axvspan(*win, color="0.85", zorder=0)
            self.plot(axs[i, 1], var, window_m=win)
            self.plot_spectrum(axs[i, 2], var)
            if i < len(variables) - 1:
                for a in axs[i]:
                    a.set_xlabel("")
        axs[0, 0].set_title("(a) the lap: each bay's mean and range (grey: window b)", loc="left")
        axs[0, 1].set_title(f"(b) {bays} sleeper bays", loc="left")
        axs[0, 2].set_title("(c) spectrum (Hann, the lap)", loc="left")
        V = self.case.vehicle.speed_kmh
        handles, labels = axs[0, 1].get_legend_handles_labels()
        fig.legend(
            handles,
            labels,
            loc="outside lower center",
            ncols=2,
            fontsize=plotting.FONT["key"],
            frameon=False,
        )
        fig.suptitle(
            f"One passage at {V:g} km/h over the {self.track_length_m:g} m lap",
            fontsize=plotting.FONT["title"],
        )
        return fig
