"""Named cases run as independent growth runs, on any executor, with faults contained.

:func:`run_points` is the engine under :func:`~railcorr.sweep.run_sweep` (the grid) and under
any other set of cases (a study): each ``(name, case)`` is one
:func:`~railcorr.growth.run_growth` into ``OUT_DIR/<name>.nc``. The folder is the state:

* ``<name>.nc`` — the point's RUN file; complete only once ``run_growth`` has written it
  (atomically), so its presence means the point is done;
* ``<name>.nc.checkpoint.npz`` — the point's own growth checkpoint (a point killed mid-run
  continues from its last passage);
* ``<name>.error.json`` — a point that failed: the message and the traceback;
* ``<name>.nc.running`` — a worker has started the point (its host and pid).

Faults: a point that raises is reported (``status = "failed"``, ``error``) and the others go
on; a worker lost mid-point (``BrokenProcessPool``, Dask's ``KilledWorker`` or
``CommClosedError``) is retried once, on a fresh pool (points that had not started when a pool
broke are resubmitted without counting); with ``resume`` only missing or failed points run.
"""

from __future__ import annotations

import json
import math
import re
import sys
from collections.abc import Callable, Sequence
from concurrent.futures import (
    FIRST_COMPLETED,
    BrokenExecutor,
    Executor,
    Future,
    ProcessPoolExecutor,
    wait,
)
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from railcorr._io import write_atomic
from railcorr.case import Case
from railcorr.errors import ConfigError
from railcorr.growth import GrowthResult, GrowthState, check_same_version, checkpoint_path
from railcorr.sweep.worker import PointReport, PointTask, run_point, running_marker

FloatArray = NDArray[np.float64]
ERROR_FORMAT = "railcorr.SweepPointError/1"
#: Names of points: file-name safe, no leading dot.
_NAME = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.=+-]{0,199}$")
#: How a lost worker shows itself: the exception class names (Dask's without importing Dask).
_LOST_NAMES = frozenset({"KilledWorker", "CommClosedError", "BrokenProcessPool"})
#: Times a point may be lost with its worker before it is recorded as failed.
MAX_LOST = 2

ExecutorLike = Executor | Callable[[], Executor] | None


@dataclass(frozen=True, eq=False)
class PointOutcome:
    """The outcome of one point.

    Attributes
    ----------
    name : str
        The point's name (its files are ``<out_dir>/<name>.*``).
    status : str
        ``"ok"`` or ``"failed"``.
    error : str
        ``""`` when ok; else ``"<ExceptionClass>: <message>"`` (``"worker lost twice: ..."``
        for a point that took its worker down twice).
    run_file : Path
        The point's RUN file (exists when ok).
    wall_time_s : float
        The point's own wall time (its growth run's, resumed parts included).
    growth_rate, wear_ratio : ndarray (2, bands) or None
        Per rail and band (the RUN file's variables), None when failed.
    band_centre_wavelength_m : ndarray (bands,) or None
    reused : bool
        Read from an earlier run's complete file (``resume``), not computed now.
    attempts : int
        Times the point was submitted now (0 when reused).
    """

    name: str
    status: str
    error: str
    run_file: Path
    wall_time_s: float
    growth_rate: FloatArray | None = None
    wear_ratio: FloatArray | None = None
    band_centre_wavelength_m: FloatArray | None = None
    reused: bool = False
    attempts: int = 0

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def load(self) -> GrowthResult:
        """The point's whole growth run (its RUN file)."""
        if not self.ok:
            raise ConfigError(self.name, f"the point failed, it has no run file: {self.error}")
        return GrowthResult.load(self.run_file)

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "status": self.status,
            "error": self.error,
            "run_file": str(self.run_file),
            "wall_time_s": self.wall_time_s,
            "reused": self.reused,
        }


def error_file(run_file: Path) -> Path:
    return run_file.with_name(run_file.name.removesuffix(".nc") + ".error.json")


def _state_files(run_file: Path) -> list[Path]:
    return [run_file, checkpoint_path(run_file), error_file(run_file)]


def _same_case(a: Case, b: Case) -> bool:
    return a.to_dict() == b.to_dict()


def _reuse(name: str, case: Case, run_file: Path) -> PointOutcome | None:
    """The outcome of a point whose RUN file is there (resume); None if the file is unreadable
    (then it is computed again). A complete file of another case is an error: the sweep's
    case or grid changed since."""
    try:
        res = GrowthResult.load(run_file)
    except ConfigError as exc:
        print(
            f"railcorr: note: {run_file} is not a readable run file ({exc}); the point runs again",
            file=sys.stderr,
        )
        run_file.unlink(missing_ok=True)
        return None
    check_same_version(run_file, res.railcorr_version, f"point {name!r}")
    if not _same_case(res.case, case):
        raise ConfigError(
            str(run_file),
            f"point {name!r} was computed for another case (its config_toml differs): the case "
            "or the grid changed since that run; use another output or delete its folder",
        )
    return PointOutcome(
        name,
        "ok",
        "",
        run_file,
        res.wall_time_s,
        np.asarray(res.growth_rate),
        np.asarray(res.wear_ratio),
        np.asarray(res.band_centre_m),
        reused=True,
    )


def _outcome(rep: PointReport, run_file: Path, attempts: int) -> PointOutcome:
    return PointOutcome(
        rep.name,
        rep.status,
        rep.error,
        run_file,
        rep.wall_time_s,
        rep.growth_rate,
        rep.wear_ratio,
        rep.band_centre_wavelength_m,
        attempts=attempts,
    )


def _failed(name: str, run_file: Path, error: str, attempts: int) -> PointOutcome:
    return PointOutcome(name, "failed", error, run_file, math.nan, attempts=attempts)


def _record_failure(out: PointOutcome, tb: str = "") -> None:
    doc = {
        "format": ERROR_FORMAT,
        "name": out.name,
        "status": out.status,
        "error": out.error,
        "attempts": out.attempts,
        "traceback": tb,
    }
    try:
        write_atomic(error_file(out.run_file), json.dumps(doc, indent=2) + "\n")
    except OSError as exc:
        print(f"railcorr: note: cannot record the failure of {out.name}: {exc}", file=sys.stderr)


def _is_lost(exc: BaseException) -> bool:
    return isinstance(exc, BrokenExecutor) or any(
        c.__name__ in _LOST_NAMES for c in type(exc).__mro__
    )


def _check_points(points: Sequence[tuple[str, Case]]) -> None:
    seen: set[str] = set()
    for item in points:
        if not (isinstance(item, tuple | list) and len(item) == 2):
            raise ConfigError("points", f"expected (name, Case) pairs, got {item!r}")
        name, case = item
        if not isinstance(name, str) or not _NAME.match(name):
            raise ConfigError(
                "points",
                f"{name!r} is not a point name (letters, digits, _ . = + -; no leading dot)",
            )
        if name in seen:
            raise ConfigError("points", f"the name {name!r} is given twice")
        if not isinstance(case, Case):
            raise ConfigError(name, f"expected a railcorr.case.Case, got {type(case).__name__}")
        seen.add(name)


def _prepare(
    points: Sequence[tuple[str, Case]], out_dir: Path, resume: bool
) -> tuple[dict[str, PointOutcome], list[PointTask]]:
    """The points already done (resume) and the tasks of the others; every decision about the
    folder's state is taken here, before any point runs."""
    done: dict[str, PointOutcome] = {}
    tasks: list[PointTask] = []
    if not resume:
        held = [p for name, _ in points for p in _state_files(out_dir / f"{name}.nc") if p.exists()]
        if held:
            raise ConfigError(
                "--resume",
                f"{str(out_dir)!r} holds {len(held)} files of these points from an earlier run "
                f"(e.g. {held[0].name}): resume it (--resume, resume=True: only missing or "
                "failed points run) or delete the folder",
            )
    for name, case in points:
        run_file = out_dir / f"{name}.nc"
        ckpt = checkpoint_path(run_file)
        if resume and run_file.exists():
            # complete (run_growth writes it atomically); a checkpoint beside it is the
            # leftover of a run killed between writing the file and deleting its checkpoint
            reused = _reuse(name, case, run_file)
            if reused is not None:
                ckpt.unlink(missing_ok=True)
                done[name] = reused
                continue
        if resume and ckpt.exists():
            GrowthState.load(ckpt, case)  # another case's checkpoint: refused now, by name
        error_file(run_file).unlink(missing_ok=True)
        running_marker(run_file).unlink(missing_ok=True)
        base = None if case.base_dir is None else str(Path(case.base_dir).resolve())
        tasks.append(PointTask(name, case.to_toml(), base, str(run_file)))
    return done, tasks


def _prewarm_wheelsets(points: Sequence[tuple[str, Case]], names: set[str]) -> None:
    """Build (or find) each distinct flexible wheelset once, here, before the workers start:
    they then read it from the disk cache instead of building it once per point."""
    from railcorr.wheelset.cache import cached_wheelset

    seen: list[Any] = []
    for name, case in points:
        if name in names and case.vehicle.wheelset == "flexible" and case.wheelset not in seen:
            seen.append(case.wheelset)
            cached_wheelset(case.wheelset)


class _Runner:
    """Submits the tasks, replaces a broken pool, retries lost points once."""

    def __init__(self, executor: ExecutorLike, report: Callable[[PointOutcome, str], None]):
        self.spec = executor
        self.report = report
        self.owned: Executor | None = None
        self.current: Executor | None = None

    def _executor(self, fresh: bool) -> Executor:
        if self.current is not None and not fresh:
            return self.current
        if self.owned is not None:
            self.owned.shutdown(wait=False, cancel_futures=True)
            self.owned = None
        spec = self.spec
        if isinstance(spec, ProcessPoolExecutor) and fresh:
            # the caller's pool broke: a new one of the same size for the retry
            from railcorr.sweep.executors import process_pool

            self.owned = self.current = process_pool(getattr(spec, "_max_workers", None))()
        elif isinstance(spec, Executor):
            self.current = spec  # e.g. Dask's: the cluster replaces its lost workers itself
        else:
            assert spec is not None
            self.owned = self.current = spec()
        return self.current

    def run(self, tasks: list[PointTask]) -> None:
        lost = dict.fromkeys((t.name for t in tasks), 0)
        attempts = dict.fromkeys((t.name for t in tasks), 0)
        pending = list(tasks)
        fresh = False
        idle_breaks = 0
        try:
            while pending:
                ex = self._executor(fresh)
                futures: dict[Future[PointReport], PointTask] = {}
                for t in pending:
                    attempts[t.name] += 1
                    futures[ex.submit(run_point, t)] = t
                retry: list[PointTask] = []
                broke = counted = False
                todo = set(futures)
                while todo:
                    finished, todo = wait(todo, return_when=FIRST_COMPLETED)
                    for fut in sorted(finished, key=lambda f: futures[f].name):
                        t = futures[fut]
                        run_file = Path(t.run_file)
                        try:
                            rep = fut.result()
                        except Exception as exc:
                            if not _is_lost(exc):
                                out = _failed(
                                    t.name,
                                    run_file,
                                    f"{type(exc).__name__}: {exc}",
                                    attempts[t.name],
                                )
                                self.report(out, "")
                                continue
                            broke |= isinstance(exc, BrokenExecutor)
                            marker = running_marker(run_file)
                            # a pool that broke fails every queued future: only the points that
                            # had started count as lost
                            if marker.exists() or not isinstance(exc, BrokenExecutor):
                                lost[t.name] += 1
                                counted = True
                            marker.unlink(missing_ok=True)
                            if lost[t.name] >= MAX_LOST:
                                why = f"worker lost twice ({type(exc).__name__}: {exc})"
                                self.report(_failed(t.name, run_file, why, attempts[t.name]), "")
                            else:
                                retry.append(t)
                            continue
                        self.report(_outcome(rep, run_file, attempts[t.name]), rep.traceback)
                if broke and not counted:
                    idle_breaks += 1  # the pool broke before any point started (spawn failed)
                    if idle_breaks >= MAX_LOST:
                        for t in retry:
                            why = "the worker pool broke twice before the point started"
                            self.report(
                                _failed(t.name, Path(t.run_file), why, attempts[t.name]), ""
                            )
                        retry = []
                if retry and broke:
                    print(
                        f"railcorr: note: a worker was lost; {len(retry)} point(s) run again on "
                        "a fresh pool",
                        file=sys.stderr,
                    )
                pending = sorted(retry, key=lambda t: t.name)
                fresh = broke
        finally:
            if self.owned is not None:
                self.owned.shutdown(wait=True, cancel_futures=True)
                self.owned = None


def run_points(
    points: Sequence[tuple[str, Case]],
    out_dir: str | Path,
    executor: ExecutorLike = None,
    *,
    resume: bool = False,
    progress: bool = True,
    on_point: Callable[[PointOutcome, int, int], None] | None = None,
) -> list[PointOutcome]:
    """Run every ``(name, case)`` as one growth run into ``out_dir/<name>.nc``.

    Parameters
    ----------
    points : sequence of (str, Case)
        Named cases (names unique, file-name safe). Any cases: a grid's points, a study's.
    out_dir : path
        The points' folder (created); it holds their state (module docstring).
    executor : Executor, callable returning an Executor, or None
        None: one after another in this process. An ``Executor`` (a ``ProcessPoolExecutor``,
        Dask's ``client.get_executor(pure=False)``, ...): the points are submitted to it; it is
        not shut down. A callable (e.g. :func:`railcorr.sweep.executors.process_pool`): called
        for the executor, and again for a fresh one when a lost worker broke it; shut down at
        the end. A broken ``ProcessPoolExecutor`` passed as such is replaced by a new pool of
        the same size for the retry.
    resume : bool
        Reuse the complete RUN files of these points and their checkpoints; only missing or
        failed points run. Without it, files of these points in ``out_dir`` are an error.
    progress : bool
        One bar over the points on stderr (tqdm).
    on_point : callable(outcome, done, total), optional
        Called in this process as each point finishes (in completion order).

    Returns
    -------
    list of PointOutcome
        In the order of ``points`` (never the completion order).

    Raises
    ------
    ConfigError
        Before any point runs: bad names, files of an earlier run without ``resume``, a complete
        file or a checkpoint of another case. A point's own failure is never raised: it is
        its outcome.
    """
    _check_points(points)
    # absolute: a worker elsewhere (a Dask worker, started in another folder) writes the
    # points where this process means them, not under its own working directory
    out = Path(out_dir).resolve()
    out.mkdir(parents=True, exist_ok=True)
    done, tasks = _prepare(points, out, resume)
    total = len(points)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=total, initial=len(done), unit="point", desc="sweep", leave=True)
    count = {"n": len(done), "failed": 0}

    def report(o: PointOutcome, tb: str) -> None:
        done[o.name] = o
        count["n"] += 1
        if not o.ok:
            count["failed"] += 1
            _record_failure(o, tb)
        if bar is not None:
            bar.update(1)
            if count["failed"]:
                bar.set_postfix(failed=count["failed"])
        if on_point is not None:
            on_point(o, count["n"], total)

    try:
        if tasks:
            _prewarm_wheelsets(points, {t.name for t in tasks})
        if executor is None:
            for t in tasks:
                rep = run_point(t)
                report(_outcome(rep, Path(t.run_file), 1), rep.traceback)
        else:
            _Runner(executor, report).run(tasks)
    finally:
        if bar is not None:
            bar.close()
    return [done[name] for name, _ in points]


__all__ = ["PointOutcome", "run_points"]
