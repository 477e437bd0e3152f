"""Comparing evolution runs and robot lives: the arithmetic of the paper's comparisons (§6, §7).

(Running, reusing and averaging the runs themselves is the studies' job: ``studies/common/runs.py``.)

* :func:`generations_to_reach`: how many generation equivalents each run
  needed before its best fitness first reached given levels (§6: "the
  difference in the number of generations taken to achieve a particular
  fitness for each controller");
* :func:`minutes_below`: the first minute of a robot's life from which its
  collision rate stays below a threshold (§7: the on-line method "evolved a
  comparably good control strategy only 40 to 60 minutes after the training
  commenced").
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pandas as pd

__all__ = ["generations_to_reach", "minutes_below"]


def generations_to_reach(
    histories: pd.DataFrame,
    levels: Sequence[float],
    column: str = "best_fitness",
    x: str = "generation_equivalent",
    group: str = "arm",
) -> pd.DataFrame:
    """For each run and level, the first ``x`` at which ``column`` was at least the level.

    Args:
        histories: History rows of several runs, told apart by ``group`` and ``seed``
            (as the studies' ``long_history`` gives them).
        levels: The fitness levels.
        column: The history column compared with the levels.
        x: The history column that counts progress.
        group: The column naming each run's arm.

    Returns:
        One row per (group, seed, level) with ``reached`` (bool) and ``x`` (NaN
        when the run never reached the level within its budget).
    """
    missing = [c for c in (group, "seed", column, x) if c not in histories.columns]
    if missing:
        raise ValueError(f"history has no column(s) {', '.join(missing)}")
    rows = []
    for (label, seed), run in histories.groupby([group, "seed"], sort=True):
        run = run.sort_values(x)
        values = run[column].to_numpy(dtype=float)
        xs = run[x].to_numpy(dtype=float)
        for level in levels:
            hit = np.flatnonzero(values >= level)
            rows.append(
                {
                    group: label,
                    "seed": int(seed),
                    "level": float(level),
                    "reached": bool(hit.size),
                    x: float(xs[hit[0]]) if hit.size else math.nan,
                }
            )
    return pd.DataFrame(rows)


def minutes_below(rates: Sequence[float], threshold: float, window: int = 1, min_left: int = 1) -> int | None:
    """The first minute ``m`` (1-based) from which the trailing mean rate stays below ``threshold``.

    The rate of minute ``k`` is averaged with the ``window - 1`` minutes before
    it (fewer at the start); the answer is the smallest ``m`` such that every
    such mean from minute ``m`` to the end is strictly below the threshold, or
    ``None`` when even the last minute's is not, or when fewer than
    ``min_left`` minutes (minute ``m`` included) are left from ``m`` to the
    end: a rate reached only at the very end has not been shown to settle
    (docs/decisions.md D10.4: with 60 minutes and ``min_left`` 10, settling at minute 55 is
    not counted).

    Raises:
        ValueError: On an empty series, a window or ``min_left`` below 1 or a non-finite threshold.
    """
    r = np.asarray(rates, dtype=float)
    if r.size == 0:
        raise ValueError("minutes_below needs at least one minute")
    if window < 1:
        raise ValueError(f"window must be at least 1 minute, got {window}")
    if min_left < 1:
        raise ValueError(f"min_left must be at least 1 minute, got {min_left}")
    if not math.isfinite(threshold):
        raise ValueError(f"threshold must be finite, got {threshold}")
    sums = np.cumsum(r)
    lo = np.maximum(np.arange(r.size) - window, -1)
    before = np.where(lo >= 0, sums[np.maximum(lo, 0)], 0.0)
    trailing = (sums - before) / (np.arange(r.size) - lo)
    above = np.flatnonzero(trailing >= threshold)
    first = 1 if above.size == 0 else int(above[-1]) + 2
    if first > r.size or r.size - first + 1 < min_left:
        return None
    return first
