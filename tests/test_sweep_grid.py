"""The sweep's grid: ranges, --set values, every point checked like a case file before any runs."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import tomli_w

from railcorr.case import Case
from railcorr.errors import ConfigError
from railcorr.sweep import SweepGrid, parse_range, parse_set
from railcorr.sweep.grid import parse_value

SMALL = {
    "vehicle": {"wheelset": "rigid", "speed_kmh": 100.0},
    "track": {"n_bays": 5},
    "rails": {"nodes_per_element": 2},
    "contact": {"model": "hertz-fastsim", "element_size_m": 2e-3},
    "run": {"run_in_m": 3.0, "passages": 1},
    "irregularity": {"kind": "iso3095", "seed": 1},
}


def _case(**sections: dict[str, object]) -> Case:
    doc = {k: dict(v) for k, v in SMALL.items()}
    for k, v in sections.items():
        doc[k] = dict(v)
    return Case.from_dict(doc)


# ------------------------------------------------------------------ ranges and values
@pytest.mark.parametrize(
    ("text", "values"),
    [
        ("100:220:10", tuple(100.0 + 10 * i for i in range(13))),  # b on the grid: included
        ("100:215:10", tuple(100.0 + 10 * i for i in range(12))),  # b off the grid: not
        ("0.1:0.3:0.1", (0.1, 0.2, 0.3)),  # round-off does not lose the end nor add digits
        ("1:8", tuple(float(i) for i in range(1, 9))),
        ("142", (142.0,)),
        ("100,142,198", (100.0, 142.0, 198.0)),
    ],
)
def test_ranges_are_inclusive_where_the_end_lands_on_the_grid(
    text: str, values: tuple[float, ...]
) -> None:
    assert parse_range("--speed-kmh", text) == values


@pytest.mark.parametrize(
    ("text", "fragment"),
    [("100:90:10", "below the start"), ("100:200:0", "step"), ("1,2,1", "twice"), ("a:b", "not")],
)
def test_bad_ranges_are_refused_by_flag(text: str, fragment: str) -> None:
    with pytest.raises(ConfigError, match=fragment) as err:
        parse_range("--speed-kmh", text)
    assert err.value.field == "--speed-kmh"


def test_set_values_are_toml_values_split_at_top_level_commas() -> None:
    assert parse_set("track.railpad_stiffness_N_m=150e6,300e6") == (
        "track.railpad_stiffness_N_m",
        (150e6, 300e6),
    )
    assert parse_set("rails.mean_creepage_x=[0.002, -0.002],[0.003, -0.003]")[1] == (
        [0.002, -0.002],
        [0.003, -0.003],
    )
    assert parse_set("contact.model=kalker,hertz-fastsim")[1] == ("kalker", "hertz-fastsim")
    assert parse_value("--set x", "true") is True
    assert parse_value("--set x", "3") == 3
    with pytest.raises(ConfigError, match="--set"):
        parse_set("track.n_bays")


# ------------------------------------------------------------------ the points
def test_every_point_replaces_speed_set_values_and_seed() -> None:
    case = _case()
    grid = SweepGrid.parse("80:120:40", ["track.railpad_stiffness_N_m=150e6,300e6"], "3:4")
    assert grid.dims == ("speed_kmh", "track.railpad_stiffness_N_m", "seed")
    assert grid.shape == (2, 2, 2)
    pts = grid.points(case)
    assert len(pts) == 8 and len({name for _, name, _ in pts}) == 8
    ix, name, c = pts[-1]
    assert ix == (1, 1, 1) and name == "p0007"
    assert c.vehicle.speed_kmh == 120.0
    assert c.track.railpad_stiffness_N_m == 300e6
    assert c.irregularity.seed == 4
    # everything else is the base case's
    assert c.contact == case.contact and c.track.n_bays == case.track.n_bays


@pytest.mark.parametrize(
    ("sets", "field"),
    [
        (["track.railpad_stifness_N_m=1e8"], "track.railpad_stifness_N_m"),  # a typo
        (["trak.n_bays=4"], "trak.n_bays"),  # an unknown section
        (["track.railpad_stiffness_N_m=300e6,-1"], "track.railpad_stiffness_N_m"),  # 2nd value
        (["contact.model=kalkr"], "contact.model"),
        (["irregularity.wavelength_m=0.1"], "irregularity.wavelength_m"),  # not of iso3095
    ],
)
def test_a_bad_set_is_refused_naming_its_key(sets: list[str], field: str) -> None:
    with pytest.raises(ConfigError) as err:
        SweepGrid.parse("80,120", sets, None).points(_case())
    assert err.value.field == field
    assert field in str(err.value)


def test_seeds_need_a_random_roughness_and_the_grid_keys_are_its_own() -> None:
    sinus = _case(irregularity={"kind": "sinusoid", "wavelength_m": 0.11, "amplitude_m": 1e-5})
    with pytest.raises(ConfigError, match="--seeds") as err:
        SweepGrid.parse("100", [], "1:2").points(sinus)
    assert err.value.field == "irregularity.seed"
    with pytest.raises(ConfigError, match="--speed-kmh"):
        SweepGrid.parse("100", ["vehicle.speed_kmh=80,90"], None)
    with pytest.raises(ConfigError, match="--seeds"):
        SweepGrid.parse("100", ["irregularity.seed=1,2"], None)
    # a new irregularity kind drops the old kind's keys
    c = SweepGrid.parse("100", ["irregularity.kind=none"], None).points(sinus)[0][2]
    assert c.irregularity.kind == "none"


# ------------------------------------------------------------------ the CLI, as a process
def _cli(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "railcorr", "sweep", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=120,
    )


@pytest.mark.parametrize(
    ("flag", "field"),
    [
        ("track.railpad_stifness_N_m=150e6,300e6", "track.railpad_stifness_N_m"),
        ("track.railpad_stiffness_N_m=150e6,-300e6", "track.railpad_stiffness_N_m"),
    ],
)
def test_the_cli_refuses_a_bad_set_before_any_point_runs(
    tmp_path: Path, flag: str, field: str
) -> None:
    (tmp_path / "case.toml").write_text(tomli_w.dumps(SMALL))
    p = _cli("case.toml", "--speed-kmh", "80:120:20", "--set", flag, "--out", "S.nc", cwd=tmp_path)
    assert p.returncode == 2, p.stderr
    assert field in p.stderr and "--set" in p.stderr and "Traceback" not in p.stderr
    assert not (tmp_path / "S.points").exists() and not (tmp_path / "S.nc").exists()
