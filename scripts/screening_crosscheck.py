"""The cross-check table of docs/screening.md: W of the linear screening model against W measured
by `railcorr run` on 0.1 µm multisines (railcorr.screening.crosscheck).

Usage: ``python scripts/screening_crosscheck.py --contact kalker|hertz-fastsim --wheelset
rigid|flexible [--wheelset-pickle FILE] --out FILE.json`` (one configuration per call: they take
minutes each on the loaded VM). The track is 4 bays (2.4 m); three multisines of three lines
each span 21.6–480 mm at the case's speed (142 km/h); with the flexible wheelset, one line at
each of the wheelset's two Campbell crossings in range (109 mm at 141.9 km/h, B-F; 72 mm at
104.5 km/h, F-(1,0)), each at its own speed.
"""

from __future__ import annotations

import argparse
import json
import pickle
import tempfile
import time
from pathlib import Path
from typing import Any

from railcorr.case import Case
from railcorr.screening import Cache
from railcorr.screening.crosscheck import cross_check

#: Lines of the 2.4 m track (λ = 2.4 m / m): residues 1, 2, 3 mod 4 in each set.
LINE_SETS = ([5, 10, 15], [9, 23, 62], [33, 70, 111])
#: The wheelset's Campbell crossings (speed km/h, line m on 2.4 m): 109.0 mm → m = 22
#: (109.1 mm), 72.0 mm → m = 33 (72.7 mm).
CROSSINGS = ((141.9, 22), (104.5, 33))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--contact", default="hertz-fastsim", choices=("kalker", "hertz-fastsim"))
    ap.add_argument("--wheelset", default="rigid", choices=("rigid", "flexible"))
    ap.add_argument("--wheelset-pickle", help="a BuiltWheelset pickled (saves its build)")
    ap.add_argument("--speed-kmh", type=float, default=142.0)
    ap.add_argument("--out", required=True)
    ap.add_argument("--no-crossings", action="store_true")
    ap.add_argument("--element-size-m", type=float, default=1e-3)
    args = ap.parse_args()
    doc: dict[str, Any] = {
        "vehicle": {"wheelset": args.wheelset, "speed_kmh": args.speed_kmh},
        "track": {"n_bays": 4},
        "contact": {"model": args.contact, "element_size_m": args.element_size_m},
        "run": {"run_in_m": 12.0 if args.wheelset == "flexible" else 7.2, "passages": 1},
    }
    built = None
    if args.wheelset == "flexible":
        if args.wheelset_pickle:
            with open(args.wheelset_pickle, "rb") as fh:
                built = pickle.load(fh)
        else:
            from railcorr.wheelset import build_wheelset

            built = build_wheelset(Case.from_dict(doc).wheelset)
    runs: list[tuple[float, list[int]]] = [(args.speed_kmh, s) for s in LINE_SETS]
    if args.wheelset == "flexible" and not args.no_crossings:
        runs += [(v, [m]) for v, m in CROSSINGS]
    rows = []
    cache_root = Path(tempfile.mkdtemp(prefix="railcorr-xc-cache-"))
    for v, lines in runs:
        d = {**doc, "vehicle": {**doc["vehicle"], "speed_kmh": v}}
        case = Case.from_dict(d)
        t0 = time.perf_counter()
        with tempfile.TemporaryDirectory() as tmp:
            xc = cross_check(case, lines, Path(tmp), wheelset=built, cache=Cache(cache_root))
        dt = time.perf_counter() - t0
        for row in xc.rows():
            row.update(
                contact=args.contact,
                wheelset=args.wheelset,
                element_size_m=args.element_size_m,
                wall_s=dt,
            )
            rows.append(row)
            print(
                f"{args.contact:13s} {args.wheelset:8s} {v:6.1f} km/h rail {row['rail']} "
                f"{row['wavelength_m'] * 1e3:7.1f} mm  |W| screen {row['W_screen_abs']:.3e} "
                f"run {row['W_run_abs']:.3e}  ratio {row['abs_ratio']:.3f}  "
                f"dphase {row['phase_diff_deg']:+6.1f}°  ({dt:.0f} s)",
                flush=True,
            )
        Path(args.out).write_text(json.dumps(rows, indent=1))


def table(paths: list[str]) -> str:
    """The markdown table of docs/screening.md from the JSON files of runs."""
    rows = [r for p in paths for r in json.loads(Path(p).read_text())]
    out = [
        "| contact (l) | wheelset | V km/h | λ mm | rail | |W| screen | |W| run | ratio | Δphase |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        out.append(
            f"| {r['contact']} ({r.get('element_size_m', 1e-3) * 1e3:g} mm) | {r['wheelset']} | "
            f"{r['speed_kmh']:.1f} | {r['wavelength_m'] * 1e3:.1f} | {r['rail']} | "
            f"{r['W_screen_abs']:.3g} | {r['W_run_abs']:.3g} | {r['abs_ratio']:.2f} | "
            f"{r['phase_diff_deg']:+.1f}° |"
        )
    return "\n".join(out)


if __name__ == "__main__":
    import sys

    if len(sys.argv) > 2 and sys.argv[1] == "--table":
        print(table(sys.argv[2:]))
    else:
        main()
