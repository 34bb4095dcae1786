"""Parameter sets of the cyclic track (paper §2.1, Table 1) and their TOML reader.

Field names are the TOML keys of the ``[track]`` and ``[track.rail]`` tables, so that every
quantity carries its unit in its name; all values are SI. Each parameter set validates itself
in ``__post_init__`` and raises :class:`railcorr.errors.ConfigError` naming the dotted field.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any, Literal

from railcorr import _validation as v
from railcorr._defaults import section_defaults
from railcorr.errors import ConfigError

SleeperModel = Literal["rigid", "half"]

_SECTION = "track"
_RAIL_SECTION = "track.rail"
# The numbers live in railcorr/data/defaults/track.toml only.
_D = section_defaults(_SECTION)
_DR = _D["rail"]


@dataclass(frozen=True)
class RailParameters:
    """One rail in vertical bending as a Timoshenko beam (UIC60 defaults, paper Table 1).

    ``bending_stiffness_N_m2`` is EI for *vertical* bending (Table 1 calls it "about the lateral
    axis", 6.416 MN·m²). The density ρ = m'/A and the second moment I = EI/E follow from the others.
    """

    mass_kg_m: float = _DR["mass_kg_m"]
    area_m2: float = _DR["area_m2"]
    youngs_modulus_Pa: float = _DR["youngs_modulus_Pa"]
    shear_modulus_Pa: float = _DR["shear_modulus_Pa"]
    bending_stiffness_N_m2: float = _DR["bending_stiffness_N_m2"]
    shear_coefficient: float = _DR["shear_coefficient"]

    def __post_init__(self) -> None:
        s = _RAIL_SECTION
        for name in (
            "mass_kg_m",
            "area_m2",
            "youngs_modulus_Pa",
            "shear_modulus_Pa",
            "bending_stiffness_N_m2",
        ):
            object.__setattr__(self, name, v.positive(f"{s}.{name}", getattr(self, name)))
        object.__setattr__(
            self,
            "shear_coefficient",
            v.in_range(f"{s}.shear_coefficient", self.shear_coefficient, 0.0, 1.0, low_open=True),
        )

    # Derived quantities (SI).
    @property
    def density_kg_m3(self) -> float:
        """ρ = m'/A (kg/m³)."""
        return self.mass_kg_m / self.area_m2

    @property
    def second_moment_m4(self) -> float:
        """I = EI/E (m⁴)."""
        return self.bending_stiffness_N_m2 / self.youngs_modulus_Pa

    @property
    def rotary_inertia_kg_m(self) -> float:
        """ρI, rotary inertia per unit length (kg·m)."""
        return self.density_kg_m3 * self.second_moment_m4

    @property
    def shear_stiffness_N(self) -> float:
        """κGA (N)."""
        return self.shear_coefficient * self.shear_modulus_Pa * self.area_m2

    @classmethod
    def from_dict(cls, table: Mapping[str, Any]) -> RailParameters:
        """Build from a ``[track.rail]`` table; unknown keys are rejected."""
        v.check_keys(_RAIL_SECTION, table, [f.name for f in fields(cls)])
        return cls(**dict(table))


@dataclass(frozen=True)
class TrackParameters:
    """The cyclic track of the paper (§2.1, Table 1); defaults are Table 1.

    Interpretation (documented in docs/track.md): railpad and ballast values are **per rail
    seat**. With ``sleeper_model = "rigid"`` a whole sleeper (``sleeper_mass_kg``) carries both
    rails and has bounce and roll; its roll inertia is that of a uniform bar of length
    ``sleeper_length_m``, J = m l²/12, and the two rail seats (each with a railpad above and a
    ballast element below) lie at ±``rail_seat_distance_m``/2 from its centre. With
    ``sleeper_model = "half"`` each rail sits on its own half-sleeper of ``sleeper_mass_kg``/2
    with one vertical DOF.

    ``rail_seat_distance_m`` (default 1.5 m, standard gauge 1.435 m plus a rail head width),
    ``rail_static_correction`` and ``rail_head_height_m`` (the running surface above the
    neutral axis, UIC60 91.1 mm: the rail surface moves longitudinally by u_x = h ψ, which
    enters the creepage) are railcorr's keys beyond Table 1. Defaults:
    ``railcorr/data/defaults/track.toml``. The static correction
    (default **true**) keeps the modes above the cut-off as a quasi-static response, which makes
    the static deflection exact and the 20–1500 Hz receptance within 4.4 % of an FE reference at
    the paper's 2.5 kHz cut-off (pure modal: −5.5 % static at mid-span, 39 %); false is the
    paper's pure modal rail (see docs/track.md).
    """

    n_bays: int = _D["n_bays"]
    sleeper_spacing_m: float = _D["sleeper_spacing_m"]
    sleeper_model: SleeperModel = _D["sleeper_model"]
    sleeper_mass_kg: float = _D["sleeper_mass_kg"]
    sleeper_length_m: float = _D["sleeper_length_m"]
    rail_seat_distance_m: float = _D["rail_seat_distance_m"]
    railpad_stiffness_N_m: float = _D["railpad_stiffness_N_m"]
    railpad_damping_Ns_m: float = _D["railpad_damping_Ns_m"]
    ballast_stiffness_N_m: float = _D["ballast_stiffness_N_m"]
    ballast_damping_Ns_m: float = _D["ballast_damping_Ns_m"]
    rail_mode_cutoff_Hz: float = _D["rail_mode_cutoff_Hz"]
    rail_damping_ratio: float = _D["rail_damping_ratio"]
    rail_static_correction: bool = _D["rail_static_correction"]
    rail_head_height_m: float = _D["rail_head_height_m"]
    rail: RailParameters = field(default_factory=RailParameters)

    def __post_init__(self) -> None:
        s = _SECTION
        # at most 2^53 bays: the count stays exact as a float, so L = n_bays × spacing is a
        # number (a longer track is refused later, with its cost named)
        object.__setattr__(
            self, "n_bays", v.integer(f"{s}.n_bays", self.n_bays, minimum=2, maximum=2**53)
        )
        object.__setattr__(
            self,
            "sleeper_model",
            v.choice(f"{s}.sleeper_model", self.sleeper_model, ("rigid", "half")),
        )
        for name in (
            "sleeper_spacing_m",
            "sleeper_mass_kg",
            "sleeper_length_m",
            "rail_seat_distance_m",
            "railpad_stiffness_N_m",
            "ballast_stiffness_N_m",
            "rail_mode_cutoff_Hz",
        ):
            object.__setattr__(self, name, v.positive(f"{s}.{name}", getattr(self, name)))
        # 0 puts the running surface on the neutral axis: no creepage from the section's rotation
        for name in ("railpad_damping_Ns_m", "ballast_damping_Ns_m", "rail_head_height_m"):
            object.__setattr__(self, name, v.non_negative(f"{s}.{name}", getattr(self, name)))
        object.__setattr__(
            self,
            "rail_damping_ratio",
            v.in_range(
                f"{s}.rail_damping_ratio", self.rail_damping_ratio, 0.0, 1.0, high_open=True
            ),
        )
        if not math.isfinite(self.n_bays * self.sleeper_spacing_m):
            raise ConfigError(
                f"{s}.sleeper_spacing_m",
                f"{self.sleeper_spacing_m!r} m × {self.n_bays} bays is not a finite track length",
            )
        if self.rail_seat_distance_m > self.sleeper_length_m:
            raise ConfigError(
                f"{s}.rail_seat_distance_m",
                f"must be <= sleeper_length_m ({self.sleeper_length_m:g} m), "
                f"got {self.rail_seat_distance_m!r}",
            )
        if not isinstance(self.rail_static_correction, bool):
            raise ConfigError(
                f"{s}.rail_static_correction",
                f"expected true or false, got {self.rail_static_correction!r}",
            )
        if not isinstance(self.rail, RailParameters):
            raise ConfigError(f"{s}.rail", f"expected RailParameters, got {self.rail!r}")

    # Derived quantities (SI).
    @property
    def length_m(self) -> float:
        """Cyclic length L = n_bays × spacing (m)."""
        return self.n_bays * self.sleeper_spacing_m

    @property
    def sleeper_roll_inertia_kg_m2(self) -> float:
        """J = m l²/12 of a uniform bar (kg·m²); used by the rigid model only."""
        return self.sleeper_mass_kg * self.sleeper_length_m**2 / 12.0

    @property
    def sleeper_positions_m(self) -> tuple[float, ...]:
        """x_s = (s + ½)·spacing, so that x = 0 is mid-span (m)."""
        return tuple((s + 0.5) * self.sleeper_spacing_m for s in range(self.n_bays))

    def seat_mass_kg(self, mode: Literal["symmetric", "antisymmetric"]) -> float:
        """Effective sleeper mass per rail seat (kg) for in-phase or anti-phase rail motion.

        Rigid: m/2 in phase; J/(2b²) = m l²/(6 d²) anti-phase (b = d/2, d = rail seat distance).
        Half: m/2 in both cases.
        """
        m = self.sleeper_mass_kg
        if self.sleeper_model == "half" or mode == "symmetric":
            return 0.5 * m
        half_d = 0.5 * self.rail_seat_distance_m
        return self.sleeper_roll_inertia_kg_m2 / (2.0 * half_d**2)

    def sleeper_frequency_Hz(self, mode: Literal["symmetric", "antisymmetric"]) -> float:
        """Sleeper 'absorber' frequency √((k_p + k_b)/m_seat)/(2π) (Hz), docs/physics.md §5."""
        k = self.railpad_stiffness_N_m + self.ballast_stiffness_N_m
        return math.sqrt(k / self.seat_mass_kg(mode)) / (2.0 * math.pi)

    def to_dict(self) -> dict[str, Any]:
        """The ``[track]`` table (with ``rail`` as the ``[track.rail]`` sub-table)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, table: Mapping[str, Any]) -> TrackParameters:
        """Build from the contents of a ``[track]`` table; unknown keys are rejected.

        Missing keys take Table 1's defaults; ``rail`` is the ``[track.rail]`` sub-table.
        """
        if not isinstance(table, Mapping):
            raise ConfigError(_SECTION, f"expected a table, got {table!r}")
        v.check_keys(_SECTION, table, [f.name for f in fields(cls)])
        kwargs = {k: val for k, val in table.items() if k != "rail"}
        rail = RailParameters.from_dict(v.table(_SECTION, table, "rail"))
        return cls(**kwargs, rail=rail)

    @classmethod
    def from_toml(cls, path: str | Path) -> TrackParameters:
        """Read the ``[track]`` table of a TOML file (other top-level tables are ignored)."""
        doc = v.load_toml(path)
        return cls.from_dict(v.table("", doc, _SECTION))
