"""Benchmark of the cyclic track model (issue 3): set-up, receptance, time-domain rhs.

Run with ``OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 .venv/bin/python benchmarks/track.py``.
Prints the figures (best of several repeats; targets: receptance at 400 frequencies <= 1 s,
one rhs evaluation with two moving loads <= 20 µs on one core).
"""

from __future__ import annotations

import argparse
import time
import timeit

import numpy as np

from railcorr.track import CyclicTrack, TrackParameters


def _best(fn: object, number: int, repeat: int, cpu: bool = False) -> float:
    """Best time per call (s); ``cpu=True`` counts this process's CPU time only, which on a
    shared machine leaves out the time the process waits for a core."""
    timer = time.process_time if cpu else time.perf_counter
    return min(timeit.repeat(fn, number=number, repeat=repeat, timer=timer)) / number  # type: ignore[arg-type]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--cutoff-Hz", dest="cutoff_Hz", type=float, default=2500.0)
    ap.add_argument("--sleeper-model", choices=("rigid", "half"), default="rigid")
    ap.add_argument("--static-correction", action="store_true")
    args = ap.parse_args()
    params = TrackParameters(
        rail_mode_cutoff_Hz=args.cutoff_Hz,
        sleeper_model=args.sleeper_model,
        rail_static_correction=args.static_correction,
    )

    t0 = time.perf_counter()
    track = CyclicTrack(params)
    setup = time.perf_counter() - t0
    setup = min(setup, _best(lambda: CyclicTrack(params), 1, 5))
    print(
        f"model: {track.modes.n_modes} modes/rail, {params.n_bays} sleepers, "
        f"state size {track.layout.size}, cut-off {args.cutoff_Hz:g} Hz, {args.sleeper_model}, "
        f"static correction {args.static_correction}"
    )
    print(f"set-up:                       {setup * 1e3:8.2f} ms")

    f = np.geomspace(20.0, 3000.0, 400)
    rec = _best(lambda: track.point_receptance(f, [0.0]), 1, 3)
    print(f"receptance, 400 f, 1 point:   {rec * 1e3:8.1f} ms   (target <= 1000 ms)")
    rec2 = _best(lambda: track.point_receptance(f, [0.0], load="single"), 1, 3)
    print(f"  same, single-rail load:     {rec2 * 1e3:8.1f} ms")

    rng = np.random.default_rng(0)
    y = rng.standard_normal(track.layout.size) * 1e-6
    forces = np.array([80e3, 80e3])
    x = np.array([12.345, 12.345])
    rails = np.array([0, 1])
    n = 20000
    t_fast = _best(lambda: track.rhs(y, forces, x, rails, validate=False), n, 7)
    t_val = _best(lambda: track.rhs(y, forces, x, rails), n, 7)
    print(f"rhs, 2 moving loads:          {t_fast * 1e6:8.2f} µs   (validate=False; target <= 20)")
    print(f"rhs, 2 loads, validated:      {t_val * 1e6:8.2f} µs")
    t_cpu = _best(lambda: track.rhs(y, forces, x, rails, validate=False), n, 7, cpu=True)
    print(f"rhs, 2 loads, CPU time:       {t_cpu * 1e6:8.2f} µs   (validate=False)")
    a = np.ones((4, 8))
    t_op = _best(lambda: a * 2.0, n, 7, cpu=True)
    print(f"one tiny numpy op, CPU time:  {t_op * 1e6:8.2f} µs   (per-call overhead here)")
    t_kin = _best(lambda: track.rail_kinematics(y, x, rails, forces_N=forces, validate=False), n, 7)
    print(f"rail_kinematics, 2 points:    {t_kin * 1e6:8.2f} µs")
    y0 = track.static_state(forces, x, rails)
    t_static = _best(lambda: track.static_state(forces, x, rails), 50, 5)
    print(f"static_state:                 {t_static * 1e3:8.3f} ms")
    del y0


if __name__ == "__main__":
    main()
