"""The paper's study (Vila Tortosa et al. 2014, §4): its four simulations, the contrasts it argues
for, the sensitivities to the choices it leaves open, speed scans through its two crossings and
seed ensembles of its broadband runs, each an independent growth run
(:func:`railcorr.sweep.run_points`: local cores or a Dask cluster, resumable), judged finding by
finding (:mod:`railcorr.study.findings`) and written as ``summary.md``, ``summary.json`` and
figures. ``docs/paper.md`` discusses the outcome.

A study is not a fit: every run is one of the paper's cases (``data/paper/*.toml``, the same
files as ``examples/paper/``) with one value replaced, and the replaced value is named in the run.
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import Executor, Future
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from railcorr import __version__
from railcorr._io import write_atomic
from railcorr.case import Case
from railcorr.errors import ConfigError
from railcorr.results import jsonable
from railcorr.study.findings import (
    Ensemble,
    Finding,
    finding_1,
    finding_2,
    finding_3,
    finding_4,
    finding_5,
    finding_6,
)

#: The paper's four simulations (Table 4) and their case files in ``railcorr/data/paper``.
SIMULATIONS: dict[str, str] = {
    "B-F": "bf.toml",
    "B-B": "bb.toml",
    "ISO-142": "iso3095_142.toml",
    "ISO-198": "iso3095_198.toml",
}
#: The two crossings, sinusoidal corrugation (Table 4).
CROSSINGS = ("B-F", "B-B")
#: Speed scans through each crossing (km/h), both ends included.
SCAN_RANGES_KMH: dict[str, tuple[float, float]] = {"B-F": (125.0, 160.0), "B-B": (180.0, 215.0)}

#: The contrasts the paper argues for: (label, replaced values, the simulations it applies to).
CONTRASTS: tuple[tuple[str, dict[str, Any], tuple[str, ...]], ...] = (
    ("hertz-fastsim", {"contact.model": "hertz-fastsim"}, tuple(SIMULATIONS)),
    ("rigid wheelset", {"vehicle.wheelset": "rigid"}, CROSSINGS),
    ("scheme paper", {"contact.scheme": "paper"}, CROSSINGS),
    # Kalker's steady rolling per step: the non-steady term switched off (the paper's §2.3)
    ("quasi-steady", {"contact.rolling": "steady"}, CROSSINGS),
)

#: The choices the paper leaves open or railcorr adds, at both crossings: (case key, values
#: other than the default). The default itself is the simulation.
SENSITIVITIES: tuple[tuple[str, tuple[Any, ...]], ...] = (
    ("track.rail_static_correction", (False,)),  # the paper's pure modal rail
    ("track.rail_damping_ratio", (0.0, 0.02)),
    ("wheelset.damping_ratio_wheel", (0.0025, 0.01)),
    ("wheelset.damping_ratio_axle", (0.005, 0.02)),
    ("wheelset.centrifugal_stiffening", (True,)),
    ("track.sleeper_model", ("half",)),
    ("track.rail_head_height_m", (0.0,)),  # railcorr's rail-rotation creepage switched off
    ("contact.element_size_m", (0.75e-3, 0.5e-3)),
    ("rails.nodes_per_element", (2,)),
    ("run.run_in_m", (18.0, 72.0)),
    ("run.passages_per_update", (50, 200)),
    ("run.passages", (1, 4)),
)

GROUPS = (
    "simulations",
    "contrasts",
    "sensitivities",
    "scans",
    "ensembles",
    "mechanism",
    "screen",
)
#: The mechanism's passages (railcorr.study.mechanism): each crossing under both contact models.
MECHANISM_MODELS = ("kalker", "hertz-fastsim")


def paper_case(simulation: str) -> Case:
    """One of the paper's four simulations as a case (``SIMULATIONS``)."""
    if simulation not in SIMULATIONS:
        raise ConfigError(
            "simulation", f"unknown {simulation!r}; the paper's are {', '.join(SIMULATIONS)}"
        )
    return Case.from_toml(
        Path(str(resources.files("railcorr") / "data" / "paper" / SIMULATIONS[simulation]))
    )


@dataclass(frozen=True)
class StudyPlan:
    """What the study runs: ``groups`` (of ``GROUPS``), the scans' step and simulated passages,
    and the ensembles' seeds.

    The defaults are the issue's study (1 km/h scans, 8 seeds); a coarser plan is the same study
    with fewer points, and says so in its summary. The scans simulate one passage per speed
    (``scan_passages``): the growth is linear at these amplitudes, and 1, 2 and 4 passages give
    the same γ and phase to three figures at both crossings (the ``run.passages`` sensitivity,
    docs/paper.md); so do the ensembles' seeds (``ensemble_passages``: one passage gives each
    band's γ as two do, docs/paper.md); so do the contrasts and sensitivities whose contact
    step costs at least ``COSTLY_STEP_FACTOR`` 1 mm Kalker steps (the 0.75 and 0.5 mm meshes,
    the quasi-steady contrasts: ``costly_passages``). The simulations and the other contrasts
    and sensitivities keep the paper cases' two."""

    groups: tuple[str, ...] = GROUPS
    scan_step_kmh: float = 1.0
    seeds: int = 8
    scan_passages: int = 1
    ensemble_passages: int = 1
    costly_passages: int = 1

    def __post_init__(self) -> None:
        bad = [g for g in self.groups if g not in GROUPS]
        if bad or not self.groups:
            raise ConfigError(
                "--only",
                f"unknown group {bad[0] if bad else '(none)'!r}; the groups are "
                + ", ".join(GROUPS),
            )
        if not (math.isfinite(self.scan_step_kmh) and 0.0 < self.scan_step_kmh <= 35.0):
            raise ConfigError(
                "--scan-step-kmh", f"must be in (0, 35] km/h, got {self.scan_step_kmh!r}"
            )
        if not (isinstance(self.seeds, int) and 1 <= self.seeds <= 1000):
            raise ConfigError("--seeds", f"must be an integer in 1..1000, got {self.seeds!r}")
        for flag, n in (
            ("--scan-passages", self.scan_passages),
            ("--ensemble-passages", self.ensemble_passages),
            ("--costly-passages", self.costly_passages),
        ):
            if not (isinstance(n, int) and not isinstance(n, bool) and 1 <= n <= 100):
                raise ConfigError(flag, f"must be an integer in 1..100, got {n!r}")

    def to_dict(self) -> dict[str, Any]:
        return {
            "groups": list(self.groups),
            "scan_step_kmh": self.scan_step_kmh,
            "seeds": self.seeds,
            "scan_passages": self.scan_passages,
            "ensemble_passages": self.ensemble_passages,
            "costly_passages": self.costly_passages,
        }


@dataclass(frozen=True)
class StudyRun:
    """One run of the study: a simulation with at most a few values replaced.

    ``point`` is the name of the growth run that computes it (runs with the same case share one
    point, e.g. the scan's 142 km/h point is the B-F simulation)."""

    name: str
    group: str
    simulation: str
    variant: str
    values: Mapping[str, Any]
    case: Case = field(repr=False, compare=False)
    point: str = ""


def _replaced(case: Case, values: Mapping[str, Any]) -> Case:
    """``case`` with dotted keys replaced, checked like a case file (the sweep's rules)."""
    from railcorr.sweep.grid import SweepGrid

    own = {"vehicle.speed_kmh": "speed_kmh", "irregularity.seed": "seed"}
    grid = SweepGrid.from_mapping(
        {"speed_kmh": [case.vehicle.speed_kmh]} | {own.get(k, k): [v] for k, v in values.items()}
    )
    return grid.case_at(case, (0,) * len(grid.dims))


def _companions(key: str, value: Any) -> dict[str, Any]:
    """Keys that must move with ``key``: Kalker's time step is one element side."""
    return {"run.step_m": value} if key == "contact.element_size_m" else {}


def _slug(x: Any) -> str:
    if isinstance(x, bool):
        return str(x).lower()
    if isinstance(x, float):
        return f"{x:g}"
    return str(x).replace(" ", "-")


def plan_runs(plan: StudyPlan) -> list[StudyRun]:
    """Every run of ``plan``, in a stable order, with shared points merged."""
    base = {s: paper_case(s) for s in SIMULATIONS}
    tag = {"B-F": "bf", "B-B": "bb", "ISO-142": "iso142", "ISO-198": "iso198"}
    runs: list[StudyRun] = []

    def add(name: str, group: str, sim: str, variant: str, values: Mapping[str, Any]) -> None:
        case = _replaced(base[sim], values)
        if (
            group in ("contrasts", "sensitivities")
            and "run.passages" not in values
            and step_factor(case) >= COSTLY_STEP_FACTOR
            and plan.costly_passages != case.run.passages
        ):
            # a costly step: the passages that converge γ (the run.passages sensitivity)
            n = plan.costly_passages
            values = {**values, "run.passages": n}
            variant = f"{variant} ({n} passage{'s' if n != 1 else ''})"
            case = _replaced(base[sim], values)
        runs.append(StudyRun(name, group, sim, variant, dict(values), case))

    if "simulations" in plan.groups:
        for s in SIMULATIONS:
            add(f"sim-{tag[s]}", "simulations", s, "paper case", {})
    if "contrasts" in plan.groups:
        for label, values, sims in CONTRASTS:
            for s in sims:
                add(f"contrast-{tag[s]}-{_slug(label)}", "contrasts", s, label, values)
    if "sensitivities" in plan.groups:
        for s in CROSSINGS:
            for key, vals in SENSITIVITIES:
                for v in vals:
                    add(
                        f"sens-{tag[s]}-{key}={_slug(v)}",
                        "sensitivities",
                        s,
                        f"{key} = {_slug(v)}",
                        {key: v, **_companions(key, v)},
                    )
    if "scans" in plan.groups:
        for s in CROSSINGS:
            lo, hi = SCAN_RANGES_KMH[s]
            n = math.floor((hi - lo) / plan.scan_step_kmh + 1e-9) + 1
            for i in range(n):
                v = round(lo + i * plan.scan_step_kmh, 6)
                add(
                    f"scan-{tag[s]}-{_slug(v)}kmh",
                    "scans",
                    s,
                    f"{_slug(v)} km/h",
                    {"vehicle.speed_kmh": v, "run.passages": plan.scan_passages},
                )
    if "ensembles" in plan.groups:
        for s in ("ISO-142", "ISO-198"):
            for seed in range(1, plan.seeds + 1):
                add(
                    f"ens-{tag[s]}-seed{seed}",
                    "ensembles",
                    s,
                    f"seed {seed}",
                    {"irregularity.seed": seed, "run.passages": plan.ensemble_passages},
                )
    # one point per distinct case: the first run of it names it
    first: dict[str, str] = {}
    out = []
    for r in runs:
        key = r.case.to_toml()
        point = first.setdefault(key, r.name)
        out.append(StudyRun(r.name, r.group, r.simulation, r.variant, r.values, r.case, point))
    return out


#: Cost of a step relative to a Kalker step at 1 mm, for the dispatch order only (measured on
#: the project's 2-core VM, docs/benchmarks.md "The paper's study"): Kalker's area has (1 mm/l)²
#: nodes, whose step costs about (1 mm/l)^3.6 (0.75 mm ×2.8, 0.5 mm ×12); a quasi-steady step
#: (a steady solve each step) ×8; a FASTSIM step ×0.2.
KALKER_STEP_EXPONENT = 3.6
QUASI_STEADY_STEP_FACTOR = 8.0
FASTSIM_STEP_FACTOR = 0.2
#: A contrast or sensitivity whose step costs at least this many 1 mm Kalker steps simulates
#: ``StudyPlan.costly_passages`` passages: the 0.75 and 0.5 mm meshes and the quasi-steady
#: contrasts, two fifths of the study's work at two passages (docs/benchmarks.md).
COSTLY_STEP_FACTOR = 2.0


def step_factor(case: Case) -> float:
    """The estimated cost of one of ``case``'s steps in Kalker steps at 1 mm."""
    c = case.contact
    if c.model != "kalker":
        return FASTSIM_STEP_FACTOR
    factor = (1e-3 / c.element_size_m) ** KALKER_STEP_EXPONENT
    return factor * (QUASI_STEADY_STEP_FACTOR if c.rolling == "steady" else 1.0)


def relative_cost(case: Case) -> float:
    """A point's estimated cost in Kalker steps at 1 mm (passages × steps × the step's factor):
    the study dispatches its points longest first, so that no long point starts last and keeps
    one worker busy while the others wait (longest-processing-time order)."""
    steps = case.run.passages * (case.run.run_in_m + case.track.length_m) / case.step_m
    return steps * step_factor(case)


def dispatch_order(points: Sequence[tuple[str, Case]]) -> list[tuple[str, Case]]:
    """``points`` longest first by :func:`relative_cost` (the plan's order among equals)."""
    return sorted(points, key=lambda p: -relative_cost(p[1]))


# ------------------------------------------------------------------ the outcome of a run
def growth_speed_bands(
    speeds_kmh: Sequence[float], growth_rate: Sequence[float]
) -> list[tuple[float, float]]:
    """The speed intervals where γ > 0, ends at the linearly interpolated zero crossings (at the
    scan's ends where it grows there). NaN points split intervals."""
    v = np.asarray(speeds_kmh, dtype=float)
    g = np.asarray(growth_rate, dtype=float)
    order = np.argsort(v)
    v, g = v[order], g[order]
    out: list[tuple[float, float]] = []
    start: float | None = None
    for i in range(v.size):
        if not math.isfinite(g[i]):
            if start is not None:
                out.append((start, float(v[i - 1])))
            start = None
            continue
        if g[i] > 0 and start is None:
            prev = g[i - 1] if i > 0 else math.nan
            start = (
                float(v[i - 1] + (v[i] - v[i - 1]) * prev / (prev - g[i]))
                if math.isfinite(prev)
                else float(v[i])
            )
        elif g[i] <= 0 and start is not None:
            prev = g[i - 1]
            out.append((start, float(v[i - 1] + (v[i] - v[i - 1]) * prev / (prev - g[i]))))
            start = None
    if start is not None:
        out.append((start, float(v[-1])))
    return out


def scan_summary(rows: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """Per crossing and rail: where the scan's corrugation grows (speed bands, km/h), and the
    scan's γ and phase against speed."""
    out: dict[str, Any] = {}
    for sim in CROSSINGS:
        scan = sorted(
            (
                r
                for r in rows
                if r["group"] == "scans"
                and r["simulation"] == sim
                and r.get("corrugation") is not None
            ),
            key=lambda r: r["speed_kmh"],
        )
        if not scan:
            continue
        v = [r["speed_kmh"] for r in scan]
        per_rail = []
        for k in (0, 1):
            g = [r["corrugation"][k]["growth_rate"] for r in scan]
            bands = growth_speed_bands(v, g)
            per_rail.append(
                {
                    "rail": k,
                    "growth_speed_bands_kmh": [list(b) for b in bands],
                    "growth_width_kmh": float(sum(b - a for a, b in bands)),
                    "growth_rate": g,
                    "wear_phase_deg": [r["corrugation"][k]["wear_phase_deg"] for r in scan],
                }
            )
        out[sim] = {"speed_kmh": v, "rails": per_rail}
    return out


def _corrugation(result: Any) -> list[dict[str, float]] | None:
    corr = result.corrugation()
    return None if corr is None else [dict(c) for c in corr]


@dataclass(frozen=True, eq=False)
class StudyResult:
    """The study's runs (one row each), the findings judged on them, and the plan."""

    plan: StudyPlan
    rows: tuple[dict[str, Any], ...]
    findings: tuple[Finding, ...]
    notes: tuple[str, ...] = ()
    mechanism: Mapping[str, Any] = field(default_factory=dict)
    screen: Mapping[str, Any] = field(default_factory=dict)

    def rows_of(self, group: str, simulation: str | None = None) -> list[dict[str, Any]]:
        return [
            r
            for r in self.rows
            if r["group"] == group and (simulation is None or r["simulation"] == simulation)
        ]

    def to_dict(self) -> dict[str, Any]:
        """The ``summary.json`` object."""
        return {
            "railcorr_version": __version__,
            "plan": self.plan.to_dict(),
            "findings": [f.to_dict() for f in self.findings],
            "runs": list(self.rows),
            "scans": scan_summary(self.rows),
            "mechanism": dict(self.mechanism),
            "screen": dict(self.screen),
            "notes": list(self.notes),
        }

    def to_markdown(self) -> str:
        """The ``summary.md`` text: the findings' verdicts, then every run's γ and phase."""
        lines = [
            "# railcorr: the paper's study (Vila Tortosa et al. 2014)",
            "",
            f"railcorr {__version__}; plan: groups {', '.join(self.plan.groups)}, scans every "
            f"{self.plan.scan_step_kmh:g} km/h ({self.plan.scan_passages} simulated "
            f"passage{'s' if self.plan.scan_passages != 1 else ''} a speed), "
            f"{self.plan.seeds} seeds per ensemble ({self.plan.ensemble_passages} simulated "
            f"passage{'s' if self.plan.ensemble_passages != 1 else ''} a seed); the costly "
            f"contrasts and sensitivities (a step costing ≥ {COSTLY_STEP_FACTOR:g} steps of the "
            "1 mm Kalker contact) "
            f"{self.plan.costly_passages} passage{'s' if self.plan.costly_passages != 1 else ''}.",
            "",
            "## Findings",
            "",
            "| # | finding | verdict | why it differs |",
            "|---|---|---|---|",
        ]
        for f in self.findings:
            lines.append(f"| {f.number} | {f.title} | **{f.verdict}** | {f.reason or '—'} |")
        if self.notes:
            lines += ["", "## Notes", ""] + [f"- {n}" for n in self.notes]
        lines += [
            "",
            "## Runs at the corrugation (sinusoid)",
            "",
            "γ per real passage (eq 21) at the corrugation's line; wear phase against it "
            "(±180° = wear in the troughs = growth).",
            "",
            "| run | group | simulation | variant | γ low rail | phase low | γ high rail | "
            "phase high | status |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
        for r in self.rows:
            c = r.get("corrugation")
            if r["status"] != "ok":
                cells = ["—"] * 4
            elif c is None:
                continue
            else:
                cells = [
                    f"{c[0]['growth_rate']:+.3g}",
                    f"{c[0]['wear_phase_deg']:+.0f}°",
                    f"{c[1]['growth_rate']:+.3g}",
                    f"{c[1]['wear_phase_deg']:+.0f}°",
                ]
            status = f"failed: {r['error']}" if r["status"] == "failed" else r["status"]
            lines.append(
                f"| {r['name']} | {r['group']} | {r['simulation']} | {r['variant']} | "
                + " | ".join(cells)
                + f" | {status} |"
            )
        for sim, sc in scan_summary(self.rows).items():
            lo, hi = min(sc["speed_kmh"]), max(sc["speed_kmh"])
            lines += ["", f"## Speed scan through {sim} ({lo:g}–{hi:g} km/h)", ""]
            for rr in sc["rails"]:
                bands = ", ".join(f"{a:.1f}–{b:.1f}" for a, b in rr["growth_speed_bands_kmh"])
                lines.append(
                    f"- rail {rr['rail']}: grows in {bands} km/h "
                    f"({rr['growth_width_kmh']:.1f} km/h wide)"
                    if bands
                    else f"- rail {rr['rail']}: decays at every scanned speed"
                )
        for sim, sc in self.screen.items():
            lines += [
                "",
                f"## The linear screen through {sim} "
                f"(band {sc['band_centre_wavelength_m'] * 1e3:.1f} mm)",
                "",
            ]
            for rr in sc["rails"]:
                bands = ", ".join(f"{a:.1f}–{b:.1f}" for a, b in rr["growth_speed_bands_kmh"])
                lines.append(
                    f"- rail {rr['rail']}: grows in {bands} km/h"
                    if bands
                    else f"- rail {rr['rail']}: decays at every screened speed"
                )
        if self.mechanism:
            lines += [
                "",
                "## The mechanism: W at the corrugation's line and its parts",
                "",
                "Per simulated passage per unit corrugation (railcorr.study.mechanism, M1-M8); "
                "γ ≈ −Re W.",
                "",
                "| passage | rail | W | normal | creepage | non-steady | patch shift | shape |",
                "|---|---|---|---|---|---|---|---|",
            ]
            parts = ("total", "normal", "creepage", "nonsteady", "patch_shift", "shape")
            for name, m in self.mechanism.items():
                for rm in m["rails"]:
                    cells = [f"{rm[p]['abs']:.2e} ∠{rm[p]['phase_deg']:+.0f}°" for p in parts]
                    lines.append(f"| {name} | {rm['rail']} | " + " | ".join(cells) + " |")
        return "\n".join(lines) + "\n"

    def save(self, out_dir: str | Path) -> tuple[Path, Path]:
        d = Path(out_dir)
        d.mkdir(parents=True, exist_ok=True)
        write_atomic(d / "summary.json", json.dumps(jsonable(self.to_dict()), indent=2) + "\n")
        write_atomic(d / "summary.md", self.to_markdown())
        return d / "summary.json", d / "summary.md"

    def plot(self, ax: Any = None) -> Any:
        """γ at the corrugation of the simulations and their contrasts, both crossings."""
        from railcorr.study.figures import plot_bars

        values = {}
        for r in self.rows:
            if r["group"] in ("simulations", "contrasts") and r.get("corrugation") is not None:
                c = r["corrugation"]
                values[f"{r['simulation']}: {r['variant']}"] = (
                    c[0]["growth_rate"],
                    c[1]["growth_rate"],
                )
        return plot_bars(
            values, quantity="γ", unit="per passage", title="γ at the corrugation", ax=ax
        )


def _row(run: StudyRun, outcome: Any) -> dict[str, Any]:
    if outcome is None:
        outcome = _NotRun(run.point)
    row: dict[str, Any] = {
        "name": run.name,
        "group": run.group,
        "simulation": run.simulation,
        "variant": run.variant,
        "values": dict(run.values),
        "point": run.point,
        "status": outcome.status,
        "error": outcome.error,
        "run_file": str(outcome.run_file),
        "speed_kmh": run.case.vehicle.speed_kmh,
    }
    if outcome.ok:
        res = outcome.load()
        row["corrugation"] = _corrugation(res)
        row["wall_time_s"] = float(outcome.wall_time_s)
    return row


@dataclass(frozen=True)
class _NotRun:
    """The outcome of a point a ``collect`` pass found unfinished."""

    name: str
    status: str = "not run"
    error: str = ""
    run_file: str = ""
    wall_time_s: float = math.nan
    ok: bool = False


def _dataset(rows: Sequence[dict[str, Any]], name: str) -> Any:
    from railcorr.growth import GrowthResult

    for r in rows:
        if r["name"] == name and r["status"] == "ok":
            return GrowthResult.load(r["run_file"]).to_xarray()
    return None


def judge(rows: Sequence[dict[str, Any]]) -> tuple[list[Finding], list[str]]:
    """The six findings that the finished runs can judge, and a note per finding they cannot."""
    from railcorr.track.modes import pinned_pinned_frequency_Hz

    notes: list[str] = []
    out: list[Finding] = []
    by = {r["name"]: r for r in rows}
    bf = by.get("sim-bf")
    bb = by.get("sim-bb")
    ok = {n for n, r in by.items() if r["status"] == "ok"}

    def lines(sim: str) -> tuple[float, float]:
        case = paper_case(sim)
        V = case.vehicle.speed_m_s
        return V / case.track.sleeper_spacing_m, V / case.irregularity.wavelength_m

    if bf is not None and "sim-bf" in ok:
        out.append(finding_1(bf["corrugation"]))
    else:
        notes.append("finding 1 not judged: the B-F simulation did not run")
    if bb is not None and "sim-bb" in ok:
        f_sp, f_c = lines("B-B")
        out.append(finding_2(bb["corrugation"], _dataset(rows, "sim-bb"), f_sp, f_c))
    else:
        notes.append("finding 2 not judged: the B-B simulation did not run")
    if {"sim-bf", "sim-bb"} <= ok:
        out.append(
            finding_3(
                {
                    "B-F": (_dataset(rows, "sim-bf"), *lines("B-F")),
                    "B-B": (_dataset(rows, "sim-bb"), *lines("B-B")),
                }
            )
        )
    else:
        notes.append("finding 3 not judged: it needs both sinusoid simulations")
    ens = {}
    for sim in ("ISO-142", "ISO-198"):
        # the seed ensemble; without it, the simulation (seed 1) alone
        for group in ("ensembles", "simulations"):
            members = [
                r
                for r in rows
                if r["simulation"] == sim
                and r["group"] == group
                and r["status"] == "ok"
                and not r["values"].keys() - {"irregularity.seed", "run.passages"}
            ]
            if members:
                break
        files = sorted({r["run_file"] for r in members})
        if files:
            from railcorr.growth import GrowthResult

            results = [GrowthResult.load(f) for f in files]
            ens[sim] = Ensemble(
                np.stack([g.growth_rate for g in results]), np.asarray(results[0].band_centre_m)
            )
    if len(ens) == 2:
        out.append(finding_4(ens["ISO-142"], ens["ISO-198"]))
        if min(e.growth_rate.shape[0] for e in ens.values()) < 8:
            notes.append(
                "finding 4 judged on fewer than 8 seeds: the ensemble's p05..p95 are rough"
            )
    else:
        notes.append("finding 4 not judged: it needs both broadband simulations")
    if {"sim-iso142", "sim-iso198"} <= ok:
        ds142, ds198 = _dataset(rows, "sim-iso142"), _dataset(rows, "sim-iso198")
        out.append(finding_5(ds142, ds198))
        tp = paper_case("ISO-142").track
        out.append(
            finding_6(ds142, ds198, pinned_pinned_frequency_Hz(tp.rail, tp.sleeper_spacing_m))
        )
    else:
        notes.append("findings 5 and 6 not judged: they need both broadband simulations")
    return out, notes


def mechanism_file(out_dir: str | Path, sim: str, model: str) -> Path:
    """The JSON file of one crossing's mechanism under one contact model."""
    return Path(out_dir) / f"{sim.lower()}-{model}.json"


def run_mechanism_one(sim: str, model: str, path: str | Path, figures: bool = True) -> str:
    """One crossing's wear mechanism under one contact model (one passage), written to
    ``path`` (and its ``.png``/``.svg``). A plain function of plain arguments, so that an
    executor's worker can run it beside the points."""
    from railcorr.interaction import Passage
    from railcorr.study.mechanism import wear_mechanism
    from railcorr.wheelset.cache import cached_wheelset

    path = Path(path)
    case = _replaced(paper_case(sim), {"contact.model": model})
    # the wheelset's modes from the disk cache the study's points fill (as theirs)
    built = (
        cached_wheelset(case.wheelset, progress=False)
        if case.vehicle.wheelset == "flexible"
        else None
    )
    m = wear_mechanism(case, passage=Passage(case, wheelset=built))
    m.save(path)
    if figures:
        import matplotlib.pyplot as plt

        from railcorr.plotting import save_figure

        fig = m.plot()
        save_figure(fig, path.with_suffix(".png"))
        plt.close(fig)
    return str(path)


def run_mechanism(
    out_dir: str | Path, *, resume: bool = False, figures: bool = True, collect: bool = False
) -> dict[str, Any]:
    """The wear mechanism of each crossing under each contact model (one passage each, in this
    process), as ``<name>.json`` (and ``<name>.png``) in ``out_dir``; with ``resume`` a
    finished one is read back, with ``collect`` only the finished ones are (nothing runs)."""
    d = Path(out_dir)
    d.mkdir(parents=True, exist_ok=True)
    out: dict[str, Any] = {}
    for sim in CROSSINGS:
        for model in MECHANISM_MODELS:
            path = mechanism_file(d, sim, model)
            if not ((resume or collect) and path.exists()):
                if collect:
                    continue
                run_mechanism_one(sim, model, path, figures)
            out[f"{sim}, {model}"] = json.loads(path.read_text())
    return out


def _scan_speeds(sim: str, step_kmh: float) -> NDArray[np.float64]:
    lo, hi = SCAN_RANGES_KMH[sim]
    return np.round(np.arange(lo, hi + 0.5 * step_kmh, step_kmh), 6)


def screen_file(out_dir: str | Path, sim: str) -> Path:
    """The SCREEN file of one crossing's scan range."""
    return Path(out_dir) / f"{sim.lower()}.nc"


def _screen_done(path: Path, sim: str, step_kmh: float) -> bool:
    """A SCREEN file of this crossing's scan at this step (another step's file is stale)."""
    from railcorr.screening.results import ScreenResult

    if not path.exists():
        return False
    speeds = np.asarray(ScreenResult.load(path).speed_kmh, dtype=float)
    want = _scan_speeds(sim, step_kmh)
    return speeds.shape == want.shape and bool(np.allclose(speeds, want, rtol=0, atol=1e-6))


def run_screen_one(sim: str, path: str | Path, step_kmh: float = 1.0) -> str:
    """The linear screen through one crossing's scan range, saved to ``path`` (a SCREEN file);
    a plain function of plain arguments, for an executor's worker."""
    from railcorr.screening import screen

    screen(paper_case(sim), _scan_speeds(sim, step_kmh)).save(path)
    return str(path)


def run_screen(
    out_dir: str | Path, *, step_kmh: float = 1.0, resume: bool = False
) -> dict[str, Any]:
    """The linear screening model (:mod:`railcorr.screening`) through each crossing's scan
    range: the second witness beside the time-domain scans. Per crossing, ``<sim>.nc`` (the
    SCREEN file) and, at the band of the corrugation, γ and wear phase per rail and speed with
    the speed bands where the rail grows."""
    from railcorr.screening.results import ScreenResult

    d = Path(out_dir)
    d.mkdir(parents=True, exist_ok=True)
    out: dict[str, Any] = {}
    for sim in CROSSINGS:
        case = paper_case(sim)
        path = screen_file(d, sim)
        if not (resume and _screen_done(path, sim, step_kmh)):
            run_screen_one(sim, path, step_kmh)
        res = ScreenResult.load(path)
        lam = case.track.length_m / max(
            1, round(case.track.length_m / case.irregularity.wavelength_m)
        )
        i = int(np.argmin(np.abs(np.log(res.band_centre_m / lam))))
        v = [float(x) for x in res.speed_kmh]
        rails = []
        for k in (0, 1):
            g = [float(x) for x in res.growth_rate[:, k, i]]
            rails.append(
                {
                    "rail": k,
                    "growth_rate": g,
                    "wear_phase_deg": [float(x) for x in res.wear_phase_deg[:, k, i]],
                    "growth_speed_bands_kmh": [list(b) for b in growth_speed_bands(v, g)],
                }
            )
        out[sim] = {
            "band_centre_wavelength_m": float(res.band_centre_m[i]),
            "speed_kmh": v,
            "rails": rails,
            "screen_file": str(path),
        }
    return out


def side_tasks(
    plan: StudyPlan, out_dir: str | Path, *, resume: bool = False, figures: bool = True
) -> list[tuple[Callable[..., str], tuple[Any, ...]]]:
    """The study's work besides its growth runs that is still to do: the mechanism's passages
    and the screen's scans, as ``(function, arguments)`` an executor can run beside the points
    (with ``resume``, what is finished is left out)."""
    d = Path(out_dir)
    out: list[tuple[Callable[..., str], tuple[Any, ...]]] = []
    for group in ("mechanism", "screen"):
        if group in plan.groups:
            (d / group).mkdir(parents=True, exist_ok=True)
    if "mechanism" in plan.groups:
        for sim in CROSSINGS:
            for model in MECHANISM_MODELS:
                path = mechanism_file(d / "mechanism", sim, model)
                if not (resume and path.exists()):
                    out.append((run_mechanism_one, (sim, model, str(path), figures)))
    if "screen" in plan.groups:
        for sim in CROSSINGS:
            path = screen_file(d / "screen", sim)
            if not (resume and _screen_done(path, sim, plan.scan_step_kmh)):
                out.append((run_screen_one, (sim, str(path), plan.scan_step_kmh)))
    return out


def _submit_side_tasks(
    executor: Executor, side: Sequence[tuple[Callable[..., str], tuple[Any, ...]]]
) -> list[Future[str]]:
    if any(fn is run_mechanism_one for fn, _ in side):
        # the flexible wheelset's modes into the disk cache once, before the workers read them
        from railcorr.wheelset.cache import cached_wheelset

        for sim in CROSSINGS:
            if paper_case(sim).vehicle.wheelset == "flexible":
                cached_wheelset(paper_case(sim).wheelset, progress=False)
    from railcorr.sweep.worker import run_one_thread

    return [executor.submit(run_one_thread, fn, *args) for fn, args in side]


def run_study(
    out_dir: str | Path,
    executor: Any = None,
    *,
    plan: StudyPlan | None = None,
    resume: bool = False,
    progress: bool = False,
    on_point: Callable[[Any, int, int], None] | None = None,
    figures: bool = True,
    collect: bool = False,
) -> StudyResult:
    """Run the study's points (``DIR/points/``), judge the findings, write ``DIR/summary.md``,
    ``DIR/summary.json`` and the figures (``DIR/figures/``).

    ``executor``: as :func:`railcorr.sweep.run_points` (None: in this process); the mechanism's
    passages and the screen (:func:`side_tasks`) are submitted to it first, so that they run
    beside the points, and one that fails there is run again in this process. A failed point is
    a row with its error, never an exception; ``resume`` reruns only missing or failed points;
    ``collect`` runs nothing new: it judges and summarises the finished points (the others are
    rows with status "not run"), e.g. while a cluster is still working through the plan."""
    from railcorr.sweep import run_points

    plan = plan or StudyPlan()
    d = Path(out_dir)
    d.mkdir(parents=True, exist_ok=True)
    runs = plan_runs(plan)
    notes: list[str] = []
    unique = dispatch_order([(r.point, r.case) for r in runs if r.point == r.name])
    if collect:  # only what is finished: the others are rows "not run"
        unique = [(n, c) for n, c in unique if (d / "points" / f"{n}.nc").exists()]
    # The mechanism's passages and the screen go to the executor first, so that they run beside
    # the points instead of after them (the points, longest first, then fill the tail).
    side = [] if collect else side_tasks(plan, d, resume=resume, figures=figures)
    owned = None
    if executor is not None and not isinstance(executor, Executor):
        executor = owned = executor()  # one pool for the side tasks and the points
    try:
        futures = _submit_side_tasks(executor, side) if executor is not None else []
        if futures and progress:
            print(
                f"railcorr: {len(futures)} tasks besides the growth runs (the mechanism's "
                "passages, the screen's scans) go first, beside the runs",
                file=sys.stderr,
            )
        outcomes = run_points(
            unique,
            d / "points",
            executor,
            resume=resume or collect,
            progress=progress,
            on_point=on_point,
        )
        for i, (fn, args) in enumerate(side):
            if futures:
                try:
                    futures[i].result()
                    continue
                except Exception as exc:  # a lost worker or a fault: once more, here, to see it
                    print(
                        f"railcorr: note: {fn.__name__}{args[:2]} failed on the executor "
                        f"({type(exc).__name__}: {exc}); running it here",
                        file=sys.stderr,
                    )
            fn(*args)
    finally:
        if owned is not None:
            owned.shutdown(wait=True, cancel_futures=True)
    by_point = {name: o for (name, _), o in zip(unique, outcomes, strict=True)}
    rows = tuple(_row(r, by_point.get(r.point)) for r in runs)
    if collect:
        missing = sum(r["status"] == "not run" for r in rows)
        if missing:
            notes.append(f"collected only: {missing} of the plan's {len(rows)} runs have not run")
    findings, judged_notes = judge(rows)
    notes += judged_notes
    # the side tasks are done: their files are read back
    mechanism = (
        run_mechanism(d / "mechanism", resume=True, figures=figures, collect=collect)
        if "mechanism" in plan.groups
        else {}
    )
    if plan.groups != GROUPS or plan.scan_step_kmh != 1.0 or plan.seeds < 8:
        notes.append(
            "a reduced plan (the issue's study is every group, 1 km/h scans and 8 seeds): "
            + json.dumps(plan.to_dict())
        )
    witness = (
        run_screen(d / "screen", step_kmh=plan.scan_step_kmh, resume=True)
        if "screen" in plan.groups and not (collect and not (d / "screen").exists())
        else {}
    )
    result = StudyResult(plan, rows, tuple(findings), tuple(notes), mechanism, witness)
    result.save(d)
    if figures:
        from railcorr.study.figures import write_study_figures

        write_study_figures(result, d / "figures")
    return result


__all__ = [
    "CONTRASTS",
    "CROSSINGS",
    "GROUPS",
    "MECHANISM_MODELS",
    "SCAN_RANGES_KMH",
    "SENSITIVITIES",
    "SIMULATIONS",
    "StudyPlan",
    "StudyResult",
    "StudyRun",
    "dispatch_order",
    "growth_speed_bands",
    "judge",
    "mechanism_file",
    "paper_case",
    "plan_runs",
    "relative_cost",
    "run_mechanism",
    "run_mechanism_one",
    "run_screen",
    "run_screen_one",
    "run_study",
    "scan_summary",
    "screen_file",
    "side_tasks",
]
