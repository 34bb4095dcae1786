"""The case file of the coupled simulation: one TOML composing every model's section.

Sections (each optional; units in the key names; see docs/case.md):

``[vehicle]`` :class:`~railcorr.sections.Vehicle` · ``[wheelset]``
:class:`~railcorr.wheelset.WheelsetConfig` · ``[track]`` :class:`~railcorr.track.TrackParameters`
· ``[contact]`` :class:`~railcorr.contact.settings.ContactSettings` · ``[rails]``
:class:`~railcorr.sections.Rails` · ``[irregularity]``
:class:`~railcorr.surface.IrregularitySpec` · ``[wear]`` :class:`~railcorr.wear.WearParameters`
· ``[run]`` :class:`~railcorr.sections.RunSettings`.

A partial file is completed from the built-in defaults (``railcorr/data/defaults/*.toml``),
section by section and key by key, and :attr:`Case.notes` says what was taken from them.
Unknown sections and keys are rejected by name. :meth:`Case.to_toml` writes the resolved case
back, so that every output can echo its full input; reading that echo gives the same case.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import tomli_w

from railcorr import _validation as v
from railcorr.contact.settings import ContactSettings
from railcorr.errors import ConfigError
from railcorr.sections import Rails, RunSettings, Vehicle
from railcorr.surface import IrregularitySpec
from railcorr.track import TrackParameters
from railcorr.wear.archard import WearParameters
from railcorr.wheelset import WheelsetConfig

#: The sections of a case file, in the order of the data flow.
SECTIONS = ("vehicle", "wheelset", "track", "contact", "rails", "irregularity", "wear", "run")


_PARSERS: Mapping[str, Callable[[Mapping[str, Any]], Any]] = {
    "vehicle": Vehicle.from_dict,
    "wheelset": WheelsetConfig.from_dict,
    "track": TrackParameters.from_dict,
    "contact": ContactSettings.from_dict,
    "rails": Rails.from_dict,
    "irregularity": IrregularitySpec.from_dict,
    "wear": WearParameters.from_dict,
    "run": RunSettings.from_dict,
}


@dataclass(frozen=True)
class Case:
    """A resolved case: every section validated, every key filled in.

    ``base_dir`` is the folder relative paths of the file refer to (irregularity profiles);
    ``notes`` lists what was completed from the built-in defaults (not part of the case).
    """

    vehicle: Vehicle = field(default_factory=Vehicle)
    wheelset: WheelsetConfig = field(default_factory=lambda: WheelsetConfig.from_dict({}))
    track: TrackParameters = field(default_factory=TrackParameters)
    contact: ContactSettings = field(default_factory=ContactSettings)
    rails: Rails = field(default_factory=Rails)
    irregularity: IrregularitySpec = field(default_factory=IrregularitySpec)
    wear: WearParameters = field(default_factory=WearParameters)
    run: RunSettings = field(default_factory=RunSettings)
    base_dir: Path | None = field(default=None, compare=False)
    notes: tuple[str, ...] = field(default=(), compare=False)

    # ------------------------------------------------------------------ derived quantities
    @property
    def step_m(self) -> float:
        """Distance per time step: ``[run] step_m``, else the contact element side (m)."""
        return self.run.step_m if self.run.step_m is not None else self.contact.element_size_m

    @property
    def rail_spacing_m(self) -> float:
        """Node spacing of the rail surface mesh along the rail, l / nodes_per_element (m)."""
        return self.contact.element_size_m / self.rails.nodes_per_element

    # ------------------------------------------------------------------ reading
    @classmethod
    def from_dict(cls, doc: Mapping[str, Any], *, base_dir: str | Path | None = None) -> Case:
        """Validate a parsed TOML document (unknown sections and keys are errors)."""
        if not isinstance(doc, Mapping):
            raise ConfigError("case", f"expected a table of sections, got {v._short(doc)}")
        unknown = sorted(set(doc) - set(SECTIONS))
        if unknown:
            raise ConfigError(
                unknown[0], f"unknown section; the sections of a case are {', '.join(SECTIONS)}"
            )
        values: dict[str, Any] = {}
        whole: list[str] = []
        partial: list[str] = []
        for name in SECTIONS:
            table = v.table("", doc, name)
            values[name] = _PARSERS[name](table)
            if name not in doc:
                whole.append(f"[{name}]")
            else:
                missing = _missing_keys(name, table, values[name])
                if missing:
                    partial.append(f"[{name}] {len(missing)} of {len(missing) + len(table)}")
        notes: list[str] = []
        if whole:
            notes.append(f"built-in defaults for the sections {', '.join(whole)}")
        if partial:
            notes.append(
                f"keys completed from the built-in defaults: {', '.join(partial)} "
                "(the resolved case is echoed in every output)"
            )
        wm, cm = values["wheelset"].material, values["contact"].material
        if (wm.youngs_modulus_Pa, wm.poisson_ratio) != (cm.youngs_modulus_Pa, cm.poisson_ratio):
            notes.append(
                "the contact's elastic constants (contact.youngs_modulus_Pa = "
                f"{cm.youngs_modulus_Pa:g}, poisson_ratio = {cm.poisson_ratio:g}) differ from the "
                f"wheelset's ({wm.youngs_modulus_Pa:g}, {wm.poisson_ratio:g}): each model uses "
                "its own"
            )
        case = cls(
            **values,
            base_dir=None if base_dir is None else Path(base_dir),
            notes=tuple(notes),
        )
        case.check()
        return case

    @classmethod
    def from_toml(cls, path: str | Path | None = None) -> Case:
        """Read a case file (None: the built-in default case)."""
        if path is None:
            return cls.from_dict({})
        p = Path(path)
        return cls.from_dict(v.load_toml(p), base_dir=p.resolve().parent)

    def check(self) -> None:
        """Consistency between sections (each section has checked itself)."""
        l = self.contact.element_size_m
        step = self.step_m
        if self.contact.model == "kalker" and abs(step - l) > 1e-9 * l:
            raise ConfigError(
                "run.step_m",
                f"must equal contact.element_size_m ({l:g} m) with model = 'kalker' (one element "
                f"side per step, so the previous tractions are a lattice shift), got {step!r}",
            )
        if step > l * (1 + 1e-9):
            raise ConfigError(
                "run.step_m", f"must be <= contact.element_size_m ({l:g} m), got {step!r}"
            )
        # a rail grid much finer than the contact's own points only interpolates: refuse it
        row = math.sqrt(3.0) / 2.0 * l
        if self.rails.lateral_spacing_m < row / 4.0 * (1 - 1e-9):
            raise ConfigError(
                "rails.lateral_spacing_m",
                f"{self.rails.lateral_spacing_m!r} m is finer than the contact data allow "
                f"(a quarter of the lattice's row spacing, {row / 4.0:.3g} m, at "
                f"contact.element_size_m = {l:g} m)",
            )
        r_contact = self.contact.geometry.curvature_radius_x_m
        r_wheel = self.wheelset.rolling_radius
        if abs(r_contact - r_wheel) > 1e-6 * r_wheel:
            raise ConfigError(
                "contact.curvature_radius_x_m",
                f"{r_contact!r} m differs from wheelset.rolling_radius_m ({r_wheel!r} m): on a "
                "straight rail the contact's radius along x is the wheel's rolling radius; give "
                "both the same value",
            )
        if self.rails.nodes_per_element > 4:
            raise ConfigError(
                "rails.nodes_per_element",
                f"{self.rails.nodes_per_element} rail nodes per element side is finer than the "
                "contact data allow (at most 4)",
            )
        L = self.track.length_m
        n = round(L / step)
        if abs(n * step - L) > 1e-9 * L:
            raise ConfigError(
                "run.step_m",
                f"must divide the track length {L:g} m into whole steps (cyclic track), "
                f"got {step!r}",
            )
        v.time_budget(
            "run.run_in_m",
            (self.run.run_in_m + L) / step * 1e-3,
            f"a passage of {(self.run.run_in_m + L) / step:.3g} steps",
            limit_s=30 * 86400.0,
        )

    # ------------------------------------------------------------------ writing
    def to_dict(self) -> dict[str, Any]:
        """The resolved case as TOML tables (every key of every section)."""
        return {
            "vehicle": self.vehicle.to_dict(),
            "wheelset": self.wheelset.to_dict(),
            "track": self.track.to_dict(),
            "contact": self.contact.to_dict(),
            "rails": self.rails.to_dict(),
            "irregularity": self.irregularity.to_dict(),
            "wear": self.wear.to_dict(),
            "run": self.run.to_dict(),
        }

    def to_toml(self) -> str:
        """The resolved case as a TOML document (the input echo of every output)."""
        from railcorr import __version__

        head = f"# railcorr {__version__}: resolved case (every key, defaults filled in)\n"
        return head + tomli_w.dumps(self.to_dict())

    def input_files(self) -> dict[str, dict[str, str]]:
        """The files the case reads besides itself (irregularity profiles), per field: the
        resolved path and its SHA-256, for the outputs' echo (a relative path alone would not
        say which profile a result came from)."""
        irr = self.irregularity
        if irr.kind != "file":
            return {}
        base = self.base_dir if self.base_dir is not None else Path.cwd()
        fields = {"irregularity.path_rail0": irr.path_rail0}
        if not irr.same_on_both_rails:
            fields["irregularity.path_rail1"] = irr.path_rail1
        out = {}
        for name, rel in fields.items():
            p = Path(rel) if Path(rel).is_absolute() else base / rel
            try:
                digest = hashlib.sha256(p.read_bytes()).hexdigest()
            except OSError as exc:
                raise ConfigError(name, f"cannot read {p}: {exc.strerror or exc}") from None
            out[name] = {"path": str(p), "sha256": digest}
        return out

    def replace(self, **sections: Any) -> Case:
        """A copy with some sections replaced (checked again)."""
        case = dataclasses.replace(self, **sections)
        case.check()
        return case


def _missing_keys(name: str, table: Mapping[str, Any], section: Any) -> list[str]:
    full = section.to_dict()
    out = []
    for k, val in full.items():
        if k not in table:
            out.append(k)
        elif isinstance(val, dict) and isinstance(table[k], Mapping):
            out += [f"{k}.{kk}" for kk in val if kk not in table[k]]
    return out
