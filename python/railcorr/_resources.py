"""What a command will need, estimated from its input before anything is allocated
(docs/reliability.md, "Resource bounds").

Every command of the CLI calls one of the ``*_estimate`` functions on its parsed input and then
:func:`check`: a case that would not fit in this machine's memory is refused with a
:class:`~railcorr.errors.ConfigError` naming the key that drives the largest need (and the
others that drive it), before a single large array exists; a case that will take long says its
estimate on stderr. The estimates count the large arrays of each model, with the copies the
code makes of them (measured: docs/reliability.md, "estimate against peak RSS"):

* the rail surface grids, 2 rails × (track length / rail spacing) × lateral nodes;
* the roughness synthesis (an inverse FFT over the track's nodes per rail);
* the contact: Kalker's potential area (N nodes from the Hertz ellipse of the static load, its
  influence tables, the active-set stepper's dense factors ∝ N²) or the FASTSIM grid;
* the flexible wheelset's FE model (its own estimate: mesh, LU factors; ``max_harmonic``);
* the cyclic track's modes (assembled matrices ∝ the state size squared);
* the recorded histories of a passage.

Float arithmetic throughout: a typo's 10¹⁸ points gives an estimate of 10¹⁹ bytes, not an
overflow or an allocation.
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from railcorr._validation import _human_bytes
from railcorr.errors import ConfigError

if TYPE_CHECKING:
    from railcorr.case import Case
    from railcorr.track import TrackParameters
    from railcorr.wheelset import WheelsetConfig

#: What the interpreter with numpy, scipy, xarray/h5netcdf and the compiled core holds before
#: any model, and the small arrays of the models (measured: 150-160 MiB after the imports,
#: 186-200 MiB at the peak of a 6 m passage, varying from run to run; docs/reliability.md).
BASE_BYTES = 230e6
#: Copies of the two rail surfaces alive at the peak of a growth run: the initial surfaces and
#: their stack, the state's current heights, the passage's surfaces, the wear accumulators and
#: their stack, the passage result's surface and wear stacks, the checkpoint's archive in
#: memory and its bytes (measured: docs/reliability.md).
SURFACE_COPIES_RUN = 9.0
#: The same for one passage (no growth state, no checkpoint).
SURFACE_COPIES_PASSAGE = 4.0
#: Bytes per node² of the active-set stepper (its dense Cholesky factors of the contact and
#: stick sets, the influence matrix restricted to them): 0.68 GB at 5603 nodes
#: (docs/benchmarks.md, "Rust contact kernel").
STEPPER_BYTES_PER_NODE2 = 24.0
#: Bytes per node of the iterative solvers and of the influence tables (4 tables over the
#: lattice offsets, ≈ 16 offsets per node, and the solvers' work vectors).
CONTACT_BYTES_PER_NODE = 4.0 * 16.0 * 8.0 + 40.0 * 8.0
#: Bytes per recorded step of a passage (11 variables × 2 rails, and the positions) and per
#: step of the run-in (the lap before the recorded one, for its periodicity).
BYTES_PER_STEP = 8.0 * (11 * 2 + 1) * 2.0
#: Time per contact step of Kalker's stepper (s) at N nodes: 0.29 ms at 415 nodes, growing
#: like N^1.7 (docs/benchmarks.md); FASTSIM per grid element and step; the track per state
#: entry squared and step. Rough: a wait said on stderr, not a promise.
KALKER_STEP_S_415 = 0.29e-3
FASTSIM_S_PER_ELEMENT = 2e-8
TRACK_S_PER_STATE2 = 2.5e-10
#: Time per step of a passage outside the contacts and the track (the Python loop, the
#: recording, the wear): 1.2-1.7 ms measured on the loaded 2-core machine (docs/reliability.md).
STEP_OVERHEAD_S = 1.2e-3
#: Estimated run times beyond this are said on stderr before the work starts.
LONG_S = 20.0
#: The share of the available memory a command may plan to use.
MEMORY_SHARE = 0.9


@dataclass(frozen=True)
class Need:
    """One large allocation: what it is, its bytes, and the keys (or options) that drive it,
    the most driving first."""

    what: str
    bytes: float
    keys: tuple[str, ...]


@dataclass(frozen=True)
class Estimate:
    """The needs of one command, and its estimated run time (s; 0 = short)."""

    command: str
    needs: tuple[Need, ...]
    time_s: float = 0.0
    time_what: str = ""

    @property
    def memory_bytes(self) -> float:
        """The peak memory, B: the interpreter's own plus every need."""
        return BASE_BYTES + math.fsum(n.bytes for n in self.needs)

    def largest(self) -> Need | None:
        return max(self.needs, key=lambda n: n.bytes, default=None)

    def describe(self) -> str:
        parts = ", ".join(
            f"{n.what} {_human_bytes(n.bytes)}"
            for n in sorted(self.needs, key=lambda n: -n.bytes)
            if n.bytes >= 1e6
        )
        text = f"about {_human_bytes(self.memory_bytes)} of memory"
        if parts:
            text += f" ({parts})"
        if self.time_s >= 1.0:
            text += f" and about {_fmt_time(self.time_s)}" + (
                f" ({self.time_what})" if self.time_what else ""
            )
        return text


def _fmt_time(t: float) -> str:
    if not math.isfinite(t):
        return "forever"
    if t < 120:
        return f"{t:.0f} s"
    if t < 7200:
        return f"{t / 60:.0f} min"
    if t < 3 * 86400:
        return f"{t / 3600:.1f} h"
    return f"{t / 86400:.3g} days"


# ---------------------------------------------------------------------------------------------
# The machine
# ---------------------------------------------------------------------------------------------
def _meminfo() -> Mapping[str, float]:
    try:
        text = Path("/proc/meminfo").read_text(encoding="ascii")
    except OSError:
        return {}
    out = {}
    for line in text.splitlines():
        name, _, rest = line.partition(":")
        fields = rest.split()
        if fields and fields[0].isdigit():
            out[name] = float(fields[0]) * (1024.0 if fields[1:] == ["kB"] else 1.0)
    return out


def _own_rss_bytes() -> float:
    try:
        fields = Path("/proc/self/statm").read_text(encoding="ascii").split()
        return float(fields[1]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError):
        return 0.0


def available_memory_bytes() -> float:
    """The memory this process can count on: the kernel's MemAvailable (free plus reclaimable
    caches, /proc/meminfo) plus what the process already holds; the physical memory where the
    system does not say (``os.sysconf``). ``RAILCORR_MEMORY_BYTES`` overrides it (tests, or a
    batch job's own limit)."""
    forced = os.environ.get("RAILCORR_MEMORY_BYTES")
    if forced:
        try:
            return float(forced)
        except ValueError:
            raise ConfigError(
                "RAILCORR_MEMORY_BYTES", f"expected a number of bytes, got {forced!r}"
            ) from None
    info = _meminfo()
    if "MemAvailable" in info:
        return info["MemAvailable"] + _own_rss_bytes()
    try:
        return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (AttributeError, OSError, ValueError):  # pragma: no cover - not Linux/macOS
        return 16.0 * 2**30


def check(estimate: Estimate, *, say: bool = True) -> Estimate:
    """Refuse ``estimate`` if it does not fit in :data:`MEMORY_SHARE` of the available memory
    (a ConfigError naming the first key of the largest need, listing its others); say a long
    one on stderr. Returns the estimate."""
    limit = MEMORY_SHARE * available_memory_bytes()
    total = estimate.memory_bytes
    if not (math.isfinite(total) and total <= limit):
        big = estimate.largest()
        assert big is not None  # the base alone fits any machine that runs Python
        others = f" (driven by {', '.join(big.keys)})" if len(big.keys) > 1 else ""
        raise ConfigError(
            big.keys[0],
            f"{estimate.command}: {big.what} would need about {_human_bytes(big.bytes)}"
            f"{others}, in all about {_human_bytes(total)} of memory, more than the "
            f"{_human_bytes(limit)} this machine has available: make what drives it smaller "
            "(a coarser grid, a shorter track, fewer harmonics or nodes)",
        )
    if say and estimate.time_s > LONG_S:
        print(f"railcorr: note: {estimate.command} needs {estimate.describe()}", file=sys.stderr)
    return estimate


# ---------------------------------------------------------------------------------------------
# The models
# ---------------------------------------------------------------------------------------------
def _div(a: float, b: float) -> float:
    """a / b in floats: inf rather than an OverflowError (a 10³⁰⁰ over a 10⁻³⁰⁰)."""
    try:
        return a / b
    except (OverflowError, ZeroDivisionError):
        return math.inf


def _pow(x: float, e: float) -> float:
    try:
        return float(x**e)
    except OverflowError:
        return math.inf


def _ratio(value: float, default: float) -> float:
    """How far ``value`` is beyond its default (≥ 1 when larger), for ordering the keys."""
    try:
        return value / default if default > 0 else math.inf
    except (OverflowError, ZeroDivisionError):
        return math.inf


def _ordered(factors: Sequence[tuple[str, float]]) -> tuple[str, ...]:
    """Keys, the one the furthest beyond its default first."""
    return tuple(k for k, _ in sorted(factors, key=lambda kv: -kv[1]))


def surface_needs(
    length_m: float,
    spacing_m: float,
    lateral_nodes: float,
    copies: float,
    factors: Sequence[tuple[str, float]],
) -> Need:
    """The rail surface grids: 2 rails × nodes along × lateral nodes, ``copies`` alive."""
    nx = _div(length_m, spacing_m)
    n = 2.0 * nx * lateral_nodes
    return Need(
        f"the rail surface grids (2 × {nx:.3g} × {lateral_nodes:.3g} nodes, {copies:g} copies)",
        8.0 * n * copies,
        _ordered(factors),
    )


def roughness_need(
    length_m: float, spacing_m: float, n_per_band: float, keys: tuple[str, ...]
) -> Need:
    """The roughness synthesis of one rail: the spectrum (complex, nx/2), the profile and the
    FFT's work arrays; the sinusoids' tables (n_per_band × ≤ 30 bands)."""
    nx = _div(length_m, spacing_m)
    return Need(
        f"the roughness synthesis ({nx:.3g} points)",
        8.0 * 6.0 * nx + 8.0 * 5.0 * 30.0 * n_per_band,
        keys,
    )


def _hexagon_nodes(area: Any) -> float:
    """Nodes of a hexagonal potential area (|y| ≤ W, |x| + |y|/√3 ≤ L) of element side l."""
    L, W, l_e = area.half_length_m, area.half_width_m, area.element_size_m
    return (4.0 * L * W - 2.0 * W * W / math.sqrt(3.0)) / (math.sqrt(3.0) / 2.0 * l_e * l_e)


def kalker_need(
    area: Any, *, stepper: bool, count: int, keys: tuple[str, ...]
) -> tuple[Need, float]:
    """``count`` Kalker contacts on ``area``: tables, solvers, the stepper's factors; and the
    estimated time of one step of one contact (s)."""
    from railcorr.contact.kernel import ACTIVE_SET_MAX_NODES

    n = _hexagon_nodes(area)
    per = CONTACT_BYTES_PER_NODE * n
    if stepper and n <= ACTIVE_SET_MAX_NODES:
        per += STEPPER_BYTES_PER_NODE2 * n * n
    step_s = KALKER_STEP_S_415 * _pow(max(n, 1.0) / 415.0, 1.7)
    return (
        Need(f"{count} contact area(s) of {n:.3g} nodes (Kalker)", count * per, keys),
        step_s,
    )


def wheelset_need(cfg: WheelsetConfig) -> tuple[Need, float]:
    """The flexible wheelset's FE model and modes (its own estimate, fe.estimate_build)."""
    est = cfg.estimate()
    keys = ("wheelset.max_harmonic", "wheelset.mesh_size_m", "wheelset.corner_mesh_size_m")
    if est.corner_dominated:
        keys = ("wheelset.corner_mesh_size_m", "wheelset.max_harmonic", "wheelset.mesh_size_m")
    elif est.dofs < 1e6 and cfg.max_harmonic > 8:
        keys = ("wheelset.max_harmonic", "wheelset.mesh_size_m", "wheelset.corner_mesh_size_m")
    elif est.dofs >= 1e6:
        keys = ("wheelset.mesh_size_m", "wheelset.corner_mesh_size_m", "wheelset.max_harmonic")
    # the modal model kept: (harmonics × modes per harmonic) × DOFs is not kept, only the
    # contact and journal rows; the build's peak is the estimate's
    return (
        Need(
            f"the wheelset FE model ({est.dofs:.3g} DOFs per harmonic, "
            f"{cfg.max_harmonic + 1} harmonics)",
            est.memory_bytes,
            keys,
        ),
        est.time_s,
    )


def track_need(p: TrackParameters) -> tuple[Need, float]:
    """The cyclic track: its modes, the assembled matrices and the state's operators; and the
    time of one step (s)."""
    from railcorr.track.modes import estimated_mode_count

    n_modes = estimated_mode_count(p.rail, p.length_m, p.rail_mode_cutoff_Hz)
    n_dof = 2.0 * n_modes + 2.0 * p.n_bays
    b = 8.0 * (5.0 * n_dof * n_dof + 2.0 * p.n_bays * n_modes + p.length_m / 1e-3)
    # the time loop's operators on the state (x, v): ~ 3 (2 n)² entries
    b += 8.0 * 3.0 * (2.0 * n_dof) * (2.0 * n_dof)
    step_s = TRACK_S_PER_STATE2 * (2.0 * n_dof) * (2.0 * n_dof)
    keys = _ordered(
        [
            ("track.rail_mode_cutoff_Hz", _ratio(p.rail_mode_cutoff_Hz, 2500.0)),
            ("track.n_bays", _ratio(p.n_bays * p.sleeper_spacing_m, 36.0)),
        ]
    )
    return Need(f"the cyclic track ({n_dof:.3g} DOFs)", b, keys), step_s


def case_estimate(case: Case, *, command: str, passages: int = 1) -> Estimate:
    """A passage (``passages`` = 0 for none but the build) or a growth run of ``passages``."""
    from railcorr.contact.kernel import PotentialArea, hertz_for

    growth = command in ("railcorr run", "railcorr demo", "railcorr sweep", "railcorr study")
    L = case.track.length_m
    dx_rail = case.rail_spacing_m
    ny = float(len(case.rails.lateral_nodes_m)) if _lateral_ok(case) else math.inf
    surf_keys = [
        ("track.n_bays", _ratio(L, 36.0)),
        ("contact.element_size_m", _ratio(1e-3, case.contact.element_size_m)),
        ("rails.nodes_per_element", _ratio(case.rails.nodes_per_element, 1.0)),
        ("rails.lateral_spacing_m", _ratio(0.5e-3, case.rails.lateral_spacing_m)),
        ("rails.band_half_width_m", _ratio(case.rails.band_half_width_m, 0.015)),
    ]
    needs = [
        surface_needs(
            L, dx_rail, ny, SURFACE_COPIES_RUN if growth else SURFACE_COPIES_PASSAGE, surf_keys
        )
    ]
    irr = case.irregularity
    if irr.kind == "iso3095":
        needs.append(
            roughness_need(
                L,
                dx_rail,
                irr.n_per_band,
                ("track.n_bays", "contact.element_size_m", "irregularity.n_per_band"),
            )
        )
    # the contacts, sized for the static wheel load
    wheel_N = 0.5 * case.vehicle.axle_load_N
    contact = case.contact
    hz = hertz_for(contact.geometry, contact.material, normal_force_N=wheel_N)
    step = case.step_m
    steps = (case.run.run_in_m + L) / step
    if contact.model == "kalker":
        try:
            area = PotentialArea.from_hertz(contact.element_size_m, hz, margin=contact.margin)
        except ConfigError as exc:  # the kernel's node cap, by the case's own name
            text = str(exc).removeprefix(f"{exc.field}: ")
            raise ConfigError(f"contact.{exc.field}", text) from None
        need, contact_s = kalker_need(
            area,
            stepper=True,
            count=2,
            keys=("contact.element_size_m", "contact.margin", "vehicle.axle_load_N"),
        )
    else:
        nxg = math.ceil(contact.margin * hz.semi_axis_x_m / step) + 1
        nyg = math.ceil(contact.margin * contact.fastsim_strips / 2.0)
        cells = (2 * nxg + 1) * 2 * nyg
        need = Need(
            f"2 FASTSIM grids of {cells:.3g} elements",
            2 * 8.0 * 20 * cells,
            ("run.step_m", "contact.fastsim_strips"),
        )
        contact_s = FASTSIM_S_PER_ELEMENT * cells
    needs.append(need)
    track, track_s = track_need(case.track)
    needs.append(track)
    build_s = 0.0
    if case.vehicle.wheelset == "flexible":
        ws, build_s = wheelset_need(case.wheelset)
        needs.append(ws)
    n_lap = L / step
    needs.append(
        Need(
            f"the recorded histories ({n_lap:.3g} steps a lap)",
            BYTES_PER_STEP * n_lap * (3.0 if growth else 1.0),
            ("track.n_bays", "run.step_m"),
        )
    )
    loop_s = max(passages, 1) * steps * (2.0 * contact_s + track_s + STEP_OVERHEAD_S)
    what = f"{max(passages, 1)} × {steps:.3g} steps"
    if build_s >= 1.0:
        what = f"the wheelset's build {_fmt_time(build_s)}, " + what
    return Estimate(command, tuple(needs), build_s + loop_s, what)


def _lateral_ok(case: Case) -> bool:
    r = case.rails
    return r.band_half_width_m / r.lateral_spacing_m < 1e15


def points_estimate(cases: Sequence[Case], *, command: str, workers: int) -> Estimate:
    """Independent growth runs on ``workers`` local processes at once: the largest point's
    needs, ``workers`` times (a Dask worker runs one point: ``workers`` = 1)."""
    if not cases:
        return Estimate(command, ())
    seen: dict[str, Estimate] = {}
    for c in cases:
        seen.setdefault(c.to_toml(), case_estimate(c, command=command, passages=c.run.passages))
    big = max(seen.values(), key=lambda e: e.memory_bytes)
    w = max(1, int(workers))
    if w == 1:
        return big
    needs = tuple(
        Need(f"{n.what} × {w} workers", n.bytes * w, (*n.keys, "--workers")) for n in big.needs
    )
    return Estimate(command, needs, big.time_s, big.time_what)


def contact_case_estimate(case: Any, *, command: str = "railcorr contact") -> Estimate:
    """``railcorr contact``: one potential area (:class:`railcorr.contact.case.ContactCase`);
    transient rolling on it with the stepper where the area allows it."""
    from railcorr.contact.kernel import ACTIVE_SET_MAX_NODES

    area = case.potential_area()
    rl = case.rolling
    transient = rl is not None and rl.mode == "transient"
    given = case.mesh.half_length_m is not None and case.mesh.half_width_m is not None
    keys = ("mesh.element_size_m",) + (
        ("mesh.half_length_m", "mesh.half_width_m") if given else ("mesh.margin", "load")
    )
    need, step_s = kalker_need(area, stepper=transient, count=1, keys=keys)
    steps = float(rl.steps) if transient else 1.0
    if _hexagon_nodes(area) > ACTIVE_SET_MAX_NODES or not transient:
        step_s *= 5.0  # the iterative solvers (docs/benchmarks.md: 5-8 times the stepper's)
    return Estimate(command, (need,), steps * step_s, f"{steps:.3g} steps")


def track_estimate(
    p: TrackParameters, *, points: float, positions: float, command: str
) -> Estimate:
    """``railcorr track receptance``: the track and its receptance table."""
    need, _ = track_need(p)
    table = Need(
        f"the receptance table ({points:.3g} frequencies × {positions:.3g} positions)",
        16.0 * 4.0 * points * max(positions, 1.0),
        ("--points", "--x"),
    )
    return Estimate(command, (need, table))


def wheelset_estimate(cfg: WheelsetConfig, *, speeds: float = 0.0, command: str) -> Estimate:
    """``railcorr wheelset modes|campbell``: the build and the Campbell table."""
    need, build_s = wheelset_need(cfg)
    needs = [need]
    if speeds:
        needs.append(
            Need(
                f"the Campbell table ({speeds:.3g} speeds)",
                8.0 * 4.0 * speeds * 400.0,
                ("--speed-kmh",),
            )
        )
    return Estimate(command, tuple(needs), build_s, "the wheelset's build")


def roughness_estimate(
    length_m: float, spacing_m: float, n_per_band: float, *, command: str
) -> Estimate:
    """``railcorr roughness``: one profile, its band analysis and its CSV text."""
    nx = _div(length_m, spacing_m)
    keys = _ordered(
        [("--length-m", _ratio(length_m, 36.0)), ("--spacing-m", _ratio(1e-3, spacing_m))]
    )
    return Estimate(
        command,
        (
            roughness_need(length_m, spacing_m, n_per_band, keys),
            Need(f"the profile's spectrum and CSV ({nx:.3g} points)", 8.0 * 8.0 * nx, keys),
        ),
    )


def file_estimate(
    path: str | Path, *, per_byte: float, what: str, key: str, command: str
) -> Estimate:
    """A command that reads a file into memory: ``per_byte`` bytes per byte of the file."""
    try:
        size = float(Path(path).stat().st_size)
    except OSError:
        size = 0.0  # the reader names a missing file itself
    return Estimate(
        command, (Need(f"{what} ({_human_bytes(size)} on disk)", per_byte * size, (key,)),)
    )


__all__ = [
    "Estimate",
    "Need",
    "available_memory_bytes",
    "case_estimate",
    "check",
    "contact_case_estimate",
    "file_estimate",
    "roughness_estimate",
    "track_estimate",
    "wheelset_estimate",
]
