"""Type stubs of the compiled contact kernel ``railcorr._core`` (Rust, PyO3).

The contract between the Rust kernel and ``railcorr.contact`` (see docs/contact-kernel.md).

Conventions
-----------
* Contact frame: x = rolling direction (the contact moves over the rail in +x, material flows
  through the patch in -x, the leading edge is at +x), y lateral, z normal (out of the rail into
  the wheel). x = 0, y = 0 is the centre of the potential area.
* Tractions p_x, p_y and the forces F_x, F_y, M_z are those exerted on the wheel (body 1) by the
  rail; the pressure p_z >= 0 is compressive.
* Creepages: xi = (v_wheel,x - v_rail,x)/V, eta likewise in y, spin phi = (w_wheel,z - w_rail,z)/V
  (1/m). Linear theory then reads F_x = -G c^2 C11 xi. Rigid shift per step (eq 9):
  W_x = dx (xi - y phi), W_y = dx (eta + x phi); local shift (eq 8) S = W + u - u';
  in slip p_t = -mu p_z S/|S| (eq 11).
* Lattice: equilateral triangles of side l = element_size_m, node (i, j) at
  x = (i + j/2) l, y = j (sqrt(3)/2) l; a transient step moves the contact by exactly one side l.

Errors: invalid arguments raise ``railcorr.errors.ConfigError`` naming the argument; a solver that
does not converge raises ``railcorr.errors.ConvergenceError``.
"""

from typing import Any, Self, final

import numpy as np
import numpy.typing as npt

__all__ = [
    "ContactKernel",
    "NormalSolution",
    "PassageLoop",
    "TangentialSolution",
    "TrackOperator",
    "TrackStepper",
    "TransientStepper",
    "__version__",
    "archard_wear",
]

__version__: str

@final
class NormalSolution:
    """Solution of the normal contact problem (eqs 5-7)."""

    @property
    def pressure(self) -> npt.NDArray[np.float64]:
        """(N,) normal pressure at the inner nodes, Pa (>= 0)."""
    @property
    def contact(self) -> npt.NDArray[np.bool_]:
        """(N,) bool, node in contact (p > 0)."""
    @property
    def gap(self) -> npt.NDArray[np.float64]:
        """(N,) deformed distance e = D33 p + h - approach, m (>= 0 outside, ~0 inside contact)."""
    @property
    def approach_m(self) -> float:
        """Approach (rigid interpenetration) of the bodies, m."""
    @property
    def normal_force_N(self) -> float:
        """Normal force, eq 12: node_area * sum(p), N."""
    @property
    def contact_area_m2(self) -> float:
        """node_area * number of contact nodes, m^2."""
    @property
    def max_pressure_Pa(self) -> float:
        """Largest nodal pressure, Pa."""
    @property
    def iterations(self) -> int:
        """Iterations of the solver (Polonsky-Keer constrained conjugate gradients)."""
    @property
    def residual(self) -> float:
        """Final complementarity residual, dimensionless:
        max_I |min(p_I, e_I / D_self)| / max_I p_I (0 with no contact)."""
    @property
    def touches_boundary(self) -> bool:
        """A contact node is adjacent to the boundary of the potential area (enlarge it)."""

@final
class TangentialSolution:
    """One transient step (or steady rolling) of the tangential problem (eqs 8-11)."""

    @property
    def traction_x(self) -> npt.NDArray[np.float64]:
        """(N,) tangential traction on the wheel in x, Pa."""
    @property
    def traction_y(self) -> npt.NDArray[np.float64]:
        """(N,) tangential traction on the wheel in y, Pa."""
    @property
    def slip_x(self) -> npt.NDArray[np.float64]:
        """(N,) local shift S_x (eq 8) over this step (steady: over a rolling distance l), m;
        zero outside contact and in stick."""
    @property
    def slip_y(self) -> npt.NDArray[np.float64]:
        """(N,) local shift S_y, m."""
    @property
    def stick(self) -> npt.NDArray[np.bool_]:
        """(N,) bool, contact nodes in stick: the trial traction p_t − S/d within the bound
        mu p_z (S = 0 there to the tolerance); the other contact nodes slip."""
    @property
    def force_x_N(self) -> float:
        """F_x = node_area * sum(p_x), N."""
    @property
    def force_y_N(self) -> float:
        """F_y = node_area * sum(p_y), N."""
    @property
    def spin_moment_Nm(self) -> float:
        """M_z = node_area * sum(x p_y - y p_x), N m."""
    @property
    def stick_fraction(self) -> float:
        """Stick nodes / contact nodes (0 with no contact)."""
    @property
    def iterations(self) -> int:
        """Gauss-Seidel sweeps (steady: summed over the pseudo-time steps)."""
    @property
    def residual(self) -> float:
        """Final residual, dimensionless: max_I |p_I - Proj_{|q|<=mu p_zI}(p_I - S_I/D_self)|
        / max_I (mu p_zI); steady: of the steady problem, S = W + (D - D') p."""

@final
class ContactKernel:
    """Hexagonal potential area on the equilateral-triangle lattice with its influence tables.

    Potential area: lattice nodes with |y| <= half_width_m and |x| + |y|/sqrt(3) <= half_length_m.
    Unknowns are the inner nodes (all six neighbours inside the area); the other nodes of the
    area are boundary nodes with zero traction.
    """

    element_size_m: float
    half_length_m: float
    half_width_m: float
    youngs_modulus_Pa: float
    poisson_ratio: float
    shear_modulus_Pa: float
    """G = E / (2 (1 + nu)) (combined modulus of two identical bodies, notes §3.1)."""
    n_nodes: int
    """N inner nodes (unknowns)."""
    node_area_m2: float
    """sqrt(3)/2 l^2: force = node_area * sum(p) (eq 12)."""
    node_x: npt.NDArray[np.float64]
    """(N,) m."""
    node_y: npt.NDArray[np.float64]
    """(N,) m."""
    node_index: npt.NDArray[np.int64]
    """(N, 2) lattice indices (i along x, j row) of each node."""
    boundary_x: npt.NDArray[np.float64]
    """(Nb,) boundary nodes of the area, m (for plots)."""
    boundary_y: npt.NDArray[np.float64]
    setup_time_s: float
    """Wall time of the influence-table set-up, s (extension)."""

    def __new__(
        cls,
        element_size_m: float,
        half_length_m: float,
        half_width_m: float,
        youngs_modulus_Pa: float,
        poisson_ratio: float,
    ) -> Self: ...
    def influence_matrix(self, i: int, j: int) -> npt.NDArray[np.float64]:
        """Dense (N, N) block D_{I i, J j}, m/Pa: displacement difference at node I, direction i,
        due to a unit-height pyramid at node J, direction j; i, j in {1, 2, 3}. Tests only."""
    def influence_offset(self, i: int, j: int, dx_m: float, dy_m: float) -> float:
        """The same coefficient for an arbitrary offset (field point minus load node), m/Pa."""
    def solve_normal(
        self,
        h: npt.NDArray[np.float64],
        *,
        approach_m: float | None = None,
        normal_force_N: float | None = None,
        compliance_m_N: float | None = None,
        initial_pressure: npt.NDArray[np.float64] | None = None,
        tol: float = 1e-10,
        max_iter: int = 1000,
    ) -> NormalSolution:
        """Normal problem (eqs 5-7): e = D33 p + h - approach, p >= 0, e >= 0, p e = 0.

        h: (N,) undeformed distance at the nodes without the approach, m. Exactly one of
        approach_m / normal_force_N. compliance_m_N = c >= 0 (m/N, with approach_m = d0 only):
        the approach applied is d0 - c Fn, Fn the solution's own force (exact within the solve;
        the solution's approach_m is that effective approach). initial_pressure: warm start
        (e.g. the previous step). No contact gives zero pressure, not an error.
        """
    def solve_tangential(
        self,
        pressure: npt.NDArray[np.float64],
        *,
        creepage_x: float,
        creepage_y: float,
        spin_per_m: float,
        friction: float,
        previous_tx: npt.NDArray[np.float64] | None = None,
        previous_ty: npt.NDArray[np.float64] | None = None,
        older_tx: list[npt.NDArray[np.float64]] | None = None,
        older_ty: list[npt.NDArray[np.float64]] | None = None,
        steady: bool = False,
        initial_tx: npt.NDArray[np.float64] | None = None,
        initial_ty: npt.NDArray[np.float64] | None = None,
        scheme: str = "bdf3",
        tol: float = 1e-10,
        max_iter: int = 1000,
    ) -> TangentialSolution:
        """Tangential problem (eqs 8-11).

        steady=False: one transient step of dx = element_size_m; previous_t* are the tractions of
        the previous step at the same node numbering (None = from rest), older_t* those of the
        steps before it, most recent first (as many as the scheme reads: 2 for bdf3, 1 for bdf2,
        extra ones ignored, more than 2 a ConfigError naming older_tx; fewer = the run started
        from rest just before the oldest given); the kernel carries them
        with the material to form the transported displacement of the local shift (eq 8) by
        ``scheme``: "bdf3" (default), "bdf2", or "paper" (backward Euler, S = W + u - u').
        The slip reported is the scheme's local shift S = W + sum_j a_j u_{n+1-j}(x + j l).
        steady=True: steady rolling as the stationary limit of transient steps of the scheme;
        previous_* and older_* ignored. initial_t*: warm start (default: previous_t*, or zero).
        """

@final
class TransientStepper:
    """Transient rolling step after step with the state kept in the kernel (rust/contact/stepper).

    Keeps the contact set and the stick set with Cholesky factors of the influence matrices
    restricted to them (updated by O(n²) appends/removals as the sets change at the edges of the
    patch), the slip directions, and the tangential displacement of the last step, from which
    u′ (eq 8) of the next step is read one node ahead. Results equal those of
    ``solve_normal`` + ``solve_tangential(previous_tx=…)`` to the tolerance (same natural
    residuals); a step whose active-set loop does not settle in 40 passes falls back to those
    iterative solvers (counted in ``stats``).
    """

    def __new__(
        cls,
        kernel: ContactKernel,
        *,
        scheme: str = "bdf3",
        rolling: str = "transient",
        mode: str = "auto",
    ) -> Self: ...
    @property
    def mode(self) -> str:
        """How the next step is solved: "active-set" (updated Cholesky factors) or "krylov"
        (conjugate gradients on FFT products). ``mode="auto"`` chooses by the area's size:
        active sets below 1000 nodes; from 1000 to 3000 Krylov from rest and active sets once
        warm (after ``handover_steps``); Krylov above."""
    @property
    def handover_steps(self) -> int | None:
        """Steps from rest after which the stepper hands over from Krylov mode to active sets
        (None: its mode stays)."""
    @property
    def scheme(self) -> str:
        """The transport scheme of the local shift: "bdf3", "bdf2" or "paper" (its order ramps
        up from rest: BDF1 on the first step, BDF2 on the second)."""
    @property
    def rolling(self) -> str:
        """Each step's tangential problem: "transient" (non-steady, eq 8) or "steady" (steady
        rolling for the step's own pressure and creepages, warm-started from the last step:
        the quasi-steady contrast)."""
    def step(
        self,
        h: npt.NDArray[np.float64],
        *,
        creepage_x: float,
        creepage_y: float,
        spin_per_m: float,
        friction: float,
        approach_m: float | None = None,
        normal_force_N: float | None = None,
        compliance_m_N: float | None = None,
        tol: float = 1e-10,
        max_iter: int = 1000,
        want_gap: bool = True,
    ) -> tuple[NormalSolution, TangentialSolution]:
        """Normal problem for h (m) and exactly one of approach_m / normal_force_N (with
        compliance_m_N: approach_m is the free approach, as in ``ContactKernel.solve_normal``),
        then one transient tangential step (from rest on the first step) with the stepper's
        transport scheme. ``want_gap=False``: the gap is not computed (``NormalSolution.gap`` is
        then empty). Raises ConfigError naming a bad field, ConvergenceError (iterations,
        residual) if even the fallback fails."""
    def reset(self) -> None:
        """Back to rest: zero tractions, the transport's history cleared (its order ramps up
        again), factors dropped; the scheme kept."""
    def mark(self) -> None:
        """Remembers the history the next step reads (the earlier steps' tractions)."""
    def rewind(self) -> None:
        """Back to the history of the last ``mark()``: the next step is solved as if the steps
        since had not been taken (the warm starts are kept); ConfigError without a mark."""
    @property
    def stats(self) -> dict[str, int]:
        """steps, normal_passes, tangential_passes, factor_updates, refactorisations,
        normal_fallbacks, tangential_fallbacks."""
    @property
    def last_times_s(self) -> tuple[float, float]:
        """Wall times (s) of the last step's normal and tangential problems."""
    @property
    def total_times_s(self) -> tuple[float, float]:
        """Total wall times (s) in the normal and tangential problems."""

def archard_wear(
    pressure: npt.NDArray[np.float64],
    slip_x: npt.NDArray[np.float64],
    slip_y: npt.NDArray[np.float64],
    wear_coefficient: float,
    hardness_Pa: float,
) -> npt.NDArray[np.float64]:
    """Eq 18: dz_I = (k_w / H) p_I |S_I|, m per node for the step."""

@final
class TrackOperator:
    """Compiled time-domain operator of the cyclic track (``rust/track``, docs/track.md).

    Built by ``railcorr.track.CyclicTrack`` from its set-up arrays; not meant to be built by
    hand. Modes: w_n(x) = W_n cos(k_j x - phi_n), psi_n(x) = Psi_n sin(k_j x - phi_n),
    k_j = 2 pi j / L, phi_n in {0, pi/2}. State y = [d, d_dot], d = [q0 (n_modes), q1 (n_modes),
    u0 (n_sleepers), u1 (n_sleepers)] (rail modal coordinates, rail-seat displacements, m,
    down +). With the static correction (pad_a, r_grid, r_table all given) the pad forces are
    P = [k_p(e + R_sc F) + c_p e_dot] A, R linearly interpolated in the table over dx mod L.
    Invalid arguments raise ``railcorr.errors.ConfigError`` naming the argument.
    """

    n_modes: int
    n_sleepers: int
    state_size: int
    length_m: float
    static_correction: bool

    def __new__(
        cls,
        *,
        length_m: float,
        phi_seat: npt.NDArray[np.float64],
        harmonic: npt.NDArray[np.int64],
        phase_rad: npt.NDArray[np.float64],
        w_amp: npt.NDArray[np.float64],
        psi_amp: npt.NDArray[np.float64],
        omega2: npt.NDArray[np.float64],
        two_xi_omega: npt.NDArray[np.float64],
        sleeper_x_m: npt.NDArray[np.float64],
        inv_seat_mass: npt.NDArray[np.float64],
        railpad_stiffness_N_m: float,
        railpad_damping_Ns_m: float,
        ballast_stiffness_N_m: float,
        ballast_damping_Ns_m: float,
        pad_a: npt.NDArray[np.float64] | None = None,
        r_grid: npt.NDArray[np.float64] | None = None,
        r_table: npt.NDArray[np.float64] | None = None,
    ) -> Self:
        """phi_seat: (n_sleepers, n_modes) w_n at the seats; harmonic: j per mode; omega2:
        omega_n^2 (rad^2/s^2); two_xi_omega: 2 xi_n omega_n (1/s); inv_seat_mass: (2, 2) inverse
        seat mass matrix (1/kg); pad_a: (n_sleepers, n_sleepers) (I + k_p R_ss)^-1; r_grid,
        r_table: R (m/N) tabulated on [0, L] (m)."""
    def rhs(
        self,
        y: npt.NDArray[np.float64],
        forces_N: npt.NDArray[np.float64],
        positions_m: npt.NDArray[np.float64],
        rails: npt.NDArray[np.int64],
        out: npt.NDArray[np.float64] | None = None,
    ) -> npt.NDArray[np.float64]:
        """dy/dt (state_size,) under point forces (N, down +) at positions_m (in [0, L)) on
        rails (0/1); written into ``out`` (returned) if given. All arrays contiguous, 1-D."""
    def rail_kinematics(
        self,
        y: npt.NDArray[np.float64],
        positions_m: npt.NDArray[np.float64],
        rails: npt.NDArray[np.int64],
        forces_N: npt.NDArray[np.float64] | None = None,
    ) -> tuple[
        npt.NDArray[np.float64],
        npt.NDArray[np.float64],
        npt.NDArray[np.float64],
        npt.NDArray[np.float64],
    ]:
        """(w m, w_dot m/s, psi rad, psi_dot rad/s) at the points; forces_N: the forces acting
        at these points (used by the static correction only; None = none)."""

@final
class PassageLoop:
    """The time loop of one passage (``Passage.run``) in Rust (rust/interaction), built from the
    set-up dicts of ``railcorr.interaction.compiled``; the Kalker wheels' ``TransientStepper``s
    (in their rail set-ups) are borrowed for each ``advance``."""

    def __new__(cls, setup: dict[str, Any], rails: list[dict[str, Any]]) -> Self: ...
    def advance(self, n: int, *, threads: bool = False) -> int:
        """Up to n more steps with the GIL released (``threads``: the two contacts concurrently);
        returns the steps done. Errors name the step, the position and the rail."""
    @property
    def steps_done(self) -> int: ...
    @property
    def steps_total(self) -> int: ...
    def record(self) -> dict[str, Any]:
        """The recorded lap: (2, n_lap) arrays by variable name, ``position_m``,
        ``previous_normal_force_N`` (2, n_prev), ``contact_loss_steps``, ``loop_residual_m``."""
    def times(self) -> dict[str, float]:
        """Wall time (s) per part of the loop: contact, track, wheelset, wear, rest."""
    def wear_depth(self, rail: int) -> npt.NDArray[np.float64]:
        """Rail ``rail``'s accumulated wear depth (ny, nx), m."""
    def last_outcomes(
        self,
    ) -> (
        tuple[
            int,
            list[
                tuple[
                    float, float, float, float, float, float, float, npt.NDArray[np.float64] | None
                ]
            ],
        ]
        | None
    ):
        """The last step's (rail node of the centre, per rail (normal_force_N, force_x_N,
        force_y_N, spin_moment_Nm, approach_m, area_m2, pressure_centroid_m, wear at the
        contact points or None))."""
    def fastsim_steps(self, rail: int) -> int | None:
        """Steps rolled by the rail's FASTSIM grid since rest (None for a Kalker wheel)."""

@final
class TrackStepper:
    """The track's part of the passage loop alone (``TrackDynamics.blocks`` stepped as the
    compiled loop steps it), for checks against the Python loop's dense step: per step
    ``predict(x)``, then ``correct(n0, n1)`` with the normal forces on the rails."""

    def __new__(cls, setup: dict[str, Any]) -> Self: ...
    def predict(
        self, x_m: float
    ) -> tuple[
        tuple[float, float],
        tuple[float, float],
        tuple[tuple[float, float], tuple[float, float]],
        tuple[tuple[float, float], tuple[float, float]],
    ]:
        """The step's prediction with both contacts at x (m): (w*, ψ̇*, C_t, C_ψ) by rail."""
    def correct(self, n0: float, n1: float) -> tuple[tuple[float, float], tuple[float, float]]:
        """The step corrected with the normal forces (N) on rails 0 and 1: (w, ψ̇) by rail."""
    def state(
        self,
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """(d, v, a) in the internal coordinates (``TrackBlocks.from_internal`` maps them back)."""
