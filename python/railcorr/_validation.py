"""Small checks shared by every model's parameter sets and config readers.

Each check raises :class:`railcorr.errors.ConfigError` naming the field, the value and what is
allowed. Use them in ``__post_init__`` of frozen dataclasses and when reading TOML tables.
"""

from __future__ import annotations

import math
import numbers
import tomllib
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from railcorr.errors import ConfigError


def as_float(field: str, value: Any) -> float:
    """Return ``value`` as a finite float, or raise naming ``field``."""
    # numbers.Real admits numpy scalars (np.float32, np.int64) as well as int and float.
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ConfigError(field, f"expected a number, got {_short(value)}")
    try:
        x = float(value)
    except OverflowError:  # an int beyond the float range (TOML integers are unbounded)
        x = math.inf
    if not math.isfinite(x):
        raise ConfigError(field, f"must be finite, got {_short(value)}")
    return x


def _short(value: Any) -> str:
    """repr of ``value``, cut to 60 characters (a 400-digit integer in a message helps nobody)."""
    r = repr(value)
    return r if len(r) <= 60 else f"{r[:40]}… ({len(r)} characters)"


def positive(field: str, value: Any) -> float:
    """A finite number > 0."""
    x = as_float(field, value)
    if x <= 0.0:
        raise ConfigError(field, f"must be > 0, got {_short(value)}")
    return x


def non_negative(field: str, value: Any) -> float:
    """A finite number >= 0."""
    x = as_float(field, value)
    if x < 0.0:
        raise ConfigError(field, f"must be >= 0, got {_short(value)}")
    return x


def in_range(
    field: str,
    value: Any,
    low: float,
    high: float,
    *,
    low_open: bool = False,
    high_open: bool = False,
) -> float:
    """A finite number in [low, high]; either end may be open."""
    x = as_float(field, value)
    lo_ok = x > low if low_open else x >= low
    hi_ok = x < high if high_open else x <= high
    if not (lo_ok and hi_ok):
        lb = "(" if low_open else "["
        rb = ")" if high_open else "]"
        raise ConfigError(field, f"must be in {lb}{low:g}, {high:g}{rb}, got {_short(value)}")
    return x


def integer(
    field: str, value: Any, *, minimum: int | None = None, maximum: int | None = None
) -> int:
    """An int (not a bool), optionally within [``minimum``, ``maximum``]."""
    n: int
    if isinstance(value, numbers.Integral) and not isinstance(value, bool):
        n = int(value)
    elif (
        isinstance(value, numbers.Real)
        and not isinstance(value, bool)
        and math.isfinite(float(value))
        and float(value).is_integer()
    ):
        n = int(float(value))
    else:
        raise ConfigError(field, f"expected an integer, got {_short(value)}")
    if minimum is not None and n < minimum:
        raise ConfigError(field, f"must be >= {minimum}, got {_short(value)}")
    if maximum is not None and n > maximum:
        raise ConfigError(field, f"must be <= {maximum}, got {_short(value)}")
    return n


def choice(field: str, value: Any, allowed: Iterable[str]) -> str:
    """One of a fixed set of strings."""
    options = tuple(allowed)
    if value not in options:
        raise ConfigError(
            field, f"must be one of {', '.join(map(repr, options))}, got {_short(value)}"
        )
    return str(value)


def check_keys(section: str, table: Mapping[str, Any], allowed: Iterable[str]) -> None:
    """Reject unknown keys in a TOML table (typos must not be silently ignored)."""
    allowed_set = set(allowed)
    unknown = sorted(set(table) - allowed_set)
    if unknown:
        prefix = f"{section}." if section else ""
        raise ConfigError(
            f"{prefix}{unknown[0]}",
            f"unknown key; allowed keys in [{section or 'top level'}] are "
            f"{', '.join(sorted(allowed_set))}",
        )


def table(section: str, parent: Mapping[str, Any], name: str) -> dict[str, Any]:
    """The sub-table ``parent[name]`` (empty if absent); error if it is not a table."""
    value = parent.get(name, {})
    if not isinstance(value, dict):
        where = f"{section}.{name}" if section else name
        raise ConfigError(where, f"expected a table, got {_short(value)}")
    return value


def load_toml(path: str | Path) -> dict[str, Any]:
    """Read a TOML file, turning I/O and syntax errors into :class:`ConfigError` with the path."""
    p = Path(path)
    try:
        with p.open("rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise ConfigError(str(p), "file not found") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(str(p), f"invalid TOML: {exc}") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(str(p), f"not UTF-8 text (TOML files must be UTF-8): {exc}") from None
    except OSError as exc:  # a directory, no permission, ...
        raise ConfigError(str(p), f"cannot be read: {exc.strerror or exc}") from None


def machine_memory_bytes() -> int:
    """Physical memory of this machine, bytes (16 GiB where the OS does not say)."""
    import os

    try:
        return int(os.sysconf("SC_PAGE_SIZE")) * int(os.sysconf("SC_PHYS_PAGES"))
    except (AttributeError, OSError, ValueError):  # pragma: no cover - not on Linux/macOS
        return 16 * 2**30


def _human_bytes(n: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if abs(n) < 1024.0 or unit == "PiB":
            return f"{n:.3g} {unit}" if unit != "B" else f"{n:.0f} B"
        n /= 1024.0
    return f"{n:.3g} EiB"  # pragma: no cover


def memory_budget(field: str, estimated_bytes: float, what: str, *, fraction: float = 0.5) -> None:
    """Refuse, before any allocation, work whose estimated memory exceeds ``fraction`` of this
    machine's physical memory; the message names the field, the estimate and the limit."""
    limit = fraction * machine_memory_bytes()
    if not math.isfinite(estimated_bytes) or estimated_bytes > limit:
        raise ConfigError(
            field,
            f"{what} would need about {_human_bytes(estimated_bytes)} of memory, more than "
            f"{fraction:.0%} of this machine's {_human_bytes(machine_memory_bytes())}; "
            "reduce it",
        )


def time_budget(
    field: str, estimated_s: float, what: str, *, limit_s: float, advice: str = "reduce it"
) -> None:
    """Refuse work whose estimated run time exceeds ``limit_s`` (a typo rather than a study)."""
    if not math.isfinite(estimated_s) or estimated_s > limit_s:
        raise ConfigError(
            field,
            f"{what} would take about {estimated_s:.3g} s on this machine (limit {limit_s:.3g} s); "
            f"{advice}",
        )


def pair(field: str, value: Any) -> tuple[float, float]:
    """Two finite numbers, one per rail ``[rail 0, rail 1]``."""
    if isinstance(value, str | bytes) or not isinstance(value, list | tuple) or len(value) != 2:
        raise ConfigError(field, f"expected two numbers [rail 0, rail 1], got {_short(value)}")
    a = as_float(f"{field}[0]", value[0])
    b = as_float(f"{field}[1]", value[1])
    return (a, b)


def boolean(field: str, value: Any) -> bool:
    """true or false (not 0/1, not a string)."""
    if not isinstance(value, bool):
        raise ConfigError(field, f"expected true or false, got {_short(value)}")
    return value


def text(field: str, value: Any) -> str:
    """A string."""
    if not isinstance(value, str):
        raise ConfigError(field, f"expected a string, got {_short(value)}")
    return value
