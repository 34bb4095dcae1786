"""railcorr.screening — the linear frequency-domain growth model: a screen of speeds and bands in
seconds, and a second opinion on the time-domain tool (docs/screening.md).

Hempelmann & Knothe's line (Hempelmann & Knothe 1996; Knothe & Groß-Thebing 2008) applied to
railcorr's own models: the loop of :mod:`railcorr.interaction` linearised about steady rolling
per wavenumber — the contact filter, the normal force from the wheelset's and the track's
receptances (the time domain's own modes and matrices), the non-steady tangential contact and
the wear of a passage measured on railcorr's own transient contact, the creepage loop closed
by the wheel's and the rail's longitudinal motion — giving W(k) = ŵ/r̂ and γ = ln|1 − W| per
passage. Above the growth loop's band grid, below studies (case → models → interaction → wear →
growth → screening → study).

:func:`screen` → :class:`ScreenResult` (``to_xarray``, ``save``, ``load``, ``to_dict``,
``plot(ax=None)``, ``plot_set``); :class:`Screen` for transfer functions at any wavelengths.
"""

from __future__ import annotations

import contextlib
import time
from dataclasses import asdict
from typing import Any

import numpy as np
from numpy.typing import NDArray

from railcorr.case import Case
from railcorr.growth import growth_bands
from railcorr.screening.cache import Cache
from railcorr.screening.contact import ContactTransfer, OperatingPoint, measure_contact
from railcorr.screening.model import (
    WEAR_TERMS,
    Screen,
    ScreenSettings,
    Terms,
    Transfer,
    growth_rate,
)
from railcorr.screening.results import ScreenResult
from railcorr.spectra import BandGrid
from railcorr.wheelset import BuiltWheelset

FloatArray = NDArray[np.float64]


def band_subpoints(grid: BandGrid, n: int) -> FloatArray:
    """``n`` wavelengths per band, log-spaced at the midpoints of n equal parts (n, bands)."""
    lo = np.log(grid.lower_m)
    hi = np.log(grid.upper_m)
    t = (np.arange(n) + 0.5) / n
    return np.asarray(np.exp(lo[None, :] + t[:, None] * (hi - lo)[None, :]))


def single_threaded_blas() -> contextlib.AbstractContextManager[Any]:
    """One BLAS thread inside (threadpoolctl, when installed): the screen's matrices are small
    (6 × 6 and 2 × 2 per wavenumber) and threads only spin on a shared machine."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # an optional speed-up, not a dependency
        return contextlib.nullcontext()
    return threadpool_limits(1)


def screen(
    case: Case,
    speeds_kmh: FloatArray,
    *,
    settings: ScreenSettings | None = None,
    cache: Cache | None = None,
    wheelset: BuiltWheelset | None = None,
    progress: bool = False,
) -> ScreenResult:
    """Growth rate and wear phase per 1/24-octave band (``railcorr.growth.growth_bands`` of the
    case's track and rail grid) and speed, both rails, with every transfer function."""
    t0 = time.perf_counter()
    st = settings if settings is not None else ScreenSettings()
    grid = growth_bands(case.track.length_m, case.rail_spacing_m)
    sub = band_subpoints(grid, st.band_subpoints)  # (n_sub, bands)
    # small dense matrices everywhere: threaded BLAS only spins on a shared machine
    with single_threaded_blas():
        scr = Screen(
            case,
            speeds_kmh,
            settings=st,
            cache=cache,
            wheelset=wheelset,
            shortest_m=float(sub.min()) * 0.99,
            progress=progress,
        )
        t1 = time.perf_counter()
        tr = scr.transfer(sub.ravel())
        t2 = time.perf_counter()
        lines = map_lines(scr)
    nv, nb = scr.speeds_kmh.size, len(grid)
    ns = st.band_subpoints

    def band(z: Any) -> Any:
        return np.asarray(z).reshape(nv, 2, ns, nb, *np.shape(z)[3:]).mean(axis=2)

    W = tr.wear.reshape(nv, 2, ns, nb)
    # eq S1 per band: the energetic mean of |1 − W|² over the band (a flat roughness density)
    gamma = growth_rate(W, axis=2)
    cplx = {
        "contact_filter": band(tr.contact_filter),
        "normal_force": band(tr.normal_force),
        "force_x": band(tr.force_x),
        "tangential_normal": band(tr.force_x / tr.normal_force),
        "creepage_x": band(tr.creepage_x),
        "wear": band(tr.wear),
        "tangential_per_normal": band(tr.tangential_per_normal),
        "tangential_per_creepage": band(tr.tangential_per_creepage),
        "wear_per_normal": band(tr.wear_per_normal),
        "wear_per_creepage": band(tr.wear_per_creepage),
        "normal_stiffness": band(tr.normal_stiffness),
    }
    terms = band(tr.wear_terms)
    ops = scr.operating_points
    s = asdict(st)
    s["excitation_used"] = scr._excitation()
    s["cache"] = {"hits": scr.cache.hits, "misses": scr.cache.misses}
    s["contact_operating_point"] = [asdict(ct.operating_point) for ct in scr.contacts]
    timings = dict(scr.timings_s)
    timings["transfer"] = t2 - t1
    return ScreenResult(
        case=case,
        speed_kmh=scr.speeds_kmh,
        band_centre_m=np.asarray(grid.centre_m),
        band_edges_m=np.asarray(grid.edges_m),
        growth_rate=gamma,
        complex_=cplx,
        wear_terms=terms,
        operating_normal_force_N=np.array([[o[r].normal_force_N for r in (0, 1)] for o in ops]),
        operating_creepage_x=np.array([[o[r].creepage_x for r in (0, 1)] for o in ops]),
        settings=s,
        lines=lines,
        wall_time_s=time.perf_counter() - t0,
        timings_s=timings,
    )


def map_lines(scr: Screen) -> dict[str, Any]:
    """The constant-frequency curves of the growth map: f_sp (λ = sleeper spacing), the
    pinned–pinned and sleeper frequencies, and the wheelset's Campbell crossings in range."""
    p = scr.track.params
    out: dict[str, Any] = {
        "sleeper_spacing_m": p.sleeper_spacing_m,
        "pinned_pinned_Hz": scr.track.pinned_pinned_frequency_Hz(),
        "sleeper_Hz": p.sleeper_frequency_Hz("symmetric"),
        "campbell_crossings": [],
    }
    b = scr.built_wheelset
    if b is not None:
        from railcorr.wheelset import campbell

        v0, v1 = float(scr.speeds_kmh.min()), float(scr.speeds_kmh.max())
        span = max(v1 - v0, 20.0)
        sp = np.linspace(max(v0 - 0.1 * span, 1.0), v1 + 0.1 * span, 121)
        seen: list[tuple[float, float]] = []
        for c in campbell(b.model, sp).crossings(20.0, 1500.0):
            if any(abs(c.speed_kmh - s) < 0.5 and abs(c.f_Hz - f) < 0.5 for s, f in seen):
                continue  # the symmetric / antisymmetric twins of a wheel mode
            seen.append((c.speed_kmh, c.f_Hz))
            out["campbell_crossings"].append(
                {
                    "label": _crossing_label(c.modes),
                    "modes": list(c.modes),
                    "speed_kmh": c.speed_kmh,
                    "f_Hz": c.f_Hz,
                    "wavelength_m": c.wavelength_m,
                }
            )
    if scr.case.irregularity.kind == "sinusoid":
        out["corrugation_wavelength_m"] = scr.case.irregularity.wavelength_m
    return out


def _crossing_label(modes: tuple[str, str]) -> str:
    """'bending 3 forward' × 'wheel (0,2) sym backward' → 'B-F' (the wheel's whirl first, as
    the paper names them), with the modes."""

    def whirl(m: str) -> str:
        return "B" if "backward" in m else ("F" if "forward" in m else "-")

    a, b = sorted(modes, key=lambda m: 0 if m.startswith("wheel") else 1)
    short = [
        m.replace(" sym", "").replace(" anti", "").replace(" forward", "").replace(" backward", "")
        for m in (a, b)
    ]
    return f"{whirl(a)}-{whirl(b)} ({short[0]} × {short[1]})"


__all__ = [
    "WEAR_TERMS",
    "Cache",
    "ContactTransfer",
    "OperatingPoint",
    "Screen",
    "ScreenResult",
    "ScreenSettings",
    "Terms",
    "Transfer",
    "band_subpoints",
    "growth_rate",
    "map_lines",
    "measure_contact",
    "screen",
    "single_threaded_blas",
]
