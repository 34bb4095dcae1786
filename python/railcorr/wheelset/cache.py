"""A disk cache of the wheelset's finite-element modes, shared by the processes of a sweep.

Building the flexible wheelset (meshing and the eigen-solutions of every harmonic,
:func:`~railcorr.wheelset.config.build_wheelset`) takes seconds to minutes and depends on the
``[wheelset]`` section alone; a sweep over speeds, track values or seeds needs it once, not once
per point. :func:`cached_wheelset` keeps the modes and their labels in one ``.npz`` file per
input, keyed by the SHA-256 of

* the ``[wheelset]`` section (resolved: :meth:`WheelsetConfig.to_dict`), every key but those
  only the rotating model reads (:data:`MODEL_ONLY_KEYS`: the damping ratios, the centrifugal
  stiffening),
* the railcorr, numpy and scipy versions and a fingerprint of the wheelset code (the source of
  the modules that compute the modes: a development change of the finite elements is another
  key, not stale modes),

and rebuilds the rotating model (:func:`~railcorr.wheelset.rotating.build_model`, matrices from
the modes, milliseconds) on every load. The file is written to a temporary file and renamed
(:func:`railcorr._io.write_atomic`), so a reader never sees a partial file and concurrent
workers that miss at once both build and the last rename wins (the contents are identical). A
file that does not load, belongs to another key or whose arrays fail their stored SHA-256 is
rebuilt and replaced, never trusted.

Where: ``$RAILCORR_CACHE_DIR`` if set, else the platform's user cache folder
(``platformdirs.user_cache_dir("railcorr")``, e.g. ``~/.cache/railcorr`` on Linux), in its
``wheelset/`` subfolder. On a cluster, a folder every worker sees (a shared file system) makes
one build serve all nodes; otherwise each node builds once.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import sys
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import tomli_w

from railcorr._io import write_atomic
from railcorr.wheelset.config import BuiltWheelset, WheelsetConfig, build_wheelset
from railcorr.wheelset.fe import Mesh, ModeLabels, ModeSet
from railcorr.wheelset.rotating import build_model

#: The file format (bump when the stored arrays change).
CACHE_FORMAT = "railcorr.WheelsetModes/1"
#: The environment variable naming the cache folder.
CACHE_ENV = "RAILCORR_CACHE_DIR"
#: The modules whose source decides the modes (their text is part of the key).
_CODE = ("fe.py", "config.py", "geometry.py", "rotating.py", "prestress.py")
#: Keys of ``[wheelset]`` that only the rotating model reads (rebuilt from the modes on every
#: load), not the modes: configurations differing in them share one file, so that a study's
#: damping and stiffening sensitivities read the modes the other points built.
MODEL_ONLY_KEYS = frozenset({"damping_ratio_wheel", "damping_ratio_axle", "centrifugal_stiffening"})
_MODE_ARRAYS = ("n", "family", "omega", "shape", "shapes", "rigid")
_LABEL_ARRAYS = ("type", "nodal_circles", "symmetry", "label")


def cache_dir() -> Path:
    """The cache folder: ``$RAILCORR_CACHE_DIR`` or the platform's user cache folder."""
    env = os.environ.get(CACHE_ENV, "").strip()
    if env:
        return Path(env).expanduser()
    import platformdirs

    return Path(platformdirs.user_cache_dir("railcorr", appauthor=False))


def _code_fingerprint() -> str:
    here = Path(__file__).resolve().parent
    h = hashlib.sha256()
    for name in (*_CODE, "../material.py"):
        p = here / name
        try:
            h.update(p.read_bytes())
        except OSError:  # an installation without sources (a frozen app): the versions decide
            h.update(name.encode())
    return h.hexdigest()


def cache_key(cfg: WheelsetConfig) -> str:
    """The SHA-256 that names ``cfg``'s modes in the cache (module docstring)."""
    import scipy

    from railcorr import __version__

    doc = {
        "format": CACHE_FORMAT,
        "railcorr": __version__,
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "code": _code_fingerprint(),
        "wheelset": {k: x for k, x in cfg.to_dict().items() if k not in MODEL_ONLY_KEYS},
    }
    return hashlib.sha256(tomli_w.dumps(doc).encode()).hexdigest()


def cache_path(cfg: WheelsetConfig, directory: str | Path | None = None) -> Path:
    """The cache file of ``cfg``'s modes."""
    root = cache_dir() if directory is None else Path(directory)
    return root / "wheelset" / f"{cache_key(cfg)}.npz"


def _digest(arrays: dict[str, np.ndarray]) -> str:
    h = hashlib.sha256()
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        h.update(name.encode())
        h.update(str(a.dtype).encode())
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def _arrays(built: BuiltWheelset) -> dict[str, np.ndarray]:
    ms, lab = built.modes, built.labels
    out: dict[str, np.ndarray] = {
        "mesh_nodes": np.asarray(ms.mesh.nodes),
        "mesh_elements": np.asarray(ms.mesh.elements),
        "mesh_kind": np.array(ms.mesh.kind),
        "point_masses": np.array(ms.point_masses, dtype=np.float64).reshape(-1, 2),
    }
    for name in _MODE_ARRAYS:
        out[f"modes_{name}"] = np.asarray(getattr(ms, name))
    for name in _LABEL_ARRAYS:
        out[f"labels_{name}"] = np.asarray(getattr(lab, name))
    if ms.fixed is not None:
        out["modes_fixed"] = np.asarray(ms.fixed)
    return out


def save_modes(built: BuiltWheelset, path: str | Path) -> None:
    """Write ``built``'s modes and labels to ``path`` atomically (the cache file format)."""
    arrays = _arrays(built)
    header = {
        "format": CACHE_FORMAT,
        "key": cache_key(built.config),
        "sha256": _digest(arrays),
        "config_toml": tomli_w.dumps({"wheelset": built.config.to_dict()}),
    }
    buf = io.BytesIO()
    payload: dict[str, Any] = {"header_json": np.array(json.dumps(header)), **arrays}
    np.savez(buf, **payload)
    write_atomic(path, buf.getvalue())


def load_modes(path: str | Path, cfg: WheelsetConfig) -> BuiltWheelset:
    """Read a cache file of ``cfg``; a missing, truncated, foreign or altered file raises
    ``ValueError`` (or ``OSError``) saying why."""
    try:
        with np.load(path, allow_pickle=False) as f:
            header = json.loads(str(f["header_json"]))
            arrays = {k: np.array(f[k]) for k in f.files if k != "header_json"}
    except (KeyError, EOFError, zipfile.BadZipFile, json.JSONDecodeError) as exc:
        raise ValueError(f"unreadable cache file: {exc}") from None
    if not isinstance(header, dict) or header.get("format") != CACHE_FORMAT:
        raise ValueError("not a railcorr wheelset cache file")
    if header.get("key") != cache_key(cfg):
        raise ValueError("the file holds the modes of another [wheelset]")
    if header.get("sha256") != _digest(arrays):
        raise ValueError("the arrays do not match their SHA-256 (altered or damaged)")
    mesh = Mesh(arrays["mesh_nodes"], arrays["mesh_elements"], str(arrays["mesh_kind"]))
    ms = ModeSet(
        mesh=mesh,
        material=cfg.material,
        point_masses=tuple((float(z), float(m)) for z, m in arrays["point_masses"]),
        fixed=arrays.get("modes_fixed"),
        **{name: arrays[f"modes_{name}"] for name in _MODE_ARRAYS},
    )
    if ms.point_masses != cfg.point_masses():
        raise ValueError("the lumped masses differ from the config's")
    labels = ModeLabels(**{name: arrays[f"labels_{name}"] for name in _LABEL_ARRAYS})
    return BuiltWheelset(cfg, ms, labels, _model(cfg, ms, labels))


def _model(cfg: WheelsetConfig, ms: ModeSet, labels: ModeLabels) -> Any:
    """The rotating model from the modes, as :func:`build_wheelset` assembles it."""
    cy, jy, _ = cfg.positions()
    return build_model(
        ms,
        labels,
        cfg.rolling_radius,
        (-cy, cy),
        (-jy, jy),
        cfg.damping_wheel,
        cfg.damping_axle,
        centrifugal_stiffening=cfg.centrifugal_stiffening,
    )


def cached_wheelset(
    cfg: WheelsetConfig, *, directory: str | Path | None = None, progress: bool | None = None
) -> BuiltWheelset:
    """``build_wheelset(cfg)``, read from the disk cache when it holds ``cfg``'s modes, else
    built and stored (module docstring). ``directory``: the cache folder (default
    :func:`cache_dir`). The result is the same as a fresh build's, bit for bit."""
    path = cache_path(cfg, directory)
    if path.exists():
        try:
            return load_modes(path, cfg)
        except (OSError, ValueError) as exc:
            print(
                f"railcorr: note: the wheelset cache file {path} is not usable ({exc}); "
                "rebuilding it",
                file=sys.stderr,
            )
    built = build_wheelset(cfg, progress=progress)
    try:
        save_modes(built, path)
    except OSError as exc:  # a read-only or full cache folder costs time, not the run
        print(
            f"railcorr: note: cannot write the wheelset cache {path}: {exc.strerror or exc} "
            f"(set {CACHE_ENV} to a writable folder)",
            file=sys.stderr,
        )
    return built


__all__ = [
    "CACHE_ENV",
    "CACHE_FORMAT",
    "cache_dir",
    "cache_key",
    "cache_path",
    "cached_wheelset",
    "load_modes",
    "save_modes",
]
