"""The wheelset's disk cache: one build serves a sweep, bit for bit; damaged files are rebuilt."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from railcorr.case import Case
from railcorr.sweep import run_sweep
from railcorr.wheelset import BuiltWheelset, WheelsetConfig
from railcorr.wheelset import cache as wc

#: A wheelset that builds in about a second (two harmonics' worth of modes below 800 Hz).
COARSE = {
    "max_harmonic": 1,
    "mesh_size_m": 0.06,
    "corner_mesh_size_m": 0.02,
    "max_frequency_Hz": 800.0,
}


@pytest.fixture(scope="module")
def store(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, BuiltWheelset]:
    """A cache folder holding the coarse wheelset, built once for the module."""
    root = tmp_path_factory.mktemp("cache")
    built = wc.cached_wheelset(WheelsetConfig.from_dict(COARSE), directory=root, progress=False)
    return root, built


def _counting(monkeypatch: pytest.MonkeyPatch, result: BuiltWheelset) -> list[Any]:
    """Replace the build by one that counts its calls (and returns ``result``)."""
    calls: list[Any] = []

    def build(cfg: WheelsetConfig, **kw: Any) -> BuiltWheelset:
        calls.append(cfg)
        return result

    monkeypatch.setattr(wc, "build_wheelset", build)
    return calls


def _same_modes(a: BuiltWheelset, b: BuiltWheelset) -> None:
    for name in ("n", "family", "omega", "shape", "shapes", "rigid"):
        assert np.array_equal(getattr(a.modes, name), getattr(b.modes, name)), name
    assert np.array_equal(a.modes.mesh.nodes, b.modes.mesh.nodes)
    assert np.array_equal(a.labels.label, b.labels.label)
    ma, mb = a.model, b.model
    for name in ("damping_ratio", "contact_phi", "contact_phi_theta", "journal_phi"):
        assert np.array_equal(getattr(ma, name), getattr(mb, name)), name
    for f in dataclasses.fields(ma.matrices):
        value = getattr(ma.matrices, f.name)
        if isinstance(value, np.ndarray):
            assert np.array_equal(value, getattr(mb.matrices, f.name)), f.name


def test_the_second_build_is_a_cache_hit_bit_for_bit(
    store: tuple[Path, BuiltWheelset], monkeypatch: pytest.MonkeyPatch
) -> None:
    root, built = store
    cfg = WheelsetConfig.from_dict(COARSE)
    calls = _counting(monkeypatch, built)
    again = wc.cached_wheelset(cfg, directory=root)
    assert calls == []  # read, not built
    _same_modes(again, built)
    # the key is the section's inputs: another value is another file
    other = cfg.updated(max_frequency_Hz=700.0)
    assert wc.cache_path(other, root) != wc.cache_path(cfg, root)
    assert wc.cache_key(cfg) == wc.cache_key(WheelsetConfig.from_dict(dict(COARSE)))


def test_the_damping_and_the_stiffening_share_the_modes_of_the_file(
    store: tuple[Path, BuiltWheelset], monkeypatch: pytest.MonkeyPatch
) -> None:
    """Values that only the rotating model reads are not part of the key: the file's modes
    serve them, and the model built on loading is a fresh build's with their values."""
    root, built = store
    cfg = WheelsetConfig.from_dict(COARSE)
    other = cfg.updated(
        damping_ratio_wheel=0.02, damping_ratio_axle=0.03, centrifugal_stiffening=True
    )
    assert wc.cache_path(other, root) == wc.cache_path(cfg, root)
    fresh = wc.build_wheelset(other, progress=False)
    calls = _counting(monkeypatch, built)
    loaded = wc.cached_wheelset(other, directory=root)
    assert calls == []  # read, not built
    _same_modes(loaded, fresh)
    assert not np.array_equal(loaded.model.damping_ratio, built.model.damping_ratio)


@pytest.mark.parametrize("damage", ["truncate", "flip", "foreign"])
def test_a_damaged_cache_file_is_rebuilt_not_trusted(
    store: tuple[Path, BuiltWheelset],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    damage: str,
    capsys: pytest.CaptureFixture[str],
) -> None:
    root, built = store
    cfg = WheelsetConfig.from_dict(COARSE)
    path = wc.cache_path(cfg, tmp_path)
    path.parent.mkdir(parents=True)
    data = wc.cache_path(cfg, root).read_bytes()
    if damage == "truncate":
        data = data[: len(data) // 2]
    elif damage == "flip":  # one byte inside the mode shapes: only the stored SHA-256 sees it
        raw = bytearray(data)
        raw[len(raw) // 2] ^= 0x01
        data = bytes(raw)
    else:  # the valid file of another wheelset under this name
        other = cfg.updated(max_frequency_Hz=700.0)
        wc.save_modes(BuiltWheelset(other, built.modes, built.labels, built.model), path)
        data = path.read_bytes()
    path.write_bytes(data)
    with pytest.raises((ValueError, OSError)):
        wc.load_modes(path, cfg)
    calls = _counting(monkeypatch, built)
    got = wc.cached_wheelset(cfg, directory=tmp_path)
    assert len(calls) == 1 and got is built
    assert "rebuilding" in capsys.readouterr().err
    _same_modes(wc.load_modes(path, cfg), built)  # replaced by a good file


def test_the_cache_folder_comes_from_the_environment(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv(wc.CACHE_ENV, str(tmp_path / "c"))
    cfg = WheelsetConfig.from_dict(COARSE)
    assert wc.cache_path(cfg).parent == tmp_path / "c" / "wheelset"
    monkeypatch.delenv(wc.CACHE_ENV)
    assert "railcorr" in str(wc.cache_dir())


def test_a_flexible_sweep_builds_its_wheelset_once(
    store: tuple[Path, BuiltWheelset], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Two points of a flexible wheelset: the modes come from the cache file (never rebuilt:
    the file is the same inode), and the sweep's lines hold no crossing of a rigid one."""
    root, built = store
    monkeypatch.setenv(wc.CACHE_ENV, str(root))
    path = wc.cache_path(built.config)
    inode = path.stat().st_ino
    calls = _counting(monkeypatch, built)
    case = Case.from_dict(
        {
            "vehicle": {"wheelset": "flexible", "speed_kmh": 100.0},
            "wheelset": COARSE,
            "track": {"n_bays": 5},
            "contact": {"model": "hertz-fastsim", "element_size_m": 2e-3},
            "run": {"run_in_m": 3.0, "passages": 1},
            "irregularity": {"kind": "sinusoid", "wavelength_m": 0.11, "amplitude_m": 1e-5},
        }
    )
    res = run_sweep(case, {"speed_kmh": [90.0, 110.0]}, tmp_path / "S.nc")
    assert (res.status == "ok").all(), res.error
    assert calls == [] and path.stat().st_ino == inode
    assert {ln.kind for _, ln in res.lines} >= {"track", "sleeper passing"}


def _save_many(path: str, n: int) -> None:
    """A worker writing the cache file ``n`` times (the module's stored build)."""
    root = Path(path)
    cfg = WheelsetConfig.from_dict(COARSE)
    built = wc.load_modes(wc.cache_path(cfg, root / "src"), cfg)
    for _ in range(n):
        wc.save_modes(built, wc.cache_path(cfg, root / "dst"))


def test_concurrent_writers_and_readers_never_see_a_partial_file(
    store: tuple[Path, BuiltWheelset], tmp_path: Path
) -> None:
    """Two processes rewrite the same cache file over and over while this one reads it: every
    read is a whole, valid file (write to a unique temporary name, then rename) and no
    temporary file is left behind."""
    import multiprocessing
    import shutil

    root, built = store
    cfg = WheelsetConfig.from_dict(COARSE)
    src = wc.cache_path(cfg, tmp_path / "src")
    src.parent.mkdir(parents=True)
    shutil.copy(wc.cache_path(cfg, root), src)
    dst = wc.cache_path(cfg, tmp_path / "dst")
    wc.save_modes(built, dst)
    methods = multiprocessing.get_all_start_methods()
    ctx = multiprocessing.get_context("fork" if "fork" in methods else "spawn")
    procs = [ctx.Process(target=_save_many, args=(str(tmp_path), 8)) for _ in range(2)]
    for p in procs:
        p.start()
    reads = 0
    while any(p.is_alive() for p in procs) or reads < 5:
        _same_modes(wc.load_modes(dst, cfg), built)  # raises on a partial or foreign file
        reads += 1
    for p in procs:
        p.join()
        assert p.exitcode == 0
    assert reads >= 5
    assert sorted(f.name for f in dst.parent.iterdir()) == [dst.name]
