"""Sweeps: the growth loop over a grid of speeds, case values and roughness seeds.

The room above the growth loop (:mod:`railcorr.growth`): every point is one
:func:`~railcorr.growth.run_growth` of the case with ``vehicle.speed_kmh``, the ``--set`` values
and ``irregularity.seed`` replaced (:class:`~railcorr.sweep.grid.SweepGrid`); the points are
independent and run on any ``concurrent.futures.Executor`` — local worker processes
(:func:`~railcorr.sweep.executors.process_pool`) or a Dask cluster
(:func:`~railcorr.sweep.executors.dask_executor`). :func:`run_points` runs any named cases with
the same fault handling, resume and point files; :func:`run_sweep` is the grid on top of it.
See docs/sweep.md.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from railcorr.case import Case
from railcorr.errors import ConfigError
from railcorr.sweep.grid import SweepGrid, parse_range, parse_set
from railcorr.sweep.lines import CharacteristicLine, characteristic_lines
from railcorr.sweep.points import ExecutorLike, PointOutcome, run_points
from railcorr.sweep.result import SweepResult, assemble, points_dir


def _lines(
    grid: SweepGrid, points: list[tuple[tuple[int, ...], str, Case]]
) -> tuple[tuple[int, CharacteristicLine], ...]:
    """The characteristic lines of each panel (combination of the ``--set`` values), from the
    case of the panel's first point (speed and seed do not move them)."""
    nsets = len(grid.sets)
    seen: dict[tuple[int, ...], int] = {}
    out: list[tuple[int, CharacteristicLine]] = []
    v = grid.speed_kmh
    span = max(v) - min(v)
    pad = 0.1 * span if span > 0 else 10.0
    rng = (max(1.0, min(v) - pad), max(v) + pad)
    for ix, _, case in points:
        key = ix[1 : 1 + nsets]
        if key in seen:
            continue
        panel = len(seen)
        seen[key] = panel
        out += [(panel, ln) for ln in characteristic_lines(case, rng)]
    return tuple(out)


def run_sweep(
    case: Case,
    grid: SweepGrid | Mapping[str, Sequence[Any]],
    out: str | Path,
    executor: ExecutorLike = None,
    *,
    resume: bool = False,
    progress: bool = False,
    on_point: Callable[[PointOutcome, int, int], None] | None = None,
) -> SweepResult:
    """Run the growth loop at every point of ``grid`` and write the sweep file ``out``.

    Parameters
    ----------
    case : Case
        The base case; each point replaces its speed, ``--set`` values and seed.
    grid : SweepGrid or mapping
        The grid, or ``{"speed_kmh": [...], "<case key>": [...], "seed": [...]}``
        (:meth:`SweepGrid.from_mapping`).
    out : path
        The sweep file (``SWEEP.nc``); the points' RUN files go to ``SWEEP.points/``.
    executor : Executor, callable returning one, or None
        Where the points run (:func:`run_points`): None in this process, one after another.
    resume : bool
        Reuse the complete points of an earlier run of the same sweep; only missing or failed
        points run (each from its own checkpoint, if it has one).
    progress : bool
        One bar over the points on stderr.
    on_point : callable(outcome, done, total), optional
        Called as each point finishes.

    Returns
    -------
    SweepResult
        Also written to ``out``. Failed points are in it (``status``, ``error``), never raised.

    Raises
    ------
    ConfigError
        Before any point runs: a bad grid or a point whose case is refused (naming the key,
        the value and the point), files of an earlier sweep without ``resume``.
    """
    t0 = time.perf_counter()
    if not isinstance(case, Case):
        raise ConfigError("case", f"expected a railcorr.case.Case, got {type(case).__name__}")
    g = grid if isinstance(grid, SweepGrid) else SweepGrid.from_mapping(grid)
    points = g.points(case)  # every point checked before any runs
    outcomes = run_points(
        [(name, c) for _, name, c in points],
        points_dir(out),
        executor,
        resume=resume,
        progress=progress,
        on_point=on_point,
    )
    by_index = {ix: o for (ix, _, _), o in zip(points, outcomes, strict=True)}
    result = assemble(
        case,
        g,
        by_index,
        out=out,
        lines=_lines(g, points),
        total_wall_time_s=time.perf_counter() - t0,
    )
    result.save(out)
    return result


__all__ = [
    "CharacteristicLine",
    "PointOutcome",
    "SweepGrid",
    "SweepResult",
    "parse_range",
    "parse_set",
    "points_dir",
    "run_points",
    "run_sweep",
]
