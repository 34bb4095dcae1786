"""``railcorr study paper --out DIR [--workers N | --scheduler ADDRESS] [--resume]``.

The paper's study (:mod:`railcorr.study.paper`): its four simulations, the contrasts, the
sensitivities, the speed scans through both crossings and the seed ensembles, every one an
independent growth run (``DIR/points/``, resumable), then ``DIR/summary.md``,
``DIR/summary.json`` and ``DIR/figures/``. ``--only``, ``--scan-step-kmh`` and ``--seeds`` run a
smaller study (said in its summary); the defaults are the whole one (about 130 runs).
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from railcorr.cli._executors import (
    add_executor_arguments,
    check_points_memory,
    executor_from_args,
)
from railcorr.results import jsonable


def register(sub: Any) -> None:
    """Add the ``study`` sub-command (its one study so far: ``paper``)."""
    from railcorr.study.paper import GROUPS

    p = sub.add_parser(
        "study",
        help="named studies: the paper's (railcorr study paper)",
        description="Named studies built on the growth loop; see docs/paper.md.",
    )
    which = p.add_subparsers(dest="study", metavar="STUDY", required=True)
    q = which.add_parser(
        "paper",
        help="the paper's four simulations, contrasts, sensitivities, scans and ensembles",
        description=(
            "Vila Tortosa et al. (2014), §4: each finding judged on railcorr's runs "
            "(DIR/summary.md, DIR/summary.json, DIR/figures/)."
        ),
    )
    q.add_argument("--out", required=True, metavar="DIR", help="the study's folder")
    add_executor_arguments(q)
    q.add_argument(
        "--only",
        metavar="GROUP,...",
        help=f"run these groups only ({', '.join(GROUPS)}; default: all)",
    )
    q.add_argument(
        "--scan-step-kmh", type=float, default=1.0, metavar="DV", help="scan step (default 1)"
    )
    q.add_argument("--seeds", type=int, default=8, metavar="N", help="seeds per ensemble (8)")
    q.add_argument(
        "--scan-passages",
        type=int,
        default=1,
        metavar="N",
        help="simulated passages per scan speed (default 1: γ converged, docs/paper.md)",
    )
    q.add_argument(
        "--ensemble-passages",
        type=int,
        default=1,
        metavar="N",
        help="simulated passages per ensemble seed (default 1: γ converged, docs/paper.md)",
    )
    q.add_argument(
        "--costly-passages",
        type=int,
        default=1,
        metavar="N",
        help=(
            "simulated passages of the 0.75/0.5 mm meshes and the quasi-steady contrasts "
            "(default 1: γ converged, docs/paper.md)"
        ),
    )
    q.add_argument("--resume", action="store_true", help="rerun only missing or failed runs")
    q.add_argument(
        "--collect",
        action="store_true",
        help="run nothing: judge and summarise the finished runs (the others 'not run')",
    )
    q.add_argument("--json", action="store_true", help="print summary.json on stdout")
    q.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    q.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from railcorr.cli.passage import progress_wanted
    from railcorr.study.paper import GROUPS, StudyPlan, plan_runs, run_study

    groups = GROUPS if args.only is None else tuple(g.strip() for g in args.only.split(","))
    plan = StudyPlan(
        groups=groups,
        scan_step_kmh=args.scan_step_kmh,
        seeds=args.seeds,
        scan_passages=args.scan_passages,
        ensemble_passages=args.ensemble_passages,
        costly_passages=args.costly_passages,
    )
    runs = plan_runs(plan)
    n_points = len({r.point for r in runs})
    check_points_memory(args, [r.case for r in runs], command="railcorr study")
    print(f"railcorr: the paper's study: {n_points} growth runs in {args.out}", file=sys.stderr)
    with executor_from_args(args, n_points) as ex:
        result = run_study(
            args.out,
            ex,
            plan=plan,
            resume=args.resume,
            progress=progress_wanted(args),
            collect=args.collect,
        )
    for f in result.findings:
        print(f"railcorr: finding {f.number} ({f.title}): {f.verdict}", file=sys.stderr)
    if args.json:
        print(json.dumps(jsonable(result.to_dict()), indent=2))
    failed = [r["name"] for r in result.rows if r["status"] == "failed"]
    if failed:
        print(
            f"railcorr: {len(failed)} runs failed (see summary.md): {', '.join(failed[:5])}",
            file=sys.stderr,
        )
    return 0
