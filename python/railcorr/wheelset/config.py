"""Reading the ``[wheelset]`` TOML table and building the wheelset model from it.

Keys (units in the names): either the parametric dimensions of :class:`WheelsetDimensions`
(``axle_length_m``, ``web_thickness_m``, …, ``journal_mass_kg``) or ``polygon_zr_m`` (closed CCW
polygon ``[[z, r], ...]``, m) with ``contact_y_m``, ``journal_y_m`` and ``journal_mass_kg``; and
``youngs_modulus_Pa``, ``poisson_ratio``, ``density_kg_m3``, ``max_harmonic``,
``max_frequency_Hz``, ``rolling_radius_m``, ``mesh_size_m``, ``corner_mesh_size_m``,
``damping_ratio_wheel``, ``damping_ratio_axle``. Missing keys take the calibrated default
(``railcorr/data/wheelset_default.toml``).
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from railcorr import _validation as v
from railcorr.errors import ConfigError
from railcorr.wheelset.fe import (
    Material,
    ModeLabels,
    ModeSet,
    compute_modes,
    default_wheel_split,
    label_modes,
    make_mesh,
)
from railcorr.wheelset.geometry import FloatArray, WheelsetDimensions, validate_polygon
from railcorr.wheelset.rotating import WheelsetModel, build_model

DEFAULT_TOML = Path(__file__).resolve().parent.parent / "data" / "wheelset_default.toml"

_DIM_KEYS = tuple(f.name for f in fields(WheelsetDimensions))
_COMMON_KEYS = (
    "youngs_modulus_Pa",
    "poisson_ratio",
    "density_kg_m3",
    "max_harmonic",
    "max_frequency_Hz",
    "rolling_radius_m",
    "mesh_size_m",
    "corner_mesh_size_m",
    "damping_ratio_wheel",
    "damping_ratio_axle",
)
_POLY_KEYS = ("polygon_zr_m", "contact_y_m", "journal_y_m", "journal_mass_kg")


@dataclass(frozen=True)
class WheelsetConfig:
    """Everything needed to build the wheelset model (SI units).

    Exactly one of ``dimensions`` (parametric wheelset) and ``polygon`` (half cross-section,
    tuple of ``(z, r)``) is set. For a polygon, the contact points are at ``y = ±contact_y``
    on ``r = rolling_radius`` and the journals (load points) on the axis at ``y = ±journal_y``.
    """

    dimensions: WheelsetDimensions | None = None
    polygon: tuple[tuple[float, float], ...] | None = None
    material: Material = Material()  # noqa: RUF009 - frozen, immutable default
    max_harmonic: int = 4
    max_frequency_Hz: float = 2500.0
    rolling_radius: float = 0.5
    contact_y: float = 0.75
    journal_y: float = 1.0
    journal_mass: float = 0.0
    mesh_size: float = 0.02
    corner_mesh_size: float = 0.005
    damping_wheel: float = 0.005
    damping_axle: float = 0.01

    def __post_init__(self) -> None:
        p = "wheelset."
        if (self.dimensions is None) == (self.polygon is None):
            raise ConfigError(
                p + "polygon_zr_m", "give either the parametric dimensions or a polygon"
            )
        if self.polygon is not None:
            validate_polygon(self.polygon)
        v.integer(p + "max_harmonic", self.max_harmonic, minimum=1)
        v.positive(p + "max_frequency_Hz", self.max_frequency_Hz)
        v.positive(p + "rolling_radius_m", self.rolling_radius)
        v.positive(p + "contact_y_m", self.contact_y)
        v.non_negative(p + "journal_y_m", self.journal_y)
        v.non_negative(p + "journal_mass_kg", self.journal_mass)
        v.positive(p + "mesh_size_m", self.mesh_size)
        v.positive(p + "corner_mesh_size_m", self.corner_mesh_size)
        v.in_range(p + "damping_ratio_wheel", self.damping_wheel, 0.0, 1.0, high_open=True)
        v.in_range(p + "damping_ratio_axle", self.damping_axle, 0.0, 1.0, high_open=True)

    def polygon_array(self) -> FloatArray:
        """The half cross-section ``(N, 2)`` [z, r] (m)."""
        if self.dimensions is not None:
            return self.dimensions.polygon()
        return validate_polygon(self.polygon)

    def point_masses(self) -> tuple[tuple[float, float], ...]:
        """Lumped masses ``(z, m)`` on the axis (axle boxes at the journals)."""
        if self.dimensions is not None:
            return self.dimensions.point_masses()
        if self.journal_mass <= 0.0:
            return ()
        return ((-self.journal_y, self.journal_mass), (self.journal_y, self.journal_mass))

    def positions(self) -> tuple[float, float, float]:
        """(contact y, journal y, wheel/axle split radius for labels), m."""
        if self.dimensions is not None:
            d = self.dimensions
            split = d.hub_radius_m + 0.25 * (d.rolling_radius_m - d.rim_depth_m - d.hub_radius_m)
            return d.rolling_circle_m, d.journal_centre_m, split
        return self.contact_y, self.journal_y, default_wheel_split(self.polygon_array())


def _default_table() -> dict[str, Any]:
    data = v.load_toml(DEFAULT_TOML)
    return dict(data["wheelset"])


def config_from_table(table: dict[str, Any], *, use_defaults: bool = True) -> WheelsetConfig:
    """Validate a ``[wheelset]`` table (unknown keys rejected) into a :class:`WheelsetConfig`."""
    if not isinstance(table, dict):
        raise ConfigError("wheelset", "expected a table")
    poly_mode = "polygon_zr_m" in table
    allowed = _COMMON_KEYS + (_POLY_KEYS if poly_mode else _DIM_KEYS)
    v.check_keys("wheelset", table, allowed)
    base = _default_table() if use_defaults else {}
    merged: dict[str, Any] = {k: base[k] for k in _COMMON_KEYS if k in base}
    if not poly_mode:
        merged.update({k: base[k] for k in _DIM_KEYS if k in base})
    merged.update(table)
    p = "wheelset."
    for k, val in merged.items():
        if k != "polygon_zr_m" and k != "max_harmonic":
            v.as_float(p + k, val)
    mat = Material(
        float(merged.get("youngs_modulus_Pa", 2.1e11)),
        float(merged.get("poisson_ratio", 0.3)),
        float(merged.get("density_kg_m3", 7850.0)),
    )
    common: dict[str, Any] = {
        "material": mat,
        "max_harmonic": v.integer(p + "max_harmonic", merged.get("max_harmonic", 4), minimum=1),
        "max_frequency_Hz": float(merged.get("max_frequency_Hz", 2500.0)),
        "rolling_radius": float(merged.get("rolling_radius_m", 0.5)),
        "mesh_size": float(merged.get("mesh_size_m", 0.02)),
        "corner_mesh_size": float(merged.get("corner_mesh_size_m", 0.005)),
        "damping_wheel": float(merged.get("damping_ratio_wheel", 0.005)),
        "damping_axle": float(merged.get("damping_ratio_axle", 0.01)),
    }
    if poly_mode:
        poly = validate_polygon(merged["polygon_zr_m"])
        _check_polygon_positions(p, poly, merged, common["rolling_radius"])
        return WheelsetConfig(
            polygon=tuple((float(a), float(b)) for a, b in poly),
            contact_y=float(merged.get("contact_y_m", 0.75)),
            journal_y=float(merged.get("journal_y_m", float(np.max(poly[:, 0])))),
            journal_mass=float(merged.get("journal_mass_kg", 0.0)),
            **common,
        )
    dims = {k: float(merged[k]) for k in _DIM_KEYS if k in merged}
    dims["rolling_radius_m"] = common["rolling_radius"]
    return WheelsetConfig(dimensions=WheelsetDimensions(**dims), **common)


def _outer_radius_at(poly: np.ndarray, z: float) -> float | None:
    """Largest r where the polygon's boundary crosses the plane z (None if it does not)."""
    a, b = poly, np.roll(poly, -1, axis=0)
    lo, hi = np.minimum(a[:, 0], b[:, 0]), np.maximum(a[:, 0], b[:, 0])
    hit = (lo <= z) & (z <= hi)
    if not hit.any():
        return None
    a, b = a[hit], b[hit]
    dz = b[:, 0] - a[:, 0]
    t = np.where(np.abs(dz) > 0.0, (z - a[:, 0]) / np.where(dz == 0.0, 1.0, dz), 0.0)
    r = a[:, 1] + t * (b[:, 1] - a[:, 1])
    r = np.where(np.abs(dz) > 0.0, r, np.maximum(a[:, 1], b[:, 1]))
    return float(r.max())


def _check_polygon_positions(
    prefix: str, poly: np.ndarray, merged: dict[str, Any], rolling_radius: float
) -> None:
    """With a user polygon: the contact points (±contact_y_m, rolling_radius_m) must lie on the
    tread (the outer boundary) and the journals (±journal_y_m) inside the solid's axial extent —
    otherwise Ω = V/r0 and the contact-point modal values would silently be wrong."""
    zmax = float(np.max(np.abs(poly[:, 0])))
    cy = v.positive(prefix + "contact_y_m", merged.get("contact_y_m", 0.75))
    if cy > zmax:
        raise ConfigError(
            prefix + "contact_y_m", f"{cy} m is outside the polygon (|z| <= {zmax:g} m)"
        )
    if "journal_y_m" in merged:
        jy = v.positive(prefix + "journal_y_m", merged["journal_y_m"])
        if jy > zmax:
            raise ConfigError(
                prefix + "journal_y_m", f"{jy} m is outside the polygon (|z| <= {zmax:g} m)"
            )
    for z in (-cy, cy):
        r_out = _outer_radius_at(poly, z)
        # 0.1 mm: far below any tread detail that matters, far above round-off of the input.
        if r_out is None or abs(r_out - rolling_radius) > 1e-4:
            raise ConfigError(
                prefix + "rolling_radius_m",
                f"{rolling_radius} m does not lie on the polygon's tread at z = {z:g} m "
                f"(outer radius there {r_out} m); the contact point must be on the surface",
            )


def load_config(path: str | Path | None = None) -> WheelsetConfig:
    """The configuration from a TOML file with a ``[wheelset]`` table, or the default."""
    if path is None:
        return config_from_table({})
    data = v.load_toml(path)
    # Other tables (track, contact, ...) of a whole-simulation file are other models' business.
    if "wheelset" not in data:
        raise ConfigError(f"{path}", "no [wheelset] table in the file")
    return config_from_table(v.table("", data, "wheelset"))


def default_config() -> WheelsetConfig:
    """The calibrated default wheelset (railcorr/data/wheelset_default.toml)."""
    return config_from_table({})


@dataclass(frozen=True)
class BuiltWheelset:
    """The config, the FE modes with labels, and the rotating modal model."""

    config: WheelsetConfig
    modes: ModeSet
    labels: ModeLabels
    model: WheelsetModel


def build_wheelset(cfg: WheelsetConfig | None = None, **overrides: Any) -> BuiltWheelset:
    """Mesh, solve the modes, label them and assemble the rotating model.

    ``overrides`` replace config fields (e.g. ``max_harmonic=2`` for a quick run).
    """
    cfg = default_config() if cfg is None else cfg
    if overrides:
        cfg = replace(cfg, **overrides)
    poly = cfg.polygon_array()
    cy, jy, split = cfg.positions()
    pm = cfg.point_masses()
    mesh = make_mesh(poly, cfg.mesh_size, cfg.corner_mesh_size, extra_z=(-jy, jy, -cy, cy))
    ms = compute_modes(mesh, cfg.material, cfg.max_harmonic, cfg.max_frequency_Hz, pm)
    labels = label_modes(ms, split)
    model = build_model(
        ms, labels, cfg.rolling_radius, (-cy, cy), (-jy, jy), cfg.damping_wheel, cfg.damping_axle
    )
    return BuiltWheelset(cfg, ms, labels, model)
