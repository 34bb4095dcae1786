"""The screen's result: growth rates, wear phases and every transfer function over (speed, rail,
band), the SCREEN.nc file, the JSON summary and the figures (docs/screening.md §7)."""

from __future__ import annotations

import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from railcorr._io import versions
from railcorr.case import Case
from railcorr.errors import ConfigError
from railcorr.interaction.results import open_dataset, write_netcdf_atomic
from railcorr.screening.model import WEAR_TERMS

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]

#: The complex transfer functions of the file: name → (magnitude variable, phase variable,
#: unit, meaning). Every one over (speed_kmh, rail, band).
COMPLEX = {
    "contact_filter": (
        "contact_filter",
        "contact_filter_phase_deg",
        "1",
        "roughness the normal contact sees per roughness (the patch's average)",
    ),
    "normal_force": (
        "normal_force_ratio_N_m",
        "normal_force_phase_deg",
        "N/m",
        "normal force per roughness, ΔN/r",
    ),
    "force_x": (
        "longitudinal_force_ratio_N_m",
        "longitudinal_force_phase_deg",
        "N/m",
        "longitudinal creep force per roughness, ΔF_x/r",
    ),
    "tangential_normal": (
        "tangential_normal_ratio",
        "tangential_normal_phase_deg",
        "1",
        "longitudinal over normal force fluctuation, ΔF_x/ΔN (closed loop)",
    ),
    "creepage_x": (
        "creepage_ratio_per_m",
        "creepage_phase_deg",
        "1/m",
        "longitudinal creepage per roughness, Δξ/r",
    ),
    "wear": (
        "wear_ratio",
        "wear_phase_deg",
        "1",
        "wear depth per passage per roughness, W = ŵ/r (phase ±180° = wear in the troughs)",
    ),
    "tangential_per_normal": (
        "contact_force_per_normal",
        "contact_force_per_normal_phase_deg",
        "1",
        "the contact's non-steady ∂F_x/∂N at fixed creepage, T_N(ka)",
    ),
    "tangential_per_creepage": (
        "contact_force_per_creepage_N",
        "contact_force_per_creepage_phase_deg",
        "N",
        "the contact's non-steady ∂F_x/∂ξ at fixed load, T_ξ(ka)",
    ),
    "wear_per_normal": (
        "contact_wear_per_normal_m_N",
        "contact_wear_per_normal_phase_deg",
        "m/N",
        "wear per passage per normal force at fixed creepage, W_N(ka)",
    ),
    "wear_per_creepage": (
        "contact_wear_per_creepage_m",
        "contact_wear_per_creepage_phase_deg",
        "m",
        "wear per passage per creepage at fixed load, W_ξ(ka)",
    ),
    "normal_stiffness": (
        "contact_normal_stiffness_N_m",
        "contact_normal_stiffness_phase_deg",
        "N/m",
        "the contact's normal stiffness dN/dδ (Hertz: 3N/(2δ))",
    ),
}


def _deg(z: ComplexArray) -> FloatArray:
    return np.asarray(np.degrees(np.angle(z)))


@dataclass(frozen=True, eq=False)
class ScreenResult:
    """A screen of a case over speeds and 1/24-octave bands, both rails (module docs).

    ``growth_rate`` (speed, rail, band): γ per passage, ½ ln⟨|1 − W|²⟩ over the band (eq S1);
    ``complex_`` holds every complex transfer function by name (:data:`COMPLEX`, band means);
    ``wear_terms`` (speed, rail, band, term) the parts of W (:data:`WEAR_TERMS`).
    """

    case: Case
    speed_kmh: FloatArray
    band_centre_m: FloatArray
    band_edges_m: FloatArray
    growth_rate: FloatArray
    complex_: dict[str, ComplexArray]
    wear_terms: ComplexArray
    operating_normal_force_N: FloatArray  # (speed, rail)
    operating_creepage_x: FloatArray
    settings: dict[str, Any]
    lines: dict[str, Any] = field(default_factory=dict)
    wall_time_s: float = 0.0
    timings_s: dict[str, float] = field(default_factory=dict)

    @property
    def wear_phase_deg(self) -> FloatArray:
        """arg W in degrees, (−180°, 180°]: ±180° = wear in the troughs = growth."""
        return _deg(self.complex_["wear"])

    # ------------------------------------------------------------------ files
    def to_xarray(self) -> Any:
        import xarray as xr

        from railcorr import __version__

        dims = ("speed_kmh", "rail", "band")
        V = self.speed_kmh / 3.6
        data: dict[str, Any] = {
            "growth_rate": (
                dims,
                self.growth_rate,
                {"units": "1", "long_name": "corrugation growth rate per passage, ln|1 - W|"},
            ),
        }
        for key, (mag, ph, unit, meaning) in COMPLEX.items():
            z = self.complex_[key]
            data[mag] = (dims, np.abs(z), {"units": unit, "long_name": f"|{meaning}|"})
            data[ph] = (dims, _deg(z), {"units": "degree", "long_name": f"phase of {meaning}"})
        data["wear_term_re"] = (
            (*dims, "wear_term"),
            self.wear_terms.real,
            {"units": "1", "long_name": "real part of each part of W (they sum to W)"},
        )
        data["wear_term_im"] = (
            (*dims, "wear_term"),
            self.wear_terms.imag,
            {"units": "1", "long_name": "imaginary part of each part of W"},
        )
        data["operating_normal_force_N"] = (
            ("speed_kmh", "rail"),
            self.operating_normal_force_N,
            {"units": "N", "long_name": "mean normal force the contact is linearised about"},
        )
        data["operating_creepage_x"] = (
            ("speed_kmh", "rail"),
            self.operating_creepage_x,
            {"units": "1", "long_name": "mean longitudinal creepage (prescribed + static parts)"},
        )
        ds = xr.Dataset(
            data,
            coords={
                "speed_kmh": ("speed_kmh", self.speed_kmh, {"units": "km/h"}),
                "rail": ("rail", np.array([0, 1])),
                "band": ("band", np.arange(self.band_centre_m.size)),
                "band_centre_wavelength_m": ("band", self.band_centre_m, {"units": "m"}),
                "band_lower_wavelength_m": ("band", self.band_edges_m[:-1], {"units": "m"}),
                "band_upper_wavelength_m": ("band", self.band_edges_m[1:], {"units": "m"}),
                "band_centre_frequency_Hz": (
                    ("speed_kmh", "band"),
                    V[:, None] / self.band_centre_m[None, :],
                    {"units": "Hz"},
                ),
                "wear_term": ("wear_term", np.array(WEAR_TERMS)),
            },
            attrs={
                "config_toml": self.case.to_toml(),
                "railcorr_version": __version__,
                "versions": "; ".join(f"{k} {val}" for k, val in versions().items()),
                "contact_model": self.case.contact.model,
                "wheelset": self.case.vehicle.wheelset,
                "band_fraction": 24,
                "settings_json": json.dumps(self.settings, sort_keys=True),
                "lines_json": json.dumps(self.lines, sort_keys=True),
                "wall_time_s": self.wall_time_s,
                "timings_json": json.dumps(self.timings_s, sort_keys=True),
                "rail_0": "low rail (inner wheel)",
                "rail_1": "high rail (outer wheel)",
                "model": "linear frequency-domain screening (docs/screening.md)",
            },
        )
        return ds

    def save(self, path: str | Path) -> Path:
        """Write SCREEN.nc (NetCDF-4, h5netcdf), atomically."""
        return write_netcdf_atomic(self.to_xarray(), path)

    @classmethod
    def load(cls, path: str | Path) -> ScreenResult:
        """Read a file written by :meth:`save` (a foreign file is a named error)."""
        ds = open_dataset(path, ("growth_rate", "wear_phase_deg", "wear_term_re"))
        a = ds.attrs
        if "settings_json" not in a:
            raise ConfigError(str(path), "not a railcorr screen file (no settings_json)")
        cplx = {}
        for key, (mag, ph, _, _) in COMPLEX.items():
            cplx[key] = ds[mag].values * np.exp(1j * np.radians(ds[ph].values))
        lower = ds["band_lower_wavelength_m"].values
        upper = ds["band_upper_wavelength_m"].values
        return cls(
            case=Case.from_dict(tomllib.loads(a["config_toml"])),
            speed_kmh=ds["speed_kmh"].values,
            band_centre_m=ds["band_centre_wavelength_m"].values,
            band_edges_m=np.append(lower, upper[-1]),
            growth_rate=ds["growth_rate"].values,
            complex_=cplx,
            wear_terms=ds["wear_term_re"].values + 1j * ds["wear_term_im"].values,
            operating_normal_force_N=ds["operating_normal_force_N"].values,
            operating_creepage_x=ds["operating_creepage_x"].values,
            settings=json.loads(a["settings_json"]),
            lines=json.loads(a.get("lines_json", "{}")),
            wall_time_s=float(a.get("wall_time_s", 0.0)),
            timings_s=json.loads(a.get("timings_json", "{}")),
        )

    def to_dict(self) -> dict[str, Any]:
        """The ``railcorr screen --json`` object (module docs of :mod:`railcorr.cli.screen`)."""
        ph = self.wear_phase_deg
        rails = []
        for r in (0, 1):
            g = self.growth_rate[:, r, :]
            best = np.unravel_index(int(np.nanargmax(g)), g.shape) if np.isfinite(g).any() else None
            rails.append(
                {
                    "rail": r,
                    "growth_rate": g.tolist(),
                    "wear_phase_deg": ph[:, r, :].tolist(),
                    "growing_fraction": float(np.mean(g > 0.0)),
                    "fastest_growth": None
                    if best is None
                    else {
                        "speed_kmh": float(self.speed_kmh[best[0]]),
                        "band_centre_wavelength_m": float(self.band_centre_m[best[1]]),
                        "growth_rate": float(g[best]),
                        "wear_phase_deg": float(ph[best[0], r, best[1]]),
                    },
                    "operating_normal_force_N": self.operating_normal_force_N[:, r].tolist(),
                    "operating_creepage_x": self.operating_creepage_x[:, r].tolist(),
                }
            )
        return {
            "speed_kmh": self.speed_kmh.tolist(),
            "band_centre_wavelength_m": self.band_centre_m.tolist(),
            "contact_model": self.case.contact.model,
            "wheelset": self.case.vehicle.wheelset,
            "settings": self.settings,
            "rails": rails,
            "lines": self.lines,
            "wall_time_s": self.wall_time_s,
            "timings_s": self.timings_s,
        }

    # ------------------------------------------------------------------ figures
    def plot(self, ax: Any = None, *, rail: int = 0, overlay: Any = None) -> Any:
        """The growth map of one rail over speed and wavelength (diverging colours, zero white,
        the constant-frequency curves of the Campbell crossings, f_sp and pinned–pinned),
        with time-domain points from ``overlay`` (:class:`Overlay`); returns the axes."""
        from railcorr.screening.figures import draw_map

        return draw_map(self, ax, rail=rail, overlay=overlay)

    def plot_set(self, path: str | Path, *, overlay: Any = None) -> list[Path]:
        """The figure set, each PNG with an SVG beside it: ``FILE.png`` (growth maps, both
        rails), ``FILE_bands.png`` (γ and wear phase against wavelength at a few speeds),
        ``FILE_transfer*.png`` (every transfer function at the case's speed, four figures:
        :data:`railcorr.screening.figures.TRANSFER_FIGURES`), ``FILE_terms.png`` (the parts of
        W as phasors); :func:`railcorr.screening.figures.figure_set` gives them unsaved.
        Returns the paths written."""
        from railcorr.screening.figures import write_set

        return write_set(self, Path(path), overlay=overlay)


def nearest_speed(result: ScreenResult, speed_kmh: float) -> int:
    """Index of the screened speed nearest ``speed_kmh``."""
    return int(np.argmin(np.abs(result.speed_kmh - speed_kmh)))


def finite_or_none(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None
