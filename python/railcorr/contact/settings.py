"""The ``[contact]`` section of the coupled case: which contact model, its mesh and solver.

Keys (units in the names): ``model`` ("kalker" | "hertz-fastsim"), ``element_size_m``,
``friction``, ``curvature_radius_x_m``, ``curvature_radius_y_m``, ``youngs_modulus_Pa``,
``poisson_ratio``, ``tolerance``, ``max_iterations``, ``margin``, ``scheme`` ("bdf3" | "bdf2" |
"paper"), ``rolling`` ("transient" | "steady", Kalker only), ``fastsim_strips``. Defaults:
``railcorr/data/defaults/contact.toml`` (the material keys: ``material.toml``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Self

from railcorr import _validation as v
from railcorr._defaults import section_defaults
from railcorr._section import Section
from railcorr.contact.kernel import MAX_ITERATIONS, Geometry
from railcorr.errors import ConfigError
from railcorr.material import Material

_D = section_defaults("contact")
MODELS = ("kalker", "hertz-fastsim")
SCHEMES = ("bdf3", "bdf2", "paper")
ROLLINGS = ("transient", "steady")
_MATERIAL_KEYS = ("youngs_modulus_Pa", "poisson_ratio")


@dataclass(frozen=True)
class ContactSettings(Section):
    """The wheel–rail contact of the coupled simulation (paper §2.3)."""

    SECTION = "contact"

    model: str = _D["model"]
    element_size_m: float = _D["element_size_m"]
    friction: float = _D["friction"]
    curvature_radius_x_m: float = _D["curvature_radius_x_m"]
    curvature_radius_y_m: float = _D["curvature_radius_y_m"]
    material: Material = field(default_factory=Material)
    tolerance: float = _D["tolerance"]
    max_iterations: int = _D["max_iterations"]
    margin: float = _D["margin"]
    scheme: str = _D["scheme"]
    rolling: str = _D["rolling"]
    fastsim_strips: int = _D["fastsim_strips"]

    def __post_init__(self) -> None:
        s = self.SECTION
        set_ = object.__setattr__
        set_(self, "model", v.choice(f"{s}.model", self.model, MODELS))
        set_(self, "element_size_m", v.positive(f"{s}.element_size_m", self.element_size_m))
        set_(self, "friction", v.positive(f"{s}.friction", self.friction))
        for k in ("curvature_radius_x_m", "curvature_radius_y_m"):
            set_(self, k, v.positive(f"{s}.{k}", getattr(self, k)))
        if not isinstance(self.material, Material):
            raise ConfigError(f"{s}.material", f"expected a Material, got {self.material!r}")
        set_(
            self,
            "tolerance",
            v.in_range(f"{s}.tolerance", self.tolerance, 0.0, 1.0, low_open=True, high_open=True),
        )
        set_(
            self,
            "max_iterations",
            v.integer(
                f"{s}.max_iterations", self.max_iterations, minimum=1, maximum=MAX_ITERATIONS
            ),
        )
        set_(self, "margin", v.in_range(f"{s}.margin", self.margin, 1.0, 10.0))
        set_(self, "scheme", v.choice(f"{s}.scheme", self.scheme, SCHEMES))
        set_(self, "rolling", v.choice(f"{s}.rolling", self.rolling, ROLLINGS))
        if self.rolling == "steady" and self.model != "kalker":
            raise ConfigError(
                f"{s}.rolling",
                f'"steady" is Kalker\'s steady rolling per step (model = "kalker"); '
                f'model {self.model!r} takes only "transient"',
            )
        set_(
            self,
            "fastsim_strips",
            v.integer(f"{s}.fastsim_strips", self.fastsim_strips, minimum=4, maximum=400),
        )

    @property
    def geometry(self) -> Geometry:
        """The combined curvature radii of the undeformed surfaces."""
        return Geometry(self.curvature_radius_x_m, self.curvature_radius_y_m)

    @classmethod
    def keys(cls) -> tuple[str, ...]:
        return tuple(k for k in super().keys() if k != "material") + _MATERIAL_KEYS

    @classmethod
    def from_dict(cls, table: Mapping[str, Any]) -> Self:
        if not isinstance(table, Mapping):
            raise ConfigError(cls.SECTION, f"expected a table, got {v._short(table)}")
        v.check_keys(cls.SECTION, table, cls.keys())
        rest = {k: val for k, val in table.items() if k not in _MATERIAL_KEYS}
        return cls(**rest, material=Material.from_dict(table, section=cls.SECTION))

    def to_dict(self) -> dict[str, Any]:
        out = super().to_dict()
        mat = out.pop("material")
        out.update({k: getattr(mat, k) for k in _MATERIAL_KEYS})
        return out
