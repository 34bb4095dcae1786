"""The rail's static correction (``rail_static_correction``, the default) and an FE reference.

The reference for receptances is a finite-element model written here, independent of the modal
code: each rail a ring of linear Timoshenko elements (one-point shear integration, consistent
mass), half-sleeper seats (= the rigid sleeper under an in-phase load), the same pads and
ballast, solved per frequency with a sparse LU. The rail is undamped in both models (ξ = 0: the
FE cannot reproduce spectral damping), and the frequencies avoid the then undamped
pinned–pinned resonance.
"""

from __future__ import annotations

import functools
import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from railcorr.errors import ConfigError
from railcorr.track import CyclicTrack, TrackParameters

# the direct-stiffness static reference lives in test_track.py
_spec = importlib.util.spec_from_file_location(
    "_track_tests", Path(__file__).with_name("test_track.py")
)
assert _spec is not None and _spec.loader is not None
_tt = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_tt)

F_BAND = np.array([20.0, 150.0, 268.0, 480.0, 800.0, 950.0, 1200.0, 1500.0])


@functools.lru_cache(maxsize=16)
def _track(p: TrackParameters) -> CyclicTrack:
    return CyclicTrack(p)


def _fe_point_receptance(
    p: TrackParameters, f_Hz: np.ndarray, x_load: float, n_el_per_bay: int
) -> np.ndarray:
    """FE point receptance (m/N) of one rail under an in-phase load, at node x_load."""
    r = p.rail
    h = p.sleeper_spacing_m / n_el_per_bay
    nn = p.n_bays * n_el_per_bay
    EI, kGA = r.bending_stiffness_N_m2, r.shear_stiffness_N
    rhoA, rhoI = r.mass_kg_m, r.rotary_inertia_kg_m
    b = np.array([-1 / h, -0.5, 1 / h, -0.5])  # γ = w′ − ψ at the element midpoint
    ke = EI / h * np.array([[0, 0, 0, 0], [0, 1, 0, -1], [0, 0, 0, 0], [0, -1, 0, 1]])
    ke = ke + kGA * h * np.outer(b, b)
    me = np.zeros((4, 4))
    me[np.ix_([0, 2], [0, 2])] = rhoA * h / 6 * np.array([[2, 1], [1, 2]])
    me[np.ix_([1, 3], [1, 3])] = rhoI * h / 6 * np.array([[2, 1], [1, 2]])
    nd = 2 * nn + p.n_bays
    e = np.arange(nn)
    idx = np.stack([2 * e, 2 * e + 1, (2 * e + 2) % (2 * nn), (2 * e + 3) % (2 * nn)], axis=1)
    rows = np.repeat(idx, 4, axis=1).ravel()
    cols = np.tile(idx, (1, 4)).ravel()
    K = sp.coo_matrix((np.tile(ke.ravel(), nn), (rows, cols)), shape=(nd, nd)).tocsc()
    M = sp.coo_matrix((np.tile(me.ravel(), nn), (rows, cols)), shape=(nd, nd)).tocsc()
    s = np.arange(p.n_bays)
    i = 2 * (n_el_per_bay * s + n_el_per_bay // 2)  # rail w DOF above sleeper s
    j = 2 * nn + s  # the half-sleeper
    pad = sp.coo_matrix(
        (
            np.tile([1.0, -1.0, -1.0, 1.0], s.size),
            (np.stack([i, i, j, j], 1).ravel(), np.stack([i, j, i, j], 1).ravel()),
        ),
        shape=(nd, nd),
    ).tocsc()
    seat = sp.coo_matrix((np.ones(s.size), (j, j)), shape=(nd, nd)).tocsc()
    load = 2 * round(x_load / h)
    F = np.zeros(nd)
    F[load] = 1.0
    out = []
    for f in f_Hz:
        w = 2 * math.pi * f
        Z = (
            K
            - w * w * M
            + (p.railpad_stiffness_N_m + 1j * w * p.railpad_damping_Ns_m) * pad
            + (
                p.ballast_stiffness_N_m
                + 1j * w * p.ballast_damping_Ns_m
                - w * w * 0.5 * p.sleeper_mass_kg
            )
            * seat
        )
        out.append(spla.spsolve(Z.tocsc(), F)[load])
    return np.array(out)


@functools.lru_cache(maxsize=4)
def _fe(x: float) -> np.ndarray:
    return _fe_point_receptance(TrackParameters(rail_damping_ratio=0.0), F_BAND, x, 60)


def test_fe_reference_is_mesh_converged() -> None:
    p = TrackParameters(rail_damping_ratio=0.0)
    f = F_BAND[[0, 4, 7]]
    for x in (0.0, 0.3):
        h30 = _fe_point_receptance(p, f, x, 30)
        h60 = _fe(x)[[0, 4, 7]]
        # linear elements converge as h²: the 60-element error is ~¼ of this difference
        assert np.abs(h30 / h60 - 1).max() < 0.01


@pytest.mark.parametrize("x", [0.0, 0.3])
def test_receptance_against_fe_with_and_without_correction(x: float) -> None:
    """Modal receptance vs FE in 20–1500 Hz: the pure modal rail converges slowly with the
    cut-off (errors measured up to 39 % mid-span and 45 % above a sleeper at 2.5 kHz, halving
    per doubling); with the static correction the 2.5 kHz model is within 5 % and 5 kHz within
    3 % (what is left is the dynamic, not quasi-static, response of the first truncated modes
    and the FE's own ≤ 0.5 % mesh error)."""
    ref = _fe(x)
    err = {}
    for cutoff in (2500.0, 5000.0, 10000.0):
        for corr in (False, True):
            p = TrackParameters(
                rail_damping_ratio=0.0, rail_mode_cutoff_Hz=cutoff, rail_static_correction=corr
            )
            if corr and cutoff == 10000.0:
                continue
            h = _track(p).point_receptance(F_BAND, [x])[:, 0]
            err[(cutoff, corr)] = np.abs(h / ref - 1).max()
    assert err[(2500.0, False)] > err[(5000.0, False)] > err[(10000.0, False)]
    assert err[(2500.0, False)] > 0.2  # the truncation error is real, not a tolerance effect
    assert err[(2500.0, True)] < 0.05
    assert err[(5000.0, True)] < 0.03
    assert err[(2500.0, True)] < 0.5 * err[(10000.0, False)]


@pytest.mark.parametrize("sleeper_model", ["rigid", "half"])
def test_corrected_statics_are_exact(sleeper_model: str) -> None:
    """With the correction the truncated modes respond quasi-statically, which is exact at 0 Hz:
    the static deflection equals the DSM one to round-off (2.5 kHz modes)."""
    p = TrackParameters(sleeper_model=sleeper_model, rail_static_correction=True)
    tr = _track(p)
    for node in (0, 2):
        for load in ("symmetric", "single"):
            loads = [(0, node, 1.0)] + ([(1, node, 1.0)] if load == "symmetric" else [])
            w_ref, _, l = _tt._dsm_static(p, loads, 2)
            c = tr.static_compliance([node * l], load=load)[0]
            assert c == pytest.approx(w_ref[0, node], rel=1e-8)


def test_corrected_model_consistency() -> None:
    tr = _track(TrackParameters(rail_static_correction=True))
    lay = tr.layout
    n, ns, m = lay.n_dof, lay.n_sleepers, lay.n_modes
    rng = np.random.default_rng(3)
    y = rng.standard_normal(lay.size) * 1e-5
    F, x, r = np.array([1e5, -2e4]), np.array([0.0, 12.34]), np.array([0, 1])
    a = tr.rhs(y, F, x, r)
    acc = np.linalg.solve(tr.M, tr.generalised_force(F, x, r) - tr.K @ y[:n] - tr.C @ y[n:])
    np.testing.assert_allclose(a[n:], acc, rtol=0, atol=1e-12 * np.abs(acc).max())
    # receptance = assembled frequency response, with the pad forces and w of the correction
    kp, cp = tr.params.railpad_stiffness_N_m, tr.params.railpad_damping_Ns_m
    xo, xf = np.array([0.0, 0.3, 17.1]), 1.77
    f = np.array([35.0, 268.0, 1069.0, 2200.0])
    for load in ("symmetric", "single"):
        H = tr.receptance(f, xo, [xf], load=load)[:, :, 0]
        Fr = np.array([1.0, 1.0]) if load == "symmetric" else np.array([1.0, 0.0])
        g = tr.generalised_force(Fr[Fr > 0], [xf] * int(Fr.sum()), np.flatnonzero(Fr))
        for i, fi in enumerate(f):
            w = 2 * math.pi * fi
            d = np.linalg.solve(tr.K - w * w * tr.M + 1j * w * tr.C, g)
            e = (tr._rel_ops @ d).reshape(2, ns)
            P = (
                (kp + 1j * w * cp) * e + kp * np.outer(Fr, tr.residual_m_N(xf - tr.sleeper_x_m))
            ) @ tr._pad_a
            shapes, _ = tr.modes.shapes(xo)
            ref = (
                shapes @ d[:m]
                + tr.residual_m_N(xo - xf) * Fr[0]
                - tr.residual_m_N(np.subtract.outer(xo, tr.sleeper_x_m)) @ P[0]
            )
            np.testing.assert_allclose(H[i], ref, rtol=1e-8, atol=1e-8 * np.abs(ref).max())


@pytest.mark.slow  # ~5 s: two time integrations; the default (corrected) versions run by default
@pytest.mark.parametrize("correction", [False, True])
def test_harmonic_response_and_energy_both_rails(correction: bool) -> None:
    """700 Hz single-rail force at mid-span vs the receptance, and energy conservation, for the
    paper's pure modal rail and for the (default) corrected one."""
    tr = _track(TrackParameters(rail_static_correction=correction))
    f0, x0, F0 = 700.0, 0.0, 1e3
    w = 2 * math.pi * f0
    t = np.linspace(0.0, 0.15, 1501)

    def forcing(tt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return np.array([F0 * math.sin(w * tt)]), np.array([x0]), np.array([0])

    ts, Y = tr.simulate(tr.initial_state(), t, forcing, rtol=1e-8)
    wc = np.array(
        [
            tr.rail_kinematics(y, [x0], [0], forces_N=forcing(tt)[0]).w_m[0]
            for y, tt in zip(Y, ts, strict=True)
        ]
    )
    sel = ts >= ts[-1] - 4.0 / f0
    A = np.stack([np.sin(w * ts[sel]), np.cos(w * ts[sel])], axis=1)
    c = np.linalg.lstsq(A, wc[sel], rcond=None)[0]
    h_td = (c[0] + 1j * c[1]) / F0
    h_fd = tr.point_receptance([f0], [x0], load="single")[0, 0]
    assert abs(h_td / h_fd - 1.0) < 0.01  # amplitude and phase (rad) within 1 %
    # undamped free vibration conserves ½ḋᵀMḋ + ½dᵀKd with the corrected (softer) pads
    p = TrackParameters(
        n_bays=12,
        railpad_damping_Ns_m=0.0,
        ballast_damping_Ns_m=0.0,
        rail_damping_ratio=0.0,
        rail_static_correction=correction,
    )
    tr2 = CyclicTrack(p)
    y0 = tr2.static_state([80e3], [0.2], [0])
    _, Y = tr2.simulate(y0, np.linspace(0.0, 0.02, 21), rtol=1e-11, atol=1e-16)
    E = np.array([tr2.energy(y) for y in Y])
    assert np.abs(E / E[0] - 1.0).max() < 1e-7


def test_bad_static_correction_flag() -> None:
    with pytest.raises(ConfigError) as exc:
        TrackParameters.from_dict({"rail_static_correction": "yes"})
    assert exc.value.field == "track.rail_static_correction"
    with pytest.raises(ConfigError) as exc:
        _track(TrackParameters(rail_static_correction=True)).rail_kinematics(
            np.zeros(676), [1.0], [0], forces_N=[float("nan")]
        )
    assert exc.value.field == "forces_N"
