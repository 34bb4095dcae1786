"""``railcorr contact [CASE.toml] [--json] [--plot FILE.png]`` — one contact case (docs/contact.md).

Without CASE the built-in default case (the paper's wheel on rail) is run. ``--json`` prints
exactly one JSON object on stdout (keys: docs/contact.md); otherwise a readable summary.
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from railcorr import _resources
from railcorr import _validation as v
from railcorr.contact.case import complete_case, default_case_path, parse_case, run_case
from railcorr.results import jsonable


def register(sub: Any) -> None:
    """Add the ``contact`` sub-command to the subparsers object ``sub``."""
    parser = sub.add_parser(
        "contact",
        help="solve one wheel-rail contact case (normal + steady or transient tangential)",
        description=(
            "Non-Hertzian, non-steady wheel-rail contact on pyramidal elements (Kalker's "
            "variational theory; Vila Tortosa et al. 2014 §2.3). Forces are those on the wheel; "
            "x is the rolling direction with the leading edge at +x."
        ),
    )
    parser.add_argument(
        "case",
        nargs="?",
        metavar="CASE.toml",
        help=f"case file (default: the built-in paper case, {default_case_path().name})",
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    parser.add_argument("--plot", metavar="FILE.png", help="write the contact maps as a PNG")
    parser.set_defaults(func=_run)


def _fmt(x: float | None, scale: float, unit: str, digits: int = 4) -> str:
    return "—" if x is None else f"{x * scale:.{digits}g} {unit}"


def _fixed(x: float | None, scale: float, unit: str, decimals: int = 3) -> str:
    return "—" if x is None else f"{round(x * scale, decimals) + 0.0:.{decimals}f} {unit}"


def _summary_text(s: dict[str, Any], case_name: str) -> str:
    hz = s["hertz"]
    lines = [
        f"railcorr contact: {case_name}",
        f"  mesh             {s['n_nodes']} nodes, element {s['element_size_m'] * 1e3:.3g} mm, "
        f"potential area ±{s['potential_half_length_m'] * 1e3:.3g} × "
        f"±{s['potential_half_width_m'] * 1e3:.3g} mm",
        f"  normal force     {_fmt(s['normal_force_N'], 1e-3, 'kN')}   "
        f"(Hertz {hz['normal_force_N'] * 1e-3:.4g} kN)",
        f"  approach         {_fmt(s['approach_m'], 1e6, 'µm')}   "
        f"(Hertz {hz['approach_m'] * 1e6:.4g} µm)",
        f"  max pressure     {_fmt(s['max_pressure_Pa'], 1e-6, 'MPa')}   "
        f"(Hertz {hz['max_pressure_Pa'] * 1e-6:.4g} MPa)",
        f"  contact area     {_fmt(s['contact_area_m2'], 1e6, 'mm²')}   "
        f"(Hertz {hz['contact_area_m2'] * 1e6:.4g} mm²), {s['n_patches']} patch(es)",
        f"  patch half-axes  {_fmt(s['patch_half_length_m'], 1e3, 'mm')} × "
        f"{_fmt(s['patch_half_width_m'], 1e3, 'mm')}   "
        f"(Hertz {hz['semi_axis_x_m'] * 1e3:.4g} × {hz['semi_axis_y_m'] * 1e3:.4g} mm)",
    ]
    if s["rolling_mode"] is not None:
        lines += [
            f"  rolling          {s['rolling_mode']}"
            + (f", {len(s['history'])} steps" if "history" in s else ""),
            f"  force on wheel   Fx = {_fixed(s['force_x_N'], 1e-3, 'kN')}, "
            f"Fy = {_fixed(s['force_y_N'], 1e-3, 'kN')}, "
            f"Mz = {_fixed(s['spin_moment_Nm'], 1.0, 'N m', 2)}",
            f"  stick fraction   {s['stick_fraction']:.3f}",
        ]
    lines.append(
        f"  solver           {s['iterations']} iterations ({s['normal_iterations']} normal, "
        f"{s['tangential_iterations']} tangential), set-up {s['setup_time_s'] * 1e3:.1f} ms, "
        f"solve {s['solve_time_s'] * 1e3:.1f} ms"
    )
    return "\n".join(lines)


def _run(args: argparse.Namespace) -> int:
    raw = v.load_toml(args.case if args.case else default_case_path())
    completed, notes = complete_case(raw)
    for note in notes:
        print(f"railcorr: note: {note}", file=sys.stderr)
    case = parse_case(completed)
    _resources.check(_resources.contact_case_estimate(case))
    result = run_case(case, completed)
    if args.plot:
        from railcorr.contact.plot import save_contact_plot

        name = args.case or "built-in default case"
        save_contact_plot(args.plot, result.normal, result.tangential, title=f"railcorr: {name}")
    if args.json:
        sys.stdout.write(json.dumps(jsonable(result.summary), allow_nan=False) + "\n")
    else:
        print(_summary_text(result.summary, args.case or "built-in default case (paper)"))
        if args.plot:
            print(f"  plot             {args.plot}")
    return 0
