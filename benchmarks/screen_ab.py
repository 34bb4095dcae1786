"""Interleaved A/B of the warm screen: the contact at the mean load (bay_loads = 1) against the
bay-averaged contact (9), on the cache `benchmarks/screen.py --cache-dir DIR` filled.
Usage: python benchmarks/screen_ab.py DIR WHEELSET.pickle (docs/benchmarks.md)."""

import pickle
import sys
import time

import numpy as np

from railcorr.case import Case
from railcorr.screening import Cache, ScreenSettings, screen


def main() -> None:
    root, pick = sys.argv[1], sys.argv[2]
    case = Case.from_dict({"contact": {"model": "kalker"}})
    with open(pick, "rb") as fh:
        built = pickle.load(fh)
    sp = np.arange(80.0, 200.0 + 1e-9, 5.0)
    for rnd in range(2):
        for k in (1, 9):
            t0 = time.perf_counter()
            res = screen(
                case, sp, cache=Cache(root), wheelset=built, settings=ScreenSettings(bay_loads=k)
            )
            t = {key: round(v, 2) for key, v in res.timings_s.items()}
            print(rnd, "bay_loads", k, f"{time.perf_counter() - t0:.2f} s", t, flush=True)


if __name__ == "__main__":
    main()
