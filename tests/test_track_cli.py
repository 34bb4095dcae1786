"""The `railcorr track receptance` command: JSON contract, CSV, plot and bad input."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from railcorr.cli import main
from railcorr.track import CyclicTrack, TrackParameters

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "track_paper.toml"


def test_json_contract_matches_the_model(capsys: pytest.CaptureFixture[str]) -> None:
    rc = main(
        [
            "track",
            "receptance",
            str(EXAMPLE),
            "--x",
            "0.0",
            "--x",
            "0.30",
            "--points",
            "7",
            "--fmin-Hz",
            "50",
            "--fmax-Hz",
            "2000",
            "--json",
        ]
    )
    assert rc == 0
    out = json.loads(capsys.readouterr().out)  # exactly one JSON object
    f = np.array(out["f_Hz"])
    assert f.size == 7 and f[0] == pytest.approx(50.0) and f[-1] == pytest.approx(2000.0)
    assert set(out["receptance"]) == {"0.0", "0.30"}  # keys as typed
    ref = CyclicTrack(TrackParameters()).point_receptance(f, [0.0, 0.3])
    for c, key in enumerate(("0.0", "0.30")):
        h = np.array(out["receptance"][key]["re"]) + 1j * np.array(out["receptance"][key]["im"])
        np.testing.assert_allclose(h, ref[:, c], rtol=1e-12)
    assert out["receptance_unit"] == "m/N" and out["load"] == "symmetric"


def test_single_load_csv_and_plot(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    csv, png = tmp_path / "r.csv", tmp_path / "r.png"
    rc = main(
        [
            "track",
            "receptance",
            "--x",
            "1.5",
            "--load",
            "single",
            "--points",
            "5",
            "--csv",
            str(csv),
            "--plot",
            str(png),
        ]
    )
    assert rc == 0
    assert "pinned-pinned" in capsys.readouterr().out
    lines = csv.read_text().splitlines()
    assert lines[0] == "f_Hz,re_m_per_N@x=1.5,im_m_per_N@x=1.5" and len(lines) == 6
    row = np.array(lines[1].split(","), dtype=float)
    ref = CyclicTrack().point_receptance([row[0]], [1.5], load="single")[0, 0]
    assert row[1] + 1j * row[2] == pytest.approx(ref, rel=1e-8)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(
    ("argv", "field"),
    [
        (["--x", "36.0"], "--x"),
        (["--x", "-0.1"], "--x"),
        (["--x", "abc"], "--x"),
        (["--fmin-Hz", "0"], "--fmin-Hz"),
        (["--fmax-Hz", "10"], "--fmax-Hz"),
        (["--points", "1"], "--points"),
    ],
)
def test_bad_options_exit_2_naming_the_field(
    argv: list[str], field: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["track", "receptance", *argv]) == 2
    assert field in capsys.readouterr().err


def test_bad_config_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cfg = tmp_path / "bad.toml"
    cfg.write_text("[track]\nsleeper_spacing_m = -0.6\n")
    assert main(["track", "receptance", str(cfg), "--points", "3"]) == 2
    assert "track.sleeper_spacing_m" in capsys.readouterr().err
    cfg.write_text("[track]\nn_bay = 60\n")
    assert main(["track", "receptance", str(cfg), "--points", "3"]) == 2
    assert "track.n_bay" in capsys.readouterr().err
