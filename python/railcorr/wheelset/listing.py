"""The modes listing of the non-rotating wheelset as a results object (``railcorr wheelset
modes``): mass, inertias, mesh, and per mode its frequency, harmonic, family, type, label,
symmetry, pair coupling and damping ratio."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from railcorr.results import Results


@dataclass(frozen=True)
class ModeEntry:
    """One mode of the listing.

    ``f_Hz`` (Hz, 0 for rigid-body modes), harmonic ``n``, ``family`` (``"c"``/``"s"``),
    ``type`` (rigid, torsion, axial, bending, wheel, radial), ``nodal_circles`` (wheel modes,
    else None), ``label``, ``symmetry`` about the mid-plane (``"sym"``/``"anti"``/None), the pair
    coupling ``pair_coupling_g`` = |G̃| between the two members of the pair (–, 0 for n = 0) and
    the modal ``damping_ratio`` (–).
    """

    f_Hz: float
    n: int
    family: str
    type: str
    nodal_circles: int | None
    label: str
    symmetry: str | None
    pair_coupling_g: float
    damping_ratio: float

    def to_dict(self) -> dict[str, Any]:
        """The JSON record (keys as the attribute names)."""
        return {
            "f_Hz": self.f_Hz,
            "n": self.n,
            "family": self.family,
            "type": self.type,
            "nodal_circles": self.nodal_circles,
            "label": self.label,
            "symmetry": self.symmetry,
            "pair_coupling_g": self.pair_coupling_g,
            "damping_ratio": self.damping_ratio,
        }


@dataclass(frozen=True)
class ModeListing(Results):
    """Non-rotating free–free modes of the wheelset with its mass properties.

    Attributes
    ----------
    mass_kg : float
        Mass (kg) from the FE mass matrix.
    inertia_axial_kg_m2, inertia_transverse_kg_m2 : float
        Moments of inertia about the axle and about a diameter through y = 0 (kg m²).
    mesh : dict
        ``{"elements", "nodes", "kind"}``.
    modes : tuple of ModeEntry
        Sorted by frequency (both members of each pair listed; rigid-body modes at 0 Hz).
    """

    FORMAT: ClassVar[str] = "railcorr.wheelset.Modes/1"

    mass_kg: float
    inertia_axial_kg_m2: float
    inertia_transverse_kg_m2: float
    mesh: dict[str, Any]
    modes: tuple[ModeEntry, ...]

    @property
    def n_modes(self) -> int:
        """Number of modes listed."""
        return len(self.modes)

    def to_dict(self) -> dict[str, Any]:
        """``{"mass_kg", "inertia_kg_m2": {"axial", "transverse"}, "n_modes", "mesh", "modes"}``
        (the keys of ``railcorr wheelset modes --json``)."""
        return {
            "mass_kg": self.mass_kg,
            "inertia_kg_m2": {
                "axial": self.inertia_axial_kg_m2,
                "transverse": self.inertia_transverse_kg_m2,
            },
            "n_modes": self.n_modes,
            "mesh": dict(self.mesh),
            "modes": [m.to_dict() for m in self.modes],
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ModeListing:
        """Rebuild from :meth:`to_dict`'s output."""
        modes = tuple(
            ModeEntry(
                f_Hz=float(m["f_Hz"]),
                n=int(m["n"]),
                family=str(m["family"]),
                type=str(m["type"]),
                nodal_circles=None if m["nodal_circles"] is None else int(m["nodal_circles"]),
                label=str(m["label"]),
                symmetry=None if m["symmetry"] is None else str(m["symmetry"]),
                pair_coupling_g=float(m["pair_coupling_g"]),
                damping_ratio=float(m["damping_ratio"]),
            )
            for m in data["modes"]
        )
        inertia = data["inertia_kg_m2"]
        return cls(
            float(data["mass_kg"]),
            float(inertia["axial"]),
            float(inertia["transverse"]),
            dict(data["mesh"]),
            modes,
        )

    def plot(self, ax: Any = None) -> Any:
        """Frequency against harmonic n, one marker per mode shape coloured by type, the
        flexible modes named in a column right of each harmonic's markers (spread so that no
        name overlaps another); returns the axes (a new figure if ``ax`` is None)."""
        from railcorr import plotting
        from railcorr.wheelset.campbell import _COLOURS

        shown = [m for m in self.modes if m.family == "c" or m.n == 0]
        ns = sorted({m.n for m in shown}) or [0]
        ax = plotting.axes(ax, figsize=(max(7.0, 2.1 * len(ns) + 1.2), 5.5))
        for t in sorted({m.type for m in shown}):
            sel = [m for m in shown if m.type == t]
            ax.plot(
                [m.n for m in sel],
                [m.f_Hz for m in sel],
                "o",
                ms=5,
                color=_COLOURS.get(t, "k"),
                label=t,
            )
        top = max((m.f_Hz for m in shown), default=1.0)
        for n in ns:
            items: list[tuple[float, str, Any]] = []
            for m in sorted((m for m in shown if m.n == n), key=lambda m: m.f_Hz):
                if m.type == "rigid":
                    continue
                # Near-equal modes of one n (the sym/anti twins of a wheel mode) share one label.
                if items and abs(items[-1][0] - m.f_Hz) < 0.01 * top:
                    f, t, c = items[-1]
                    items[-1] = (f, f"{t} / {m.label.split()[-1]}", c)
                else:
                    items.append((m.f_Hz, m.label, _COLOURS.get(m.type, "k")))
            plotting.label_column(ax, items, x=n, fontsize=6.5)
        ax.set_ylim(0.0, 1.05 * top if top > 0 else 1.0)
        ax.set_xticks(range(min(ns), max(ns) + 1))
        ax.set_xlim(min(ns) - 0.3, max(ns) + 0.7)
        ax.set_xlabel("Fourier harmonic n (nodal diameters)")
        ax.set_ylabel("frequency f [Hz]")
        ax.set_title(
            f"Wheelset modes: {self.mass_kg:.0f} kg, I_axial {self.inertia_axial_kg_m2:.1f} kg m², "
            f"I_transverse {self.inertia_transverse_kg_m2:.1f} kg m²",
            loc="left",
        )
        ax.grid(True, alpha=0.25)
        return ax


def list_modes(built: Any) -> ModeListing:
    """The :class:`ModeListing` of a :class:`~railcorr.wheelset.config.BuiltWheelset`."""
    from railcorr.wheelset.rotating import fe_mass_properties

    ms, lab = built.modes, built.labels
    mp = fe_mass_properties(ms)
    G = built.model.matrices.G
    order = np.lexsort((ms.family, ms.n, ms.omega))
    entries = []
    for i in order.tolist():
        partner = np.nonzero((ms.shape == ms.shape[i]) & (ms.family != ms.family[i]))[0]
        g = float(abs(G[i, partner[0]])) if ms.n[i] > 0 and partner.size else 0.0
        entries.append(
            ModeEntry(
                f_Hz=float(ms.f_Hz[i]),
                n=int(ms.n[i]),
                family=str(ms.family[i]),
                type=str(lab.type[i]),
                nodal_circles=int(lab.nodal_circles[i]) if lab.type[i] == "wheel" else None,
                label=str(lab.label[i]),
                symmetry=str(lab.symmetry[i]) or None,
                pair_coupling_g=g,
                damping_ratio=float(built.model.damping_ratio[i]),
            )
        )
    return ModeListing(
        mp.mass,
        mp.inertia_axial,
        mp.inertia_transverse,
        {"elements": ms.mesh.n_elements, "nodes": ms.mesh.n_nodes, "kind": ms.mesh.kind},
        tuple(entries),
    )
