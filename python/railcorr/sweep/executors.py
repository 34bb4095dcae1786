"""The executors a sweep runs on: local worker processes, or a Dask cluster.

* :func:`process_pool` — a factory of ``ProcessPoolExecutor``\\ s (the ``forkserver`` start
  method where there is one, else ``spawn``: never a fork of the caller's state; each worker
  pinned to one thread by :func:`~railcorr.sweep.worker.pin_one_thread` and, for the libraries
  loaded before, ``threadpoolctl``). A factory rather than a pool, so that a pool
  broken by a lost worker is replaced by a fresh one for the retry.
* :func:`dask_executor` — ``dask.distributed.Client(address, security=...)`` and
  ``client.get_executor(pure=False)``; Dask is imported only here (the optional extra
  ``railcorr[distributed]``). ``tls://`` addresses take their certificates from Dask's
  configuration (``distributed.comm.tls.*``) or from the explicit files of
  :func:`dask_security`.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Iterator
from concurrent.futures import Executor, ProcessPoolExecutor
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from railcorr.errors import ConfigError
from railcorr.sweep.worker import pin_one_thread

#: The install command a missing Dask points to.
DISTRIBUTED_EXTRA = 'pip install "railcorr[distributed]"'


def available_cores() -> int:
    """The cores this process may run on (its CPU affinity where the platform says)."""
    if hasattr(os, "sched_getaffinity"):
        return max(1, len(os.sched_getaffinity(0)))
    return max(1, os.cpu_count() or 1)


class ProcessPool:
    """A factory of ``ProcessPoolExecutor``\\ s of ``workers`` processes (forkserver or spawn,
    one thread each); call it for a fresh pool."""

    def __init__(self, workers: int | None = None) -> None:
        n = available_cores() if workers is None else int(workers)
        if n < 1:
            raise ConfigError("--workers", f"must be >= 1, got {workers}")
        self.workers = n

    def __call__(self) -> Executor:
        return ProcessPoolExecutor(
            max_workers=self.workers, mp_context=_context(), initializer=pin_one_thread
        )

    def __repr__(self) -> str:
        return f"ProcessPool(workers={self.workers})"


def _context() -> multiprocessing.context.BaseContext:
    """``forkserver`` where the platform has it (a clean server process imports railcorr once;
    every worker, and the fresh pool after a lost worker, is forked from it in milliseconds),
    else ``spawn`` (a clean interpreter per worker)."""
    if "forkserver" in multiprocessing.get_all_start_methods():
        ctx = multiprocessing.get_context("forkserver")
        # railcorr._one_thread first: one BLAS thread, set before the worker module loads numpy
        ctx.set_forkserver_preload(["railcorr._one_thread", "railcorr.sweep.worker"])
        return ctx
    return multiprocessing.get_context("spawn")


def process_pool(workers: int | None = None) -> ProcessPool:
    """A factory of ``ProcessPoolExecutor(workers)`` (default: :func:`available_cores`)."""
    return ProcessPool(workers)


def _import_distributed(flag: str) -> Any:
    try:
        import distributed
    except ImportError:
        raise ConfigError(
            flag,
            "needs Dask's distributed scheduler, which is not installed: "
            f"{DISTRIBUTED_EXTRA} (on this machine and on the workers)",
        ) from None
    return distributed


def dask_security(
    address: str,
    *,
    ca_file: str | None = None,
    cert: str | None = None,
    key: str | None = None,
) -> Any:
    """The ``distributed.Security`` of a connection to ``address``.

    With explicit files (``--tls-ca-file``, ``--tls-cert``, ``--tls-key``): TLS with them,
    encryption required. Without: ``Security()``, which reads Dask's configuration
    (``distributed.comm.tls.ca-file``, ``.client.cert``, ``.client.key``, e.g. from
    ``~/.config/dask/*.yaml`` or ``DASK_DISTRIBUTED__COMM__TLS__...`` variables); a ``tls://``
    address with neither is refused here, naming what to give.
    """
    distributed = _import_distributed("--scheduler")
    files = {"--tls-ca-file": ca_file, "--tls-cert": cert, "--tls-key": key}
    given = {k: v for k, v in files.items() if v}
    for flag, path in given.items():
        if not Path(path).is_file():
            raise ConfigError(flag, f"{path!r} is not a file")
    if given:
        missing = [k for k in files if k not in given and k != "--tls-key"]
        if missing:
            raise ConfigError(missing[0], "is needed with the other --tls-* files")
        if not address.startswith("tls://"):
            raise ConfigError(
                "--scheduler", f"{address!r}: the --tls-* files need a tls:// address"
            )
        return distributed.Security(
            tls_ca_file=ca_file,
            tls_client_cert=cert,
            tls_client_key=key,
            require_encryption=True,
        )
    sec = distributed.Security()
    if address.startswith("tls://") and not (sec.tls_ca_file and sec.tls_client_cert):
        raise ConfigError(
            "--scheduler",
            f"{address!r} is a TLS address, but Dask's configuration holds no client "
            "certificate (distributed.comm.tls.ca-file, .client.cert, .client.key): give "
            "--tls-ca-file, --tls-cert and --tls-key, or configure them (docs/sweep.md)",
        )
    return sec


@contextmanager
def dask_executor(
    address: str, *, security: Any = None, timeout_s: float = 30.0
) -> Iterator[Executor]:
    """An executor on the Dask cluster at ``address`` (``tcp://host:8786``, ``tls://...``);
    the client is closed on leaving. A scheduler that cannot be reached is a ConfigError naming
    ``--scheduler``."""
    distributed = _import_distributed("--scheduler")
    if not isinstance(address, str) or ("://" not in address and ":" not in address):
        raise ConfigError(
            "--scheduler", f"expected an address like tcp://host:8786, got {address!r}"
        )
    sec = dask_security(address) if security is None else security
    try:
        client = distributed.Client(address, security=sec, timeout=timeout_s)
    except (OSError, TimeoutError, ValueError) as exc:
        raise ConfigError(
            "--scheduler", f"cannot connect to the Dask scheduler at {address!r}: {exc}"
        ) from None
    try:
        yield client.get_executor(pure=False)
    finally:
        client.close()


__all__ = ["ProcessPool", "available_cores", "dask_executor", "dask_security", "process_pool"]
