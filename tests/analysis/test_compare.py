"""The arithmetic of the comparisons (paper §6, §7): generations to a level, minutes to a rate."""

from __future__ import annotations

import math

import pandas as pd
import pytest

from mkalpha_mj.analysis.compare import generations_to_reach, minutes_below


def _hist() -> pd.DataFrame:
    rows = []
    for seed, values in ((0, [1.0, 3.0, 5.0]), (1, [2.0, 2.0, 6.0])):
        for g, v in enumerate(values, start=1):
            rows.append({"arm": "gp", "seed": seed, "generation_equivalent": float(g), "best_fitness": v})
    return pd.DataFrame(rows)


def test_generations_to_reach_is_the_first_generation_at_or_above_the_level() -> None:
    """Seed 0 first reaches 3 at generation 2, seed 1 at 3; nobody reaches 7."""
    r = generations_to_reach(_hist(), [3.0, 7.0]).set_index(["seed", "level"])
    assert r.loc[(0, 3.0), "generation_equivalent"] == 2.0
    assert r.loc[(1, 3.0), "generation_equivalent"] == 3.0
    assert not r.loc[(0, 7.0), "reached"] and math.isnan(r.loc[(0, 7.0), "generation_equivalent"])
    with pytest.raises(ValueError, match="no column"):
        generations_to_reach(_hist(), [3.0], column="area")


def test_minutes_below_finds_where_the_rate_stays_below() -> None:
    """The answer is the minute after the last one at or above the threshold (trailing
    mean over the window), 1 when all are below, None when the last is not."""
    rates = [9, 8, 1, 5, 1, 0, 0]
    assert minutes_below(rates, 2) == 5
    assert minutes_below(rates, 10) == 1
    assert minutes_below([*rates, 3], 2) is None
    # window 2: trailing means 9, 8.5, 4.5, 3, 3, 0.5, 0
    assert minutes_below(rates, 2, window=2) == 6
    with pytest.raises(ValueError, match="window"):
        minutes_below(rates, 2, window=0)
    with pytest.raises(ValueError, match="at least one minute"):
        minutes_below([], 2)


def test_minutes_below_needs_min_left_minutes_to_count_as_settled() -> None:
    """A rate that drops below the threshold only near the end has not settled: with min_left K,
    the answer needs at least K minutes from it to the end (minute m included)."""
    rates = [5, 5, 5, 5, 5, 5, 5, 0, 0, 0]
    assert minutes_below(rates, 2) == 8
    assert minutes_below(rates, 2, min_left=3) == 8  # minutes 8, 9, 10 left
    assert minutes_below(rates, 2, min_left=4) is None
    assert minutes_below([0] * 5, 2, min_left=5) == 1
    with pytest.raises(ValueError):
        minutes_below(rates, 2, min_left=0)
