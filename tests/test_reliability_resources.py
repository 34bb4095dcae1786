"""Resource bounds (docs/reliability.md, "Resource bounds").

Every command estimates its memory from its input before it allocates (railcorr._resources) and
refuses what would not fit, naming the key that drives it; a long one says its estimate on
stderr. The refusals run as processes whose own peak memory (``ru_maxrss``) shows that nothing
large was allocated; the estimates are compared with the peak memory of real runs.
"""

from __future__ import annotations

import math
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from railcorr import _resources as r
from railcorr.case import Case
from railcorr.errors import ConfigError

#: A process that imported everything and refused a case stays below this (measured: about
#: 100-160 MiB; a single allocation of what it refused would be GiB to PiB).
REFUSAL_PEAK_BYTES = 400 * 2**20

SMALL = """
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
[irregularity]
kind = "sinusoid"
wavelength_m = 0.11
amplitude_m = 10e-6
"""

#: Runs railcorr's CLI, then prints its own peak resident memory (bytes) on stderr: VmHWM of
#: its own address space (getrusage's ru_maxrss survives exec, so it would report the peak of
#: the test process that spawned it).
_PEAK = (
    "import sys\n"
    "from railcorr.cli import main\n"
    "def hwm():\n"
    "    for line in open('/proc/self/status'):\n"
    "        if line.startswith('VmHWM:'):\n"
    "            return int(line.split()[1]) * 1024\n"
    "    import resource\n"
    "    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024\n"
    "try:\n"
    "    rc = main(sys.argv[1:])\n"
    "finally:\n"
    "    print(f'railcorr-test: peak {hwm()}', file=sys.stderr)\n"
    "sys.exit(rc)\n"
)


def _cli(
    *argv: str, memory: float | None = None, cwd: Path | None = None
) -> tuple[int, str, float]:
    env = dict(os.environ)
    env.pop("RAILCORR_MEMORY_BYTES", None)
    if memory is not None:
        env["RAILCORR_MEMORY_BYTES"] = repr(memory)
    p = subprocess.run(
        [sys.executable, "-c", _PEAK, *argv],
        capture_output=True,
        text=True,
        env=env,
        cwd=cwd,
        timeout=600,
    )
    m = re.search(r"railcorr-test: peak (\d+)", p.stderr)
    assert m, p.stderr
    return p.returncode, p.stderr, float(m.group(1))


def _refused(err: str, key: str) -> None:
    assert "Traceback" not in err, err
    assert re.search(rf"^railcorr: error: {re.escape(key)}: ", err, re.M), err
    assert "would need about" in err and "available" in err, err


def _case(tmp: Path, text: str = SMALL, name: str = "case.toml") -> Path:
    p = tmp / name
    p.write_text(text, encoding="utf-8")
    return p


@pytest.mark.parametrize(
    ("argv", "memory", "key"),
    [
        # a typo's 10^18 points of roughness
        (("roughness", "--length-m", "1e15", "--csv", "r.csv"), None, "--length-m"),
        (("roughness", "--spacing-m", "1e-12", "--csv", "r.csv"), None, "--spacing-m"),
        # a wheelset mesh of 10^8 DOFs per harmonic
        (("wheelset", "modes", "fine.toml"), None, "wheelset.mesh_size_m"),
        # a 100-harmonic wheelset (0.45 GiB) on a machine of 0.3 GiB
        (("wheelset", "modes", "harmonics.toml"), 3e8, "wheelset.max_harmonic"),
        # a receptance table of 10^12 frequencies
        (("track", "receptance", "--points", "1000000000000"), None, "--points"),
        # a contact potential area of 10^10 nodes
        (("contact", "contact.toml"), None, "mesh.element_size_m"),
    ],
)
def test_a_command_that_would_not_fit_is_refused_by_its_key_before_it_allocates(
    tmp_path: Path, argv: tuple[str, ...], memory: float | None, key: str
) -> None:
    (tmp_path / "fine.toml").write_text("[wheelset]\nmesh_size_m = 0.0002\n")
    (tmp_path / "harmonics.toml").write_text("[wheelset]\nmax_harmonic = 100\n")
    (tmp_path / "contact.toml").write_text("[mesh]\nelement_size_m = 1e-8\n")
    rc, err, peak = _cli(*argv, memory=memory, cwd=tmp_path)
    assert rc == 2, err
    _refused(err, key)
    assert peak < REFUSAL_PEAK_BYTES, f"{peak / 2**20:.0f} MiB before the refusal"
    assert not (tmp_path / "r.csv").exists()


def test_a_case_beyond_the_memory_is_refused_by_its_key_by_passage_and_run(
    tmp_path: Path,
) -> None:
    """A case whose rail surface grids dominate (a fine lateral mesh over a wide band, a long
    track), on a machine given 1 GiB: refused by `railcorr passage` and `railcorr run` before
    any model is built, naming the key furthest beyond its default first."""
    text = SMALL.replace("n_bays = 10", "n_bays = 100") + (
        "[rails]\nband_half_width_m = 0.03\nnodes_per_element = 4\n"
    )
    case = _case(tmp_path, text)
    for cmd in ("passage", "run"):
        rc, err, peak = _cli(cmd, str(case), "--out", str(tmp_path / "o.nc"), memory=2**30)
        assert rc == 2, err
        _refused(err, "rails.nodes_per_element")
        assert "rail surface grids" in err and "track.n_bays" in err
        assert peak < REFUSAL_PEAK_BYTES
    assert not list(tmp_path.glob("o.nc*"))  # no output, no lock, no checkpoint


def test_the_estimate_is_float_arithmetic_and_never_overflows() -> None:
    """Absurd inputs give an infinite or huge estimate and a refusal, never an OverflowError
    or an allocation."""
    est = r.roughness_estimate(1e300, 1e-300, 1e300, command="railcorr roughness")
    assert math.isinf(est.memory_bytes) or est.memory_bytes > 1e300
    with pytest.raises(ConfigError) as exc:
        r.check(est)
    assert exc.value.field in ("--length-m", "--spacing-m")


def test_the_machine_memory_is_read_and_can_be_forced(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("RAILCORR_MEMORY_BYTES", raising=False)
    have = r.available_memory_bytes()
    assert 1e8 < have < 1e15
    monkeypatch.setenv("RAILCORR_MEMORY_BYTES", "12345678")
    assert r.available_memory_bytes() == 12345678.0
    monkeypatch.setenv("RAILCORR_MEMORY_BYTES", "lots")
    with pytest.raises(ConfigError) as exc:
        r.available_memory_bytes()
    assert exc.value.field == "RAILCORR_MEMORY_BYTES"


def test_a_long_build_says_its_estimate_on_stderr(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The default case (the flexible wheelset's build, Kalker contacts on a 36 m track) is
    long: the estimate is said before the work; a small case says nothing."""
    est = r.check(r.case_estimate(Case.from_dict({}), command="railcorr run", passages=3))
    err = capsys.readouterr().err
    assert est.time_s > r.LONG_S
    assert err.startswith("railcorr: note: railcorr run needs about ")
    assert "the wheelset FE model" in err and "the wheelset's build" in err
    small = Case.from_toml(_case(tmp_path))
    r.check(r.case_estimate(small, command="railcorr passage"))
    assert capsys.readouterr().err == ""


def test_a_long_build_says_its_estimate_through_the_cli(tmp_path: Path) -> None:
    """`railcorr wheelset modes` with 40 harmonics says the build's memory and time before it
    starts (the process is stopped once it has said it)."""
    cfg = tmp_path / "ws.toml"
    cfg.write_text("[wheelset]\nmax_harmonic = 40\n")
    p = subprocess.Popen(
        [sys.executable, "-m", "railcorr", "wheelset", "modes", str(cfg)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert p.stderr is not None
        line = p.stderr.readline()
    finally:
        p.kill()
        p.wait(30)
    assert line.startswith("railcorr: note: railcorr wheelset modes needs about "), line
    assert "41 harmonics" in line and re.search(r"and about \d+(\.\d+)? (s|min|h)", line)


def _estimate_and_peak(tmp: Path, text: str, cmd: str, *more: str) -> tuple[float, float]:
    case = _case(tmp, text)
    c = Case.from_toml(case)
    passages = c.run.passages if cmd == "run" else 1
    est = r.case_estimate(c, command=f"railcorr {cmd}", passages=passages).memory_bytes
    rc, err, peak = _cli(cmd, str(case), "--out", str(tmp / f"{cmd}.nc"), "--no-progress", *more)
    assert rc == 0, err
    return est, peak


def test_the_estimate_covers_the_peak_memory_of_a_passage(tmp_path: Path) -> None:
    """A 6 m passage (measured 186-200 MiB peak; estimated 234 MiB)."""
    est, peak = _estimate_and_peak(tmp_path, SMALL, "passage")
    assert peak <= est <= 2.0 * peak, (est / 2**20, peak / 2**20)


@pytest.mark.slow
@pytest.mark.parametrize("cmd", ["passage", "run"])
def test_the_estimate_covers_the_peak_memory_where_the_surfaces_dominate(
    tmp_path: Path, cmd: str
) -> None:
    """A 24 m track with 4 rail nodes per element: the rail surface grids are most of the
    memory (measured peaks 331 MiB for a passage, 555 MiB for a run of 2 passages)."""
    text = SMALL.replace("n_bays = 10", "n_bays = 40").replace("passages = 3", "passages = 2")
    text += "[rails]\nnodes_per_element = 4\n"
    est, peak = _estimate_and_peak(tmp_path, text, cmd)
    assert peak <= est <= 1.5 * peak, (est / 2**20, peak / 2**20)


def test_points_side_by_side_are_estimated_per_worker(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """A sweep's points run on N local workers at once: N times one point's memory, checked
    before any starts; a refusal names the key that drives it and --workers."""
    from railcorr import _resources
    from railcorr.case import Case
    from railcorr.cli import main

    case = Case.from_dict({"track": {"n_bays": 5}, "vehicle": {"wheelset": "rigid"}})
    one = _resources.points_estimate([case], command="railcorr sweep", workers=1)
    two = _resources.points_estimate([case, case], command="railcorr sweep", workers=2)
    assert two.memory_bytes - _resources.BASE_BYTES == pytest.approx(
        2 * (one.memory_bytes - _resources.BASE_BYTES)
    )
    # room for one point but not for two side by side
    room = 0.5 * (one.memory_bytes + two.memory_bytes) / _resources.MEMORY_SHARE
    monkeypatch.setenv("RAILCORR_MEMORY_BYTES", repr(room))
    f = tmp_path / "c.toml"
    f.write_text("[track]\nn_bays = 5\n[vehicle]\nwheelset = 'rigid'\n")
    args = ["sweep", str(f), "--speed-kmh", "100,110", "--out", str(tmp_path / "S.nc")]
    assert main([*args, "--workers", "2"]) == 2
    err = capsys.readouterr().err
    assert "--workers" in err and "memory" in err
    assert not (tmp_path / "S.points").exists()
