"""The track under a moving harmonic load, averaged over the sleeper bay (docs/screening.md §3).

The contact moves at V over :class:`~railcorr.track.CyclicTrack` (the time domain's own model:
the kept rail modes, the truncated modes' quasi-static flexibility, the pads with their
damper on the modal compression, the sleepers). A load N̂ e^{iωt} riding at x = Vt excites
each rail harmonic e^{iκ_p x} (κ_p = 2πp/L) at the Doppler-shifted frequency Ω_p = ω − κ_p V
(eq S5); the sleepers couple harmonics whose indices differ by a multiple of the number of bays
N_s (Bloch classes, eq S6). Read back under the moving load, harmonic p returns at ω only from
itself: that part is the **time-invariant response**, the average over a bay of the linear
periodically time-varying system; the rest returns at ω ± n·2πV/d (the sleeper-passing
sidebands, the parametric excitation the linear model leaves out). Per harmonic (eq S7)

    w_p = f_p I − N_s f_p g_p Y_p⁻¹,   f_p = Σ_b c_b/D_b + ρ_p,   g_p = k_p* Σ_b c_b/D_b + k_p ρ_p,
    Y_p = (1 + N_s Σ_{p' ∈ class(p)} g_p') I + k_p* σ,

all at s(Ω_p): c_b = W_b²/2 (W_0² for the rigid mode) and D_b = s² + 2ζω_b s + ω_b² of the kept
modes of harmonic p, ρ_p the truncated modes' static flexibility of that harmonic (its
circulant sum over a class is the DFT of R(x) at the sleeper offsets), σ the 2×2 seat
receptance of one sleeper (both rails), k_p* = k_p + s c_p. The rail deflection under the load
per force is α = Σ_p w_p (eq S8), the section rotation rate
ψ̇ = Σ_p s_p (−i sgn p Ψ_b/W_b) (c_b/D_b)[I − N_s g_p Y_p⁻¹] − V Q′(0) I (eq S9, the last term
the truncated modes' rotation carried with the load, as the time domain has it).

``dt_s`` replaces s = iΩ by the trapezoidal rule's s = (2/Δt) i tan(ΩΔt/2) (eq S10), the exact
steady-state response of the time domain's Newmark step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from railcorr.errors import ConfigError
from railcorr.track import CyclicTrack

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]

#: Truncated harmonics summed explicitly beyond the kept ones, in bays' worth of harmonics; the
#: rest enter through R(0) only (their pad coupling, O(Σ ρ_p²), falls as p⁻³): measured on the
#: default track, 1 period against 6 changes α by 2.6e-5 of its largest value, ψ̇ by 3e-16.
EXTRA_PERIODS = 1


def laplace(omega_rad_s: ArrayLike, dt_s: float | None) -> ComplexArray:
    """s for a steady harmonic e^{iΩt}: iΩ, or the trapezoidal rule's (2/Δt) i tan(ΩΔt/2)."""
    w = np.asarray(omega_rad_s, dtype=float)
    if dt_s is None:
        return np.asarray(1j * w)
    return np.asarray((2.0j / dt_s) * np.tan(0.5 * w * dt_s))  # eq S10


@dataclass(frozen=True, eq=False)
class TrackReceptance:
    """The bay-averaged track at the moving contact, per frequency: ``alpha`` (n, 2, 2) the
    deflection of rail r (down +, m) per newton on rail r' (down +); ``psi_dot`` (n, 2, 2) the
    section rotation rate of rail r under the contact (rad/s per N)."""

    alpha: ComplexArray
    psi_dot: ComplexArray


class MovingTrack:
    """Precomputed harmonics of a :class:`CyclicTrack` for :meth:`receptance` (module docs)."""

    def __init__(self, track: CyclicTrack, *, extra_periods: int = EXTRA_PERIODS) -> None:
        self.track = track
        p = track.params
        md = track.modes
        L = track.length_m
        ns = track.layout.n_sleepers
        self.n_sleepers = ns
        self.length_m = L
        self.spacing_m = p.sleeper_spacing_m
        self.kp = p.railpad_stiffness_N_m
        self.cp = p.railpad_damping_Ns_m
        self.kb = p.ballast_stiffness_N_m
        self.cb = p.ballast_damping_Ns_m
        m_seat = track.seat_mass
        # in-phase / anti-phase seat masses (identical seats: equal diagonal)
        self.m_plus = float(m_seat[0, 0] + m_seat[0, 1])
        self.m_minus = float(m_seat[0, 0] - m_seat[0, 1])
        zeta = p.rail_damping_ratio
        # kept modes by harmonic: one cos/sin pair (both members) gives harmonics ±j
        j_kept = int(md.j.max())
        corr = track.static_correction
        p_max = j_kept + (extra_periods * ns if corr else 0)
        harm = np.arange(-p_max, p_max + 1)
        self.harmonic = harm
        self.kappa = 2.0 * math.pi * harm / L
        # the kept branches per harmonic (flexural; shear only above its cut-on)
        nb = int(md.branch[md.W != 0.0].max()) + 1
        c = np.zeros((harm.size, nb))
        om = np.zeros((harm.size, nb))
        ratio = np.zeros((harm.size, nb))
        sel = md.phase_rad == 0.0  # one member per pair (and the rigid j = 0 mode)
        for jj, br, W, Psi, w in zip(
            md.j[sel], md.branch[sel], md.W[sel], md.Psi[sel], md.omega_rad_s[sel], strict=True
        ):
            if W == 0.0:
                continue  # j = 0 shear: a uniform rotation, not loaded by a vertical force
            for sign in (1, -1) if jj > 0 else (1,):
                i = int(sign * jj + p_max)
                c[i, br] = 0.5 * W * W if jj > 0 else W * W
                om[i, br] = w
                ratio[i, br] = Psi / W
        self.c = c
        self.omega_b = om
        self.two_zeta_omega = 2.0 * zeta * om
        self.psi_ratio = ratio
        self.kept = c > 0.0
        # truncated static flexibility per harmonic (zero for the rigid harmonic): ρ_p
        rho = np.zeros(harm.size)
        if corr:
            rail = p.rail
            k = np.abs(self.kappa[harm != 0])
            full = (1.0 / L) * (
                1.0 / (rail.bending_stiffness_N_m2 * k**4) + 1.0 / (rail.shear_stiffness_N * k**2)
            )
            with np.errstate(divide="ignore", invalid="ignore"):
                kept_static = np.where(om > 0.0, c / np.where(om > 0.0, om, 1.0) ** 2, 0.0)
            rho[harm != 0] = full - kept_static[harm != 0].sum(axis=1)
        self.rho = rho
        # Bloch class of each harmonic and the circulant sum of the truncated flexibility per
        # class: N_s Σ_{p∈β} ρ_p = Σ_s R(s d) e^{−iκ_β s d} (all truncated harmonics, exact)
        self.bloch = np.mod(harm, ns)
        if corr:
            r_s = track.modes.residual_flexibility(p.rail, np.arange(ns) * self.spacing_m)
            self.rho_class = np.real(np.fft.fft(r_s)) / ns  # Σ_{p∈β} ρ_p, real (R even)
            self.r0 = float(track.modes.residual_flexibility(p.rail, np.array([0.0]))[0])
            self.c_psi_per_V = -float(md.residual_rotation_slope(p.rail))
        else:
            self.rho_class = np.zeros(ns)
            self.r0 = 0.0
            self.c_psi_per_V = 0.0
        # the kept harmonics of each Bloch class (for the class sums at another harmonic's Ω)
        members = [np.flatnonzero(self.kept.any(axis=1) & (self.bloch == b)) for b in range(ns)]
        width = max(1, max(len(mm) for mm in members))
        self.class_members = np.full((ns, width), -1, dtype=np.int64)
        for b, mm in enumerate(members):
            self.class_members[b, : len(mm)] = mm
        # per branch (and per class member) the rows (c, ω², 2ζω) over the harmonics, a zero c
        # (with ω² = 1, never singular) where a harmonic has no such mode
        self._own = []
        self._own_rot = []
        for b in range(nb):
            has = self.kept[:, b]
            row = (
                np.where(has, c[:, b], 0.0)[None],
                np.where(has, om[:, b] ** 2, 1.0)[None],
                np.where(has, self.two_zeta_omega[:, b], 0.0)[None],
            )
            self._own.append(row)
            rot = -1j * np.sign(harm) * ratio[:, b]
            self._own_rot.append((*row, rot[None]))
        self._members = []
        mem = self.class_members[self.bloch]  # (P, width)
        for col in range(mem.shape[1]):
            idx = mem[:, col]
            ok = idx >= 0
            ii = np.where(ok, idx, 0)
            for b in range(nb):
                has = ok & self.kept[ii, b]
                self._members.append(
                    (
                        np.where(has, c[ii, b], 0.0)[None],
                        np.where(has, om[ii, b] ** 2, 1.0)[None],
                        np.where(has, self.two_zeta_omega[ii, b], 0.0)[None],
                    )
                )

    def receptance(
        self, omega_rad_s: ArrayLike, speed_m_s: float, *, dt_s: float | None = None
    ) -> TrackReceptance:
        """Bay-averaged deflection and rotation-rate receptances at the moving contact (eqs S5–S9).

        ``omega_rad_s`` (n,) > 0 the frequencies in the contact's frame (ω = kV), ``speed_m_s``
        V ≥ 0, ``dt_s`` the time step of the trapezoidal rule (None: continuous time)."""
        w = np.atleast_1d(np.asarray(omega_rad_s, dtype=float))
        if not np.all(np.isfinite(w)) or np.any(w <= 0.0):
            raise ConfigError("omega_rad_s", "frequencies must be finite and > 0")
        V = float(speed_m_s)
        ns = self.n_sleepers
        Om = w[:, None] - self.kappa[None, :] * V  # eq S5: Ω_p = ω − κ_p V
        s = laplace(Om, dt_s)  # (n, P)
        s2 = s * s
        # Σ_b c_b/D_b of each harmonic at its own Ω, and of its class's kept members at that Ω
        m_sum = np.zeros_like(s)
        for c, om2, tzo in self._own:
            m_sum += c / (s2 + tzo * s + om2)
        cls_modal = np.zeros_like(s)
        for c, om2, tzo in self._members:
            cls_modal += c / (s2 + tzo * s + om2)
        kp_s = self.kp + s * self.cp  # k_p*(s)
        f = m_sum + self.rho[None]
        g = kp_s * m_sum + self.kp * self.rho[None]
        G = kp_s * cls_modal + self.kp * self.rho_class[self.bloch][None]
        kb_s = self.kb + s * self.cb
        sig_p = 1.0 / (kb_s + s2 * self.m_plus)
        sig_m = 1.0 / (kb_s + s2 * self.m_minus)
        Y_p = 1.0 + ns * G + kp_s * sig_p  # eq S7 (in-phase rails)
        Y_m = 1.0 + ns * G + kp_s * sig_m  # (anti-phase rails)
        fg = ns * f * g
        wp = f - fg / Y_p
        wm = f - fg / Y_m
        # the truncated harmonics beyond p_max: their direct part, R(0) less those summed
        tail = self.r0 - float(self.rho.sum())
        a_p = wp.sum(axis=1) + tail  # eq S8
        a_m = wm.sum(axis=1) + tail
        modal_psi = np.zeros_like(s)
        for c, om2, tzo, rot in self._own_rot:
            modal_psi += rot * c / (s2 + tzo * s + om2)
        modal_psi *= s  # Σ_b s (−i sgn p Ψ_b/W_b) c_b/D_b
        c_psi = self.c_psi_per_V * V
        gns = ns * g
        r_p = (modal_psi * (1.0 - gns / Y_p)).sum(axis=1) + c_psi  # eq S9
        r_m = (modal_psi * (1.0 - gns / Y_m)).sum(axis=1) + c_psi
        return TrackReceptance(_rails(a_p, a_m), _rails(r_p, r_m))


def _rails(plus: ComplexArray, minus: ComplexArray) -> ComplexArray:
    """(n, 2, 2) over the rails from the in-phase and anti-phase parts."""
    out = np.empty((plus.size, 2, 2), dtype=complex)
    out[:, 0, 0] = out[:, 1, 1] = 0.5 * (plus + minus)
    out[:, 0, 1] = out[:, 1, 0] = 0.5 * (plus - minus)
    return out
