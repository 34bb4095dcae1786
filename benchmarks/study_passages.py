"""Are the study's one-passage ensembles converged? Seeds of the broadband simulations at one and
at two simulated passages, band by band (docs/paper.md, "Running it"; docs/benchmarks.md).

Run with ``.venv/bin/python benchmarks/study_passages.py STUDY_DIR OUT_DIR [--seeds 2,3]
[--workers 2]`` after ``railcorr study paper --out STUDY_DIR`` (at least the simulations and the
ensembles): the listed seeds run again with two passages into ``OUT_DIR/points`` (resumable),
and for each seed (seed 1: the simulation itself, which has two) it prints, per rail, the
largest difference of γ over the bands relative to the largest |γ|, and the bands whose sign
differs.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from railcorr.growth import GrowthResult
from railcorr.study.paper import StudyPlan, plan_runs
from railcorr.sweep import run_points
from railcorr.sweep.executors import process_pool

TAGS = ("iso142", "iso198")


def compare(one: Path, two: Path) -> str:
    a, b = GrowthResult.load(one), GrowthResult.load(two)
    if (a.case.run.passages, b.case.run.passages) != (1, 2):
        raise SystemExit(f"{one.name} / {two.name}: expected 1 and 2 passages")
    ga, gb = np.asarray(a.growth_rate), np.asarray(b.growth_rate)
    lam_mm = np.asarray(a.band_centre_m) * 1e3
    rel = np.abs(ga - gb).max(axis=1) / np.abs(gb).max(axis=1)
    rails, bands = np.where(np.sign(ga) != np.sign(gb))
    flips = [f"rail {r} {lam_mm[i]:.1f} mm" for r, i in zip(rails, bands, strict=True)]
    return (
        f"max |γ1 − γ2| / max |γ2|: low rail {rel[0]:.5f}, high rail {rel[1]:.5f}; "
        f"bands changing sign: {', '.join(flips) or 'none'}"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("study", type=Path, help="the study folder (one-passage ensembles)")
    ap.add_argument("out", type=Path, help="where the two-passage seeds go")
    ap.add_argument("--seeds", default="2,3", help="seeds to rerun at two passages")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    seeds = [int(k) for k in args.seeds.split(",")]
    want = {f"ens-{t}-seed{k}" for t in TAGS for k in seeds if k != 1}
    plan = StudyPlan(groups=("ensembles",), seeds=max(seeds), ensemble_passages=2)
    runs = [(r.name, r.case) for r in plan_runs(plan) if r.name in want]
    run_points(runs, args.out / "points", process_pool(args.workers), resume=True, progress=False)
    pts = args.study / "points"
    for t in TAGS:
        for k in sorted(set(seeds) | {1}):
            two = pts / f"sim-{t}.nc" if k == 1 else args.out / "points" / f"ens-{t}-seed{k}.nc"
            print(f"{t} seed {k}: {compare(pts / f'ens-{t}-seed{k}.nc', two)}", flush=True)


if __name__ == "__main__":
    main()
