"""The state of a steady-state run and the steps that change it (paper §3, §4, §5).

:func:`mkalpha_mj.evolve.loop.steady_state.run` drives these steps; the rules they
follow (replacement, tournaments, batches, reseeding, unique phenotypes,
re-scoring) are its module's docstring. :class:`LoopState` is the whole state
a checkpoint holds (:mod:`mkalpha_mj.evolve.loop.checkpoint`), generator states
included, so a resumed run continues exactly as an uninterrupted one.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

import numpy as np

from mkalpha_mj.evolve.loop.contract import (
    Evaluation,
    PhenotypedProblem,
    Problem,
    RescoringProblem,
    SteadyStateConfig,
)
from mkalpha_mj.world.seeding import split_streams

__all__ = [
    "SELECT_BLOCK",
    "UNIQUE_TRIES",
    "WORST_FITNESS",
    "Contestants",
    "LoopState",
    "breed_batch",
    "clean_fitness",
    "emit_rows",
    "initial_state",
    "maybe_rescore",
    "reseed",
]

G = TypeVar("G")

WORST_FITNESS = -math.inf
SELECT_BLOCK = 4096
"""Tournament contestants drawn per numpy call (a constant: results depend on it)."""
UNIQUE_TRIES = 20
"""Re-breeds (or redraws) of an individual whose phenotype repeats a member's (``unique_phenotypes``)."""


@dataclass
class LoopState(Generic[G]):
    """Everything a run carries from one batch to the next (and a checkpoint holds)."""

    population: list[G]
    fitness: np.ndarray
    extras: list[dict[str, Any]]
    evaluations: int
    best: G
    best_fitness: float
    best_extras: dict[str, Any]
    since_improvement: int
    reseeds: int
    history: list[dict[str, Any]]
    row_counts: dict[str, float]
    init_rng: np.random.Generator
    breed_rng: np.random.Generator
    contestants: Contestants


class Contestants:
    """Tournament contestants: population indices drawn uniformly with replacement
    from the selection stream, ``SELECT_BLOCK`` at a time.

    For checkpoints it remembers the generator state from before its current
    block and how far into the block it is, so a resumed run redraws the same
    block and continues at the same place.
    """

    def __init__(self, rng: np.random.Generator, population_size: int) -> None:
        self._rng = rng
        self._n = population_size
        self._block: list[int] = []
        self._pos = 0
        self._block_state: Mapping[str, Any] = rng.bit_generator.state

    def take(self, m: int) -> list[int]:
        """The next ``m`` contestant indices."""
        end = self._pos + m
        if end <= len(self._block):
            out = self._block[self._pos : end]
            self._pos = end
            return out
        out = self._block[self._pos :]
        while len(out) < m:
            self._refill()
            chunk = self._block[: m - len(out)]
            self._pos = len(chunk)
            out += chunk
        return out

    def _refill(self) -> None:
        self._block_state = self._rng.bit_generator.state
        self._block = self._rng.integers(0, self._n, size=SELECT_BLOCK).tolist()
        self._pos = 0

    def to_json(self) -> dict[str, Any]:
        """The state a checkpoint needs."""
        return {"rng": self._block_state, "pos": self._pos, "drawn": bool(self._block)}

    @classmethod
    def from_json(cls, data: Mapping[str, Any], population_size: int) -> Contestants:
        """Rebuild from :meth:`to_json`, redrawing the current block."""
        rng = np.random.default_rng()
        rng.bit_generator.state = data["rng"]
        new = cls(rng, population_size)
        if data["drawn"]:
            new._refill()
            new._pos = int(data["pos"])
            if not 0 <= new._pos <= len(new._block):
                raise ValueError(f"selection position {new._pos} is outside its block")
        return new


def _is_better(a: float, b: float) -> bool:
    return a > b


def clean_fitness(value: float) -> float:
    """NaN (a failed evaluation) counts as the worst possible fitness."""
    value = float(value)
    return WORST_FITNESS if math.isnan(value) else value


def initial_state(problem: Problem[G], config: SteadyStateConfig, seed: int) -> LoopState[G]:
    """The first population, drawn and evaluated, with the streams split from ``seed``."""
    init_rng, breed_rng, select_rng = split_streams(seed, 3)
    population: list[G] = []
    for i in range(config.population_size):
        population.append(_new_random(problem, config, init_rng, i, population))
    results = problem.evaluate(population, 0)
    fitness = np.array([clean_fitness(r.fitness) for r in results], dtype=float)
    extras = [dict(r.extras) for r in results]
    best_i = int(np.argmax(fitness))
    state = LoopState(
        population=population,
        fitness=fitness,
        extras=extras,
        evaluations=config.population_size,
        best=population[best_i],
        best_fitness=float(fitness[best_i]),
        best_extras=dict(extras[best_i]),
        since_improvement=0,
        reseeds=0,
        history=[],
        row_counts={},
        init_rng=init_rng,
        breed_rng=breed_rng,
        contestants=Contestants(select_rng, config.population_size),
    )
    for r in extras:
        _count(state, r)
    return state


def breed_batch(problem: Problem[G], config: SteadyStateConfig, state: LoopState[G], k: int) -> None:
    """Breed ``k`` children from one population state, evaluate them as a batch, insert each."""
    children: list[G] = []
    size = config.tournament_size
    n_drawn = size * config.n_parents
    fitness = state.fitness
    population = state.population
    take = state.contestants.take
    breed = problem.breed
    rng = state.breed_rng
    seen = _phenotypes(problem, population) if config.unique_phenotypes else None
    for _ in range(k):
        for _try in range(UNIQUE_TRIES + 1 if seen is not None else 1):
            drawn = take(n_drawn)
            parents: list[G] = []
            pf: list[float] = []
            for start in range(0, n_drawn, size):
                # one tournament: the fittest contestant wins, a tie goes to the one drawn first
                best = drawn[start]
                best_fit = fitness[best]
                for c in drawn[start + 1 : start + size]:
                    f = fitness[c]
                    if f > best_fit:
                        best, best_fit = c, f
                parents.append(population[best])
                pf.append(float(best_fit))
            child = breed(parents, pf, fitness, rng)
            if seen is None or _phenotype(problem, child) not in seen:
                break
        if seen is not None:
            seen.add(_phenotype(problem, child))
        children.append(child)
    results = problem.evaluate(children, state.evaluations)
    for child, res in zip(children, results, strict=True):
        _insert(state, child, res, problem if config.unique_phenotypes else None)


def _insert(state: LoopState[G], child: G, res: Evaluation, unique: Problem[G] | None = None) -> None:
    """Count the child and let it replace the worst (``unique``: refuse a repeated phenotype)."""
    fit = clean_fitness(res.fitness)
    extras = dict(res.extras) if res.extras else {}
    state.evaluations += 1
    state.since_improvement += 1
    if extras:
        _count(state, extras)
    if unique is not None and _phenotype(unique, child) in _phenotypes(unique, state.population):
        state.row_counts["count_refused_repeats"] = state.row_counts.get("count_refused_repeats", 0) + 1
        return
    worst = int(state.fitness.argmin())
    if fit >= state.fitness[worst]:
        state.population[worst] = child
        state.fitness[worst] = fit
        state.extras[worst] = extras
    if _is_better(fit, state.best_fitness):
        state.best, state.best_fitness, state.best_extras = child, fit, extras
        state.since_improvement = 0


def reseed(problem: Problem[G], config: SteadyStateConfig, state: LoopState[G], room: int) -> None:
    """Replace the worst ``reseed_fraction`` of the population (at most ``room``) by random individuals."""
    n = max(1, min(room, round(config.reseed_fraction * config.population_size)))
    order = np.argsort(state.fitness, kind="stable")  # worst first
    slots = [int(i) for i in order[:n]]
    keep = [g for i, g in enumerate(state.population) if i not in set(slots)]
    newcomers: list[G] = []
    for i in slots:
        newcomers.append(_new_random(problem, config, state.init_rng, i, keep + newcomers))
    results = problem.evaluate(newcomers, state.evaluations)
    for slot, ind, res in zip(slots, newcomers, results, strict=True):
        fit = clean_fitness(res.fitness)
        extras = dict(res.extras)
        state.population[slot] = ind
        state.fitness[slot] = fit
        state.extras[slot] = extras
        state.evaluations += 1
        _count(state, extras)
        if _is_better(fit, state.best_fitness):
            state.best, state.best_fitness, state.best_extras = ind, fit, extras
    state.since_improvement = 0
    state.reseeds += 1


def _phenotype(problem: Problem[G], individual: G) -> Any:
    if not isinstance(problem, PhenotypedProblem):
        name = type(problem).__name__
        raise TypeError(f"unique_phenotypes needs a problem with phenotype(); {name} has none")
    return problem.phenotype(individual)


def _phenotypes(problem: Problem[G], population: Sequence[G]) -> set[Any]:
    return {_phenotype(problem, g) for g in population}


def _new_random(
    problem: Problem[G], config: SteadyStateConfig, rng: np.random.Generator, index: int, others: Sequence[G]
) -> G:
    """A random individual; with ``unique_phenotypes`` redrawn while it repeats one of ``others``."""
    ind = problem.random_individual(rng, index)
    if config.unique_phenotypes:
        seen = _phenotypes(problem, others)
        for _ in range(UNIQUE_TRIES):
            if _phenotype(problem, ind) not in seen:
                break
            ind = problem.random_individual(rng, index)
    return ind


def maybe_rescore(problem: Problem[G], config: SteadyStateConfig, state: LoopState[G]) -> None:
    """At a ``log_every`` boundary, let a problem with ``rescore`` re-score the population."""
    if not isinstance(problem, RescoringProblem):
        return
    if state.evaluations % config.log_every or state.evaluations >= config.evaluations:
        return
    results = problem.rescore(list(state.population), state.fitness.copy(), state.evaluations)
    if results is None:
        return
    for i, res in enumerate(results):
        state.fitness[i] = clean_fitness(res.fitness)
        state.extras[i] = dict(res.extras)
        _count(state, state.extras[i])
    best_i = int(np.argmax(state.fitness))
    state.best = state.population[best_i]
    state.best_fitness = float(state.fitness[best_i])
    state.best_extras = dict(state.extras[best_i])


def _count(state: LoopState[G], extras: Mapping[str, Any]) -> None:
    for key, value in extras.items():
        if key.startswith("count_") and isinstance(value, (int, float)):
            state.row_counts[key] = state.row_counts.get(key, 0) + value


def emit_rows(
    state: LoopState[G],
    config: SteadyStateConfig,
    history_fn: Callable[[dict[str, Any]], None] | None,
    *,
    flush: bool,
) -> None:
    """Append one history row per ``log_every`` evaluations crossed (and one at the end)."""
    done = len(state.history)
    due = state.evaluations // config.log_every
    rows_needed = due - done + (1 if flush and state.evaluations % config.log_every else 0)
    for _ in range(max(0, rows_needed)):
        finite = state.fitness[np.isfinite(state.fitness)]
        row: dict[str, Any] = {
            "evaluations": state.evaluations,
            "generation_equivalent": state.evaluations / config.log_every,
            "best_fitness": state.best_fitness,
            "mean_fitness": float(finite.mean()) if finite.size else WORST_FITNESS,
            "population_best": float(state.fitness.max()),
            "reseeds": state.reseeds,
        }
        for key, value in state.best_extras.items():
            if not key.startswith("count_"):
                row[f"best_{key}"] = value
        for key, value in sorted(state.row_counts.items()):
            row[key] = value
        state.row_counts = {}
        state.history.append(row)
        if history_fn is not None:
            history_fn(row)
