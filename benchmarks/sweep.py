"""Benchmark of the sweep (docs/sweep.md): parallel speed-up on local workers, and a growth map.

Run with ``.venv/bin/python benchmarks/sweep.py speedup [--points 4] [--workers 1,2]
[--rounds 2]`` or ``.venv/bin/python benchmarks/sweep.py map [--speeds 25] [--short]
[--out SWEEP.nc]``.

* ``speedup``: the same ``--points`` points (a 6 m track, or ``--bays``, FASTSIM, the rigid
  wheelset, two passages; speeds 100, 110, ...) with each worker count in turn, interleaved
  over ``--rounds`` rounds (the machine's speed drifts); prints each run's wall time and the
  speed-up of the largest count over 1 worker (median of the rounds). Target (issue 21):
  >= 1.8 with 2 workers.
* ``map``: a ``--speeds``-speed map (100..220 km/h) of the default case (``--short``: a 6 m
  track), on all cores; prints the wall time and the per-point times.

Then the machine (cores, load average).
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import tempfile
import time
from pathlib import Path

from railcorr.case import Case
from railcorr.sweep import run_sweep
from railcorr.sweep.executors import available_cores, process_pool

SMALL = {
    "vehicle": {"wheelset": "rigid"},
    "track": {"n_bays": 10},
    "contact": {"model": "hertz-fastsim"},
    "run": {"run_in_m": 6.0, "passages": 2},
    "irregularity": {"kind": "iso3095", "seed": 1},
}


def _machine() -> str:
    load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    return (
        f"{platform.processor() or platform.machine()}, {available_cores()} cores available, "
        f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}, "
        f"Python {platform.python_version()}"
    )


def speedup(points: int, workers: list[int], rounds: int, bays: int = 10) -> None:
    doc = {k: dict(v) for k, v in SMALL.items()}
    doc["track"]["n_bays"] = bays  # longer points: the pool's fixed cost weighs less
    case = Case.from_dict(doc)
    grid = {"speed_kmh": [100.0 + 10.0 * i for i in range(points)]}
    times: dict[int, list[float]] = {w: [] for w in workers}
    for r in range(rounds):
        for w in workers:
            with tempfile.TemporaryDirectory() as tmp:
                t0 = time.perf_counter()
                res = run_sweep(case, grid, Path(tmp) / "S.nc", process_pool(w))
                dt = time.perf_counter() - t0
            assert res.n_failed == 0, res.error
            times[w].append(dt)
            per = ", ".join(f"{t:.1f}" for t in res.wall_time_s.ravel())
            print(f"round {r + 1}: {w} worker(s): {dt:.1f} s (points {per} s)", flush=True)
    med = {w: statistics.median(t) for w, t in times.items()}
    lo, hi = min(workers), max(workers)
    print(
        f"{points} points: median {lo} worker(s) {med[lo]:.1f} s, {hi} workers {med[hi]:.1f} s; "
        f"speed-up {med[lo] / med[hi]:.2f}"
    )


def growth_map(speeds: int, short: bool, out: str | None) -> None:
    doc: dict[str, dict[str, object]] = {"irregularity": {"kind": "iso3095", "seed": 1}}
    if short:
        doc["track"] = {"n_bays": 10}
        doc["run"] = {"run_in_m": 6.0}
    case = Case.from_dict(doc)
    step = 120.0 / max(speeds - 1, 1)
    grid = {"speed_kmh": [round(100.0 + step * i, 6) for i in range(speeds)]}
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        path = Path(out) if out else Path(tmp) / "S.nc"
        res = run_sweep(case, grid, path, process_pool(), progress=True)
        dt = time.perf_counter() - t0
    print(
        f"{speeds}-speed map ({'6 m track' if short else 'default case'}): {dt:.0f} s wall on "
        f"{available_cores()} workers, {res.n_failed} failed; per point "
        f"{res.wall_time_s.min():.0f}..{res.wall_time_s.max():.0f} s"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    sub = ap.add_subparsers(dest="what", required=True)
    s = sub.add_parser("speedup")
    s.add_argument("--points", type=int, default=4)
    s.add_argument("--workers", default="1,2")
    s.add_argument("--rounds", type=int, default=2)
    s.add_argument("--bays", type=int, default=10, help="track bays of each point (10: 6 m)")
    m = sub.add_parser("map")
    m.add_argument("--speeds", type=int, default=25)
    m.add_argument("--short", action="store_true")
    m.add_argument("--out", help="keep the sweep file (and its points) here")
    args = ap.parse_args()
    print(_machine(), flush=True)
    if args.what == "speedup":
        speedup(args.points, [int(w) for w in args.workers.split(",")], args.rounds, args.bays)
    else:
        growth_map(args.speeds, args.short, args.out)
    print(_machine())


if __name__ == "__main__":
    main()
