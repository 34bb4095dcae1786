"""Closed forms of the contact filter: a longitudinal sinusoid averaged over the Hertz ellipse
(docs/screening.md §3, eqs S2a–S2c).

For r(x) = e^{ikx} across an ellipse |x/a|² + |y/b|² ≤ 1 (uniform across y, as a corrugation
is), with the weight w(x, y) = (1 − x²/a² − y²/b²)^e, the average Σw r / Σw is a function of
the reduced wavenumber ka only (the integral over y at fixed x is ∝ (1 − x²/a²)^{e + ½}):

* e = −½, the flat rigid punch's pressure (eq S2a): sin(ka)/(ka). By reciprocity the
  first-order change of the normal force of a Hertzian contact under a surface perturbation
  Δh at fixed approach is −k_N times Δh weighted by the pressure a rigid flat punch of the
  contact's area would carry (K symmetric: ∫ K⁻¹Δh = ∫ (K⁻¹1) Δh; the area's change is second
  order, the pressure vanishing at its edge): **the filter of the load**, used for Kalker's
  model (whose measured filter it matches, tests/test_screening.py);
* e = 0, the area (eq S2b): 2 J₁(ka)/(ka);
* e = +½, the Hertz pressure (eq S2c): 3 (sin ka − ka cos ka)/(ka)³ = 3 j₁(ka)/(ka).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.special import j1, spherical_jn

from railcorr.errors import ConfigError

FloatArray = NDArray[np.float64]
WEIGHTS = {"punch": -0.5, "area": 0.0, "pressure": 0.5}


def ellipse_average(ka: ArrayLike, weight: str = "punch") -> FloatArray:
    """Average of e^{ikx} over the Hertz ellipse with the weight ``punch`` (eq S2a),
    ``area`` (S2b) or ``pressure`` (S2c), as a function of ka (real: the ellipse is
    symmetric)."""
    x = np.abs(np.asarray(ka, dtype=float))
    if weight not in WEIGHTS:
        raise ConfigError("weight", f"must be one of {tuple(WEIGHTS)}, got {weight!r}")
    safe = np.where(x > 1e-8, x, 1.0)
    if weight == "punch":
        out = np.sin(safe) / safe  # eq S2a
    elif weight == "area":
        out = 2.0 * j1(safe) / safe  # eq S2b
    else:
        out = 3.0 * spherical_jn(1, safe) / safe  # eq S2c
    return np.asarray(np.where(x > 1e-8, out, 1.0))


def ellipse_average_numeric(
    ka: float, weight: str = "punch", *, semi_axis_ratio: float = 0.7, n: int = 96
) -> float:
    """The same average by quadrature over the ellipse in the coordinates x = a sin u,
    y = b cos u sin v (u, v ∈ (−π/2, π/2); Gauss–Legendre in both), in which the weight times the
    area element, a b cos^{2e+2}u cos^{2e+1}v, is smooth even for the punch's edge singularity:
    the reference the closed forms are tested against."""
    e = WEIGHTS[weight]
    a, b = 1.0, float(semi_axis_ratio)
    k = float(ka) / a
    # polar-like map x = a sin u, y = b cos u sin v over u, v ∈ (−π/2, π/2): dA = a b cos²u cos v
    # and 1 − x²/a² − y²/b² = cos²u cos²v, so w dA = a b cos^{2e+2}u cos^{2e+1}v du dv
    t, wt = np.polynomial.legendre.leggauss(n)
    u = 0.5 * np.pi * t
    du = 0.5 * np.pi * wt
    c = np.cos(u)
    wu = du * c ** (2 * e + 2)
    wv = du * c ** (2 * e + 1)
    x = a * np.sin(u)
    num = float(np.sum(wu * np.cos(k * x))) * float(np.sum(wv)) * a * b
    den = float(np.sum(wu)) * float(np.sum(wv)) * a * b
    return num / den
