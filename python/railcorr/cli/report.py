"""``railcorr report RUN.nc --out DIR [--json]`` — the figures and summary of a growth run."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from railcorr.results import jsonable


def register(sub: Any) -> None:
    """Add the ``report`` sub-command."""
    p = sub.add_parser(
        "report",
        help="figures (paper Figures 8-13) and a markdown summary of a growth run",
        description="Report of a run file written by `railcorr run`.",
    )
    p.add_argument("run", metavar="RUN.nc", help="run file")
    p.add_argument(
        "--out",
        required=True,
        metavar="DIR",
        help="folder for the figures (PNG + SVG) and summary.md",
    )
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from railcorr.report import write_report

    summary = write_report(args.run, args.out)
    if args.json:
        sys.stdout.write(json.dumps(jsonable(summary), allow_nan=False) + "\n")
    else:
        print(Path(args.out, "summary.md").read_text(encoding="utf-8"))
    return 0
