"""The grid of a sweep: speeds, other case values by key, roughness seeds; its points as cases.

Every point is the case with ``vehicle.speed_kmh``, the ``--set`` values and
``irregularity.seed`` replaced in :meth:`Case.to_dict <railcorr.case.Case.to_dict>` and read
again with :meth:`Case.from_dict <railcorr.case.Case.from_dict>`: a key given to ``--set`` is
checked exactly like the case file's own (an unknown key or a bad value is a
:class:`~railcorr.errors.ConfigError` naming it), and every point of the grid is checked before
any point runs (:meth:`SweepGrid.points`).
"""

from __future__ import annotations

import itertools
import math
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from railcorr.case import SECTIONS, Case
from railcorr.errors import ConfigError

#: The dimension of the vehicle speed and of the roughness seed (the ``SWEEP.nc`` names).
SPEED_DIM = "speed_kmh"
SEED_DIM = "seed"
#: The case keys the grid's own dimensions replace (a ``--set`` of them is refused).
SPEED_KEY = "vehicle.speed_kmh"
SEED_KEY = "irregularity.seed"
#: Most points of one grid: beyond it an input is a typo (``--speed-kmh 1:1000:0.001``).
MAX_POINTS = 100_000


# ------------------------------------------------------------------ parsing the command line
def _number(flag: str, text: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise ConfigError(flag, f"{text!r} is not a number") from None
    if not math.isfinite(x):
        raise ConfigError(flag, f"{text!r} is not a finite number")
    return x


def _tidy(x: float) -> float:
    """``a + i·c`` without its binary round-off (100 + 3·0.1 = 100.30000000000001 -> 100.3)."""
    return float(f"{x:.12g}")


def parse_range(flag: str, text: str, *, integer: bool = False) -> tuple[float, ...]:
    """Values of ``a:b:c`` (a, a+c, ... up to b inclusive when b lies on the grid, within
    1e-9 of a step), ``a:b`` (step 1), ``v1,v2,...`` or one value; duplicates are refused.

    >>> parse_range("--speed-kmh", "100:130:10")
    (100.0, 110.0, 120.0, 130.0)
    >>> parse_range("--speed-kmh", "100:125:10")
    (100.0, 110.0, 120.0)
    """
    text = text.strip()
    if not text:
        raise ConfigError(flag, "is empty; give a:b:step, a:b or v1,v2,...")
    if ":" in text:
        parts = text.split(":")
        if len(parts) not in (2, 3):
            raise ConfigError(flag, f"{text!r}: expected a:b:step or a:b")
        a, b = _number(flag, parts[0]), _number(flag, parts[1])
        c = _number(flag, parts[2]) if len(parts) == 3 else 1.0
        if c <= 0.0:
            raise ConfigError(flag, f"{text!r}: the step must be > 0, got {c:g}")
        if b < a:
            raise ConfigError(flag, f"{text!r}: the end {b:g} is below the start {a:g}")
        n = math.floor((b - a) / c + 1e-9) + 1
        if n > MAX_POINTS:
            raise ConfigError(flag, f"{text!r} gives {n} values, more than {MAX_POINTS}")
        values = tuple(_tidy(a + i * c) for i in range(n))
    else:
        values = tuple(_number(flag, s) for s in text.split(","))
    if integer:
        bad = [x for x in values if x != int(x)]
        if bad:
            raise ConfigError(flag, f"{text!r}: {bad[0]:g} is not an integer")
    if len(set(values)) != len(values):
        raise ConfigError(flag, f"{text!r} lists a value twice")
    return values


def _split_top_level(text: str) -> list[str]:
    """Split at commas outside brackets and quotes (``[0.002, -0.002],[0, 0]`` is two values)."""
    out: list[str] = []
    cur: list[str] = []
    depth, quote = 0, ""
    for ch in text:
        if quote:
            quote = "" if ch == quote else quote
        elif ch in "\"'":
            quote = ch
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        elif ch == "," and depth == 0:
            out.append("".join(cur))
            cur = []
            continue
        cur.append(ch)
    out.append("".join(cur))
    return out


def parse_value(flag: str, text: str) -> Any:
    """One ``--set`` value as a TOML value (``150e6``, ``true``, ``"rigid"``, ``[0.002, 0]``);
    a bare word that is no TOML value is taken as a string (``rigid``)."""
    s = text.strip()
    if not s:
        raise ConfigError(flag, "an empty value")
    try:
        return tomllib.loads(f"v = {s}")["v"]
    except tomllib.TOMLDecodeError:
        if any(ch in s for ch in "[]{}\"'=") or s[0].isdigit() or s[0] in "+-.":
            raise ConfigError(flag, f"{s!r} is not a TOML value") from None
        return s


def parse_set(text: str) -> tuple[str, tuple[Any, ...]]:
    """``key=v1,v2,...`` (one ``--set``) as (key, values)."""
    key, sep, rest = text.partition("=")
    key = key.strip()
    if not sep or not key:
        raise ConfigError("--set", f"{text!r}: expected key=value[,value...], e.g. track.n_bays=30")
    values = tuple(parse_value(f"--set {key}", s) for s in _split_top_level(rest))
    return key, values


# ------------------------------------------------------------------ the grid
@dataclass(frozen=True)
class SweepGrid:
    """The values a sweep goes over: one dimension per entry, in this order.

    Parameters
    ----------
    speed_kmh : sequence of float
        Vehicle speeds (km/h), the first dimension.
    sets : sequence of (key, values)
        One dimension per case key (``"track.railpad_stiffness_N_m"``, any key of the case
        file, dotted as in ``--set``), in the order given.
    seeds : sequence of int, optional
        Seeds of the ISO 3095 roughness (``irregularity.seed``), the last dimension; None: the
        case's own irregularity, no seed dimension.
    given : mapping, optional
        The grid as the user wrote it (the command line's strings), echoed in ``SWEEP.nc``.
    """

    speed_kmh: tuple[float, ...]
    sets: tuple[tuple[str, tuple[Any, ...]], ...] = ()
    seeds: tuple[int, ...] | None = None
    given: Mapping[str, Any] = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        put = object.__setattr__
        speeds = tuple(float(x) for x in _values("speed_kmh", self.speed_kmh))
        put(self, "speed_kmh", speeds)
        if len(set(speeds)) != len(speeds):
            raise ConfigError("--speed-kmh", f"lists a speed twice: {list(speeds)}")
        sets = []
        seen = {SPEED_KEY: "--speed-kmh", SEED_KEY: "--seeds"}
        for item in self.sets:
            try:
                key, values = item
            except (TypeError, ValueError):
                raise ConfigError("--set", f"expected (key, values), got {item!r}") from None
            key = str(key)
            if key in seen:
                raise ConfigError(f"--set {key}", f"is the grid's own dimension ({seen[key]})")
            seen[key] = "--set"
            _check_key(key)
            vals = _values(f"--set {key}", values)
            if len({_hashable(x) for x in vals}) != len(vals):
                raise ConfigError(f"--set {key}", f"lists a value twice: {list(vals)}")
            sets.append((key, vals))
        put(self, "sets", tuple(sets))
        if self.seeds is not None:
            seeds = []
            for s in _values("--seeds", self.seeds):
                if isinstance(s, bool) or not float(s).is_integer():
                    raise ConfigError("--seeds", f"seeds are integers, got {s!r}")
                seeds.append(int(s))
            if len(set(seeds)) != len(seeds):
                raise ConfigError("--seeds", f"lists a seed twice: {seeds}")
            put(self, "seeds", tuple(seeds))
        n = self.size
        if n > MAX_POINTS:
            raise ConfigError("sweep", f"{n} points, more than {MAX_POINTS}")

    # ------------------------------------------------------------------ construction
    @classmethod
    def parse(cls, speed_kmh: str, sets: Sequence[str] = (), seeds: str | None = None) -> SweepGrid:
        """The grid of the command line (``--speed-kmh``, each ``--set``, ``--seeds``)."""
        parsed = [parse_set(s) for s in sets]
        return cls(
            parse_range("--speed-kmh", speed_kmh),
            tuple(parsed),
            None if seeds is None else tuple(int(s) for s in parse_range("--seeds", seeds)),
            given={"speed_kmh": speed_kmh, "set": list(sets), "seeds": seeds},
        )

    @classmethod
    def from_mapping(cls, grid: Mapping[str, Sequence[Any]]) -> SweepGrid:
        """``{"speed_kmh": [...], "<case key>": [...], ..., "seed": [...]}`` as a grid (the
        Python form: ``run_sweep(case, {"speed_kmh": [100, 120], "seed": [1, 2]}, out)``)."""
        if SPEED_DIM not in grid:
            raise ConfigError("grid", f"needs {SPEED_DIM!r} (the first dimension)")
        sets = tuple((k, tuple(v)) for k, v in grid.items() if k not in (SPEED_DIM, SEED_DIM))
        seeds = grid.get(SEED_DIM)
        return cls(
            tuple(grid[SPEED_DIM]),
            sets,
            None if seeds is None else tuple(seeds),
            given={k: list(v) for k, v in grid.items()},
        )

    # ------------------------------------------------------------------ shape
    @property
    def dims(self) -> tuple[str, ...]:
        """The point dimensions: ``speed_kmh``, one per ``--set`` key, ``seed`` (with seeds)."""
        seed = (SEED_DIM,) if self.seeds is not None else ()
        return (SPEED_DIM, *(k for k, _ in self.sets), *seed)

    @property
    def coords(self) -> tuple[tuple[Any, ...], ...]:
        """The values along each of :attr:`dims`."""
        seed = (self.seeds,) if self.seeds is not None else ()
        return (self.speed_kmh, *(v for _, v in self.sets), *seed)

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(c) for c in self.coords)

    @property
    def size(self) -> int:
        return math.prod(self.shape)

    def indices(self) -> list[tuple[int, ...]]:
        """Every point's grid index, in C order (the last dimension fastest)."""
        return list(itertools.product(*(range(n) for n in self.shape)))

    def values(self, index: tuple[int, ...]) -> dict[str, Any]:
        """The point's value along each dimension."""
        return {d: c[i] for d, c, i in zip(self.dims, self.coords, index, strict=True)}

    def point_name(self, index: tuple[int, ...]) -> str:
        """The point's file name stem under ``SWEEP.points/`` (its flat index)."""
        flat = 0
        for i, n in zip(index, self.shape, strict=True):
            flat = flat * n + i
        width = max(4, len(str(self.size - 1)))
        return f"p{flat:0{width}d}"

    def to_dict(self) -> dict[str, Any]:
        """The grid (the ``sweep`` attribute of ``SWEEP.nc``, as JSON): each dimension's values
        and the grid as given."""
        return {
            "dims": list(self.dims),
            "speed_kmh": list(self.speed_kmh),
            "set": {k: list(v) for k, v in self.sets},
            "seeds": None if self.seeds is None else list(self.seeds),
            "given": dict(self.given),
        }

    # ------------------------------------------------------------------ the points
    def case_at(self, case: Case, index: tuple[int, ...]) -> Case:
        """The case of one point: ``case`` with the point's values replaced, checked like a case
        file (a bad value is a ConfigError naming its key and the point)."""
        vals = self.values(index)
        doc = case.to_dict()
        _put(doc, SPEED_KEY, vals[SPEED_DIM])
        for key, _ in self.sets:
            _put(doc, key, vals[key])
        if self.seeds is not None:
            _put(doc, SEED_KEY, vals[SEED_DIM])
        try:
            return Case.from_dict(doc, base_dir=case.base_dir)
        except ConfigError as exc:
            where = ", ".join(f"{d} = {_show(x)}" for d, x in vals.items())
            msg = str(exc).split(": ", 1)[-1] if str(exc).startswith(exc.field) else str(exc)
            flag = _flag_of(exc.field, self)
            hint = f" (from {flag})" if flag else ""
            raise ConfigError(exc.field, f"{msg}{hint}; at the point {where}") from None

    def points(self, case: Case) -> list[tuple[tuple[int, ...], str, Case]]:
        """Every point as (grid index, name, case), all checked before any runs."""
        return [(ix, self.point_name(ix), self.case_at(case, ix)) for ix in self.indices()]


# ------------------------------------------------------------------ helpers
def _values(flag: str, values: Any) -> tuple[Any, ...]:
    if isinstance(values, str | bytes) or not isinstance(values, Sequence | tuple):
        try:
            values = tuple(values)
        except TypeError:
            raise ConfigError(flag, f"expected a list of values, got {values!r}") from None
        if isinstance(values, str | bytes):
            raise ConfigError(flag, f"expected a list of values, got {values!r}")
    vals = tuple(values)
    if not vals:
        raise ConfigError(flag, "has no values")
    return vals


def _hashable(x: Any) -> Any:
    return repr(x)


def _show(x: Any) -> str:
    return f"{x:g}" if isinstance(x, float) else repr(x) if isinstance(x, str) else str(x)


def _check_key(key: str) -> None:
    """A ``--set`` key names a value inside a section (``track.n_bays``), not a section."""
    parts = key.split(".")
    if any(not p for p in parts):
        raise ConfigError(f"--set {key}", "is not a dotted key like track.railpad_stiffness_N_m")
    if parts[0] not in SECTIONS:
        raise ConfigError(
            key,
            f"unknown section {parts[0]!r} (from --set); the sections are {', '.join(SECTIONS)}",
        )
    if len(parts) < 2:
        raise ConfigError(
            f"--set {key}", f"is a whole section; give one of its keys, e.g. {key}.<key>"
        )


def _put(doc: dict[str, Any], key: str, value: Any) -> None:
    """Replace ``doc[a][b]...`` by the dotted key (tables created where missing, so that an
    unknown key reaches the section's own check). A new ``irregularity.kind`` drops the keys of
    the old kind (each kind has its own keys)."""
    parts = key.split(".")
    table = doc
    for p in parts[:-1]:
        nxt = table.setdefault(p, {})
        if not isinstance(nxt, dict):
            raise ConfigError(key, f"{p!r} holds a value ({_show(nxt)}), not a table of keys")
        table = nxt
    if key == "irregularity.kind" and isinstance(table, dict) and table.get("kind") != value:
        keep = {"same_on_both_rails"}
        for k in [k for k in table if k not in keep]:
            del table[k]
    table[parts[-1]] = value


def _flag_of(field_name: str, grid: SweepGrid) -> str:
    """The command-line flag a field came from (for the error message)."""
    if field_name == SPEED_KEY:
        return "--speed-kmh"
    if field_name == SEED_KEY:
        return "--seeds"
    for key, _ in grid.sets:
        if field_name.startswith(key):  # the key itself, or an element of it (key[1])
            return f"--set {key}"
    return ""


__all__ = [
    "SEED_DIM",
    "SPEED_DIM",
    "SweepGrid",
    "parse_range",
    "parse_set",
    "parse_value",
]
