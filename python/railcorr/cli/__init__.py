"""The ``railcorr`` command line.

Each physical model owns one sub-command module in this package exposing
``register(subparsers)``; this module only assembles them and turns railcorr errors into a clean
message on stderr with exit status 2 (never a traceback for bad input).
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from railcorr import __version__
from railcorr.errors import ConvergenceError, RailcorrError

# Sub-command modules, in the order of the data flow (inputs -> models -> ... -> report).
_COMMAND_MODULES = (
    "railcorr.cli.contact",
    "railcorr.cli.track",
    "railcorr.cli.wheelset",
    "railcorr.cli.surface",
    "railcorr.cli.passage",
    "railcorr.cli.growth",
    "railcorr.cli.sweep",
    "railcorr.cli.screen",
    "railcorr.cli.report",
    "railcorr.cli.study",
    "railcorr.cli.demo",
)


def build_parser() -> argparse.ArgumentParser:
    """The full argument parser with every sub-command registered."""
    parser = argparse.ArgumentParser(
        prog="railcorr",
        description="Rail corrugation growth simulator (Vila Tortosa et al. 2014).",
    )
    parser.add_argument("--version", action="version", version=f"railcorr {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in _COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``railcorr`` console script; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        status = args.func(args)
    except ConvergenceError as exc:
        print(f"railcorr: solver error: {exc}", file=sys.stderr)
        return 3
    except RailcorrError as exc:
        print(f"railcorr: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        # Output piped into e.g. `head`: stop quietly, as Unix tools do.
        sys.stderr.close()
        return 0
    except OSError as exc:
        # A file that cannot be written (a --plot or output path that is a directory, no
        # permission, disk full): the path and the reason, not a traceback.
        where = exc.filename if exc.filename is not None else "file"
        print(f"railcorr: error: {where}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    return int(status or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
