"""``railcorr wheelset modes|campbell`` — the flexible rotating wheelset (issue 4).

``modes [CONFIG.toml] [--json]``: non-rotating free–free modes (rigid-body modes with f_Hz 0,
both members of each pair), mass and inertias. ``campbell [CONFIG.toml] --speed-kmh A:B:STEP
[--json] [--plot FILE.png]``: frequencies of the rotating wheelset against speed, whirl labels and
crossings. Without CONFIG the calibrated default wheelset. Keys of the JSON: docs/wheelset.md.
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


def parse_speeds(text: str) -> np.ndarray:
    """``"A:B:STEP"`` (inclusive of B when on the grid) or ``"V1,V2,..."`` → speeds (km/h)."""
    field = "--speed-kmh"
    try:
        if ":" in text:
            parts = [float(p) for p in text.split(":")]
            if len(parts) != 3:
                raise ValueError
            a, b, st = parts
            for x in parts:
                v.as_float(field, x)
            if st <= 0 or b < a:
                raise ConfigError(field, f"need A <= B and STEP > 0, got {text!r}")
            n = math.floor((b - a) / st + 1e-9)
            sp = a + st * np.arange(n + 1)
        else:
            sp = np.array([float(p) for p in text.split(",") if p.strip()])
    except ValueError:
        raise ConfigError(
            field, f"expected A:B:STEP or a comma list of km/h, got {text!r}"
        ) from None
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


def _modes(args: argparse.Namespace) -> int:
    from railcorr.wheelset import fe_mass_properties

    b = _build(args.config)
    ms, lab = b.modes, b.labels
    mp = fe_mass_properties(ms)
    G = b.model.matrices.G
    order = np.lexsort((ms.family, ms.n, ms.omega))
    modes: list[dict[str, Any]] = []
    for i in order.tolist():
        partner = np.nonzero((ms.shape == ms.shape[i]) & (ms.family != ms.family[i]))[0]
        g = float(abs(G[i, partner[0]])) if ms.n[i] > 0 and partner.size else 0.0
        modes.append(
            {
                "f_Hz": float(ms.f_Hz[i]),
                "n": int(ms.n[i]),
                "family": str(ms.family[i]),
                "type": str(lab.type[i]),
                "nodal_circles": int(lab.nodal_circles[i]) if lab.type[i] == "wheel" else None,
                "label": str(lab.label[i]),
                "symmetry": str(lab.symmetry[i]) or None,
                "pair_coupling_g": g,
                "damping_ratio": float(b.model.damping_ratio[i]),
            }
        )
    out = {
        "mass_kg": mp.mass,
        "inertia_kg_m2": {"axial": mp.inertia_axial, "transverse": mp.inertia_transverse},
        "n_modes": ms.n_modes,
        "mesh": {"elements": ms.mesh.n_elements, "nodes": ms.mesh.n_nodes, "kind": ms.mesh.kind},
        "modes": modes,
        "provenance": provenance({"config": args.config}),
    }
    if args.json:
        print(json.dumps(out, allow_nan=False))
        return 0
    print(f"railcorr wheelset modes: {args.config or 'default wheelset'}")
    print(
        f"  mass {mp.mass:.1f} kg, I_axial {mp.inertia_axial:.1f} kg m², "
        f"I_transverse {mp.inertia_transverse:.1f} kg m²; {ms.n_modes} modes, "
        f"{ms.mesh.n_elements} {ms.mesh.kind} elements"
    )
    for m in modes:
        if m["family"] == "s" and int(m["n"]) > 0:
            continue
        pair = " (pair)" if int(m["n"]) > 0 else ""
        print(
            f"  {m['f_Hz']:9.2f} Hz  n={m['n']}  {m['label']}{pair}  g={m['pair_coupling_g']:.3f}"
        )
    return 0


def _campbell(args: argparse.Namespace) -> int:
    from railcorr.wheelset import campbell, find_crossings, plot_campbell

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
    cr = find_crossings(cb, lo, hi)
    if args.plot:
        plot_campbell(cb, args.plot, fr, lams, cr)
    out = {
        "speed_kmh": cb.speed_kmh.tolist(),
        "rolling_radius_m": b.model.rolling_radius,
        "modes": [
            {
                "label": br.label,
                "n": br.n,
                "type": br.type,
                "whirl": br.whirl,
                "f_Hz": br.f_Hz.tolist(),
            }
            for br in cb.branches
        ],
        "crossings": [
            {
                "modes": list(x.modes),
                "speed_kmh": x.speed_kmh,
                "f_Hz": x.f_Hz,
                "wavelength_m": x.wavelength_m,
            }
            for x in cr
        ],
        "provenance": provenance({"config": args.config, "speed_kmh": args.speed_kmh}),
    }
    if args.json:
        print(json.dumps(out, allow_nan=False))
        return 0
    print(f"railcorr wheelset campbell: {len(cb.branches)} lines, {len(speeds)} speeds")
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
