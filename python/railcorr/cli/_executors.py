"""The ``--workers N | --scheduler ADDRESS`` flags shared by the commands that run independent
points (``railcorr sweep``, ``railcorr study``), and the executor they ask for."""

from __future__ import annotations

import argparse
import contextlib
from collections.abc import Iterator
from typing import Any


def add_executor_arguments(p: argparse.ArgumentParser) -> None:
    """``--workers`` or ``--scheduler`` (with its ``--tls-*`` files)."""
    where = p.add_mutually_exclusive_group()
    where.add_argument(
        "--workers",
        type=int,
        metavar="N",
        help="local worker processes, one thread each (default: the number of cores)",
    )
    where.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="the Dask scheduler to run on (tcp://host:8786, tls://host:8786); needs "
        'pip install "railcorr[distributed]"',
    )
    p.add_argument("--tls-ca-file", metavar="FILE", help="tls:// only: the CA certificate (PEM)")
    p.add_argument("--tls-cert", metavar="FILE", help="tls:// only: this client's certificate")
    p.add_argument("--tls-key", metavar="FILE", help="tls:// only: its private key")


@contextlib.contextmanager
def executor_from_args(args: argparse.Namespace, n_points: int) -> Iterator[Any]:
    """The executor the flags ask for (Dask imported only for --scheduler)."""
    from railcorr.errors import ConfigError
    from railcorr.sweep.executors import dask_executor, dask_security, process_pool

    tls = {
        "--tls-ca-file": args.tls_ca_file,
        "--tls-cert": args.tls_cert,
        "--tls-key": args.tls_key,
    }
    if args.scheduler is None:
        given = [k for k, v in tls.items() if v]
        if given:
            raise ConfigError(given[0], "applies to a --scheduler tls:// address only")
        pool = process_pool(args.workers)
        pool.workers = max(1, min(pool.workers, n_points))
        yield pool
        return
    sec = dask_security(
        args.scheduler, ca_file=args.tls_ca_file, cert=args.tls_cert, key=args.tls_key
    )
    with dask_executor(args.scheduler, security=sec) as ex:
        yield ex
