"""The compiled time-domain operator of the track (``rust/track.rs``) against numpy.

``CyclicTrack.rhs`` and ``rail_kinematics`` run the compiled operator; ``rhs_reference`` and
``rail_kinematics_reference`` are the numpy implementations of the same equations. They must agree
to round-off for the pure modal and the corrected rail, rigid and half sleepers, loads on both
rails and positions near 0 and near L (the wrap-around of the residual-flexibility table), and
bad input through the compiled path must give ``ConfigError`` naming the field.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

from railcorr.errors import ConfigError
from railcorr.track import CyclicTrack, TrackParameters

POSITIONS = [
    [1e-12, 36.0 - 1e-9],  # near 0 and near L: R(dx) wraps around the table
    [0.0, 0.0],  # both rails at mid-span
    [0.3, 12.345],  # above a sleeper, anywhere
    [35.7, 17.99999],
]


@functools.lru_cache(maxsize=8)
def _track(p: TrackParameters) -> CyclicTrack:
    return CyclicTrack(p)


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / np.abs(b).max())


@pytest.mark.parametrize("correction", [True, False])
@pytest.mark.parametrize("sleeper_model", ["rigid", "half"])
def test_compiled_rhs_equals_numpy(correction: bool, sleeper_model: str) -> None:
    """Measured max relative difference (per block, against its largest entry): 2.0e-14."""
    tr = _track(TrackParameters(rail_static_correction=correction, sleeper_model=sleeper_model))
    lay = tr.layout
    n, nq = lay.n_dof, lay.n_q
    rng = np.random.default_rng(4)
    worst = 0.0
    for x in POSITIONS:
        y = rng.standard_normal(lay.size) * 1e-5
        F = np.array([8e4, -3e4])
        for rails in ([0, 1], [1, 1], [0, 0]):
            r = np.array(rails)
            a = tr.rhs(y, F, x, r)
            b = tr.rhs_reference(y, F, x, r)
            np.testing.assert_array_equal(a[:n], b[:n])  # the velocities, copied
            for blk in (slice(n, n + nq), slice(n + nq, None)):  # rail modes, sleeper seats
                worst = max(worst, _rel(a[blk], b[blk]))
            # the unvalidated path and the caller's output array give the same numbers
            out = np.empty(lay.size)
            got = tr.rhs(y, F, np.asarray(x), r, validate=False, out=out)
            assert got is out
            np.testing.assert_array_equal(out, a)
    assert worst < 1e-12
    # no force, no state: nothing moves; no forces at all is allowed
    z = tr.initial_state()
    assert not tr.rhs(z, [0.0, 0.0], [0.1, 20.0], [0, 1]).any()
    assert not tr.rhs(z, [], [], []).any()


@pytest.mark.parametrize("correction", [True, False])
def test_compiled_rhs_higher_cutoff(correction: bool) -> None:
    """5 kHz (j up to 95, where the harmonic rotation restarts) and 12 kHz (shear branch, the
    uniform-rotation mode with φ = π/2)."""
    for cutoff in (5000.0, 12000.0):
        tr = _track(TrackParameters(rail_mode_cutoff_Hz=cutoff, rail_static_correction=correction))
        n = tr.layout.n_dof
        y = np.random.default_rng(5).standard_normal(tr.layout.size) * 1e-5
        F, x, r = np.array([1e5, 5e4, 2e4]), np.array([35.99, 0.07, 18.3]), np.array([0, 1, 0])
        a, b = tr.rhs(y, F, x, r), tr.rhs_reference(y, F, x, r)
        assert _rel(a[n:], b[n:]) < 1e-12
        ka = tr.rail_kinematics(y, x, r, forces_N=F)
        kb = tr.rail_kinematics_reference(y, x, r, forces_N=F)
        for u, v in zip(ka, kb, strict=True):
            assert _rel(u, v) < 1e-12


@pytest.mark.parametrize("correction", [True, False])
@pytest.mark.parametrize("sleeper_model", ["rigid", "half"])
def test_compiled_kinematics_equals_numpy(correction: bool, sleeper_model: str) -> None:
    """Measured max relative difference (per quantity, against its largest entry): 3.3e-14."""
    tr = _track(TrackParameters(rail_static_correction=correction, sleeper_model=sleeper_model))
    rng = np.random.default_rng(6)
    for x in POSITIONS:
        y = rng.standard_normal(tr.layout.size) * 1e-5
        F, r = np.array([8e4, 6e4]), np.array([0, 1])
        for forces in (F, None):
            ka = tr.rail_kinematics(y, x, r, forces_N=forces)
            kb = tr.rail_kinematics_reference(y, x, r, forces_N=forces)
            for u, v in zip(ka, kb, strict=True):
                assert _rel(u, v) < 1e-12
    # the static deflection of the default model read through both
    y = tr.static_state([1e5, 1e5], [0.0, 0.0], [0, 1])
    wa = tr.rail_kinematics(y, [0.0, 0.0], [0, 1], forces_N=[1e5, 1e5]).w_m
    wb = tr.rail_kinematics_reference(y, [0.0, 0.0], [0, 1], forces_N=[1e5, 1e5]).w_m
    np.testing.assert_allclose(wa, wb, rtol=1e-12)


def test_compiled_path_rejects_bad_input() -> None:
    """Through ``validate=False`` (no Python checks) the compiled code names the field."""
    tr = _track(TrackParameters())
    y = tr.initial_state()
    L = tr.length_m
    f2, x2, r2 = np.array([1.0, 2.0]), np.array([1.0, 2.0]), np.array([0, 1])
    cases = [
        ((y[:-1], f2, x2, r2), "y"),
        ((y, f2[:1], x2, r2), "forces_N"),
        ((y, f2, x2, r2[:1]), "forces_N"),
        ((y, np.array([np.nan, 1.0]), x2, r2), "forces_N"),
        ((y, np.array([np.inf, 1.0]), x2, r2), "forces_N"),
        ((y, f2, np.array([1.0, L]), r2), "positions_m"),
        ((y, f2, np.array([-1e-9, 1.0]), r2), "positions_m"),
        ((y, f2, np.array([np.nan, 1.0]), r2), "positions_m"),
        ((y, f2, x2, np.array([0, 2])), "rails"),
        ((y, f2, x2, np.array([-1, 0])), "rails"),
    ]
    for args, field in cases:
        with pytest.raises(ConfigError) as exc:
            tr.rhs(*args, validate=False)
        assert exc.value.field == field, (args, exc.value)
        with pytest.raises(ConfigError) as exc:  # the validated path names the same field
            tr.rhs(*args)
        assert exc.value.field == field
    with pytest.raises(ConfigError) as exc:
        tr.rhs(y, f2, x2, r2, validate=False, out=np.empty(y.size - 1))
    assert exc.value.field == "out"
    y_nan = y.copy()
    y_nan[7] = np.nan
    with pytest.raises(ConfigError) as exc:  # a non-finite state, on the validated path
        tr.rhs(y_nan, f2, x2, r2)
    assert exc.value.field == "y"
    for x, r, f, field in (
        ([L], [0], None, "positions_m"),
        ([1.0], [2], None, "rails"),
        ([1.0, 2.0], [0], None, "rails"),
        ([1.0], [0], [np.nan], "forces_N"),
        ([1.0], [0], [1.0, 2.0], "forces_N"),
    ):
        for validate in (True, False):
            with pytest.raises(ConfigError) as exc:
                tr.rail_kinematics(
                    y,
                    np.asarray(x, dtype=float),
                    np.asarray(r),
                    forces_N=None if f is None else np.asarray(f),
                    validate=validate,
                )
            assert exc.value.field == field
    # a non-contiguous state is copied, not misread
    big = np.zeros((tr.layout.size, 2))
    big[:, 0] = np.random.default_rng(7).standard_normal(tr.layout.size) * 1e-5
    np.testing.assert_array_equal(
        tr.rhs(big[:, 0], f2, x2, r2), tr.rhs(big[:, 0].copy(), f2, x2, r2)
    )


def test_operator_set_up_is_checked() -> None:
    """The compiled operator validates its set-up arrays (sizes, phases) by name."""
    from railcorr import _core

    tr = _track(TrackParameters(rail_static_correction=False))
    md = tr.modes
    kw = dict(
        length_m=tr.length_m,
        phi_seat=np.ascontiguousarray(tr.phi_seat),
        harmonic=md.j.astype(np.int64),
        phase_rad=md.phase_rad.copy(),
        w_amp=md.W.copy(),
        psi_amp=md.Psi.copy(),
        omega2=md.omega_rad_s**2,
        two_xi_omega=2 * 0.01 * md.omega_rad_s,
        sleeper_x_m=tr.sleeper_x_m.copy(),
        inv_seat_mass=np.eye(2) / 162.0,
        railpad_stiffness_N_m=3e8,
        railpad_damping_Ns_m=3e4,
        ballast_stiffness_N_m=1.6e8,
        ballast_damping_Ns_m=2e5,
    )
    op = _core.TrackOperator(**kw)  # type: ignore[arg-type]
    assert (op.n_modes, op.n_sleepers, op.state_size) == (109, 60, 676)
    assert not op.static_correction
    for key, bad, field in (
        ("phase_rad", np.full(md.j.size, 0.4), "phase_rad"),
        ("omega2", np.ones(3), "omega2"),
        ("phi_seat", np.zeros((60, 3)), "phi_seat"),
        ("inv_seat_mass", np.eye(3), "inv_seat_mass"),
        ("length_m", -1.0, "length_m"),
    ):
        with pytest.raises(ConfigError) as exc:
            _core.TrackOperator(**{**kw, key: bad})  # type: ignore[arg-type]
        assert exc.value.field == field
    with pytest.raises(ConfigError) as exc:  # the correction needs all three arrays
        _core.TrackOperator(**kw, pad_a=np.eye(60))  # type: ignore[arg-type]
    assert exc.value.field == "pad_a"
