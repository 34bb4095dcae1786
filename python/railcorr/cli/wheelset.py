"""``railcorr wheelset modes|campbell`` — the flexible rotating wheelset.

``modes [CONFIG.toml] [--json] [--plot FILE.png]``: non-rotating free–free modes (rigid-body
modes with f_Hz 0, both members of each pair), mass and inertias. ``campbell [CONFIG.toml]
--speed-kmh A:B:STEP [--json] [--plot FILE.png]``: frequencies of the rotating wheelset against
speed, whirl labels and crossings. Without CONFIG the calibrated default wheelset (``[wheelset]
centrifugal_stiffening = true`` in CONFIG adds the pre-stress stiffening). Keys of the JSON:
docs/wheelset.md. The JSON is the results object's ``to_dict()`` plus ``provenance`` (and the
crossings); figures are written as PNG with an SVG beside (:func:`railcorr.plotting.save_figure`).
"""

from __future__ import annotations

import argparse
import json
import math
from typing import Any

import numpy as np

from railcorr import _validation as v
from railcorr._io import provenance
from railcorr.errors import ConfigError
from railcorr.results import jsonable


def register(sub: Any) -> None:
    """Add the ``wheelset`` sub-command (with ``modes`` and ``campbell``) to ``sub``."""
    parser = sub.add_parser(
        "wheelset",
        help="flexible rotating wheelset: modes and Campbell diagram",
        description=(
            "Axisymmetric Fourier-harmonic FE model of the wheelset and its Eulerian rotating "
            "modal model (Vila Tortosa et al. 2014 §2.2, eq. 3)."
        ),
    )
    wsub = parser.add_subparsers(dest="wheelset_command", metavar="ACTION", required=True)
    pm = wsub.add_parser("modes", help="non-rotating modes, mass and inertias")
    pm.add_argument("config", nargs="?", metavar="CONFIG.toml", help="[wheelset] table")
    pm.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    pm.add_argument("--plot", metavar="FILE.png", help="write the mode map (f against n) as a PNG")
    pm.set_defaults(func=_modes)
    pc = wsub.add_parser("campbell", help="Campbell diagram against vehicle speed")
    pc.add_argument("config", nargs="?", metavar="CONFIG.toml", help="[wheelset] table")
    pc.add_argument(
        "--speed-kmh",
        default="0:250:5",
        metavar="A:B:STEP",
        help="speeds in km/h (default 0:250:5)",
    )
    pc.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    pc.add_argument("--plot", metavar="FILE.png", help="write the Campbell diagram as a PNG")
    pc.add_argument(
        "--f-range-Hz", default=None, metavar="LO:HI", help="frequency range of plot and crossings"
    )
    pc.add_argument(
        "--wavelengths-mm",
        default="",
        metavar="L1,L2",
        help="constant-wavelength guide lines f = V/λ in the plot (mm)",
    )
    pc.set_defaults(func=_campbell)


#: Most speeds of one Campbell diagram (more is a typo in STEP, not a study).
MAX_SPEEDS = 100_000


def parse_speeds(text: str) -> np.ndarray:
    """``"A:B:STEP"`` (inclusive of B when on the grid) or ``"V1,V2,..."`` → speeds (km/h);
    at most :data:`MAX_SPEEDS`."""
    field = "--speed-kmh"
    bad = ConfigError(field, f"expected A:B:STEP or a comma list of km/h, got {text!r}")
    try:
        parts = [float(p) for p in text.split(":" if ":" in text else ",") if p.strip()]
    except ValueError:
        raise bad from None
    if ":" in text:
        if len(parts) != 3:
            raise bad
        a, b, st = (v.as_float(field, x) for x in parts)
        if st <= 0 or b < a:
            raise ConfigError(field, f"need A <= B and STEP > 0, got {text!r}")
        count = (b - a) / st + 1.0
        if count > MAX_SPEEDS:
            raise ConfigError(
                field,
                f"{text!r} gives {count:.3g} speeds, more than {MAX_SPEEDS}; use a larger STEP",
            )
        n = math.floor((b - a) / st + 1e-9)
        sp = a + st * np.arange(n + 1)
    else:
        sp = np.array(parts)
        if sp.size > MAX_SPEEDS:
            raise ConfigError(field, f"{sp.size} speeds, more than {MAX_SPEEDS}")
    if sp.size == 0 or not np.all(np.isfinite(sp)) or np.any(sp < 0):
        raise ConfigError(field, f"speeds must be finite and >= 0 km/h, got {text!r}")
    return sp


def _range(text: str | None, field: str) -> tuple[float, float] | None:
    if not text:
        return None
    try:
        lo, hi = (float(p) for p in text.split(":"))
    except ValueError:
        raise ConfigError(field, f"expected LO:HI, got {text!r}") from None
    v.as_float(field, lo)
    v.as_float(field, hi)
    if not 0 <= lo < hi:
        raise ConfigError(field, f"need 0 <= LO < HI, got {text!r}")
    return lo, hi


def _build(path: str | None) -> Any:
    from railcorr.wheelset import build_wheelset, load_config

    return build_wheelset(load_config(path))


def _inputs(args: argparse.Namespace, b: Any, **extra: Any) -> dict[str, Any]:
    """The input echo of the provenance block: the file, the resolved [wheelset] table, options."""
    return {"config": args.config, "wheelset": b.config.to_dict(), **extra}


def _modes(args: argparse.Namespace) -> int:
    from railcorr import plotting
    from railcorr.wheelset import list_modes

    b = _build(args.config)
    listing = list_modes(b)
    out = {**listing.to_dict(), "provenance": provenance(_inputs(args, b))}
    if args.plot:
        plotting.save_figure(listing.plot(), args.plot)
    if args.json:
        print(json.dumps(jsonable(out), allow_nan=False))
        return 0
    print(f"railcorr wheelset modes: {args.config or 'default wheelset'}")
    print(
        f"  mass {listing.mass_kg:.1f} kg, I_axial {listing.inertia_axial_kg_m2:.1f} kg m², "
        f"I_transverse {listing.inertia_transverse_kg_m2:.1f} kg m²; {listing.n_modes} modes, "
        f"{listing.mesh['elements']} {listing.mesh['kind']} elements"
    )
    for m in listing.modes:
        if m.family == "s" and m.n > 0:
            continue
        pair = " (pair)" if m.n > 0 else ""
        print(f"  {m.f_Hz:9.2f} Hz  n={m.n}  {m.label}{pair}  g={m.pair_coupling_g:.3f}")
    if args.plot:
        print(f"  plot written to {args.plot}")
    return 0


def _campbell(args: argparse.Namespace) -> int:
    from railcorr import plotting
    from railcorr.wheelset import campbell

    speeds = parse_speeds(args.speed_kmh)
    fr = _range(args.f_range_Hz, "--f-range-Hz")
    try:
        lams = tuple(float(x) * 1e-3 for x in args.wavelengths_mm.split(",") if x.strip())
    except ValueError:
        raise ConfigError(
            "--wavelengths-mm", f"expected L1,L2,..., got {args.wavelengths_mm!r}"
        ) from None
    for lam in lams:
        v.positive("--wavelengths-mm", lam)
    b = _build(args.config)
    cb = campbell(b.model, speeds)
    lo, hi = fr if fr else (1.0, math.inf)
    cr = cb.crossings(lo, hi)
    if args.plot:
        plotting.save_figure(cb.plot(f_range_Hz=fr, wavelengths_m=lams, crossings=cr), args.plot)
    out = {
        **cb.to_dict(),
        "crossings": [
            {
                "modes": list(x.modes),
                "speed_kmh": x.speed_kmh,
                "f_Hz": x.f_Hz,
                "wavelength_m": x.wavelength_m,
            }
            for x in cr
        ],
        "provenance": provenance(_inputs(args, b, speed_kmh=args.speed_kmh)),
    }
    if args.json:
        print(json.dumps(jsonable(out), allow_nan=False))
        return 0
    stiff = " (with centrifugal stiffening)" if b.model.centrifugal_stiffening else ""
    print(f"railcorr wheelset campbell: {len(cb.branches)} lines, {len(speeds)} speeds{stiff}")
    for x in cr:
        if "bending 3" in " ".join(x.modes) and "wheel (0,2)" in " ".join(x.modes):
            print(
                f"  {x.modes[0]} × {x.modes[1]}: {x.speed_kmh:.1f} km/h, {x.f_Hz:.1f} Hz, "
                f"λ = {x.wavelength_m * 1e3:.1f} mm"
            )
    print(f"  {len(cr)} crossings in total (see --json)")
    if args.plot:
        print(f"  plot written to {args.plot}")
    return 0
