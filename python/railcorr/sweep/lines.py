"""The lines a growth map is read against: frequencies that fix corrugation wavelengths.

A corrugation whose wavelength λ is excited at a fixed frequency f moves with the speed,
λ = V/f: on a map over speed and wavelength it is a line through the origin. The lines drawn:

* the wheelset's **Campbell crossings** (two lines of the rotating wheelset meeting, e.g. the
  paper's B-F: the backward (0,2) wheel mode × the forward 3rd bending at 142 km/h, 360.8 Hz;
  :func:`railcorr.wheelset.campbell`), each at its frequency with its crossing speed marked;
  named by the two whirls (``B`` backward, ``F`` forward, ``0`` for n = 0), the wheel mode first;
* the track's **pinned–pinned** frequency (one bay of the rail between two sleepers,
  :func:`railcorr.track.modes.pinned_pinned_frequency_Hz`) and its **sleeper** resonances
  (in phase and anti-phase, :meth:`TrackParameters.sleeper_frequency_Hz`);
* the **sleeper passing** f_sp = V/s: its wavelength is the sleeper spacing s at every speed, a
  constant-wavelength line.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from railcorr.case import Case

#: Frequency range of the Campbell crossings drawn (Hz): the band of corrugation (paper §1).
CROSSING_RANGE_HZ = (50.0, 2500.0)
#: Speed resolution of the Campbell diagram the crossings are found on (km/h).
CAMPBELL_STEP_KMH = 1.0


@dataclass(frozen=True)
class CharacteristicLine:
    """One line of a growth map: ``f_Hz`` (a constant-frequency line λ = V/f) or
    ``wavelength_m`` (a constant-wavelength line), the other NaN; ``speed_kmh`` the speed of a
    Campbell crossing (NaN for the others); ``kind`` "crossing", "track" or "sleeper passing"."""

    label: str
    kind: str
    f_Hz: float = math.nan
    wavelength_m: float = math.nan
    speed_kmh: float = math.nan

    def wavelength_at(self, speed_kmh: np.ndarray) -> np.ndarray:
        """λ (m) of the line at each speed."""
        v = np.asarray(speed_kmh, dtype=float) / 3.6
        if math.isfinite(self.wavelength_m):
            return np.full_like(v, self.wavelength_m)
        return v / self.f_Hz


def track_lines(case: Case) -> list[CharacteristicLine]:
    """Pinned–pinned, the sleeper resonances and the sleeper passing of ``case``'s track."""
    from railcorr.track.modes import pinned_pinned_frequency_Hz

    tp = case.track
    return [
        CharacteristicLine(
            "pinned-pinned",
            "track",
            f_Hz=pinned_pinned_frequency_Hz(tp.rail, tp.sleeper_spacing_m),
        ),
        CharacteristicLine(
            "sleeper (in phase)", "track", f_Hz=tp.sleeper_frequency_Hz("symmetric")
        ),
        CharacteristicLine(
            "sleeper (anti-phase)", "track", f_Hz=tp.sleeper_frequency_Hz("antisymmetric")
        ),
        CharacteristicLine("f_sp", "sleeper passing", wavelength_m=tp.sleeper_spacing_m),
    ]


def _whirl(branch_whirl: str | None) -> str:
    return {"forward": "F", "backward": "B"}.get(branch_whirl or "", "0")


def crossing_lines(case: Case, speed_range_kmh: tuple[float, float]) -> list[CharacteristicLine]:
    """The Campbell crossings of ``case``'s flexible wheelset between the speeds given (none for
    the rigid wheelset), in :data:`CROSSING_RANGE_HZ`."""
    if case.vehicle.wheelset != "flexible":
        return []
    from railcorr.wheelset import campbell
    from railcorr.wheelset.cache import cached_wheelset

    lo, hi = speed_range_kmh
    n = max(2, min(400, math.ceil((hi - lo) / CAMPBELL_STEP_KMH) + 1))
    speeds = np.linspace(max(lo, 1.0), max(hi, lo + 1.0), n)
    model = cached_wheelset(case.wheelset).model
    cb = campbell(model, speeds)
    by_label = {b.label: b for b in cb.branches}
    out: list[CharacteristicLine] = []
    for c in cb.crossings(*CROSSING_RANGE_HZ):
        a, b = (by_label[m] for m in c.modes)
        if b.type == "wheel" and a.type != "wheel":
            a, b = b, a
        name = f"{_whirl(a.whirl)}-{_whirl(b.whirl)} {c.f_Hz:.0f} Hz"
        # a wheel mode's symmetric and antisymmetric twins (0.01 Hz apart) cross the same
        # line at the same speed: one line
        if any(o.label == name and abs(o.speed_kmh - c.speed_kmh) < 0.5 for o in out):
            continue
        out.append(CharacteristicLine(name, "crossing", f_Hz=c.f_Hz, speed_kmh=c.speed_kmh))
    return out


def characteristic_lines(
    case: Case, speed_range_kmh: tuple[float, float]
) -> list[CharacteristicLine]:
    """Every line of a growth map over the speeds given (module docstring)."""
    return crossing_lines(case, speed_range_kmh) + track_lines(case)


__all__ = ["CharacteristicLine", "characteristic_lines", "crossing_lines", "track_lines"]
