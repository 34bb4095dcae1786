"""The cyclic track: two cyclic Timoshenko rails on sleepers, railpads and ballast (paper §2.1).

Substructures (as the paper): each rail keeps its modal coordinates q_n (eq 1,
q̈_n + 2ξω_n q̇_n + ω_n² q_n = f_n), each sleeper its physical coordinates; they are coupled only by
the railpad forces and by the external point forces.

Sign convention: **w positive downward**, forces positive when they push the rail **down**; a
railpad in compression (rail moving down relative to the sleeper) pushes the rail up and the
sleeper down. ψ is the section rotation, ψ ≈ ∂w/∂x (rad). Receptances use e^{iωt}: H = w/F and
H(0) > 0.

State vector ``y`` (length 2·n_dof) = [d, ḋ] with the displacement part
d = [q_rail0 (n_modes), q_rail1 (n_modes), u_rail0 (n_sleepers), u_rail1 (n_sleepers)]:
rail modal coordinates (m·√kg) and the sleepers' physical coordinates, taken as the vertical
displacements of the two rail seats of every sleeper (m, down +). For the rigid sleeper these
are an exact change of coordinates of bounce and roll, z = (u₀ + u₁)/2 and θ = (u₀ − u₁)/d_seat
(rail 0 at +d_seat/2), with the 2×2 seat mass matrix Tᵀ⁻¹ diag(m, J) T⁻¹;
:meth:`CyclicTrack.sleeper_bounce_roll` returns (z, θ). For half-sleepers each seat is an
independent mass m/2. Using seat displacements keeps the per-step work to a few matrix
products.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal, NamedTuple

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from railcorr import _core
from railcorr import _validation as v
from railcorr.errors import ConfigError, ConvergenceError
from railcorr.track.modes import (
    CyclicRailModes,
    estimated_mode_count,
    pinned_pinned_frequency_Hz,
)
from railcorr.track.parameters import TrackParameters

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]
IntArray = NDArray[np.int64]
LoadCase = Literal["symmetric", "single"]
LoadFunction = Callable[[float], tuple[ArrayLike, ArrayLike, ArrayLike]]


class RailKinematics(NamedTuple):
    """Rail kinematics at a set of points, each an array of shape (n_points,).

    ``w_m`` deflection (down +), ``w_dot_m_s`` its rate, ``psi_rad`` section rotation
    (≈ ∂w/∂x), ``psi_dot_rad_s`` its rate.
    """

    w_m: FloatArray
    w_dot_m_s: FloatArray
    psi_rad: FloatArray
    psi_dot_rad_s: FloatArray


@dataclass(frozen=True)
class StateLayout:
    """Where each part of the state lives in ``y`` (see the module docstring)."""

    n_modes: int
    n_sleepers: int

    @property
    def n_q(self) -> int:
        """Rail modal coordinates of both rails."""
        return 2 * self.n_modes

    @property
    def n_u(self) -> int:
        """Sleeper DOFs."""
        return 2 * self.n_sleepers

    @property
    def n_dof(self) -> int:
        return self.n_q + self.n_u

    @property
    def size(self) -> int:
        """Length of the state vector y."""
        return 2 * self.n_dof

    def rail_q(self, y: FloatArray) -> FloatArray:
        """View (2, n_modes) of the rail modal coordinates."""
        return y[: self.n_q].reshape(2, self.n_modes)

    def rail_q_dot(self, y: FloatArray) -> FloatArray:
        return y[self.n_dof : self.n_dof + self.n_q].reshape(2, self.n_modes)

    def sleeper_u(self, y: FloatArray) -> FloatArray:
        """View (2 rails, n_sleepers) of the rail-seat displacements of the sleepers."""
        return y[self.n_q : self.n_dof].reshape(2, self.n_sleepers)

    def sleeper_u_dot(self, y: FloatArray) -> FloatArray:
        return y[self.n_dof + self.n_q :].reshape(2, self.n_sleepers)


def _as_points(
    name: str, x: ArrayLike, length_m: float
) -> FloatArray:  # validation shared by the API
    try:
        arr = np.atleast_1d(np.asarray(x, dtype=float))
    except (TypeError, ValueError):
        raise ConfigError(name, f"expected numbers (m), got {x!r}") from None
    if arr.ndim != 1:
        raise ConfigError(name, f"expected a 1-D array of positions, got shape {arr.shape}")
    ok = (arr >= 0.0) & (arr < length_m)  # False for NaN too
    if not ok.all():
        bad = float(arr[~ok][0])
        raise ConfigError(name, f"positions must be finite and in [0, {length_m:g}) m, got {bad!r}")
    return arr


def _plain_arrays(f: object, x: object, r: object) -> bool:
    """1-D float64 forces and positions and 1-D integer rails: nothing to convert, and the
    compiled operator checks lengths, ranges, finiteness and rail numbers itself."""
    return (
        isinstance(f, np.ndarray)
        and isinstance(x, np.ndarray)
        and isinstance(r, np.ndarray)
        and f.dtype == np.float64
        and x.dtype == np.float64
        and r.dtype.kind in "iu"
        and f.ndim == 1
        and x.ndim == 1
        and r.ndim == 1
    )


def _check_size(p: TrackParameters) -> None:
    """Refuse a track the machine cannot hold, before building it (estimated from the mode count:
    the assembled M, C, K, the factor of K and the modal values at the seats)."""
    n_modes = estimated_mode_count(p.rail, p.length_m, p.rail_mode_cutoff_Hz)
    n_dof = 2.0 * n_modes + 2.0 * p.n_bays
    estimate = 8.0 * (5.0 * n_dof**2 + 2.0 * p.n_bays * n_modes + p.length_m / 1e-3)
    v.memory_budget(
        "track.rail_mode_cutoff_Hz / track.n_bays",
        estimate,
        f"a cyclic track of {p.n_bays} bays with {n_modes:.3g} rail modes per rail "
        f"(cut-off {p.rail_mode_cutoff_Hz:g} Hz)",
    )


class CyclicTrack:
    """The cyclic track model built once from :class:`TrackParameters`.

    Set-up derives everything the time loop needs (modal values at the sleeper seats, modal
    frequencies and damping, sleeper inertias, the assembled M, C, K for static solutions and
    energy); a right-hand-side evaluation is then a few small matrix products, done by the
    compiled operator ``railcorr._core.TrackOperator`` (rust/track.rs) built from those arrays.
    """

    def __init__(self, params: TrackParameters | None = None) -> None:
        p = params if params is not None else TrackParameters()
        self.params = p
        self.length_m = p.length_m
        _check_size(p)
        self.modes = CyclicRailModes.build(p.rail, p.length_m, p.rail_mode_cutoff_Hz)
        m = self.modes.n_modes
        ns = p.n_bays
        self.layout = StateLayout(n_modes=m, n_sleepers=ns)
        self.sleeper_x_m = (np.arange(ns) + 0.5) * p.sleeper_spacing_m
        # w-shapes of every mode at every rail seat, (n_sleepers, n_modes): the only coupling.
        self.phi_seat, _ = self.modes.shapes(self.sleeper_x_m)
        self._omega2 = self.modes.omega_rad_s**2
        self._two_xi_omega = 2.0 * p.rail_damping_ratio * self.modes.omega_rad_s

        # Sleeper: seat displacements (rail 0, rail 1) = T @ (bounce, roll) for the rigid
        # sleeper; the 2×2 mass matrix of one sleeper in seat coordinates is T⁻ᵀ diag(m, J) T⁻¹.
        if p.sleeper_model == "rigid":
            b = 0.5 * p.rail_seat_distance_m
            self.seat_transform = np.array([[1.0, b], [1.0, -b]])
            t_inv = np.linalg.inv(self.seat_transform)
            inertia = np.diag([p.sleeper_mass_kg, p.sleeper_roll_inertia_kg_m2])
            self.seat_mass = t_inv.T @ inertia @ t_inv
        else:
            self.seat_transform = np.eye(2)
            self.seat_mass = np.eye(2) * (0.5 * p.sleeper_mass_kg)
        self._inv_seat_mass = np.linalg.inv(self.seat_mass)
        self._phi_seat_t = np.ascontiguousarray(self.phi_seat.T)
        kp, cp = p.railpad_stiffness_N_m, p.railpad_damping_Ns_m
        kb, cb = p.ballast_stiffness_N_m, p.ballast_damping_Ns_m
        self._rail_seat_coef = np.array([[kp, cp], [kp, cp]])
        self._seat_coef = np.array([[-kp, -cp], [-kp - kb, -cp - cb]])
        self._rail_eye = np.eye(2)
        self.static_correction = p.rail_static_correction
        if self.static_correction:
            self._setup_static_correction()
        self._assemble()
        self._operator = self._build_operator()

    def _build_operator(self) -> _core.TrackOperator:
        """The compiled rhs / rail kinematics (rust/track.rs) from the set-up arrays.

        The same arrays as :meth:`rhs_reference` uses; the harmonic index j (k_n = 2πj/L) is
        passed instead of k_n so that the compiled code gets cos/sin(k_n x) of all modes from
        one sin/cos per point by rotation.
        """
        p = self.params
        corr: dict[str, FloatArray] = {}
        if self.static_correction:
            corr = {
                "pad_a": np.ascontiguousarray(self._pad_a),
                "r_grid": self._r_grid,
                "r_table": np.ascontiguousarray(self._r_table, dtype=float),
            }
        md = self.modes
        return _core.TrackOperator(
            length_m=self.length_m,
            phi_seat=np.ascontiguousarray(self.phi_seat),
            harmonic=np.ascontiguousarray(md.j, dtype=np.int64),
            phase_rad=np.ascontiguousarray(md.phase_rad),
            w_amp=np.ascontiguousarray(md.W),
            psi_amp=np.ascontiguousarray(md.Psi),
            omega2=np.ascontiguousarray(self._omega2),
            two_xi_omega=np.ascontiguousarray(self._two_xi_omega),
            sleeper_x_m=np.ascontiguousarray(self.sleeper_x_m),
            inv_seat_mass=np.ascontiguousarray(self._inv_seat_mass),
            railpad_stiffness_N_m=p.railpad_stiffness_N_m,
            railpad_damping_Ns_m=p.railpad_damping_Ns_m,
            ballast_stiffness_N_m=p.ballast_stiffness_N_m,
            ballast_damping_Ns_m=p.ballast_damping_Ns_m,
            **corr,
        )

    def _setup_static_correction(self) -> None:
        """Residual flexibility R of the truncated modes (quasi-static, see ``residual_m_N``).

        With it the railpad forces solve (I + k_p R_ss) P = k_p(e + R_sc F) + c_p ė, e the pad
        compression of the modal rail: A = (I + k_p R_ss)⁻¹ is precomputed. R(dx) is tabulated
        on a 1 mm grid over [0, L] (its only kink, at dx = 0, is a grid node) for the per-step
        evaluation at the moving force positions.

        R_ss is circulant (R depends on the seats' distance along the ring only): it is built
        from the ⌊n_s/2⌋ + 1 distances k·spacing, so that it is exactly circulant and symmetric.
        Evaluated seat pair by seat pair, the cancellation of the kept modes' sum against the
        ring's flexibility left it so to ~1e-9 only, which broke the cyclic symmetry the
        compiled time step relies on (docs/interaction.md, "The track's step").
        """
        L = self.length_m
        n_tab = math.ceil(L / 1e-3) + 1
        self._r_grid = np.linspace(0.0, L, n_tab)
        self._r_table = self.modes.residual_flexibility(self.params.rail, self._r_grid)
        ns = self.layout.n_sleepers
        k = np.arange(ns)
        ring = self.modes.residual_flexibility(
            self.params.rail, np.minimum(k, ns - k) * self.params.sleeper_spacing_m
        )
        self._r_ss = ring[np.subtract.outer(k, k) % ns]
        kp = self.params.railpad_stiffness_N_m
        self._pad_a = np.linalg.inv(np.eye(self.layout.n_sleepers) + kp * self._r_ss)
        self._pad_a = 0.5 * (self._pad_a + self._pad_a.T)  # symmetric to round-off

    def residual_m_N(self, dx_m: ArrayLike) -> FloatArray:
        """R(dx) (m/N): static flexibility of the free rail's truncated modes (interpolated)."""
        if not self.static_correction:
            return np.zeros(np.shape(dx_m))
        return np.interp(
            np.mod(np.asarray(dx_m, dtype=float), self.length_m), self._r_grid, self._r_table
        )

    # ------------------------------------------------------------------ assembled matrices
    def _assemble(self) -> None:
        """M, C, K over d = [q0, q1, sleeper DOFs]; used for statics, energy and checks."""
        p = self.params
        lay = self.layout
        m, ns, n = lay.n_modes, lay.n_sleepers, lay.n_dof
        # seat_ops[r] (n_sleepers, n_dof): rail r's seat displacement from d.
        # rel_ops[r]: rail r at its seats minus the seat (railpad compression).
        seat_ops = np.zeros((2, ns, n))
        rel_ops = np.zeros((2, ns, n))
        idx = np.arange(ns)
        for r in range(2):
            seat_ops[r, idx, lay.n_q + r * ns + idx] = 1.0
            rel_ops[r, :, r * m : (r + 1) * m] = self.phi_seat
            rel_ops[r] -= seat_ops[r]
        rel2 = rel_ops.reshape(2 * ns, n)
        seat2 = seat_ops.reshape(2 * ns, n)
        if self.static_correction:
            pad = rel2.T @ np.kron(np.eye(2), self._pad_a) @ rel2
        else:
            pad = rel2.T @ rel2
        ballast = seat2.T @ seat2
        self._rel_ops = rel2
        rail_k = np.concatenate([self._omega2, self._omega2, np.zeros(lay.n_u)])
        rail_c = np.concatenate([self._two_xi_omega, self._two_xi_omega, np.zeros(lay.n_u)])
        self.K = np.diag(rail_k) + p.railpad_stiffness_N_m * pad + p.ballast_stiffness_N_m * ballast
        self.C = np.diag(rail_c) + p.railpad_damping_Ns_m * pad + p.ballast_damping_Ns_m * ballast
        self.M = np.zeros((n, n))
        self.M[: lay.n_q, : lay.n_q] = np.eye(lay.n_q)
        self.M[lay.n_q :, lay.n_q :] = np.kron(self.seat_mass, np.eye(ns))
        self._K_chol = scipy.linalg.cho_factor(self.K)

    # ------------------------------------------------------------------ loads and states
    def _check_loads(
        self, forces_N: ArrayLike, positions_m: ArrayLike, rails: ArrayLike
    ) -> tuple[FloatArray, FloatArray, IntArray]:
        x = _as_points("positions_m", positions_m, self.length_m)
        try:
            f = np.atleast_1d(np.asarray(forces_N, dtype=float))
        except (TypeError, ValueError):
            raise ConfigError("forces_N", f"expected numbers (N), got {forces_N!r}") from None
        r = np.atleast_1d(np.asarray(rails))
        if f.shape != x.shape or r.shape != x.shape:
            raise ConfigError(
                "forces_N",
                f"forces_N {f.shape}, positions_m {x.shape} and rails {r.shape} must have one "
                "entry per point force",
            )
        if not np.isfinite(f).all():
            raise ConfigError("forces_N", f"must be finite, got {f[~np.isfinite(f)][0]!r}")
        if not ((r == 0) | (r == 1)).all():
            raise ConfigError("rails", f"each entry must be 0 or 1, got {r.tolist()!r}")
        return f, x, r.astype(np.int64)

    def generalised_force(
        self, forces_N: ArrayLike, positions_m: ArrayLike, rails: ArrayLike
    ) -> FloatArray:
        """Generalised force vector over d for point forces on the rails (N, modal units)."""
        f, x, r = self._check_loads(forces_N, positions_m, rails)
        lay = self.layout
        phi, _ = self.modes.shapes(x)
        out = np.zeros(lay.n_dof)
        on_rail = self._rail_eye[r].T * f
        out[: lay.n_q] = (on_rail @ phi).ravel()
        if self.static_correction:
            # the forces' quasi-static deflection of the truncated modes at the seats loads the pads
            seat_load = on_rail @ self.residual_m_N(np.subtract.outer(x, self.sleeper_x_m))
            extra = (self.params.railpad_stiffness_N_m * seat_load) @ self._pad_a
            out -= self._rel_ops.T @ extra.ravel()
        return out

    def initial_state(self) -> FloatArray:
        """The undeformed track at rest (zeros)."""
        return np.zeros(self.layout.size)

    def static_state(
        self, forces_N: ArrayLike, positions_m: ArrayLike, rails: ArrayLike
    ) -> FloatArray:
        """Static equilibrium K d = f under point forces (velocities zero), a full state ``y``."""
        y = self.initial_state()
        y[: self.layout.n_dof] = scipy.linalg.cho_solve(
            self._K_chol, self.generalised_force(forces_N, positions_m, rails)
        )
        return y

    # ------------------------------------------------------------------ time-domain interface
    def rhs(
        self,
        y: FloatArray,
        forces_N: ArrayLike,
        positions_m: ArrayLike,
        rails: ArrayLike,
        *,
        validate: bool = True,
        out: FloatArray | None = None,
    ) -> FloatArray:
        """dy/dt of the track under vertical point forces (down +) at ``positions_m`` on ``rails``.

        Rails: eq (1) per mode with the modal force f_n = Σ_c F_c w_n(x_c) − Σ_s P_s w_n(x_s);
        railpad force P_s = k_p(w(x_s) − u_s) + c_p(ẇ(x_s) − u̇_s) per rail seat (with the
        static correction P = [k_p(e + R_sc F) + c_p ė] A, see docs/track.md); sleepers, in
        seat coordinates u: M_seat ü = P − k_b u − c_b u̇ (2×2 per sleeper). Units: N, m; y as in
        the module docstring. Evaluated by the compiled operator (rust/track.rs), equal to
        :meth:`rhs_reference` (numpy) to round-off.

        Input checks: the compiled code checks every length, positions in [0, L), finite
        forces and rails 0/1 (``ConfigError`` naming the field); ``validate=True`` adds the
        state's shape and converts (and checks, in Python) anything that is not already 1-D
        float64 (int for ``rails``) arrays; ``validate=False`` only converts with np.asarray.
        ``out``: a float64 array of the state's length to write into (no allocation per step).
        ``validate=True`` also rejects a non-finite state; ``validate=False`` leaves that to the
        caller (the integrator's own step control).
        """
        if validate:
            if np.shape(y) != (self.layout.size,):
                raise ConfigError("y", f"expected shape ({self.layout.size},), got {np.shape(y)}")
            if not np.isfinite(y).all():
                raise ConfigError("y", "contains NaN or infinite values")
            if _plain_arrays(forces_N, positions_m, rails):
                # 1-D float64/int arrays: the compiled code makes every remaining check
                f = np.asarray(forces_N, dtype=float)
                x = np.asarray(positions_m, dtype=float)
                r = np.asarray(rails, dtype=np.int64)
            else:
                f, x, r = self._check_loads(forces_N, positions_m, rails)
        else:
            f = np.asarray(forces_N, dtype=float)
            x = np.asarray(positions_m, dtype=float)
            r = np.asarray(rails, dtype=np.int64)
        yc = np.ascontiguousarray(y, dtype=float)
        return self._operator.rhs(yc, f, x, r, out)

    def rhs_reference(
        self,
        y: FloatArray,
        forces_N: ArrayLike,
        positions_m: ArrayLike,
        rails: ArrayLike,
        *,
        validate: bool = True,
    ) -> FloatArray:
        """The numpy implementation of :meth:`rhs` (same equations; tests and benchmarks)."""
        if validate:
            if np.shape(y) != (self.layout.size,):
                raise ConfigError("y", f"expected shape ({self.layout.size},), got {np.shape(y)}")
            f, x, r = self._check_loads(forces_N, positions_m, rails)
        else:
            f = np.asarray(forces_N, dtype=float)
            x = np.asarray(positions_m, dtype=float)
            r = np.asarray(rails, dtype=np.int64)
        lay = self.layout
        m, nq, nd = lay.n_modes, lay.n_q, lay.n_dof
        yy = y.reshape(2, nd)  # rows: displacements, velocities
        qq = yy[:, :nq].reshape(4, m)  # q0, q1, q̇0, q̇1
        seat = yy[:, nq:]  # (d/v, rail-major seats)
        # Row 0: railpad forces P = k_p(w_s − u) + c_p(ẇ_s − u̇); row 1: P − (k_b u + c_b u̇),
        # the net force on the seats; both for 2 rails · n_sleepers (two fused products).
        rail_at_seat = (qq @ self._phi_seat_t).reshape(2, -1)
        modes = self.modes
        on_rail = self._rail_eye[:, r] * f  # (2 rails, n_forces)
        if self.static_correction:
            pad, net = self._corrected_pad_forces(rail_at_seat, seat, on_rail, x)
        else:
            forces = self._rail_seat_coef @ rail_at_seat + self._seat_coef @ seat
            pad, net = forces[0].reshape(2, -1), forces[1].reshape(2, -1)
        sleeper_acc = self._inv_seat_mass @ net
        # Σ_c F_c w_n(x_c) per rail, with w_n = W_n cos(k_n x − φ_n)
        contact = (on_rail @ np.cos(x[:, None] * modes.k_rad_m - modes.phase_rad)) * modes.W
        q_acc = contact - pad @ self.phi_seat - self._omega2 * qq[:2] - self._two_xi_omega * qq[2:]
        return np.concatenate((yy[1], q_acc.ravel(), sleeper_acc.ravel()))

    def _corrected_pad_forces(
        self, rail_at_seat: FloatArray, seat: FloatArray, on_rail: FloatArray, x: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """Pad forces P and net seat forces P − B (2 rails, n_sleepers) with the static correction.

        P = [k_p(e + R_sc F) + c_p ė] A, e = w_modal(x_s) − u; the damper acts on the modal part.
        """
        p = self.params
        ns = self.layout.n_sleepers
        rel = rail_at_seat - seat
        seat_load = on_rail @ self.residual_m_N(np.subtract.outer(x, self.sleeper_x_m))
        drive = p.railpad_stiffness_N_m * (
            rel[0].reshape(2, ns) + seat_load
        ) + p.railpad_damping_Ns_m * rel[1].reshape(2, ns)
        pad = drive @ self._pad_a
        ballast = (p.ballast_stiffness_N_m * seat[0] + p.ballast_damping_Ns_m * seat[1]).reshape(
            2, ns
        )
        return pad, pad - ballast

    def _kinematics_points(
        self,
        positions_m: ArrayLike,
        rails: ArrayLike,
        forces_N: ArrayLike | None,
        validate: bool,
    ) -> tuple[FloatArray, NDArray[np.int64], FloatArray | None]:
        """Positions (m), rail indices and optional point forces (N) of the kinematics calls,
        checked when ``validate`` (errors name the field)."""
        if validate:
            x = _as_points("positions_m", positions_m, self.length_m)
            r = np.atleast_1d(np.asarray(rails))
            if r.shape != x.shape or not ((r == 0) | (r == 1)).all():
                raise ConfigError("rails", f"one entry 0 or 1 per position, got {r.tolist()!r}")
        else:
            x = np.asarray(positions_m, dtype=float)
            r = np.asarray(rails)
        f = None
        if forces_N is not None:
            f = np.atleast_1d(np.asarray(forces_N, dtype=float))
            if validate and (f.shape != x.shape or not np.isfinite(f).all()):
                raise ConfigError("forces_N", f"one finite force per position, got {f!r}")
        # An integer index, never a boolean mask (rails=[False, True] must read rails 0 and 1).
        return x, r.astype(np.int64), f

    def rail_kinematics(
        self,
        y: FloatArray,
        positions_m: ArrayLike,
        rails: ArrayLike,
        *,
        forces_N: ArrayLike | None = None,
        validate: bool = True,
    ) -> RailKinematics:
        """Deflection, its rate, section rotation and its rate of ``rails`` at ``positions_m``.

        ``forces_N`` (the point forces acting at these same points, N, down +; None = no
        forces there) matters only with ``rail_static_correction`` (the default): w then adds
        the truncated modes' quasi-static deflection, Σ_c′ R(x_c − x_c′)F_c′ (same rail) −
        Σ_s R(x_c − x_s)P_s; ẇ, ψ, ψ̇ stay modal. Evaluated by the compiled operator, equal to
        :meth:`rail_kinematics_reference` (numpy) to round-off; ``validate=False`` as in
        :meth:`rhs` (the compiled code still checks positions, rails and forces).
        """
        x, r, f = self._kinematics_points(positions_m, rails, forces_N, validate)
        w, wd, psi, psid = self._operator.rail_kinematics(
            np.ascontiguousarray(y, dtype=float), x, r, f
        )
        return RailKinematics(w_m=w, w_dot_m_s=wd, psi_rad=psi, psi_dot_rad_s=psid)

    def rail_kinematics_reference(
        self,
        y: FloatArray,
        positions_m: ArrayLike,
        rails: ArrayLike,
        *,
        forces_N: ArrayLike | None = None,
        validate: bool = True,
    ) -> RailKinematics:
        """The numpy implementation of :meth:`rail_kinematics` (tests and benchmarks)."""
        x, r, forces = self._kinematics_points(positions_m, rails, forces_N, validate)
        lay = self.layout
        q = lay.rail_q(y)[r]
        qd = lay.rail_q_dot(y)[r]
        w_shape, psi_shape = self.modes.shapes(x)
        w = (w_shape * q).sum(axis=1)
        if self.static_correction:
            f = np.zeros(x.shape) if forces is None else forces
            nd, nq = lay.n_dof, lay.n_q
            yy = y.reshape(2, nd)
            rail_at_seat = (yy[:, :nq].reshape(4, -1) @ self._phi_seat_t).reshape(2, -1)
            on_rail = self._rail_eye[:, r] * f
            pad, _ = self._corrected_pad_forces(rail_at_seat, yy[:, nq:], on_rail, x)
            same = r[:, None] == r[None, :]
            w = w + (self.residual_m_N(np.subtract.outer(x, x)) * same) @ f
            w = w - (self.residual_m_N(np.subtract.outer(x, self.sleeper_x_m)) * pad[r]).sum(axis=1)
        return RailKinematics(
            w_m=w,
            w_dot_m_s=(w_shape * qd).sum(axis=1),
            psi_rad=(psi_shape * q).sum(axis=1),
            psi_dot_rad_s=(psi_shape * qd).sum(axis=1),
        )

    def sleeper_bounce_roll(self, y: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Bounce z (m, down +) and roll θ (rad, rail 0 side down +) of every sleeper.

        For half-sleepers θ is the difference of the two independent halves over the seat
        distance (no physical roll).
        """
        u = self.layout.sleeper_u(y)
        return 0.5 * (u[0] + u[1]), (u[0] - u[1]) / self.params.rail_seat_distance_m

    def energy(self, y: FloatArray) -> float:
        """Kinetic plus strain energy ½ḋᵀMḋ + ½dᵀKd (J)."""
        n = self.layout.n_dof
        d, v = y[:n], y[n:]
        return float(0.5 * v @ (self.M @ v) + 0.5 * d @ (self.K @ d))

    def simulate(
        self,
        y0: FloatArray,
        t_eval_s: ArrayLike,
        load: LoadFunction | None = None,
        *,
        method: str = "DOP853",
        rtol: float = 1e-8,
        atol: float = 1e-14,
        max_step_s: float = math.inf,
    ) -> tuple[FloatArray, FloatArray]:
        """Integrate the track alone with scipy's ``solve_ivp`` (tests, checks, small studies).

        ``load(t)`` returns (forces_N, positions_m, rails) at time t; None means no load.
        Returns (t, Y) with Y of shape (len(t), state size).
        """
        import scipy.integrate

        t = np.asarray(t_eval_s, dtype=float)
        if t.ndim != 1 or t.size < 2 or not np.all(np.diff(t) > 0) or not np.isfinite(t).all():
            raise ConfigError("t_eval_s", "must be an increasing 1-D array of >= 2 finite times")
        y0 = np.asarray(y0, dtype=float)
        if y0.shape != (self.layout.size,) or not np.isfinite(y0).all():
            raise ConfigError("y0", f"must be a finite vector of length {self.layout.size}")
        empty = (np.zeros(0), np.zeros(0), np.zeros(0, dtype=np.int64))

        def fun(tt: float, yy: FloatArray) -> FloatArray:
            if load is None:
                return self.rhs(yy, *empty, validate=False)
            return self.rhs(yy, *load(tt))

        sol = scipy.integrate.solve_ivp(
            fun,
            (t[0], t[-1]),
            y0,
            method=method,
            t_eval=t,
            rtol=rtol,
            atol=atol,
            max_step=max_step_s,
        )
        if not sol.success:
            raise ConvergenceError(f"solve_ivp ({method}): {sol.message}", sol.nfev, math.nan, rtol)
        return sol.t, sol.y.T

    # ------------------------------------------------------------------ frequency domain
    def seat_receptances(self, f_Hz: FloatArray) -> tuple[ComplexArray, ComplexArray]:
        """Sleeper seat receptances (m/N) for in-phase (σ₊) and anti-phase (σ₋) seat forces.

        From the seat dynamic stiffness Z = k_b* I − ω² M_seat (k_b* = k_b + iωc_b), S = Z⁻¹,
        σ± = S₀₀ ± S₀₁ (for the rigid sleeper σ₊ = 1/(k_b* − ω² m/2), σ₋ = 1/(k_b* − ω² J/(2b²))).
        """
        p = self.params
        w = 2.0 * math.pi * np.asarray(f_Hz, dtype=float)
        kb = p.ballast_stiffness_N_m + 1j * w * p.ballast_damping_Ns_m
        Z = kb[:, None, None] * np.eye(2) - (w**2)[:, None, None] * self.seat_mass
        S = np.linalg.inv(Z)
        return S[:, 0, 0] + S[:, 0, 1], S[:, 0, 0] - S[:, 0, 1]

    def receptance(
        self,
        f_Hz: ArrayLike,
        response_x_m: ArrayLike,
        force_x_m: ArrayLike,
        *,
        load: LoadCase = "symmetric",
        response_rail: int = 0,
        chunk: int = 64,
    ) -> ComplexArray:
        """Receptances w(x_response)/F(x_force) (m/N, complex, e^{iωt}), (n_f, n_resp, n_force).

        ``load="symmetric"``: unit forces at x_force on both rails in phase; ``"single"``: a unit
        force on rail 0 only. The response is that of ``response_rail``. Same model as the time
        domain, condensed onto the railpad forces P (per rail seat):
        (G + 1/k_p* + σ±) P± = g F±, with G = Φ_s diag(1/D) Φ_sᵀ the free rail receptance between
        seats, D_n = ω_n² − ω² + 2iξω_nω, solved separately for the in-phase and anti-phase parts.
        Frequencies must be > 0 (the free rail has a rigid mode at 0 Hz).
        """
        f = np.atleast_1d(np.asarray(f_Hz, dtype=float))
        if f.ndim != 1 or not (np.isfinite(f) & (f > 0)).all():
            raise ConfigError("f_Hz", "frequencies must be finite and > 0 Hz")
        xo = _as_points("response_x_m", response_x_m, self.length_m)
        xf = _as_points("force_x_m", force_x_m, self.length_m)
        if load not in ("symmetric", "single"):
            raise ConfigError("load", f"must be 'symmetric' or 'single', got {load!r}")
        if response_rail not in (0, 1):
            raise ConfigError("response_rail", f"must be 0 or 1, got {response_rail!r}")
        p = self.params
        phi_o, _ = self.modes.shapes(xo)
        phi_f, _ = self.modes.shapes(xf)
        ps = self.phi_seat
        ns = self.layout.n_sleepers
        # Outer products of the seat shapes, so that G = Re(1/D) @ O + i Im(1/D) @ O (real GEMMs).
        outer = np.einsum("sn,tn->nst", ps, ps).reshape(self.modes.n_modes, ns * ns)
        f_plus, f_minus = (1.0, 0.0) if load == "symmetric" else (0.5, 0.5)
        # truncated-mode flexibilities (zero without the static correction)
        r_sf = self.residual_m_N(np.subtract.outer(self.sleeper_x_m, xf))
        r_of = self.residual_m_N(np.subtract.outer(xo, xf))
        r_os = self.residual_m_N(np.subtract.outer(xo, self.sleeper_x_m))
        sign = 1.0 if response_rail == 0 else -1.0
        out = np.empty((f.size, xo.size, xf.size), dtype=complex)
        for lo in range(0, f.size, chunk):
            fc = f[lo : lo + chunk]
            w = 2.0 * math.pi * fc
            D = self._omega2 - (w**2)[:, None] + 1j * w[:, None] * self._two_xi_omega
            H = 1.0 / D  # free rail modal receptances (n_f, n_modes)
            G = (H.real @ outer + 1j * (H.imag @ outer)).reshape(-1, ns, ns)
            g = (ps * H[:, None, :]) @ phi_f.T  # (n_f, ns, n_force)
            ho = phi_o * H[:, None, :]  # (n_f, n_resp, n_modes)
            kp = p.railpad_stiffness_N_m + 1j * w * p.railpad_damping_Ns_m
            s_plus, s_minus = self.seat_receptances(fc)
            eye = np.eye(ns)
            pad_flex = eye / kp[:, None, None]
            if self.static_correction:
                # (G + σ + (I + k_p R_ss)/k_p*) P = (g + (k_p/k_p*) R_sf) F (_corrected_pad_forces)
                pad_flex = pad_flex + (p.railpad_stiffness_N_m / kp)[:, None, None] * self._r_ss
                g = g + (p.railpad_stiffness_N_m / kp)[:, None, None] * r_sf
            pads = np.zeros_like(g)
            for fpm, spm, sgn in ((f_plus, s_plus, 1.0), (f_minus, s_minus, sign)):
                if fpm == 0.0:
                    continue
                A = G + pad_flex + spm[:, None, None] * eye
                pads = pads + sgn * np.linalg.solve(A, g * fpm)
            direct = (ho @ phi_f.T + r_of) * (f_plus + sign * f_minus)
            out[lo : lo + chunk] = direct - (ho @ ps.T + r_os) @ pads
        return out

    def point_receptance(
        self, f_Hz: ArrayLike, x_m: ArrayLike, *, load: LoadCase = "symmetric"
    ) -> ComplexArray:
        """Point receptance of the loaded rail (rail 0) at each x (m/N), shape (n_f, n_x)."""
        x = np.atleast_1d(np.asarray(x_m, dtype=float))
        cols = [self.receptance(f_Hz, [xi], [xi], load=load)[:, 0, 0] for xi in x]
        return np.stack(cols, axis=1)

    def static_compliance(self, x_m: ArrayLike, *, load: LoadCase = "symmetric") -> FloatArray:
        """Static deflection of rail 0 per unit force at each x (m/N), from K d = f."""
        if load not in ("symmetric", "single"):
            raise ConfigError("load", f"must be 'symmetric' or 'single', got {load!r}")
        x = _as_points("x_m", x_m, self.length_m)
        out = np.empty(x.size)
        for i, xi in enumerate(x):
            if load == "symmetric":
                y = self.static_state([1.0, 1.0], [xi, xi], [0, 1])
                out[i] = self.rail_kinematics(y, [xi, xi], [0, 1], forces_N=[1.0, 1.0]).w_m[0]
            else:
                y = self.static_state([1.0], [xi], [0])
                out[i] = self.rail_kinematics(y, [xi], [0], forces_N=[1.0]).w_m[0]
        return out

    # ------------------------------------------------------------------ characteristic values
    def pinned_pinned_frequency_Hz(self) -> float:
        """Timoshenko pinned–pinned frequency of one bay (Hz), wavelength 2 × spacing."""
        return pinned_pinned_frequency_Hz(self.params.rail, self.params.sleeper_spacing_m)

    def summary(self) -> dict[str, Any]:
        """Characteristic numbers of the model (for reports and the CLI)."""
        p = self.params
        return {
            "length_m": self.length_m,
            "n_rail_modes_per_rail": self.modes.n_modes,
            "n_sleepers": p.n_bays,
            "state_size": self.layout.size,
            "pinned_pinned_Hz": self.pinned_pinned_frequency_Hz(),
            "sleeper_symmetric_Hz": p.sleeper_frequency_Hz("symmetric"),
            "sleeper_antisymmetric_Hz": p.sleeper_frequency_Hz("antisymmetric"),
        }
