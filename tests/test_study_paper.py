"""The paper's study (railcorr.study.paper, ``railcorr study paper``; docs/paper.md)."""

from __future__ import annotations

import json
import math
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from railcorr.case import Case
from railcorr.errors import ConfigError
from railcorr.study import paper
from railcorr.study.mechanism import PARTS
from railcorr.study.paper import (
    MECHANISM_MODELS,
    SCAN_RANGES_KMH,
    SIMULATIONS,
    StudyPlan,
    dispatch_order,
    growth_speed_bands,
    paper_case,
    plan_runs,
    relative_cost,
    run_mechanism,
    run_screen,
    run_study,
)

ROOT = Path(__file__).resolve().parents[1]


def test_the_packaged_cases_are_the_examples() -> None:
    """``railcorr study paper`` runs the files a user reads in examples/paper/, byte for byte."""
    for name in SIMULATIONS.values():
        packaged = ROOT / "python" / "railcorr" / "data" / "paper" / name
        assert packaged.read_bytes() == (ROOT / "examples" / "paper" / name).read_bytes(), name


def test_the_paper_cases_are_table_4() -> None:
    bf, bb = paper_case("B-F"), paper_case("B-B")
    assert bf.vehicle.speed_kmh == 142.0 and bb.vehicle.speed_kmh == 198.0
    assert abs(bf.irregularity.wavelength_m - 0.110) < 1e-3
    assert abs(bb.irregularity.wavelength_m - 0.156) < 1e-3
    for c in (bf, bb, paper_case("ISO-142"), paper_case("ISO-198")):
        assert c.track.length_m == pytest.approx(36.0)
        assert c.contact.model == "kalker" and c.vehicle.wheelset == "flexible"
        assert tuple(c.rails.mean_creepage_x) == (0.002, -0.002)
    assert paper_case("ISO-198").irregularity.kind == "iso3095"
    with pytest.raises(ConfigError, match="B-F"):
        paper_case("B-X")


def _diff(a: dict[str, Any], b: dict[str, Any], prefix: str = "") -> set[str]:
    out: set[str] = set()
    for k in a.keys() | b.keys():
        x, y = a.get(k), b.get(k)
        if isinstance(x, dict) and isinstance(y, dict):
            out |= _diff(x, y, f"{prefix}{k}.")
        elif x != y:
            out.add(prefix + k)
    return out


def test_every_run_is_its_simulation_with_only_the_named_values_replaced() -> None:
    """A study is not a fit: each run differs from its paper case exactly in the keys it names."""
    runs = plan_runs(StudyPlan())
    names = [r.name for r in runs]
    assert len(names) == len(set(names))
    bases = {s: paper_case(s).to_dict() for s in SIMULATIONS}
    for r in runs:
        doc = r.case.to_dict()
        changed = _diff(bases[r.simulation], doc)
        assert changed <= set(r.values), (r.name, changed, r.values)
        for key, value in r.values.items():
            section, name = key.split(".")
            assert doc[section][name] == value, (r.name, key)
    scans = [r for r in runs if r.group == "scans" and r.simulation == "B-F"]
    lo, hi = SCAN_RANGES_KMH["B-F"]
    assert [r.case.vehicle.speed_kmh for r in scans] == [lo + i for i in range(int(hi - lo) + 1)]
    # the scans and the ensembles simulate one passage a speed or seed: the scans' crossing
    # points are the one-passage sensitivities; the ensembles' seed 1 is not the simulation
    by = {r.name: r for r in runs}
    assert all(r.case.run.passages == 1 for r in runs if r.group in ("scans", "ensembles"))
    assert by["scan-bf-142kmh"].point == "sens-bf-run.passages=1"
    assert by["scan-bb-198kmh"].point == "sens-bb-run.passages=1"
    assert by["ens-iso198-seed1"].point == "ens-iso198-seed1"
    assert by["sim-iso198"].case.run.passages == 2
    # with the simulations' two passages the ensemble's seed 1 is the simulation itself
    two_ens = {r.name: r for r in plan_runs(StudyPlan(ensemble_passages=2))}
    assert two_ens["ens-iso198-seed1"].point == "sim-iso198"
    # with the simulations' two passages the crossing points are the simulations
    two = {r.name: r for r in plan_runs(StudyPlan(scan_passages=2))}
    assert two["scan-bf-142kmh"].point == "sim-bf"
    assert two["scan-bb-198kmh"].point == "sim-bb"
    # the contrasts and sensitivities whose step is costly simulate one passage, and say so
    costly = {
        n
        for n, r in by.items()
        if r.group in ("contrasts", "sensitivities")
        and paper.step_factor(r.case) >= paper.COSTLY_STEP_FACTOR
    }
    assert costly == {
        f"{g}-{t}-{v}"
        for t in ("bf", "bb")
        for g, v in (
            ("contrast", "quasi-steady"),
            ("sens", "contact.element_size_m=0.00075"),
            ("sens", "contact.element_size_m=0.0005"),
        )
    }
    for n in costly:
        assert by[n].case.run.passages == 1 and by[n].values["run.passages"] == 1
        assert by[n].variant.endswith(" (1 passage)"), by[n].variant
    assert by["contrast-bf-rigid-wheelset"].case.run.passages == 2
    assert by["sens-bf-run.passages=4"].case.run.passages == 4
    assert by["sens-bb-run.passages=4"].variant == "run.passages = 4"
    # with the simulations' two passages they are the paper case's, under their plain names
    two_costly = {r.name: r for r in plan_runs(StudyPlan(costly_passages=2))}
    for n in costly:
        assert two_costly[n].case.run.passages == 2 and "run.passages" not in two_costly[n].values
        assert not two_costly[n].variant.endswith("passage)")


def test_a_plan_refuses_what_it_cannot_run() -> None:
    with pytest.raises(ConfigError, match=r"--only.*unknown group 'speed'"):
        StudyPlan(groups=("speed",))
    with pytest.raises(ConfigError, match="--scan-step-kmh"):
        StudyPlan(scan_step_kmh=0.0)
    with pytest.raises(ConfigError, match="--seeds"):
        StudyPlan(seeds=0)
    with pytest.raises(ConfigError, match="--scan-passages"):
        StudyPlan(scan_passages=0)
    with pytest.raises(ConfigError, match=r"--ensemble-passages.*1\.\.100.*True"):
        StudyPlan(ensemble_passages=True)
    with pytest.raises(ConfigError, match=r"--costly-passages.*1\.\.100.*0"):
        StudyPlan(costly_passages=0)


def test_points_are_dispatched_longest_first() -> None:
    # B-F as in Table 4: 2 passages of 36 m run-in + the 36 m lap at 1 mm = 144 000 Kalker steps
    bf = paper_case("B-F")
    assert relative_cost(bf) == pytest.approx(2 * 72_000)
    fine = paper._replaced(bf, {"contact.element_size_m": 0.5e-3, "run.step_m": 0.5e-3})
    assert relative_cost(fine) == pytest.approx(2 * 144_000 * 2.0**3.6)
    steady = paper._replaced(bf, {"contact.rolling": "steady"})
    assert relative_cost(steady) == pytest.approx(8 * relative_cost(bf))
    fastsim = paper._replaced(bf, {"contact.model": "hertz-fastsim"})
    assert relative_cost(fastsim) == pytest.approx(0.2 * relative_cost(bf))
    runs = plan_runs(StudyPlan())
    points = [(r.point, r.case) for r in runs if r.point == r.name]
    order = [name for name, _ in dispatch_order(points)]
    assert sorted(order) == sorted(name for name, _ in points)
    # the 0.5 mm meshes, then the quasi-steady contrasts, first; FASTSIM last
    assert {order[0], order[1]} == {
        "sens-bf-contact.element_size_m=0.0005",
        "sens-bb-contact.element_size_m=0.0005",
    }
    assert {order[2], order[3]} == {"contrast-bf-quasi-steady", "contrast-bb-quasi-steady"}
    assert "hertz-fastsim" in order[-1]
    # among points of equal cost the plan's order stays (the B-F scan before the B-B one)
    scans = [n for n in order if n.startswith("scan-")]
    assert scans == [n for n, _ in points if n.startswith("scan-")]


def test_growth_speed_bands_end_at_the_interpolated_zero_crossings() -> None:
    v = [125.0, 130.0, 135.0, 140.0, 145.0, 150.0]
    g = [-1.0, 1.0, 3.0, -1.0, math.nan, 2.0]
    # up through zero halfway 125-130, down at 135 + 5·3/4; the NaN splits; the end grows
    assert growth_speed_bands(v, g) == [(127.5, 138.75), (150.0, 150.0)]
    assert growth_speed_bands(v[::-1], g[::-1]) == [(127.5, 138.75), (150.0, 150.0)]
    assert growth_speed_bands(v, [-1.0] * 6) == []
    assert growth_speed_bands(v, [1.0] * 6) == [(125.0, 150.0)]


def _miniature(simulation: str) -> Case:
    """The paper case on a 3 m track with a rigid wheelset and Hertz/FASTSIM (seconds a run):
    the study's machinery, not its physics."""
    doc = Case.from_toml(ROOT / "examples" / "paper" / SIMULATIONS[simulation]).to_dict()
    doc["track"]["n_bays"] = 5
    doc["vehicle"]["wheelset"] = "rigid"
    doc["contact"]["model"] = "hertz-fastsim"
    doc["contact"]["element_size_m"] = 2e-3
    doc["run"].update(run_in_m=3.0, passages=1, passages_per_update=1)
    if doc["irregularity"]["kind"] == "iso3095":
        doc["irregularity"]["n_per_band"] = 10
        doc["contact"]["element_size_m"] = 1e-3  # the roughness's shortest band needs it
    return Case.from_dict(doc)


def test_the_study_runs_judges_and_writes_its_summary(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A shortened study end to end through ``railcorr study paper`` (the paper's cases on a
    3 m track, seconds a run): every summary field and figure written, and a resume redoes
    nothing."""
    from railcorr.cli import main

    monkeypatch.setattr(paper, "paper_case", _miniature)
    plan = StudyPlan(groups=("simulations",), seeds=1)
    args = ["study", "paper", "--out", str(tmp_path), "--only", "simulations", "--seeds", "1"]
    assert main([*args, "--workers", "1", "--no-progress"]) == 0
    doc = json.loads((tmp_path / "summary.json").read_text())
    assert set(doc) == {
        "railcorr_version",
        "plan",
        "findings",
        "runs",
        "scans",
        "mechanism",
        "screen",
        "notes",
    }
    res = run_study(tmp_path, None, plan=plan, resume=True, figures=False)
    figs = tmp_path / "figures"
    for tag in ("bf", "bb", "iso142", "iso198"):
        pngs = sorted(p.name for p in (figs / f"report-{tag}").glob("*.png"))
        assert pngs and all((figs / f"report-{tag}" / n).with_suffix(".svg").exists() for n in pngs)
    assert [f["finding"] for f in doc["findings"]] == [1, 2, 3, 4, 5, 6]
    assert {f["verdict"] for f in doc["findings"]} <= {"reproduced", "differs"}
    rows = {r["name"]: r for r in doc["runs"]}
    assert set(rows) == {"sim-bf", "sim-bb", "sim-iso142", "sim-iso198"}
    assert all(r["status"] == "ok" for r in rows.values())
    # the summary's numbers are the run files' own
    from railcorr.growth import GrowthResult

    corr = GrowthResult.load(rows["sim-bf"]["run_file"]).corrugation()
    assert corr is not None
    assert rows["sim-bf"]["corrugation"][0]["growth_rate"] == corr[0]["growth_rate"]
    f1 = doc["findings"][0]
    lo = f1["numbers"]["low_rail"]
    assert f1["verdict"] == ("reproduced" if f1["numbers"]["signs_as_paper"] else "differs")
    assert lo["growth_rate"] == corr[0]["growth_rate"]
    md = (tmp_path / "summary.md").read_text()
    assert "| 1 |" in md and "sim-bf" in md
    assert any("reduced plan" in n for n in res.notes)
    assert (tmp_path / "figures" / "report-bf").is_dir()
    # resume reuses every finished run (no point is recomputed)
    stamps = {n: Path(r["run_file"]).stat().st_mtime_ns for n, r in rows.items()}
    again = run_study(tmp_path, None, plan=plan, resume=True, figures=False)
    assert {r["name"]: Path(r["run_file"]).stat().st_mtime_ns for r in again.rows} == stamps
    assert again.to_dict()["runs"] == doc["runs"]
    # collect: a larger plan summarised from what is finished, nothing new run
    files = sorted((tmp_path / "points").iterdir())
    part = run_study(
        tmp_path,
        None,
        plan=StudyPlan(groups=("simulations", "scans")),
        collect=True,
        figures=False,
    )
    assert sorted((tmp_path / "points").iterdir()) == files
    status = {r["name"]: r["status"] for r in part.rows}
    assert status["sim-bf"] == "ok" and status["scan-bf-142kmh"] == "ok"  # the same point
    assert status["scan-bf-125kmh"] == "not run"
    assert any("collected only" in n for n in part.notes)
    assert "not run" in (tmp_path / "summary.md").read_text()


@pytest.mark.slow
def test_the_study_mechanism_group(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The mechanism of each crossing under both contact models (four Python-loop passages):
    its parts sum to W, and a resumed study reads it back."""
    monkeypatch.setattr(paper, "paper_case", _miniature)
    out = run_mechanism(tmp_path)
    assert set(out) == {f"{s}, {m}" for s in ("B-F", "B-B") for m in MECHANISM_MODELS}
    for m in out.values():
        for rm in m["rails"]:
            total = complex(rm["total"]["re"], rm["total"]["im"])
            parts = sum(complex(rm[p]["re"], rm[p]["im"]) for p in PARTS)
            assert abs(parts - total) < 1e-9 * abs(total)
    assert (tmp_path / "b-f-kalker.png").exists() and (tmp_path / "b-f-kalker.svg").exists()
    assert run_mechanism(tmp_path, resume=True) == out


def test_the_command_collects_and_refuses_by_flag(tmp_path: Path, capsys: Any) -> None:
    """``railcorr study paper``: --collect on a fresh folder runs nothing and says so in its
    summary; a bad group is refused naming --only (exit 2)."""
    from railcorr.cli import main

    out = tmp_path / "study"
    assert (
        main(
            [
                "study",
                "paper",
                "--out",
                str(out),
                "--collect",
                "--only",
                "simulations",
                "--no-progress",
                "--json",
                "--costly-passages",
                "2",
            ]
        )
        == 0
    )
    doc = json.loads(capsys.readouterr().out)
    assert doc["plan"]["costly_passages"] == 2
    assert {r["status"] for r in doc["runs"]} == {"not run"}
    assert doc["findings"] == [] and any("finding 1 not judged" in n for n in doc["notes"])
    assert not (out / "points").exists() or not any((out / "points").iterdir())
    assert main(["study", "paper", "--out", str(out), "--only", "speeds"]) == 2
    assert "--only" in capsys.readouterr().err
    assert main(["study", "paper", "--out", str(out), "--costly-passages", "0"]) == 2
    assert "--costly-passages" in capsys.readouterr().err


@pytest.mark.slow
def test_the_screen_witness_at_the_corrugation_band(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The linear screen through each crossing's scan range, read at the corrugation's band:
    the numbers are the SCREEN file's own, and a resumed study reads the file back."""
    from railcorr.screening.results import ScreenResult

    monkeypatch.setattr(paper, "paper_case", _miniature)
    monkeypatch.setattr(paper, "SCAN_RANGES_KMH", {"B-F": (140.0, 144.0), "B-B": (196.0, 200.0)})
    out = run_screen(tmp_path, step_kmh=2.0)
    assert set(out) == {"B-F", "B-B"}
    for sim, sc in out.items():
        assert sc["speed_kmh"] == [140.0, 142.0, 144.0] if sim == "B-F" else [196.0, 198.0, 200.0]
        res = ScreenResult.load(sc["screen_file"])
        i = int(np.argmin(np.abs(res.band_centre_m - sc["band_centre_wavelength_m"])))
        lam = _miniature(sim).irregularity.wavelength_m
        assert abs(np.log(res.band_centre_m[i] / lam)) < np.log(2.0) / 48 + 1e-9
        for rr in sc["rails"]:
            assert rr["growth_rate"] == res.growth_rate[:, rr["rail"], i].tolist()
            grows = [v for v, g in zip(sc["speed_kmh"], rr["growth_rate"], strict=True) if g > 0]
            assert bool(grows) == bool(rr["growth_speed_bands_kmh"])
    again = run_screen(tmp_path, step_kmh=2.0, resume=True)  # read back from the files
    for sim, sc in out.items():
        for a, b in zip(sc["rails"], again[sim]["rails"], strict=True):
            np.testing.assert_allclose(a["growth_rate"], b["growth_rate"], rtol=1e-6)
            np.testing.assert_allclose(a["wear_phase_deg"], b["wear_phase_deg"], atol=1e-4)


@pytest.mark.slow
def test_the_bf_case_in_full_gives_the_signs_docs_paper_reports(tmp_path: Path) -> None:
    """The paper's B-F case as shipped (36 m, flexible, Kalker, 2 passages × 100): both rails'
    110 mm corrugation decays at 142 km/h (docs/paper.md, finding 1), the low rail's wear out
    of phase (+69° there), the high rail's towards the crests (−56°)."""
    from railcorr.growth import run_growth

    res = run_growth(paper_case("B-F"), tmp_path / "bf.nc")
    corr = res.corrugation()
    assert corr is not None
    low, high = corr
    assert low["growth_rate"] < 0 and high["growth_rate"] < 0
    assert 45.0 < low["wear_phase_deg"] < 90.0
    assert -90.0 < high["wear_phase_deg"] < -45.0


class _RecordingPool(ThreadPoolExecutor):
    """One worker thread; records what is submitted, and fails the B-F screen as a lost worker
    would (the future raises)."""

    def __init__(self) -> None:
        super().__init__(max_workers=1)
        self.calls: list[str] = []

    def submit(self, fn: Any, /, *args: Any, **kwargs: Any) -> Future[Any]:
        from railcorr.sweep.worker import run_one_thread

        task, task_args = (args[0], args[1:]) if fn is run_one_thread else (fn, args)
        self.calls.append(task.__name__)
        if task is paper.run_screen_one and task_args[0] == "B-F":
            lost: Future[Any] = Future()
            lost.set_exception(RuntimeError("worker lost"))
            return lost
        return super().submit(fn, *args, **kwargs)


def test_the_screen_runs_on_the_executor_beside_the_points(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: Any
) -> None:
    """The side tasks (here the screen) are submitted to the study's executor before the
    points, so that they run beside them; one that fails there runs again in this process, and
    the summary holds both crossings' screens as their files say."""
    monkeypatch.setattr(paper, "paper_case", _miniature)
    monkeypatch.setattr(paper, "SCAN_RANGES_KMH", {"B-F": (140.0, 144.0), "B-B": (196.0, 200.0)})
    plan = StudyPlan(groups=("simulations", "screen"), seeds=1, scan_step_kmh=2.0)
    with _RecordingPool() as pool:
        res = run_study(tmp_path, pool, plan=plan, figures=False)
    assert pool.calls == ["run_screen_one"] * 2 + ["run_point"] * 4
    assert "run_screen_one('B-F'" in capsys.readouterr().err  # rerun here, said so
    assert all(r["status"] == "ok" for r in res.rows)
    assert res.screen == run_screen(tmp_path / "screen", step_kmh=2.0, resume=True)
    assert set(res.screen) == {"B-F", "B-B"}
    # resume: the side tasks that are done are not submitted again
    assert paper.side_tasks(plan, tmp_path, resume=True) == []
    assert len(paper.side_tasks(plan, tmp_path)) == 2
    # a screen of another scan step is stale, not done: a resume with 1 km/h redoes both
    finer = StudyPlan(groups=("simulations", "screen"), seeds=1, scan_step_kmh=1.0)
    assert [a[0] for _, a in paper.side_tasks(finer, tmp_path, resume=True)] == ["B-F", "B-B"]
