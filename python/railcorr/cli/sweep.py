"""``railcorr sweep [CASE.toml] --speed-kmh A:B:STEP [--set KEY=V1,V2 ...] [--seeds A:B]
[--workers N | --scheduler ADDRESS] --out SWEEP.nc [--resume] [--json] [--plot FILE.png]
[--no-progress]``.

The growth loop over a grid of speeds, case values and roughness seeds (:mod:`railcorr.sweep`,
docs/sweep.md): one ``railcorr run`` per point, on local worker processes or a Dask cluster;
``SWEEP.nc`` holds the grid's growth rates, each point's RUN file is kept under
``SWEEP.points/``. ``--json`` prints one object (:meth:`SweepResult.to_dict`): ``grid``,
``points`` (each ``name``, ``index``, ``values``, ``status``, ``error``, ``wall_time_s``),
``points_ok``, ``points_failed``, per rail the band of largest growth (``rails``),
``wall_time_s``, ``points_dir``.

Exit status: 0 when every point ran; 3 when some failed (the sweep file is written all the same,
the failed points' ``status`` and ``error`` in it and on stderr); 2 for input refused before any
point runs (a bad grid, a ``--set`` of an unknown key or a bad value, naming it).
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from railcorr.case import Case
from railcorr.cli._executors import add_executor_arguments, executor_from_args
from railcorr.cli.passage import output_file, print_notes, progress_wanted
from railcorr.results import jsonable

RAIL_NAMES = ("low", "high")


def register(sub: Any) -> None:
    """Add the ``sweep`` sub-command."""
    p = sub.add_parser(
        "sweep",
        help="growth over a grid of speeds, case values and roughness seeds (local cores or Dask)",
        description=(
            "Runs the growth loop (railcorr run) at every point of a grid: the case with "
            "vehicle.speed_kmh, the --set values and irregularity.seed replaced; writes the "
            "growth rates over the grid (SWEEP.nc) and keeps each point's run file under "
            "SWEEP.points/. Exit status 3 when some points failed (they are in the file)."
        ),
    )
    p.add_argument("case", nargs="?", metavar="CASE.toml", help="case file (default: built-in)")
    p.add_argument(
        "--speed-kmh",
        required=True,
        metavar="A:B:STEP",
        help="speeds in km/h: A:B:STEP from A to B inclusive when B lands on the grid "
        "(100:220:10 gives 13 speeds, 100:215:10 ends at 210), A:B (step 1) or V1,V2,...",
    )
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=V1,V2",
        help="one more dimension: a case key (section.key, as in the case file) and its values "
        "as TOML values, e.g. track.railpad_stiffness_N_m=150e6,300e6; may be repeated",
    )
    p.add_argument(
        "--seeds",
        metavar="A:B",
        help="seeds of the ISO 3095 roughness (irregularity.seed), A:B inclusive or S1,S2,...; "
        "the case's irregularity must be kind = 'iso3095'",
    )
    add_executor_arguments(p)
    p.add_argument("--out", required=True, metavar="SWEEP.nc", help="the sweep file to write")
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue an interrupted sweep: only missing or failed points run",
    )
    p.add_argument("--json", action="store_true", help="print one JSON summary on stdout")
    p.add_argument("--plot", metavar="FILE.png", help="the growth maps (one per rail)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    p.set_defaults(func=_run)


def _describe(values: dict[str, Any]) -> str:
    return ", ".join(
        f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}" for k, v in values.items()
    )


def print_sweep(summary: dict[str, Any], out: str) -> None:
    """The readable summary of a sweep."""
    grid = summary["grid"]
    sizes = {"speed_kmh": len(grid["speed_kmh"]), "seed": len(grid["seeds"] or ())}
    sizes.update({k: len(v) for k, v in grid["set"].items()})
    shape = " × ".join(f"{sizes[d]} {d}" for d in grid["dims"])
    n = summary["points_ok"] + summary["points_failed"]
    print(
        f"railcorr sweep: {n} points ({shape}), {summary['points_ok']} ok, "
        f"{summary['points_failed']} failed; wrote {out} (points in {summary['points_dir']}/)"
    )
    for r, rail in enumerate(summary["rails"]):
        best = rail["largest_growth"]
        if best is None:
            print(f"  rail {r} ({RAIL_NAMES[r]}): no growth rate (no band with initial content)")
            continue
        where = {k: v for k, v in best.items() if k in grid["dims"]}
        spread = ""
        if "growth_rate_p05" in best:
            spread = (
                f" (seeds p05..p95 {best['growth_rate_p05']:.3g}..{best['growth_rate_p95']:.3g})"
            )
        print(
            f"  rail {r} ({RAIL_NAMES[r]}): largest γ = {best['growth_rate']:.3g} per passage"
            f"{spread} at λ = {best['band_centre_wavelength_m'] * 1e3:.3g} mm "
            f"({best['band_centre_frequency_Hz']:.0f} Hz), {_describe(where)}"
        )


def _run(args: argparse.Namespace) -> int:
    from railcorr.plotting import save_png
    from railcorr.sweep import SweepGrid, points_dir, run_sweep

    output_file("--out", args.out)
    output_file("--plot", args.plot)
    case = Case.from_toml(args.case)
    print_notes(case)
    grid = SweepGrid.parse(args.speed_kmh, args.set, args.seeds)
    points = grid.points(case)  # every point checked before anything starts
    values = {name: grid.values(ix) for ix, name, _ in points}
    if args.resume and not points_dir(args.out).exists():
        print("railcorr: note: no earlier points to resume from; the sweep starts", file=sys.stderr)
    progress = progress_wanted(args)
    lines = not (progress or args.json)

    def on_point(o: Any, done: int, total: int) -> None:
        if not o.ok:
            print(
                f"railcorr: point {o.name} ({_describe(values[o.name])}) failed: {o.error}",
                file=sys.stderr,
            )
        elif lines:
            print(
                f"railcorr: point {done}/{total} {o.name} ({_describe(values[o.name])}) done in "
                f"{o.wall_time_s:.1f} s",
                file=sys.stderr,
            )

    try:
        with executor_from_args(args, len(points)) as ex:
            result = run_sweep(
                case,
                grid,
                args.out,
                ex,
                resume=args.resume,
                progress=progress,
                on_point=on_point,
            )
    except KeyboardInterrupt:
        print(
            f"railcorr: interrupted; `--resume` continues the sweep from {points_dir(args.out)}/",
            file=sys.stderr,
        )
        return 130
    if args.plot:
        axs = result.plot()
        save_png(axs[0, 0], args.plot)
    summary = result.to_dict()
    if args.json:
        sys.stdout.write(json.dumps(jsonable(summary), allow_nan=False) + "\n")
    else:
        print_sweep(summary, args.out)
    if result.n_failed:
        print(
            f"railcorr: error: {result.n_failed} of {result.status.size} points failed (their "
            f"status and error are in {args.out}; --resume runs them again)",
            file=sys.stderr,
        )
        return 3
    return 0


__all__ = ["print_sweep", "register"]
