"""Campbell diagram of the rotating wheelset: frequencies against speed, whirl, crossings.

For harmonic ``n >= 1`` the c and s members of each shape combine into travelling waves. With
``w = q_c + i q_s`` eq. (3) (free, undamped) becomes ``ẅ − 2iΩγẇ + (K̃ + Ω²C̃_n)w = 0``, whose
solutions ``w = W e^{iωt}`` satisfy the real quadratic eigenproblem

``ω² W = (K̃ + Ω² C̃_n) W + 2Ωω γ W``.

A root ``ω > 0`` is a wave ``cos(nθ − ωt)`` travelling with the rotation (forward whirl); a root
``ω < 0`` is the backward wave of frequency ``|ω|``. So for a single shape
``ω = ±Ωg + √(Ω²g² + ω0² − Ω²|C̃|)``; for an out-of-plane disc mode (g = n, C̃ = −n²) exactly
``ω0 ± nΩ``. Harmonic ``n = 0`` (axial/radial coupled with torsion by G̃) is solved as a
first-order system and has no whirl. Branches are tracked across speed by the MAC of their
eigenvectors (Hungarian assignment), so crossing lines keep their identity.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from scipy.optimize import linear_sum_assignment

from railcorr.errors import ConfigError
from railcorr.results import Results
from railcorr.wheelset.fe import FloatArray
from railcorr.wheelset.rotating import WheelsetModel

OMEGA_MIN = 1e-6  # rad/s, used in place of Ω = 0


@dataclass(frozen=True)
class Branch:
    """One tracked line: ``label`` (unique), ``n``, ``type``, ``whirl`` (``"forward"``,
    ``"backward"`` or None for n = 0), frequencies ``f_Hz`` at each speed."""

    label: str
    n: int
    type: str
    whirl: str | None
    f_Hz: FloatArray


@dataclass(frozen=True)
class Crossing:
    """Two branches meeting: speed (km/h), frequency (Hz), excited wavelength λ = V/f (m)."""

    modes: tuple[str, str]
    speed_kmh: float
    f_Hz: float
    wavelength_m: float


@dataclass(frozen=True)
class Campbell(Results):
    """Frequencies of the rotating wheelset against vehicle speed (Ω = V / r0): a results object.

    Attributes
    ----------
    speed_kmh : ndarray (S,)
        Vehicle speeds, km/h.
    branches : tuple of Branch
        The tracked lines (frequencies in Hz at each speed).
    rolling_radius_m : float
        r0 (m) of the model (NaN if unknown).
    """

    FORMAT: ClassVar[str] = "railcorr.wheelset.Campbell/1"

    speed_kmh: FloatArray
    branches: tuple[Branch, ...]
    rolling_radius_m: float = math.nan

    def branch(self, label: str) -> Branch:
        """The branch with this label (ConfigError if unknown)."""
        for b in self.branches:
            if b.label == label:
                return b
        raise ConfigError("label", f"no Campbell branch {label!r}")

    def crossings(self, f_min_Hz: float = 1.0, f_max_Hz: float = math.inf) -> list[Crossing]:
        """The crossings of :func:`find_crossings` in ``[f_min_Hz, f_max_Hz]``."""
        return find_crossings(self, f_min_Hz, f_max_Hz)

    def to_dict(self) -> dict[str, Any]:
        """``{"speed_kmh", "rolling_radius_m", "modes": [{"label", "n", "type", "whirl",
        "f_Hz"}]}`` (the keys of ``railcorr wheelset campbell --json``)."""
        return {
            "speed_kmh": self.speed_kmh.tolist(),
            "rolling_radius_m": self.rolling_radius_m,
            "modes": [
                {
                    "label": br.label,
                    "n": br.n,
                    "type": br.type,
                    "whirl": br.whirl,
                    "f_Hz": br.f_Hz.tolist(),
                }
                for br in self.branches
            ],
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Campbell:
        """Rebuild from :meth:`to_dict`'s output."""
        sp = np.asarray(data["speed_kmh"], dtype=float)
        branches = []
        for m in data["modes"]:
            f = np.asarray([math.nan if x is None else x for x in m["f_Hz"]], dtype=float)
            if f.shape != sp.shape:
                raise ValueError(f"line {m['label']!r} has {f.size} values for {sp.size} speeds")
            branches.append(Branch(str(m["label"]), int(m["n"]), str(m["type"]), m["whirl"], f))
        rr = data.get("rolling_radius_m")
        return cls(sp, tuple(branches), math.nan if rr is None else float(rr))

    def plot(
        self,
        ax: Any = None,
        *,
        f_range_Hz: tuple[float, float] | None = None,
        wavelengths_m: tuple[float, ...] = (),
        crossings: list[Crossing] | None = None,
    ) -> Any:
        """Draw like the paper's Figure 3 and return the axes.

        Forward whirl solid, backward dotted, colour by mode type; optional zoom ``f_range_Hz``
        (Hz), constant-wavelength guide lines f = V/λ (``wavelengths_m``, m) and crossing
        markers. Draws on ``ax`` or on a new figure (:func:`railcorr.plotting.axes`).
        """
        from railcorr import plotting

        ax = plotting.axes(ax, figsize=(8.0, 6.0))
        _draw_campbell(ax, self, f_range_Hz, wavelengths_m, crossings)
        return ax


def _mac(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """MAC_ij = |a_iᴴ b_j|² / (|a_i|² |b_j|²) between columns."""
    num = np.abs(a.conj().T @ b) ** 2
    den = np.outer(np.sum(np.abs(a) ** 2, axis=0), np.sum(np.abs(b) ** 2, axis=0)) + 1e-300
    return np.asarray(num / den)


def _dominant(W0: np.ndarray) -> np.ndarray:
    """For each root (column), the mode it is made of: one-to-one (Hungarian) assignment
    maximising the normalised participation |W_ik|² / Σ_i |W_ik|²."""
    P = np.abs(W0) ** 2
    P = P / (P.sum(axis=0, keepdims=True) + 1e-300)
    rows, cols = linear_sum_assignment(-P)
    dom = np.empty(W0.shape[1], dtype=np.int64)
    dom[cols] = rows
    return dom


def _track(vecs: list[np.ndarray], freqs: list[np.ndarray]) -> np.ndarray:
    """Reorder the roots at each speed to follow the branches of the first speed: (S, m)."""
    out = np.empty((len(freqs), len(freqs[0])))
    prev = vecs[0]
    out[0] = freqs[0]
    for k in range(1, len(freqs)):
        _, col = linear_sum_assignment(-_mac(prev, vecs[k]))
        out[k] = freqs[k][col]
        prev = vecs[k][:, col]
    return out


def _block_roots_pair(
    K: FloatArray, C: FloatArray, gam: FloatArray, Om: float
) -> tuple[FloatArray, np.ndarray, FloatArray, np.ndarray]:
    """Forward and backward roots (Hz, ascending per set) and eigenvectors W of one n >= 1 block."""
    m = len(K)
    A = np.zeros((2 * m, 2 * m))
    A[:m, m:] = np.eye(m)
    A[m:, :m] = np.diag(K) + Om * Om * C  # eq 3: K̃ + Ω²C̃ (w = q_c + i q_s, e^{iωt})
    A[m:, m:] = 2.0 * Om * gam  # eq 3: −2ΩG̃ q̇ → 2Ωωγ
    lam, V = np.linalg.eig(A)
    lam = lam.real
    order = np.argsort(-lam)
    fwd, bwd = order[:m], order[m:]
    Wf, Wb = V[:m, fwd].real, V[:m, bwd].real
    # Clip round-off (±1e-12) of the zero roots so that no frequency is negative.
    f_f = np.maximum(lam[fwd], 0.0) / (2 * math.pi)
    f_b = np.maximum(-lam[bwd], 0.0) / (2 * math.pi)
    return f_f, Wf, f_b, Wb


def _block_roots_zero(
    K: FloatArray, C: FloatArray, G: FloatArray, Om: float
) -> tuple[FloatArray, np.ndarray]:
    """Roots (Hz) and eigenvectors of the n = 0 block ``q̈ − 2ΩGq̇ + (K + Ω²C)q = 0``."""
    m = len(K)
    A = np.zeros((2 * m, 2 * m))
    A[:m, m:] = np.eye(m)
    A[m:, :m] = -(np.diag(K) + Om * Om * C)  # eq 3: q̈ = −(K̃ + Ω²C̃) q + 2ΩG̃ q̇
    A[m:, m:] = 2.0 * Om * G  # eq 3
    lam, V = np.linalg.eig(A)
    order = np.argsort(-lam.imag)[:m]
    return np.abs(lam[order].imag) / (2 * math.pi), V[:m, order]


#: Dense eigen-solution with vectors: ≈ 25 (2m)³ flops at ≈ 1 GFlop/s (one core, with margin).
_EIG_S_PER_DIM3 = 2.5e-8
CAMPBELL_TIME_LIMIT_S = 3600.0


def _check_budget(ms: Any, n_speeds: int) -> None:
    """Refuse, up front, a diagram that needs more memory or time than the machine has."""
    from railcorr import _validation as v

    dims = [int(np.sum(ms.n == n)) for n in np.unique(ms.n).tolist()]
    t = n_speeds * sum(_EIG_S_PER_DIM3 * float(2 * m) ** 3 for m in dims)
    mem = 16.0 * n_speeds * sum(float(m) ** 2 for m in dims)  # the eigenvectors kept per speed
    what = f"a Campbell diagram of {ms.n_modes} modes at {n_speeds} speeds"
    v.memory_budget("speed_kmh", mem, what)
    v.time_budget("speed_kmh", t, what, limit_s=CAMPBELL_TIME_LIMIT_S)


def campbell(model: WheelsetModel, speed_kmh: FloatArray) -> Campbell:
    """Campbell diagram over the speeds, all modes of the model, tracked by MAC.

    Parameters
    ----------
    model : WheelsetModel
        The rotating modal model (eq 3).
    speed_kmh : array (S,)
        Vehicle speeds (km/h, finite, >= 0); Ω = V/r0.

    Returns
    -------
    Campbell
        The tracked lines (Hz) with their whirl and labels.

    Raises
    ------
    ConfigError
        Bad speeds, or a diagram beyond this machine's memory or :data:`CAMPBELL_TIME_LIMIT_S`.
    """
    sp = np.asarray(speed_kmh, dtype=float)
    if sp.ndim != 1 or sp.size < 1 or not np.all(np.isfinite(sp)) or np.any(sp < 0):
        raise ConfigError("speed_kmh", "expected a non-empty list of finite speeds >= 0 km/h")
    ms, lab, mats = model.modes, model.labels, model.matrices
    _check_budget(ms, sp.size)
    # Ω = 0 exactly makes the rigid tilt roots defective (double zero): solve at a negligible
    # Ω (1e-6 rad/s, shifts below 1e-6 Hz) so that eigenvectors and whirl labels are defined.
    Oms = np.maximum([model.omega_rad_s(s) for s in sp], OMEGA_MIN)
    # Rigid modes with no coupling at all (translations) stay at 0 Hz and are left out of the
    # eigenproblems (their roots are defective).
    free = (mats.K == 0.0) & np.all(mats.G == 0.0, axis=1) & np.all(mats.C == 0.0, axis=1)
    branches: list[Branch] = []
    for i in np.nonzero(free)[0].tolist():
        if ms.n[i] == 0 or ms.family[i] == "c":
            whirls: tuple[str | None, ...] = (None,) if ms.n[i] == 0 else ("forward", "backward")
            for wh in whirls:
                name = str(lab.label[i]) + (f" {wh}" if wh else "")
                branches.append(Branch(name, int(ms.n[i]), str(lab.type[i]), wh, np.zeros(len(sp))))
    for n in np.unique(ms.n).tolist():
        if n == 0:
            idx = np.nonzero((ms.n == 0) & ~free)[0]
            if not idx.size:
                continue
            K, C, G = mats.K[idx], mats.C[np.ix_(idx, idx)], mats.G[np.ix_(idx, idx)]
            fs, vs = [], []
            for Om in Oms:
                f, Vv = _block_roots_zero(K, C, G, Om)
                fs.append(f)
                vs.append(Vv)
            F = _track(vs, fs)
            dom = _dominant(vs[0])
            for k in range(len(idx)):
                i = idx[dom[k]]
                branches.append(Branch(str(lab.label[i]), 0, str(lab.type[i]), None, F[:, k]))
            continue
        ic = np.nonzero((ms.n == n) & (ms.family == "c") & ~free)[0]
        is_ = np.nonzero((ms.n == n) & (ms.family == "s") & ~free)[0]
        if not ic.size:
            continue
        K = mats.K[ic]
        C = mats.C[np.ix_(ic, ic)]
        gam = -mats.G[np.ix_(ic, is_)]
        ff, vf, fb, vb = [], [], [], []
        for Om in Oms:
            a, b, c, d = _block_roots_pair(K, C, gam, Om)
            ff.append(a)
            vf.append(b)
            fb.append(c)
            vb.append(d)
        for whirl, fs, vs in (("forward", ff, vf), ("backward", fb, vb)):
            F = _track(vs, fs)
            dom = _dominant(vs[0])
            for k in range(len(ic)):
                i = ic[dom[k]]
                branches.append(
                    Branch(f"{lab.label[i]} {whirl}", n, str(lab.type[i]), whirl, F[:, k])
                )
    # Unique labels (duplicates get a counter).
    seen: dict[str, int] = {}
    uniq: list[Branch] = []
    for br in branches:
        cnt = seen.get(br.label, 0)
        seen[br.label] = cnt + 1
        uniq.append(
            br if cnt == 0 else Branch(f"{br.label} [{cnt + 1}]", br.n, br.type, br.whirl, br.f_Hz)
        )
    uniq.sort(key=lambda br: (float(br.f_Hz[0]), br.label))
    return Campbell(sp, tuple(uniq), float(model.rolling_radius))


def find_crossings(
    c: Campbell,
    f_min_Hz: float = 1.0,
    f_max_Hz: float = math.inf,
    include_rigid: bool = False,
) -> list[Crossing]:
    """Where two branches meet (sign change of their difference between two speeds, linearly
    interpolated), with the wavelength λ = V/f that would excite them, sorted by speed.

    Only lines of different harmonics or opposite whirl are paired (those are decoupled, so
    they truly cross); rigid-body lines are left out unless ``include_rigid``.
    """
    keep = [b for b in c.branches if include_rigid or b.type != "rigid"]
    if len(keep) < 2 or c.speed_kmh.size < 2:
        return []
    F = np.array([b.f_Hz for b in keep])
    d = F[:, None, :] - F[None, :, :]
    # Lines that merely touch (a pair at Ω = 0, degenerate to round-off) are not crossings.
    d = np.where(np.abs(d) < 1e-6 * (1.0 + np.abs(F[:, None, :])), 0.0, d)
    a_i, b_i, k_i = np.nonzero(d[:, :, :-1] * d[:, :, 1:] < 0.0)
    out = []
    for a, b, k in zip(a_i.tolist(), b_i.tolist(), k_i.tolist(), strict=True):
        if a >= b:
            continue
        if keep[a].n == keep[b].n and keep[a].whirl == keep[b].whirl:
            # Same gyroscopic block and wave direction: such lines veer rather than cross, and the
            # symmetric/antisymmetric twins of a wheel mode (0.01 Hz apart) are not crossings.
            continue
        t = d[a, b, k] / (d[a, b, k] - d[a, b, k + 1])
        s = float(c.speed_kmh[k] + t * (c.speed_kmh[k + 1] - c.speed_kmh[k]))
        f = float(F[a, k] + t * (F[a, k + 1] - F[a, k]))
        if not (f_min_Hz <= f <= f_max_Hz) or s <= 0.0:
            continue
        out.append(Crossing((keep[a].label, keep[b].label), s, f, s / 3.6 / f))
    out.sort(key=lambda x: (x.speed_kmh, x.f_Hz))
    return out


#: Colour of each mode type (Okabe–Ito, :mod:`railcorr.plotting`).
_COLOURS = {
    "wheel": "#0072B2",
    "bending": "#D55E00",
    "torsion": "#009E73",
    "axial": "#CC79A7",
    "radial": "#E69F00",
    "rigid": "0.6",
}


def _twin_key(label: str) -> str:
    """The label without its symmetry word: the sym and anti twins of a mode share it."""
    return " ".join(w for w in label.split() if w not in ("sym", "anti"))


def _twin_label(label: str) -> str:
    """ "wheel (0,2) sym backward" → "wheel (0,2) sym/anti backward"."""
    return " ".join("sym/anti" if w in ("sym", "anti") else w for w in label.split())


def _draw_campbell(
    ax: Any,
    c: Campbell,
    f_range_Hz: tuple[float, float] | None,
    wavelengths_m: tuple[float, ...],
    crossings: list[Crossing] | None,
) -> None:
    from railcorr import plotting

    top = max((float(np.nanmax(b.f_Hz)) for b in c.branches), default=1.0)
    lo, hi = f_range_Hz if f_range_Hz else (0.0, max(top, 1.0))
    v0, v1 = float(c.speed_kmh.min()), float(c.speed_kmh.max())
    v1 = v1 if v1 > v0 else v0 + 1.0
    ax.set_ylim(lo, hi)
    ax.set_xlim(v0, v1)
    ends: list[tuple[float, str, str, str]] = []
    through_top: list[tuple[float, str, str]] = []
    for b in c.branches:
        if float(np.nanmax(b.f_Hz)) < lo or float(np.nanmin(b.f_Hz)) > hi:
            continue
        ls = ":" if b.whirl == "backward" else "-"
        colour = _COLOURS.get(b.type, "k")
        ax.plot(c.speed_kmh, b.f_Hz, ls, color=colour, lw=1.2)
        y = float(b.f_Hz[-1])  # labelled where the line leaves the plot, at the right
        if y > hi and b.type != "rigid":  # ... or through the top: tagged there
            k = int(np.argmax(b.f_Hz > hi))
            if k > 0 and b.f_Hz[k - 1] >= lo:
                f0, f1 = float(b.f_Hz[k - 1]), float(b.f_Hz[k])
                s0, s1 = float(c.speed_kmh[k - 1]), float(c.speed_kmh[k])
                v_top = s0 + (hi - f0) / (f1 - f0) * (s1 - s0)
                twins = [
                    k
                    for k, (v, lab, _) in enumerate(through_top)
                    if _twin_key(lab) == _twin_key(b.label) and abs(v - v_top) < 0.01 * (v1 - v0)
                ]
                if twins:
                    v, lab, col = through_top[twins[0]]
                    through_top[twins[0]] = (v, _twin_label(lab), col)
                else:
                    through_top.append((v_top, b.label, colour))
            continue
        if not lo <= y <= hi:
            continue
        # the rigid-body lines share one label; the sym/anti twins of a wheel mode ending
        # together share one ("wheel (0,2) sym/anti backward"); the others get their own
        twin = "rigid-body modes" if b.type == "rigid" else _twin_key(b.label)
        near = [
            k
            for k, (yp, key, _, _) in enumerate(ends)
            if key == twin and abs(yp - y) < 0.01 * (hi - lo)
        ]
        if near:
            yp, key, txt, col = ends[near[0]]
            ends[near[0]] = (yp, key, txt if b.type == "rigid" else _twin_label(txt), col)
        else:
            ends.append((y, twin, twin if b.type == "rigid" else b.label, colour))
    V = np.linspace(v0, v1, 50)
    right = []
    for lam in wavelengths_m:
        ax.plot(V, V / 3.6 / lam, "--", color="0.6", lw=0.8)
        label = f"λ {lam * 1e3:.0f} mm"
        v_top = hi * 3.6 * lam  # where the guide line leaves through the top
        if v_top <= v1:
            if v_top >= v0:
                through_top.append((v_top, label, "0.4"))
        else:
            right.append((v1 / 3.6 / lam, label, "0.4"))
    if through_top:
        plotting.top_tags(
            ax,
            [[v] for v, _, _ in through_top],
            [t for _, t, _ in through_top],
            color=[col for _, _, col in through_top],
        )
    # one column for both: no label overlaps another
    plotting.label_column(ax, [(y, t, c) for y, _, t, c in ends] + right)
    for x in crossings or []:
        if lo <= x.f_Hz <= hi:
            ax.plot(x.speed_kmh, x.f_Hz, "ko", ms=4)
    ax.set_xlabel("vehicle speed V [km/h]  (Ω = V / r0)")
    ax.set_ylabel("frequency f [Hz]")
    ax.set_title("Campbell diagram of the wheelset (— forward, ··· backward whirl)", loc="left")
    ax.grid(True, alpha=0.25)


def plot_campbell(
    c: Campbell,
    path: str | Path,
    f_range_Hz: tuple[float, float] | None = None,
    wavelengths_m: tuple[float, ...] = (),
    crossings: list[Crossing] | None = None,
) -> Path:
    """Write :meth:`Campbell.plot` to a PNG file and an SVG beside it (atomic,
    :func:`railcorr.plotting.save_figure`); returns the PNG's path."""
    from railcorr import plotting

    ax = c.plot(f_range_Hz=f_range_Hz, wavelengths_m=wavelengths_m, crossings=crossings)
    return plotting.save_figure(ax, path)[0]
