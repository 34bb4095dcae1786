"""The screening's disk cache: what is slow to make and depends only on its inputs.

Entries (the wheelset's finite-element modes; the contacts' measured transfer functions) are
files named by the SHA-256 of everything they depend on (their inputs as canonical JSON, the
railcorr version and the method's format tag), written atomically (a temporary file and a
rename: concurrent screens may race to write the same entry, never to read half of one).
Folder: ``$RAILCORR_CACHE_DIR``, else ``$XDG_CACHE_HOME/railcorr``, else ``~/.cache/railcorr``.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import pickle
from pathlib import Path
from typing import Any

import numpy as np

from railcorr._io import write_atomic


def cache_dir(root: str | Path | None = None) -> Path:
    """The cache folder (``root`` if given)."""
    if root is not None:
        return Path(root)
    env = os.environ.get("RAILCORR_CACHE_DIR")
    if env:
        return Path(env)
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = Path(xdg) if xdg else Path.home() / ".cache"
    return base / "railcorr"


def digest(inputs: Any) -> str:
    """SHA-256 of ``inputs`` as canonical JSON, with the railcorr version."""
    from railcorr import __version__

    text = json.dumps({"railcorr": __version__, "inputs": inputs}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()


class Cache:
    """A folder of entries by kind and key; ``enabled=False`` stores and finds nothing."""

    def __init__(self, root: str | Path | None = None, *, enabled: bool = True) -> None:
        self.root = cache_dir(root) / "screening"
        self.enabled = enabled
        self.hits: list[str] = []
        self.misses: list[str] = []

    def _path(self, kind: str, key: str, ext: str) -> Path:
        return self.root / kind / f"{key}.{ext}"

    def load_arrays(self, kind: str, key: str) -> dict[str, Any] | None:
        """The arrays of an entry, or None (absent, disabled or unreadable: made again)."""
        if not self.enabled:
            return None
        p = self._path(kind, key, "npz")
        try:
            with np.load(p, allow_pickle=False) as f:
                out = {k: f[k] for k in f.files}
        except (OSError, ValueError, EOFError):
            self.misses.append(kind)
            return None
        self.hits.append(kind)
        return out

    def save_arrays(self, kind: str, key: str, arrays: dict[str, Any]) -> None:
        if not self.enabled:
            return
        buf = io.BytesIO()
        np.savez(buf, **arrays)
        write_atomic(self._path(kind, key, "npz"), buf.getvalue())

    def load_object(self, kind: str, key: str) -> Any:
        """A pickled object this cache wrote itself, or None."""
        if not self.enabled:
            return None
        p = self._path(kind, key, "pickle")
        try:
            with open(p, "rb") as fh:
                obj = pickle.load(fh)
        except (OSError, pickle.UnpicklingError, EOFError, AttributeError, ImportError):
            self.misses.append(kind)
            return None
        self.hits.append(kind)
        return obj

    def save_object(self, kind: str, key: str, obj: Any) -> None:
        if not self.enabled:
            return
        write_atomic(self._path(kind, key, "pickle"), pickle.dumps(obj, protocol=5))
