"""The screening model against `railcorr run` (docs/screening.md §8): W measured on small
multisine roughness by the time domain, and W of the linear model at the same lines.

A profile of a few sinusoids (amplitude ``amp`` each, random phases) on lines m of the cyclic
track (λ = L/m) is rolled over for one passage after the run-in; the time domain's W per line
is the ratio of the wear's Fourier coefficient to the profile's, per rail. Lines are chosen so
that the sleeper-passing parametric excitation (which moves a line m to m ± n N_bays) neither
lands on a line nor on another line's sideband: m ≢ 0 and pairwise m − m′ ≢ 0 (mod N_bays).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from railcorr.case import Case
from railcorr.errors import ConfigError

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]


def check_lines(lines: list[int], n_bays: int) -> None:
    """Refuse lines on a sleeper harmonic or beating with each other through one."""
    for i, m in enumerate(lines):
        if m <= 0 or m % n_bays == 0:
            raise ConfigError("lines", f"line {m} is on a sleeper harmonic (N_bays = {n_bays})")
        for m2 in lines[i + 1 :]:
            if (m - m2) % n_bays == 0:
                raise ConfigError(
                    "lines", f"lines {m} and {m2} beat through the sleepers (N_bays = {n_bays})"
                )


def multisine_case(case: Case, lines: list[int], amp_m: float, folder: Path, seed: int = 1) -> Case:
    """``case`` with a sum of sinusoids of amplitude ``amp_m`` on ``lines`` on both rails (a
    profile file written in ``folder``)."""
    L = case.track.length_m
    dx = case.rail_spacing_m
    x = np.arange(round(L / dx)) * dx
    ph = np.random.default_rng(seed).uniform(0, 2 * np.pi, len(lines))
    z = np.zeros_like(x)
    for m, p in zip(lines, ph, strict=True):
        z += amp_m * np.cos(2 * np.pi * m * x / L + p)
    folder.mkdir(parents=True, exist_ok=True)
    prof = folder / "profile.csv"
    np.savetxt(prof, np.column_stack([x, z]), delimiter=",", header="x_m,z_m", comments="")
    doc = case.to_dict()
    doc["irregularity"] = {"kind": "file", "path_rail0": str(prof), "same_on_both_rails": True}
    return Case.from_dict(doc)


def time_domain_W(case: Case, out: Path, lines: list[int], wheelset: Any = None) -> ComplexArray:
    """W per rail and line (2, n) of one passage of `railcorr run` on ``case`` (its profile the
    lines' multisine)."""
    from railcorr.growth import run_growth
    from railcorr.interaction import Passage

    res = run_growth(case, out, passage=Passage(case, wheelset=wheelset))
    W = np.zeros((2, len(lines)), dtype=complex)
    for r in (0, 1):
        P = np.fft.rfft(res.profiles[0, r])
        Wf = np.fft.rfft(res.wear[0, r])
        W[r] = [Wf[m] / P[m] for m in lines]
    return W


@dataclass(frozen=True)
class CrossCheck:
    """W of both models at the lines of one run (``screening`` and ``time_domain`` (2, n))."""

    speed_kmh: float
    wavelength_m: FloatArray
    screening: ComplexArray
    time_domain: ComplexArray

    @property
    def ratio(self) -> ComplexArray:
        return np.asarray(self.screening / self.time_domain)

    def rows(self) -> list[dict[str, Any]]:
        """One row per rail and line: |W| of both, their ratio and phase difference."""
        out = []
        for r in (0, 1):
            for j, lam in enumerate(self.wavelength_m):
                ws, wt = self.screening[r, j], self.time_domain[r, j]
                out.append(
                    {
                        "speed_kmh": self.speed_kmh,
                        "rail": r,
                        "wavelength_m": float(lam),
                        "W_screen_abs": float(abs(ws)),
                        "W_screen_phase_deg": float(np.degrees(np.angle(ws))),
                        "W_run_abs": float(abs(wt)),
                        "W_run_phase_deg": float(np.degrees(np.angle(wt))),
                        "abs_ratio": float(abs(ws / wt)),
                        "phase_diff_deg": float(np.degrees(np.angle(ws / wt))),
                    }
                )
        return out


def cross_check(
    case: Case,
    lines: list[int],
    folder: Path,
    *,
    amp_m: float = 1e-7,
    wheelset: Any = None,
    settings: Any = None,
    contact_run_length_m: float = 0.5,
    cache: Any = None,
) -> CrossCheck:
    """Both models on the multisine of ``lines`` (module docs)."""
    from railcorr.screening import Cache, Screen, single_threaded_blas

    check_lines(lines, case.track.n_bays)
    mc = multisine_case(case, lines, amp_m, folder)
    lam = np.array([case.track.length_m / m for m in lines])
    with single_threaded_blas():
        wtd = time_domain_W(mc, folder / "run.nc", lines, wheelset)
        scr = Screen(
            mc,
            np.array([mc.vehicle.speed_kmh]),
            settings=settings,
            cache=cache if cache is not None else Cache(folder / "cache"),
            wheelset=wheelset,
            shortest_m=0.99 * float(lam.min()),
            contact_run_length_m=max(contact_run_length_m, 1.01 * float(lam.max())),
        )
        ws = scr.transfer(lam).wear[0]
    return CrossCheck(float(mc.vehicle.speed_kmh), lam, ws, wtd)


__all__ = ["CrossCheck", "check_lines", "cross_check", "multisine_case", "time_domain_W"]
