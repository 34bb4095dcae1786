"""The paper's six findings (Vila Tortosa et al. 2014, §4 and §5), each judged on railcorr's runs.

Each judge is a pure function of run files (RUN.nc datasets of :mod:`railcorr.growth`, or their
ensemble over seeds) returning a :class:`Finding`: the paper's claim, railcorr's numbers, and a
verdict, "reproduced" or "differs", by criteria stated here and in docs/paper.md:

* a **phase** "≈ anti-phase" is |φ| ≥ 135°, "≈ in phase" |φ| ≤ 45°, "out of phase" 45° < |φ| < 135°
  (the wear's phase against the corrugation, ±180° = wear in the troughs);
* a **peak** at f is a local maximum of the spectrum (or band curve) within f(1 ± w) whose
  prominence (scipy.signal.find_peaks, on the log amplitude) is at least ``PEAK_DB`` dB; w is
  ``LINE_WINDOW`` for a spectral line and ``BAND_WINDOW`` for a band curve;
* a **band claim** (γ > 0 on 130–500 mm, …) holds when at least ``BAND_SHARE`` of the bands in
  the range have the claimed sign in the ensemble mean; a band is **significant** when the
  ensemble's p05 and p95 have the same sign.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

#: Least prominence of a peak, dB of amplitude.
PEAK_DB = 3.0
#: Half-width of the window a spectral line's peak is looked for in, relative to f.
LINE_WINDOW = 0.03
#: Half-width for a peak of a 1/24-octave band curve, relative (about ±2 bands).
BAND_WINDOW = 0.06
#: Share of the bands in a range that must have the claimed sign.
BAND_SHARE = 0.8
ANTI_PHASE_DEG = 135.0
IN_PHASE_DEG = 45.0


@dataclass(frozen=True)
class Finding:
    """One of the paper's findings: ``claim`` (the paper's words), ``verdict`` ("reproduced" or
    "differs"), ``numbers`` (railcorr's, JSON-ready) and ``reason`` (what differs, if it does)."""

    number: int
    title: str
    claim: str
    verdict: str
    numbers: dict[str, Any] = field(default_factory=dict)
    reason: str = ""

    def to_dict(self) -> dict[str, Any]:
        return {
            "finding": self.number,
            "title": self.title,
            "claim": self.claim,
            "verdict": self.verdict,
            "numbers": self.numbers,
            "reason": self.reason,
        }


def _verdict(ok: bool) -> str:
    return "reproduced" if ok else "differs"


def phase_class(phase_deg: float) -> str:
    """ "anti-phase", "in phase" or "out of phase" by the criteria of the module docs."""
    a = abs(phase_deg)
    if a >= ANTI_PHASE_DEG:
        return "anti-phase"
    if a <= IN_PHASE_DEG:
        return "in phase"
    return "out of phase"


# ------------------------------------------------------------------ peaks
def peak_near(
    x: FloatArray, amplitude: FloatArray, x0: float, *, window: float, min_db: float = PEAK_DB
) -> dict[str, float] | None:
    """The most prominent peak of ``amplitude`` within x0(1 ± window), or None.

    Returns its position, amplitude and prominence in dB (on 20 log10 of the amplitude)."""
    from scipy.signal import find_peaks

    a = np.asarray(amplitude, dtype=float)
    xs = np.asarray(x, dtype=float)
    ok = np.isfinite(a) & (a > 0)
    if ok.sum() < 3:
        return None
    xs, a = xs[ok], a[ok]
    order = np.argsort(xs)
    xs, a = xs[order], a[order]
    db = 20.0 * np.log10(a)
    idx, props = find_peaks(db, prominence=min_db)
    best = None
    for i, prom in zip(idx, props["prominences"], strict=True):
        if abs(xs[i] - x0) <= window * x0 and (best is None or prom > best["prominence_dB"]):
            best = {"x": float(xs[i]), "amplitude": float(a[i]), "prominence_dB": float(prom)}
    return best


def wear_spectrum(ds: Any, rail: int) -> tuple[FloatArray, FloatArray]:
    """Hann-windowed amplitude spectrum of a run's mean wear over 30 m (or the lap), against
    frequency V/λ (Figure 10's)."""
    import tomllib

    from railcorr.case import Case
    from railcorr.spectra import amplitude_spectrum

    case = Case.from_dict(tomllib.loads(ds.attrs["config_toml"]))
    x = ds["x_m"].values
    wear = ds["wear_depth_m"].values.mean(axis=0)[rail]
    sp = amplitude_spectrum(
        wear,
        float(x[1] - x[0]),
        record_m=min(30.0, case.track.length_m),
        window="hann",
        speed_m_s=case.vehicle.speed_m_s,
    )
    return np.asarray(sp.frequency_Hz), np.asarray(sp.amplitude_m)


# ------------------------------------------------------------------ the six findings
def finding_1(bf: Sequence[dict[str, float]]) -> Finding:
    """B-F (Figure 8): low-rail wear ≈ anti-phase (growth), high-rail ≈ in phase (decay)."""
    lo, hi = bf
    grows = lo["growth_rate"] > 0 and hi["growth_rate"] < 0
    phases = (
        phase_class(lo["wear_phase_deg"]) == "anti-phase"
        and phase_class(hi["wear_phase_deg"]) == "in phase"
    )
    reason = ""
    if not grows:
        reason = (
            f"the low rail's 110 mm corrugation {'grows' if lo['growth_rate'] > 0 else 'decays'}"
            f" (γ = {lo['growth_rate']:+.3g}, wear at {lo['wear_phase_deg']:+.0f}°), the high "
            f"rail's {'grows' if hi['growth_rate'] > 0 else 'decays'} "
            f"(γ = {hi['growth_rate']:+.3g}, {hi['wear_phase_deg']:+.0f}°)"
        )
    return Finding(
        1,
        "B-F: growth on the low rail only",
        "at 142 km/h over a 110 mm, 10 µm corrugation the low rail's wear is approximately in "
        "anti-phase with the corrugation (growth), the high rail's almost in phase (no growth)",
        _verdict(grows),
        {
            "low_rail": dict(lo, phase_class=phase_class(lo["wear_phase_deg"])),
            "high_rail": dict(hi, phase_class=phase_class(hi["wear_phase_deg"])),
            "signs_as_paper": grows,
            "phases_as_paper": phases,
        },
        reason,
    )


def finding_2(bb: Sequence[dict[str, float]], bb_ds: Any, f_sp: float, f_c: float) -> Finding:
    """B-B (Figure 9): wear out of phase on both rails; f_sp and f_c dominate the wear."""
    classes = [phase_class(r["wear_phase_deg"]) for r in bb]
    out_of_phase = all(c == "out of phase" for c in classes)
    dominant = []
    for r in (0, 1):
        f, a = wear_spectrum(bb_ds, r)
        dominant.append(_dominant_lines(f, a, f_sp, f_c))
    both = all(d["f_sp"] and d["f_c"] for d in dominant)
    ok = out_of_phase and both
    reason = ""
    if not out_of_phase:
        reason = "wear phases " + ", ".join(
            f"rail {r}: {bb[r]['wear_phase_deg']:+.0f}° ({classes[r]})" for r in (0, 1)
        )
    if not both:
        reason += (
            ("; " if reason else "")
            + "the two largest wear lines are "
            + "; ".join(f"rail {r}: {d['top_Hz']}" for r, d in enumerate(dominant))
        )
    return Finding(
        2,
        "B-B: wear out of phase on both rails, f_sp and f_c dominate",
        "at 198 km/h over a 156 mm corrugation the wear is out of phase with it on both rails "
        "(growth or migration undecided); the sleeper-passing frequency and the corrugation's "
        "frequency prevail in the wear",
        _verdict(ok),
        {
            "rails": [dict(b, phase_class=c) for b, c in zip(bb, classes, strict=True)],
            "dominant_lines": dominant,
        },
        reason,
    )


def _dominant_lines(f: FloatArray, a: FloatArray, f_sp: float, f_c: float) -> dict[str, Any]:
    """Whether f_sp (or a harmonic) and f_c are among the wear spectrum's two strongest
    peaks above 20 Hz."""
    from scipy.signal import find_peaks

    keep = f > 20.0
    ff, aa = f[keep], a[keep]
    idx, _ = find_peaks(aa)
    top = idx[np.argsort(aa[idx])[::-1][:2]]
    tops = [float(ff[i]) for i in top]

    def near(x: float, f0: float) -> bool:
        return abs(x - f0) <= max(LINE_WINDOW * f0, 2 * float(np.median(np.diff(ff))))

    sp = any(near(x, n * f_sp) for x in tops for n in (1, 2, 3))
    c = any(near(x, f_c) for x in tops)
    return {"top_Hz": [round(t, 1) for t in tops], "f_sp": sp, "f_c": c}


def finding_3(spectra: dict[str, tuple[Any, float, float]]) -> Finding:
    """Wear spectra (Figure 10): peaks at f_sp and harmonics, f_c, and f_c ± n f_sp.

    ``spectra``: per case name ("B-F", "B-B") its run dataset, f_sp and f_c."""
    table: dict[str, Any] = {}
    ok = True
    missing = []
    for name, (ds, f_sp, f_c) in spectra.items():
        lines = {"f_sp": f_sp, "2 f_sp": 2 * f_sp, "3 f_sp": 3 * f_sp, "f_c": f_c}
        for n in (1, 2):
            lines[f"f_c - {n} f_sp"] = f_c - n * f_sp
            lines[f"f_c + {n} f_sp"] = f_c + n * f_sp
        per_rail = []
        for r in (0, 1):
            f, a = wear_spectrum(ds, r)
            found = {
                k: peak_near(f, a, f0, window=LINE_WINDOW) for k, f0 in lines.items() if f0 > 0
            }
            per_rail.append({k: (v is not None) for k, v in found.items()})
            for k, v in found.items():
                if v is None and k in ("f_sp", "f_c", "f_c - 1 f_sp", "f_c + 1 f_sp"):
                    ok = False
                    missing.append(f"{name} rail {r}: {k}")
        table[name] = {"lines_Hz": lines, "found": per_rail}
    return Finding(
        3,
        "wear spectra: f_sp and harmonics, f_c, f_c ± n f_sp",
        "the wear spectra show peaks at the sleeper-passing frequency (65.7 / 91.7 Hz) and its "
        "harmonics, at the corrugation's frequency f_c and at f_c ± n f_sp (the nonlinearity "
        "mixes them)",
        _verdict(ok),
        table,
        "missing: " + ", ".join(missing) if missing else "",
    )


@dataclass(frozen=True)
class Ensemble:
    """Band growth rates of an ensemble of seeds: (seed, rail, band) and the band centres."""

    growth_rate: FloatArray
    band_centre_m: FloatArray

    # bands without roughness are NaN in every seed: their statistics are NaN, silently
    @property
    def mean(self) -> FloatArray:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            return np.asarray(np.nanmean(self.growth_rate, axis=0))

    @property
    def p05(self) -> FloatArray:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            return np.asarray(np.nanpercentile(self.growth_rate, 5, axis=0))

    @property
    def p95(self) -> FloatArray:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            return np.asarray(np.nanpercentile(self.growth_rate, 95, axis=0))

    @property
    def significant(self) -> NDArray[np.bool_]:
        """p05 and p95 of one sign; nowhere with a single seed (no spread to judge by)."""
        if self.growth_rate.shape[0] < 2:
            return np.zeros(self.mean.shape, dtype=bool)
        return np.asarray(np.sign(self.p05) == np.sign(self.p95))


def _band_claim(ens: Ensemble, rail: int, lo_m: float, hi_m: float, sign: int) -> dict[str, Any]:
    lam = ens.band_centre_m
    sel = (lam >= lo_m) & (lam <= hi_m) & np.isfinite(ens.mean[rail])
    m = ens.mean[rail, sel]
    share = float(np.mean(np.sign(m) == sign)) if m.size else math.nan
    sig = float(np.mean(ens.significant[rail, sel] & (np.sign(m) == sign))) if m.size else math.nan
    return {
        "rail": rail,
        "range_mm": [lo_m * 1e3, hi_m * 1e3],
        "claimed_sign": "growth" if sign > 0 else "decay",
        "bands": int(sel.sum()),
        "share_with_claimed_sign": share,
        "share_significant": sig,
        "holds": bool(m.size and share >= BAND_SHARE),
    }


def _band_at(ens: Ensemble, rail: int, lam_m: float) -> dict[str, Any]:
    i = int(np.nanargmin(np.abs(np.log(ens.band_centre_m / lam_m))))
    return {
        "rail": rail,
        "band_centre_mm": float(ens.band_centre_m[i] * 1e3),
        "mean": float(ens.mean[rail, i]),
        "p05": float(ens.p05[rail, i]),
        "p95": float(ens.p95[rail, i]),
        "significant": bool(ens.significant[rail, i]),
    }


def finding_4(e142: Ensemble, e198: Ensemble) -> Finding:
    """Growth rates (Figure 11), ensemble means over the seeds."""
    claims = {
        "142: decay below 100 mm, low rail": _band_claim(e142, 0, 0.0, 0.100, -1),
        "142: decay below 100 mm, high rail": _band_claim(e142, 1, 0.0, 0.100, -1),
        "142: growth 130-500 mm, low rail": _band_claim(e142, 0, 0.130, 0.500, +1),
        "142: growth 130-500 mm, high rail": _band_claim(e142, 1, 0.130, 0.500, +1),
        "198: growth 200-600 mm, low rail": _band_claim(e198, 0, 0.200, 0.600, +1),
        "198: growth 200-600 mm, high rail": _band_claim(e198, 1, 0.200, 0.600, +1),
    }
    at = {
        "142: 110 mm low rail (grows)": (_band_at(e142, 0, 0.110), +1),
        "142: 110 mm high rail (no growth)": (_band_at(e142, 1, 0.110), -1),
        "198: 156 mm low rail (grows)": (_band_at(e198, 0, 0.156), +1),
        "198: 156 mm high rail (no growth)": (_band_at(e198, 1, 0.156), -1),
    }
    for name, (b, sign) in at.items():
        b["holds"] = bool(np.sign(b["mean"]) == sign)
        claims[name] = b
    ok = all(c["holds"] for c in claims.values())
    failed = [k for k, c in claims.items() if not c["holds"]]
    return Finding(
        4,
        "growth rates of broadband roughness",
        "at 142 km/h negative below 100 mm on both rails, growth at 110 mm on the low rail only "
        "and in 130–500 mm on both; at 198 km/h growth in 200–600 mm on both and at 156 mm on "
        "the low rail only",
        _verdict(ok),
        claims,
        "not held: " + "; ".join(failed) if failed else "",
    )


def finding_5(ds142: Any, ds198: Any) -> Finding:
    """Wear/roughness ratio (Figure 12): rising towards short wavelengths; peaks at 600 mm,
    110 / 156 mm, 35–40 mm and a wide one at 200–250 mm."""
    out: dict[str, Any] = {}
    ok = True
    missing = []
    for name, ds, own in (("142", ds142, 0.110), ("198", ds198, 0.156)):
        lam = ds["band_centre_wavelength_m"].values
        per_rail = []
        for r in (0, 1):
            ratio = ds["wear_ratio"].values[r]
            good = np.isfinite(ratio) & (ratio > 0)
            slope = float(np.polyfit(np.log(lam[good]), np.log(ratio[good]), 1)[0])
            peaks = {
                "600 mm": peak_near(lam, ratio, 0.600, window=BAND_WINDOW),
                f"{own * 1e3:.0f} mm": peak_near(lam, ratio, own, window=BAND_WINDOW),
                "35-40 mm": peak_near(lam, ratio, 0.0375, window=0.1),
                "200-250 mm": peak_near(lam, ratio, 0.225, window=0.15, min_db=1.0),
            }
            rising = slope < 0
            per_rail.append(
                {
                    "log_slope_vs_wavelength": slope,
                    "rises_towards_short": rising,
                    "peaks": {k: v is not None for k, v in peaks.items()},
                }
            )
            if not rising:
                ok = False
                missing.append(f"{name} km/h rail {r}: not rising towards short wavelengths")
            for k, v in peaks.items():
                if v is None:
                    ok = False
                    missing.append(f"{name} km/h rail {r}: no peak at {k}")
        out[name] = per_rail
    return Finding(
        5,
        "wear/roughness ratio",
        "the ratio rises towards short wavelengths, with peaks at the sleeper bay (600 mm), at "
        "110 / 156 mm (the B-F / B-B modes), at 35–40 mm (pinned-pinned) and a wide one at "
        "200–250 mm (the sleepers as vibration absorbers)",
        _verdict(ok),
        out,
        "; ".join(missing),
    )


def finding_6(ds142: Any, ds198: Any, pinned_pinned_Hz: float) -> Finding:
    """Force/roughness ratios (Figure 13): peaks at f_sp, near 250 Hz, at pinned-pinned, and
    near 375 Hz in the longitudinal force."""
    import tomllib

    from railcorr.case import Case

    out: dict[str, Any] = {}
    ok = True
    missing = []
    for name, ds in (("142", ds142), ("198", ds198)):
        case = Case.from_dict(tomllib.loads(ds.attrs["config_toml"]))
        f = ds["band_centre_frequency_Hz"].values
        f_sp = case.vehicle.speed_m_s / case.track.sleeper_spacing_m
        per = {}
        for var in ("normal_force_ratio_N_m", "longitudinal_force_ratio_N_m"):
            targets = {"f_sp": (f_sp, BAND_WINDOW), "250 Hz": (250.0, 0.15)}
            targets["pinned-pinned"] = (pinned_pinned_Hz, 0.15)
            if var.startswith("longitudinal"):
                targets["375 Hz"] = (375.0, 0.08)
            for r in (0, 1):
                a = ds[var].values[r]
                found = {
                    k: peak_near(f, a, f0, window=w, min_db=1.0) is not None
                    for k, (f0, w) in targets.items()
                }
                per[f"{var} rail {r}"] = found
                for k, hit in found.items():
                    if not hit:
                        ok = False
                        missing.append(f"{name} km/h {var.split('_')[0]} rail {r}: {k}")
        out[name] = per
    return Finding(
        6,
        "force/roughness ratios",
        "both force ratios grow with frequency, with peaks at f_sp, near 250 Hz (the sleepers' "
        "anti-resonance), at the pinned-pinned frequency, and in the longitudinal force near "
        "375 Hz (the B-F and B-B modes)",
        _verdict(ok),
        out,
        "missing: " + "; ".join(missing) if missing else "",
    )
