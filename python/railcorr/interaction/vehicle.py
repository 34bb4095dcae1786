"""The vehicle of the interaction: the wheelset with its share of the car body's weight.

Two models with one interface (:class:`WheelsetDynamics`), a linear second-order system
M q̈ + C q̇ + K q = f₀ + B F with the contact forces F (6: x, y, z on wheel 0, then wheel 1, on the
wheelset, project frame) and the static loads f₀ (journals, gravity, centrifugal):

* ``flexible`` — the rotating modal model of the paper's eq 3,
  q̈ − 2ΩG̃ q̇ + (K̃ + Ω²C̃) q = Q + Ω²L̃ with modal damping, Q = Φ(x_c)ᵀ F: M = I,
  C = diag(2ξω) − 2ΩG̃, K = K̃ + Ω²C̃ (:mod:`railcorr.wheelset`);
* ``rigid`` — bounce z (up) and roll θ (about +x) of a rigid wheelset (Table 2's mass and roll
  inertia).

Outputs at the contact points (fixed in space, Eulerian): the displacement u = Φ_c q and the
material velocity v = Φ_c q̇ + ΩΦ_θ,c q (the convective term matters for the creepages,
docs/wheelset.md).

Wheel i is wheelset contact index i (0 at y = −y_c, 1 at y = +y_c, project frame: x forward,
y left, z up). Rail r of the track sits on the left (+y) for r = 0 (the low rail of a left-hand
curve, the inner wheel: paper Figure 7): :data:`WHEEL_OF_RAIL` = (1, 0).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from railcorr.errors import ConfigError
from railcorr.sections import Vehicle
from railcorr.wheelset import BuiltWheelset, fe_mass_properties, modal_functions

FloatArray = NDArray[np.float64]

#: Wheelset contact index of the wheel running on rail r (rail 0 = low rail, on the +y side).
WHEEL_OF_RAIL = (1, 0)
#: Rail under wheelset contact index i.
RAIL_OF_WHEEL = (1, 0)


@dataclass(frozen=True, eq=False)
class WheelsetDynamics:
    """The wheelset as M q̈ + C q̇ + K q = f0 + B F, with contact outputs (see module docstring).

    ``B`` (n, 6) maps the contact forces on the wheelset (x, y, z at contact 0, then 1) to
    generalised forces; ``Phi`` (6, n) gives the contact-point displacements, ``Phi_conv`` (6, n)
    the convective velocity ΩΦ_θ (zero for the rigid model). ``f0`` holds the journal loads,
    gravity and the centrifugal load of the undeformed shape; ``rigid`` flags the rigid-body
    coordinates, which carry no stiffness; ``contact_y_m`` the lateral positions of the contacts,
    ``mass_kg`` the total mass.
    """

    kind: str
    M: FloatArray
    C: FloatArray
    K: FloatArray
    f0: FloatArray
    B: FloatArray
    Phi: FloatArray
    Phi_conv: FloatArray
    rigid: NDArray[np.bool_]
    contact_y_m: FloatArray
    rolling_radius_m: float
    mass_kg: float

    @property
    def n_dof(self) -> int:
        return int(self.M.shape[0])

    def vertical_only(self) -> WheelsetDynamics:
        """The same wheelset seen only vertically at the contacts: the creep forces do not act
        on it and its tangential motion does not enter the creepages (a check of the coupling:
        with it the vertical response is the receptance estimate alone)."""
        Phi = self.Phi.copy()
        Phi[[0, 1, 3, 4]] = 0.0
        return dataclasses.replace(
            self, Phi=Phi, B=np.ascontiguousarray(Phi.T), Phi_conv=np.zeros_like(self.Phi_conv)
        )

    def static_state(
        self, contact_forces_N: FloatArray, approach_target_m: FloatArray
    ) -> FloatArray:
        """Static displacements under ``contact_forces_N`` (6,) with the rigid coordinates set so
        that the contact points sit at the vertical positions ``approach_target_m`` (2,) (u_z,
        up +). The flexible part solves K q = f0 + B F (+ the balancing loads of the rigid
        modes, see :meth:`balancing_force`)."""
        f = self.f0 + self.B @ contact_forces_N + self.balancing_force(contact_forces_N)
        q = np.zeros(self.n_dof)
        flex = ~self.rigid
        if flex.any():
            q[flex] = np.linalg.solve(self.K[np.ix_(flex, flex)], f[flex])
        # rigid coordinates: the two vertical contact displacements (bounce and roll)
        z = np.array([2, 5])
        Az = self.Phi[z][:, self.rigid]
        rhs = approach_target_m - self.Phi[z][:, flex] @ q[flex]
        q[self.rigid] = np.linalg.lstsq(Az, rhs, rcond=None)[0]
        return q

    def balancing_force(self, contact_forces_N: FloatArray) -> FloatArray:
        """Constant generalised forces on the rigid modes that hold the static loads in
        equilibrium: the primary suspension's reaction to the mean creep forces (longitudinal,
        lateral, yaw) and the brake/drive torque on the spin. Zero on the flexible modes."""
        f = self.f0 + self.B @ contact_forces_N
        out = np.zeros(self.n_dof)
        out[self.rigid] = -f[self.rigid]
        return out

    def static_normal_forces(self, tangential_N: FloatArray) -> FloatArray:
        """The normal forces (2,) of the static equilibrium of the rigid wheelset under f0 and the
        tangential contact forces (6, their z entries ignored): bounce and roll balance."""
        F = np.array(tangential_N, dtype=float)
        F[[2, 5]] = 0.0
        f = self.f0 + self.B @ F
        Bz = self.B[np.ix_(self.rigid, np.array([2, 5]))]
        N, *_ = np.linalg.lstsq(Bz, -f[self.rigid], rcond=None)
        resid = Bz @ N + f[self.rigid]
        # only bounce and roll can be balanced by normal forces; the rest is the suspension's
        vertical = np.abs(Bz).sum(axis=1) > 1e-12 * np.abs(Bz).max()
        if np.abs(resid[vertical]).max(initial=0.0) > 1e-9 * max(np.abs(f).max(), 1.0):
            raise ConfigError("vehicle", "the static loads cannot be carried by the two contacts")
        return np.asarray(N)


def flexible_wheelset(built: BuiltWheelset, vehicle: Vehicle) -> WheelsetDynamics:
    """The rotating modal wheelset (eq 3) at the vehicle's speed, with its static loads."""
    m = built.model
    Om = m.omega_rad_s(vehicle.speed_kmh)
    mats = m.matrices
    n = m.n_modes
    M = np.eye(n)
    C = np.diag(2.0 * m.damping_ratio * m.modes.omega) - 2.0 * Om * mats.G  # eq 3
    K = np.diag(mats.K) + Om * Om * mats.C  # eq 3: K̃ + Ω²C̃
    mass = fe_mass_properties(m.modes).mass
    g = vehicle.gravity_m_s2
    journal = (vehicle.axle_load_N - mass * g) / 2.0
    if journal < 0.0:
        raise ConfigError(
            "vehicle.axle_load_N",
            f"{vehicle.axle_load_N:g} N is less than the wheelset's own weight ({mass * g:.4g} N)",
        )
    f0 = Om * Om * mats.L  # eq 3: centrifugal load of the undeformed shape
    f0 = f0 + np.einsum("pcm,c->m", m.journal_phi, np.array([0.0, 0.0, -journal]))
    # gravity acts on the rigid translations only (flexible modes are M-orthogonal to them)
    phi_cm, _ = modal_functions(m.modes, 0.0, 0.0, np.pi)
    rigid = np.asarray(m.modes.rigid, dtype=bool)
    f0 = f0 + np.where(rigid, mass * (phi_cm.T @ np.array([0.0, 0.0, -g])), 0.0)
    Phi = m.contact_phi.reshape(6, n)
    return WheelsetDynamics(
        kind="flexible",
        M=M,
        C=C,
        K=K,
        f0=f0,
        B=np.ascontiguousarray(Phi.T),
        Phi=np.ascontiguousarray(Phi),
        Phi_conv=np.ascontiguousarray(Om * m.contact_phi_theta.reshape(6, n)),
        rigid=rigid,
        contact_y_m=np.asarray(m.contact_y, dtype=float),
        rolling_radius_m=float(m.rolling_radius),
        mass_kg=float(mass),
    )


def rigid_wheelset(
    vehicle: Vehicle, contact_y_m: tuple[float, float], rolling_radius_m: float
) -> WheelsetDynamics:
    """Bounce z (up) and roll θ (about +x) of a rigid wheelset (paper Table 2).

    Contact i at (0, y_i, −r0) moves by u = (0, r0 θ, z + y_i θ) (ω × r for ω = θ̇ e_x); the
    generalised forces of F are Q_z = F_z, Q_θ = y_i F_z + r0 F_y.
    """
    m, J = vehicle.wheelset_mass_kg, vehicle.wheelset_roll_inertia_kg_m2
    g = vehicle.gravity_m_s2
    if vehicle.axle_load_N < m * g:
        raise ConfigError(
            "vehicle.axle_load_N",
            f"{vehicle.axle_load_N:g} N is less than the wheelset's own weight ({m * g:.4g} N, "
            "vehicle.wheelset_mass_kg)",
        )
    r0 = float(rolling_radius_m)
    Phi = np.zeros((6, 2))
    for i, yi in enumerate(contact_y_m):
        Phi[3 * i + 1] = (0.0, r0)
        Phi[3 * i + 2] = (1.0, yi)
    f0 = np.array([-vehicle.axle_load_N, 0.0])  # journals (axle load − m g) + gravity m g
    return WheelsetDynamics(
        kind="rigid",
        M=np.diag([m, J]),
        C=np.zeros((2, 2)),
        K=np.zeros((2, 2)),
        f0=f0,
        B=np.ascontiguousarray(Phi.T),
        Phi=Phi,
        Phi_conv=np.zeros((6, 2)),
        rigid=np.array([True, True]),
        contact_y_m=np.asarray(contact_y_m, dtype=float),
        rolling_radius_m=r0,
        mass_kg=float(m),
    )
