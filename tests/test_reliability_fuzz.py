"""Whole-case fuzzing through the command line (docs/reliability.md, "Whole-case fuzzing").

hypothesis composes a case from a short valid one (a 3 m track, the rigid wheelset, FASTSIM or
Kalker, so that a case that is accepted runs in seconds) and up to three mutations over every
section and key of the built-in defaults: values in and out of range, zero, negative, huge and
non-finite numbers, wrong types (text, booleans, lists, tables), unknown keys and sections,
removed keys and sections, missing or unreadable irregularity files, and, now and then, a file
that is not TOML at all. Each case runs as a process, ``railcorr passage`` or ``railcorr run``,
and must end with exit status 0 (a loadable result), 2 (a refusal whose first line names a key
the mutations touched) or 3 (a solver error naming its iterations and residual), never with a
traceback.
"""

from __future__ import annotations

import json
import math
import os
import re
import subprocess
import sys
import tomllib
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
import tomli_w
import xarray as xr
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from railcorr._defaults import section_defaults
from railcorr.case import SECTIONS

#: The valid starting point: short enough that an accepted case runs in seconds.
BASE: dict[str, Any] = {
    "vehicle": {"wheelset": "rigid", "speed_kmh": 100.0},
    "track": {"n_bays": 5},
    "contact": {"model": "hertz-fastsim", "element_size_m": 2e-3},
    "run": {"run_in_m": 0.6, "passages": 2},
    "irregularity": {"kind": "sinusoid", "wavelength_m": 0.1, "amplitude_m": 10e-6},
}
#: Values of the string keys that the case accepts, and ones it does not. The flexible
#: wheelset is left out of the default budget (its build takes half a minute).
CHOICES: dict[str, tuple[str, ...]] = {
    "vehicle.wheelset": ("rigid", "elastic", ""),
    "contact.model": ("kalker", "hertz-fastsim", "polach"),
    "contact.scheme": ("bdf3", "bdf2", "paper", "euler"),
    "track.sleeper_model": ("rigid", "half", "floating"),
    "irregularity.kind": ("none", "sinusoid", "iso3095", "file", "fractal"),
}
#: A process that runs longer than this is a failure (an accepted case runs in seconds; a
#: refused one in the time of the imports).
TIMEOUT_S = 900.0


def _schema() -> dict[str, dict[str, Any]]:
    """Every section and key of the case with its default value ([contact] with its material
    keys, [track.rail] as a section of its own, the keys that have no default)."""
    out: dict[str, dict[str, Any]] = {}
    for name in SECTIONS:
        keys = dict(section_defaults(name))
        if name == "track":
            out["track.rail"] = dict(keys.pop("rail", {}))
        out[name] = keys
    out["contact"].update(section_defaults("material"))
    out["contact"].pop("density_kg_m3", None)
    out["run"].setdefault("step_m", 1e-3)
    out["irregularity"].update(path_rail0="rail0.csv", path_rail1="rail1.csv")
    return out


SCHEMA = _schema()
KEYS = sorted(f"{s}.{k}" for s, keys in SCHEMA.items() for k in keys)

_garbage = st.one_of(
    st.text(max_size=8),
    st.booleans(),
    st.lists(st.one_of(st.floats(), st.text(max_size=3), st.integers()), max_size=3),
    st.dictionaries(st.text(min_size=1, max_size=4), st.integers(), max_size=2),
    st.integers(min_value=-(2**63), max_value=2**63 - 1),
)


def _number(default: float) -> st.SearchStrategy[Any]:
    """In range (near the default), at the edges, and far out."""
    near = st.sampled_from((0.5, 0.9, 1.0, 1.1, 2.0)).map(lambda f: default * f)
    edges = st.sampled_from((0.0, -1.0, 1e-300, 1e300, math.inf, -math.inf, math.nan))
    scaled = st.sampled_from((1e-12, -1e3, 1e12)).map(lambda f: default * f)
    return st.one_of(near, edges, scaled)


def _value(key: str, default: Any) -> st.SearchStrategy[Any]:
    if key in CHOICES:
        return st.one_of(st.sampled_from(CHOICES[key]), _garbage)
    if isinstance(default, bool):
        return st.one_of(st.booleans(), _garbage)
    if isinstance(default, int):
        return st.one_of(
            st.sampled_from((default, default + 1, max(default - 1, 0), 0, -1, 10**9)),
            st.just(float(default)),
            _garbage,
        )
    if isinstance(default, float):
        return st.one_of(_number(default), st.just(str(default)), _garbage)
    if isinstance(default, list):
        item = default[0] if default else 0.0
        return st.one_of(
            st.lists(_number(float(item)), min_size=0, max_size=3), _number(float(item)), _garbage
        )
    if isinstance(default, str) and key.startswith("irregularity.path"):
        return st.sampled_from(("rail0.csv", "missing.csv", "bad.csv", "", "/"))
    return _garbage


def _set(doc: dict[str, Any], key: str, value: Any) -> None:
    section, _, name = key.rpartition(".")
    table = doc
    for part in section.split("."):
        sub = table.setdefault(part, {})
        if not isinstance(sub, dict):
            table[part] = sub = {}
        table = sub
    table[name] = value


@st.composite
def _mutation(draw: st.DrawFn) -> tuple[str, Callable[[dict[str, Any]], None]]:
    """(the key it touches, the change)."""
    kind = draw(st.sampled_from(("value", "value", "value", "unknown", "remove", "section")))
    key = draw(st.sampled_from(KEYS))
    section, _, name = key.rpartition(".")
    if kind == "value":
        value = draw(_value(key, SCHEMA[section][name]))
        return key, lambda d: _set(d, key, value)
    if kind == "unknown":
        extra = draw(st.sampled_from(("speed", "typo_m", "element_size", "n")))
        return f"{section}.{extra}", lambda d: _set(d, f"{section}.{extra}", 1.0)
    if kind == "remove":
        return key, lambda d: d.get(key.split(".")[0], {}).pop(name, None)
    new = draw(st.sampled_from(("vehicles", "solver", "wheel", *SECTIONS)))
    body = draw(st.sampled_from(({}, {"x": 1}, "text", 3)))

    def change(d: dict[str, Any]) -> None:
        if new in SECTIONS and new in d and isinstance(body, dict) and not body:
            d.pop(new)  # a whole section removed: the defaults complete it
        else:
            d[new] = body

    return new, change


@st.composite
def cases(draw: st.DrawFn) -> tuple[str, list[str], str]:
    """(the case file's text, the keys the mutations touched, the command)."""
    command = draw(st.sampled_from(("passage", "run")))
    if draw(st.integers(0, 19)) == 0:
        raw = draw(st.sampled_from(("[vehicle\n", "= 3\n", "\x00\xff", "[run]\nrun_in_m = \n")))
        return raw, ["<file>"], command
    doc = json.loads(json.dumps(BASE))
    touched = []
    for key, change in draw(st.lists(_mutation(), min_size=1, max_size=3)):
        change(doc)
        touched.append(key)
    return tomli_w.dumps(doc), touched, command


def _names_a_touched_key(field: str, touched: list[str], case: Path, folder: Path) -> bool:
    """The refusal's field is a key the mutations touched (or lies in its section, or is the
    key a removed section's default now conflicts with), or a file they named."""
    if "<file>" in touched:
        return field.startswith(str(case))
    for key in touched:
        section = key.split(".")[0]
        if field == key or field.startswith((key + "[", key + ".", section + ".")):
            return True
        if field == section or field.startswith(str(folder)):
            return True
    return False


def _run_case(folder: Path, text: str, touched: list[str], command: str) -> str:
    case = folder / "case.toml"
    case.write_text(text, encoding="utf-8", errors="surrogateescape")
    (folder / "rail0.csv").write_text(
        "x_m,z_m\n" + "".join(f"{i * 1e-3},{1e-6 * math.sin(i / 20)}\n" for i in range(3000))
    )
    (folder / "bad.csv").write_text("x_m,z_m\n0,a\n")
    out = folder / ("passage.nc" if command == "passage" else "run.nc")
    argv = [sys.executable, "-m", "railcorr", command, str(case), "--out", str(out)]
    argv += ["--no-progress"] + (["--passages", "2"] if command == "run" else [])
    env = {k: v for k, v in os.environ.items() if not k.startswith("RAILCORR_TEST")}
    p = subprocess.run(argv, capture_output=True, text=True, timeout=TIMEOUT_S, env=env)
    where = f"{command} {touched}:\n{text}\n--- stderr:\n{p.stderr[-3000:]}"
    assert p.returncode in (0, 2, 3), where
    assert "Traceback" not in p.stderr and "panicked" not in p.stderr, where
    if p.returncode == 0:
        xr.load_dataset(out, engine="h5netcdf")  # a result that reads back
        return "ran"
    if p.returncode == 3:
        assert re.search(r"railcorr: solver error: .*\d+ iterations, residual ", p.stderr), where
        return "solver error"
    errors = [ln for ln in p.stderr.splitlines() if ln.startswith("railcorr: error: ")]
    assert len(errors) == 1, where
    m = re.match(r"railcorr: error: (.+?): ", errors[0])
    assert m, where
    # the file's own name appears in its path-based fields; any other field must be touched
    assert _names_a_touched_key(m.group(1), touched, case, folder), where
    return "refused"


_OUTCOMES: dict[str, int] = {}


def _fuzz(examples: int) -> Callable[[], None]:
    @settings(
        max_examples=examples,
        deadline=None,
        derandomize=True,
        # no shrinking: each example is a process of seconds; the failure prints its whole case
        phases=(Phase.explicit, Phase.reuse, Phase.generate),
        suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
    )
    @given(cases())
    def run(tmp_path_factory: pytest.TempPathFactory, drawn: tuple[str, list[str], str]) -> None:
        text, touched, command = drawn
        folder = tmp_path_factory.mktemp("fuzz")
        outcome = _run_case(folder, text, touched, command)
        _OUTCOMES[outcome] = _OUTCOMES.get(outcome, 0) + 1

    return run  # type: ignore[return-value]


def _report(examples: int) -> None:
    print(f"\nwhole-case fuzzing, {examples} examples:", json.dumps(_OUTCOMES))
    path = os.environ.get("RAILCORR_RELIABILITY_JSON")
    if path:
        Path(path).write_text(json.dumps({"examples": examples, "outcomes": _OUTCOMES}))


_SMALL = 8
_LARGE = 200


def test_fuzzed_cases_through_the_cli(tmp_path_factory: pytest.TempPathFactory) -> None:
    _OUTCOMES.clear()
    _fuzz(_SMALL)(tmp_path_factory)  # type: ignore[call-arg]
    _report(_SMALL)


@pytest.mark.slow
def test_many_fuzzed_cases_through_the_cli(tmp_path_factory: pytest.TempPathFactory) -> None:
    _OUTCOMES.clear()
    _fuzz(_LARGE)(tmp_path_factory)  # type: ignore[call-arg]
    _report(_LARGE)


def test_the_base_case_is_valid_and_the_schema_covers_every_section() -> None:
    from railcorr.case import Case

    Case.from_dict(tomllib.loads(tomli_w.dumps(BASE)))
    assert {k.split(".")[0] for k in KEYS} == set(SECTIONS)
    assert len(KEYS) > 80


@pytest.mark.parametrize(
    ("doc", "field"),
    [
        # found by the fuzzer: a/b = 5e6 reached Kalker's table as "ratio_ab"
        ({"contact": {"curvature_radius_y_m": 3e-13}}, "contact.curvature_radius_y_m"),
        # a contact metres wide reached the kernel's node cap as "element_size_m"
        ({"contact": {"curvature_radius_y_m": 1e6}}, "contact.curvature_radius_y_m"),
        ({"vehicle": {"axle_load_N": 2e14}}, "vehicle.axle_load_N"),
        ({"contact": {"youngs_modulus_Pa": 1e3}}, "contact.youngs_modulus_Pa"),
    ],
)
def test_a_contact_beyond_the_models_is_named_by_its_key(doc: dict[str, Any], field: str) -> None:
    from railcorr.case import Case
    from railcorr.errors import ConfigError

    with pytest.raises(ConfigError) as exc:
        Case.from_dict(doc)
    assert exc.value.field == field, str(exc.value)
