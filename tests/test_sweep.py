"""Sweeps: the same arrays on any executor, faults contained, lost workers retried, resume.

The points are short growth runs (a 3 m track, FASTSIM, the rigid wheelset: about a second
each), so that the executors' own costs (spawning workers, a Dask cluster over TLS) dominate.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from concurrent.futures import BrokenExecutor, Executor, Future
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import tomli_w
import xarray as xr

from railcorr.case import Case
from railcorr.errors import ConfigError
from railcorr.sweep import SweepResult, run_points, run_sweep
from railcorr.sweep.executors import process_pool
from railcorr.sweep.points import _is_lost
from railcorr.sweep.worker import run_point, running_marker

SMALL = {
    "vehicle": {"wheelset": "rigid", "speed_kmh": 100.0},
    "track": {"n_bays": 5},
    "rails": {"nodes_per_element": 2},
    "contact": {"model": "hertz-fastsim", "element_size_m": 2e-3},
    "run": {"run_in_m": 3.0, "passages": 1, "coupling": "explicit"},
    "irregularity": {"kind": "iso3095", "seed": 1},
}
#: 5 km/h fails at run time (the explicit step's coupling gain, 3.0 at 2 mm, above its bound: a
#: ConfigError of the passage naming run.coupling): the point that raises; 100 km/h runs.
GRID = {"speed_kmh": [5.0, 100.0], "seed": [1, 2]}


def _case() -> Case:
    return Case.from_dict({k: dict(v) for k, v in SMALL.items()})


def _same(a: SweepResult, b: SweepResult) -> None:
    assert np.array_equal(a.band_centre_m, b.band_centre_m)
    for name in ("growth_rate", "wear_ratio"):
        assert np.array_equal(getattr(a, name), getattr(b, name), equal_nan=True), name
    assert (a.status == b.status).all()
    assert (a.error == b.error).all()
    ma, mb = a.growth_rate_mean, b.growth_rate_mean
    assert ma is not None and mb is not None and np.array_equal(ma, mb, equal_nan=True)


@pytest.fixture(scope="module")
def serial(tmp_path_factory: pytest.TempPathFactory) -> SweepResult:
    """The reference: every point in this process, one after another, in grid order."""
    out = tmp_path_factory.mktemp("serial") / "S.nc"
    return run_sweep(_case(), GRID, out)


def test_a_point_that_raises_is_reported_and_the_rest_complete(serial: SweepResult) -> None:
    assert serial.status.shape == (2, 2)
    assert (serial.status[0] == "failed").all() and (serial.status[1:] == "ok").all()
    assert all("run.coupling" in e and "vehicle.speed_kmh = 5" in e for e in serial.error[0])
    assert np.isnan(serial.growth_rate[0]).all()
    g = serial.growth_rate[1:]
    assert np.isfinite(g).sum() > 0.5 * g.size  # most bands hold ISO 3095 content
    # other seeds, other roughness, other rates; the statistics are those of the seeds
    assert not np.array_equal(g[:, 0], g[:, 1], equal_nan=True)
    mean, p05, p95 = serial._seed_stats().values()
    with np.errstate(invalid="ignore"):
        assert np.allclose(mean[1:], g.mean(axis=1), equal_nan=True, rtol=1e-12)
        ok = np.isfinite(mean[1:])
        assert (p05[1:][ok] <= mean[1:][ok]).all() and (mean[1:][ok] <= p95[1:][ok]).all()
    # the point's failure is on disk, for the user and for --resume
    err = json.loads((Path(serial.points_dir) / "p0000.error.json").read_text(encoding="utf-8"))
    assert err["status"] == "failed" and "run.coupling" in err["error"] and err["traceback"]


def test_the_sweep_file_holds_the_grid_and_reads_back(serial: SweepResult) -> None:
    path = Path(serial.points_dir).with_name("S.nc")
    ds = xr.open_dataset(path, engine="h5netcdf")
    assert ds["growth_rate"].dims == ("speed_kmh", "seed", "rail", "band")
    assert ds["wear_ratio"].dims == ("speed_kmh", "seed", "rail", "band")
    for name in ("growth_rate_mean", "growth_rate_p05", "growth_rate_p95"):
        assert ds[name].dims == ("speed_kmh", "rail", "band")
    assert ds["status"].dims == ds["error"].dims == ("speed_kmh", "seed")
    assert ds["band_centre_wavelength_m"].dims == ("band",)
    assert {"config_toml", "railcorr_version", "sweep"} <= set(ds.attrs)
    assert json.loads(ds.attrs["sweep"])["given"] == {k: list(v) for k, v in GRID.items()}
    ds.close()
    _same(SweepResult.load(path), serial)
    # each point's RUN file is kept, and it is the run's own file
    run = xr.open_dataset(Path(serial.points_dir) / "p0003.nc", engine="h5netcdf")
    assert np.array_equal(run["growth_rate"].values, serial.growth_rate[1, 1], equal_nan=True)
    run.close()


def test_a_process_pool_that_loses_a_worker_gives_the_same_arrays(
    tmp_path: Path, serial: SweepResult
) -> None:
    """Two worker processes; one is SIGKILLed in the middle of its point: the pool breaks, the
    points that had started are retried once on a fresh pool, those that had not are simply
    resubmitted; the arrays are the serial run's, bit for bit, whatever the completion order."""
    out = tmp_path / "S.nc"
    victim = running_marker(tmp_path / "S.points" / "p0003.nc")
    killed: dict[str, int] = {}

    def kill() -> None:
        t_end = time.monotonic() + 120.0
        while time.monotonic() < t_end and not killed:
            try:
                pid = json.loads(victim.read_text())["pid"]
            except (OSError, ValueError, KeyError):
                time.sleep(0.01)
                continue
            os.kill(pid, signal.SIGKILL)
            killed["pid"] = pid

    killer = threading.Thread(target=kill, daemon=True)
    killer.start()
    res = run_sweep(_case(), GRID, out, process_pool(2))
    killer.join(timeout=5.0)
    assert killed, "the victim point never started"
    _same(res, serial)
    assert res.status[1, 1] == "ok"


class _LosesOnce(Executor):
    """Runs points in this process; the first submission of ``victim`` ends like a worker
    killed mid-point (its marker written, then a broken pool); others queued with it fail as
    not started."""

    def __init__(self, victim: str) -> None:
        self.victim = victim
        self.lost = False
        self.submitted: list[str] = []

    def submit(self, fn: Any, /, *args: Any, **kwargs: Any) -> Future[Any]:
        task = args[0]
        self.submitted.append(task.name)
        fut: Future[Any] = Future()
        if task.name == self.victim and not self.lost:
            self.lost = True
            running_marker(task.run_file).write_text("{}")
            fut.set_exception(BrokenExecutor("a worker died"))
        else:
            fut.set_result(fn(*args, **kwargs))
        return fut


def test_a_lost_point_is_retried_once_then_recorded(tmp_path: Path) -> None:
    case = _case()
    pts = [("a", case), ("b", case.replace(vehicle=replace(case.vehicle, speed_kmh=90.0)))]
    ex = _LosesOnce("a")
    out = run_points(pts, tmp_path, ex, progress=False)
    assert [o.status for o in out] == ["ok", "ok"]
    assert out[0].attempts == 2 and ex.submitted.count("a") == 2
    # the point's whole run is its RUN file; a resume reuses both points, computing nothing
    run = out[0].load()
    assert np.array_equal(run.growth_rate, out[0].growth_rate, equal_nan=True)
    again = run_points(pts, tmp_path, _LosesOnce(""), resume=True, progress=False)
    assert [(o.reused, o.attempts) for o in again] == [(True, 0), (True, 0)]
    assert np.array_equal(again[1].growth_rate, out[1].growth_rate, equal_nan=True)

    class _AlwaysLost(_LosesOnce):
        def submit(self, fn: Any, /, *args: Any, **kwargs: Any) -> Future[Any]:
            self.lost = False
            return super().submit(fn, *args, **kwargs)

    out = run_points(pts[:1], tmp_path / "again", _AlwaysLost("a"), progress=False)
    assert out[0].status == "failed" and "worker lost twice" in out[0].error
    with pytest.raises(ConfigError, match="failed"):
        out[0].load()
    assert (tmp_path / "again" / "a.error.json").exists()


def test_dask_lost_worker_errors_are_recognised_without_importing_dask() -> None:
    killed = type("KilledWorker", (Exception,), {})
    closed = type("CommClosedError", (OSError,), {})
    assert _is_lost(killed("x")) and _is_lost(closed("x")) and _is_lost(BrokenExecutor())
    assert not _is_lost(ValueError("x"))


def test_points_need_unique_safe_names_and_no_leftovers_without_resume(tmp_path: Path) -> None:
    case = _case()
    with pytest.raises(ConfigError, match="twice"):
        run_points([("a", case), ("a", case)], tmp_path)
    with pytest.raises(ConfigError, match="point name"):
        run_points([("../a", case)], tmp_path)
    (tmp_path / "a.error.json").write_text("{}")
    with pytest.raises(ConfigError, match="--resume") as err:
        run_points([("a", case)], tmp_path)
    assert err.value.field == "--resume"


def test_run_point_reports_a_bad_case_instead_of_raising(tmp_path: Path) -> None:
    from railcorr.sweep.worker import PointTask

    rep = run_point(PointTask("x", "[vehicle]\nspeed_kmh = -1\n", None, str(tmp_path / "x.nc")))
    assert rep.status == "failed" and "vehicle.speed_kmh" in rep.error
    assert not running_marker(tmp_path / "x.nc").exists()


# ------------------------------------------------------------------ the CLI, as a process
def _cli(*args: str, cwd: Path, **kw: Any) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "railcorr", "sweep", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=300,
        **kw,
    )


def test_resume_after_the_cli_is_killed_runs_only_what_was_missing(tmp_path: Path) -> None:
    """SIGKILL the whole sweep (the CLI and its worker) once the first point is complete;
    ``--resume`` leaves that point's file alone and runs the others (the interrupted one from
    its own checkpoint)."""
    doc = {k: dict(v) for k, v in SMALL.items()}
    doc["run"]["passages"] = 2
    doc["irregularity"] = {"kind": "sinusoid", "wavelength_m": 0.11, "amplitude_m": 1e-5}
    (tmp_path / "case.toml").write_text(tomli_w.dumps(doc))
    args = ("case.toml", "--speed-kmh", "80:120:20", "--workers", "1", "--out", "S.nc")
    proc = subprocess.Popen(
        [sys.executable, "-m", "railcorr", "sweep", *args],
        cwd=tmp_path,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    first = tmp_path / "S.points" / "p0000.nc"
    t_end = time.monotonic() + 240.0
    try:
        while not first.exists() and proc.poll() is None and time.monotonic() < t_end:
            time.sleep(0.02)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    assert first.exists(), "the sweep ended before its first point"
    assert not (tmp_path / "S.nc").exists()
    stamp = first.stat().st_mtime_ns, first.stat().st_ino
    p = _cli(*args, "--resume", "--json", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    summary = json.loads(p.stdout)
    assert [pt["status"] for pt in summary["points"]] == ["ok"] * 3
    assert (first.stat().st_mtime_ns, first.stat().st_ino) == stamp  # not computed again
    res = SweepResult.load(tmp_path / "S.nc")
    assert res.grid.dims == ("speed_kmh",) and np.isfinite(res.growth_rate).any()
    assert not list((tmp_path / "S.points").glob("*.checkpoint.npz"))


def _self_signed(tmp_path: Path) -> tuple[dict[str, str], Any]:
    """A self-signed certificate for 127.0.0.1 (its own CA), by ``cryptography`` through Dask's
    ``Security.temporary`` where it is installed, else by the ``openssl`` command; the PEM files
    and the cluster's ``Security``."""
    from distributed.security import Security

    pem = {name: str(tmp_path / name) for name in ("ca.pem", "cert.pem", "key.pem")}
    try:
        import cryptography  # noqa: F401
    except ImportError:
        if shutil.which("openssl") is None:
            pytest.skip("neither cryptography nor openssl to make a test certificate")
        subprocess.run(
            [
                *("openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-days", "1"),
                *("-keyout", pem["key.pem"], "-out", pem["cert.pem"], "-subj", "/CN=127.0.0.1"),
                *("-addext", "subjectAltName=IP:127.0.0.1"),
            ],
            check=True,
            capture_output=True,
        )
        shutil.copy(pem["cert.pem"], pem["ca.pem"])
        files = {"cert": pem["cert.pem"], "key": pem["key.pem"]}
        roles = ("scheduler", "worker", "client")
        return pem, Security(
            tls_ca_file=pem["ca.pem"],
            require_encryption=True,
            **{f"tls_{r}_{k}": v for r in roles for k, v in files.items()},
        )
    sec = Security.temporary()
    for name, text in (
        ("ca.pem", sec.tls_ca_file),
        ("cert.pem", sec.tls_client_cert),
        ("key.pem", sec.tls_client_key),
    ):
        Path(pem[name]).write_text(str(text))
    return pem, sec


def test_the_cli_on_a_dask_cluster_over_tls_gives_the_same_arrays(
    tmp_path: Path, serial: SweepResult
) -> None:
    """A real ``LocalCluster`` on 127.0.0.1 over TLS (self-signed certificates; its two workers
    are threads of this process, which has railcorr imported already, to keep the test short),
    the CLI as a process with ``--scheduler tls://...`` and the certificate files; exit status 3
    for the sweep with failed points; ``--json`` and ``--plot``."""
    distributed = pytest.importorskip("distributed")
    import dask

    pem, sec = _self_signed(tmp_path)
    doc = {k: dict(v) for k, v in SMALL.items()}
    (tmp_path / "case.toml").write_text(tomli_w.dumps(doc))
    # Workers that are threads of this process enter and leave Client.as_current, which sets
    # dask's global config, concurrently: the last to leave can restore "dask.distributed"
    # after the cluster is gone, and every later xarray write of this process would then ask
    # for a client. The outer set restores the config as it was when the test leaves.
    before = dask.config.get("scheduler", None)
    with (
        dask.config.set(scheduler=before),
        distributed.LocalCluster(
            n_workers=2,
            threads_per_worker=1,
            processes=False,
            host="127.0.0.1",
            protocol="tls",
            security=sec,
            dashboard_address=None,
        ) as cluster,
    ):
        address = cluster.scheduler_address
        assert address.startswith("tls://127.0.0.1:")
        p = _cli(
            "case.toml",
            "--speed-kmh",
            "5,100",
            "--seeds",
            "1:2",
            "--scheduler",
            address,
            "--tls-ca-file",
            pem["ca.pem"],
            "--tls-cert",
            pem["cert.pem"],
            "--tls-key",
            pem["key.pem"],
            "--out",
            "S.nc",
            "--json",
            "--plot",
            "map.png",
            cwd=tmp_path,
        )
    assert dask.config.get("scheduler", None) == before
    assert p.returncode == 3, p.stderr  # two points failed: said, and recorded
    assert "2 of 4 points failed" in p.stderr and "run.coupling" in p.stderr
    summary = json.loads(p.stdout)
    assert summary["points_failed"] == 2 and summary["points_ok"] == 2
    best = summary["rails"][0]["largest_growth"]
    assert {"growth_rate", "band_centre_wavelength_m", "speed_kmh"} <= set(best)
    assert best["speed_kmh"] == 100.0
    _same(SweepResult.load(tmp_path / "S.nc"), serial)
    assert (tmp_path / "map.png").stat().st_size > 10_000
    # the workers (threads of this process, whose folder is not the CLI's) wrote the points
    # beside the sweep file: the paths they are given are absolute
    assert (tmp_path / "S.points" / "p0003.nc").exists()
    assert not Path("S.points").exists()


def test_a_tls_address_without_certificates_is_refused_by_flag(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    pytest.importorskip("distributed")
    from railcorr.cli import main

    (tmp_path / "case.toml").write_text(tomli_w.dumps(SMALL))
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("DASK_CONFIG", str(tmp_path / "no-dask-config"))
    base = ["sweep", "case.toml", "--speed-kmh", "80", "--out", "S.nc"]
    assert main([*base, "--scheduler", "tls://127.0.0.1:1"]) == 2
    err = capsys.readouterr().err
    assert "--scheduler" in err and "--tls-ca-file" in err
    assert main([*base, "--tls-cert", "c.pem"]) == 2
    assert "--tls-cert" in capsys.readouterr().err
    assert main([*base, "--scheduler", "tls://127.0.0.1:1", "--tls-cert", "nofile.pem"]) == 2
    assert "--tls-cert" in capsys.readouterr().err
    assert not (tmp_path / "S.points").exists()


# ------------------------------------------------------------------ the growth map
def test_the_growth_map_is_centred_on_zero_hatched_and_its_labels_do_not_overlap(
    serial: SweepResult,
) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.collections import PatchCollection, QuadMesh
    from matplotlib.text import Text
    from matplotlib.transforms import Bbox

    from railcorr.plotting import assert_layout
    from railcorr.sweep import CharacteristicLine

    # crowded lines: crossings 1 % apart and the track's own, as a flexible wheelset gives
    crowd = tuple(
        (0, CharacteristicLine(f"B-F {f:.0f} Hz", "crossing", f_Hz=f, speed_kmh=60.0))
        for f in 300.0 * 1.01 ** np.arange(8)
    )
    res = replace(serial, lines=serial.lines + crowd)
    axs = res.plot()
    assert_layout(axs[0, 0].get_figure())  # the project's check: no overlap, nothing cut off
    canvas = FigureCanvasAgg(axs[0, 0].get_figure())
    canvas.draw()
    renderer = canvas.get_renderer()
    assert axs.shape == (1, 2)  # one panel, both rails
    for rail, ax in enumerate(axs[0]):
        mesh = next(c for c in ax.collections if isinstance(c, QuadMesh))
        assert mesh.norm.vcenter == 0.0
        assert np.allclose(mesh.cmap(mesh.norm(0.0))[:3], 1.0, atol=0.05)  # zero is white
        hatched = [c for c in ax.collections if isinstance(c, PatchCollection)]
        _, p05, p95 = res.map_of(0, rail)
        assert p05 is not None and p95 is not None
        n_straddle = int(((p05 < 0) & (p95 > 0)).sum())
        assert sum(len(c.get_paths()) for c in hatched) == n_straddle
        labels = [t for t in ax.texts if t.get_text()]
        assert {"pinned-pinned", "f_sp"} <= {t.get_text() for t in labels}
        # the text's own box (an annotation's extent holds its leader line too)
        boxes = [Text.get_window_extent(t, renderer).shrunk(0.98, 0.9) for t in labels]
        for i in range(len(boxes)):
            for j in range(i):
                assert not Bbox.intersection(boxes[i], boxes[j]), (
                    labels[i].get_text(),
                    labels[j].get_text(),
                )


def test_the_screen_maps_overlay_reads_a_real_sweep_and_its_point_files(
    serial: SweepResult,
) -> None:
    """``railcorr screen --overlay`` on files ``railcorr sweep`` wrote (not made-up arrays): the
    sweep's seed mean at each finished speed, a point's own growth rates at its case's speed,
    the failed 5 km/h point and the empty bands left out."""
    from railcorr.screening.figures import Overlay

    sweep_file = str(Path(serial.points_dir).with_suffix(".nc"))
    ov = Overlay.read([sweep_file])
    mean = serial.growth_rate_mean
    assert mean is not None
    ok = np.isfinite(mean[1])  # the 100 km/h row; the 5 km/h one failed
    assert ov.growth_rate.size == int(ok.sum()) > 0
    assert set(ov.speed_kmh) == {100.0} and set(ov.rail) == {0, 1}
    want = {
        (int(r), float(serial.band_centre_m[b])): float(mean[1, r, b])
        for r, b in zip(*np.nonzero(ok), strict=True)
    }
    got = {
        (int(r), float(w)): float(g)
        for r, w, g in zip(ov.rail, ov.wavelength_m, ov.growth_rate, strict=True)
    }
    assert got.keys() == want.keys()
    np.testing.assert_allclose([got[k] for k in want], list(want.values()), rtol=1e-12)
    # a point's file (relative to the sweep file's folder): 100 km/h, seed 1
    point = str(Path(sweep_file).parent / serial.point_file[1, 0])
    one = Overlay.read([point])
    assert set(one.speed_kmh) == {100.0}
    own = serial.growth_rate[1, 0]
    assert one.growth_rate.size == int(np.isfinite(own).sum())
    np.testing.assert_allclose(np.sort(one.growth_rate), np.sort(own[np.isfinite(own)]), rtol=1e-12)
    both = Overlay.read([sweep_file, point])
    assert both.growth_rate.size == ov.growth_rate.size + one.growth_rate.size
    assert both.source == f"S.nc, {Path(point).name}"
