"""Results objects of the track model: the point receptance of ``railcorr track receptance``."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from railcorr.results import Results

ComplexArray = NDArray[np.complex128]
FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class Receptance(Results):
    """Point receptances w(x)/F(x) of the loaded rail (m/N, e^{iωt}, w down +), one column per
    position, for ``load_case`` "symmetric" or "single", with the track's characteristic
    frequencies (``track``, Hz)."""

    FORMAT: ClassVar[str] = "railcorr.track.Receptance/1"

    f_Hz: FloatArray
    labels: tuple[str, ...]
    x_m: FloatArray
    H: ComplexArray  # (n_f, n_x)
    load_case: str
    track: dict[str, Any]

    def to_dict(self) -> dict[str, Any]:
        """The ``railcorr track receptance --json`` content (without provenance)."""
        return {
            "f_Hz": self.f_Hz.tolist(),
            "receptance": {
                lab: {"re": self.H[:, c].real.tolist(), "im": self.H[:, c].imag.tolist()}
                for c, lab in enumerate(self.labels)
            },
            "receptance_unit": "m/N",
            "load": self.load_case,
            "x_m": self.x_m.tolist(),
            "track": dict(self.track),
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Receptance:
        labels = tuple(data["receptance"])
        H = np.stack(
            [
                np.asarray(data["receptance"][lab]["re"])
                + 1j * np.asarray(data["receptance"][lab]["im"])
                for lab in labels
            ],
            axis=1,
        )
        return cls(
            np.asarray(data["f_Hz"], dtype=float),
            labels,
            np.asarray(data.get("x_m", [float(x) for x in labels]), dtype=float),
            H,
            str(data["load"]),
            dict(data["track"]),
        )

    def plot(self, ax: Any = None, *, key: bool = True) -> Any:
        """|H| on log axes (Hz, m/N) with the pinned–pinned and sleeper frequencies marked and
        tagged above the data area, and (``key``) a key beside it naming them (phase: use
        :meth:`plot_phase`); returns the axes."""
        from railcorr import plotting

        ax = plotting.axes(ax, figsize=(8.0, 4.5))
        for c, lab in enumerate(self.labels):
            st = plotting.series_markers(self.H[:, c])
            ax.plot(self.f_Hz, np.abs(self.H[:, c]), label=f"x = {lab} m", lw=1.2, **st)
        ax.set_xlim(float(self.f_Hz[0]), float(self.f_Hz[-1]))
        plotting.frequency_axis(ax)
        plotting.log_axis(ax, "y", label="|receptance| [m/N]")
        groups = plotting.mark_references(ax, self._references())
        ax.set_title(f"Cyclic track point receptance, {self.load_case} load", loc="left")
        ax.grid(True, which="major", alpha=0.25)
        if key:
            plotting.add_key(ax, series_from=ax, groups=groups)
        return ax

    def plot_phase(self, ax: Any = None) -> Any:
        """The phase (deg) against frequency, the same frequencies marked; returns the axes."""
        from railcorr import plotting

        ax = plotting.axes(ax, figsize=(8.0, 4.5))
        for c, lab in enumerate(self.labels):
            st = plotting.series_markers(self.H[:, c])
            ax.plot(
                self.f_Hz, np.degrees(np.angle(self.H[:, c])), label=f"x = {lab} m", lw=1.2, **st
            )
        ax.set_xlim(float(self.f_Hz[0]), float(self.f_Hz[-1]))
        plotting.frequency_axis(ax)
        plotting.mark_references(ax, self._references(), tags=False)
        ax.set_ylabel("phase [deg]")
        ax.set_ylim(-185.0, 185.0)
        ax.set_yticks([-180, -90, 0, 90, 180])
        ax.grid(True, which="major", alpha=0.25)
        return ax

    def figure(self) -> Any:
        """The figure ``railcorr track receptance --plot`` writes: |H| (:meth:`plot`) over the
        phase (:meth:`plot_phase`), sharing the frequency axis."""
        from railcorr import plotting

        fig, axs = plotting.figure(2, 1, figsize=(8.5, 6.5), sharex=True)
        self.plot(axs[0, 0])
        self.plot_phase(axs[1, 0])
        axs[0, 0].set_xlabel("")
        return fig

    def _references(self) -> list[Any]:
        from railcorr.plotting import Reference

        tr = self.track
        refs = [
            Reference("pinned-pinned", tr["pinned_pinned_Hz"], "$f_{pp}$"),
            Reference("sleeper (in phase)", tr["sleeper_symmetric_Hz"], "$f_s$"),
        ]
        if self.load_case == "single":
            refs.append(Reference("sleeper (anti-phase)", tr["sleeper_antisymmetric_Hz"], "$f_s'$"))
        return refs
