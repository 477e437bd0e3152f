"""The GP and hybrid-NN controller searches as problems of the steady-state loop (paper §4, §5).

Both searches score an individual the same way (§4): compile it to its
percept table, run the 10 fitness episodes of the run (600 decisions each, in
the training maze with moving obstacles and the noise model on) through the
fast engine, and average the episodes' weighted fitness (area covered up,
collisions down; :class:`mkalpha_mj.world.config.TaskConfig` holds the weights).
Only the representation and the variation differ: equation trees with
subtree crossover and point/subtree mutation (§4), or a float weight array
with arithmetic/uniform crossover and swap/Gaussian mutation (§5). Population,
probabilities and tournament are the same (Table 3), so the comparison is fair.

Training protocols (docs/decisions.md D12.2; :class:`Resampling`):

* ``paper`` (the default): every individual of a run is scored on the same 10
  episodes (``seeds``), drawn once: a deterministic landscape the fitness cache
  serves exactly, and the one the committed results were made with;
* ``resampled``: every generation equivalent (GE, ``epoch_size`` evaluations)
  draws fresh training episodes, ``episode_seeds(root, "resampled", GE, runs)``;
  at each GE boundary the loop asks :meth:`ControllerProblem.rescore`, which
  first scores the population's ``validate_top`` fittest on a fixed held-out
  validation set (``episode_seeds(root, "validation", 0, validation_runs)``),
  keeping the best on validation ever seen (the *champion*, the run's reported
  best), and then re-scores the whole population on the new GE's episodes, so
  children and members compete on the same episodes. Validation and re-scoring
  are not counted in the evaluation budget; both are logged. Test episodes
  (purpose ``evaluate``) are never used.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from mkalpha_mj.controllers import gp, neural
from mkalpha_mj.evaluate.evaluator import Evaluator
from mkalpha_mj.evolve.loop.contract import Evaluation
from mkalpha_mj.world.seeding import episode_seeds

__all__ = ["ControllerProblem", "GPProblem", "NNProblem", "Resampling"]


@dataclass(frozen=True)
class Resampling:
    """The ``resampled`` training protocol's settings (see the module docstring).

    Attributes:
        root: The run's root seed.
        runs: Training episodes per evaluation.
        epoch_size: Evaluations per generation equivalent (50).
        validation_runs: Episodes of the held-out validation set.
        validate_top: Population members scored on validation at each GE boundary.
    """

    root: int
    runs: int
    epoch_size: int = 50
    validation_runs: int = 10
    validate_top: int = 5

    def training_seeds(self, epoch: int) -> tuple[int, ...]:
        """The training episodes of generation equivalent ``epoch``."""
        return episode_seeds(self.root, "resampled", epoch, self.runs)

    def validation_seeds(self) -> tuple[int, ...]:
        """The fixed held-out validation episodes."""
        return episode_seeds(self.root, "validation", 0, self.validation_runs)


class ControllerProblem:
    """What the GP and NN searches share: evaluation through the fast engine.

    Args:
        evaluator: Runs the episodes (with the fitness cache).
        seeds: The training episodes of the ``paper`` protocol.
        n_sensors: Sensors of the layout.
        resampling: The ``resampled`` protocol's settings; ``None`` is ``paper``.
    """

    def __init__(
        self,
        evaluator: Evaluator,
        seeds: Sequence[int],
        n_sensors: int,
        resampling: Resampling | None = None,
    ) -> None:
        self.evaluator = evaluator
        self.seeds = tuple(seeds)
        self.n_sensors = n_sensors
        self.resampling = resampling
        self.champion: Any = None
        self.champion_validation = -np.inf
        self.champion_training = -np.inf
        self.validation_log: list[dict[str, Any]] = []
        self._phenotypes: dict[Any, tuple[int, ...]] = {}

    def table(self, individual: Any) -> tuple[int, ...]:
        """The individual's percept table."""
        raise NotImplementedError

    def phenotype(self, individual: Any) -> tuple[int, ...]:
        """What two individuals must not share under ``unique_phenotypes``: the table (memoised)."""
        key = individual.tobytes() if isinstance(individual, np.ndarray) else individual
        table = self._phenotypes.get(key)
        if table is None:
            if len(self._phenotypes) >= 100_000:
                self._phenotypes.clear()
            table = self._phenotypes[key] = self.table(individual)
        return table

    def encode(self, individual: Any) -> Any:
        """A JSON-ready form of an individual."""
        raise NotImplementedError

    def decode(self, data: Any) -> Any:
        """The inverse of :meth:`encode`."""
        raise NotImplementedError

    def training_seeds(self, first_index: int) -> tuple[int, ...]:
        """The training episodes of the evaluation numbered ``first_index``."""
        if self.resampling is None:
            return self.seeds
        return self.resampling.training_seeds(first_index // self.resampling.epoch_size)

    def validate(self, population: Sequence[Any], fitness: np.ndarray, evaluations: int) -> None:
        """Score the ``validate_top`` fittest on the validation set; keep the best ever (``resampled``)."""
        if self.resampling is None:
            return
        order = np.argsort(-np.asarray(fitness, dtype=float), kind="stable")[: self.resampling.validate_top]
        members = [population[int(i)] for i in order]
        scored = self.evaluator.fitness([self.table(m) for m in members], self.resampling.validation_seeds())
        for i, member, (fit, _episodes) in zip(order, members, scored, strict=True):
            if fit > self.champion_validation:
                self.champion = member
                self.champion_validation = float(fit)
                self.champion_training = float(fitness[int(i)])
        self.validation_log.append(
            {
                "evaluations": int(evaluations),
                "validation_fitness": self.champion_validation,
                "count_validated": len(members),
            }
        )

    def rescore(
        self, population: Sequence[Any], fitness: np.ndarray, evaluations: int
    ) -> list[Evaluation] | None:
        """At a GE boundary (``resampled``): validate, then score everyone on the new GE's episodes."""
        if self.resampling is None:
            return None
        self.validate(population, fitness, evaluations)
        return [
            Evaluation(e.fitness, {**e.extras, "count_rescored": 1})
            for e in self.evaluate(population, evaluations)
        ]

    JOURNAL = "cache.jsonl"

    def start_journal(self, directory: Path) -> None:
        """Journal the fitness cache into ``directory`` from scratch (a new run)."""
        if self.evaluator.cache is not None:
            self.evaluator.cache.attach_journal(directory / self.JOURNAL, keep_lines=0)

    def checkpoint_state(self, directory: Path) -> dict[str, Any]:
        """What the checkpoint keeps of the problem: the cache journal's length (and,
        ``resampled``, the champion and the validation log)."""
        cache = self.evaluator.cache
        state: dict[str, Any] = {"cache_lines": cache.journal_lines() if cache is not None else 0}
        if self.resampling is not None:
            state["champion"] = None if self.champion is None else self.encode(self.champion)
            state["champion_validation"] = float(self.champion_validation)
            state["champion_training"] = float(self.champion_training)
            state["validation_log"] = self.validation_log
        return state

    def restore_state(self, directory: Path, state: Any) -> None:
        """Rebuild the fitness cache from its journal, as it was at the checkpoint."""
        cache = self.evaluator.cache
        if cache is not None:
            lines = state.get("cache_lines", 0) if isinstance(state, dict) else 0
            cache.attach_journal(directory / self.JOURNAL, keep_lines=lines, n_percepts=2**self.n_sensors)
        if self.resampling is not None and isinstance(state, dict) and "validation_log" in state:
            self.champion = None if state["champion"] is None else self.decode(state["champion"])
            self.champion_validation = float(state["champion_validation"])
            self.champion_training = float(state["champion_training"])
            self.validation_log = [dict(r) for r in state["validation_log"]]

    def evaluate(self, individuals: Sequence[Any], first_index: int) -> list[Evaluation]:
        """Mean episode fitness over the run's seeds, with area, collisions and cache use."""
        tables = [self.table(ind) for ind in individuals]
        scored = self.evaluator.fitness(tables, self.training_seeds(first_index))
        out = []
        for (fit, episodes), cached in zip(scored, self.evaluator.last_cached, strict=True):
            out.append(
                Evaluation(
                    fit,
                    {
                        "area_covered": float(np.mean([e.area_cells for e in episodes])),
                        "collisions": float(np.mean([e.collisions for e in episodes])),
                        "count_episodes": len(episodes),
                        "count_cache_hits": cached,
                        "count_failed": sum(1 for e in episodes if e.failed),
                    },
                )
            )
        return out


class GPProblem(ControllerProblem):
    """Equation trees (§4, Table 3)."""

    def __init__(
        self,
        config: gp.GPConfig,
        evaluator: Evaluator,
        seeds: Sequence[int],
        n_sensors: int,
        resampling: Resampling | None = None,
    ) -> None:
        super().__init__(evaluator, seeds, n_sensors, resampling)
        self.config = config

    def table(self, individual: gp.Tree) -> tuple[int, ...]:
        return gp.table(individual, self.n_sensors)

    def random_individual(self, rng: np.random.Generator, index: int) -> gp.Tree:
        return gp.random_individual(rng, self.config, self.n_sensors, index)

    def breed(
        self,
        parents: Sequence[gp.Tree],
        parent_fitness: Sequence[float],
        fitness: np.ndarray,
        rng: np.random.Generator,
    ) -> gp.Tree:
        return gp.breed(parents, parent_fitness, fitness, rng, self.config, self.n_sensors)

    def encode(self, individual: gp.Tree) -> str:
        return gp.encode(individual)

    def decode(self, data: Any) -> gp.Tree:
        return gp.decode(data, self.n_sensors, max_function_nodes=self.config.max_function_nodes)


class NNProblem(ControllerProblem):
    """Weight arrays of the 4-20-4 network (§5)."""

    def __init__(
        self,
        config: neural.NNConfig,
        evaluator: Evaluator,
        seeds: Sequence[int],
        n_sensors: int,
        resampling: Resampling | None = None,
    ) -> None:
        super().__init__(evaluator, seeds, n_sensors, resampling)
        self.config = config

    def table(self, individual: np.ndarray) -> tuple[int, ...]:
        return neural.table(individual, self.n_sensors, self.config.hidden)

    def random_individual(self, rng: np.random.Generator, index: int) -> np.ndarray:
        return neural.random_weights(rng, self.n_sensors, self.config)

    def breed(
        self,
        parents: Sequence[np.ndarray],
        parent_fitness: Sequence[float],
        fitness: np.ndarray,
        rng: np.random.Generator,
    ) -> np.ndarray:
        return neural.breed(parents, rng, self.config)

    def encode(self, individual: np.ndarray) -> list[float]:
        return [float(x) for x in individual]

    def decode(self, data: Any) -> np.ndarray:
        return neural.validate_weights(data, self.n_sensors, self.config.hidden)
