"""Small ends of issue 23: the echo writes the step, options name themselves, integers say so."""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

import pytest

from railcorr.case import Case
from railcorr.cli import main
from railcorr.errors import ConfigError
from railcorr.growth import run_growth
from railcorr.sections import MAX_PASSAGES

SMALL = (
    "[vehicle]\nwheelset = 'rigid'\nspeed_kmh = 100.0\n[track]\nn_bays = 5\n[contact]\n"
    "model = 'hertz-fastsim'\nelement_size_m = 2e-3\n[run]\nrun_in_m = 0.6\n"
)


@pytest.mark.parametrize(
    "doc",
    [
        {},  # kalker: the step is the element side
        {"contact": {"element_size_m": 0.5e-3}},
        {"contact": {"model": "hertz-fastsim"}, "run": {"step_m": 0.25e-3}},
        {"contact": {"model": "hertz-fastsim", "element_size_m": 2e-3}},
    ],
)
def test_the_echo_writes_the_step_and_reads_back_to_the_same_case(doc: dict[str, Any]) -> None:
    case = Case.from_dict(doc)
    echo = tomllib.loads(case.to_toml())
    assert echo["run"]["step_m"] == case.step_m  # explicitly, whatever the rule behind it
    again = Case.from_dict(echo)
    assert again == case and again.step_m == case.step_m
    assert again.to_toml() == case.to_toml()


def test_a_step_equal_to_the_element_side_is_the_default_step() -> None:
    """One case, one representation: `step_m = l` written out is the case without it (so a
    run resumed from its own echo is the same run)."""
    assert Case.from_dict({"run": {"step_m": 1e-3}}) == Case.from_dict({})
    assert Case.from_dict({"run": {"step_m": 1e-3}}).run.step_m is None


def _err(capsys: Any) -> str:
    return str(capsys.readouterr().err)


def test_passages_beyond_the_cap_name_the_option(tmp_path: Path, capsys: Any) -> None:
    case = tmp_path / "c.toml"
    case.write_text(SMALL, encoding="utf-8")
    out = str(tmp_path / "r.nc")
    for n in (MAX_PASSAGES + 1, 10**30, 0, -3):
        assert main(["run", str(case), "--out", out, "--passages", str(n), "--no-progress"]) == 2
        err = _err(capsys)
        assert "railcorr: error: --passages:" in err, err
        assert "run.passages" not in err
    with pytest.raises(ConfigError) as e:
        run_growth(Case.from_toml(case), out, passages=MAX_PASSAGES + 1)
    assert e.value.field == "--passages"
    assert not Path(out).exists()


@pytest.mark.parametrize(
    ("argv", "flag"),
    [
        (["roughness", "--seed", "1.5"], "--seed"),
        (["roughness", "--seed", "one"], "--seed"),
        (["roughness", "--seed", "2.0"], "--seed"),
        (["roughness", "--n-per-band", "1e2"], "--n-per-band"),
        (["track", "receptance", "--points", "40.5"], "--points"),
        (["run", "--out", "x.nc", "--passages", "1.5"], "--passages"),
    ],
)
def test_a_non_integer_option_says_an_integer(argv: list[str], flag: str, capsys: Any) -> None:
    with pytest.raises(SystemExit) as e:
        main(argv)
    assert e.value.code == 2
    err = _err(capsys)
    assert f"argument {flag}: expected an integer, got" in err, err


def test_a_non_integer_seed_in_a_case_says_an_integer() -> None:
    for seed in (1.5, "1", True, [1]):
        with pytest.raises(ConfigError, match="expected an integer") as e:
            Case.from_dict({"irregularity": {"kind": "iso3095", "seed": seed}})
        assert e.value.field == "irregularity.seed"


def test_a_non_number_option_says_a_number(capsys: Any) -> None:
    with pytest.raises(SystemExit):
        main(["roughness", "--length-m", "long"])
    assert "argument --length-m: expected a number, got 'long'" in _err(capsys)


@pytest.mark.parametrize(
    ("doc", "field", "advice"),
    [
        ({"track": {"n_bays": 10**15}}, "track.n_bays", "fewer bays"),
        ({"run": {"run_in_m": 1e12}}, "run.run_in_m", "shorten"),
        ({"contact": {"element_size_m": 1e-12}}, "contact.element_size_m", "enlarge"),
    ],
)
def test_a_passage_of_years_names_what_makes_it_long(
    doc: dict[str, Any], field: str, advice: str
) -> None:
    with pytest.raises(ConfigError, match=advice) as e:
        Case.from_dict(doc)
    assert e.value.field == field


def test_work_of_another_railcorr_version_is_not_continued_or_reused(tmp_path: Path) -> None:
    """A checkpoint, or a sweep's finished point, written by another railcorr version is refused
    by name with both versions (0.2.0 changed the rigid slip: the results of two versions must
    not mix); the same files of this version resume."""
    import io
    import json

    import h5netcdf
    import numpy as np

    from railcorr import __version__
    from railcorr.growth import checkpoint_path
    from railcorr.sweep import run_points

    (tmp_path / "c.toml").write_text(SMALL + "passages = 2\n", encoding="utf-8")
    case = Case.from_toml(tmp_path / "c.toml")
    out = tmp_path / "r.nc"
    ckpt = checkpoint_path(out)

    def stop(j: int, ic: int, outs: Any) -> None:
        if ckpt.exists():  # the first passage is checkpointed: kill the second
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_growth(case, out, _on_step=stop)
    good = ckpt.read_bytes()
    arrays = dict(np.load(io.BytesIO(good)))
    header = json.loads(str(arrays["header_json"]))
    assert header["railcorr_version"] == __version__
    for written in ("0.1.0", None):
        h = dict(header)
        if written is None:
            del h["railcorr_version"]  # a checkpoint of before 0.2.0 has none
        else:
            h["railcorr_version"] = written
        buf = io.BytesIO()
        np.savez(buf, **{**arrays, "header_json": np.array(json.dumps(h))})
        ckpt.write_bytes(buf.getvalue())
        with pytest.raises(ConfigError, match=f"this is railcorr {__version__}") as e:
            run_growth(case, out, resume=True)
        assert e.value.field == str(ckpt)
        assert (written or "before 0.2.0") in str(e.value)
    ckpt.write_bytes(good)
    assert run_growth(case, out, resume=True).wear.shape[0] == 2

    one = [("p", case)]
    run_points(one, tmp_path / "pts", None)
    with h5netcdf.File(tmp_path / "pts" / "p.nc", "r+") as f:
        f.attrs["railcorr_version"] = "0.1.0"
    with pytest.raises(ConfigError, match=r"point 'p' was written by railcorr 0\.1\.0"):
        run_points(one, tmp_path / "pts", None, resume=True)
