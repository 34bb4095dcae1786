"""``railcorr passage [CASE.toml] --out PASSAGE.nc [--json] [--plot FILE.png] [--no-progress]``.

One wheelset passage (run-in plus one recorded lap) of the coupled vehicle–track interaction;
the passage file's names are documented in docs/interaction.md. Without CASE the built-in
default case is run. ``--json`` prints exactly one JSON object on stdout: ``steps``,
``time_step_s``, ``wall_time_s``, ``contact_time_s``, ``build_time_s`` (the models built),
``loop_time_s`` (the time loop alone) and ``rails`` (per rail
``mean_normal_force_N``, ``min_normal_force_N``, ``max_normal_force_N``, ``mean_force_x_N``,
``contact_loss_steps``); notes on defaults and the progress bar go to stderr.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path
from typing import Any

from railcorr.case import Case
from railcorr.errors import ConfigError
from railcorr.results import jsonable


def register(sub: Any) -> None:
    """Add the ``passage`` sub-command."""
    p = sub.add_parser(
        "passage",
        help="one wheelset passage over the cyclic track (time-domain interaction)",
        description=(
            "Time-domain vehicle-track interaction (Vila Tortosa et al. 2014, §2): the flexible "
            "rotating (or rigid) wheelset on the cyclic track, both wheels' contacts solved in "
            "every step; writes the recorded lap as NetCDF."
        ),
    )
    p.add_argument("case", nargs="?", metavar="CASE.toml", help="case file (default: built-in)")
    p.add_argument("--out", required=True, metavar="PASSAGE.nc", help="the passage file to write")
    p.add_argument("--json", action="store_true", help="print one JSON summary on stdout")
    p.add_argument(
        "--plot",
        metavar="FILE.png",
        help="normal and creep forces: the lap, two sleeper bays, spectra (PNG + SVG beside)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    p.set_defaults(func=_run)


def progress_wanted(args: argparse.Namespace) -> bool:
    """A progress bar only on a terminal and unless switched off."""
    return not args.no_progress and sys.stderr.isatty()


def output_file(flag: str, path: str | None) -> None:
    """Refuse, before any work, an output path that cannot become a file."""
    if path is None:
        return
    p = Path(path)
    if p.is_dir():
        raise ConfigError(flag, f"{path!r} is a folder; give the name of the file to write")
    parent = p.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir() or not os.access(parent, os.W_OK | os.X_OK):
        raise ConfigError(flag, f"cannot write {path!r}: {str(parent)!r} is not a writable folder")


#: A recorded lap that differs from the lap before by more than this share of its own
#: fluctuation has not settled: said on stderr.
SETTLED = 0.1


def lap_note(case: Case, res: Any) -> None:
    """A note on stderr when the recorded lap is not periodic (a run-in too short)."""
    p = res.lap_periodicity
    if p <= SETTLED:
        return
    what = "was not measured (no lap before it)" if p != p else f"differs by {p:.2g}"
    print(
        f"railcorr: note: the recorded lap {what} from the lap before (rms of the normal force's "
        f"change over its fluctuation): the run-in, run.run_in_m = {case.run.run_in_m:g} m, may "
        f"be too short to settle (track length {case.track.length_m:g} m)",
        file=sys.stderr,
    )


def print_notes(case: Case) -> None:
    for note in case.notes:
        print(f"railcorr: note: {note}", file=sys.stderr)


def _run(args: argparse.Namespace) -> int:
    from railcorr.interaction import run_passage

    output_file("--out", args.out)
    output_file("--plot", args.plot)
    case = Case.from_toml(args.case)
    print_notes(case)
    result = run_passage(case, progress=progress_wanted(args))
    lap_note(case, result)
    result.save(args.out)
    if args.plot:
        from railcorr.plotting import save_figure

        save_figure(result.figure(), args.plot)
    summary = result.summary()
    if args.json:
        sys.stdout.write(json.dumps(jsonable(summary), allow_nan=False) + "\n")
    else:
        print(f"railcorr passage: {summary['steps']} steps of {summary['time_step_s']:.3g} s")
        for r, rs in enumerate(summary["rails"]):
            name = "low" if r == 0 else "high"
            print(
                f"  rail {r} ({name}): N mean {rs['mean_normal_force_N'] / 1e3:.4g} kN "
                f"[{rs['min_normal_force_N'] / 1e3:.4g}, {rs['max_normal_force_N'] / 1e3:.4g}], "
                f"Fx mean {rs['mean_force_x_N'] / 1e3:.4g} kN, "
                f"contact lost in {rs['contact_loss_steps']} steps"
            )
        print(
            f"  wall {summary['wall_time_s']:.1f} s (contact {summary['contact_time_s']:.1f} s); "
            f"wrote {args.out}"
        )
    return 0
