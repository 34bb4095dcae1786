"""The stepper's modes through the Python face (rust/contact/stepper; docs/contact-kernel.md,
"The stepper's Krylov mode"): chosen by the area's size, forced by name, refused by name when
unknown; a mid-size area starts in Krylov mode and hands over to active sets once warm, with
every step equal to the Krylov mode's to the tolerance."""

from __future__ import annotations

import math

import numpy as np
import pytest

from railcorr import _core
from railcorr import contact as rc
from railcorr.errors import ConfigError

MAT = rc.Material(210e9, 0.3)
PAPER = rc.Geometry(curvature_radius_x_m=0.5, curvature_radius_y_m=0.3)
ROLL = {"creepage_x": 0.002, "creepage_y": 0.0, "spin_per_m": 0.0, "friction": 0.35}
TOL = 1e-8


def _mesh(elements_per_a: float) -> rc.ContactMesh:
    hz = rc.hertz_for(PAPER, MAT, normal_force_N=100e3)
    l = min(hz.semi_axis_x_m, hz.semi_axis_y_m) / elements_per_a
    return rc.ContactMesh(rc.PotentialArea.from_hertz(l, hz, 1.15), MAT)


def test_the_mode_is_chosen_by_size_forced_by_name_and_refused_by_name() -> None:
    small, mid = _mesh(8.0), _mesh(12.0)
    assert small.n_nodes < 1000 <= mid.n_nodes < 3000
    assert _core.TransientStepper(small.kernel).mode == "active-set"
    assert _core.TransientStepper(small.kernel).handover_steps is None
    auto = _core.TransientStepper(mid.kernel)
    assert auto.mode == "krylov"
    # three half-lengths of the potential area, in elements
    assert auto.handover_steps == math.ceil(3.0 * mid.area.half_length_m / mid.element_size_m)
    for name in ("active-set", "krylov"):
        forced = _core.TransientStepper(mid.kernel, mode=name)
        assert (forced.mode, forced.handover_steps) == (name, None)
    with pytest.raises(ConfigError) as err:
        _core.TransientStepper(mid.kernel, mode="direct")
    assert err.value.field == "mode"
    assert "krylov" in str(err.value)


def test_the_handover_changes_no_step_beyond_the_tolerance() -> None:
    # A corrugated rail (10 µm, 40 mm) rolled over from rest by the auto stepper and by a
    # Krylov-mode one: before the handover they are the same solver; after it the active sets
    # must give the same tractions, creep force and slip to the tolerance, step by step.
    mesh = _mesh(12.0)
    base = mesh.undeformed_distance(PAPER)
    auto = _core.TransientStepper(mesh.kernel)
    krylov = _core.TransientStepper(mesh.kernel, mode="krylov")
    handover = auto.handover_steps
    assert handover is not None
    worst_t = worst_f = 0.0
    for s in range(handover + 25):
        h = base + 10e-6 * np.sin(2 * math.pi * (mesh.x + s * mesh.element_size_m) / 0.04)
        kw = dict(ROLL, normal_force_N=100e3, tol=TOL, max_iter=20_000, want_gap=False)
        _, ta = auto.step(h, **kw)
        nk, tk = krylov.step(h, **kw)
        g = ROLL["friction"] * float(np.max(nk.pressure))
        if s < handover:
            assert np.array_equal(ta.traction_x, tk.traction_x) and np.array_equal(
                ta.traction_y, tk.traction_y
            ), s
        dx, dy = ta.traction_x - tk.traction_x, ta.traction_y - tk.traction_y
        dt = float(np.max(np.hypot(dx, dy))) / g
        worst_t = max(worst_t, dt)
        worst_f = max(worst_f, abs(ta.force_x_N - tk.force_x_N) / abs(tk.force_x_N))
    assert auto.mode == "active-set" and krylov.mode == "krylov"
    # each solve is within TOL of μ p_max of the exact step; the two differ by a few TOL
    assert worst_t < 100 * TOL, worst_t
    assert worst_f < 1e-6, worst_f
    assert auto.stats["tangential_fallbacks"] == 0
    # back at rest the auto stepper starts in Krylov mode again
    auto.reset()
    assert auto.mode == "krylov"
