"""One writer per output: the lock a growth run holds on its ``--out`` (docs/reliability.md).

A run writes its checkpoint after every passage and its run file at the end; two runs on the
same ``--out`` would overwrite each other's checkpoints and interleave their passages. The lock
is ``OUT.lock`` beside the output: an advisory ``flock`` held for the life of the run, with the
holder's process id, host and start time written into the file for the message of whoever is
refused. The kernel releases a ``flock`` when its holder dies, however it dies (SIGKILL, power
loss of a local disk), so a lock file left by a dead run is recognised as stale — its lock can
be taken — and is taken over with a note on stderr; process ids are never guessed at, so a
reused id cannot keep a stale lock alive. Under the lock the temporary files a killed writer
left (``.OUT.XXXXXXXX.tmp``, ``.OUT.checkpoint.npz.XXXXXXXX.tmp``) are removed: nobody else
can be writing them.
"""

from __future__ import annotations

import fcntl
import functools
import json
import os
import re
import socket
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, ParamSpec, TypeVar

from railcorr.errors import ConfigError

P = ParamSpec("P")
R = TypeVar("R")


def lock_path(out: str | Path) -> Path:
    """The lock file of the output ``out``."""
    p = Path(out)
    return p.with_name(p.name + ".lock")


def _holder(fd: int) -> dict[str, Any]:
    try:
        text = os.pread(fd, 4096, 0).decode("utf-8", "replace")
        info = json.loads(text)
        return info if isinstance(info, dict) else {}
    except (OSError, ValueError):
        return {}


def _describe(info: dict[str, Any]) -> str:
    if not info:
        return "another process"
    return (
        f"process {info.get('pid', '?')} on {info.get('host', '?')} "
        f"(started {info.get('started_utc', '?')})"
    )


def _leftovers(out: Path) -> list[Path]:
    """Temporary files of the atomic writers of ``out`` and of its checkpoint (mkstemp: eight
    characters between the prefix and ``.tmp``)."""
    names = (re.escape(f".{out.name}."), re.escape(f".{out.name}.checkpoint.npz."))
    pat = re.compile(rf"^(?:{'|'.join(names)})[A-Za-z0-9_]{{8}}\.tmp$")
    try:
        return [p for p in out.parent.iterdir() if pat.match(p.name)]
    except OSError:
        return []


@contextmanager
def output_lock(out: str | Path, *, flag: str = "--out") -> Iterator[Path]:
    """Hold the lock of the output ``out`` (module docstring) for the ``with`` block.

    Raises :class:`~railcorr.errors.ConfigError` naming ``flag`` when another live process
    holds it; takes over a stale one with a note on stderr."""
    p = Path(out)
    lp = lock_path(p)
    p.parent.mkdir(parents=True, exist_ok=True)
    while True:
        try:
            # read-only: flock needs no write access, and a descriptor open for writing would
            # keep the file system from being remounted read-only under a run
            fd = os.open(lp, os.O_RDONLY | os.O_CREAT, 0o644)
        except OSError as exc:
            from railcorr._io import output_error

            named = output_error(lp, exc)
            raise (named or exc) from exc
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            info = _holder(fd)
            os.close(fd)
            raise ConfigError(
                flag,
                f"{str(p)!r} is being written by {_describe(info)}, which holds {str(lp)!r}: "
                "one run per output (wait for it, or give another --out)",
            ) from None
        # the file may have been removed (its holder finished) between our open and our lock:
        # then we hold a lock on a name nobody else sees; start again on the current file
        try:
            same = os.fstat(fd).st_ino == os.stat(lp).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)
    try:
        stale = _holder(fd)
        if stale:
            print(
                f"railcorr: note: took over the stale lock {str(lp)!r} of {_describe(stale)}, "
                "which is no longer running (killed or crashed); its checkpoint, if any, is "
                "what --resume continues from",
                file=sys.stderr,
            )
        info = {
            "pid": os.getpid(),
            "host": socket.gethostname(),
            "started_utc": datetime.now(UTC).isoformat(timespec="seconds"),
            "argv": sys.argv,
        }
        with open(lp, "w", encoding="utf-8") as fh:  # under the lock: nobody else writes it
            fh.write(json.dumps(info) + "\n")
        for leftover in _leftovers(p):
            leftover.unlink(missing_ok=True)
        yield lp
    finally:
        # unlink while holding the lock: a waiting opener then sees another inode and retries
        try:
            lp.unlink(missing_ok=True)
        except OSError:
            pass  # a folder gone read-only: the file stays, its lock goes with the descriptor
        finally:
            os.close(fd)


def holds_output_lock(fn: Callable[P, R]) -> Callable[P, R]:
    """Decorate ``fn(case, out, ...)`` to run under :func:`output_lock` of ``out`` (its second
    positional argument or its ``out=`` keyword)."""

    @functools.wraps(fn)
    def wrapper(*args: P.args, **kwargs: P.kwargs) -> R:
        out = kwargs["out"] if "out" in kwargs else args[1]
        with output_lock(out):  # type: ignore[arg-type]
            return fn(*args, **kwargs)

    return wrapper


__all__ = ["holds_output_lock", "lock_path", "output_lock"]
