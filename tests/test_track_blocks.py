"""The track's step by blocks (``TrackDynamics.blocks``, the compiled loop's) against the dense one.

The Python loop of ``Passage.run`` steps the track with the dense trapezoidal propagator
(``Newmark``, 338 DOFs at the default cut-off); the compiled loop steps the same rule in the
sleeper Fourier basis where M, C, K are block diagonal (``block_propagator``), the pad coupling
and the contact maps as sparse products (``_core.TrackStepper``). It is an exact reformulation:
driven by the same moving forces both must give the same states, deflections, rotation rates and
compliances to round-off. Measured (this file, 600 steps; the largest difference over the run
per the quantity's largest value): deflections ≤ 1.4e-12, rotation rates ≤ 4.5e-12, states
≤ 8.7e-12 (the velocities), compliances ≤ 4e-14; the bar is 1e-10.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

from railcorr import _core
from railcorr.interaction.compiled import track_setup
from railcorr.interaction.newmark import Newmark, block_propagator
from railcorr.interaction.track_dynamics import TrackDynamics, sleeper_fourier_basis
from railcorr.track import CyclicTrack, TrackParameters

#: Round-off bar of the agreement, relative to each quantity's largest value.
BAR = 1e-10
DX, SPEED = 1e-3, 142.0 / 3.6


@functools.lru_cache(maxsize=4)
def _dynamics(correction: bool, sleeper_model: str) -> TrackDynamics:
    tr = CyclicTrack(
        TrackParameters(rail_static_correction=correction, sleeper_model=sleeper_model)
    )
    return TrackDynamics(tr, DX / SPEED, SPEED)


def test_block_propagator_finds_the_blocks_and_steps_as_the_dense_one() -> None:
    # three blocks (3, 1, 2) of random SPD M, C, K with the coordinates shuffled
    rng = np.random.default_rng(7)
    n, sizes = 6, (3, 1, 2)
    M, C, K = (np.zeros((n, n)) for _ in range(3))
    perm = rng.permutation(n)
    start = 0
    for s in sizes:
        idx = perm[start : start + s]
        start += s
        for X, scale in ((M, 1.0), (C, 0.3), (K, 500.0)):
            a = rng.standard_normal((s, s))
            X[np.ix_(idx, idx)] = scale * (a @ a.T + s * np.eye(s))
    dt = 0.01
    bp = block_propagator(M, C, K, dt)
    assert sorted(bp.sizes.tolist()) == sorted(sizes)
    assert bp.dropped == 0.0
    dense = Newmark(M, C, K, dt)
    x, v, a = (rng.standard_normal(n) for _ in range(3))
    f = rng.standard_normal(n)
    o = bp.order
    np.testing.assert_allclose(
        bp.predict(x[o], v[o], a[o]), dense.predict(x, v, a)[o], rtol=0, atol=1e-13
    )
    np.testing.assert_allclose(bp.response(f[o]), dense.response(f)[o], rtol=0, atol=1e-15)


def test_the_sleeper_fourier_basis_is_orthonormal() -> None:
    for n in (5, 6, 60):
        F = sleeper_fourier_basis(n)
        np.testing.assert_allclose(F.T @ F, np.eye(n), atol=1e-14)


@pytest.mark.parametrize("sleeper_model", ["rigid", "half"])
@pytest.mark.parametrize("correction", [True, False])
def test_the_track_falls_into_small_blocks(correction: bool, sleeper_model: str) -> None:
    td = _dynamics(correction, sleeper_model)
    b = td.blocks
    assert int(b.propagator.sizes.sum()) == td.n
    # the harmonics aliasing onto one sleeper harmonic, both rails' seats: a few coordinates
    assert int(b.propagator.sizes.max()) <= 12, b.propagator.sizes
    assert b.n_blocks > td.n // 12
    # what was left out between blocks is round-off of the basis change, not a coupling
    assert b.propagator.dropped < 1e-12
    d = np.random.default_rng(1).standard_normal(td.n)
    np.testing.assert_allclose(b.from_internal(b.to_internal(d)), d, rtol=0, atol=1e-13)
    # one seat harmonic per rail mode: Φ̂ has one entry per column
    assert np.all(np.count_nonzero(b.phi_hat, axis=0) <= 1)


@pytest.mark.parametrize("sleeper_model", ["rigid", "half"])
@pytest.mark.parametrize("correction", [True, False])
def test_the_compiled_block_step_is_the_dense_step(correction: bool, sleeper_model: str) -> None:
    """Both rails loaded by forces varying in time, moving at the vehicle's speed across sleepers
    and the track's end (x wraps around L), from the static deflection: the Python loop's dense
    step (passage.py) against ``_core.TrackStepper``, step by step."""
    td = _dynamics(correction, sleeper_model)
    nm, dt, L = td.nm, td.dt_s, td.track.length_m
    x0 = L - 0.2
    N0 = np.array([8e4, 7e4])
    d = td.static(x0, N0)
    vt, at = np.zeros(td.n), np.zeros(td.n)
    stepper = _core.TrackStepper(track_setup(td, d))
    eye2 = np.eye(2)
    # per quantity: the largest difference and the largest value over the run (its scale)
    diff: dict[str, float] = {}
    size: dict[str, float] = {}

    def note(name: str, a: object, b: np.ndarray) -> None:
        a, b = np.asarray(a), np.asarray(b)
        diff[name] = max(diff.get(name, 0.0), float(np.max(np.abs(a - b))))
        size[name] = max(size.get(name, 0.0), float(np.max(np.abs(b))))

    for k in range(1, 601):
        x = (x0 + k * DX) % L
        Nr = N0 * (1.0 + 0.2 * np.sin([0.05 * k, 0.031 * k + 1.0]))
        # the reference: Passage.run's Python loop, the track's part
        d_star = nm.predict(d, vt, at)
        maps = td.contact_maps(x)
        U = maps.U
        v_star = (2.0 / dt) * (d_star - d) - vt
        w_star = maps.row_d @ d_star + maps.row_v @ v_star
        psid_star = maps.psi_row @ v_star
        Uv = (2.0 / dt) * U
        Ct = maps.row_d @ U.T + maps.row_v @ Uv.T + maps.c_ff * eye2
        Cpsi = maps.psi_row @ Uv.T + maps.c_psi * eye2
        d_new = d_star + Nr @ U
        vt, at = nm.finish(d_new, d, vt, at)
        d = d_new
        w = w_star + Ct @ Nr
        psid = psid_star + Cpsi @ Nr
        # the compiled block step
        ws, ps, ct, cpsi = stepper.predict(x)
        wc, pc = stepper.correct(float(Nr[0]), float(Nr[1]))
        note("w*", ws, w_star)
        note("psid*", ps, psid_star)
        note("C_t", ct, Ct)
        note("C_psi", cpsi, Cpsi)
        note("w", wc, w)
        note("psid", pc, psid)
        if k % 50 == 0:
            dc, vc, _ = stepper.state()
            note("d", td.blocks.from_internal(dc), d)
            note("v", td.blocks.from_internal(vc), vt)
    worst = {name: diff[name] / size[name] for name in diff}
    assert max(worst.values()) < BAR, worst


def test_a_stepper_must_predict_before_it_corrects() -> None:
    td = _dynamics(True, "rigid")
    stepper = _core.TrackStepper(track_setup(td, np.zeros(td.n)))
    with pytest.raises(Exception, match="predict"):
        stepper.correct(1.0, 1.0)
