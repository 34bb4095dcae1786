"""The corrugation growth loop: passages one after another on the worn rails (paper §3, §4.2).

Each simulated passage runs on the surfaces left by the previous one (eq 20,
z_n = z_{n−1} − N_u Δz, N_u = ``[run] passages_per_update`` real passages per simulated one); its
wear Δz is mapped onto the rails (eq 19, :mod:`railcorr.wear.mapping`). After every passage an
atomic checkpoint holds what is needed to go on (the surfaces, the history so far); ``resume``
continues a run killed at any moment and gives bit-identical results (every passage starts from
the static equilibrium on its surfaces, so nothing else carries over).

The run file (:meth:`GrowthResult.to_xarray`, names as other tools read them): ``profile_m``
(passage, rail, x_m), ``wear_depth_m`` (simulated_passage, rail, x_m), ``growth_rate`` (rail,
band; eq 21 per real passage, γ = ln(Z_n/Z_0)/(n N_u), coordinate ``band_centre_wavelength_m``),
``wear_ratio`` (rail, band; Figure 12), ``normal_force_ratio_N_m`` and
``longitudinal_force_ratio_N_m`` (rail, band; Figure 13, coordinate
``band_centre_frequency_Hz`` = V/λ); attributes ``config_toml``, ``passages``,
``passages_per_update``, ``railcorr_version``, ``wall_time_s``.
"""

from __future__ import annotations

import hashlib
import io
import json
import math
import time
import zipfile
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from railcorr import _validation as v
from railcorr._io import versions, write_atomic
from railcorr._lock import holds_output_lock
from railcorr.case import Case
from railcorr.errors import ConfigError
from railcorr.interaction import Passage, PassageResult, initial_surfaces
from railcorr.interaction.results import open_dataset, write_netcdf_atomic
from railcorr.sections import MAX_PASSAGES
from railcorr.spectra import BandGrid, fractional_octave_bands
from railcorr.surface import RailSurface

FloatArray = NDArray[np.float64]

CHECKPOINT_FORMAT = "railcorr.GrowthCheckpoint/1"
#: Bands of the growth rates: 1/24 octave (paper §4.2), centres from 3.15 mm to 630 mm (the
#: paper's roughness bands), limited by the rail grid and the track length.
BAND_FRACTION = 24
#: Largest change of any band's amplitude per update, relative to the amplitude: beyond, the
#: profile no longer "changes little per update" (eq 20's linearisation; docs/growth.md).
MAX_UPDATE_RATIO = 0.05
#: A band holds content when its initial amplitude exceeds this share of the largest band's.
PRESENT_FRACTION = 1e-6


def checkpoint_path(out: str | Path) -> Path:
    """Where the checkpoint of the run writing ``out`` lives."""
    p = Path(out)
    return p.with_name(p.name + ".checkpoint.npz")


# ------------------------------------------------------------------ the state of a run
@dataclass(eq=False)
class GrowthState:
    """What a run has done so far (the checkpoint's content)."""

    case_toml: str
    identity: str  # _identity(case): the run's case but for its passages
    surfaces_z: FloatArray  # (2, ny, nx) current surfaces
    profiles: list[FloatArray] = field(default_factory=list)  # (2, nx) per passage 0..n
    wear: list[FloatArray] = field(default_factory=list)  # (2, nx) centre line, per passage
    wear_volume_m3: list[FloatArray] = field(default_factory=list)  # (2,)
    mean_normal_force_N: list[FloatArray] = field(default_factory=list)
    mean_force_x_N: list[FloatArray] = field(default_factory=list)
    first_forces: FloatArray | None = None  # (2 vars N, F_x, 2 rails, steps) of passage 1
    first_position_m: FloatArray | None = None
    wall_time_s: float = 0.0

    @property
    def passages(self) -> int:
        return len(self.wear)

    def save(self, path: Path) -> None:
        buf = io.BytesIO()
        n = self.passages
        from railcorr import __version__

        header = {
            "format": CHECKPOINT_FORMAT,
            "railcorr_version": __version__,
            "passages": n,
            "wall_time_s": self.wall_time_s,
            "identity_sha256": self.identity,
        }
        arrays: dict[str, Any] = {
            "surfaces_z": self.surfaces_z,
            "profiles": np.array(self.profiles),
            "header_json": np.array(json.dumps(header)),
            "case_toml": np.array(self.case_toml),
        }
        if n:
            arrays.update(
                wear=np.array(self.wear),
                wear_volume_m3=np.array(self.wear_volume_m3),
                mean_normal_force_N=np.array(self.mean_normal_force_N),
                mean_force_x_N=np.array(self.mean_force_x_N),
                first_forces=self.first_forces,
                first_position_m=self.first_position_m,
            )
        np.savez(buf, **arrays)
        write_atomic(path, buf.getvalue())

    @classmethod
    def load(cls, path: Path, case: Case) -> GrowthState:
        """Read a checkpoint of ``case``; a truncated, foreign or other-case file is an error."""
        try:
            with np.load(path, allow_pickle=False) as f:
                header = json.loads(str(f["header_json"]))
                if not isinstance(header, dict) or header.get("format") != CHECKPOINT_FORMAT:
                    raise ConfigError(str(path), f"not a railcorr checkpoint ({header!r})")
                check_same_version(path, header.get("railcorr_version"), "the checkpoint")
                toml = str(f["case_toml"])
                n = int(header["passages"])
                st = cls(
                    toml,
                    str(header.get("identity_sha256", "")),
                    np.array(f["surfaces_z"]),
                    list(np.array(f["profiles"])),
                )
                if n:
                    st.wear = list(np.array(f["wear"]))
                    st.wear_volume_m3 = list(np.array(f["wear_volume_m3"]))
                    st.mean_normal_force_N = list(np.array(f["mean_normal_force_N"]))
                    st.mean_force_x_N = list(np.array(f["mean_force_x_N"]))
                    st.first_forces = np.array(f["first_forces"])
                    st.first_position_m = np.array(f["first_position_m"])
                st.wall_time_s = float(header.get("wall_time_s", 0.0))
        except FileNotFoundError:
            raise ConfigError(str(path), "no checkpoint to resume from") from None
        except ConfigError:
            raise
        except (OSError, ValueError, KeyError, TypeError, EOFError, zipfile.BadZipFile) as exc:
            raise ConfigError(str(path), f"truncated or foreign checkpoint: {exc}") from None
        if st.identity != _identity(case):
            raise ConfigError(
                str(path),
                "the checkpoint belongs to another case (its config_toml differs in more "
                "than run.passages)",
            )
        if st.passages != n or len(st.profiles) != n + 1:
            raise ConfigError(str(path), "inconsistent checkpoint (passage counts differ)")
        return st


def _check_state(st: GrowthState, path: Path, shape: tuple[int, ...]) -> None:
    """A checkpoint's arrays must be those of this case's grid, finite, one per passage."""
    n, nx = st.passages, shape[-1]
    steps = None if st.first_position_m is None else st.first_position_m.shape
    want: list[tuple[str, list[Any] | Any, tuple[int, ...] | None]] = [
        ("surfaces_z", [st.surfaces_z], shape),
        ("profiles", st.profiles, (2, nx)),
        ("wear", st.wear, (2, nx)),
        ("wear_volume_m3", st.wear_volume_m3, (2,)),
        ("mean_normal_force_N", st.mean_normal_force_N, (2,)),
        ("mean_force_x_N", st.mean_force_x_N, (2,)),
    ]
    if n:
        if steps is None or st.first_forces is None or len(steps) != 1:
            raise ConfigError(str(path), "inconsistent checkpoint (first passage's forces)")
        want += [("first_forces", [st.first_forces], (2, 2, *steps))]
    for name, arrays, sh in want:
        count = 1 if name in ("surfaces_z", "first_forces") else n + (name == "profiles")
        if len(arrays) != count or any(
            np.shape(a) != sh or not np.isfinite(a).all() for a in arrays
        ):
            raise ConfigError(
                str(path),
                f"inconsistent checkpoint ({name}: {count} arrays of shape {sh} expected, finite)",
            )


def _identity(case: Case) -> str:
    """The case as a run's identity: everything but how many passages it goes on for (a run
    resumed with more passages continues the same run), with the content of its irregularity
    files (the same path holding another profile is another run)."""
    text = replace(case, run=replace(case.run, passages=1)).to_toml()
    text += json.dumps(case.input_files(), sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()


# ------------------------------------------------------------------ the loop
def _surfaces(base: tuple[RailSurface, RailSurface], z: FloatArray) -> tuple[RailSurface, ...]:
    return tuple(s.with_heights(z[r]) for r, s in enumerate(base))


def _centre(surface_like: FloatArray, y_m: FloatArray) -> FloatArray:
    j = int(np.argmin(np.abs(y_m)))
    return np.asarray(surface_like[:, j, :])


@holds_output_lock  # one run per output: a second one is refused, not interleaved
def run_growth(
    case: Case,
    out: str | Path,
    *,
    passages: int | None = None,
    resume: bool = False,
    progress: bool = False,
    passage: Passage | None = None,
    on_passage: Any = None,
    _on_step: Any = None,
) -> GrowthResult:
    """Simulated passages on the worn rails; writes ``out`` (RUN.nc) at the end and a
    checkpoint after every passage (see the module docstring). ``on_passage(n, total, result)``
    is called after each passage (progress reports)."""
    n_total = case.run.passages
    if passages is not None:  # the run's own key caps it: refused by the name it was given
        n_total = v.integer("--passages", passages, minimum=1, maximum=MAX_PASSAGES)
    # the outputs echo the passages actually run
    case = replace(case, run=replace(case.run, passages=n_total))
    ckpt = checkpoint_path(out)
    base = initial_surfaces(case)
    y_m = base[0].y_m
    if not resume and ckpt.exists():
        raise ConfigError(
            "--resume",
            f"{str(ckpt)!r} holds an interrupted run of this output: resume it (--resume, "
            "resume=True) or delete the checkpoint to start again",
        )
    if resume and ckpt.exists():
        state = GrowthState.load(ckpt, case)
        if state.passages > n_total:
            raise ConfigError(
                "--passages",
                f"the checkpoint already holds {state.passages} passages, more than the "
                f"{n_total} asked for",
            )
        _check_state(state, ckpt, (2, *base[0].z_m.shape))
    elif resume and Path(out).exists():
        raise ConfigError(str(out), "the run is complete (no checkpoint left to resume from)")
    else:
        z0 = np.stack([s.z_m for s in base])
        state = GrowthState(case.to_toml(), _identity(case), z0, [_centre(z0, y_m)])
    p = Passage(case) if passage is None else passage
    Nu = case.run.passages_per_update
    dx = float(base[0].x_m[1] - base[0].x_m[0])
    edges = np.asarray(growth_bands(case.track.length_m, dx).edges_m)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(
            total=n_total,
            initial=min(state.passages, n_total),
            unit="passage",
            desc="growth",
            leave=True,
        )
    t0 = time.perf_counter()
    while state.passages < n_total:
        surf = _surfaces(base, state.surfaces_z)
        res = p.run(surf, progress=progress, on_step=_on_step)  # type: ignore[arg-type]
        assert res.wear_depth_m is not None
        dz = res.wear_depth_m
        _check_update(Nu, state.profiles[0], state.profiles[-1], _centre(dz, y_m), dx, edges)
        state.surfaces_z = state.surfaces_z - Nu * dz  # eq 20
        state.profiles.append(_centre(state.surfaces_z, y_m))
        state.wear.append(_centre(dz, y_m))
        state.wear_volume_m3.append(np.array(res.wear_volume_m3()))
        state.mean_normal_force_N.append(res["normal_force_N"].mean(axis=1))
        state.mean_force_x_N.append(res["force_x_N"].mean(axis=1))
        if state.first_forces is None:
            state.first_forces = np.stack([res["normal_force_N"], res["force_x_N"]])
            state.first_position_m = res.position_m.copy()
        state.wall_time_s += time.perf_counter() - t0
        t0 = time.perf_counter()
        state.save(ckpt)
        if bar is not None:
            bar.update(1)
        if on_passage is not None:
            on_passage(state.passages, n_total, res)
    if bar is not None:
        bar.close()
    result = GrowthResult.from_state(case, state, base[0].x_m, _wheelset_lines(p, case))
    result.save(out)
    ckpt.unlink(missing_ok=True)
    return result


def growth_bands(length_m: float, spacing_m: float) -> BandGrid:
    """The 1/24-octave bands of the growth rates: 3.15 mm (at least 3 grid spacings) to 630 mm
    (at most half the track)."""
    lo = max(0.00315, 3.0 * spacing_m)
    hi = min(0.63, length_m / 2.0)
    return fractional_octave_bands(BAND_FRACTION, lo, hi)


def _present(z0: FloatArray) -> NDArray[np.bool_]:
    """Bands with initial content (the others have no growth rate)."""
    if not np.any(z0 > 0):
        return np.zeros(z0.shape, dtype=bool)
    return np.asarray(z0 > PRESENT_FRACTION * np.nanmax(z0))


def _check_update(
    Nu: float,
    z0: FloatArray,
    z: FloatArray,
    wear: FloatArray,
    spacing_m: float,
    edges: FloatArray,
) -> None:
    """Refuse an update that changes a band's amplitude by more than MAX_UPDATE_RATIO of it.

    Per rail and per band with initial content: N_u |ΔZ_i| ≤ 0.05 |Z_i|, Z_i the band amplitude
    of the current centre line and ΔZ_i that of the passage's wear (both mean-free: a uniform
    lowering changes nothing)."""
    for r in range(z.shape[0]):
        present = _present(_band_rms(z0[r], spacing_m, edges))
        zi = _band_rms(z[r], spacing_m, edges)
        dzi = _band_rms(wear[r], spacing_m, edges)
        with np.errstate(invalid="ignore", divide="ignore"):
            ratio = np.where(present & (zi > 0.0), Nu * dzi / zi, 0.0)
        ratio = np.nan_to_num(ratio, nan=0.0)
        worst = int(np.argmax(ratio))
        if ratio[worst] > MAX_UPDATE_RATIO:
            centre = math.sqrt(edges[worst] * edges[worst + 1])
            raise ConfigError(
                "run.passages_per_update",
                f"{Nu:g} real passages per update change rail {r}'s band at "
                f"{centre * 1e3:.3g} mm by {ratio[worst]:.1%} of its amplitude, more than "
                f"{MAX_UPDATE_RATIO:.0%}: the profile must change little per update (eq 20); "
                f"use at most {_round_down(max(1.0, MAX_UPDATE_RATIO * Nu / ratio[worst]))}",
            )


def _round_down(x: float) -> str:
    """x to 3 significant digits, rounded down (a suggested limit that itself passes)."""
    scale = 10.0 ** (math.floor(math.log10(x)) - 2)
    return f"{math.floor(x / scale) * scale:.3g}"


def _wheelset_lines(p: Passage, case: Case) -> tuple[tuple[str, float], ...]:
    """The flexible wheelset's Campbell lines at the run's speed (20 Hz – 2 kHz), for reports."""
    if p.built_wheelset is None:
        return ()
    from railcorr.wheelset import campbell

    cb = campbell(p.built_wheelset.model, np.array([0.0, case.vehicle.speed_kmh]))
    return tuple(
        (b.label, float(b.f_Hz[-1]))
        for b in cb.branches
        if b.type != "rigid" and 20.0 <= b.f_Hz[-1] <= 2000.0
    )


# ------------------------------------------------------------------ the result
def corrugation_growth(
    z0: FloatArray,
    zn: FloatArray,
    wear: FloatArray,
    spacing_m: float,
    length_m: float,
    wavelength_m: float,
    represented_passages: float,
) -> list[dict[str, float]]:
    """Per rail (arrays (2, nx)): the snapped corrugation wavelength, its growth rate per real
    passage ln(|Z_n|/|Z_0|)/(n N_u) at its own line (eq 21 on one line: the lap holds a whole
    number of wavelengths, so the line is exact) and the wear's phase relative to it
    (:func:`railcorr.spectra.phase_at_wavelength`; ±180° = wear in the troughs)."""
    from railcorr.spectra import phase_at_wavelength

    k = max(1, round(length_m / wavelength_m))
    lam = length_m / k
    out = []
    for r in (0, 1):
        a0 = abs(np.fft.rfft(z0[r])[k])
        if a0 == 0.0:
            out.append({"wavelength_m": lam, "growth_rate": math.nan, "wear_phase_deg": math.nan})
            continue
        an = abs(np.fft.rfft(zn[r])[k])
        ph = phase_at_wavelength(wear[r], z0[r], spacing_m, lam, half_width_lines=0)
        out.append(
            {
                "wavelength_m": lam,
                "growth_rate": math.log(an / a0) / represented_passages,  # eq 21
                "wear_phase_deg": ph.phase_deg,
            }
        )
    return out


def _band_rms(z: FloatArray, spacing_m: float, edges: FloatArray) -> FloatArray:
    """Energetic band rms of a lap-periodic signal (exact lines: the record is one period)."""
    n = z.size
    X = np.fft.rfft(z - z.mean())
    amp = (2.0 / n) * np.abs(X[1 : (n - 1) // 2 + 1])
    lam = n * spacing_m / np.arange(1, amp.size + 1)
    band = np.searchsorted(edges, lam, side="right") - 1
    ok = (band >= 0) & (band < edges.size - 1)
    power = np.bincount(band[ok], weights=amp[ok] ** 2 / 2.0, minlength=edges.size - 1)
    lines = np.bincount(band[ok], minlength=edges.size - 1)
    out = np.sqrt(power)
    out[lines == 0] = np.nan
    return out


@dataclass(frozen=True, eq=False)
class GrowthResult:
    """A finished growth run: the centre-line history and its band analysis (module docs)."""

    case: Case
    x_m: FloatArray
    profiles: FloatArray  # (n+1, 2, nx)
    wear: FloatArray  # (n, 2, nx)
    wear_volume_m3: FloatArray  # (n, 2)
    mean_normal_force_N: FloatArray
    mean_force_x_N: FloatArray
    first_forces: FloatArray  # (2, 2, steps)
    first_position_m: FloatArray
    wall_time_s: float
    band_centre_m: FloatArray
    band_edges_m: FloatArray
    growth_rate: FloatArray  # (2, bands)
    wear_ratio: FloatArray
    normal_force_ratio: FloatArray
    longitudinal_force_ratio: FloatArray
    wheelset_lines: tuple[tuple[str, float], ...] = ()
    #: The railcorr version that computed it (a loaded file's; None: this process's).
    railcorr_version: str | None = None

    @classmethod
    def from_state(
        cls,
        case: Case,
        st: GrowthState,
        x_m: FloatArray,
        wheelset_lines: tuple[tuple[str, float], ...] = (),
    ) -> GrowthResult:
        assert st.first_forces is not None and st.first_position_m is not None
        profiles = np.array(st.profiles)
        wear = np.array(st.wear)
        L = case.track.length_m
        dx = float(x_m[1] - x_m[0])
        grid = growth_bands(L, dx)
        edges = np.asarray(grid.edges_m)
        n, Nu = wear.shape[0], case.run.passages_per_update
        gr = np.full((2, len(grid)), np.nan)
        wr = np.full((2, len(grid)), np.nan)
        nf = np.full((2, len(grid)), np.nan)
        lf = np.full((2, len(grid)), np.nan)
        order = np.argsort(st.first_position_m, kind="stable")
        ds = L / st.first_position_m.size
        for r in (0, 1):
            z0 = _band_rms(profiles[0, r], dx, edges)
            zn = _band_rms(profiles[-1, r], dx, edges)
            present = _present(z0)
            with np.errstate(invalid="ignore", divide="ignore"):
                gr[r] = np.where(present, np.log(zn / z0) / (n * Nu), np.nan)  # eq 21
                wr[r] = np.where(present, _band_rms(wear.mean(axis=0)[r], dx, edges) / z0, np.nan)
                Nx = st.first_forces[0, r, order]
                Fx = st.first_forces[1, r, order]
                nf[r] = np.where(present, _band_rms(Nx, ds, edges) / z0, np.nan)
                lf[r] = np.where(present, _band_rms(Fx, ds, edges) / z0, np.nan)
        return cls(
            case=case,
            x_m=np.asarray(x_m),
            profiles=profiles,
            wear=wear,
            wear_volume_m3=np.array(st.wear_volume_m3),
            mean_normal_force_N=np.array(st.mean_normal_force_N),
            mean_force_x_N=np.array(st.mean_force_x_N),
            first_forces=st.first_forces,
            first_position_m=st.first_position_m,
            wall_time_s=st.wall_time_s,
            band_centre_m=np.asarray(grid.centre_m),
            band_edges_m=edges,
            growth_rate=gr,
            wear_ratio=wr,
            normal_force_ratio=nf,
            longitudinal_force_ratio=lf,
            wheelset_lines=wheelset_lines,
        )

    @property
    def passages(self) -> int:
        return int(self.wear.shape[0])

    def corrugation(self) -> list[dict[str, float]] | None:
        """For a sinusoidal irregularity, per rail: its wavelength, growth rate per real passage
        and the phase of the wear relative to it (180° = wear in the troughs = growth)."""
        irr = self.case.irregularity
        if irr.kind != "sinusoid":
            return None
        return corrugation_growth(
            self.profiles[0],
            self.profiles[-1],
            self.wear.mean(axis=0),
            float(self.x_m[1] - self.x_m[0]),
            self.case.track.length_m,
            irr.wavelength_m,
            self.passages * self.case.run.passages_per_update,
        )

    def summary(self) -> dict[str, Any]:
        """The ``railcorr run --json`` object."""
        Nu = self.case.run.passages_per_update
        rails = []
        for r in (0, 1):
            ok = np.isfinite(self.growth_rate[r])
            rails.append(
                {
                    "band_centre_wavelength_m": self.band_centre_m[ok].tolist(),
                    "growth_rate": self.growth_rate[r, ok].tolist(),
                }
            )
        out: dict[str, Any] = {
            "passages": self.passages,
            "represented_passages": self.passages * Nu,
            "wall_time_s": self.wall_time_s,
            "rails": rails,
        }
        corr = self.corrugation()
        if corr is not None:
            out["corrugation"] = corr
        return out

    def to_xarray(self) -> Any:
        import xarray as xr

        from railcorr import __version__

        V = self.case.vehicle.speed_m_s
        band = np.arange(self.band_centre_m.size)
        ds = xr.Dataset(
            {
                "profile_m": (
                    ("passage", "rail", "x_m"),
                    self.profiles,
                    {"units": "m", "long_name": "centre-line running-surface height"},
                ),
                "wear_depth_m": (
                    ("simulated_passage", "rail", "x_m"),
                    self.wear,
                    {"units": "m", "long_name": "centre-line wear of each simulated passage"},
                ),
                "growth_rate": (
                    ("rail", "band"),
                    self.growth_rate,
                    {
                        "units": "1",
                        "long_name": "global corrugation growth rate per real passage (eq 21)",
                    },
                ),
                "wear_ratio": (
                    ("rail", "band"),
                    self.wear_ratio,
                    {
                        "units": "1",
                        "long_name": "wear depth amplitude / initial roughness amplitude",
                    },
                ),
                "normal_force_ratio_N_m": (
                    ("rail", "band"),
                    self.normal_force_ratio,
                    {"units": "N/m", "long_name": "normal force amplitude / roughness amplitude"},
                ),
                "longitudinal_force_ratio_N_m": (
                    ("rail", "band"),
                    self.longitudinal_force_ratio,
                    {
                        "units": "N/m",
                        "long_name": "longitudinal force amplitude / roughness amplitude",
                    },
                ),
                "wear_volume_m3": (
                    ("simulated_passage", "rail"),
                    self.wear_volume_m3,
                    {"units": "m3"},
                ),
                "mean_normal_force_N": (
                    ("simulated_passage", "rail"),
                    self.mean_normal_force_N,
                    {"units": "N"},
                ),
                "mean_force_x_N": (
                    ("simulated_passage", "rail"),
                    self.mean_force_x_N,
                    {"units": "N"},
                ),
            },
            coords={
                "passage": ("passage", np.arange(self.profiles.shape[0])),
                "simulated_passage": ("simulated_passage", np.arange(1, self.passages + 1)),
                "rail": ("rail", np.array([0, 1])),
                "x_m": ("x_m", self.x_m, {"units": "m"}),
                "band": ("band", band),
                "band_centre_wavelength_m": ("band", self.band_centre_m, {"units": "m"}),
                "band_centre_frequency_Hz": ("band", V / self.band_centre_m, {"units": "Hz"}),
            },
            attrs={
                "config_toml": self.case.to_toml(),
                "passages": self.passages,
                "passages_per_update": self.case.run.passages_per_update,
                "railcorr_version": __version__,
                "wall_time_s": self.wall_time_s,
                "band_fraction": BAND_FRACTION,
                "versions": "; ".join(f"{k} {val}" for k, val in versions().items()),
                "input_files_json": json.dumps(self.case.input_files()),
                "rail_0": "low rail (inner wheel)",
                "rail_1": "high rail (outer wheel)",
            },
        )
        if self.wheelset_lines:
            labels, freqs = zip(*self.wheelset_lines, strict=True)
            ds["wheelset_line_frequency_Hz"] = (
                ("wheelset_line",),
                np.array(freqs),
                {"units": "Hz", "long_name": "the wheelset's Campbell lines at the run's speed"},
            )
            ds = ds.assign_coords(wheelset_line_label=("wheelset_line", np.array(labels)))
        return ds

    def to_dict(self) -> dict[str, Any]:
        """The summary (:meth:`summary`, the ``--json`` object)."""
        return self.summary()

    def plot(self, ax: Any = None) -> Any:
        """Growth rate per band for both rails on a reversed wavelength axis in mm (Figure 11),
        growing bands shaded, γ in scaled units; returns the axes."""
        from railcorr import plotting

        ax = plotting.axes(ax)
        lam = self.band_centre_m
        for r in (0, 1):
            g = self.growth_rate[r]
            st = plotting.rail_style(r, int(np.isfinite(g).sum()))
            ax.plot(lam, g, **st)
            ax.fill_between(lam, 0.0, g, where=g > 0, color=st["color"], alpha=0.15, step="mid")
        ax.axhline(0.0, color="k", lw=0.6)
        plotting.wavelength_axis(ax)
        gr = self.growth_rate
        plotting.scaled_axis(
            ax, "y", quantity="growth rate γ", unit="per passage", values=gr[np.isfinite(gr)]
        )
        ax.grid(True, which="major", alpha=0.25)
        ax.legend(fontsize=plotting.FONT["key"])
        return ax

    def save(self, path: str | Path) -> Path:
        """Write the run file (NetCDF-4, h5netcdf), atomically."""
        return write_netcdf_atomic(self.to_xarray(), path)

    @classmethod
    def load(cls, path: str | Path) -> GrowthResult:
        """Read a run file written by :meth:`save` (a foreign file is a named error)."""
        import tomllib

        ds = open_dataset(path, ("profile_m", "wear_depth_m", "growth_rate"))
        a = ds.attrs
        lines: tuple[tuple[str, float], ...] = ()
        if "wheelset_line_frequency_Hz" in ds:
            lines = tuple(
                (str(lab), float(f))
                for lab, f in zip(
                    ds["wheelset_line_label"].values,
                    ds["wheelset_line_frequency_Hz"].values,
                    strict=True,
                )
            )
        centre = ds["band_centre_wavelength_m"].values
        from railcorr.spectra import fractional_octave_bands

        grid = fractional_octave_bands(
            int(a.get("band_fraction", BAND_FRACTION)), centre[0], centre[-1]
        )
        return cls(
            case=Case.from_dict(tomllib.loads(a["config_toml"])),
            x_m=ds["x_m"].values,
            profiles=ds["profile_m"].values,
            wear=ds["wear_depth_m"].values,
            wear_volume_m3=ds["wear_volume_m3"].values,
            mean_normal_force_N=ds["mean_normal_force_N"].values,
            mean_force_x_N=ds["mean_force_x_N"].values,
            first_forces=np.zeros((2, 2, 0)),
            first_position_m=np.zeros(0),
            wall_time_s=float(a["wall_time_s"]),
            band_centre_m=centre,
            band_edges_m=np.asarray(grid.edges_m),
            growth_rate=ds["growth_rate"].values,
            wear_ratio=ds["wear_ratio"].values,
            normal_force_ratio=ds["normal_force_ratio_N_m"].values,
            longitudinal_force_ratio=ds["longitudinal_force_ratio_N_m"].values,
            wheelset_lines=lines,
            railcorr_version=str(a.get("railcorr_version", "")) or None,
        )


def check_same_version(path: str | Path, written_by: str | None, what: str) -> None:
    """Refuse to continue or reuse work of another railcorr version: its passages (or points)
    and this version's would come from different models (e.g. 0.2.0's rigid slip)."""
    from railcorr import __version__

    if written_by != __version__:
        raise ConfigError(
            str(path),
            f"{what} was written by railcorr {written_by or '(before 0.2.0)'}, this is "
            f"railcorr {__version__}: results of two versions would be mixed; start it again "
            "(another output, or delete the old files) or finish it with that version",
        )


__all__ = [
    "GrowthResult",
    "GrowthState",
    "PassageResult",
    "check_same_version",
    "checkpoint_path",
    "run_growth",
]
