"""The compiled passage loop (``engine="compiled"``, rust/interaction) against the Python loop.

The Python loop of ``Passage.run`` is the specification: both engines start from the same
static equilibrium and step the same equations (the compiled loop by blocks in another basis,
tests/test_track_blocks.py), so every recorded history and the wear
must agree to round-off (measured ~1e-13 of the variables' scale; bar 1e-9), and the two-thread
variant must give the serial one's numbers bit for bit (the same arithmetic, another thread).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from railcorr import _core
from railcorr.case import Case
from railcorr.errors import ConfigError, RailcorrError
from railcorr.interaction import Passage, PassageResult, initial_surfaces
from railcorr.wheelset import WheelsetConfig, build_wheelset

SHORT: dict[str, Any] = {
    "vehicle": {"wheelset": "rigid", "speed_kmh": 100.0},
    "track": {"n_bays": 5},
    "contact": {"model": "hertz-fastsim", "element_size_m": 2e-3},
    "run": {"run_in_m": 3.0},
    # different on the two rails: the wheelset rolls, the rails' records differ
    "irregularity": {
        "kind": "sinusoid",
        "wavelength_m": 0.1,
        "amplitude_m": 10e-6,
        "same_on_both_rails": False,
    },
}
COARSE_WHEELSET = {
    "max_harmonic": 2,
    "mesh_size_m": 0.04,
    "corner_mesh_size_m": 0.01,
    "max_frequency_Hz": 1500.0,
}
#: The scale a variable's difference is measured against: its own largest value, or for the
#: lateral ones (zero to round-off on a symmetric wheelset) the longitudinal counterpart's.
SCALE = {"force_y_N": "force_x_N", "creepage_y": "creepage_x"}
#: Round-off bar for the engines' agreement (measured ~1e-13).
BAR = 1e-9


def _case(**sections: dict[str, Any]) -> Case:
    doc = {k: dict(v) for k, v in SHORT.items()}
    for name, table in sections.items():
        doc[name] = {**doc.get(name, {}), **table}
    return Case.from_dict(doc)


def _differences(a: PassageResult, b: PassageResult) -> dict[str, float]:
    out = {}
    for name, x in a.data.items():
        ref = a.data[SCALE.get(name, name)]
        scale = float(np.max(np.abs(ref))) or 1.0
        out[name] = float(np.max(np.abs(x - b.data[name]))) / scale
    assert a.wear_depth_m is not None and b.wear_depth_m is not None
    out["wear_depth_m"] = float(np.max(np.abs(a.wear_depth_m - b.wear_depth_m))) / float(
        np.max(a.wear_depth_m)
    )
    return out


def _compare(case: Case, **kw: Any) -> dict[str, float]:
    passage = Passage(case, **kw)
    surfaces = initial_surfaces(case)
    ref = passage.run(surfaces, engine="python")
    serial = passage.run(surfaces, engine="compiled", threads=False)
    threaded = passage.run(surfaces, engine="compiled", threads=True)
    diffs = _differences(ref, serial)
    assert max(diffs.values()) < BAR, diffs
    assert float(np.max(ref.wear_depth_m)) > 0.0  # type: ignore[arg-type]
    assert serial.contact_loss_steps == ref.contact_loss_steps
    assert serial.loop_residual_m == pytest.approx(ref.loop_residual_m, rel=1e-6)
    assert serial.lap_periodicity == pytest.approx(ref.lap_periodicity, rel=1e-9)
    np.testing.assert_array_equal(serial.position_m, ref.position_m)
    assert serial.static_normal_force_N == ref.static_normal_force_N
    for name in ref.data:
        np.testing.assert_array_equal(threaded.data[name], serial.data[name], err_msg=name)
    np.testing.assert_array_equal(threaded.wear_depth_m, serial.wear_depth_m)  # type: ignore[arg-type]
    assert set(serial.timings_s) == {"contact", "track", "wheelset", "wear", "rest"}
    return diffs


@pytest.fixture(scope="module")
def coarse_wheelset() -> Any:
    return build_wheelset(WheelsetConfig.from_dict(COARSE_WHEELSET))


@pytest.mark.parametrize("correction", [True, False])
def test_hertz_fastsim_rigid_wheelset_both_engines_agree(correction: bool) -> None:
    _compare(_case(track={"rail_static_correction": correction}))


@pytest.mark.parametrize("correction", [True, False])
def test_hertz_fastsim_flexible_wheelset_both_engines_agree(
    correction: bool, coarse_wheelset: Any
) -> None:
    case = _case(
        vehicle={"wheelset": "flexible"},
        track={"rail_static_correction": correction},
        rails={"mean_creepage_y": [0.001, -0.0005], "spin_per_m": [0.05, -0.1]},
    )
    diffs = _compare(case, wheelset=coarse_wheelset)
    assert diffs["creepage_y"] < BAR


def test_loss_of_contact_is_counted_alike() -> None:
    """A 200 µm, 50 mm sinusoid at 150 km/h lifts the wheels (docs/interaction.md: ~40 steps):
    FASTSIM's no-contact steps and the loss count on the recorded lap."""
    case = _case(
        vehicle={"speed_kmh": 150.0},
        contact={"margin": 2.0},
        irregularity={"kind": "sinusoid", "wavelength_m": 0.05, "amplitude_m": 200e-6},
    )
    passage = Passage(case)
    surfaces = initial_surfaces(case)
    ref = passage.run(surfaces, engine="python")
    assert max(ref.contact_loss_steps) > 0
    got = passage.run(surfaces, engine="compiled")
    assert got.contact_loss_steps == ref.contact_loss_steps
    assert max(_differences(ref, got).values()) < BAR


def test_a_deep_irregularity_fails_alike_or_not_at_all() -> None:
    """The same case on the FASTSIM grid sized for the static load: where the Python loop
    refuses a patch that outgrows its grid, the compiled one raises the same error, with the
    same step and position; where it does not, both runs agree."""
    case = _case(
        vehicle={"speed_kmh": 150.0},
        irregularity={"kind": "sinusoid", "wavelength_m": 0.05, "amplitude_m": 200e-6},
    )
    passage = Passage(case)
    surfaces = initial_surfaces(case)
    try:
        ref = passage.run(surfaces, engine="python")
    except RailcorrError as exc:
        with pytest.raises(type(exc)) as got:
            passage.run(surfaces, engine="compiled")
        assert str(got.value) == str(exc)
        assert getattr(got.value, "field", None) == getattr(exc, "field", None)
    else:
        assert max(_differences(ref, passage.run(surfaces, engine="compiled")).values()) < BAR


@pytest.mark.parametrize("wheelset", ["rigid", "flexible"])
def test_kalker_both_engines_agree(wheelset: str, coarse_wheelset: Any) -> None:
    case = _case(
        vehicle={"wheelset": wheelset},
        contact={"model": "kalker", "element_size_m": 2e-3},
        track={"n_bays": 2},
        run={"run_in_m": 0.6},
    )
    kw = {"wheelset": coarse_wheelset} if wheelset == "flexible" else {}
    _compare(case, **kw)


def test_a_failed_compiled_step_names_the_step_and_the_position() -> None:
    """The potential area overrun by a deep irregularity: the same named error as the Python
    loop's, with the step and the position."""
    case = _case(
        contact={"model": "kalker", "element_size_m": 2e-3, "margin": 1.0},
        irregularity={"kind": "sinusoid", "wavelength_m": 0.3, "amplitude_m": 120e-6},
    )
    passage = Passage(case)
    surfaces = initial_surfaces(case)
    with pytest.raises(RailcorrError) as ref:
        passage.run(surfaces, engine="python")
    with pytest.raises(type(ref.value), match=r"step \d+ \(x = \d+\.\d{4} m, rail [01]\)") as got:
        passage.run(surfaces, engine="compiled")
    assert str(got.value) == str(ref.value)


def test_engine_names_and_bad_setups_are_named_errors() -> None:
    case = _case()
    passage = Passage(case)
    with pytest.raises(ConfigError, match="engine"):
        passage.run(initial_surfaces(case), engine="rust")
    with pytest.raises(ConfigError, match="track_sizes"):
        _core.PassageLoop({"dt_s": 1e-4}, [])
    # blocks of 2 + 1 coordinates need 3·(4 + 1) entries of P and 4 + 1 of S⁻¹
    bad = {"dt_s": 1e-4, "track_sizes": np.array([2, 1]), "track_P": np.zeros(14)}
    with pytest.raises(ConfigError, match=r"track_P.*15 entries of P"):
        _core.PassageLoop({**bad, "track_S_inv": np.zeros(5)}, [])


def test_a_hook_per_step_sees_the_python_loops_outcomes() -> None:
    """``on_step(j, ic, outcomes)`` after every recorded step: the compiled loop hands the same
    outcomes (forces, wear at the contact's points) as the Python one, and a hook leaves the
    numbers bit for bit as without it (a growth run killed by its hook resumes to the same bits)."""
    case = _case()
    passage = Passage(case)
    surfaces = initial_surfaces(case)
    seen: dict[str, list[Any]] = {"python": [], "compiled": []}
    runs = {}
    for engine in seen:

        def hook(j: int, ic: int, outs: Any, engine: str = engine) -> None:
            seen[engine].append((j, ic, outs[0].normal_force_N, outs[1].wear_m.copy()))

        runs[engine] = passage.run(surfaces, engine=engine, on_step=hook)
    assert [s[:2] for s in seen["compiled"]] == [s[:2] for s in seen["python"]]
    assert [s[0] for s in seen["compiled"]] == list(range(passage.n_lap))
    for a, b in zip(seen["python"], seen["compiled"], strict=True):
        assert b[2] == pytest.approx(a[2], rel=BAR)
        assert b[3].shape == a[3].shape
        np.testing.assert_allclose(b[3], a[3], rtol=0, atol=BAR * float(np.max(a[3]) or 1.0))
    plain = passage.run(surfaces)
    for name in plain.data:
        np.testing.assert_array_equal(runs["compiled"].data[name], plain.data[name])
    np.testing.assert_array_equal(runs["compiled"].wear_depth_m, plain.wear_depth_m)  # type: ignore[arg-type]


def test_kalker_quasi_steady_both_engines_agree_and_differ_from_non_steady() -> None:
    """``contact.rolling = "steady"`` (the quasi-steady contrast of docs/paper.md) runs alike in
    both loops (the stepper carries the mode), and its creep force over the corrugation is not
    the non-steady one's."""
    kalker = {"model": "kalker", "element_size_m": 2e-3}
    short = {"track": {"n_bays": 2}, "run": {"run_in_m": 0.6}}
    steady = _case(contact={**kalker, "rolling": "steady"}, **short)
    _compare(steady)
    a = Passage(steady).run(initial_surfaces(steady))
    transient = _case(contact=kalker, **short)
    b = Passage(transient).run(initial_surfaces(transient))
    fa, fb = a.data["force_x_N"], b.data["force_x_N"]
    assert np.max(np.abs(fa - fb)) > 1e-3 * np.max(np.abs(fb))
