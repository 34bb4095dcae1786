"""Benchmark of the paper's study (docs/paper.md, issue 24): its groups' wall time on local workers.

Run with ``.venv/bin/python benchmarks/study.py [--only simulations] [--workers 2,1]
[--out DIR] [--verbose]``: runs ``railcorr.study.run_study`` on the groups ``--only`` names (the
four simulations by default; ``all`` for the whole plan) with each worker count in turn, in a fresh
folder each time (nothing resumed), and prints the wall time, the per-point times and the machine
(cores, load average) before and after. Targets (issue 24): the four simulations <= 10 min on 2
workers; the whole study <= 60 min.
"""

from __future__ import annotations

import argparse
import os
import platform
import tempfile
import time
from pathlib import Path
from typing import Any

from railcorr.study.paper import GROUPS, StudyPlan, run_study
from railcorr.sweep.executors import available_cores, process_pool


def _machine() -> str:
    load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    return (
        f"{platform.processor() or platform.machine()}, {available_cores()} cores available, "
        f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}, "
        f"Python {platform.python_version()}"
    )


def run(groups: tuple[str, ...], workers: int, out: Path, verbose: bool) -> None:
    plan = StudyPlan(groups=groups)
    t0 = time.perf_counter()
    points_done = [t0]

    def on_point(outcome: Any, done: int, total: int) -> None:
        points_done[0] = time.perf_counter()
        if verbose:
            print(
                f"{points_done[0] - t0:7.0f} s  {done}/{total}  {outcome.name}  "
                f"{outcome.wall_time_s:.0f} s  load {os.getloadavg()[0]:.2f}",
                flush=True,
            )

    result = run_study(out, process_pool(workers), plan=plan, figures=True, on_point=on_point)
    dt = time.perf_counter() - t0
    # the points (the mechanism and the screen run beside them), then the rest of run_study
    # (the judges, the summary, every figure)
    print(
        f"points {points_done[0] - t0:.0f} s, then {time.perf_counter() - points_done[0]:.0f} s",
        flush=True,
    )
    walls = sorted(r["wall_time_s"] for r in result.rows if r.get("wall_time_s") is not None)
    failed = sum(r["status"] != "ok" for r in result.rows)
    print(
        f"{','.join(groups)}: {len(result.rows)} runs on {workers} worker(s): {dt:.0f} s wall "
        f"({dt / 60:.1f} min), {failed} not ok; per point "
        + (f"{walls[0]:.0f}..{walls[-1]:.0f} s, sum {sum(walls):.0f} s" if walls else "-"),
        flush=True,
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--only", default="simulations", help="groups, comma-separated, or 'all'")
    ap.add_argument("--workers", default="2")
    ap.add_argument("--out", help="keep each run's study folder under this folder")
    ap.add_argument("--verbose", action="store_true", help="a line per finished point")
    args = ap.parse_args()
    groups = GROUPS if args.only == "all" else tuple(args.only.split(","))
    print(_machine(), flush=True)
    for w in (int(x) for x in args.workers.split(",")):
        if args.out:
            run(groups, w, Path(args.out) / f"workers{w}", args.verbose)
        else:
            with tempfile.TemporaryDirectory() as tmp:
                run(groups, w, Path(tmp), args.verbose)
        print(_machine(), flush=True)


if __name__ == "__main__":
    main()
