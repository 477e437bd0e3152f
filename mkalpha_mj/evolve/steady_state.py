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
  :data:`~mkalpha_mj.evolve.loop_state.SELECT_BLOCK` indices (one numpy call per block rather than one per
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
  bred again (new tournaments), up to
  :data:`~mkalpha_mj.evolve.loop_state.UNIQUE_TRIES` times; one still a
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
selection); the problem derives its own evaluation seeds. This module holds the
loop's settings, what it exchanges with a problem and :func:`run`; the state and
the steps that change it are :mod:`mkalpha_mj.evolve.loop_state`. Checkpoints
hold the whole state, generator states included, so a resumed run continues
exactly as an uninterrupted one (:mod:`mkalpha_mj.evolve.loop_checkpoint`);
their file format and digests are :mod:`mkalpha_mj.evolve.checkpoints`.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Generic, Protocol, TypeVar

import numpy as np

from mkalpha_mj.evolve.checkpoints import CHECKPOINT_FILE, CheckpointError
from mkalpha_mj.evolve.loop_checkpoint import load_checkpoint, maybe_checkpoint, run_digest
from mkalpha_mj.evolve.loop_state import (
    WORST_FITNESS,
    breed_batch,
    emit_rows,
    initial_state,
    maybe_rescore,
    reseed,
)

__all__ = [
    "Evaluation",
    "Problem",
    "Progress",
    "RunResult",
    "SteadyStateConfig",
    "run",
]

G = TypeVar("G")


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
    digest = run_digest(config, seed, fingerprint)
    ckpt_path = Path(checkpoint_dir) / CHECKPOINT_FILE if checkpoint_dir is not None else None
    resumed_from: int | None = None
    if resume:
        if ckpt_path is None:
            raise CheckpointError("resume needs a checkpoint directory")
        state = load_checkpoint(ckpt_path, problem, digest, config)
        resumed_from = state.evaluations
    else:
        state = initial_state(problem, config, seed)
        emit_rows(state, config, history_fn, flush=False)
        maybe_rescore(problem, config, state)
        maybe_checkpoint(state, config, ckpt_path, digest, problem, force=False, last=0)

    last_ckpt = state.evaluations
    while state.evaluations < config.evaluations:
        # batches never cross a history row, so every row sits on a multiple of log_every
        room = min(
            config.evaluations - state.evaluations,
            config.log_every - state.evaluations % config.log_every,
        )
        if config.reseed_after is not None and state.since_improvement >= config.reseed_after:
            reseed(problem, config, state, room)
        else:
            breed_batch(problem, config, state, min(config.batch_size, room))
        finished = state.evaluations >= config.evaluations
        if finished or state.evaluations // config.log_every > len(state.history):
            emit_rows(state, config, history_fn, flush=finished)
            maybe_rescore(problem, config, state)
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
        if ckpt_path is not None and maybe_checkpoint(
            state, config, ckpt_path, digest, problem, force=False, last=last_ckpt
        ):
            last_ckpt = state.evaluations
    maybe_checkpoint(state, config, ckpt_path, digest, problem, force=True, last=last_ckpt)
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
