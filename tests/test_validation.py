"""The shared input checks: every rejection names the field; numpy scalars are numbers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from railcorr import _validation as v
from railcorr.errors import ConfigError


def test_numpy_scalars_are_accepted() -> None:
    assert v.positive("a", np.float32(0.5)) == pytest.approx(0.5)
    assert v.integer("n", np.int64(60), minimum=2) == 60
    assert v.integer("n", 3.0) == 3


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, "1", None, True])
def test_non_numbers_and_non_finite_are_rejected_with_the_field(bad: object) -> None:
    with pytest.raises(ConfigError, match=r"^track\.mass_kg_m: "):
        v.positive("track.mass_kg_m", bad)


@pytest.mark.parametrize("bad", [2.5, math.nan, math.inf, True, "3"])
def test_integer_rejects_fractions_and_non_finite(bad: object) -> None:
    with pytest.raises(ConfigError, match="n_bays"):
        v.integer("n_bays", bad)


def test_ranges_and_keys() -> None:
    with pytest.raises(ConfigError, match=r"poisson_ratio: must be in \(0, 0.5\), got 0.7"):
        v.in_range("poisson_ratio", 0.7, 0.0, 0.5, low_open=True, high_open=True)
    with pytest.raises(ConfigError, match=r"mesh\.elemnt_size_m: unknown key"):
        v.check_keys("mesh", {"elemnt_size_m": 1.0}, ["element_size_m"])
    with pytest.raises(ConfigError, match="must be one of"):
        v.choice("rolling.mode", "stedy", ["steady", "transient"])
