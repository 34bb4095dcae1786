"""`railcorr` sub-commands of the track model (being written; see its issue)."""

from __future__ import annotations

import argparse
from typing import Any


def register(sub: Any) -> None:  # pragma: no cover - replaced by the track work
    """Register nothing yet."""
    del sub
    _ = argparse
