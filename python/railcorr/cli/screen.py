"""``railcorr screen CASE.toml --speed-kmh A:B:STEP [--json] [--out SCREEN.nc] [--plot FILE.png]
[--overlay SWEEP.nc ...] [--excitation case|same|independent] [--discretisation
time-domain|continuous] [--subpoints N] [--bay-loads K] [--cache-dir DIR] [--no-cache]
[--no-progress]``.

The linear frequency-domain growth model (:mod:`railcorr.screening`, docs/screening.md): growth
rate and wear phase per 1/24-octave band and speed, both rails, from the same case file as
``railcorr run``. ``--out`` writes SCREEN.nc (``growth_rate``, ``wear_phase_deg`` and every
transfer function over (``speed_kmh``, ``rail``, ``band``), ``band_centre_wavelength_m``);
``--plot FILE.png`` the figure set (FILE.png the growth maps, FILE_bands.png, FILE_transfer.png,
FILE_terms.png), with ``--overlay`` the time-domain points of sweep or run files on the maps.
``--json`` prints one object: ``speed_kmh``, ``band_centre_wavelength_m``, per rail
``growth_rate`` and ``wear_phase_deg`` (speed × band), ``fastest_growth``, the operating
points, ``lines`` (the map's constant-frequency curves), ``settings``, ``wall_time_s``.
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

import numpy as np

from railcorr.case import Case
from railcorr.cli.passage import output_file, print_notes
from railcorr.errors import ConfigError
from railcorr.results import jsonable


def register(sub: Any) -> None:
    """Add the ``screen`` sub-command."""
    p = sub.add_parser(
        "screen",
        help="linear growth screen over speeds and 1/24-octave bands (seconds)",
        description=(
            "The linear (Hempelmann-Knothe) corrugation growth model of the case: railcorr's "
            "wheelset, track and transient contact linearised about steady rolling, per "
            "wavenumber; growth rate and wear phase per band and speed, both rails."
        ),
    )
    p.add_argument("case", nargs="?", metavar="CASE.toml", help="case file (default: built-in)")
    p.add_argument(
        "--speed-kmh",
        required=True,
        metavar="A:B:STEP",
        help="speeds in km/h, A:B:STEP (B included when on the grid) or V1,V2,...",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--out", metavar="SCREEN.nc", help="write the screen file (NetCDF)")
    p.add_argument("--plot", metavar="FILE.png", help="write the figure set (FILE*.png)")
    p.add_argument(
        "--overlay",
        action="append",
        default=[],
        metavar="SWEEP.nc",
        help="time-domain growth rates (sweep or run files) drawn on the maps; repeatable",
    )
    p.add_argument(
        "--excitation",
        default="case",
        choices=("case", "same", "independent"),
        help="roughness on both rails in phase (same), each rail's own (independent), or as "
        "the case's [irregularity] same_on_both_rails says (default)",
    )
    p.add_argument(
        "--discretisation",
        default="time-domain",
        choices=("time-domain", "continuous"),
        help="form creepages and responses as the time domain's step does (default) or in "
        "continuous time",
    )
    p.add_argument(
        "--subpoints", type=int, default=4, metavar="N", help="wavelengths per band (default 4)"
    )
    p.add_argument(
        "--bay-loads",
        type=int,
        default=9,
        metavar="K",
        help="loads the contact is measured at across the bay's sleeper-periodic load cycle "
        "(default 9; 1 = the mean load only)",
    )
    p.add_argument("--cache-dir", metavar="DIR", help="cache folder (default ~/.cache/railcorr)")
    p.add_argument("--no-cache", action="store_true", help="neither read nor write the cache")
    p.add_argument("--no-progress", action="store_true", help="no progress notes on stderr")
    p.set_defaults(func=_run)


def parse_positive_speeds(text: str) -> np.ndarray:
    """``A:B:STEP`` or a comma list, every speed > 0 km/h."""
    from railcorr.cli.wheelset import parse_speeds

    sp = parse_speeds(text)
    if np.any(sp <= 0.0):
        raise ConfigError("--speed-kmh", f"speeds must be > 0 km/h, got {text!r}")
    return sp


def _run(args: argparse.Namespace) -> int:
    from railcorr.screening import Cache, ScreenSettings, screen
    from railcorr.screening.figures import Overlay

    output_file("--out", args.out)
    output_file("--plot", args.plot)
    speeds = parse_positive_speeds(args.speed_kmh)
    case = Case.from_toml(args.case)
    print_notes(case)
    overlay = Overlay.read(args.overlay) if args.overlay else None
    settings = ScreenSettings(
        discretisation=args.discretisation,
        excitation=args.excitation,
        band_subpoints=args.subpoints,
        bay_loads=args.bay_loads,
    )
    cache = Cache(args.cache_dir, enabled=not args.no_cache)
    progress = not args.no_progress
    res = screen(case, speeds, settings=settings, cache=cache, progress=progress)
    if args.out:
        res.save(args.out)
    if args.plot:
        res.plot_set(args.plot, overlay=overlay)
    if args.json:
        out = res.to_dict()
        out["out"] = args.out
        sys.stdout.write(json.dumps(jsonable(out), allow_nan=False) + "\n")
        return 0
    print(
        f"railcorr screen: {speeds.size} speeds × {res.band_centre_m.size} bands, "
        f"{case.contact.model} contact, {case.vehicle.wheelset} wheelset, "
        f"{res.wall_time_s:.1f} s" + (f"; wrote {args.out}" if args.out else "")
    )
    d = res.to_dict()
    lam_c = res.lines.get("corrugation_wavelength_m")
    for r, rail in enumerate(d["rails"]):
        name = "low" if r == 0 else "high"
        best = rail["fastest_growth"]
        line = f"  rail {r} ({name}): {rail['growing_fraction']:.0%} of (speed, band) grow"
        if best is not None and best["growth_rate"] > 0:
            line += (
                f"; fastest γ = {best['growth_rate']:.3g} per passage at "
                f"{best['band_centre_wavelength_m'] * 1e3:.1f} mm, {best['speed_kmh']:g} km/h "
                f"(wear phase {best['wear_phase_deg']:.0f}°)"
            )
        print(line)
        if lam_c:
            iv = int(np.argmin(np.abs(res.speed_kmh - case.vehicle.speed_kmh)))
            ib = int(np.argmin(np.abs(np.log(res.band_centre_m / lam_c))))
            g = res.growth_rate[iv, r, ib]
            trend = "GROWS" if g > 0 else "decays"
            print(
                f"    the case's {lam_c * 1e3:.1f} mm band at {res.speed_kmh[iv]:g} km/h "
                f"{trend}: γ = {g:.3g} per passage, wear phase "
                f"{res.wear_phase_deg[iv, r, ib]:.0f}° (±180° = wear in the troughs)"
            )
    return 0
