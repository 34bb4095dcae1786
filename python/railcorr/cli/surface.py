"""``railcorr roughness`` and ``railcorr spectrum``: rail roughness synthesis and band analysis.

Contract (other tools rely on it):

* ``railcorr roughness [--spectrum iso3095|FILE.csv] [--offset-dB X] --length-m 36 --spacing-m 0.001
  --seed 1 [--n-per-band 100] [--csv FILE] [--plot FILE.png] [--json]`` writes the profile as CSV
  with the columns ``x_m,z_m`` (header row, no comments) and plots it with its band levels.
* ``railcorr spectrum FILE.csv --fraction 3|24 [--record-m R] [--speed-kmh V] [--json]
  [--plot FILE.png]`` reads ``x_m,z_m`` (uniform spacing); ``--json`` prints exactly one object
  with ``band_centre_wavelength_m``, ``band_rms_m``, ``band_level_dB`` and ``lines_per_band``
  (plus ``band_lower_wavelength_m``, ``band_upper_wavelength_m``, ``fraction``, ``record_m``,
  ``spacing_m`` and, with a speed, ``band_centre_frequency_Hz``). Levels of bands with zero
  content are ``null``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import warnings
from typing import Any

import numpy as np

from railcorr._io import provenance
from railcorr.errors import ConfigError


def register(sub: Any) -> None:
    """Register ``roughness`` and ``spectrum``."""
    p = sub.add_parser(
        "roughness",
        help="synthesise ISO 3095 broadband rail roughness on a cyclic track (paper eqs 13-17)",
        description="Random-phase rail roughness from a one-third-octave level spectrum.",
    )
    p.add_argument(
        "--spectrum",
        default="iso3095",
        help="'iso3095' (the limit curve, default) or a CSV file with wavelength_m,level_dB",
    )
    p.add_argument(
        "--offset-dB",
        dest="offset_dB",
        type=float,
        default=0.0,
        help="level offset added to every band [dB] (default 0)",
    )
    p.add_argument(
        "--length-m",
        dest="length_m",
        type=float,
        default=36.0,
        help="cyclic track length [m] (default 36)",
    )
    p.add_argument(
        "--spacing-m",
        dest="spacing_m",
        type=float,
        default=0.001,
        help="node spacing [m]; must divide the length (default 0.001)",
    )
    p.add_argument("--seed", type=int, default=1, help="random seed of the phases (default 1)")
    p.add_argument(
        "--n-per-band",
        dest="n_per_band",
        type=int,
        default=100,
        help="sinusoids per band N (default 100, as the paper)",
    )
    p.add_argument("--csv", help="write the profile to this CSV file (columns x_m,z_m)")
    p.add_argument("--plot", help="write a PNG of the profile and its band levels")
    p.add_argument("--json", action="store_true", help="print one JSON summary object")
    p.set_defaults(func=_roughness)

    s = sub.add_parser(
        "spectrum",
        help="fractional-octave band levels of an x_m,z_m profile (Hann window)",
        description="Amplitude spectrum (Hann, amplitude-corrected) and 1/b-octave band levels.",
    )
    s.add_argument("file", help="CSV file with columns x_m,z_m (uniform spacing)")
    s.add_argument(
        "--fraction",
        type=int,
        choices=(3, 24),
        default=3,
        help="bands per octave: 3 or 24 (default 3)",
    )
    s.add_argument(
        "--record-m",
        dest="record_m",
        type=float,
        default=None,
        help="record length analysed from the start [m] (default: whole profile)",
    )
    s.add_argument(
        "--speed-kmh",
        dest="speed_kmh",
        type=float,
        default=None,
        help="vehicle speed [km/h]: adds band centre frequencies f = V/lambda",
    )
    s.add_argument("--json", action="store_true", help="print one JSON object")
    s.add_argument("--plot", help="write a PNG of the band levels with the ISO 3095 limit")
    s.set_defaults(func=_spectrum)


def _roughness(args: argparse.Namespace) -> int:
    from railcorr.spectra import amplitude_spectrum, band_spectrum
    from railcorr.surface import broadband_roughness, spectrum_by_name, write_profile_csv

    spec = spectrum_by_name(args.spectrum)
    r = broadband_roughness(
        args.length_m,
        args.spacing_m,
        args.seed,
        spectrum=spec,
        offset_dB=args.offset_dB,
        n_per_band=args.n_per_band,
    )
    if args.csv:
        write_profile_csv(args.csv, r.x_m, r.z_m)
    if args.plot:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # a coarse check plot; the warning is for analyses
            bands = band_spectrum(
                amplitude_spectrum(r.z_m, r.spacing_m),
                3,
                (
                    float(r.spectrum.centre_wavelength_m[0]),
                    float(r.spectrum.centre_wavelength_m[-1]),
                ),
            )
        plot_roughness(args.plot, r, bands)
    rms = float(np.sqrt(np.mean(r.z_m**2)))
    summary = {
        "length_m": r.length_m,
        "spacing_m": r.spacing_m,
        "nodes": int(r.z_m.size),
        "seed": r.seed,
        "spectrum": r.spectrum.source,
        "band_centre_wavelength_m": r.spectrum.centre_wavelength_m.tolist(),
        "band_level_dB": r.spectrum.level_dB.tolist(),
        "sinusoids_per_band": r.sinusoids_per_band.tolist(),
        "rms_m": rms,
        "csv": args.csv,
        "plot": args.plot,
        "provenance": provenance(
            {
                k: getattr(args, k)
                for k in (
                    "spectrum",
                    "offset_dB",
                    "length_m",
                    "spacing_m",
                    "seed",
                    "n_per_band",
                    "csv",
                    "plot",
                )
            }
        ),
    }
    if args.json:
        print(json.dumps(summary, allow_nan=False))
    else:
        short = [
            f"{lam * 1e3:.4g}"
            for lam, n in zip(r.spectrum.centre_wavelength_m, r.sinusoids_per_band, strict=True)
            if n < r.n_per_band
        ]
        print(
            f"roughness: {r.z_m.size} nodes over {r.length_m:g} m, seed {r.seed}, "
            f"{r.harmonic.size} sinusoids, rms {rms * 1e6:.3f} um ({r.spectrum.source})"
        )
        if short:
            print(
                f"  bands with fewer than {r.n_per_band} harmonics of the track (all used, "
                f"amplitude rescaled): {', '.join(short)} mm"
            )
        if args.csv:
            print(f"  profile -> {args.csv}")
        if args.plot:
            print(f"  plot -> {args.plot}")
    return 0


def _spectrum(args: argparse.Namespace) -> int:
    from railcorr.spectra import SpectralResolutionWarning, amplitude_spectrum, band_spectrum
    from railcorr.surface import read_profile_csv

    x, z = read_profile_csv(args.file)
    dx = float((x[-1] - x[0]) / (x.size - 1))
    speed = None
    if args.speed_kmh is not None:
        if not (math.isfinite(args.speed_kmh) and args.speed_kmh > 0):
            raise ConfigError("--speed-kmh", f"must be > 0, got {args.speed_kmh!r}")
        speed = args.speed_kmh / 3.6
    spec = amplitude_spectrum(z, dx, record_m=args.record_m, speed_m_s=speed)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", SpectralResolutionWarning)
        bands = band_spectrum(spec, args.fraction)
    notes = [str(w.message) for w in caught if issubclass(w.category, SpectralResolutionWarning)]
    for note in notes:  # stderr, so that --json keeps stdout to exactly one object
        print(f"railcorr: warning: {note}", file=sys.stderr)
    if args.plot:
        plot_band_spectrum(args.plot, bands, title=str(args.file))
    out = bands.as_dict()
    out["spacing_m"] = dx
    if args.json:
        print(json.dumps(out, allow_nan=False))
    else:
        print(
            f"{args.file}: record {spec.record_m:g} m, spacing {dx:g} m, "
            f"1/{args.fraction}-octave bands"
        )
        print("  lambda_m      rms_um    level_dB  lines")
        for lam, rms, lev, n in zip(
            bands.centre_wavelength_m, bands.rms_m, bands.level_dB, bands.lines, strict=True
        ):
            print(f"  {lam:<12.5g}{rms * 1e6:<10.4g}{lev:<10.2f}{n}")
    return 0


def plot_roughness(path: str, r: Any, bands: Any) -> Any:
    """Profile (whole track, first metre) and its one-third-octave levels, written as PNG and
    SVG; returns the figure."""
    from matplotlib.figure import Figure

    from railcorr import plotting

    fig = Figure(figsize=(10.0, 7.0), layout="constrained")
    axs = fig.subplot_mosaic([["lap", "metre"], ["bands", "bands"]])
    for a in axs.values():
        plotting.style_axes(a)
    r.plot(axs["lap"])
    r.plot(axs["metre"], length_m=min(1.0, r.length_m))
    axs["lap"].set_title(f"(a) the {r.length_m:g} m lap, seed {r.seed}", loc="left")
    axs["metre"].set_title(f"(b) the first {min(1.0, r.length_m):g} m", loc="left")
    axs["bands"].plot(
        r.spectrum.centre_wavelength_m,
        r.spectrum.level_dB,
        "s",
        mfc="none",
        color=plotting.COLOURS["vermillion"],
        label="target spectrum",
    )
    bands.plot(axs["bands"], label="synthesised (Hann, 1/3 octave)")
    axs["bands"].set_title(
        f"(c) one-third-octave band levels; target: {r.spectrum.source}", loc="left"
    )
    plotting.save_figure(fig, path, dpi=120)
    return fig


def plot_band_spectrum(path: str, bands: Any, title: str = "") -> Any:
    """Band levels on a reversed wavelength axis with the ISO 3095 limit, written as PNG and
    SVG; returns the figure."""
    from railcorr import plotting

    fig, axs = plotting.figure(figsize=(8.0, 4.5))
    bands.plot(axs[0, 0])
    axs[0, 0].set_title(title, loc="left")
    plotting.save_figure(fig, path, dpi=120)
    return fig
