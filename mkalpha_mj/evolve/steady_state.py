"""The one steady-state evolutionary loop of the project (paper §3, §4, §5).

All three evolutionary searches of the paper are steady state: parents are
chosen by tournament, a child is bred, and the worst individual leaves the
population (Table 1 for the sensor GA, Table 3 for the GP and the hybrid
neural network). This module implements that loop once; a *problem* object
supplies what differs (how to make a random individual, how to breed, how to
evaluate a batch, how to encode an individual as JSON for checkpoints).

Details the paper leaves open, and what this loop does:

* **Replacement.** "The generated child was added to the population and then
  the individual with the worst fitness was removed" (§4): a child enters when
  its fitness is at least the current worst (ties admit the newcomer), and
  then the worst leaves. A child worse than everyone is discarded.
* **Tournament.** ``tournament_size`` contestants drawn uniformly *with*
  replacement; the fittest wins, ties go to the contestant drawn first.
  Contestants come from their own random stream, drawn in fixed blocks of
  ``SELECT_BLOCK`` indices (one numpy call per block rather than one per
  tournament: the loop's main cost for cheap problems such as the sensor GA);
  the block size is a constant, so results never depend on it changing.
* **Batches.** ``batch_size`` children are bred from the same population
  before any of them is inserted, so that a batch can be evaluated in
  parallel. ``batch_size=1`` is the textbook loop. The batch size is a config
  value, never the worker count, so results do not depend on the hardware.
* **Reseeding** (§4, "random seeding was done if no improvement in fitness was
  seen for a long time"): after ``reseed_after`` evaluations without a new best,
  the worst ``reseed_fraction`` of the population is replaced by random
  individuals. Reseeded individuals count against the budget.
* **Budget.** Evaluations are counted, including the initial population and
  reseeds; the run stops at exactly ``evaluations``.
* **Unique phenotypes** (off in the paper's configuration; issue 13): with
  ``unique_phenotypes`` the problem's ``phenotype(individual)`` (a controller's
  table) must differ from every member's: a bred child that repeats one is
  bred again (new tournaments), up to ``UNIQUE_TRIES`` times; one still a
  repeat is evaluated (it counts) but refused entry. Random individuals
  (initial population, reseeds) are redrawn up to ``UNIQUE_TRIES`` times and
  then accepted, so the population stays full.
* **Re-scoring** (a problem hook, for training episodes that change every
  generation equivalent, issue 13): a problem with a ``rescore(population,
  fitness, evaluations)`` method is asked at every ``log_every`` boundary; when
  it answers evaluations (not ``None``) they replace the stored fitnesses, and
  the best becomes the population's best on them. Re-scores do not count
  against the budget (the problem logs them with ``count_`` extras).

Randomness comes from one root seed split with :class:`numpy.random.SeedSequence`
into independent streams (initialisation and reseeding, breeding, tournament
selection); the problem derives its own evaluation seeds. Checkpoints hold
the whole state, generator states included, so a resumed run continues exactly
as an uninterrupted one; their file format and digests are
:mod:`mkalpha_mj.evolve.checkpoints`.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Generic, Protocol, TypeVar

import numpy as np

from mkalpha_mj.evolve.checkpoints import (
    CHECKPOINT_FILE,
    CHECKPOINT_FORMAT,
    DECODE_ERRORS,
    CheckpointError,
    count_field,
    fingerprint_digest,
    fitness_value,
    json_float,
    read_checkpoint,
    write_checkpoint,
)
from mkalpha_mj.safe_io import short
from mkalpha_mj.seeding import split_streams

__all__ = [
    "Evaluation",
    "Problem",
    "Progress",
    "RunResult",
    "SteadyStateConfig",
    "run",
]

G = TypeVar("G")

WORST_FITNESS = -math.inf
SELECT_BLOCK = 4096
"""Tournament contestants drawn per numpy call (a constant: results depend on it)."""
UNIQUE_TRIES = 20
"""Re-breeds (or redraws) of an individual whose phenotype repeats a member's (``unique_phenotypes``)."""


@dataclass(frozen=True)
class SteadyStateConfig:
    """Settings of the steady-state loop.

    Attributes:
        population_size: Individuals kept (200 for the sensor GA, 50 for GP and NN).
        tournament_size: Contestants per tournament (3 for the GA; 5-10% of 50 for GP/NN).
        evaluations: Budget of fitness evaluations, initial population included.
        batch_size: Children bred from one population state before insertion.
        reseed_after: Evaluations without a new best before reseeding; ``None`` never reseeds.
        reseed_fraction: Share of the population (the worst) replaced on reseeding.
        log_every: Evaluations per history row (50 = one generation equivalent).
        checkpoint_every: Evaluations between checkpoints; ``None`` disables them.
        n_parents: Parents drawn per child (each by its own tournament).
        unique_phenotypes: Refuse individuals whose ``problem.phenotype`` repeats a
            member's (see the module docstring); off in the paper's configuration.
    """

    population_size: int
    tournament_size: int
    evaluations: int
    batch_size: int = 1
    reseed_after: int | None = None
    reseed_fraction: float = 0.5
    log_every: int = 50
    checkpoint_every: int | None = None
    n_parents: int = 2
    unique_phenotypes: bool = False

    def __post_init__(self) -> None:
        if self.population_size < 2:
            raise ValueError(f"population_size must be at least 2, got {self.population_size}")
        if not 1 <= self.tournament_size <= self.population_size:
            raise ValueError(
                f"tournament_size must be in 1..population_size={self.population_size}, "
                f"got {self.tournament_size}"
            )
        if self.evaluations < self.population_size:
            raise ValueError(
                f"budget of {self.evaluations} evaluations is smaller than the population "
                f"({self.population_size})"
            )
        if self.batch_size < 1:
            raise ValueError(f"batch_size must be at least 1, got {self.batch_size}")
        if self.reseed_after is not None and self.reseed_after < 1:
            raise ValueError(f"reseed_after must be positive or None, got {self.reseed_after}")
        if not 0.0 < self.reseed_fraction < 1.0:
            raise ValueError(f"reseed_fraction must be in (0, 1), got {self.reseed_fraction}")
        if self.log_every < 1:
            raise ValueError(f"log_every must be at least 1, got {self.log_every}")
        if self.checkpoint_every is not None and self.checkpoint_every < 1:
            raise ValueError(f"checkpoint_every must be positive or None, got {self.checkpoint_every}")
        if self.n_parents < 1:
            raise ValueError(f"n_parents must be at least 1, got {self.n_parents}")


@dataclass(frozen=True)
class Evaluation:
    """The fitness of one individual and whatever the problem wants to log with it.

    ``extras`` must be JSON-ready scalars (for example ``area_covered``,
    ``collisions``, ``cache_hit``); the loop logs the best individual's extras
    in each history row and sums numeric extras whose name starts with
    ``count_`` over the evaluations of a row.
    """

    fitness: float
    extras: Mapping[str, float | int | str] = field(default_factory=dict)


class Problem(Protocol[G]):
    """What a search supplies to the loop. Every method must be deterministic
    given its generator; none may change its inputs.

    A problem may also define ``checkpoint_state(dir) -> JSON`` and
    ``restore_state(dir, JSON)``: the loop stores the first's answer in each
    checkpoint and hands it back on resume (the controller searches keep their
    fitness cache's journal length there, so a resumed run reports the same
    cache hits as an uninterrupted one)."""

    def random_individual(self, rng: np.random.Generator, index: int) -> G:
        """A new random individual; ``index`` is its place in the initial population."""
        ...

    def breed(
        self,
        parents: Sequence[G],
        parent_fitness: Sequence[float],
        fitness: np.ndarray,
        rng: np.random.Generator,
    ) -> G:
        """One child from ``parents`` (crossover and mutation); ``fitness`` is the population's."""
        ...

    def evaluate(self, individuals: Sequence[G], first_index: int) -> Sequence[Evaluation]:
        """Fitness of a batch; ``first_index`` is the global evaluation number of the first."""
        ...

    def encode(self, individual: G) -> Any:
        """A JSON-ready form of an individual (for checkpoints and results)."""
        ...

    def decode(self, data: Any) -> G:
        """The inverse of :meth:`encode`."""
        ...


@dataclass(frozen=True)
class Progress:
    """What the loop reports to ``progress_fn`` after each batch."""

    evaluations: int
    budget: int
    best_fitness: float
    mean_fitness: float


@dataclass
class RunResult(Generic[G]):
    """The outcome of :func:`run`."""

    best: G
    best_fitness: float
    best_extras: dict[str, Any]
    population: list[G]
    fitness: np.ndarray
    history: list[dict[str, Any]]
    evaluations: int
    reseeds: int
    resumed_from: int | None = None


# --------------------------------------------------------------------------- state
@dataclass
class _State(Generic[G]):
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
    contestants: _Contestants


class _Contestants:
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
    def from_json(cls, data: Mapping[str, Any], population_size: int) -> _Contestants:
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


def _clean_fitness(value: float) -> float:
    """NaN (a failed evaluation) counts as the worst possible fitness."""
    value = float(value)
    return WORST_FITNESS if math.isnan(value) else value


def run(
    problem: Problem[G],
    config: SteadyStateConfig,
    seed: int,
    *,
    checkpoint_dir: str | os.PathLike[str] | None = None,
    resume: bool = False,
    fingerprint: Mapping[str, Any] | None = None,
    progress_fn: Callable[[Progress], None] | None = None,
    history_fn: Callable[[dict[str, Any]], None] | None = None,
) -> RunResult[G]:
    """Run the steady-state loop to its evaluation budget.

    Args:
        problem: The search's individuals, variation and fitness.
        config: Loop settings.
        seed: The run's root seed.
        checkpoint_dir: Where checkpoints go (atomic writes every
            ``config.checkpoint_every`` evaluations and at the end).
        resume: Continue from the checkpoint in ``checkpoint_dir``.
        fingerprint: JSON-ready description of everything that defines the run
            (config, problem settings); a checkpoint made under another
            fingerprint is refused.
        progress_fn: Called after every batch.
        history_fn: Called with each new history row.

    Returns:
        The best individual, the final population and the history rows.

    Raises:
        CheckpointError: When resuming from a missing, corrupt or foreign checkpoint.
    """
    digest = _fingerprint_digest(config, seed, fingerprint)
    ckpt_path = Path(checkpoint_dir) / CHECKPOINT_FILE if checkpoint_dir is not None else None
    resumed_from: int | None = None
    if resume:
        if ckpt_path is None:
            raise CheckpointError("resume needs a checkpoint directory")
        state = _load_checkpoint(ckpt_path, problem, digest, config)
        resumed_from = state.evaluations
    else:
        state = _initial_state(problem, config, seed)
        _emit_rows(state, config, history_fn, flush=False)
        _maybe_rescore(problem, config, state)
        _maybe_checkpoint(state, config, ckpt_path, digest, problem, force=False, last=0)

    last_ckpt = state.evaluations
    while state.evaluations < config.evaluations:
        # batches never cross a history row, so every row sits on a multiple of log_every
        room = min(
            config.evaluations - state.evaluations,
            config.log_every - state.evaluations % config.log_every,
        )
        if config.reseed_after is not None and state.since_improvement >= config.reseed_after:
            _reseed(problem, config, state, room)
        else:
            _breed_batch(problem, config, state, min(config.batch_size, room))
        finished = state.evaluations >= config.evaluations
        if finished or state.evaluations // config.log_every > len(state.history):
            _emit_rows(state, config, history_fn, flush=finished)
            _maybe_rescore(problem, config, state)
        if progress_fn is not None:
            finite = state.fitness[np.isfinite(state.fitness)]
            progress_fn(
                Progress(
                    evaluations=state.evaluations,
                    budget=config.evaluations,
                    best_fitness=state.best_fitness,
                    mean_fitness=float(finite.mean()) if finite.size else WORST_FITNESS,
                )
            )
        if ckpt_path is not None and _maybe_checkpoint(
            state, config, ckpt_path, digest, problem, force=False, last=last_ckpt
        ):
            last_ckpt = state.evaluations
    _maybe_checkpoint(state, config, ckpt_path, digest, problem, force=True, last=last_ckpt)
    return RunResult(
        best=state.best,
        best_fitness=state.best_fitness,
        best_extras=dict(state.best_extras),
        population=list(state.population),
        fitness=state.fitness.copy(),
        history=[dict(r) for r in state.history],
        evaluations=state.evaluations,
        reseeds=state.reseeds,
        resumed_from=resumed_from,
    )


def _initial_state(problem: Problem[G], config: SteadyStateConfig, seed: int) -> _State[G]:
    init_rng, breed_rng, select_rng = split_streams(seed, 3)
    population: list[G] = []
    for i in range(config.population_size):
        population.append(_new_random(problem, config, init_rng, i, population))
    results = problem.evaluate(population, 0)
    fitness = np.array([_clean_fitness(r.fitness) for r in results], dtype=float)
    extras = [dict(r.extras) for r in results]
    best_i = int(np.argmax(fitness))
    state = _State(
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
        contestants=_Contestants(select_rng, config.population_size),
    )
    for r in extras:
        _count(state, r)
    return state


def _breed_batch(problem: Problem[G], config: SteadyStateConfig, state: _State[G], k: int) -> None:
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


def _insert(state: _State[G], child: G, res: Evaluation, unique: Problem[G] | None = None) -> None:
    """Count the child and let it replace the worst (``unique``: refuse a repeated phenotype)."""
    fit = _clean_fitness(res.fitness)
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


def _reseed(problem: Problem[G], config: SteadyStateConfig, state: _State[G], room: int) -> None:
    n = max(1, min(room, round(config.reseed_fraction * config.population_size)))
    order = np.argsort(state.fitness, kind="stable")  # worst first
    slots = [int(i) for i in order[:n]]
    keep = [g for i, g in enumerate(state.population) if i not in set(slots)]
    newcomers: list[G] = []
    for i in slots:
        newcomers.append(_new_random(problem, config, state.init_rng, i, keep + newcomers))
    results = problem.evaluate(newcomers, state.evaluations)
    for slot, ind, res in zip(slots, newcomers, results, strict=True):
        fit = _clean_fitness(res.fitness)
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
    return problem.phenotype(individual)  # type: ignore[attr-defined]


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


def _maybe_rescore(problem: Problem[G], config: SteadyStateConfig, state: _State[G]) -> None:
    """At a ``log_every`` boundary, let a problem with ``rescore`` re-score the population."""
    rescore = getattr(problem, "rescore", None)
    if rescore is None or state.evaluations % config.log_every or state.evaluations >= config.evaluations:
        return
    results = rescore(list(state.population), state.fitness.copy(), state.evaluations)
    if results is None:
        return
    for i, res in enumerate(results):
        state.fitness[i] = _clean_fitness(res.fitness)
        state.extras[i] = dict(res.extras)
        _count(state, state.extras[i])
    best_i = int(np.argmax(state.fitness))
    state.best = state.population[best_i]
    state.best_fitness = float(state.fitness[best_i])
    state.best_extras = dict(state.extras[best_i])


def _count(state: _State[G], extras: Mapping[str, Any]) -> None:
    for key, value in extras.items():
        if key.startswith("count_") and isinstance(value, (int, float)):
            state.row_counts[key] = state.row_counts.get(key, 0) + value


def _emit_rows(
    state: _State[G],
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


# ---------------------------------------------------------------------- checkpoints
def _fingerprint_digest(config: SteadyStateConfig, seed: int, fingerprint: Mapping[str, Any] | None) -> str:
    loop = asdict(config)
    # checkpoint_every does not change results, so a run may resume with another value
    loop.pop("checkpoint_every", None)
    if not loop.get("unique_phenotypes"):  # a setting added later: absent = off, old digests hold
        loop.pop("unique_phenotypes", None)
    return fingerprint_digest({"loop": loop, "seed": int(seed), "problem": fingerprint or {}})


def _maybe_checkpoint(
    state: _State[G],
    config: SteadyStateConfig,
    path: Path | None,
    digest: str,
    problem: Problem[G],
    *,
    force: bool,
    last: int,
) -> bool:
    """Write a checkpoint when one is due (or ``force``); say whether one was written."""
    if path is None:
        return False
    every = config.checkpoint_every
    if not force and (every is None or state.evaluations // every <= last // every):
        return False
    _write_checkpoint(path, state, digest, problem)
    return True


def _write_checkpoint(path: Path, state: _State[G], digest: str, problem: Problem[G]) -> None:
    payload: dict[str, Any] = {
        "format": CHECKPOINT_FORMAT,
        "fingerprint": digest,
        "evaluations": state.evaluations,
        "population": [problem.encode(g) for g in state.population],
        "fitness": [json_float(float(f)) for f in state.fitness],
        "extras": state.extras,
        "best": problem.encode(state.best),
        "best_fitness": json_float(state.best_fitness),
        "best_extras": state.best_extras,
        "since_improvement": state.since_improvement,
        "reseeds": state.reseeds,
        "history": state.history,
        "row_counts": state.row_counts,
        "init_rng": state.init_rng.bit_generator.state,
        "breed_rng": state.breed_rng.bit_generator.state,
        "select": state.contestants.to_json(),
    }
    saver = getattr(problem, "checkpoint_state", None)
    if saver is not None:  # e.g. the fitness cache's journal length
        payload["problem_state"] = saver(path.parent)
    write_checkpoint(path, payload)


def _load_checkpoint(
    path: Path, problem: Problem[G], digest: str, config: SteadyStateConfig | None = None
) -> _State[G]:
    """Read and validate a checkpoint as strictly as fresh input: its format, the run's
    fingerprint, the content digest, then every count and length against ``config``.
    The problem's own state (the fitness cache's journal) is restored last, once all
    else is known good, so a refused checkpoint changes no file."""
    payload = read_checkpoint(path, digest)
    try:
        n = config.population_size if config is not None else len(payload["population"])
        budget = config.evaluations if config is not None else 2**62
        evaluations = count_field(payload, "evaluations", n, budget)
        since_improvement = count_field(payload, "since_improvement", 0, evaluations)
        reseeds = count_field(payload, "reseeds", 0, evaluations)
        for key in ("population", "fitness", "extras", "history"):
            if not isinstance(payload[key], list):
                raise ValueError(f"{key} is not a list")
        if not len(payload["population"]) == len(payload["fitness"]) == len(payload["extras"]) == n:
            raise ValueError(f"population, fitness and extras must each hold {n} entries")
        if config is not None and len(payload["history"]) > evaluations // config.log_every + 1:
            raise ValueError(f"{len(payload['history'])} history rows for {evaluations} evaluations")
        init_rng = np.random.default_rng()
        init_rng.bit_generator.state = payload["init_rng"]
        breed_rng = np.random.default_rng()
        breed_rng.bit_generator.state = payload["breed_rng"]
        population = [problem.decode(g) for g in payload["population"]]
        fitness = np.array([fitness_value(f, "fitness") for f in payload["fitness"]], dtype=float)
        best_fitness = fitness_value(payload["best_fitness"], "best_fitness")
        if best_fitness < float(fitness.max()):
            raise ValueError(f"best_fitness {best_fitness!r} is below the population's best")
        contestants = _Contestants.from_json(payload["select"], len(population))
        state = _State(
            population=population,
            fitness=fitness,
            extras=[dict(e) for e in payload["extras"]],
            evaluations=evaluations,
            best=problem.decode(payload["best"]),
            best_fitness=best_fitness,
            best_extras=dict(payload["best_extras"]),
            since_improvement=since_improvement,
            reseeds=reseeds,
            history=[dict(r) for r in payload["history"]],
            row_counts=dict(payload["row_counts"]),
            init_rng=init_rng,
            breed_rng=breed_rng,
            contestants=contestants,
        )
    except DECODE_ERRORS as exc:  # whatever the decoders raise on hostile data
        raise CheckpointError(f"checkpoint {path} is corrupt: {short(str(exc), 160)}") from None
    loader = getattr(problem, "restore_state", None)
    if loader is not None:
        try:
            loader(path.parent, payload.get("problem_state"))
        except DECODE_ERRORS as exc:  # the journal names itself and its bad line
            raise CheckpointError(str(exc)) from None
    return state
