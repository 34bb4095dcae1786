"""Benchmark of the linear screening model (docs/screening.md): a 25-speed × 184-band screen.

Run with ``.venv/bin/python benchmarks/screen.py [--model kalker|hertz-fastsim] [--repeat 3]``.
The case is the built-in default (the paper's 36 m track, flexible rotating wheelset, l = 1 mm,
184 bands of 1/24 octave from 3.15 to 630 mm, 4 wavelengths per band), speeds 80–200 km/h in
5 km/h steps. The first screen fills the cache (the wheelset's modes, the contacts' harmonic
runs: once per case); the target (≤ 10 s) is for a screen of a case already measured. Prints the
split (operating points, contact, the 6 × 6 loops), then the machine.
"""

from __future__ import annotations

import argparse
import os
import pickle
import platform
import tempfile
import time

import numpy as np

from railcorr.case import Case
from railcorr.screening import Cache, screen


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--model", default="kalker", choices=("kalker", "hertz-fastsim"))
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--cache-dir", help="a cache folder (default: a fresh temporary one)")
    ap.add_argument("--wheelset-pickle", help="the case's BuiltWheelset, pickled (skips its build)")
    args = ap.parse_args()
    case = Case.from_dict({"contact": {"model": args.model}})
    speeds = np.arange(80.0, 200.0 + 1e-9, 5.0)
    root = args.cache_dir or tempfile.mkdtemp(prefix="railcorr-bench-screen-")
    built = None
    if args.wheelset_pickle:
        with open(args.wheelset_pickle, "rb") as fh:
            built = pickle.load(fh)
    t0 = time.perf_counter()
    res = screen(case, speeds, cache=Cache(root), wheelset=built)
    cold = time.perf_counter() - t0
    print(
        f"first screen (fills the cache): {cold:.1f} s  "
        + "  ".join(f"{k} {v:.2f} s" for k, v in res.timings_s.items())
    )
    print(f"speeds × bands: {res.speed_kmh.size} × {res.band_centre_m.size}")
    walls = []
    for i in range(args.repeat):
        t0 = time.perf_counter()
        res = screen(case, speeds, cache=Cache(root), wheelset=built)
        walls.append(time.perf_counter() - t0)
        print(
            f"screen {i + 1} (cache warm): {walls[-1]:.2f} s  "
            + "  ".join(f"{k} {v:.2f} s" for k, v in res.timings_s.items()),
            flush=True,
        )
    print(f"warm screen: median {np.median(walls):.2f} s, min {min(walls):.2f} s (target ≤ 10 s)")
    print(
        f"machine: {platform.machine()}, {os.cpu_count()} cores, "
        f"Python {platform.python_version()}, numpy {np.__version__}, "
        f"load average {os.getloadavg()[0]:.1f}"
    )


if __name__ == "__main__":
    main()
