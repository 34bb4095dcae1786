"""Kills anywhere, one writer per output, full disks and read-only folders
(docs/reliability.md, "Kills anywhere").

`railcorr run` runs as a process (``sys.executable -m railcorr``) and is SIGKILLed at random
moments of its life, and inside the writes of its checkpoint and its run file (the test-only
pause of ``RAILCORR_TEST_PAUSE_WRITE``, railcorr._io: random timing alone hits the write windows
rarely); every kill is followed by ``--resume``, and the result must be bit-identical to an
uninterrupted run. A second run on the same ``--out`` is refused while the first lives, and a
dead run's lock is taken over. A disk that fills (a tmpfs of a few MB in a private mount
namespace, where the machine allows one; a file-size limit, everywhere) and a folder that
becomes read-only (a read-only remount; a chmod for an unprivileged user) give a named error
and leave the last checkpoint intact, from which the run resumes once the disk is writable.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import xarray as xr

from railcorr.growth import checkpoint_path

CASE = """
[vehicle]
wheelset = "rigid"
speed_kmh = 100.0
[track]
n_bays = 10
[contact]
model = "hertz-fastsim"
element_size_m = 2e-3
[run]
run_in_m = 1.2
passages = 3
passages_per_update = 10
[irregularity]
kind = "sinusoid"
wavelength_m = 0.11
amplitude_m = 10e-6
"""
#: Attributes that differ between two runs of the same case by nature.
VOLATILE_ATTRS = ("wall_time_s",)


def _write_case(folder: Path, text: str = CASE) -> Path:
    p = folder / "case.toml"
    p.write_text(text, encoding="utf-8")
    return p


def _env(**extra: str) -> dict[str, str]:
    env = dict(os.environ)
    env.pop("RAILCORR_TEST_PAUSE_WRITE", None)
    env.update(extra)
    return env


def _argv(case: Path, out: Path, *more: str) -> list[str]:
    return [sys.executable, "-m", "railcorr", "run", str(case), "--out", str(out), *more]


class Proc:
    """A railcorr process whose stderr is read line by line in the background."""

    def __init__(self, argv: list[str], env: dict[str, str] | None = None) -> None:
        self.p = subprocess.Popen(
            argv,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=env or _env(),
            start_new_session=True,
        )
        self.lines: list[str] = []
        self.times: list[float] = []
        self.t0 = time.monotonic()
        self._t = threading.Thread(target=self._read, daemon=True)
        self._t.start()

    def _read(self) -> None:
        assert self.p.stderr is not None
        for line in self.p.stderr:
            self.lines.append(line)
            self.times.append(time.monotonic() - self.t0)

    def wait_for(self, text: str, timeout: float = 120.0) -> bool:
        """True once a line of stderr holds ``text``; False if the process ended first."""
        t0 = time.monotonic()
        while time.monotonic() - t0 < timeout:
            if any(text in line for line in self.lines):
                return True
            if self.p.poll() is not None:
                self._t.join(5)
                return any(text in line for line in self.lines)
            time.sleep(0.02)
        raise AssertionError(f"no {text!r} within {timeout} s: {''.join(self.lines)[-2000:]}")

    def kill(self) -> None:
        if self.p.poll() is None:
            os.kill(self.p.pid, signal.SIGKILL)
        self.p.wait(30)
        self._t.join(5)

    def finish(self, timeout: float = 300.0) -> int:
        rc = self.p.wait(timeout)
        self._t.join(5)
        return rc

    @property
    def err(self) -> str:
        return "".join(self.lines)


def _same_result(a: Path, b: Path) -> None:
    """Every variable, coordinate and attribute bit for bit (but the wall time)."""
    da = xr.load_dataset(a, engine="h5netcdf")
    db = xr.load_dataset(b, engine="h5netcdf")
    assert set(da.variables) == set(db.variables)
    for name in da.variables:
        np.testing.assert_array_equal(da[name].values, db[name].values, err_msg=name)
    for k in set(da.attrs) | set(db.attrs):
        if k not in VOLATILE_ATTRS:
            assert da.attrs.get(k) == db.attrs.get(k), k


def _leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.endswith((".tmp", ".lock")))


@dataclass(frozen=True)
class Reference:
    """The uninterrupted run: its file, its wall time, its start-up (till the first passage
    begins) and the time of one passage, from the stderr lines' times."""

    path: Path
    wall_s: float
    startup_s: float
    passage_s: float


def _reference(d: Path, *more: str) -> Reference:
    case = _write_case(d)
    proc = Proc(_argv(case, d / "run.nc", "--no-progress", *more))
    assert proc.finish() == 0, proc.err
    done = [t for t, line in zip(proc.times, proc.lines, strict=True) if " done in " in line]
    p = float(np.median(np.diff(done)))
    return Reference(d / "run.nc", time.monotonic() - proc.t0, done[0] - p, p)


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> Reference:
    return _reference(tmp_path_factory.mktemp("reference"))


TEN = ("--passages", "10")


@pytest.fixture(scope="module")
def reference10(tmp_path_factory: pytest.TempPathFactory) -> Reference:
    return _reference(tmp_path_factory.mktemp("reference10"), *TEN)


def _kill_and_resume(
    tmp: Path, reference: Reference, schedule: list[Any], *more: str
) -> dict[str, Any]:
    """Kill one run at each moment of ``schedule``, resuming after each kill, then finish it
    and compare. A moment is a number u in [0, 1): at u × the process's start-up (imports,
    the models' build, the checkpoint's load); ("run", u): u × one and a half passages after
    the process's first passage is done (the next passage, its checkpoint's write, the one
    after); or a (file, stage) write window."""
    ref = reference.path
    case = _write_case(tmp)
    out = tmp / "run.nc"
    counts: dict[str, Any] = {
        "kills": 0,
        "stale_lock_notes": 0,
        "in_writes": 0,
        "in_passages": 0,
        "moments_s": [],
    }
    for moment in schedule:
        env = _env()
        in_run = isinstance(moment, tuple) and moment[0] == "run"
        if isinstance(moment, tuple) and not in_run:
            name, stage = moment
            env.update(RAILCORR_TEST_PAUSE_WRITE=f"{name}@{stage}", RAILCORR_TEST_PAUSE_S="120")
        proc = Proc(_argv(case, out, "--resume", "--no-progress", *more), env)
        if in_run:
            assert proc.wait_for(" done in "), proc.err
            wait = float(moment[1]) * 1.5 * reference.passage_s
            counts["moments_s"].append(f"passage done + {wait:.3f}")
            counts["in_passages"] += 1
            time.sleep(wait)
        elif isinstance(moment, tuple):
            if not proc.wait_for("railcorr-test: paused writing"):
                raise AssertionError(f"never paused in {moment}: {proc.err}")
            counts["in_writes"] += 1
        else:
            wait = float(moment) * reference.startup_s
            counts["moments_s"].append(f"start + {wait:.3f}")
            time.sleep(wait)
        assert proc.p.poll() is None, f"the run ended before its kill at {moment}: {proc.err}"
        proc.kill()
        counts["kills"] += 1
        counts["stale_lock_notes"] += "took over the stale lock" in proc.err
        # what a kill may leave: a complete run file or none, a loadable checkpoint or none
        if out.exists():
            xr.load_dataset(out, engine="h5netcdf")
        if checkpoint_path(out).exists():
            with np.load(checkpoint_path(out)) as f:
                assert "surfaces_z" in f
    last = Proc(_argv(case, out, "--resume", "--no-progress", *more))
    rc = last.finish()
    assert rc == 0, last.err
    counts["stale_lock_notes"] += "took over the stale lock" in last.err
    _same_result(ref, out)
    assert not checkpoint_path(out).exists()
    assert _leftovers(tmp) == [], "temporary files or the lock left behind"
    return counts


def _moments(n: int, key: int) -> list[float]:
    rng = np.random.default_rng(np.random.SeedSequence(23, spawn_key=(key,)))
    return [float(u) for u in rng.uniform(0.0, 1.0, n)]


def test_a_run_killed_at_a_random_moment_and_in_a_checkpoint_write_resumes_to_the_same_bits(
    tmp_path: Path, reference: Reference
) -> None:
    counts = _kill_and_resume(
        tmp_path, reference, [("run", _moments(1, 0)[0]), ("run.nc.checkpoint.npz", "partial")]
    )
    assert counts["kills"] == 2 and counts["in_writes"] == 1 and counts["in_passages"] == 1
    # a kill inside a write holds the lock: the next process takes it over (a random moment
    # may fall before the lock is taken)
    assert counts["stale_lock_notes"] >= counts["in_writes"]


@pytest.mark.slow
def test_a_run_killed_at_ten_random_moments_resumes_to_the_same_bits(
    tmp_path: Path, reference10: Reference
) -> None:
    """Ten kills of one run: two at random moments of a process's start-up and four in its
    passages (seeded), four inside the writes — half-way through a checkpoint, a complete
    checkpoint before its rename, a complete run file before its rename, and a published run
    file before the checkpoint is removed — in an order the run lives through."""
    u = _moments(6, 1)
    schedule: list[Any] = [
        u[0],
        ("run.nc.checkpoint.npz", "partial"),
        ("run", u[1]),
        ("run", u[2]),
        ("run.nc.checkpoint.npz", "complete"),
        u[3],
        ("run", u[4]),
        ("run", u[5]),
        ("run.nc", "complete"),
        ("run.nc", "published"),
    ]
    counts = _kill_and_resume(tmp_path, reference10, schedule, *TEN)
    assert counts["kills"] == 10 and counts["in_writes"] == 4 and counts["in_passages"] == 4
    assert counts["stale_lock_notes"] >= counts["in_writes"]
    print("\nkills:", json.dumps({**counts, "reference": str(reference10)}))


# ---------------------------------------------------------------------------------------------
# One writer per output
# ---------------------------------------------------------------------------------------------
def test_a_second_run_on_the_same_output_is_refused_and_a_dead_runs_lock_taken_over(
    tmp_path: Path, reference: Reference
) -> None:
    case = _write_case(tmp_path)
    out = tmp_path / "run.nc"
    env = _env(RAILCORR_TEST_PAUSE_WRITE="run.nc.checkpoint.npz@complete")
    first = Proc(_argv(case, out, "--no-progress"), env)
    assert first.wait_for("railcorr-test: paused writing")
    ckpt = checkpoint_path(out)
    before = sorted((p.name, p.stat().st_mtime_ns) for p in tmp_path.iterdir())
    for more in ((), ("--resume",)):
        second = subprocess.run(
            _argv(case, out, "--no-progress", *more), capture_output=True, text=True, env=_env()
        )
        assert second.returncode == 2, second.stderr
        assert f"railcorr: error: --out: {str(out)!r} is being written by process " in second.stderr
        assert str(first.p.pid) in second.stderr and "Traceback" not in second.stderr
    # not interleaved: the refused runs touched nothing of the first one's
    assert sorted((p.name, p.stat().st_mtime_ns) for p in tmp_path.iterdir()) == before
    first.kill()
    assert not ckpt.exists()  # killed inside its first checkpoint's write, before the rename
    third = Proc(_argv(case, out, "--resume", "--no-progress"))
    assert third.finish() == 0, third.err
    assert f"took over the stale lock {str(tmp_path / 'run.nc.lock')!r} of process " in third.err
    assert str(first.p.pid) in third.err
    _same_result(reference.path, out)
    assert _leftovers(tmp_path) == []


def test_the_lock_is_released_by_a_run_that_fails(tmp_path: Path) -> None:
    """A refused or failed run (here: a checkpoint of another case) leaves no lock behind."""
    from railcorr.case import Case
    from railcorr.errors import ConfigError
    from railcorr.growth import run_growth

    case = Case.from_toml(_write_case(tmp_path))
    out = tmp_path / "run.nc"
    checkpoint_path(out).write_bytes(b"not a checkpoint")
    for _ in range(2):
        with pytest.raises(ConfigError):
            run_growth(case, out, resume=True)
        assert not (tmp_path / "run.nc.lock").exists()


# ---------------------------------------------------------------------------------------------
# Full disks, read-only folders
# ---------------------------------------------------------------------------------------------
def _namespace_prefix() -> list[str] | None:
    """The command that runs a shell in a private mount namespace (root inside), or None."""
    if shutil.which("unshare") is None or shutil.which("mount") is None:
        return None
    for prefix in (["unshare", "--mount"], ["unshare", "--user", "--map-root-user", "--mount"]):
        probe = subprocess.run(
            [*prefix, "sh", "-c", "d=$(mktemp -d) && mount -t tmpfs -o size=1m tmpfs $d"],
            capture_output=True,
        )
        if probe.returncode == 0:
            return prefix
    return None


NAMESPACE = _namespace_prefix()


@pytest.fixture(scope="module")
def checkpoint_sizes(tmp_path_factory: pytest.TempPathFactory) -> list[int]:
    """The checkpoint's size after each passage of CASE (in-process, for sizing the disks)."""
    from railcorr.case import Case
    from railcorr.growth import run_growth

    tmp = tmp_path_factory.mktemp("sizes")
    case = Case.from_toml(_write_case(tmp))
    out = tmp / "sizes.nc"
    sizes: list[int] = []
    run_growth(case, out, on_passage=lambda *_: sizes.append(checkpoint_path(out).stat().st_size))
    return sizes


def _after_failure(folder: Path, err: str, reason: str, passages_kept: int) -> None:
    """The named error, and the last checkpoint intact, nothing half-written beside it."""
    ckpt = checkpoint_path(folder / "run.nc")
    assert f"railcorr: error: cannot write {ckpt}: {reason}" in err, err
    assert "Traceback" not in err
    with np.load(ckpt) as f:
        assert json.loads(str(f["header_json"]))["passages"] == passages_kept
    assert not (folder / "run.nc").exists()
    assert [p for p in os.listdir(folder) if p.endswith(".tmp")] == []


@pytest.mark.slow
@pytest.mark.skipif(NAMESPACE is None, reason="no private mount namespace on this machine")
def test_a_full_disk_is_named_and_the_last_checkpoint_kept(
    tmp_path: Path, reference: Reference, checkpoint_sizes: list[int]
) -> None:
    """A tmpfs that holds one checkpoint but not a second beside it (the writer keeps the old
    one until the new one is complete): the second checkpoint's write fails with ENOSPC; after
    the disk is enlarged the run resumes to the uninterrupted result."""
    assert NAMESPACE is not None
    sizes = checkpoint_sizes
    disk = tmp_path / "disk"
    disk.mkdir()
    case = _write_case(tmp_path)
    size_kb = (sizes[0] + sizes[1] // 2) // 1024
    run = " ".join(_argv(case, disk / "run.nc", "--no-progress"))
    script = (
        f"mount -t tmpfs -o size={size_kb}k tmpfs {disk} && "
        f"{{ {run} 2> {tmp_path}/err1; echo $? > {tmp_path}/rc1; }}; "
        f"cp -a {disk} {tmp_path}/after; "
        f"mount -o remount,size=64m {disk} && "
        f"{{ {run} --resume 2> {tmp_path}/err2; echo $? > {tmp_path}/rc2; }}; "
        f"cp {disk}/run.nc {tmp_path}/final.nc"
    )
    subprocess.run([*NAMESPACE, "sh", "-c", script], check=True, timeout=600)
    err = (tmp_path / "err1").read_text()
    assert (tmp_path / "rc1").read_text().strip() == "2", err
    _after_failure(
        tmp_path / "after",
        err.replace(str(disk), str(tmp_path / "after")),
        "no space left on the device (ENOSPC)",
        1,
    )
    assert (tmp_path / "rc2").read_text().strip() == "0", (tmp_path / "err2").read_text()
    _same_result(reference.path, tmp_path / "final.nc")


def test_a_file_size_limit_is_named_and_the_last_checkpoint_kept(
    tmp_path: Path, reference: Reference, checkpoint_sizes: list[int]
) -> None:
    """Everywhere (no privilege needed): RLIMIT_FSIZE between the first and the second
    checkpoint's size makes the kernel refuse the second one (EFBIG, through the same writes
    as a full disk); without the limit the run resumes to the uninterrupted result."""
    sizes = checkpoint_sizes
    assert sizes[1] > sizes[0]
    limit = (sizes[0] + sizes[1]) // 2
    case = _write_case(tmp_path)
    out = tmp_path / "run.nc"
    code = (
        "import resource, signal, sys\n"
        "signal.signal(signal.SIGXFSZ, signal.SIG_IGN)\n"
        f"resource.setrlimit(resource.RLIMIT_FSIZE, ({limit}, {limit}))\n"
        "from railcorr.cli import main\n"
        "sys.exit(main(sys.argv[1:]))\n"
    )
    r = subprocess.run(
        [sys.executable, "-c", code, "run", str(case), "--out", str(out), "--no-progress"],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2, r.stderr
    _after_failure(tmp_path, r.stderr, "the file is too large", 1)
    resumed = subprocess.run(
        _argv(case, out, "--resume", "--no-progress"), capture_output=True, text=True
    )
    assert resumed.returncode == 0, resumed.stderr
    _same_result(reference.path, out)


def _after_first_passage(folder: Path, script: Path, action: str) -> Path:
    """A script running the CLI with ``action`` (Python, ``folder`` in scope) done after the
    first passage's checkpoint (railcorr.growth.run_growth's on_passage)."""
    script.write_text(
        "import os, subprocess, sys\n"
        "import railcorr.growth as g\n"
        f"folder = {str(folder)!r}\n"
        "run = g.run_growth\n"
        "def hook(n, total, res):\n"
        "    if n == 1:\n"
        f"        {action}\n"
        "def patched(*a, **k):\n"
        "    k['on_passage'] = hook\n"
        "    return run(*a, **k)\n"
        "g.run_growth = patched\n"
        "from railcorr.cli import main\n"
        "sys.exit(main(sys.argv[1:]))\n",
        encoding="utf-8",
    )
    return script


@pytest.mark.slow
@pytest.mark.skipif(NAMESPACE is None, reason="no private mount namespace on this machine")
def test_a_folder_that_becomes_read_only_is_named_and_the_last_checkpoint_kept(
    tmp_path: Path,
) -> None:
    """The output folder remounted read-only after the first passage (EROFS): the second
    checkpoint's write is refused by name; a run started on a read-only folder is refused
    before any work."""
    assert NAMESPACE is not None
    ro = tmp_path / "ro"
    ro.mkdir()
    case = _write_case(tmp_path)
    script = _after_first_passage(
        ro,
        tmp_path / "child.py",
        "subprocess.run(['mount', '-o', 'remount,ro,bind', folder, folder], check=True)",
    )
    inner = f"{sys.executable} {script} run {case} --out {ro / 'run.nc'} --no-progress"
    again = " ".join(_argv(case, ro / "again.nc", "--no-progress"))
    shell = (
        f"mount --bind {ro} {ro} && {{ {inner} 2> {tmp_path}/err; echo $? > {tmp_path}/rc; }}; "
        f"{again} 2> {tmp_path}/err2; echo $? > {tmp_path}/rc2"
    )
    subprocess.run([*NAMESPACE, "sh", "-c", shell], check=True, timeout=600)
    err = (tmp_path / "err").read_text()
    assert (tmp_path / "rc").read_text().strip() == "2", err
    _after_failure(ro, err, "the file system is read-only (EROFS)", 1)
    err2 = (tmp_path / "err2").read_text()
    assert (tmp_path / "rc2").read_text().strip() == "2", err2
    assert "railcorr: error: --out: cannot write" in err2 and "not a writable folder" in err2


@pytest.mark.slow
def test_a_folder_that_becomes_unwritable_is_named_and_the_last_checkpoint_kept(
    tmp_path: Path,
) -> None:
    """The output folder's write permission taken away after the first passage (EACCES), for
    a user without the power to override it (the test drops to `nobody` when run as root)."""
    prefix: list[str] = []
    base = tmp_path
    if os.geteuid() == 0:
        if shutil.which("setpriv") is None:
            pytest.skip("root without setpriv: no user to whom a chmod applies")
        prefix = ["setpriv", "--reuid=65534", "--regid=65534", "--clear-groups"]
        # pytest's own folders are private to root: one that nobody can enter
        base = Path(tempfile.mkdtemp(prefix="railcorr-eacces-"))
        base.chmod(0o755)
    folder = base / "out"
    folder.mkdir()
    case = _write_case(base)
    script = _after_first_passage(folder, base / "child.py", "os.chmod(folder, 0o555)")
    if prefix:
        for p in (base, folder, case, script):
            os.chown(p, 65534, 65534)
    try:
        r = subprocess.run(
            [
                *prefix,
                sys.executable,
                str(script),
                "run",
                str(case),
                "--out",
                str(folder / "run.nc"),
                "--no-progress",
            ],
            capture_output=True,
            text=True,
            env=_env(HOME=str(base), MPLCONFIGDIR=str(base)),
        )
        assert r.returncode == 2, r.stderr
        _after_failure(folder, r.stderr, "permission denied", 1)
    finally:
        folder.chmod(0o755)
        if base != tmp_path:
            shutil.rmtree(base, ignore_errors=True)
