"""``railcorr run [CASE.toml] --out RUN.nc [--passages N] [--resume] [--json] [--no-progress]``.

The corrugation growth loop (:mod:`railcorr.growth`): simulated passages on the worn rails, a
checkpoint after each (``RUN.nc.checkpoint.npz``), ``--resume`` to continue a killed run with
bit-identical results. ``--json`` prints one object: ``passages``, ``represented_passages``,
``wall_time_s``, per rail the growth-rate table (``rails``), and for a sinusoidal irregularity
``corrugation`` per rail (``wavelength_m``, ``growth_rate``, ``wear_phase_deg``).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from railcorr import _resources
from railcorr import _validation as v
from railcorr.case import Case
from railcorr.cli import _args
from railcorr.cli.passage import lap_note, output_file, print_notes, progress_wanted
from railcorr.results import jsonable
from railcorr.sections import MAX_PASSAGES


def register(sub: Any) -> None:
    """Add the ``run`` sub-command."""
    p = sub.add_parser(
        "run",
        help="corrugation growth: passages one after another on the worn rails",
        description=(
            "Simulated wheelset passages, each on the rail surfaces worn by the previous ones "
            "(Archard wear, eqs 18-20), and the growth rates per 1/24-octave band (eq 21)."
        ),
    )
    p.add_argument("case", nargs="?", metavar="CASE.toml", help="case file (default: built-in)")
    p.add_argument("--out", required=True, metavar="RUN.nc", help="the run file to write")
    p.add_argument(
        "--passages", type=_args.integer, help="simulated passages (default: [run] passages)"
    )
    p.add_argument("--resume", action="store_true", help="continue from the run's checkpoint")
    p.add_argument("--json", action="store_true", help="print one JSON summary on stdout")
    p.add_argument("--no-progress", action="store_true", help="no progress bars on stderr")
    p.set_defaults(func=_run)


def report_passage(n: int, total: int, res: Any) -> None:
    """One line on stderr per finished passage (what a run without a terminal shows)."""
    vol = res.wear_volume_m3()
    n0, n1 = (res["normal_force_N"][r].mean() / 1e3 for r in (0, 1))
    print(
        f"railcorr: passage {n}/{total} done in {res.wall_time_s:.0f} s: worn volume "
        f"{vol[0] * 1e9:.3g} / {vol[1] * 1e9:.3g} mm³ (low / high rail), mean normal force "
        f"{n0:.4g} / {n1:.4g} kN",
        file=sys.stderr,
    )


def _after_passage(case: Case, n: int, total: int, res: Any, *, lines: bool) -> None:
    if n == 1:
        lap_note(case, res)
    if lines:
        report_passage(n, total, res)


def print_growth(summary: dict[str, Any], out: str) -> None:
    """The readable summary of a run."""
    print(
        f"railcorr run: {summary['passages']} simulated passages standing for "
        f"{summary['represented_passages']:g}; wrote {out}"
    )
    for r, c in enumerate(summary.get("corrugation") or []):
        if c["growth_rate"] != c["growth_rate"]:  # NaN: no corrugation on this rail
            continue
        trend = "GROWS" if c["growth_rate"] > 0 else "decays"
        print(
            f"  rail {r} ({'low' if r == 0 else 'high'}): the {c['wavelength_m'] * 1e3:.1f} mm "
            f"corrugation {trend}: γ = {c['growth_rate']:.3g} per passage, wear phase "
            f"{c['wear_phase_deg']:.0f}° (±180° = wear in the troughs)"
        )


def _run(args: argparse.Namespace) -> int:
    from railcorr.growth import checkpoint_path, run_growth

    output_file("--out", args.out)
    case = Case.from_toml(args.case)
    print_notes(case)
    if args.passages is not None:
        v.integer("--passages", args.passages, minimum=1, maximum=MAX_PASSAGES)
    passages = case.run.passages if args.passages is None else args.passages
    _resources.check(_resources.case_estimate(case, command="railcorr run", passages=passages))
    if args.resume and not checkpoint_path(args.out).exists() and not Path(args.out).exists():
        # killed before its first checkpoint: a run resumes from its start
        print("railcorr: note: no checkpoint to resume from; the run starts", file=sys.stderr)
    progress = progress_wanted(args)
    result = run_growth(
        case,
        args.out,
        passages=args.passages,
        resume=args.resume,
        progress=progress,
        on_passage=lambda n, total, res: _after_passage(
            case, n, total, res, lines=not (progress or args.json)
        ),
    )
    summary = result.summary()
    if args.json:
        sys.stdout.write(json.dumps(jsonable(summary), allow_nan=False) + "\n")
    else:
        print_growth(summary, args.out)
    return 0
