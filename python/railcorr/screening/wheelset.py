"""The wheelset's receptances at its two contact points (docs/screening.md §2).

From the time domain's own :class:`~railcorr.interaction.WheelsetDynamics`
(M q̈ + C q̇ + K q = B F; for the flexible wheelset the rotating modal model of the paper's
eq 3, with its gyroscopic and centrifugal terms at the speed's Ω): the Eulerian displacement
of the contact points u = Φ q and the convective part of their material velocity Φ_conv q
(Φ_conv = ΩΦ_θ), per unit contact force, eq S3:

    H_u(s) = Φ Z(s)⁻¹ B,   H_c(s) = Φ_conv Z(s)⁻¹ B,   Z(s) = s² M + s C + K.

Both wheels, all three directions: the 6 × 6 matrices hold the point receptances and the
cross-receptances between the wheels through the axle. Evaluated through the eigenvalues of the
first-order form (one eigen-decomposition per speed, then O(n) per frequency). The rigid-body
coordinates carry no stiffness (a free wheelset at these frequencies, as in the time domain);
a stiffness putting them at ``RIGID_REGULARISATION_HZ`` makes the eigenvectors complete and
changes the receptance by (f_reg/f)² (< 4e-6 above 5 Hz).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from railcorr.errors import ConfigError
from railcorr.interaction.vehicle import WheelsetDynamics
from railcorr.wheelset import WheelsetModel

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]

#: Frequency at which the rigid-body coordinates are held for the eigen-decomposition, Hz.
RIGID_REGULARISATION_HZ = 0.01


def at_speed(
    ref: WheelsetDynamics, model: WheelsetModel, ref_speed_kmh: float, speed_kmh: float
) -> WheelsetDynamics:
    """The flexible wheelset of ``ref`` (built by ``flexible_wheelset`` at ``ref_speed_kmh``) at
    another speed: eq 3's terms in Ω moved, C = D − 2ΩG̃, K = K̃ + Ω²C̃, f0 ∋ Ω²L̃, Φ_conv = ΩΦ_θ
    (the rest — modes, mass, loads — does not depend on the speed; building it again costs the
    finite-element mass integrals, seconds per speed)."""
    om0 = model.omega_rad_s(ref_speed_kmh)
    om = model.omega_rad_s(speed_kmh)
    mats = model.matrices
    d2 = om * om - om0 * om0
    return dataclasses.replace(
        ref,
        C=ref.C - 2.0 * (om - om0) * mats.G,  # eq 3
        K=ref.K + d2 * mats.C,
        f0=ref.f0 + d2 * mats.L,
        Phi_conv=ref.Phi_conv * (om / om0),
    )


class WheelsetReceptance:
    """H_u(s) and H_c(s) of a :class:`WheelsetDynamics` (module docs)."""

    def __init__(self, ws: WheelsetDynamics, *, check: bool = True) -> None:
        self.dynamics = ws
        n = ws.n_dof
        M, C, K = ws.M, ws.C, ws.K
        K = K + np.diag(np.where(ws.rigid, (2.0 * math.pi * RIGID_REGULARISATION_HZ) ** 2, 0.0)) * (
            np.diag(M)
        )
        Minv = np.linalg.inv(M)
        A = np.zeros((2 * n, 2 * n))
        A[:n, n:] = np.eye(n)
        A[n:, :n] = -Minv @ K
        A[n:, n:] = -Minv @ C
        lam, V = scipy.linalg.eig(A)
        Bin = np.vstack([np.zeros((n, 6)), Minv @ ws.B])
        self._lam = lam
        self._right = np.linalg.solve(V, Bin)  # (2n, 6)
        out = np.vstack([ws.Phi, ws.Phi_conv])  # (12, n)
        self._left = out @ V[:n]  # (12, 2n)
        if check:
            self._check(M, C, K)

    def _check(self, M: FloatArray, C: FloatArray, K: FloatArray) -> None:
        """The decomposition against a direct solve at a few frequencies (ill-conditioned
        eigenvectors would show here)."""
        ws = self.dynamics
        for f in (7.0, 95.0, 730.0):
            s = 2j * math.pi * f
            direct = np.vstack([ws.Phi, ws.Phi_conv]) @ np.linalg.solve(s * s * M + s * C + K, ws.B)
            got = self._eval(np.array([s]))[0]
            err = np.max(np.abs(got - direct)) / np.max(np.abs(direct))
            if not err < 1e-6:
                raise ConfigError(
                    "wheelset",
                    f"the modal decomposition of the wheelset's receptance is inaccurate "
                    f"({err:.2g} at {f:g} Hz)",
                )

    def _eval(self, s: ComplexArray) -> ComplexArray:
        g = 1.0 / (s[:, None] - self._lam[None, :])  # (n, 2n): the modal partial fractions
        return np.asarray((self._left[None, :, :] * g[:, None, :]) @ self._right)

    def receptance(self, s: ComplexArray) -> tuple[ComplexArray, ComplexArray]:
        """(H_u, H_c), each (n, 6, 6): contact displacement and convective velocity (m/N and
        m/s per N) at the Laplace variables ``s`` (n,) of the harmonic e^{iωt} (eq S3)."""
        s = np.atleast_1d(np.asarray(s, dtype=complex))
        H = self._eval(s)
        return H[:, :6], H[:, 6:]
