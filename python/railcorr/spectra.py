"""Spectral analysis of rail profiles and wear histories (paper §4, Figures 10–12, eq 21).

* :func:`amplitude_spectrum` — Hann-windowed, amplitude-corrected single-sided spectrum of a
  profile z(x) over a chosen record (the paper uses 30 m); :func:`amplitude_spectrum_time` does the
  same for a time history with x = V·t, so lines carry both wavelength λ and frequency f = V/λ.
* :func:`fractional_octave_bands` — base-10 1/b-octave wavelength bands (IEC 61260-1 ratios,
  reference 1 m, aligned with the paper's grid 0.01·10^(k/10) m); edges shared, no gaps/overlaps.
* :func:`band_spectrum` — band rms by energetic summation, level in dB re 1 µm, lines per band.
* :func:`growth_rate` — the global corrugation growth rate γ_i = (1/n)·ln(Z_{i,n}/Z_{i,0}) (eq 21).
* :func:`phase_at_wavelength` — phase of a wear profile relative to an irregularity from their
  cross-spectrum (reading of Figures 8–9).

Units: x and λ in m, wave number κ = 1/λ in cycles per metre (1/m), f in Hz, amplitudes in m.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Any, ClassVar, Literal

import numpy as np
import numpy.typing as npt

from railcorr import _validation as v
from railcorr.errors import ConfigError
from railcorr.results import Results

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
ComplexArray = npt.NDArray[np.complex128]

#: Reference of the dB levels: 1 µm (EN 15610, ISO 3095).
REFERENCE_M = 1e-6
#: Octave ratio of the base-10 system, G = 10^(3/10) (IEC 61260-1:2014).
OCTAVE_RATIO = 10.0**0.3
#: Equivalent noise bandwidth of the periodic Hann window, in lines: n·Σw²/(Σw)² = 3/2.
HANN_ENBW_LINES = 1.5


class SpectralResolutionWarning(UserWarning):
    """A band holds fewer spectral lines than a reliable average needs (lengthen the record)."""


def _readonly(a: npt.ArrayLike, dtype: Any = np.float64) -> Any:
    out = np.array(a, dtype=dtype, copy=True)
    out.setflags(write=False)
    return out


def _signal(field_name: str, z: npt.ArrayLike) -> FloatArray:
    arr = np.asarray(z, dtype=np.float64)
    if arr.ndim != 1:
        raise ConfigError(field_name, f"must be a 1-D array, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = int(np.flatnonzero(~np.isfinite(arr))[0])
        raise ConfigError(field_name, f"must be finite; sample {bad} is {arr[bad]!r}")
    return arr


# ---------------------------------------------------------------------------------------------
# Amplitude spectrum
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class AmplitudeSpectrum:
    """Single-sided amplitude spectrum, lines ``k = 1 … ⌈n/2⌉−1`` (DC and Nyquist dropped).

    ``coefficient_m[k] = (2/Σw)·Σ_j w_j z_j e^{−2πi kj/n}``: a component ``a·cos(2πκ_k x + φ)``
    on a line reads ``a·e^{iφ}`` (x measured from the record start); ``amplitude_m = |coefficient|``
    (amplitude-corrected, so a sinusoid on a line reads its amplitude exactly; between lines the
    Hann scalloping loss is up to 15 %, see :meth:`peak`). The mean square of the record is
    ``Σ_k amplitude² / (2·ENBW)`` (energy correction, ENBW = 1.5 lines for Hann).
    """

    wavenumber_per_m: FloatArray  # κ_k = k / record [1/m]
    coefficient_m: ComplexArray
    spacing_m: float
    record_m: float
    start_m: float
    window: str
    enbw_lines: float
    speed_m_s: float | None = None

    @property
    def amplitude_m(self) -> FloatArray:
        """|coefficient| [m]."""
        return np.asarray(np.abs(self.coefficient_m))

    @property
    def wavelength_m(self) -> FloatArray:
        """λ_k = 1/κ_k [m] (decreasing with k)."""
        return np.asarray(1.0 / self.wavenumber_per_m)

    @property
    def line_spacing_per_m(self) -> float:
        """Δκ = 1/record [1/m]."""
        return 1.0 / self.record_m

    @property
    def frequency_Hz(self) -> FloatArray:
        """f_k = V/λ_k [Hz]; requires the speed."""
        if self.speed_m_s is None:
            raise ConfigError("speed_m_s", "the spectrum was computed without a speed")
        return np.asarray(self.speed_m_s * self.wavenumber_per_m)

    @property
    def mean_square_m2(self) -> float:
        """Σ amplitude²/(2·ENBW) [m²]: the record's mean square (Parseval, energy-corrected)."""
        return float(np.sum(self.amplitude_m**2) / (2.0 * self.enbw_lines))

    def peak(self, wavelength_range_m: tuple[float, float] | None = None) -> SpectralPeak:
        """The largest component, with Hann two-line interpolation (Grandke 1983).

        With peak line k and larger neighbour k±1, r = |A_{k±1}|/|A_k| gives the offset
        δ = (2r − 1)/(r + 1) ∈ [0, ½] lines and the amplitude |A_k|/|W(δ)|,
        ``W(δ) = sin(πδ)/(πδ(1 − δ²))`` (Hann kernel normalised to W(0) = 1). Exact for an isolated
        sinusoid in the limit of many lines per record; scalloping loss removed.
        """
        amp = self.amplitude_m
        sel = np.ones(amp.size, dtype=bool)
        if wavelength_range_m is not None:
            lo, hi = sorted(float(w) for w in wavelength_range_m)
            sel = (self.wavelength_m >= lo) & (self.wavelength_m <= hi)
            if not np.any(sel):
                raise ConfigError("wavelength_range_m", f"no spectral line in [{lo}, {hi}] m")
        k = int(np.flatnonzero(sel)[np.argmax(amp[sel])])
        left = amp[k - 1] if k > 0 else 0.0
        right = amp[k + 1] if k + 1 < amp.size else 0.0
        side, sgn = (right, 1.0) if right >= left else (left, -1.0)
        r = side / amp[k] if amp[k] > 0.0 else 0.0
        delta = (2.0 * r - 1.0) / (r + 1.0) if self.window == "hann" else 0.0
        delta = min(max(delta, 0.0), 0.5)
        if delta > 0.0:
            w = math.sin(math.pi * delta) / (math.pi * delta * (1.0 - delta * delta))
        else:
            w = 1.0
        kappa = float(self.wavenumber_per_m[k] + sgn * delta * self.line_spacing_per_m)
        return SpectralPeak(
            wavelength_m=1.0 / kappa,
            amplitude_m=float(amp[k] / w),
            line=k,
            line_wavelength_m=float(self.wavelength_m[k]),
            frequency_Hz=None if self.speed_m_s is None else self.speed_m_s * kappa,
        )


@dataclass(frozen=True)
class SpectralPeak:
    """A spectral peak: interpolated wavelength [m] and amplitude [m], and its nearest line."""

    wavelength_m: float
    amplitude_m: float
    line: int
    line_wavelength_m: float
    frequency_Hz: float | None


def _window(name: str, n: int) -> tuple[FloatArray, float]:
    """Window samples and their ENBW in lines (periodic Hann: DFT-even, exact on cyclic data)."""
    if name == "hann":
        j = np.arange(n, dtype=np.float64)
        w = 0.5 - 0.5 * np.cos(2.0 * np.pi * j / n)
    elif name == "rect":
        w = np.ones(n)
    else:
        raise ConfigError("window", f"must be 'hann' or 'rect', got {name!r}")
    return w, float(n * np.sum(w * w) / np.sum(w) ** 2)


def amplitude_spectrum(
    z: npt.ArrayLike,
    spacing_m: float,
    *,
    record_m: float | None = None,
    start_m: float = 0.0,
    window: Literal["hann", "rect"] = "hann",
    detrend: Literal["mean", "none"] = "mean",
    speed_m_s: float | None = None,
) -> AmplitudeSpectrum:
    """Amplitude spectrum of the profile ``z`` [m] sampled every ``spacing_m`` [m].

    The record is ``round(record_m/Δx)`` samples from ``start_m`` (default: all samples); the mean
    is removed (``detrend="mean"``) so a uniform wear offset does not leak into the first lines;
    the Hann window minimises leakage as in the paper §4.1. ``speed_m_s`` (optional) labels lines
    with f = V/λ.
    """
    zz = _signal("z", z)
    dx = v.positive("spacing_m", spacing_m)
    i0 = round(v.non_negative("start_m", start_m) / dx)
    n = zz.size - i0 if record_m is None else round(v.positive("record_m", record_m) / dx)
    if n < 8:
        raise ConfigError("record_m", f"the record holds {n} samples; at least 8 are needed")
    if i0 + n > zz.size:
        raise ConfigError(
            "record_m",
            f"start_m + record_m = {(i0 + n) * dx:g} m exceeds the data length {zz.size * dx:g} m",
        )
    seg = zz[i0 : i0 + n]
    if detrend == "mean":
        seg = seg - seg.mean()
    elif detrend != "none":
        raise ConfigError("detrend", f"must be 'mean' or 'none', got {detrend!r}")
    w, enbw = _window(window, n)
    X = np.fft.rfft(w * seg)
    kmax = (n - 1) // 2  # last line strictly below Nyquist
    k = np.arange(1, kmax + 1)
    coeff = (2.0 / np.sum(w)) * X[1 : kmax + 1]
    speed = None if speed_m_s is None else v.positive("speed_m_s", speed_m_s)
    return AmplitudeSpectrum(
        wavenumber_per_m=_readonly(k / (n * dx)),
        coefficient_m=_readonly(coeff, np.complex128),
        spacing_m=dx,
        record_m=n * dx,
        start_m=i0 * dx,
        window=window,
        enbw_lines=enbw,
        speed_m_s=speed,
    )


def amplitude_spectrum_time(
    z: npt.ArrayLike,
    dt_s: float,
    speed_m_s: float,
    *,
    record_m: float | None = None,
    start_m: float = 0.0,
    window: Literal["hann", "rect"] = "hann",
    detrend: Literal["mean", "none"] = "mean",
) -> AmplitudeSpectrum:
    """Spectrum of a time history z(t) [m] sampled every ``dt_s`` [s] at speed V: x = V·t.

    Lines carry λ = V/f and f = V/λ; the record is given as a distance (30 m in the paper).
    """
    V = v.positive("speed_m_s", speed_m_s)
    dt = v.positive("dt_s", dt_s)
    return amplitude_spectrum(
        z,
        V * dt,
        record_m=record_m,
        start_m=start_m,
        window=window,
        detrend=detrend,
        speed_m_s=V,
    )


# ---------------------------------------------------------------------------------------------
# Fractional-octave bands
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class BandGrid:
    """Base-10 1/b-octave wavelength bands, ascending wavelength.

    Band x has centre ``1 m·G^{x/b}`` for odd b and ``1 m·G^{(2x+1)/(2b)}`` for even b (IEC
    61260-1:2014 with G = 10^0.3, reference 1 m), edges ``centre·G^{±1/(2b)}``. With b = 3 the
    centres are the paper's 0.01·10^(k/10) m (x = k − 20); with b = 24 exactly eight bands tile each
    of those one-third-octave bands. ``edges_m`` has one more entry than the bands: the upper edge
    of band i *is* the lower edge of band i+1 (same float), so bands neither overlap nor leave gaps.
    A line of wavelength λ belongs to band i if ``edges_m[i] <= λ < edges_m[i+1]``.
    """

    fraction: int
    index: IntArray  # x
    centre_m: FloatArray
    edges_m: FloatArray

    @property
    def lower_m(self) -> FloatArray:
        """Lower (short-wavelength) edges [m]."""
        return np.asarray(self.edges_m[:-1])

    @property
    def upper_m(self) -> FloatArray:
        """Upper (long-wavelength) edges [m]."""
        return np.asarray(self.edges_m[1:])

    def __len__(self) -> int:
        return int(self.index.size)


def _band_exponent_half(fraction: int, x: npt.ArrayLike) -> FloatArray:
    """2b·log_G(centre/1 m) for band x: 2x (odd b) or 2x+1 (even b)."""
    xx = np.asarray(x, dtype=np.float64)
    return np.asarray(2.0 * xx if fraction % 2 else 2.0 * xx + 1.0)


def fractional_octave_bands(fraction: int, shortest_m: float, longest_m: float) -> BandGrid:
    """The 1/b-octave bands with centres in ``[shortest_m, longest_m]`` (see :class:`BandGrid`).

    The range is widened by a quarter band at each end so that nominal centre values select their
    band (e.g. 0.00315–0.63 m gives the paper's 24 one-third-octave bands).
    """
    b = v.integer("fraction", fraction, minimum=1)
    lo = v.positive("shortest_m", shortest_m)
    hi = v.positive("longest_m", longest_m)
    if hi < lo:
        raise ConfigError("longest_m", f"must be >= shortest_m={lo!r}, got {hi!r}")
    # centre = G^{e/(2b)} with e = 2x (+1 if b even): invert for x and keep a margin of one band,
    # then select exactly with a relative tolerance far below the band ratio.
    off = 0.0 if b % 2 else 0.5
    xa = math.floor(b * math.log(lo, OCTAVE_RATIO) - off) - 1
    xb = math.ceil(b * math.log(hi, OCTAVE_RATIO) - off) + 1
    x = np.arange(xa, xb + 1, dtype=np.int64)
    centre = 10.0 ** (0.3 * _band_exponent_half(b, x) / (2.0 * b))
    # A quarter band of tolerance, so nominal values (0.63 for 0.631 m) select their band.
    tol = OCTAVE_RATIO ** (1.0 / (4.0 * b))
    keep = (centre >= lo / tol) & (centre <= hi * tol)
    x = x[keep]
    if x.size == 0:
        raise ConfigError("shortest_m", f"no 1/{b}-octave centre lies in [{lo!r}, {hi!r}] m")
    centre = 10.0 ** (0.3 * _band_exponent_half(b, x) / (2.0 * b))
    e = np.append(_band_exponent_half(b, x) - 1.0, _band_exponent_half(b, x[-1]) + 1.0)
    edges = 10.0 ** (0.3 * e / (2.0 * b))
    return BandGrid(b, _readonly(x, np.int64), _readonly(centre), _readonly(edges))


# ---------------------------------------------------------------------------------------------
# Band spectra
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class BandSpectrum(Results):
    """Band rms amplitudes of a spectrum on a :class:`BandGrid`.

    ``rms_m[i] = √(Σ_{k∈i} |A_k|² / (2·ENBW))`` [m] — the rms of the profile's content in band i
    (energetic averaging; Parseval). The paper's "amplitude averaged over a 1/24-octave band" is
    proportional to it for a fixed grid and record, so growth rates (ratios) are unaffected.
    """

    FORMAT: ClassVar[str] = "railcorr.spectra.BandSpectrum/1"

    grid: BandGrid
    rms_m: FloatArray
    lines: IntArray
    record_m: float
    speed_m_s: float | None = None

    @property
    def centre_wavelength_m(self) -> FloatArray:
        """Band centres [m]."""
        return self.grid.centre_m

    def to_dict(self) -> dict[str, Any]:
        """:meth:`as_dict` plus the band indices (so that :meth:`from_dict` can rebuild it)."""
        out = self.as_dict()
        out["band_index"] = self.grid.index.tolist()
        out["speed_m_s"] = self.speed_m_s
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> BandSpectrum:
        b = int(data["fraction"])
        x = np.asarray(data["band_index"], dtype=np.int64)
        e = _band_exponent_half(b, x)
        grid = BandGrid(
            b,
            _readonly(x, np.int64),
            _readonly(10.0 ** (0.3 * e / (2.0 * b))),
            _readonly(10.0 ** (0.3 * np.append(e - 1.0, e[-1] + 1.0) / (2.0 * b))),
        )
        return cls(
            grid,
            _readonly(np.asarray(data["band_rms_m"], dtype=float)),
            _readonly(np.asarray(data["lines_per_band"], dtype=np.int64), np.int64),
            float(data["record_m"]),
            data.get("speed_m_s"),
        )

    def plot(self, ax: Any = None, *, label: str | None = None, limit: bool = True) -> Any:
        """Band levels on a reversed wavelength axis with the ISO 3095 limit (as the field draws
        them, :func:`draw_band_levels`); returns the axes."""
        from railcorr import plotting

        ax = plotting.axes(ax, figsize=(8.0, 4.5))
        draw_band_levels(
            ax, self, label=label or f"1/{self.grid.fraction}-octave bands", limit=limit
        )
        return ax

    @property
    def level_dB(self) -> FloatArray:
        """20·lg(rms / 1 µm) [dB re 1 µm]; −inf for a band of exactly zero content."""
        with np.errstate(divide="ignore"):
            return np.asarray(20.0 * np.log10(self.rms_m / REFERENCE_M))

    @property
    def centre_frequency_Hz(self) -> FloatArray:
        """V/λ_centre [Hz]; requires the speed."""
        if self.speed_m_s is None:
            raise ConfigError("speed_m_s", "the spectrum was computed without a speed")
        return np.asarray(self.speed_m_s / self.grid.centre_m)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready dict (the ``railcorr spectrum --json`` contract); non-finite levels → None."""
        out: dict[str, Any] = {
            "band_centre_wavelength_m": self.grid.centre_m.tolist(),
            "band_rms_m": self.rms_m.tolist(),
            "band_level_dB": [float(x) if math.isfinite(x) else None for x in self.level_dB],
            "lines_per_band": self.lines.tolist(),
            "band_lower_wavelength_m": self.grid.lower_m.tolist(),
            "band_upper_wavelength_m": self.grid.upper_m.tolist(),
            "fraction": self.grid.fraction,
            "record_m": self.record_m,
        }
        if self.speed_m_s is not None:
            out["band_centre_frequency_Hz"] = self.centre_frequency_Hz.tolist()
        return out


def band_spectrum(
    spectrum: AmplitudeSpectrum,
    fraction: int = 3,
    wavelength_range_m: tuple[float, float] | None = None,
    *,
    grid: BandGrid | None = None,
    warn_below_lines: int = 2,
) -> BandSpectrum:
    """Energetic band averages of ``spectrum`` on 1/``fraction``-octave bands.

    Bands: ``grid`` if given, else the bands with centres in ``wavelength_range_m``, else (default)
    every band lying wholly between the Nyquist wavelength 2Δx and the record length, truncated
    before the first band (counting from short wavelengths) that holds no line. With an explicit
    grid or range, a band holding no line raises :class:`ConfigError` (its rms would be undefined).
    Bands holding fewer than ``warn_below_lines`` lines emit a :class:`SpectralResolutionWarning`.
    """
    lam = spectrum.wavelength_m
    lam_nyq = 2.0 * spectrum.spacing_m
    explicit = grid is not None or wavelength_range_m is not None
    if grid is None:
        if wavelength_range_m is None:
            g = fractional_octave_bands(fraction, lam_nyq, spectrum.record_m)
            inside = (g.lower_m >= lam_nyq) & (g.upper_m <= spectrum.record_m)
            if not np.any(inside):
                raise ConfigError("record_m", "no whole band fits between 2*spacing and the record")
            idx = np.flatnonzero(inside)
            g = _subgrid(g, int(idx[0]), int(idx[-1]) + 1)
        else:
            lo, hi = sorted(float(w) for w in wavelength_range_m)
            g = fractional_octave_bands(fraction, lo, hi)
    else:
        g = grid
    band = np.searchsorted(g.edges_m, lam, side="right") - 1
    valid = (band >= 0) & (band < len(g))
    lines = np.bincount(band[valid], minlength=len(g)).astype(np.int64)
    power = np.bincount(band[valid], weights=spectrum.amplitude_m[valid] ** 2, minlength=len(g))
    if not explicit:
        empty = np.flatnonzero(lines == 0)
        if empty.size:
            stop = int(empty[0])  # ascending wavelength: everything longer is dropped
            if stop == 0:
                raise ConfigError("record_m", "the shortest band holds no spectral line")
            g = _subgrid(g, 0, stop)
            lines, power = lines[:stop], power[:stop]
    elif np.any(lines == 0):
        i = int(np.flatnonzero(lines == 0)[0])
        need = 1.0 / (1.0 / g.lower_m[i] - 1.0 / g.upper_m[i])
        raise ConfigError(
            "wavelength_range_m",
            f"the 1/{g.fraction}-octave band at {g.centre_m[i]:.4g} m holds no spectral line of "
            f"the {spectrum.record_m:g} m record (a record of >= {need:.3g} m is needed)",
        )
    few = np.flatnonzero(lines < warn_below_lines)
    if few.size:
        warnings.warn(
            f"{few.size} of {len(g)} 1/{g.fraction}-octave bands hold fewer than "
            f"{warn_below_lines} spectral lines (longest affected centre "
            f"{g.centre_m[few[-1]]:.4g} m, shortest {g.centre_m[few[0]]:.4g} m); their averages "
            f"are unreliable — lengthen the record (now {spectrum.record_m:g} m)",
            SpectralResolutionWarning,
            stacklevel=2,
        )
    rms = np.sqrt(power / (2.0 * spectrum.enbw_lines))
    return BandSpectrum(
        g, _readonly(rms), _readonly(lines, np.int64), spectrum.record_m, spectrum.speed_m_s
    )


def _subgrid(g: BandGrid, a: int, b: int) -> BandGrid:
    return BandGrid(
        g.fraction,
        _readonly(g.index[a:b], np.int64),
        _readonly(g.centre_m[a:b]),
        _readonly(g.edges_m[a : b + 1]),
    )


# ---------------------------------------------------------------------------------------------
# Growth rate and phase
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class GrowthRate:
    """Global corrugation growth rate per band (eq 21), per wheelset passage [-]."""

    grid: BandGrid
    gamma: FloatArray
    amplitude_ratio: FloatArray  # Z_{i,n}/Z_{i,0}
    n_passages: int

    @property
    def centre_wavelength_m(self) -> FloatArray:
        """Band centres [m]."""
        return self.grid.centre_m

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready dict: band centres, γ per passage, amplitude ratio, n."""
        return {
            "band_centre_wavelength_m": self.grid.centre_m.tolist(),
            "growth_rate_per_passage": self.gamma.tolist(),
            "amplitude_ratio": self.amplitude_ratio.tolist(),
            "n_passages": self.n_passages,
            "fraction": self.grid.fraction,
        }


def _same_grid(a: BandSpectrum, b: BandSpectrum) -> None:
    if a.grid.fraction != b.grid.fraction or not np.array_equal(a.grid.index, b.grid.index):
        raise ConfigError("final", "the two band spectra must use the same band grid")


def growth_rate(initial: BandSpectrum, final: BandSpectrum, n_passages: int) -> GrowthRate:
    """γ_i = (1/n)·ln(Z_{i,n}/Z_{i,0}) (paper eq 21; Hempelmann & Knothe 1996).

    Positive where the band amplitude grew. Both spectra must share the band grid (and, for
    meaning, the record and window). Zero amplitudes raise (the logarithm is undefined).
    """
    n = v.integer("n_passages", n_passages, minimum=1)
    _same_grid(initial, final)
    for name, s in (("initial", initial), ("final", final)):
        if np.any(s.rms_m <= 0.0):
            i = int(np.flatnonzero(s.rms_m <= 0.0)[0])
            raise ConfigError(
                name, f"band at {s.grid.centre_m[i]:.4g} m has zero amplitude; ln undefined"
            )
    ratio = final.rms_m / initial.rms_m
    return GrowthRate(initial.grid, _readonly(np.log(ratio) / n), _readonly(ratio), n)


def band_amplitude_ratio(numerator: BandSpectrum, denominator: BandSpectrum) -> FloatArray:
    """Z_num,i / Z_den,i per band, e.g. wear depth over initial roughness (Figure 12)."""
    _same_grid(denominator, numerator)
    if np.any(denominator.rms_m <= 0.0):
        raise ConfigError("denominator", "a band has zero amplitude")
    return np.asarray(numerator.rms_m / denominator.rms_m)


@dataclass(frozen=True)
class PhaseResult:
    """Phase of a wear profile relative to an irregularity at one wavelength.

    ``phase_deg`` ∈ (−180°, 180°]: the wear ``Δz ≈ r·a·sin(2πx/λ + φ_z + φ)`` for an irregularity
    ``a·sin(2πx/λ + φ_z)``. 0° = in phase (wear removes crests: the corrugation decays, eq 20);
    ±180° = anti-phase (wear deepens troughs: it grows).
    """

    wavelength_m: float  # wavelength of the nearest line
    phase_deg: float
    amplitude_ratio: float  # |wear| / |irregularity| over the lines used
    lines_used: int


def phase_at_wavelength(
    wear: npt.ArrayLike,
    irregularity: npt.ArrayLike,
    spacing_m: float,
    wavelength_m: float,
    *,
    record_m: float | None = None,
    start_m: float = 0.0,
    half_width_lines: int = 1,
) -> PhaseResult:
    """Phase from the cross-spectrum ``S = Σ_k W_k·conj(Z_k)`` over the line nearest λ ± a few.

    Both signals share window and record, so leakage is identical and cancels in the phase; summing
    the Hann main lobe (±1 line) makes the estimate independent of where λ falls between lines.
    """
    w = _signal("wear", wear)
    z = _signal("irregularity", irregularity)
    if w.size != z.size:
        raise ConfigError("wear", f"has {w.size} samples, irregularity has {z.size}")
    lam = v.positive("wavelength_m", wavelength_m)
    h = v.integer("half_width_lines", half_width_lines, minimum=0)
    sw = amplitude_spectrum(w, spacing_m, record_m=record_m, start_m=start_m)
    sz = amplitude_spectrum(z, spacing_m, record_m=record_m, start_m=start_m)
    kappa = 1.0 / lam
    if not (sz.wavenumber_per_m[0] <= kappa <= sz.wavenumber_per_m[-1]):
        raise ConfigError(
            "wavelength_m",
            f"{lam!r} m lies outside the resolved range "
            f"[{sz.wavelength_m[-1]:.4g}, {sz.wavelength_m[0]:.4g}] m",
        )
    k = int(np.argmin(np.abs(sz.wavenumber_per_m - kappa)))
    sl = slice(max(k - h, 0), min(k + h + 1, sz.wavenumber_per_m.size))
    cross = np.sum(sw.coefficient_m[sl] * np.conj(sz.coefficient_m[sl]))
    pz = float(np.sum(np.abs(sz.coefficient_m[sl]) ** 2))
    if pz == 0.0:
        raise ConfigError("irregularity", f"has no content at {lam!r} m; phase undefined")
    phase = math.degrees(math.atan2(cross.imag, cross.real))
    if phase <= -180.0:
        phase += 360.0
    ratio = math.sqrt(float(np.sum(np.abs(sw.coefficient_m[sl]) ** 2)) / pz)
    return PhaseResult(float(sz.wavelength_m[k]), phase, ratio, sl.stop - sl.start)


# ---------------------------------------------------------------------------------------------
# Plotting (matplotlib imported lazily; the figures of the field)
# ---------------------------------------------------------------------------------------------


def draw_band_levels(
    ax: Any,
    bands: BandSpectrum,
    *,
    label: str = "profile",
    limit: bool = True,
    **line_kw: Any,
) -> None:
    """Draw band levels [dB re 1 µm] against wavelength on ``ax`` (a matplotlib Axes).

    As the field does (EN 15610 / ISO 3095 plots), the wavelength axis is logarithmic and
    *reversed* (long wavelengths left); with ``limit`` the ISO 3095 limit curve is drawn as its own
    line.
    """
    from railcorr import plotting

    lam = bands.centre_wavelength_m
    lev = bands.level_dB
    ok = np.isfinite(lev)
    style = {"lw": 1.2, **plotting.series_markers(lev[ok]), **line_kw}
    ax.plot(lam[ok], lev[ok], label=label, **style)
    if limit:
        from railcorr.surface import iso3095_limit

        lim = iso3095_limit()
        # The limit is a one-third-octave spectrum; on 1/b bands (b > 3) it is drawn per band,
        # assuming a flat density inside each 1/3 band: L_b = L_3 − 10·lg(b/3) dB.
        shift = 10.0 * math.log10(bands.grid.fraction / 3.0)
        name = (
            "ISO 3095 limit"
            if bands.grid.fraction == 3
            else (f"ISO 3095 limit per 1/{bands.grid.fraction} band ({-shift:+.1f} dB)")
        )
        ax.plot(lim.centre_wavelength_m, lim.level_dB - shift, "k--", lw=1.2, label=name)
        # Round-off-level bands (outside the synthesised range) would squash the scale.
        ax.set_ylim(
            float(np.min(lim.level_dB)) - shift - 30.0,
            max(float(np.max(lev[ok], initial=-np.inf)), float(np.max(lim.level_dB)))
            - shift
            + 10.0,
        )
    plotting.wavelength_axis(ax)  # log, mm, reversed as the field draws it
    plotting.scaled_axis(ax, "y", quantity="level L", unit="dB re 1 µm", exponent=0)
    ax.grid(True, which="major", alpha=0.25)
    ax.legend(loc="best", fontsize=plotting.FONT["key"])
