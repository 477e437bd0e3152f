"""Successive halving over every layout of a robot (docs/ceiling-and-design.md).

All C(slots, N) layouts enter round 0. In every round each surviving layout
gets a ceiling search (:func:`mkalpha_mj.evolve.design.ceiling.ceiling_search`) of
that round's size, starting from its own best table of the round before, and
is ranked by its chosen table's score on the round's held-out validation
episodes; the better half (never fewer than ``final``) goes on. Each round
doubles the evaluations per layout and the training and validation episodes
(up to their caps), so a layout is dropped only after a search and a judgement
at least as thorough as any before. The last ``final`` layouts get the full
ceiling search, and their chosen tables are confirmed on test episodes in both
fidelities.

This module is the bookkeeping: the layouts (:func:`all_genomes`), the schedule
(:func:`halving_schedule`, each round's ceiling settings from
:meth:`RoundPlan.settings`), the ranking (:func:`survivors`) and the noise figures
(:func:`mirror_genome`, :func:`noise_figures`). The run that drives it, with each
layout's seeds and starts, is :mod:`mkalpha_mj.evolve.design.run`.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from mkalpha_mj.evolve.design.ceiling import CEILING_METHODS, CeilingSettings
from mkalpha_mj.world.checks import check_counts

__all__ = [
    "FINAL_EPOCH",
    "REPEAT_EPOCH",
    "HalvingConfig",
    "RoundPlan",
    "all_genomes",
    "halving_schedule",
    "mirror_genome",
    "noise_figures",
    "survivors",
]

REPEAT_EPOCH = 1000
"""Episode epoch of the repeated round 0 (its own training and validation episodes)."""
FINAL_EPOCH = 2000
"""Episode epoch of the finalists' full ceiling search."""


@dataclass(frozen=True)
class HalvingConfig:
    """The sizes of a successive-halving run.

    Attributes:
        evaluations: Evaluations per layout in round 0 (doubling every round).
        max_evaluations: Their cap.
        runs: Training episodes per evaluation in round 0 (doubling every round).
        max_runs: Their cap.
        validation_runs: Validation episodes in round 0 (doubling every round).
        max_validation_runs: Their cap.
        final: Layouts given the full ceiling search.
        final_evaluations: Evaluations of each finalist's full ceiling search.
        final_runs: Its training episodes per evaluation.
        final_validation_runs: Its validation episodes.
        confirm_runs: Test episodes each finalist's table is confirmed on, in each fidelity.
        repeat_layouts: Layouts whose round 0 is repeated on other episodes (the noise
            figure; 0 for none).
        method: The ceiling's method once the starts are climbed (``restarts`` or ``ils``).
        kick: Entries an ``ils`` kick changes.
        batch_size: Neighbours scored per batch.
    """

    evaluations: int = 8
    max_evaluations: int = 256
    runs: int = 2
    max_runs: int = 10
    validation_runs: int = 2
    max_validation_runs: int = 10
    final: int = 4
    final_evaluations: int = 2000
    final_runs: int = 10
    final_validation_runs: int = 10
    confirm_runs: int = 20
    repeat_layouts: int = 32
    method: str = "restarts"
    kick: int = 3
    batch_size: int = 10

    def __post_init__(self) -> None:
        check_counts(
            self,
            1,
            "evaluations",
            "max_evaluations",
            "runs",
            "max_runs",
            "validation_runs",
            "max_validation_runs",
            "final",
            "final_evaluations",
            "final_runs",
            "final_validation_runs",
            "confirm_runs",
            "kick",
            "batch_size",
        )
        check_counts(self, 0, "repeat_layouts")
        for low, high in (
            ("evaluations", "max_evaluations"),
            ("runs", "max_runs"),
            ("validation_runs", "max_validation_runs"),
        ):
            if getattr(self, low) > getattr(self, high):
                raise ValueError(
                    f"halving.{low}={getattr(self, low)} is above halving.{high}={getattr(self, high)}"
                )
        if self.method not in CEILING_METHODS:
            raise ValueError(f"unknown ceiling method {self.method!r}; choose {', '.join(CEILING_METHODS)}")

    def final_settings(self) -> CeilingSettings:
        """The finalists' full ceiling search."""
        return CeilingSettings(
            evaluations=self.final_evaluations,
            runs=self.final_runs,
            validation_runs=self.final_validation_runs,
            resample=True,
            method=self.method,
            kick=self.kick,
            batch_size=self.batch_size,
        )


@dataclass(frozen=True)
class RoundPlan:
    """One round of the schedule.

    Attributes:
        index: Round number from 0.
        layouts: Layouts that enter it.
        keep: Layouts that go on to the next round (or to the final).
        evaluations: Evaluations per layout.
        runs: Training episodes per evaluation.
        validation_runs: Validation episodes.
    """

    index: int
    layouts: int
    keep: int
    evaluations: int
    runs: int
    validation_runs: int

    def settings(self, config: HalvingConfig) -> CeilingSettings:
        """The ceiling search each layout of this round gets."""
        return CeilingSettings(
            evaluations=self.evaluations,
            runs=self.runs,
            validation_runs=self.validation_runs,
            resample=True,
            method=config.method,
            kick=config.kick,
            batch_size=config.batch_size,
        )

    def planned_episodes(self) -> int:
        """Training episodes of the round, plus one validation set per layout (a lower bound
        on what it simulates before the cache: each further climb is validated too)."""
        return self.layouts * (self.evaluations * self.runs + self.validation_runs)

    def to_json(self) -> dict[str, int]:
        """JSON-ready form."""
        return {
            "round": self.index,
            "layouts": self.layouts,
            "keep": self.keep,
            "evaluations": self.evaluations,
            "runs": self.runs,
            "validation_runs": self.validation_runs,
        }


def halving_schedule(n_layouts: int, config: HalvingConfig) -> list[RoundPlan]:
    """The rounds for ``n_layouts`` layouts: each keeps the better half (at least ``final``),
    until no more than ``final`` remain; none when there are no more than ``final`` to start with.

    Raises:
        ValueError: Unless ``n_layouts`` is at least 1.
    """
    if isinstance(n_layouts, bool) or not isinstance(n_layouts, int) or n_layouts < 1:
        raise ValueError(f"successive halving needs at least one layout, got {n_layouts!r}")
    rounds: list[RoundPlan] = []
    n = n_layouts
    while n > config.final:
        r = len(rounds)
        keep = max(config.final, math.ceil(n / 2))
        rounds.append(
            RoundPlan(
                index=r,
                layouts=n,
                keep=keep,
                evaluations=min(config.max_evaluations, config.evaluations << r),
                runs=min(config.max_runs, config.runs << r),
                validation_runs=min(config.max_validation_runs, config.validation_runs << r),
            )
        )
        n = keep
    return rounds


def all_genomes(slots: int, sensors: int) -> list[str]:
    """Every layout of ``sensors`` sensors on ``slots`` slots as a genome string, in
    lexicographic order of the chosen slot indices (``110..0`` first).

    Raises:
        ValueError: Unless ``1 <= sensors <= slots``.
    """
    if not 1 <= sensors <= slots:
        raise ValueError(f"cannot place {sensors} sensors on {slots} slots")
    out = []
    for chosen in itertools.combinations(range(slots), sensors):
        bits = ["0"] * slots
        for i in chosen:
            bits[i] = "1"
        out.append("".join(bits))
    return out


def mirror_genome(genome: str) -> str:
    """The layout mirrored about the forward axis: slot ``i`` goes to ``(-i) mod slots``."""
    n = len(genome)
    return "".join(genome[(-i) % n] for i in range(n))


def survivors(scores: Mapping[str, float], keep: int, order: Sequence[str]) -> list[str]:
    """The ``keep`` best layouts by score, ties broken by their place in ``order`` (the
    universe's order), so the cut depends on nothing else."""
    place = {g: k for k, g in enumerate(order)}
    ranked = sorted(scores, key=lambda g: (-scores[g], place[g]))
    return ranked[:keep]


def noise_figures(round0: Mapping[str, float], repeated: Mapping[str, float]) -> dict[str, Any]:
    """The noise of round 0's scores.

    * ``mirror``: over the mirror-image pairs (a layout and its mirror, both scored, the
      mirror not the layout itself), the mean and standard deviation of the absolute score
      difference: a symmetric robot's two mirror layouts differ only through the arena and
      the episodes;
    * ``repeat``: over the layouts of the repeated round 0, the mean absolute difference
      from their first score and the rank correlation (Spearman) of the two.
    """
    diffs = []
    for g, s in round0.items():
        m = mirror_genome(g)
        if m != g and m in round0 and g < m:
            diffs.append(abs(s - round0[m]))
    out: dict[str, Any] = {
        "mirror_pairs": len(diffs),
        "mirror_mean_abs_diff": float(np.mean(diffs)) if diffs else math.nan,
        "mirror_sd_abs_diff": float(np.std(diffs, ddof=1)) if len(diffs) > 1 else math.nan,
    }
    common = sorted(set(round0) & set(repeated))
    a = np.array([round0[g] for g in common], dtype=float)
    b = np.array([repeated[g] for g in common], dtype=float)
    out["repeat_layouts"] = len(common)
    out["repeat_mean_abs_diff"] = float(np.mean(np.abs(a - b))) if common else math.nan
    out["repeat_spearman"] = _spearman(a, b) if len(common) > 2 else math.nan
    return out


def _spearman(a: np.ndarray, b: np.ndarray) -> float:
    ra, rb = _ranks(a), _ranks(b)
    if np.std(ra) == 0 or np.std(rb) == 0:
        return math.nan
    return float(np.corrcoef(ra, rb)[0, 1])


def _ranks(x: np.ndarray) -> np.ndarray:
    """Average ranks (ties share the mean of their places)."""
    order = np.argsort(x, kind="stable")
    ranks = np.empty(len(x), dtype=float)
    ranks[order] = np.arange(len(x), dtype=float)
    for v in np.unique(x):
        idx = x == v
        ranks[idx] = ranks[idx].mean()
    return ranks
