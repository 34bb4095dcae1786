"""Result-file helpers: atomic writes and the provenance block every output carries."""

from __future__ import annotations

import errno
import json
import os
import platform
import re
import sys
import tempfile
import time
from collections.abc import Mapping
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from railcorr.errors import OutputError


def versions() -> dict[str, str]:
    """Versions of railcorr and of the libraries that shape its numbers."""
    import numpy
    import scipy

    from railcorr import __version__

    return {
        "railcorr": __version__,
        "python": sys.version.split()[0],
        "numpy": numpy.__version__,
        "scipy": scipy.__version__,
        "platform": platform.platform(),
    }


def provenance(inputs: Mapping[str, Any]) -> dict[str, Any]:
    """The block stored in every result file: the full input echo, versions and a timestamp."""
    return {
        "inputs": dict(inputs),
        "versions": versions(),
        "created_utc": datetime.now(UTC).isoformat(timespec="seconds"),
    }


def fsync_path(path: str | Path) -> None:
    """Flush a file, or a folder's entries, to the disk (a rename is durable only once the
    folder is synced; a checkpoint may be deleted only once the result is on disk).

    A file's flush that fails is raised (a full disk may report itself only here, and a file
    that is not on the disk must not replace the one that is); a folder's is not (some file
    systems cannot sync a folder)."""
    is_dir = Path(path).is_dir()
    flags = os.O_RDONLY | (os.O_DIRECTORY if is_dir else 0)
    try:
        fd = os.open(path, flags)
    except OSError:
        if not is_dir:
            raise
        return  # a folder that cannot be opened (some file systems): nothing more to do
    try:
        os.fsync(fd)
    except OSError:
        if not is_dir:
            raise
    finally:
        os.close(fd)


#: The write errors that have a name (the others pass as they are).
_WRITE_ERRORS = {
    errno.ENOSPC: "no space left on the device (ENOSPC)",
    errno.EDQUOT: "the disk quota is exceeded (EDQUOT)",
    errno.EFBIG: "the file is too large for the file system or the process's file-size limit "
    "(EFBIG)",
    errno.EROFS: "the file system is read-only (EROFS)",
    errno.EACCES: "permission denied: the folder is not writable by this user (EACCES)",
    errno.EPERM: "operation not permitted (EPERM)",
}


def _errno_of(exc: BaseException) -> int | None:
    """The errno of an OSError, also when a library (HDF5 through h5py) only writes it into
    its message ("errno = 28", "[Errno 28]", "No space left on device")."""
    if isinstance(exc, OSError) and exc.errno in _WRITE_ERRORS:
        return exc.errno
    text = str(exc)
    m = re.search(r"errno = (\d+)|\[Errno (\d+)\]", text)
    if m:
        n = int(m.group(1) or m.group(2))
        if n in _WRITE_ERRORS:
            return n
    for n in _WRITE_ERRORS:
        if os.strerror(n) in text:
            return n
    return None


def output_error(path: str | Path, exc: BaseException) -> OutputError | None:
    """The named :class:`~railcorr.errors.OutputError` for a failed write of ``path`` (a full
    disk, a read-only or foreign folder), or None for another error."""
    if isinstance(exc, OutputError):
        return exc
    n = _errno_of(exc)
    if n is None:
        return None
    p = Path(path)
    kept = "it was left as it was" if p.exists() else "nothing was written"
    return OutputError(
        str(p),
        n,
        _WRITE_ERRORS[n],
        f"{kept} (the writer fills a temporary file first, then renames it)",
    )


#: Test-only hook (docs/reliability.md, "Kills anywhere"): ``RAILCORR_TEST_PAUSE_WRITE`` =
#: ``NAME@STAGE`` makes the atomic writers pause inside every write of a file whose name
#: contains NAME, at STAGE ("partial": half the data in the temporary file; "complete": all of
#: it, before the rename; "published": after the rename), saying so on stderr, for
#: ``RAILCORR_TEST_PAUSE_S`` seconds (default 60): the kill tests SIGKILL a run there. Unset,
#: it costs one dictionary look-up per written file.
PAUSE_ENV = "RAILCORR_TEST_PAUSE_WRITE"
PAUSE_STAGES = ("partial", "complete", "published")


def pause_for_test(path: Path, stage: str) -> None:
    """The test-only pause of :data:`PAUSE_ENV` (nothing when it is unset)."""
    want = os.environ.get(PAUSE_ENV)
    if not want:
        return
    name, _, at = want.partition("@")
    if name and name in path.name and (at or "complete") == stage:
        print(f"railcorr-test: paused writing {path} ({stage})", file=sys.stderr, flush=True)
        time.sleep(float(os.environ.get("RAILCORR_TEST_PAUSE_S", "60")))


def publish_mode(path: str | Path) -> None:
    """Give a temporary file (mkstemp: 0600) the mode a plain ``open`` would have given it,
    0666 less the umask, so that outputs are readable by whoever may read the folder."""
    mask = os.umask(0o022)
    os.umask(mask)
    os.chmod(path, 0o666 & ~mask)


def write_atomic(path: str | Path, data: bytes | str) -> None:
    """Write ``data`` to ``path`` atomically (temporary file in the same folder, then rename).

    An interrupted run never leaves a half-written result behind, and a write that fails (a
    full disk, a read-only folder: :class:`~railcorr.errors.OutputError`) leaves the previous
    file as it was.
    """
    p = Path(path)
    payload = data.encode() if isinstance(data, str) else data
    tmp: str | None = None
    try:
        p.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=p.parent, prefix=f".{p.name}.", suffix=".tmp")
        with os.fdopen(fd, "wb") as fh:
            half = len(payload) // 2
            fh.write(payload[:half])
            if os.environ.get(PAUSE_ENV):
                fh.flush()
                pause_for_test(p, "partial")
            fh.write(payload[half:])
            fh.flush()
            os.fsync(fh.fileno())
        pause_for_test(p, "complete")
        publish_mode(tmp)
        os.replace(tmp, p)
        tmp = None
        fsync_path(p.parent)
        pause_for_test(p, "published")
    except BaseException as exc:
        if tmp is not None:
            Path(tmp).unlink(missing_ok=True)
        named = output_error(p, exc)
        if named is not None and named is not exc:
            raise named from exc
        raise


def write_json_atomic(path: str | Path, obj: Any) -> None:
    """Atomically write ``obj`` as indented JSON."""
    write_atomic(path, json.dumps(obj, indent=2, allow_nan=False) + "\n")
