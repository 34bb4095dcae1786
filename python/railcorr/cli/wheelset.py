"""`railcorr` sub-commands of the wheelset model (being written; see its issue)."""

from __future__ import annotations

import argparse
from typing import Any


def register(sub: Any) -> None:  # pragma: no cover - replaced by the wheelset work
    """Register nothing yet."""
    del sub
    _ = argparse
