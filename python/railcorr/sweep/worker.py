"""What runs in a worker: one point of a sweep, one thread, its faults caught and reported.

:func:`run_point` is the function every executor is given (a top-level function with plain
arguments, so that ``ProcessPoolExecutor`` and Dask can ship it). It never raises for a fault of
the point itself (bad input met at run time, a solver that does not converge, a bug): it returns a
:class:`PointReport` with ``status = "failed"`` and the message, so the other points go on. Only a
lost worker (the process killed) reaches the caller as an exception of the executor.
"""

from __future__ import annotations

import contextlib
import json
import os
import socket
import time
import tomllib
import traceback
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
from numpy.typing import NDArray

from railcorr._io import write_atomic
from railcorr._threads import THREAD_VARIABLES
from railcorr.case import Case
from railcorr.growth import checkpoint_path, run_growth
from railcorr.interaction import Passage, PassageResult

FloatArray = NDArray[np.float64]
T = TypeVar("T")


def pin_one_thread() -> None:
    """Initializer of a sweep's worker processes: the numerical libraries on one thread each
    (the workers are the parallelism; more threads per worker would fight over the cores)."""
    for name in THREAD_VARIABLES:
        os.environ[name] = "1"


@contextlib.contextmanager
def _one_thread() -> Iterator[None]:
    """BLAS pools already loaded (numpy was imported before the initializer ran, or the worker
    is a long-lived Dask process) limited to one thread for the point."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover - threadpoolctl is a dependency
        yield
        return
    with threadpool_limits(limits=1):
        yield


class OneThreadPassage(Passage):
    """The passage with its two contacts solved on one thread (``threads=False``)."""

    def run(self, surfaces: Any, **kw: Any) -> PassageResult:
        kw["threads"] = False
        return super().run(surfaces, **kw)


@dataclass(frozen=True)
class PointTask:
    """One point to compute: its name, its case (the resolved TOML, as every output echoes it),
    where relative paths of the case refer to, and the point's RUN file."""

    name: str
    case_toml: str
    base_dir: str | None
    run_file: str


@dataclass(frozen=True, eq=False)
class PointReport:
    """What a worker returns for one point (``status`` "ok" or "failed")."""

    name: str
    status: str
    error: str = ""
    traceback: str = ""
    wall_time_s: float = float("nan")
    growth_rate: FloatArray | None = None  # (2, bands)
    wear_ratio: FloatArray | None = None
    band_centre_wavelength_m: FloatArray | None = None
    host: str = ""
    pid: int = 0


def running_marker(run_file: str | Path) -> Path:
    """The file that says a worker has started the point (it holds the host and pid)."""
    p = Path(run_file)
    return p.with_name(p.name + ".running")


def run_point(task: PointTask) -> PointReport:
    """Run one point: ``run_growth`` of its case into its RUN file, resumed from the point's own
    checkpoint when one is there; the flexible wheelset from the disk cache."""
    host, pid = socket.gethostname(), os.getpid()
    marker = running_marker(task.run_file)
    t0 = time.perf_counter()
    try:
        write_atomic(marker, json.dumps({"host": host, "pid": pid, "started": time.time()}))
    except OSError:
        pass  # the marker only sharpens the retry of a lost worker
    try:
        with _one_thread():
            case = Case.from_dict(tomllib.loads(task.case_toml), base_dir=task.base_dir)
            built = None
            if case.vehicle.wheelset == "flexible":
                from railcorr.wheelset.cache import cached_wheelset

                built = cached_wheelset(case.wheelset, progress=False)
            passage = OneThreadPassage(case, wheelset=built)
            resume = checkpoint_path(task.run_file).exists()
            res = run_growth(case, task.run_file, resume=resume, passage=passage)
        return PointReport(
            task.name,
            "ok",
            wall_time_s=res.wall_time_s,
            growth_rate=np.asarray(res.growth_rate),
            wear_ratio=np.asarray(res.wear_ratio),
            band_centre_wavelength_m=np.asarray(res.band_centre_m),
            host=host,
            pid=pid,
        )
    except Exception as exc:
        return PointReport(
            task.name,
            "failed",
            error=f"{type(exc).__name__}: {exc}",
            traceback=traceback.format_exc(),
            wall_time_s=time.perf_counter() - t0,
            host=host,
            pid=pid,
        )
    finally:
        marker.unlink(missing_ok=True)


def run_one_thread(fn: Callable[..., T], *args: Any) -> T:
    """``fn(*args)`` with the numerical libraries on one thread: work an executor runs beside
    the points (a study's mechanism and screen), as frugal with the cores as a point."""
    with _one_thread():
        return fn(*args)


__all__ = ["PointReport", "PointTask", "pin_one_thread", "run_one_thread", "run_point"]
