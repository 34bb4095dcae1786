"""Rail running surfaces and their initial irregularities (paper §2.4, eqs 13–17; §3.2, eq 20).

Conventions (SI throughout):

* ``x`` [m] runs along the rail, periodic with the cyclic track length ``L``; ``y`` [m] runs across
  the running band; ``z`` [m] is the height of the running surface, positive *up* (towards the
  wheel, i.e. material). A wear depth ``Δz > 0`` removes material: ``z_n = z_{n-1} − Δz`` (eq 20).
* A sinusoid is written ``a·sin(2πx/λ + φ)`` as in eq 14.
* Roughness levels are in dB re 1 µm: ``L = 20·lg(r_rms / 1 µm)`` (EN 15610).

Contents:

* :class:`RailSurface` — z(x, y) on a uniform mesh, periodic in x, with vectorised interpolation,
  copy-on-update wear (eq 20) and ``.npz`` save/load.
* :class:`SinusoidalCorrugation` — one wavelength, snapped to a divisor ``L/k`` of the track.
* :class:`RoughnessSpectrum`, :func:`broadband_roughness` — ISO 3095 limit (shipped as data) and the
  random-phase superposition of eqs 14–17 on the cyclic harmonics ``2πm/L``.
* :func:`read_profile_csv`, :func:`write_profile_csv` — the ``x_m,z_m`` profile files of the CLI.
"""

from __future__ import annotations

import dataclasses
import hashlib
import io
import json
import math
import zipfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from types import MappingProxyType
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from railcorr import _validation as v
from railcorr._io import write_atomic
from railcorr.errors import ConfigError

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

#: Relative tolerance for "spacing divides length" and "x is uniform" checks: far above round-off
#: of decimal inputs (~1e-15), far below any physically meaningful mismatch.
_DIVIDE_RTOL = 1e-9
#: File-format tag of :meth:`RailSurface.save`.
SURFACE_FORMAT = "railcorr.RailSurface/1"
#: Reference roughness r0 = 1 µm of the dB levels (EN 15610).
REFERENCE_ROUGHNESS_M = 1e-6
#: Half-width of a base-10 one-third-octave band, in decades: edges λ·10^(±1/20).
_THIRD_OCTAVE_HALF_DECADE = 0.05
#: A nominal (R10) wavelength is assigned to the exact base-10 centre 0.01·10^(k/10) if within this
#: relative distance (nominal values differ from the exact ones by < 1.3 %; bands are 26 % apart).
_NOMINAL_RTOL = 0.03


def _readonly(a: npt.ArrayLike, dtype: Any = np.float64) -> Any:
    """A C-contiguous read-only copy (frozen objects must not share writable buffers)."""
    out: Any = np.array(a, dtype=dtype, copy=True, order="C")
    out.setflags(write=False)
    return out


def _finite_array(field_name: str, a: npt.ArrayLike) -> FloatArray:
    arr = np.asarray(a, dtype=np.float64)
    if not np.all(np.isfinite(arr)):
        bad = int(np.flatnonzero(~np.isfinite(arr.ravel()))[0])
        raise ConfigError(field_name, f"must be finite; element {bad} is {arr.ravel()[bad]!r}")
    return arr


def node_count(length_m: float, spacing_m: float) -> int:
    """Number of nodes ``L/Δx`` of a periodic mesh; raises unless the spacing divides the length."""
    L = v.positive("length_m", length_m)
    dx = v.positive("spacing_m", spacing_m)
    n = round(L / dx)
    # refused before anything is allocated: a profile and the few work arrays of its FFT
    v.memory_budget("spacing_m", 8.0 * 4 * n, f"a profile of {n:.3g} nodes ({L:g} m / {dx:g} m)")
    if n < 1 or abs(n * dx - L) > _DIVIDE_RTOL * L:
        raise ConfigError(
            "spacing_m",
            f"must divide length_m={L!r} into a whole number of elements (cyclic track); "
            f"{L!r}/{dx!r} = {L / dx!r}",
        )
    return int(n)


# ---------------------------------------------------------------------------------------------
# Rail surface
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class RailSurface:
    """Height field z(x, y) [m] of one rail's running surface, periodic in x.

    Nodes: ``x_j = j·Δx`` for ``j = 0 … nx−1`` with ``Δx = L/nx`` (the contact element size) and the
    lateral positions ``y_m`` (strictly increasing, any spacing; a single node means the surface is
    uniform across the band). ``z_m`` has shape ``(ny, nx)`` — x is the fast axis.

    The object is immutable (its arrays are read-only); :meth:`add_wear` and :meth:`with_heights`
    return new surfaces (copy-on-update), so a wear loop can keep the history of profiles.

    Parameters
    ----------
    length_m:
        Cyclic track length L [m].
    z_m:
        Heights [m], shape ``(ny, nx)`` (a 1-D array is taken as one lateral line).
    y_m:
        Lateral node positions [m], shape ``(ny,)``.
    metadata:
        JSON-serialisable description (origin, seed, snapped wavelength …); saved with the surface.
    """

    length_m: float
    z_m: FloatArray
    y_m: FloatArray = field(default_factory=lambda: np.zeros(1))
    metadata: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        L = v.positive("length_m", self.length_m)
        z = _finite_array("z_m", self.z_m)
        if z.ndim == 1:
            z = z[np.newaxis, :]
        if z.ndim != 2 or z.shape[1] < 2:
            raise ConfigError("z_m", f"must have shape (ny, nx) with nx >= 2, got {z.shape}")
        y = _finite_array("y_m", self.y_m).reshape(-1)
        if y.size != z.shape[0]:
            raise ConfigError("y_m", f"has {y.size} nodes but z_m has {z.shape[0]} lateral rows")
        if y.size > 1 and not np.all(np.diff(y) > 0.0):
            raise ConfigError("y_m", "lateral nodes must be strictly increasing")
        try:
            meta = json.loads(json.dumps(dict(self.metadata), allow_nan=False))
        except (TypeError, ValueError) as exc:
            raise ConfigError("metadata", f"must be JSON-serialisable: {exc}") from None
        object.__setattr__(self, "length_m", L)
        object.__setattr__(self, "z_m", _readonly(z))
        object.__setattr__(self, "y_m", _readonly(y))
        object.__setattr__(self, "metadata", MappingProxyType(meta))

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        # Picklable for process pools (sweeps): the read-only metadata proxy itself is not.
        return (RailSurface, (self.length_m, self.z_m, self.y_m, dict(self.metadata)))

    # --- constructors ------------------------------------------------------------------------

    @classmethod
    def flat(
        cls, length_m: float, spacing_m: float, y_m: Sequence[float] | FloatArray = (0.0,)
    ) -> RailSurface:
        """A smooth rail: z = 0 on ``L/Δx`` × ``len(y_m)`` nodes."""
        nx = node_count(length_m, spacing_m)
        y = np.asarray(y_m, dtype=np.float64).reshape(-1)
        return cls(length_m, np.zeros((y.size, nx)), y, {"origin": "flat"})

    @classmethod
    def from_profile(
        cls,
        z_x_m: npt.ArrayLike,
        length_m: float,
        y_m: Sequence[float] | FloatArray = (0.0,),
        metadata: Mapping[str, Any] | None = None,
    ) -> RailSurface:
        """A surface uniform across y: every lateral line is the profile ``z_x_m`` (nx nodes)."""
        z = _finite_array("z_x_m", z_x_m).reshape(-1)
        y = np.asarray(y_m, dtype=np.float64).reshape(-1)
        return cls(length_m, np.broadcast_to(z, (y.size, z.size)), y, dict(metadata or {}))

    # --- geometry ----------------------------------------------------------------------------

    @property
    def nx(self) -> int:
        """Number of longitudinal nodes."""
        return int(self.z_m.shape[1])

    @property
    def ny(self) -> int:
        """Number of lateral nodes."""
        return int(self.z_m.shape[0])

    @property
    def spacing_m(self) -> float:
        """Longitudinal node spacing Δx = L/nx [m]."""
        return self.length_m / self.nx

    @property
    def x_m(self) -> FloatArray:
        """Longitudinal node positions ``j·Δx`` [m], shape ``(nx,)``."""
        return np.arange(self.nx, dtype=np.float64) * self.spacing_m

    def profile(self, y: float = 0.0) -> FloatArray:
        """z along x at lateral position ``y`` [m] (linear in y), shape ``(nx,)``."""
        jy0, jy1, u = self._lateral(np.asarray([float(y)]))
        return np.asarray((1.0 - u) * self.z_m[jy0[0]] + u * self.z_m[jy1[0]], dtype=np.float64)

    # --- interpolation -----------------------------------------------------------------------

    def _lateral(self, y: FloatArray) -> tuple[IntArray, IntArray, FloatArray]:
        """Lower/upper lateral node and weight for each y; y outside the band is an error."""
        if self.ny == 1:
            zero = np.zeros(y.shape, dtype=np.int64)
            return zero, zero, np.zeros(y.shape)
        yn = self.y_m
        tol = 1e-9 * float(yn[-1] - yn[0])  # round-off of contact-node coordinates only
        outside = (y < yn[0] - tol) | (y > yn[-1] + tol)
        if np.any(outside):
            bad = float(y[outside].ravel()[0])
            raise ConfigError(
                "y",
                f"lateral position {bad!r} m lies outside the running band "
                f"[{yn[0]!r}, {yn[-1]!r}] m of the rail surface",
            )
        j1 = np.clip(np.searchsorted(yn, y, side="right"), 1, self.ny - 1)
        j0 = j1 - 1
        u = np.clip((y - yn[j0]) / (yn[j1] - yn[j0]), 0.0, 1.0)
        return j0.astype(np.int64), j1.astype(np.int64), u

    def height(
        self,
        x: npt.ArrayLike,
        y: npt.ArrayLike = 0.0,
        *,
        method: Literal["linear", "cubic"] = "linear",
    ) -> FloatArray:
        """Interpolated height z(x, y) [m] at arbitrary points (vectorised; x wrapped modulo L).

        ``x`` and ``y`` broadcast against each other. Lateral interpolation is linear; y outside
        ``[y_m[0], y_m[-1]]`` raises (no silent extrapolation).

        * ``"linear"``: bilinear. Error O(Δx²); for a sinusoid of wavelength λ the worst error
          (at mid-cell, on a crest) is ``1 − cos(πΔx/λ)`` of the amplitude: 1.2·10⁻² at
          λ = 20Δx, 4.9·10⁻² at 10Δx, 0.46 at 3.15Δx (the ISO band 3.15 mm on a 1 mm mesh).
        * ``"cubic"``: Keys (1981) cubic convolution, a = −1/2, over four periodic x-nodes, linear
          in y. Error O(Δx³); exact for quadratics in x; C¹ in x. Worst error 5·10⁻⁴ at 20Δx,
          4.3·10⁻³ at 10Δx, 0.27 at 3.15Δx.
        """
        xq = np.asarray(x, dtype=np.float64)
        yq = np.asarray(y, dtype=np.float64)
        xq, yq = np.broadcast_arrays(xq, yq)
        if not (np.all(np.isfinite(xq)) and np.all(np.isfinite(yq))):
            raise ConfigError("x, y", "interpolation points must be finite")
        jy0, jy1, u = self._lateral(yq)
        s = np.mod(xq, self.length_m) / self.spacing_m
        i0 = np.floor(s).astype(np.int64)
        t = s - i0  # in [0, 1]: the floor is taken before wrapping the index
        nx = self.nx
        z = self.z_m
        if method == "linear":
            ia = i0 % nx
            ib = (i0 + 1) % nx
            row0 = (1.0 - t) * z[jy0, ia] + t * z[jy0, ib]
            row1 = (1.0 - t) * z[jy1, ia] + t * z[jy1, ib]
        elif method == "cubic":
            # Keys kernel weights for nodes i0-1, i0, i0+1, i0+2 (a = -1/2, Catmull-Rom).
            t2 = t * t
            t3 = t2 * t
            w = (
                0.5 * (-t3 + 2.0 * t2 - t),
                0.5 * (3.0 * t3 - 5.0 * t2 + 2.0),
                0.5 * (-3.0 * t3 + 4.0 * t2 + t),
                0.5 * (t3 - t2),
            )
            row0 = np.zeros(xq.shape)
            row1 = np.zeros(xq.shape)
            for k, wk in enumerate(w):  # four stencil taps, not a loop over nodes
                idx = (i0 + (k - 1)) % nx
                row0 += wk * z[jy0, idx]
                row1 += wk * z[jy1, idx]
        else:
            raise ConfigError("method", f"must be 'linear' or 'cubic', got {method!r}")
        return np.asarray((1.0 - u) * row0 + u * row1, dtype=np.float64)

    # --- updates (copy-on-update) ------------------------------------------------------------

    def with_heights(
        self, z_m: npt.ArrayLike, metadata: Mapping[str, Any] | None = None
    ) -> RailSurface:
        """A new surface on the same mesh with heights ``z_m`` (shape ``(ny, nx)``)."""
        z = np.asarray(z_m, dtype=np.float64)
        if z.shape != self.z_m.shape:
            raise ConfigError("z_m", f"must have shape {self.z_m.shape}, got {z.shape}")
        meta = dict(self.metadata) if metadata is None else dict(metadata)
        return RailSurface(self.length_m, z, self.y_m, meta)

    def add_wear(self, dz_nodes: npt.ArrayLike) -> RailSurface:
        """The surface after one passage: ``z_n = z_{n−1} − Δz`` (paper eq 20).

        ``dz_nodes`` [m] is the wear depth per rail node (eq 19, positive = material removed),
        shape ``(ny, nx)`` (or ``(nx,)`` when ny = 1). The metadata count ``passages`` is advanced.
        """
        dz = _finite_array("dz_nodes", dz_nodes)
        if dz.shape != self.z_m.shape and not (self.ny == 1 and dz.shape == (self.nx,)):
            raise ConfigError("dz_nodes", f"must have shape {self.z_m.shape}, got {dz.shape}")
        meta = dict(self.metadata)
        meta["passages"] = int(meta.get("passages", 0)) + 1
        return self.with_heights(self.z_m - dz.reshape(self.z_m.shape), meta)

    # --- persistence -------------------------------------------------------------------------

    def save(self, path: str | Path) -> None:
        """Write the surface to an ``.npz`` file atomically (arrays + JSON metadata, no pickles)."""
        buf = io.BytesIO()
        header = {
            "format": SURFACE_FORMAT,
            "units": {"length_m": "m", "y_m": "m", "z_m": "m"},
            "metadata": dict(self.metadata),
        }
        np.savez(
            buf,
            length_m=np.float64(self.length_m),
            y_m=self.y_m,
            z_m=self.z_m,
            header_json=np.array(json.dumps(header, allow_nan=False)),
        )
        write_atomic(path, buf.getvalue())

    @classmethod
    def load(cls, path: str | Path) -> RailSurface:
        """Read a surface written by :meth:`save`; a missing or foreign file raises naming it."""
        p = Path(path)
        try:
            with np.load(p, allow_pickle=False) as data:
                missing = {"length_m", "y_m", "z_m", "header_json"} - set(data.files)
                if missing:
                    raise ConfigError(
                        str(p), f"not a railcorr surface file (missing {sorted(missing)})"
                    )
                header = json.loads(str(data["header_json"]))
                length = float(data["length_m"])
                y = np.array(data["y_m"])
                z = np.array(data["z_m"])
        except FileNotFoundError:
            raise ConfigError(str(p), "file not found") from None
        except ConfigError:
            raise
        except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile) as exc:
            raise ConfigError(str(p), f"not a readable surface file: {exc}") from None
        if header.get("format") != SURFACE_FORMAT:
            raise ConfigError(str(p), f"unknown format {header.get('format')!r}")
        return cls(length, z, y, header.get("metadata", {}))


# ---------------------------------------------------------------------------------------------
# Sinusoidal corrugation (paper §2.4.1, Table 4)
# ---------------------------------------------------------------------------------------------


def snap_wavelength(length_m: float, wavelength_m: float) -> tuple[float, int]:
    """The wavelength ``L/k`` nearest to ``wavelength_m`` (k ≥ 1) and its harmonic number k.

    On a cyclic track of length L only wavelengths dividing L are periodic; e.g. 0.110 m on 36 m
    becomes 36/327 = 0.110092 m. Nearest is taken in wave number (k = round(L/λ)).
    """
    L = v.positive("length_m", length_m)
    lam = v.positive("wavelength_m", wavelength_m)
    if lam > L:
        raise ConfigError("wavelength_m", f"{lam!r} m exceeds the track length {L!r} m")
    k = max(1, round(L / lam))
    return L / k, int(k)


@dataclass(frozen=True)
class SinusoidalCorrugation:
    """``z(x) = a·sin(2πx/λ_s + φ)``, uniform across y, with λ_s = L/k snapped (see
    :func:`snap_wavelength`). ``wavelength_m`` is the requested value; use
    ``snapped_wavelength_m`` (reported to the user) for everything else."""

    length_m: float
    wavelength_m: float
    amplitude_m: float
    phase_rad: float = 0.0

    def __post_init__(self) -> None:
        v.positive("length_m", self.length_m)
        v.non_negative("amplitude_m", self.amplitude_m)
        v.as_float("phase_rad", self.phase_rad)
        snap_wavelength(self.length_m, self.wavelength_m)  # validates the wavelength

    @property
    def harmonic(self) -> int:
        """k: number of corrugation periods on the track."""
        return snap_wavelength(self.length_m, self.wavelength_m)[1]

    @property
    def snapped_wavelength_m(self) -> float:
        """L/k [m]."""
        return self.length_m / self.harmonic

    def evaluate(self, x_m: npt.ArrayLike) -> FloatArray:
        """Heights [m] at positions ``x_m`` [m]."""
        x = np.asarray(x_m, dtype=np.float64)
        k = self.harmonic
        # Phase from k·x/L (exact period L/k) rather than x/λ_s, so that x = L wraps exactly.
        return np.asarray(
            self.amplitude_m * np.sin(2.0 * np.pi * k * (x / self.length_m) + self.phase_rad),
            dtype=np.float64,
        )

    def surface(self, spacing_m: float, y_m: Sequence[float] | FloatArray = (0.0,)) -> RailSurface:
        """The corrugation sampled on a rail surface mesh."""
        nx = node_count(self.length_m, spacing_m)
        x = np.arange(nx) * (self.length_m / nx)
        meta = {
            "origin": "sinusoidal_corrugation",
            "requested_wavelength_m": self.wavelength_m,
            "snapped_wavelength_m": self.snapped_wavelength_m,
            "harmonic": self.harmonic,
            "amplitude_m": self.amplitude_m,
            "phase_rad": self.phase_rad,
        }
        return RailSurface.from_profile(self.evaluate(x), self.length_m, y_m, meta)


# ---------------------------------------------------------------------------------------------
# Broadband roughness (paper §2.4.2, eqs 13–17)
# ---------------------------------------------------------------------------------------------


def third_octave_centre_m(k: npt.ArrayLike) -> FloatArray:
    """Exact base-10 one-third-octave centre wavelengths ``0.01·10^(k/10)`` m (paper eq 13)."""
    return np.asarray(0.01 * 10.0 ** (np.asarray(k, dtype=np.float64) / 10.0))


def third_octave_edges_m(k: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Lower and upper wavelength edges of band k: ``λ_k·10^(∓1/20)``.

    The paper's eq 17 uses ``λ·2^(±1/6)``; with base-10 centres those bands overlap by 0.08 %.
    The base-10 edges (IEC 61260-1) tile the axis exactly (the upper edge of band k *is* the lower
    edge of band k+1), so no sinusoid is counted twice or lost. Same formula as
    :func:`railcorr.spectra.fractional_octave_bands` for fraction 3.
    """
    kk = np.asarray(k, dtype=np.float64)
    lower = 0.01 * 10.0 ** ((kk - 0.5) / 10.0)
    upper = 0.01 * 10.0 ** ((kk + 0.5) / 10.0)
    return np.asarray(lower), np.asarray(upper)


@dataclass(frozen=True, eq=False)
class RoughnessSpectrum:
    """A roughness level spectrum on the base-10 one-third-octave grid (dB re 1 µm).

    ``band_k`` are the integers k of eq 13 (centre 0.01·10^(k/10) m), strictly increasing.
    """

    band_k: IntArray
    level_dB: FloatArray
    source: str = ""

    def __post_init__(self) -> None:
        k = np.asarray(self.band_k)
        if k.ndim != 1 or k.size == 0 or not np.issubdtype(k.dtype, np.integer):
            raise ConfigError("band_k", "must be a non-empty 1-D integer array")
        if not np.all(np.diff(k) > 0):
            raise ConfigError("band_k", "bands must be distinct and increasing")
        lev = _finite_array("level_dB", self.level_dB).reshape(-1)
        if lev.size != k.size:
            raise ConfigError("level_dB", f"has {lev.size} values for {k.size} bands")
        object.__setattr__(self, "band_k", _readonly(k, np.int64))
        object.__setattr__(self, "level_dB", _readonly(lev))

    @property
    def centre_wavelength_m(self) -> FloatArray:
        """Exact centre wavelengths [m] (eq 13)."""
        return third_octave_centre_m(self.band_k)

    @property
    def rms_m(self) -> FloatArray:
        """Band rms roughness 10^(L/20)·1 µm [m]."""
        return np.asarray(REFERENCE_ROUGHNESS_M * 10.0 ** (self.level_dB / 20.0))

    def with_offset(self, offset_dB: float) -> RoughnessSpectrum:
        """The spectrum shifted by ``offset_dB`` (e.g. −10 dB for a smoother rail)."""
        off = v.as_float("offset_dB", offset_dB)
        note = f"{self.source} {off:+g} dB" if off else self.source
        return RoughnessSpectrum(self.band_k, self.level_dB + off, note)

    @classmethod
    def from_csv(cls, path: str | Path) -> RoughnessSpectrum:
        """Read ``wavelength_m,level_dB`` rows ('#' comments allowed; header row required).

        Each wavelength must be within 3 % of a base-10 centre 0.01·10^(k/10) m (so nominal values
        such as 0.0315 are accepted); errors name the file and line.
        """
        p = Path(path)
        rows = _read_numeric_csv(p, ("wavelength_m", "level_dB"))
        ks: list[int] = []
        for line, (lam, _lev) in rows:
            where = f"{p}:{line}"
            if lam <= 0.0:
                raise ConfigError(where, f"wavelength_m must be > 0, got {lam!r}")
            k = round(10.0 * math.log10(lam / 0.01))
            centre = float(third_octave_centre_m(k))
            if abs(lam / centre - 1.0) > _NOMINAL_RTOL:
                raise ConfigError(
                    where,
                    f"wavelength_m={lam!r} is not a one-third-octave centre 0.01*10^(k/10) m "
                    f"(nearest {centre:.6g} m)",
                )
            if ks and k <= ks[-1]:
                raise ConfigError(
                    where, f"wavelength_m={lam!r} repeats or is out of increasing order"
                )
            ks.append(k)
        levels = np.array([lev for _, (_, lev) in rows])
        return cls(np.array(ks, dtype=np.int64), levels, str(p))


def iso3095_limit() -> RoughnessSpectrum:
    """The ISO 3095 rail roughness limit on the paper's 24 bands (3.15 mm … 630 mm).

    22 bands are ISO 3095:2013 Figure 2; 500 and 630 mm are held at 17.1 dB (CNOSSOS-EU
    convention) — see ``railcorr/data/iso3095_rail_roughness_limit.csv`` and docs/physics.md §1.
    """
    ref = resources.files("railcorr") / "data" / "iso3095_rail_roughness_limit.csv"
    with resources.as_file(ref) as p:
        spec = RoughnessSpectrum.from_csv(p)
    return RoughnessSpectrum(spec.band_k, spec.level_dB, "ISO 3095:2013 Fig. 2 (+CNOSSOS-EU ext.)")


def spectrum_by_name(name: str) -> RoughnessSpectrum:
    """``"iso3095"`` or the path of a ``wavelength_m,level_dB`` CSV file."""
    if name == "iso3095":
        return iso3095_limit()
    if name.lower().endswith(".csv"):
        return RoughnessSpectrum.from_csv(name)
    raise ConfigError("spectrum", f"must be 'iso3095' or a .csv file path, got {name!r}")


@dataclass(frozen=True, eq=False)
class BroadbandRoughness:
    """A random-phase roughness profile (eq 14) on the cyclic harmonics of the track.

    Sinusoid s has harmonic ``m_s`` (wavelength ``L/m_s``), amplitude ``a_s`` [m] and phase
    ``φ_s`` [rad]: ``z(x) = Σ_s a_s·sin(2π m_s x/L + φ_s)``. All ``m_s`` are distinct, so the mean
    square over the track is exactly ``Σ_s a_s²/2 = Σ_i rms_i²``.
    """

    length_m: float
    spacing_m: float
    seed: int
    spectrum: RoughnessSpectrum  # the levels actually synthesised (offset applied)
    n_per_band: int  # requested N of eq 14
    harmonic: IntArray  # (S,)
    band: IntArray  # (S,) index into spectrum bands
    amplitude_m: FloatArray  # (S,)
    phase_rad: FloatArray  # (S,)
    sinusoids_per_band: IntArray  # (M,) min(N, harmonics available in the band)
    z_m: FloatArray  # (nx,) profile on the nodes j·Δx

    @property
    def x_m(self) -> FloatArray:
        """Node positions [m]."""
        return np.arange(self.z_m.size, dtype=np.float64) * (self.length_m / self.z_m.size)

    @property
    def wavelength_m(self) -> FloatArray:
        """Snapped wavelength ``L/m_s`` of each sinusoid [m]."""
        return np.asarray(self.length_m / self.harmonic)

    def evaluate(self, x_m: npt.ArrayLike, chunk: int = 4096) -> FloatArray:
        """Direct summation of eq 14 at arbitrary x [m] (independent of the FFT synthesis)."""
        x = np.asarray(x_m, dtype=np.float64)
        flat = x.reshape(-1)
        out = np.empty(flat.size)
        kx = 2.0 * np.pi * self.harmonic / self.length_m
        for start in range(0, flat.size, chunk):  # chunks bound memory to chunk x S doubles
            xs = flat[start : start + chunk]
            out[start : start + chunk] = np.sin(np.outer(xs, kx) + self.phase_rad) @ (
                self.amplitude_m
            )
        return out.reshape(x.shape)

    def to_dict(self) -> dict[str, Any]:
        """What the profile is (JSON-ready): track, seed, spectrum, sinusoids per band, rms."""
        return {
            "length_m": self.length_m,
            "spacing_m": self.spacing_m,
            "seed": self.seed,
            "spectrum": self.spectrum.source,
            "band_centre_wavelength_m": self.spectrum.centre_wavelength_m.tolist(),
            "band_level_dB": self.spectrum.level_dB.tolist(),
            "n_per_band": self.n_per_band,
            "sinusoids_per_band": self.sinusoids_per_band.tolist(),
            "rms_m": float(np.sqrt(np.mean(self.z_m**2))),
        }

    def plot(self, ax: Any = None, *, length_m: float | None = None) -> Any:
        """The profile (µm) against x, over the first ``length_m`` (default all); returns the
        axes."""
        from railcorr import plotting

        ax = plotting.axes(ax)
        x, z = self.x_m, self.z_m * 1e6
        end = self.length_m if length_m is None else length_m
        sel = x <= end
        ax.plot(x[sel], z[sel], lw=0.5 if sel.sum() > 5000 else 0.8, color=plotting.COLOURS["blue"])
        ax.set_xlim(float(x[0]), min(float(end), self.length_m))
        ax.set_xlabel("position along the track x [m]")
        plotting.scaled_axis(ax, "y", quantity="roughness z", unit="µm", exponent=0)
        ax.set_title(f"roughness, seed {self.seed}: {self.spectrum.source}", loc="left")
        ax.grid(True, alpha=0.25)
        return ax

    def surface(self, y_m: Sequence[float] | FloatArray = (0.0,)) -> RailSurface:
        """The profile as a rail surface, uniform across y."""
        meta = {
            "origin": "broadband_roughness",
            "spectrum": self.spectrum.source,
            "seed": self.seed,
            "n_per_band": self.n_per_band,
        }
        return RailSurface.from_profile(self.z_m, self.length_m, y_m, meta)


def _band_harmonics(m_min: int, count: int, n: int) -> IntArray:
    """n harmonics evenly spaced over the ``count`` integers from ``m_min`` (all if count ≤ n).

    ``m_min + ⌊(j + ½)·count/n⌋``, j = 0…n−1: the midpoints of n equal wave-number intervals
    (eq 16's constant Δκ) snapped down to integers; strictly increasing since count/n ≥ 1.
    """
    if count <= n:
        return np.arange(m_min, m_min + count, dtype=np.int64)
    j = np.arange(n, dtype=np.float64)
    return (m_min + np.floor((j + 0.5) * count / n)).astype(np.int64)


def broadband_roughness(
    length_m: float,
    spacing_m: float,
    seed: int,
    *,
    spectrum: RoughnessSpectrum | None = None,
    offset_dB: float = 0.0,
    n_per_band: int = 100,
) -> BroadbandRoughness:
    """Random-phase roughness with the given one-third-octave spectrum (eqs 13–17).

    For each band i (edges ``λ_i·10^(±1/20)``, see :func:`third_octave_edges_m`) the cyclic
    harmonics ``m`` with ``L/m`` inside the band are counted; ``n_i = min(N, count)`` of them are
    taken evenly spaced in wave number (eq 16, snapped to ``2πm/L``). Amplitudes
    ``a_i = √(2/n_i)·10^(L_i/20)`` µm (eq 15 with N → n_i, so the band rms stays 10^(L_i/20) µm
    when a long-wavelength band holds fewer than N harmonics). Phases are uniform on [0, 2π) from
    ``numpy.random.default_rng(seed)`` (PCG64), drawn band by band from the shortest wavelength.

    The profile on the nodes is summed exactly by an inverse real FFT (harmonics are integers).

    Raises
    ------
    ConfigError
        bad length/spacing/seed/N; a band holding no harmonic of L (track too short); a band whose
        shortest wavelength is not above the Nyquist limit 2Δx (spacing too coarse).
    """
    nx = node_count(length_m, spacing_m)
    L = float(length_m)
    seed_i = v.integer("seed", seed, minimum=0)
    N = v.integer("n_per_band", n_per_band, minimum=1)
    spec = (spectrum if spectrum is not None else iso3095_limit()).with_offset(offset_dB)
    lower, upper = third_octave_edges_m(spec.band_k)
    # Band i holds wavelengths in [lower, upper), i.e. harmonics m with L/upper < m <= L/lower.
    m_lo = np.floor(L / upper).astype(np.int64) + 1
    m_hi = np.floor(L / lower).astype(np.int64)
    count = m_hi - m_lo + 1
    nyquist_m = (nx - 1) // 2  # highest harmonic strictly below the Nyquist line
    for i, k in enumerate(spec.band_k):
        if count[i] < 1:
            raise ConfigError(
                "length_m",
                f"the band at {third_octave_centre_m(k):.4g} m holds no harmonic of the "
                f"{L:g} m track; lengthen the track or drop the band",
            )
        if m_hi[i] > nyquist_m:
            raise ConfigError(
                "spacing_m",
                f"{spacing_m!r} m is too coarse for the band at {third_octave_centre_m(k):.4g} m "
                f"(shortest wavelength {lower[i]:.4g} m needs spacing < {lower[i] / 2:.4g} m)",
            )
    harmonics = [_band_harmonics(int(m_lo[i]), int(count[i]), N) for i in range(count.size)]
    n_i = np.array([h.size for h in harmonics], dtype=np.int64)
    harmonic = np.concatenate(harmonics)
    band = np.repeat(np.arange(n_i.size, dtype=np.int64), n_i)
    amplitude = (np.sqrt(2.0 / n_i) * spec.rms_m)[band]
    rng = np.random.default_rng(seed_i)
    phase = rng.uniform(0.0, 2.0 * np.pi, harmonic.size)
    # z_j = Σ a sin(2π m j/nx + φ) = irfft(X)_j with X_m = (nx/2)·a·e^{i(φ − π/2)}.
    X = np.zeros(nx // 2 + 1, dtype=np.complex128)
    X[harmonic] = 0.5 * nx * amplitude * np.exp(1j * (phase - 0.5 * np.pi))
    z = np.fft.irfft(X, n=nx)
    return BroadbandRoughness(
        length_m=L,
        spacing_m=L / nx,
        seed=seed_i,
        spectrum=spec,
        n_per_band=N,
        harmonic=_readonly(harmonic, np.int64),
        band=_readonly(band, np.int64),
        amplitude_m=_readonly(amplitude),
        phase_rad=_readonly(phase),
        sinusoids_per_band=_readonly(n_i, np.int64),
        z_m=_readonly(z),
    )


# ---------------------------------------------------------------------------------------------
# Profile files (x_m, z_m)
# ---------------------------------------------------------------------------------------------


def _read_numeric_csv(path: Path, columns: Sequence[str]) -> list[tuple[int, tuple[float, ...]]]:
    """Rows ``(line_number, values)`` of the named columns; errors name the file and line."""
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(str(path), "file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(str(path), f"cannot read: {exc}") from None
    header: list[str] | None = None
    cols: list[int] = []
    rows: list[tuple[int, tuple[float, ...]]] = []
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        fields = [f.strip() for f in line.split(",")]
        where = f"{path}:{lineno}"
        if header is None:
            header = fields
            missing = [c for c in columns if c not in header]
            if missing:
                raise ConfigError(
                    where,
                    f"header must name the columns {', '.join(columns)}; got {', '.join(header)}",
                )
            cols = [header.index(c) for c in columns]
            continue
        if len(fields) != len(header):
            raise ConfigError(where, f"expected {len(header)} fields, got {len(fields)}")
        values: list[float] = []
        for c, name in zip(cols, columns, strict=True):
            try:
                val = float(fields[c])
            except ValueError:
                raise ConfigError(where, f"{name}={fields[c]!r} is not a number") from None
            if not math.isfinite(val):
                raise ConfigError(where, f"{name}={fields[c]!r} must be finite")
            values.append(val)
        rows.append((lineno, tuple(values)))
    if header is None:
        raise ConfigError(str(path), "empty file (no header, no data)")
    if not rows:
        raise ConfigError(str(path), "no data rows after the header")
    return rows


def read_profile_csv(path: str | Path) -> tuple[FloatArray, FloatArray]:
    """Read a ``x_m,z_m`` profile with uniform, increasing x; returns ``(x_m, z_m)``.

    Errors (missing file, empty file, missing columns, non-numbers, NaN/inf, fewer than 4 rows,
    non-uniform or non-increasing spacing) raise :class:`ConfigError` naming the file and line.
    """
    p = Path(path)
    rows = _read_numeric_csv(p, ("x_m", "z_m"))
    if len(rows) < 4:
        raise ConfigError(str(p), f"needs at least 4 data rows, got {len(rows)}")
    lines = np.array([r[0] for r in rows])
    data = np.array([r[1] for r in rows])
    x, z = data[:, 0], data[:, 1]
    dx = (x[-1] - x[0]) / (x.size - 1)
    if not dx > 0.0:
        raise ConfigError(f"{p}:{lines[-1]}", "x_m must increase")
    dev = np.abs(np.diff(x) - dx)
    # Allow the round-off of a decimal x column (relative 1e-6 of Δx), nothing physical.
    bad = np.flatnonzero(dev > 1e-6 * dx)
    if bad.size:
        b = int(bad[0])
        raise ConfigError(
            f"{p}:{lines[b + 1]}",
            f"x_m spacing is not uniform: step {x[b + 1] - x[b]!r} m, expected {dx!r} m",
        )
    return np.ascontiguousarray(x), np.ascontiguousarray(z)


def write_profile_csv(path: str | Path, x_m: npt.ArrayLike, z_m: npt.ArrayLike) -> None:
    """Write ``x_m,z_m`` (header + rows, no comments) atomically."""
    x = _finite_array("x_m", x_m).reshape(-1)
    z = _finite_array("z_m", z_m).reshape(-1)
    if x.size != z.size:
        raise ConfigError("z_m", f"has {z.size} values for {x.size} positions")
    buf = io.StringIO()
    buf.write("x_m,z_m\n")
    np.savetxt(buf, np.column_stack([x, z]), fmt=("%.15g", "%.10e"), delimiter=",")
    write_atomic(path, buf.getvalue())


# ---------------------------------------------------------------------------------------------
# The [irregularity] section of the coupled case
# ---------------------------------------------------------------------------------------------

IRREGULARITY_KINDS = ("none", "sinusoid", "iso3095", "file")
#: The keys each kind uses (besides ``kind`` and ``same_on_both_rails``).
_KIND_KEYS: Mapping[str, tuple[str, ...]] = MappingProxyType(
    {
        "none": (),
        "sinusoid": ("wavelength_m", "amplitude_m", "phase_deg"),
        "iso3095": ("seed", "offset_dB", "n_per_band"),
        "file": ("path_rail0", "path_rail1"),
    }
)


def _irregularity_defaults() -> Mapping[str, Any]:
    from railcorr._defaults import section_defaults

    return section_defaults("irregularity")


_DI = _irregularity_defaults()


@dataclass(frozen=True)
class IrregularitySpec:
    """The initial irregularity of both rails (paper §2.4): the ``[irregularity]`` section.

    ``kind``: "none" (smooth rails), "sinusoid" (``wavelength_m`` snapped to the cyclic track,
    ``amplitude_m``, ``phase_deg``; ``same_on_both_rails = false`` puts it on rail 0 only),
    "iso3095" (random phases with the ISO 3095 limit spectrum, eqs 13–17: ``seed``,
    ``offset_dB``, ``n_per_band``; ``same_on_both_rails = false`` gives rail 1 an independent
    realisation), "file" (``path_rail0``, ``path_rail1`` x_m,z_m CSV profiles covering the
    track; rail 1 reads rail 0's file when ``same_on_both_rails``). Heights are of the running
    surface, positive up (a crest is a positive z).
    """

    kind: str = _DI["kind"]
    wavelength_m: float = _DI["wavelength_m"]
    amplitude_m: float = _DI["amplitude_m"]
    phase_deg: float = _DI["phase_deg"]
    same_on_both_rails: bool = _DI["same_on_both_rails"]
    seed: int = _DI["seed"]
    offset_dB: float = _DI["offset_dB"]
    n_per_band: int = _DI["n_per_band"]
    path_rail0: str = ""
    path_rail1: str = ""

    SECTION = "irregularity"

    def __post_init__(self) -> None:
        s = self.SECTION
        set_ = object.__setattr__
        set_(self, "kind", v.choice(f"{s}.kind", self.kind, IRREGULARITY_KINDS))
        set_(self, "wavelength_m", v.positive(f"{s}.wavelength_m", self.wavelength_m))
        set_(self, "amplitude_m", v.non_negative(f"{s}.amplitude_m", self.amplitude_m))
        set_(self, "phase_deg", v.as_float(f"{s}.phase_deg", self.phase_deg))
        set_(
            self,
            "same_on_both_rails",
            v.boolean(f"{s}.same_on_both_rails", self.same_on_both_rails),
        )
        set_(self, "seed", v.integer(f"{s}.seed", self.seed, minimum=0, maximum=2**63 - 1))
        set_(self, "offset_dB", v.in_range(f"{s}.offset_dB", self.offset_dB, -200.0, 60.0))
        set_(
            self,
            "n_per_band",
            v.integer(f"{s}.n_per_band", self.n_per_band, minimum=1, maximum=10**5),
        )
        set_(self, "path_rail0", v.text(f"{s}.path_rail0", self.path_rail0))
        set_(self, "path_rail1", v.text(f"{s}.path_rail1", self.path_rail1))
        if self.kind == "file":
            if not self.path_rail0:
                raise ConfigError(f"{s}.path_rail0", "is required with kind = 'file'")
            if not self.same_on_both_rails and not self.path_rail1:
                raise ConfigError(
                    f"{s}.path_rail1",
                    "is required with kind = 'file' and same_on_both_rails = false",
                )
            if self.same_on_both_rails and self.path_rail1:
                raise ConfigError(
                    f"{s}.path_rail1",
                    f"{self.path_rail1!r} would not be read: with same_on_both_rails = true both "
                    "rails take path_rail0; remove path_rail1 or set same_on_both_rails = false",
                )

    @classmethod
    def keys(cls) -> tuple[str, ...]:
        """Every key of the section."""
        return tuple(f.name for f in dataclasses.fields(cls))

    @classmethod
    def from_dict(cls, table: Mapping[str, Any]) -> IrregularitySpec:
        """From the ``[irregularity]`` table; a key that the chosen kind does not use is an error
        (a typo or a leftover would otherwise be ignored silently)."""
        if not isinstance(table, Mapping):
            raise ConfigError(cls.SECTION, f"expected a table, got {table!r}")
        v.check_keys(cls.SECTION, table, cls.keys())
        kind = v.choice(f"{cls.SECTION}.kind", table.get("kind", _DI["kind"]), IRREGULARITY_KINDS)
        used = {"kind", "same_on_both_rails", *_KIND_KEYS[kind]}
        for k in table:
            if k not in used:
                raise ConfigError(
                    f"{cls.SECTION}.{k}",
                    f"does not apply to kind = {kind!r} (its keys: {', '.join(sorted(used))})",
                )
        return cls(**dict(table))

    @classmethod
    def from_toml(cls, path: str | Path) -> IrregularitySpec:
        """The ``[irregularity]`` table of a TOML file."""
        return cls.from_dict(v.table("", v.load_toml(path), cls.SECTION))

    def to_dict(self) -> dict[str, Any]:
        """The table with the keys of its kind only (resolved)."""
        out: dict[str, Any] = {"kind": self.kind, "same_on_both_rails": self.same_on_both_rails}
        for k in _KIND_KEYS[self.kind]:
            out[k] = getattr(self, k)
        return out

    def surfaces(
        self,
        length_m: float,
        spacing_m: float,
        y_m: Sequence[float] | FloatArray,
        *,
        base_dir: str | Path | None = None,
    ) -> tuple[RailSurface, RailSurface]:
        """The initial running surfaces of rail 0 and rail 1 on the uniform rail mesh
        (``spacing_m`` along the cyclic track of ``length_m``, lateral nodes ``y_m``)."""
        nx = node_count(length_m, spacing_m)
        y = np.asarray(y_m, dtype=np.float64).reshape(-1)
        v.memory_budget("rails.lateral_spacing_m", 8.0 * 4 * nx * y.size, "the two rail surfaces")
        if self.kind == "none":
            flat = RailSurface.flat(length_m, spacing_m, y)
            return flat, flat
        if self.kind == "sinusoid":
            snapped = length_m / max(1, round(length_m / self.wavelength_m))
            if snapped <= 2.0 * spacing_m * (1.0 + 1e-9):
                raise ConfigError(
                    "irregularity.wavelength_m",
                    f"{self.wavelength_m!r} m is not longer than two rail nodes at their spacing "
                    f"of {spacing_m:g} m (contact.element_size_m / rails.nodes_per_element): "
                    "the rail mesh would alias it; use a longer wavelength or a finer mesh",
                )
            corr = SinusoidalCorrugation(
                length_m, self.wavelength_m, self.amplitude_m, math.radians(self.phase_deg)
            )
            s0 = corr.surface(spacing_m, y)
            if self.same_on_both_rails:
                return s0, s0
            return s0, RailSurface.flat(length_m, spacing_m, y)
        if self.kind == "iso3095":
            seeds = [self.seed, self.seed]
            if not self.same_on_both_rails:
                # rail 1: an independent stream derived from the same seed (reproducible)
                seeds[1] = int(np.random.SeedSequence([self.seed, 1]).generate_state(1)[0])
            out = []
            for sd in seeds:
                try:
                    rough = broadband_roughness(
                        length_m,
                        spacing_m,
                        sd,
                        offset_dB=self.offset_dB,
                        n_per_band=self.n_per_band,
                    )
                except ConfigError as exc:
                    # the synthesis names its own arguments; the case's user knows the keys
                    case_field = _CASE_FIELDS.get(exc.field or "")
                    if case_field is None:
                        raise
                    raise ConfigError(case_field, str(exc).split(": ", 1)[-1]) from None
                out.append(rough.surface(y))
            return out[0], out[1]
        # file
        base = Path(base_dir) if base_dir is not None else Path.cwd()
        paths = [self.path_rail0, self.path_rail0 if self.same_on_both_rails else self.path_rail1]
        surf = []
        for r, name in enumerate(paths):
            p = Path(name) if Path(name).is_absolute() else base / name
            x, z = read_profile_csv(p)
            surf.append(_profile_on_track(f"irregularity.path_rail{r}", p, x, z, length_m, nx, y))
        return surf[0], surf[1]


#: The case keys behind the arguments of the roughness synthesis on the rail mesh.
_CASE_FIELDS = {
    "length_m": "track.n_bays",
    "spacing_m": "contact.element_size_m/rails.nodes_per_element",
}


def _profile_on_track(
    field_name: str,
    path: Path,
    x: FloatArray,
    z: FloatArray,
    length_m: float,
    nx: int,
    y: FloatArray,
) -> RailSurface:
    """A measured profile covering one lap [x0, x0 + L) resampled (linearly, periodic) onto the
    rail mesh; a profile that does not cover the track is an error."""
    dx = float(x[1] - x[0])
    span = float(x[-1] - x[0]) + dx
    if abs(span - length_m) > 0.5 * dx + _DIVIDE_RTOL * length_m:
        raise ConfigError(
            field_name,
            f"{path}: the profile covers {span:g} m (x from {x[0]:g} m in steps of {dx:g} m) but "
            f"the cyclic track is {length_m:g} m; give one lap",
        )
    spacing = length_m / nx
    coarsest = float(np.max(np.diff(x)))
    if coarsest > 2.0 * spacing * (1.0 + 1e-9):
        # linear interpolation would hand the run a different, smoothed profile without a word
        raise ConfigError(
            field_name,
            f"{path}: samples up to {coarsest:g} m apart, coarser than twice the rail grid's "
            f"spacing ({spacing:g} m): wavelengths shorter than {2 * coarsest:g} m are missing "
            "and longer ones aliased into it; give the profile at the rail spacing or finer",
        )
    xs = np.arange(nx) * spacing
    zq = np.interp(np.mod(xs - x[0], length_m), x - x[0], z, period=length_m)
    meta = {
        "origin": "file",
        "path": str(path),
        "sha256": hashlib.sha256(path.read_bytes()).hexdigest(),
    }
    return RailSurface.from_profile(zq, length_m, y, meta)
