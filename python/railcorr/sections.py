"""The case's own sections: the vehicle, the rails' contact conditions, and the run.

``[vehicle]`` (:class:`Vehicle`), ``[rails]`` (:class:`Rails`) and ``[run]`` (:class:`RunSettings`)
belong to no single model: they live beside the case (:mod:`railcorr.case`), below every engine
(interaction, growth, sweep, screening), which import them from here;
defaults in ``railcorr/data/defaults/{vehicle,rails,run}.toml``. Rail 0 is the low (inner) rail,
rail 1 the high (outer) rail of the paper's curve (Figure 7); per-rail keys are lists
``[rail 0, rail 1]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from railcorr import _validation as v
from railcorr._defaults import section_defaults
from railcorr._section import Section
from railcorr.errors import ConfigError

_DV = section_defaults("vehicle")
_DR = section_defaults("rails")
_DRUN = section_defaults("run")

WHEELSETS = ("flexible", "rigid")
#: How a time step couples the contact forces to the structures (``[run] coupling``).
COUPLINGS = ("auto", "explicit", "implicit")
#: Fastest vehicle accepted, km/h: far above any railway, far below a typo's 1e6.
MAX_SPEED_KMH = 1000.0
#: Most simulated passages of one run (``[run] passages``, ``--passages``).
MAX_PASSAGES = 10**6


def _set(obj: Any, name: str, value: Any) -> None:
    object.__setattr__(obj, name, value)


@dataclass(frozen=True)
class Vehicle(Section):
    """The wheelset with its share of the car body's weight (paper §2.2, Table 2).

    The primary suspension isolates the body above 20 Hz, so the journals carry constant forces:
    ``axle_load_N`` is the total static load on the rails (the journals carry it less the
    wheelset's weight), hence a mean contact force of axle_load_N/2 per wheel. ``wheelset``:
    "flexible" (the rotating modal model of ``[wheelset]``, eq 3) or "rigid" (bounce and roll with
    ``wheelset_mass_kg`` and ``wheelset_roll_inertia_kg_m2``).
    """

    SECTION = "vehicle"

    speed_kmh: float = _DV["speed_kmh"]
    wheelset: str = _DV["wheelset"]
    axle_load_N: float = _DV["axle_load_N"]
    wheelset_mass_kg: float = _DV["wheelset_mass_kg"]
    wheelset_roll_inertia_kg_m2: float = _DV["wheelset_roll_inertia_kg_m2"]
    gravity_m_s2: float = _DV["gravity_m_s2"]

    def __post_init__(self) -> None:
        s = self.SECTION
        _set(
            self,
            "speed_kmh",
            v.in_range(f"{s}.speed_kmh", self.speed_kmh, 0.0, MAX_SPEED_KMH, low_open=True),
        )
        _set(self, "wheelset", v.choice(f"{s}.wheelset", self.wheelset, WHEELSETS))
        for k in ("axle_load_N", "wheelset_mass_kg", "wheelset_roll_inertia_kg_m2"):
            _set(self, k, v.positive(f"{s}.{k}", getattr(self, k)))
        _set(self, "gravity_m_s2", v.non_negative(f"{s}.gravity_m_s2", self.gravity_m_s2))

    @property
    def speed_m_s(self) -> float:
        """V, m/s."""
        return self.speed_kmh / 3.6


@dataclass(frozen=True)
class Rails(Section):
    """Per-rail contact conditions and the rail surface mesh (paper §3.2, §4.1).

    ``mean_creepage_x``/``mean_creepage_y`` (–) and ``spin_per_m`` (1/m): the prescribed mean
    creepages ``[rail 0, rail 1]`` (paper: +0.2 % on the low rail, −0.2 % on the high rail);
    the dynamic part is added by the interaction. The rail surface mesh: ``band_half_width_m``
    across the running band at ``lateral_spacing_m``, and ``nodes_per_element`` rail nodes per
    contact element side along the rail (spacing l/m ≤ l).
    """

    SECTION = "rails"

    mean_creepage_x: tuple[float, float] = tuple(_DR["mean_creepage_x"])
    mean_creepage_y: tuple[float, float] = tuple(_DR["mean_creepage_y"])
    spin_per_m: tuple[float, float] = tuple(_DR["spin_per_m"])
    band_half_width_m: float = _DR["band_half_width_m"]
    lateral_spacing_m: float = _DR["lateral_spacing_m"]
    nodes_per_element: int = _DR["nodes_per_element"]

    def __post_init__(self) -> None:
        s = self.SECTION
        for k in ("mean_creepage_x", "mean_creepage_y", "spin_per_m"):
            _set(self, k, v.pair(f"{s}.{k}", getattr(self, k)))
        for k in ("mean_creepage_x", "mean_creepage_y"):
            for r, c in enumerate(getattr(self, k)):
                if abs(c) >= 1.0:
                    raise ConfigError(f"{s}.{k}[{r}]", f"must be in (-1, 1), got {c!r}")
        _set(
            self, "band_half_width_m", v.positive(f"{s}.band_half_width_m", self.band_half_width_m)
        )
        _set(
            self,
            "lateral_spacing_m",
            v.in_range(
                f"{s}.lateral_spacing_m",
                self.lateral_spacing_m,
                0.0,
                self.band_half_width_m,
                low_open=True,
            ),
        )
        _set(
            self,
            "nodes_per_element",
            v.integer(f"{s}.nodes_per_element", self.nodes_per_element, minimum=1, maximum=16),
        )
        # the band is ±n Δy: a width that is no multiple of the spacing would be cut silently
        n = self.band_half_width_m / self.lateral_spacing_m
        if abs(n - round(n)) > 1e-6 * max(n, 1.0):
            lo = math.floor(n) * self.lateral_spacing_m
            raise ConfigError(
                f"{s}.band_half_width_m",
                f"{self.band_half_width_m!r} m is not a multiple of rails.lateral_spacing_m "
                f"({self.lateral_spacing_m!r} m): give {lo:.6g} or "
                f"{lo + self.lateral_spacing_m:.6g} m",
            )

    @property
    def lateral_nodes_m(self) -> tuple[float, ...]:
        """Lateral positions of the rail surface nodes, m (0 = centre line of the band)."""
        n = round(self.band_half_width_m / self.lateral_spacing_m)
        return tuple(j * self.lateral_spacing_m for j in range(-n, n + 1))


@dataclass(frozen=True)
class RunSettings(Section):
    """How long a passage runs and how passages are repeated.

    ``run_in_m``: distance rolled before the recorded lap (the start is the static and steady
    rolling equilibrium); ``step_m``: distance per time step, None = the contact element side
    (required by the Kalker model; the Hertz model may refine it); ``passages``: simulated
    passages of ``railcorr run``; ``passages_per_update``: real passages one simulated passage
    stands for (N_u of eq 20's update z_n = z_{n−1} − N_u Δz); ``coupling``: "explicit" takes
    the other forces of a step (the tangential ones, the other wheel's) from the last steps,
    "implicit" iterates the step until every contact force agrees with the structures' response
    to it (low speeds), "auto" the implicit step above an explicit loop gain of 1
    (docs/interaction.md, "Low speeds").
    """

    SECTION = "run"

    run_in_m: float = _DRUN["run_in_m"]
    step_m: float | None = _DRUN.get("step_m")
    passages: int = _DRUN["passages"]
    passages_per_update: float = _DRUN["passages_per_update"]
    coupling: str = _DRUN["coupling"]

    def __post_init__(self) -> None:
        s = self.SECTION
        _set(self, "run_in_m", v.non_negative(f"{s}.run_in_m", self.run_in_m))
        _set(self, "coupling", v.choice(f"{s}.coupling", self.coupling, COUPLINGS))
        if self.step_m is not None:
            _set(self, "step_m", v.positive(f"{s}.step_m", self.step_m))
        _set(
            self,
            "passages",
            v.integer(f"{s}.passages", self.passages, minimum=1, maximum=MAX_PASSAGES),
        )
        _set(
            self,
            "passages_per_update",
            v.in_range(f"{s}.passages_per_update", self.passages_per_update, 1.0, 1e9),
        )

    def to_dict(self) -> dict[str, Any]:
        out = super().to_dict()
        if out["step_m"] is None:
            del out["step_m"]  # TOML has no null: absent means "the element side"
        return out
