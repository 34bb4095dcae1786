"""The growth loop: the exponential law, resume after a kill, reproducibility, bad input."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import xarray as xr
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from railcorr.case import Case
from railcorr.cli import main
from railcorr.errors import ConfigError
from railcorr.growth import CHECKPOINT_FORMAT, _identity, checkpoint_path, run_growth
from railcorr.interaction import Passage

BASE = {
    "vehicle": {"wheelset": "rigid", "speed_kmh": 100.0},
    "track": {"n_bays": 5},
    "contact": {"model": "hertz-fastsim", "element_size_m": 2e-3},
    "run": {"run_in_m": 3.0, "passages": 1, "passages_per_update": 1},
    "irregularity": {"kind": "sinusoid", "wavelength_m": 0.11, "amplitude_m": 10e-6},
}


def _case(**run: Any) -> Case:
    doc = {k: dict(v) for k, v in BASE.items()}
    doc["run"].update(run)
    return Case.from_dict(doc)


@pytest.fixture(scope="module")
def passage() -> Passage:
    return Passage(_case())


def _gamma(tmp: Path, passage: Passage, n: int, nu: float) -> tuple[float, float]:
    case = _case(passages=n, passages_per_update=nu)
    res = run_growth(case, tmp / f"r{n}_{nu}.nc", passage=passage)
    c = res.corrugation()
    assert c is not None
    return c[0]["growth_rate"], c[1]["growth_rate"]


def test_growth_rate_is_the_same_for_any_number_of_passages_per_update(
    tmp_path: Path, passage: Passage
) -> None:
    """Eq 21 measures an exponential law: as long as the profile changes little per update
    (N_u Δz ≪ z), γ per real passage must not depend on N_u nor on how many passages are
    simulated. With N_u ≤ 100 the profile changes by ≤ 1 % per update (3 % over 3 passages),
    so γ may move by about that fraction of itself (the feedback of the change); the bar is
    2 %."""
    ref = _gamma(tmp_path, passage, 1, 1.0)
    for n, nu in ((1, 10.0), (1, 100.0), (3, 100.0)):
        g = _gamma(tmp_path, passage, n, nu)
        for r in (0, 1):
            assert g[r] == pytest.approx(ref[r], rel=0.02), (n, nu, r)


def test_a_killed_run_resumes_to_the_same_bits(tmp_path: Path, passage: Passage) -> None:
    case = _case(passages=2, passages_per_update=50)
    whole = run_growth(case, tmp_path / "whole.nc", passage=passage)
    out = tmp_path / "killed.nc"

    class KillError(Exception):
        pass

    calls = {"n": 0}

    def kill(j: int, ic: int, outs: Any) -> None:
        calls["n"] += 1
        if calls["n"] == 1500 + 700:  # passage 2, step 700 of 1500: mid-passage
            raise KillError

    with pytest.raises(KillError):
        run_growth(case, out, passage=passage, _on_step=kill)
    assert checkpoint_path(out).exists() and not out.exists()
    resumed = run_growth(case, out, resume=True, passage=passage)
    assert not checkpoint_path(out).exists()
    a = xr.load_dataset(tmp_path / "whole.nc", engine="h5netcdf")
    b = xr.load_dataset(out, engine="h5netcdf")
    for name in a.data_vars:
        np.testing.assert_array_equal(a[name].values, b[name].values, err_msg=name)
    assert resumed.passages == whole.passages == 2


def test_a_resumed_run_may_go_on_for_more_passages(tmp_path: Path, passage: Passage) -> None:
    """run.passages is how long a run goes on, not what it is: a run killed in its second
    passage and resumed with passages = 3 continues the same run (its first two passages are
    those of the whole 2-passage run, bit for bit) and echoes the passages it ran."""
    case = _case(passages=2, passages_per_update=50)
    two = run_growth(case, tmp_path / "two.nc", passage=passage)
    out = tmp_path / "r.nc"
    calls = {"n": 0}

    def stop(j: int, ic: int, outs: Any) -> None:
        calls["n"] += 1
        if calls["n"] == 1500 + 300:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_growth(case, out, passage=passage, _on_step=stop)
    three = run_growth(case, out, passages=3, resume=True, passage=passage)
    assert three.passages == 3 and three.case.run.passages == 3
    assert "passages = 3" in xr.load_dataset(out, engine="h5netcdf").attrs["config_toml"]
    np.testing.assert_array_equal(three.wear[:2], two.wear)


def test_same_seed_same_bits_other_seed_other_roughness(tmp_path: Path) -> None:
    doc = {k: dict(v) for k, v in BASE.items()}
    doc["irregularity"] = {"kind": "iso3095", "seed": 7, "offset_dB": -10.0}
    doc["track"] = {"n_bays": 5}
    doc["contact"] = {"model": "hertz-fastsim", "element_size_m": 1e-3}
    doc["run"] = {"run_in_m": 0.6, "passages": 1}
    case = Case.from_dict(doc)
    p = Passage(case)
    r1 = run_growth(case, tmp_path / "a.nc", passage=p)
    r2 = run_growth(case, tmp_path / "b.nc", passage=p)
    np.testing.assert_array_equal(r1.wear, r2.wear)
    np.testing.assert_array_equal(r1.growth_rate, r2.growth_rate)
    doc["irregularity"]["seed"] = 8
    other = Case.from_dict(doc)
    assert not np.array_equal(
        run_growth(other, tmp_path / "c.nc", passage=p).profiles[0], r1.profiles[0]
    )
    # broadband roughness: growth rates in every band that holds roughness
    assert np.isfinite(r1.growth_rate).sum() > 50


def test_too_many_passages_per_update_is_refused(tmp_path: Path, passage: Passage) -> None:
    with pytest.raises(ConfigError, match=r"run\.passages_per_update.*at most"):
        run_growth(_case(passages_per_update=1e5), tmp_path / "r.nc", passage=passage)


def test_band_growth_rates_move_with_passages_per_update_as_eq_21_predicts(
    tmp_path: Path,
) -> None:
    """ISO 3095 roughness (every band has content): one update of N_u passages gives
    γ = ln|1 − N_u u|/N_u with u = ΔZ/Z of one passage, so γ(N_u) − γ(1) ≈ −N_u Re(u²)/2: at most
    N_u |u|²/2 per band. A near-neutral band (Re u ≈ 0) may change sign — only this bound holds,
    not a relative one (measured, N_u = 320: 0.86 % of |u|, the bound 0.87 %)."""
    doc = {k: dict(v) for k, v in BASE.items()}
    doc["irregularity"] = {"kind": "iso3095", "seed": 7, "offset_dB": -10.0}
    doc["contact"]["element_size_m"] = 1e-3  # the roughness's shortest band needs the grid
    passage = Passage(Case.from_dict(doc))
    ref = run_growth(Case.from_dict(doc), tmp_path / "a.nc", passage=passage)
    doc["run"]["passages_per_update"] = 300.0
    big = run_growth(Case.from_dict(doc), tmp_path / "b.nc", passage=passage)
    ok = np.isfinite(ref.growth_rate)
    u = ref.wear_ratio[ok]
    assert ok.sum() > 50
    diff = np.abs(big.growth_rate[ok] - ref.growth_rate[ok])
    assert np.all(diff <= 0.6 * 300.0 * u**2 + 1e-12)
    assert np.max(diff / u) > 0.1 * np.max(300.0 * u / 2.0)  # the effect is there, not zero


def _guard(nu: float, z0: np.ndarray, wear: np.ndarray) -> None:
    from railcorr.growth import _check_update, growth_bands

    dx = 2e-3
    edges = np.asarray(growth_bands(z0.size * dx, dx).edges_m)
    _check_update(nu, z0[None], z0[None], wear[None], dx, edges)


def test_the_update_guard_is_per_band_and_ignores_uniform_wear() -> None:
    """A strong 120 mm line and a weak 40 mm one (1 % of it); wear of 10⁻⁴ of the weak line's
    amplitude per passage at 40 mm plus a uniform lowering. Per band: N_u = 400 changes the
    weak band by 4 % (accepted), N_u = 600 by 6 % (refused, naming the band and the N_u that
    would pass, which then passes). The uniform lowering, however large, changes nothing; nor
    does an offset of the whole profile."""
    x = np.arange(3000) * 2e-3
    strong = 10e-6 * np.sin(2 * np.pi * x / 0.12)
    weak = 0.1e-6 * np.sin(2 * np.pi * x / 0.04)
    z0 = strong + weak
    wear = 1e-4 * 0.1e-6 * np.sin(2 * np.pi * x / 0.04) + 1e-6  # + 1 µm uniform per passage
    _guard(400.0, z0, wear)
    _guard(400.0, z0 + 1e-3, wear)
    with pytest.raises(ConfigError, match=r"band at 40.\d mm by 6\.0%.*at most") as e:
        _guard(600.0, z0, wear)
    assert e.value.field == "run.passages_per_update"
    suggested = float(str(e.value).rsplit("at most ", 1)[1])
    _guard(suggested, z0, wear)
    # measured against the whole profile's rms the weak band's change would pass unnoticed
    assert 600.0 * 1e-4 * 0.1e-6 < 0.05 * np.sqrt(np.mean(z0**2))


def test_truncated_and_foreign_checkpoints_are_named(tmp_path: Path, passage: Passage) -> None:
    case = _case(passages=2)
    out = tmp_path / "r.nc"
    ckpt = checkpoint_path(out)
    ckpt.write_bytes(b"PK\x03\x04 not a zip")
    with pytest.raises(ConfigError, match="truncated or foreign checkpoint"):
        run_growth(case, out, resume=True, passage=passage)
    # a checkpoint of another case
    other = tmp_path / "o.nc"
    calls = {"n": 0}

    def stop(j: int, ic: int, outs: Any) -> None:
        calls["n"] += 1
        if calls["n"] == 1600:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_growth(_case(passages=2, passages_per_update=3), other, passage=passage, _on_step=stop)
    checkpoint_path(other).replace(ckpt)
    with pytest.raises(ConfigError, match="another case"):
        run_growth(case, out, resume=True, passage=passage)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    junk=st.binary(max_size=400),
    header=st.one_of(
        st.just("GOOD"),
        st.text(max_size=40),
        st.just("[1, 2]"),
        st.just('{"format": 3, "passages": "x"}'),
    ),
    cut=st.integers(min_value=0, max_value=3000),
)
def test_any_damaged_checkpoint_is_a_named_error(
    tmp_path_factory: pytest.TempPathFactory, junk: bytes, header: str, cut: int
) -> None:
    """Random bytes, a zip cut short, foreign headers, arrays of the wrong shape: a resume
    ends in a ConfigError naming the checkpoint, never a traceback of numpy or zipfile."""
    import io

    case = _case(passages=2)
    out = tmp_path_factory.mktemp("ck") / "r.nc"
    ckpt = checkpoint_path(out)
    if header == "GOOD":  # a header of this case: then the arrays' shapes are wrong
        from railcorr import __version__

        header = json.dumps(
            {
                "format": CHECKPOINT_FORMAT,
                "railcorr_version": __version__,
                "passages": 0,
                "identity_sha256": _identity(case),
            }
        )
    buf = io.BytesIO()
    np.savez(
        buf,
        header_json=np.array(header),
        case_toml=np.array(case.to_toml()),
        surfaces_z=np.zeros((2, 3, 4)),
        profiles=np.zeros((1, 2, 4)),
    )
    whole = buf.getvalue()
    for data in (junk, whole[:cut], whole):
        ckpt.write_bytes(data)
        with pytest.raises(ConfigError) as e:
            run_growth(case, out, resume=True)
        assert str(ckpt) in str(e.value)


def test_a_checkpoint_of_the_right_case_with_wrong_arrays_is_named(
    tmp_path: Path, passage: Passage
) -> None:
    """A real checkpoint whose arrays were damaged (a passage's wear cut short, NaN in a profile,
    the first passage's forces missing a step): each a ConfigError naming the array, before any
    passage runs — not a numpy traceback one passage later."""
    case = _case(passages=2)
    out = tmp_path / "r.nc"
    calls = {"n": 0}

    def stop(j: int, ic: int, outs: Any) -> None:
        calls["n"] += 1
        if calls["n"] == 1600:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_growth(case, out, passage=passage, _on_step=stop)
    ckpt = checkpoint_path(out)
    good = dict(np.load(ckpt))
    for name, damage in (
        ("wear", lambda a: a[:, :, :-1]),
        ("profiles", lambda a: np.where(np.arange(a.size).reshape(a.shape) == 5, np.nan, a)),
        ("first_forces", lambda a: a[..., :-1]),
    ):
        np.savez(ckpt, **{**good, name: damage(good[name])})
        with pytest.raises(ConfigError, match=rf"inconsistent checkpoint \({name}"):
            run_growth(case, out, resume=True, passage=passage, _on_step=_no_step)
    # and a run started over an interrupted one's checkpoint is refused, not overwritten
    np.savez(ckpt, **good)
    with pytest.raises(ConfigError, match="--resume"):
        run_growth(case, out, passage=passage)
    # resumed for the one passage it holds: the run file is written without another step
    done = run_growth(case, out, passages=1, resume=True, passage=passage, _on_step=_no_step)
    assert done.passages == 1 and done.case.run.passages == 1 and out.exists()


def _no_step(j: int, ic: int, outs: Any) -> None:
    raise AssertionError("no passage may run on a refused checkpoint")


def test_a_wear_grid_finer_than_the_contact_data_is_refused() -> None:
    doc = {k: dict(v) for k, v in BASE.items()}
    doc["rails"] = {"lateral_spacing_m": 1e-5}
    with pytest.raises(ConfigError, match=r"rails\.lateral_spacing_m"):
        Case.from_dict(doc)
    doc["rails"] = {"nodes_per_element": 8}
    with pytest.raises(ConfigError, match=r"rails\.nodes_per_element"):
        Case.from_dict(doc)


def test_run_and_report_commands(tmp_path: Path, capsys: Any) -> None:
    case_file = tmp_path / "case.toml"
    case_file.write_text(
        "[vehicle]\nwheelset = 'rigid'\nspeed_kmh = 100.0\n[track]\nn_bays = 5\n[contact]\n"
        "model = 'hertz-fastsim'\nelement_size_m = 2e-3\n[run]\nrun_in_m = 3.0\n"
        "passages_per_update = 10\n",
        encoding="utf-8",
    )
    out = tmp_path / "run.nc"
    assert (
        main(
            ["run", str(case_file), "--out", str(out), "--passages", "1", "--json", "--no-progress"]
        )
        == 0
    )
    s = json.loads(capsys.readouterr().out)
    assert set(s) == {"passages", "represented_passages", "wall_time_s", "rails", "corrugation"}
    assert s["passages"] == 1 and s["represented_passages"] == 10
    assert set(s["corrugation"][0]) == {"wavelength_m", "growth_rate", "wear_phase_deg"}
    ds = xr.load_dataset(out, engine="h5netcdf")
    assert ds["profile_m"].dims == ("passage", "rail", "x_m") and ds.sizes["passage"] == 2
    assert ds["wear_depth_m"].dims == ("simulated_passage", "rail", "x_m")
    assert list(ds["simulated_passage"].values) == [1]
    for name in (
        "growth_rate",
        "wear_ratio",
        "normal_force_ratio_N_m",
        "longitudinal_force_ratio_N_m",
    ):
        assert ds[name].dims == ("rail", "band"), name
    assert "band_centre_wavelength_m" in ds.coords and "band_centre_frequency_Hz" in ds.coords
    for attr in (
        "config_toml",
        "passages",
        "passages_per_update",
        "railcorr_version",
        "wall_time_s",
    ):
        assert attr in ds.attrs
    rep = tmp_path / "rep"
    assert main(["report", str(out), "--out", str(rep), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["corrugation"][0]["wavelength_m"] == pytest.approx(3.0 / 27)
    for name in (
        "wear_vs_irregularity.png",
        "wear_spectrum.png",
        "growth_rate.png",
        "wear_ratio.png",
        "force_ratio.png",
        "summary.md",
    ):
        assert (rep / name).stat().st_size > 300, name
    # rail 1 carries no corrugation (the default sinusoid is on both rails here): both JSON
    # outputs give each rail an entry with the same keys
    assert all(
        set(c) == {"wavelength_m", "growth_rate", "wear_phase_deg"} for c in summary["corrugation"]
    )


def test_the_commands_refuse_a_folder_as_output_before_any_work(
    tmp_path: Path, capsys: Any
) -> None:
    """`--out DIR` used to run every passage and then fail on a hidden temporary file's name."""
    case_file = tmp_path / "case.toml"
    case_file.write_text("[track]\nn_bays = 5\n", encoding="utf-8")
    (tmp_path / "dir").mkdir()
    for argv in (
        ["run", str(case_file), "--out", str(tmp_path / "dir")],
        ["passage", str(case_file), "--out", str(tmp_path / "dir")],
        ["passage", str(case_file), "--out", str(tmp_path / "p.nc"), "--plot", str(tmp_path)],
    ):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert "is a folder" in err and ("--out" in err or "--plot" in err), err
        assert ".tmp" not in err
    assert not (tmp_path / "p.nc").exists()


def test_a_short_run_in_is_said(tmp_path: Path, capsys: Any) -> None:
    """0.6 m of run-in on a 3 m lap: the recorded lap has not settled, and the user is told."""
    case_file = tmp_path / "case.toml"
    case_file.write_text(
        "[vehicle]\nwheelset = 'rigid'\n[track]\nn_bays = 5\n[contact]\nmodel = 'hertz-fastsim'\n"
        "element_size_m = 2e-3\n[run]\nrun_in_m = 0.6\n"
        "[irregularity]\nkind = 'sinusoid'\nwavelength_m = 0.11\namplitude_m = 10e-6\n",
        encoding="utf-8",
    )
    assert main(["passage", str(case_file), "--out", str(tmp_path / "p.nc"), "--no-progress"]) == 0
    assert "run.run_in_m = 0.6 m, may be too short" in capsys.readouterr().err


def test_a_changed_irregularity_file_is_another_run(tmp_path: Path) -> None:
    """The checkpoint's identity holds the irregularity file's content, not only its path."""
    from railcorr.surface import write_profile_csv

    x = [i * 2e-3 for i in range(1500)]
    write_profile_csv(tmp_path / "p.csv", x, [1e-5 * np.sin(2 * np.pi * v / 0.11) for v in x])
    doc = {k: dict(v) for k, v in BASE.items()}
    doc["irregularity"] = {"kind": "file", "path_rail0": str(tmp_path / "p.csv")}
    doc["run"] = {"run_in_m": 0.6, "passages": 2}
    case = Case.from_dict(doc)
    out = tmp_path / "r.nc"
    calls = {"n": 0}

    def stop(j: int, ic: int, outs: Any) -> None:
        calls["n"] += 1
        if calls["n"] == 1600:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_growth(case, out, _on_step=stop)
    write_profile_csv(tmp_path / "p.csv", x, [2e-5 * np.sin(2 * np.pi * v / 0.11) for v in x])
    with pytest.raises(ConfigError, match="another case"):
        run_growth(Case.from_dict(doc), out, resume=True)
