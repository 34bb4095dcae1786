"""``railcorr demo [--out DIR] [--no-progress]`` — the main job: a short corrugation-growth run.

The built-in demonstration case (``railcorr/data/demo_case.toml``: the paper's B-F case,
142 km/h, a 110 mm, 10 µm corrugation, on a 6 m cyclic track, 3 simulated passages) through
``railcorr run`` and ``railcorr report``: what a new user sees first is whether the corrugation
grows on each rail, and where the figures are.
"""

from __future__ import annotations

import argparse
import sys
from importlib import resources
from pathlib import Path
from typing import Any

from railcorr import _resources
from railcorr.case import Case
from railcorr.cli.growth import print_growth, report_passage
from railcorr.cli.passage import print_notes, progress_wanted


def demo_case_path() -> Path:
    """The built-in demonstration case file."""
    return Path(str(resources.files("railcorr") / "data" / "demo_case.toml"))


def register(sub: Any) -> None:
    """Add the ``demo`` sub-command."""
    p = sub.add_parser(
        "demo",
        help="the main job: a short growth run of the paper's B-F case, with its report",
        description=(
            "Runs the built-in demonstration case (the paper's B-F case on a 6 m cyclic track, "
            "3 passages) and writes the run file and its report."
        ),
    )
    p.add_argument("--out", default="out/demo", metavar="DIR", help="output folder (out/demo)")
    p.add_argument("--no-progress", action="store_true", help="no progress bars on stderr")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from railcorr.growth import run_growth
    from railcorr.report import write_report

    out = Path(args.out)
    case = Case.from_toml(demo_case_path())
    print(
        f"railcorr demo: the paper's B-F case ({demo_case_path().name}) -> {out}/", file=sys.stderr
    )
    print_notes(case)
    _resources.check(_resources.case_estimate(case, command="railcorr demo"))
    progress = progress_wanted(args)
    run_file = out / "run.nc"
    result = run_growth(
        case, run_file, progress=progress, on_passage=None if progress else report_passage
    )
    print_growth(result.summary(), str(run_file))
    write_report(run_file, out / "report")
    print(f"  report: {out / 'report' / 'summary.md'} and the figures beside it")
    return 0
