"""Option types of the command line: what a mistyped number is told (argparse's own "invalid
int value" does not say what is expected)."""

from __future__ import annotations

import argparse


def integer(text: str) -> int:
    """An integer option (``--seed``, ``--passages``, ``--points``, ``--n-per-band``); ``2.0``
    is refused as well: an option that counts takes what it counts."""
    try:
        return int(text.strip(), 10)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None


def number(text: str) -> float:
    """A real-number option; its range is checked where it is used."""
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
