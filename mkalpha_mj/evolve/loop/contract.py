"""The steady-state loop's contract: its settings, what it exchanges with a problem, and
the optional hooks a problem may declare (paper §3, §4, §5).

The loop itself is :mod:`mkalpha_mj.evolve.loop.steady_state`; its state and steps
:mod:`mkalpha_mj.evolve.loop.state`; checkpoints :mod:`mkalpha_mj.evolve.loop.checkpoint`.
All three import their types from here, so no module of the loop imports another
back (docs/decisions.md, "The loop's contract types").

The optional hooks are Protocols a problem satisfies by defining the methods:

* :class:`PhenotypedProblem` (``phenotype``), needed by ``unique_phenotypes``;
* :class:`RescoringProblem` (``rescore``), asked at every ``log_every`` boundary;
* :class:`StatefulProblem` (``checkpoint_state``/``restore_state``), whose state
  rides in every checkpoint.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Generic, Protocol, TypeVar, runtime_checkable

import numpy as np

__all__ = [
    "Evaluation",
    "PhenotypedProblem",
    "Problem",
    "Progress",
    "RescoringProblem",
    "RunResult",
    "StatefulProblem",
    "SteadyStateConfig",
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

    Optional hooks are the Protocols below (:class:`StatefulProblem`: the
    controller searches keep their fitness cache's journal length in each
    checkpoint, so a resumed run reports the same cache hits as an
    uninterrupted one)."""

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


@runtime_checkable
class PhenotypedProblem(Protocol):
    """A problem whose individuals have a comparable phenotype (a controller's table)."""

    def phenotype(self, individual: Any) -> Any:
        """A hashable phenotype; two individuals with equal phenotypes behave the same."""
        ...


@runtime_checkable
class RescoringProblem(Protocol):
    """A problem whose training episodes change during the run (the resampled protocol)."""

    def rescore(
        self, population: list[Any], fitness: np.ndarray, evaluations: int
    ) -> Sequence[Evaluation] | None:
        """New evaluations of the whole population at ``evaluations``, or ``None`` to keep them."""
        ...


@runtime_checkable
class StatefulProblem(Protocol):
    """A problem with state of its own to keep in each checkpoint (a fitness cache's journal)."""

    def checkpoint_state(self, directory: Path) -> Any:
        """A JSON-ready description of the problem's state, for the checkpoint in ``directory``."""
        ...

    def restore_state(self, directory: Path, state: Any) -> None:
        """Put the problem back into ``state`` (``None`` for a checkpoint without one)."""
        ...
