"""Benchmark of one wheelset passage (``Passage.run``): the compiled loop and the Python one.

The issue's case is the built-in default (``Case.from_dict({})``): 36 m cyclic track (338 DOFs),
142 km/h, the flexible wheelset, the Kalker contact at l = 1 mm, a 110 mm / 10 µm corrugation;
36 m run-in + the 36 m lap = 72 000 steps. Target: ≤ 60 s per passage, the contact ≥ 70 % of it.
Printed per engine: the total wall time and its split (contact, track, wheelset, wear, the
rest: the Python start and the hand-offs), per step and in total; the compiled loop with the
two wheels' contacts on one thread and on two. ``--model hertz-fastsim`` runs the same case on
the simplified contact (its solves are ~40× cheaper: the loop's own cost shows, and the per-step
cost of the two-thread hand-off); ``--python-steps`` sets the run-in + lap of the (slow) Python
reference, measured on a shortened run.

Run: OPENBLAS_NUM_THREADS=1 python benchmarks/passage.py [--model kalker|hertz-fastsim]
[--set contact.element_size_m=0.0005 --set track.n_bays=10 ...]
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import time
import tomllib
from datetime import UTC, datetime
from typing import Any

import numpy as np

from railcorr import _core
from railcorr.case import Case
from railcorr.interaction import Passage, PassageResult, initial_surfaces

PARTS = ("contact", "track", "wheelset", "wear", "rest")


def _line(label: str, res: PassageResult, steps: int) -> str:
    t = res.timings_s
    total = res.wall_time_s
    parts = ", ".join(
        f"{p} {t[p]:.2f} s ({1e6 * t[p] / steps:.0f} µs/step, {100 * t[p] / total:.0f} %)"
        for p in PARTS
    )
    # the loop besides the contact: its other timed parts (the issue's ≤ 3 s per passage)
    besides = t["track"] + t["wheelset"] + t["wear"]
    loop = getattr(res, "loop_time_s", math.nan)
    return (
        f"{label:26s} total {total:7.2f} s ({1e6 * total / steps:.0f} µs/step): {parts}; "
        f"loop besides the contact {besides:.2f} s ({1e6 * besides / steps:.0f} µs/step); "
        f"loop {loop:.2f} s, build {getattr(res, 'build_time_s', math.nan):.2f} s"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", default="kalker", choices=("kalker", "hertz-fastsim"))
    ap.add_argument("--repeat", type=int, default=1, help="compiled runs per variant")
    ap.add_argument(
        "--python-run-m",
        type=float,
        default=3.6,
        help="run-in of the Python reference run (m; its lap is the track's 36 m); 0 = skip",
    )
    ap.add_argument(
        "--threads",
        default="both",
        choices=("1", "2", "both"),
        help="the compiled loop on one thread, two, or both in turn",
    )
    ap.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a case setting by its dotted TOML key, e.g. contact.element_size_m=0.0005 "
        "(the value read as TOML); repeatable",
    )
    ap.add_argument(
        "--compare-mode",
        choices=("active-set", "krylov"),
        help="also run the compiled loop with the Kalker wheels' steppers forced to this mode "
        "and print the largest difference of each recorded history from the default run "
        "(relative to the history's largest value)",
    )
    args = ap.parse_args()
    if args.compare_mode and args.model != "kalker":
        ap.error("--compare-mode: the stepper's modes are Kalker's; use --model kalker")
    doc: dict[str, Any] = {"contact": {"model": args.model}}
    for item in args.set:
        key, sep, value = item.partition("=")
        if not sep:
            ap.error(f"--set {item!r}: expected KEY=VALUE")
        *tables, name = key.split(".")
        node = doc
        for tab in tables:
            node = node.setdefault(tab, {})
        node[name] = tomllib.loads(f"v = {value}")["v"]
    case = Case.from_dict(doc)
    print(f"railcorr passage benchmark — {datetime.now(UTC):%Y-%m-%d %H:%M} UTC")
    print(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs; "
        f"load average {os.getloadavg()[0]:.2f}"
    )
    t0 = time.perf_counter()
    passage = Passage(case)
    print(
        f"case: {case.contact.model}, {case.vehicle.wheelset} wheelset, "
        f"{case.vehicle.speed_kmh:g} km/h, track {passage.length_m:g} m "
        f"({passage.track_dyn.n} DOFs), wheelset {passage.wheelset.n_dof} coordinates, "
        f"step {1e3 * passage.dx_m:g} mm; built in {time.perf_counter() - t0:.1f} s"
    )
    surfaces = initial_surfaces(case)
    steps = passage.n_run_in + passage.n_lap
    print(f"steps: {passage.n_run_in} run-in + {passage.n_lap} lap = {steps}")
    for _ in range(args.repeat):
        for threads in {"1": (False,), "2": (True,), "both": (False, True)}[args.threads]:
            res = passage.run(surfaces, engine="compiled", threads=threads)
            print(_line(f"compiled, {'2 threads' if threads else '1 thread'}", res, steps))
    if args.compare_mode:
        ref = passage.run(surfaces, engine="compiled", threads=False)
        print(_line("compiled, default mode", ref, steps))
        for wheel in passage.wheels:
            roll = wheel.rolling  # type: ignore[attr-defined]
            roll._stepper = _core.TransientStepper(
                roll.mesh.kernel, scheme=roll.scheme, rolling=roll.rolling, mode=args.compare_mode
            )
        forced = passage.run(surfaces, engine="compiled", threads=False)
        print(_line(f"compiled, {args.compare_mode} forced", forced, steps))
        for name in ref.data:
            scale = float(np.max(np.abs(ref.data[name]))) or 1.0
            diff = float(np.max(np.abs(ref.data[name] - forced.data[name]))) / scale
            print(f"  {name}: largest difference {diff:.2e} of its largest value")
        if ref.wear_depth_m is not None and forced.wear_depth_m is not None:
            wear = float(np.max(np.abs(ref.wear_depth_m - forced.wear_depth_m)))
            print(
                f"  wear_depth_m: {wear / float(np.max(ref.wear_depth_m)):.2e} of its largest value"
            )
    if args.python_run_m > 0:
        doc["run"] = {"run_in_m": args.python_run_m}
        short = Passage(Case.from_dict(doc), wheelset=passage.built_wheelset)
        n = short.n_run_in + short.n_lap
        res = short.run(surfaces, engine="python")
        print(_line(f"python ({n} steps)", res, n))
        comp = short.run(surfaces, engine="compiled", threads=False)
        print(_line(f"compiled ({n} steps)", comp, n))


if __name__ == "__main__":
    main()
