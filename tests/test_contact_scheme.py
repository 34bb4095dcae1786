"""The transport scheme of the transient tangential step (eq 8; docs/contact-kernel.md,
"Transport scheme"): both solvers and the Python face take it, agree step by step for each
scheme, start from rest alike, keep and clear their history, refuse bad names and histories by
name; the compiled passage loop's Kalker wheel rolls with its stepper's scheme."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from railcorr import _core
from railcorr import contact as rc
from railcorr.case import Case
from railcorr.contact.settings import ContactSettings
from railcorr.errors import ConfigError
from railcorr.interaction import Passage, initial_surfaces

MAT = rc.Material(210e9, 0.3)
PAPER = rc.Geometry(curvature_radius_x_m=0.5, curvature_radius_y_m=0.3)
KW = {"creepage_x": 0.0015, "creepage_y": 0.0005, "spin_per_m": 0.3}


def _mesh(elements_per_a: float = 4.0) -> rc.ContactMesh:
    hz = rc.hertz_for(PAPER, MAT, normal_force_N=100e3)
    l = min(hz.semi_axis_x_m, hz.semi_axis_y_m) / elements_per_a
    return rc.ContactMesh(rc.PotentialArea.from_hertz(l, hz, 1.15), MAT)


def _h(mesh: rc.ContactMesh, s: int) -> Any:
    base = mesh.undeformed_distance(PAPER)
    return base + 8e-6 * np.sin(2 * np.pi * (mesh.x + s * mesh.element_size_m) / 0.04)


@pytest.mark.parametrize("scheme", rc.SCHEMES)
def test_both_solvers_and_the_chained_solves_agree_for_each_scheme(scheme: str) -> None:
    """Over a corrugated rail with ξ, η and spin: the active-set stepper (its own history), the
    iterative TransientRolling (the history handed to the kernel) and solve_tangential chained
    through ``previous=`` (the results' ``history``) give the same steps to the tolerance."""
    mesh = _mesh()
    a = rc.TransientRolling(mesh, friction=0.3, tol=1e-9, solver="active-set", scheme=scheme)
    b = rc.TransientRolling(mesh, friction=0.3, tol=1e-9, solver="iterative", scheme=scheme)
    assert a.scheme == b.scheme == scheme
    prev: rc.TangentialResult | None = None
    for s in range(1, 15):
        h = _h(mesh, s)
        sa = a.step(h, normal_force_N=100e3, **KW)
        sb = b.step(h, normal_force_N=100e3, **KW)
        n = rc.solve_normal(mesh, h, normal_force_N=100e3, tol=1e-10)
        t = rc.solve_tangential(mesh, n, friction=0.3, previous=prev, scheme=scheme, tol=1e-9, **KW)
        bound = 0.3 * n.max_pressure_Pa
        for other in (sb.tangential, t):
            dt = np.hypot(
                sa.tangential.traction_x_Pa - other.traction_x_Pa,
                sa.tangential.traction_y_Pa - other.traction_y_Pa,
            ).max()
            assert dt < 3e-8 * bound, (s, dt / bound)
            ds = np.abs(sa.tangential.slip_x_m - other.slip_x_m).max()
            assert ds < 1e-6 * np.abs(other.slip_x_m).max() + 1e-15, s
        # the results carry the earlier steps a continuation needs (at most BDF3's two older)
        assert len(t.history) == min(s - 1, 2)
        prev = t
    assert a.solver_stats["tangential_fallbacks"] == 0


def test_the_schemes_differ_after_the_first_step_and_not_on_it() -> None:
    """The order ramps up from rest: the first step is BDF1 (the paper's) for every scheme; from
    the second on the paper's differs from BDF2, from the third on BDF3 from both (by far more than
    the tolerance)."""
    mesh = _mesh()
    h = mesh.undeformed_distance(PAPER)
    rolls = {s: rc.TransientRolling(mesh, friction=0.3, tol=1e-10, scheme=s) for s in rc.SCHEMES}
    first = {s: r.step(h, normal_force_N=100e3, **KW).tangential for s, r in rolls.items()}
    for s in ("bdf2", "bdf3"):
        np.testing.assert_array_equal(first[s].traction_x_Pa, first["paper"].traction_x_Pa)
    fx = {s: r.step(h, normal_force_N=100e3, **KW).tangential.force_x_N for s, r in rolls.items()}
    # (the second step is BDF2 for bdf2 and bdf3 alike)
    assert fx["bdf3"] == fx["bdf2"]
    assert abs(fx["bdf3"] - fx["paper"]) > 1e-3 * abs(fx["paper"]), fx
    fx = {s: r.step(h, normal_force_N=100e3, **KW).tangential.force_x_N for s, r in rolls.items()}
    assert abs(fx["bdf3"] - fx["bdf2"]) > 1e-4 * abs(fx["paper"]), fx


@pytest.mark.parametrize("solver", ["active-set", "iterative"])
def test_reset_clears_the_history(solver: str) -> None:
    mesh = _mesh()
    roll = rc.TransientRolling(mesh, friction=0.3, tol=1e-10, solver=solver, scheme="bdf3")
    for s in range(4):
        roll.step(_h(mesh, s), normal_force_N=100e3, **KW)
    roll.reset()
    fresh = rc.TransientRolling(mesh, friction=0.3, tol=1e-10, solver=solver, scheme="bdf3")
    for s in range(3):
        x = roll.step(_h(mesh, s), normal_force_N=100e3, **KW).tangential
        y = fresh.step(_h(mesh, s), normal_force_N=100e3, **KW).tangential
        np.testing.assert_array_equal(x.traction_x_Pa, y.traction_x_Pa)
    assert roll.scheme == "bdf3"


def test_bad_schemes_and_histories_are_named_errors() -> None:
    mesh = _mesh()
    n = rc.solve_normal(mesh, mesh.undeformed_distance(PAPER), normal_force_N=100e3)
    for bad in ("BDF3", "bdf4", 3, None):
        with pytest.raises(ConfigError) as err:
            rc.solve_tangential(mesh, n, friction=0.3, scheme=bad)  # type: ignore[arg-type]
        assert err.value.field == "scheme"
        with pytest.raises(ConfigError) as err:
            rc.TransientRolling(mesh, friction=0.3, scheme=bad)  # type: ignore[arg-type]
        assert err.value.field == "scheme"
    with pytest.raises(ConfigError) as err:
        _core.TransientStepper(mesh.kernel, scheme="euler")
    assert err.value.field == "scheme"
    k, p = mesh.kernel, n.pressure_Pa
    z = np.zeros(mesh.n_nodes)
    kw: dict[str, Any] = {"creepage_x": 0.001, "creepage_y": 0.0, "spin_per_m": 0.0}
    cases: list[tuple[dict[str, Any], str]] = [
        ({"older_tx": [z], "older_ty": [z]}, "older_tx"),  # without the previous step
        ({"previous_tx": z, "previous_ty": z, "older_tx": [z]}, "older_ty"),
        ({"previous_tx": z, "previous_ty": z, "older_tx": [z, z], "older_ty": [z]}, "older_ty"),
        (
            {"previous_tx": z, "previous_ty": z, "older_tx": [z, z, z], "older_ty": [z, z, z]},
            "older_tx",
        ),
        (
            {"previous_tx": z, "previous_ty": z, "older_tx": [z, z[:3]], "older_ty": [z, z]},
            "older_tx[1]",
        ),
        ({"scheme": "Paper"}, "scheme"),
    ]
    for extra, field in cases:
        with pytest.raises(ConfigError) as err:
            k.solve_tangential(p, friction=0.3, **kw, **extra)
        assert err.value.field == field, (extra.keys(), err.value)


def _kalker_case(scheme: str) -> Case:
    return Case.from_dict(
        {
            "vehicle": {"wheelset": "rigid", "speed_kmh": 100.0},
            "track": {"n_bays": 2},
            "contact": {"model": "kalker", "element_size_m": 2e-3, "scheme": scheme},
            "run": {"run_in_m": 0.6},
            "irregularity": {"kind": "sinusoid", "wavelength_m": 0.11, "amplitude_m": 10e-6},
        }
    )


@pytest.mark.parametrize("scheme", ["paper", "bdf2"])
def test_the_compiled_kalker_wheel_rolls_with_its_steppers_scheme(scheme: str) -> None:
    """The compiled loop's Kalker wheel (rust/interaction/kalker.rs) drives the stepper handed
    over after the Python pre-roll, with that stepper's history and scheme: the creep forces of
    both engines agree to round-off for each scheme (the wear is left out here: its mapping is
    being reworked on the interaction side), and differ between the schemes."""
    case = _kalker_case(scheme)
    passage = Passage(case)
    assert all(w.rolling.scheme == scheme for w in passage.wheels)
    surfaces = initial_surfaces(case)
    ref = passage.run(surfaces, engine="python", wear=False)
    got = passage.run(surfaces, engine="compiled", threads=False, wear=False)
    for name, of in (("normal_force_N",) * 2, ("force_x_N",) * 2, ("force_y_N", "force_x_N")):
        scale = float(np.max(np.abs(ref[of])))
        assert float(np.max(np.abs(ref[name] - got[name]))) < 1e-9 * scale, name
    other = Passage(_kalker_case("bdf3")).run(surfaces, engine="compiled", wear=False)
    fx, fo = np.abs(got["force_x_N"]).mean(), np.abs(other["force_x_N"]).mean()
    assert abs(fx / fo - 1.0) > 1e-3, (fx, fo)


def test_a_stepper_of_another_scheme_is_refused_by_the_compiled_loop() -> None:
    passage = Passage(_kalker_case("bdf3"))
    passage.wheels[0].rolling.scheme = "paper"  # its stepper stays BDF3
    with pytest.raises(ConfigError) as err:
        passage.run(initial_surfaces(passage.case), engine="compiled", wear=False)
    assert err.value.field == "scheme"


def test_quasi_steady_rolling_is_steady_rolling_for_each_steps_own_pressure() -> None:
    """``rolling="steady"`` (the quasi-steady contrast): each step of both solvers is the steady
    solution for that step's pressure, solved from rest (the warm start changes only the cost),
    and differs from the transient step on the same corrugated rail (the non-steady term is
    not small there: the test fails if the mode were ignored)."""
    mesh = _mesh()
    a = rc.TransientRolling(mesh, friction=0.3, tol=1e-9, solver="active-set", rolling="steady")
    b = rc.TransientRolling(mesh, friction=0.3, tol=1e-9, solver="iterative", rolling="steady")
    c = rc.TransientRolling(mesh, friction=0.3, tol=1e-9, solver="active-set")
    assert a.rolling == b.rolling == "steady" and c.rolling == "transient"
    assert a._stepper is not None and a._stepper.rolling == "steady"
    apart = 0.0
    for s in range(1, 10):
        h = _h(mesh, s)
        sa, sb, sc = (r.step(h, normal_force_N=100e3, **KW) for r in (a, b, c))
        n = rc.solve_normal(mesh, h, normal_force_N=100e3, tol=1e-10)
        cold = rc.solve_tangential(mesh, n, friction=0.3, steady=True, tol=1e-9, **KW)
        bound = 0.3 * n.max_pressure_Pa
        for other in (sb.tangential, cold):
            dt = np.hypot(
                sa.tangential.traction_x_Pa - other.traction_x_Pa,
                sa.tangential.traction_y_Pa - other.traction_y_Pa,
            ).max()
            assert dt < 1e-6 * bound, (s, dt / bound)
            assert sa.tangential.force_x_N == pytest.approx(other.force_x_N, rel=1e-6)
        apart = max(apart, abs(sc.tangential.force_x_N / sa.tangential.force_x_N - 1.0))
    assert apart > 0.01, apart


def test_quasi_steady_rolling_is_named_and_checked() -> None:
    mesh = _mesh()
    with pytest.raises(ConfigError, match="rolling"):
        rc.TransientRolling(mesh, friction=0.3, rolling="quasi")
    with pytest.raises(ConfigError, match="rolling"):
        _core.TransientStepper(mesh.kernel, rolling="quasi")
    assert ContactSettings(rolling="steady").rolling == "steady"
    with pytest.raises(ConfigError) as e:
        ContactSettings(model="hertz-fastsim", rolling="steady")
    assert e.value.field == "contact.rolling"
    with pytest.raises(ConfigError) as e:
        Case.from_dict({"contact": {"rolling": "steady-ish"}})
    assert e.value.field == "contact.rolling" and "steady-ish" in str(e.value)
