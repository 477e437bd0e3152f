"""The ceiling search of one layout: the best table a search can find (docs/ceiling-and-design.md).

Every controller of a layout with N sensors is a table of 2^N commands. The
ceiling search looks for the best one directly, as an **iterated local search**
over tables:

* **Climbs.** First-improvement hill climbing over one-entry changes, scanned in
  a fresh random order each time, ``batch_size`` neighbours scored at a time
  (first improvement in scan order wins; the whole batch counts). Only entries
  of the percepts that the current table's training episodes *consulted* are
  changed: the episodes are deterministic given the commands of the percepts they
  consult (what makes the fitness cache exact), so changing any other entry gives
  the very same fitness and cannot be an improvement. A climb ends at a *local
  optimum* (a full scan without improvement, which therefore covers every
  one-entry change) or when the budget runs out.
* **Starts.** The given starts first, in order (the previous best, the hand rule
  of :func:`mkalpha_mj.controllers.table.reactive_table`, GP/NN bests...), each of
  which is itself validated and a candidate, so the result is never worse on
  validation than a given start; then
  either ``ils``: *kicks*, the incumbent with ``kick`` random consulted entries
  changed, or ``restarts``: uniform random tables.
* **Episodes.** With ``resample`` every climb trains on its own episodes,
  ``episode_seed(root, "resampled", epoch, climb, r)``, so no climb's table is
  fitted to one draw of episodes; every climb's end is then scored on one
  held-out validation set, ``episode_seeds(root, "validation", epoch, validation_runs)``,
  and the best on validation is the result (the *incumbent*, which kicks start
  from). Without ``resample`` every climb trains on ``episode_seeds(root,
  "fitness", epoch, runs)`` (those of a GP run of seed ``root``), and with
  ``validation_runs=0`` the choice is on that training fitness.
* **Budget.** Counted as the GP counts (:mod:`mkalpha_mj.evolve.controllers.problems`):
  one evaluation is one table scored on the training episodes, cached or not;
  scoring a start counts too; validation is not counted in it (it is reported as
  ``validation_evaluations``: one per climb, two for a climb of a given start).
  The search stops at exactly ``evaluations``.

Everything random comes from the generator the caller passes (the scan orders,
kicks and random starts), so one layout's search is a pure function of its
inputs, whatever else runs beside it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mkalpha_mj.controllers.table import N_COMMANDS, validate_table
from mkalpha_mj.evaluate.evaluator import Evaluator
from mkalpha_mj.sim.episode import EpisodeResult
from mkalpha_mj.world.checks import check_counts, check_flags
from mkalpha_mj.world.seeding import episode_seed, episode_seeds

__all__ = [
    "CEILING_METHODS",
    "CeilingClimb",
    "CeilingResult",
    "CeilingSettings",
    "ceiling_search",
    "training_seeds",
    "validation_seeds",
]

CEILING_METHODS = ("ils", "restarts")


@dataclass(frozen=True)
class CeilingSettings:
    """How one ceiling search runs (see the module docstring).

    Attributes:
        evaluations: The budget: tables scored on training episodes, starts included.
        runs: Training episodes per evaluation.
        validation_runs: Held-out validation episodes each climb's end is scored on
            (0: choose on training fitness, only without ``resample``).
        resample: Every climb trains on episodes of its own.
        method: ``ils`` (kicks from the incumbent) or ``restarts`` (random tables)
            once the given starts are climbed.
        kick: Entries a kick changes.
        batch_size: Neighbours scored per batch.
    """

    evaluations: int = 1000
    runs: int = 10
    validation_runs: int = 10
    resample: bool = True
    method: str = "restarts"
    kick: int = 3
    batch_size: int = 10

    def __post_init__(self) -> None:
        check_counts(self, 1, "evaluations", "runs", "kick", "batch_size")
        check_counts(self, 0, "validation_runs")
        check_flags(self, "resample")
        if self.method not in CEILING_METHODS:
            raise ValueError(f"unknown ceiling method {self.method!r}; choose {', '.join(CEILING_METHODS)}")
        if self.resample and self.validation_runs == 0:
            raise ValueError("resampled training needs validation episodes: validation_runs must be >= 1")


@dataclass(frozen=True)
class CeilingClimb:
    """One climb of a ceiling search.

    Attributes:
        start: What it started from (a start's label, ``kick_3``, ``random_2``).
        table: Where it ended.
        train_fitness: That table's fitness on the climb's training episodes.
        validation_fitness: Its fitness on the validation episodes (``nan`` without them).
        evaluations: Tables the climb scored (its start included).
        local_optimum: Whether it ended on a full scan without improvement.
    """

    start: str
    table: tuple[int, ...]
    train_fitness: float
    validation_fitness: float
    evaluations: int
    local_optimum: bool


@dataclass
class CeilingResult:
    """The outcome of :func:`ceiling_search`.

    Attributes:
        table: The chosen table (best on validation, or on training without it).
        score: Its validation fitness (training fitness without validation).
        train_fitness: Its fitness on its own climb's training episodes.
        local_optimum: Whether its climb verified that no one-entry change improves it.
        evaluations: Training evaluations spent (exactly the budget, unless no start was left).
        validation_evaluations: Tables scored on the validation episodes.
        climbs: Every climb, in order.
    """

    table: tuple[int, ...]
    score: float
    train_fitness: float
    local_optimum: bool
    evaluations: int
    validation_evaluations: int
    climbs: list[CeilingClimb] = field(default_factory=list)

    def to_json(self) -> dict[str, Any]:
        """JSON-ready form (floats as their repr, so a file read back is exact)."""
        return {
            "table": list(self.table),
            "score": repr(self.score),
            "train_fitness": repr(self.train_fitness),
            "local_optimum": self.local_optimum,
            "evaluations": self.evaluations,
            "validation_evaluations": self.validation_evaluations,
            "climbs": len(self.climbs),
        }


def training_seeds(root: int, epoch: int, climb: int, settings: CeilingSettings) -> tuple[int, ...]:
    """The training episodes of climb ``climb``: its own with ``resample``, else the fixed set."""
    if settings.resample:
        return tuple(episode_seed(root, "resampled", epoch, climb, r) for r in range(settings.runs))
    return episode_seeds(root, "fitness", epoch, settings.runs)


def validation_seeds(root: int, epoch: int, settings: CeilingSettings) -> tuple[int, ...]:
    """The held-out validation episodes every climb's end is scored on."""
    return episode_seeds(root, "validation", epoch, settings.validation_runs)


def _consulted(results: Sequence[EpisodeResult]) -> list[int]:
    return sorted({p for r in results for p in r.consulted})


def _changed(table: tuple[int, ...], entry: int, command: int) -> tuple[int, ...]:
    return (*table[:entry], command, *table[entry + 1 :])


class _Search:
    """The state of one search: budget spent, incumbent, climbs."""

    def __init__(
        self, evaluator: Evaluator, settings: CeilingSettings, root: int, epoch: int, rng: np.random.Generator
    ) -> None:
        self.ev = evaluator
        self.s = settings
        self.root = root
        self.epoch = epoch
        self.rng = rng
        self.used = 0
        self.validated = 0
        self.validation = validation_seeds(root, epoch, settings) if settings.validation_runs else ()
        self.climbs: list[CeilingClimb] = []
        self.best: tuple[tuple[int, ...], float, float, bool] | None = None  # table, score, train, optimum
        self.best_consulted: list[int] = []

    @property
    def left(self) -> int:
        return self.s.evaluations - self.used

    def _score(self, tables: Sequence[tuple[int, ...]], seeds: Sequence[int]) -> list[tuple[float, Any]]:
        self.used += len(tables)
        return self.ev.fitness(tables, seeds)

    def climb(self, label: str, start: tuple[int, ...], given: bool = False) -> None:
        """Climb from ``start`` on the next climb's training episodes, then validate its end
        (and, for a ``given`` start, the start itself: the result is then never worse on
        validation than any given start)."""
        seeds = training_seeds(self.root, self.epoch, len(self.climbs), self.s)
        used_before = self.used
        ((fit, results),) = self._score([start], seeds)
        table, consulted, moves_back = start, _consulted(results), None
        start_fit, start_consulted = fit, consulted
        optimum = False
        while self.left > 0:
            options = [
                (i, c) for i in consulted for c in range(N_COMMANDS) if c != table[i] and (i, c) != moves_back
            ]
            order = [options[int(j)] for j in self.rng.permutation(len(options))]
            improved = False
            pos = 0
            while pos < len(order) and self.left > 0:
                chunk = order[pos : pos + min(self.s.batch_size, self.left)]
                tables = [_changed(table, i, c) for i, c in chunk]
                for (i, _c), t, (f, res) in zip(chunk, tables, self._score(tables, seeds), strict=True):
                    if f > fit:
                        moves_back, table, fit, consulted = (i, table[i]), t, f, _consulted(res)
                        improved = True
                        break
                if improved:
                    break
                pos += len(chunk)
            if not improved:
                optimum = pos >= len(order)
                break
        if self.validation:
            ((score, _),) = self.ev.fitness([table], self.validation)
            self.validated += 1
        else:
            score = fit
        self.climbs.append(
            CeilingClimb(label, table, float(fit), float(score), self.used - used_before, optimum)
        )
        self._offer(table, float(score), float(fit), optimum, consulted)
        if given and self.validation and table != start:
            ((start_score, _),) = self.ev.fitness([start], self.validation)
            self.validated += 1
            self._offer(start, float(start_score), float(start_fit), False, start_consulted)

    def _offer(
        self, table: tuple[int, ...], score: float, fit: float, optimum: bool, consulted: list[int]
    ) -> None:
        """Make ``table`` the incumbent if it beats it (ties: the earlier stays)."""
        if self.best is None or score > self.best[1]:
            self.best = (table, score, fit, optimum)
            self.best_consulted = consulted

    def kick(self, n_entries: int) -> tuple[int, ...]:
        """The incumbent with ``kick`` of its consulted entries changed to other commands."""
        assert self.best is not None
        table = list(self.best[0])
        pool = self.best_consulted or list(range(n_entries))
        for i in self.rng.choice(pool, size=min(self.s.kick, len(pool)), replace=False):
            table[int(i)] = (table[int(i)] + int(self.rng.integers(1, N_COMMANDS))) % N_COMMANDS
        return tuple(table)


def ceiling_search(
    evaluator: Evaluator,
    starts: Sequence[tuple[str, Sequence[int]]],
    settings: CeilingSettings,
    root: int,
    rng: np.random.Generator,
    *,
    epoch: int = 0,
    random_starts: bool = True,
) -> CeilingResult:
    """The ceiling search of the evaluator's layout (see the module docstring).

    Args:
        evaluator: Runs the episodes; its scene fixes the layout (2^N-entry tables).
        starts: ``(label, table)`` pairs climbed first, in order.
        settings: Budget, episodes, method.
        root: Root seed of the episodes.
        rng: The search's own generator (scan orders, kicks, random starts).
        epoch: Episode epoch (e.g. a halving round), so searches of one root can use
            episodes of their own.
        random_starts: Go on with kicks or random starts once ``starts`` are climbed
            (``False``: stop there, the budget perhaps unspent).

    Returns:
        The chosen table and how it was found.

    Raises:
        ValueError: On a bad start table, or no start and no random starts.
    """
    n_sensors = evaluator.scene.sensor_layout.n_sensors
    n_entries = 1 << n_sensors
    queue = [(str(label), validate_table(t, n_sensors)) for label, t in starts]
    if not queue and not random_starts:
        raise ValueError("a ceiling search needs a start table or random starts")
    search = _Search(evaluator, settings, root, epoch, rng)
    n_random = n_kicks = 0
    while search.left > 0:
        given = bool(queue)
        if queue:
            label, start = queue.pop(0)
        elif not random_starts:
            break
        elif settings.method == "ils" and search.best is not None:
            label, start = f"kick_{n_kicks}", search.kick(n_entries)
            n_kicks += 1
        else:
            label = f"random_{n_random}"
            start = tuple(int(x) for x in rng.integers(0, N_COMMANDS, size=n_entries))
            n_random += 1
        search.climb(label, start, given)
    assert search.best is not None
    table, score, train, optimum = search.best
    return CeilingResult(
        table=table,
        score=score,
        train_fitness=train,
        local_optimum=optimum,
        evaluations=search.used,
        validation_evaluations=search.validated,
        climbs=search.climbs,
    )
