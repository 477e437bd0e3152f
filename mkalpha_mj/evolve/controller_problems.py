"""The GP and hybrid-NN controller searches as problems of the steady-state loop (paper §4, §5).

Both searches score an individual the same way (§4): compile it to its
percept table, run the 10 fitness episodes of the run (600 decisions each, in
the training maze with moving obstacles and the noise model on) through the
fast engine, and average the episodes' weighted fitness (area covered up,
collisions down; :class:`mkalpha_mj.episode.TaskConfig` holds the weights).
Only the representation and the variation differ: equation trees with
subtree crossover and point/subtree mutation (§4), or a float weight array
with arithmetic/uniform crossover and swap/Gaussian mutation (§5). Population,
probabilities and tournament are the same (Table 3), so the comparison is fair.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from mkalpha_mj.controllers import gp, neural
from mkalpha_mj.evolve.steady_state import Evaluation
from mkalpha_mj.rollout import Evaluator

__all__ = ["ControllerProblem", "GPProblem", "NNProblem"]


class ControllerProblem:
    """What the GP and NN searches share: evaluation through the fast engine."""

    def __init__(self, evaluator: Evaluator, seeds: Sequence[int], n_sensors: int) -> None:
        self.evaluator = evaluator
        self.seeds = tuple(seeds)
        self.n_sensors = n_sensors

    def table(self, individual: Any) -> tuple[int, ...]:
        """The individual's percept table."""
        raise NotImplementedError

    JOURNAL = "cache.jsonl"

    def start_journal(self, directory: Path) -> None:
        """Journal the fitness cache into ``directory`` from scratch (a new run)."""
        if self.evaluator.cache is not None:
            self.evaluator.cache.attach_journal(directory / self.JOURNAL, keep_lines=0)

    def checkpoint_state(self, directory: Path) -> dict[str, Any]:
        """What the checkpoint keeps of the problem: the cache journal's length."""
        cache = self.evaluator.cache
        return {"cache_lines": cache.journal_lines() if cache is not None else 0}

    def restore_state(self, directory: Path, state: Any) -> None:
        """Rebuild the fitness cache from its journal, as it was at the checkpoint."""
        cache = self.evaluator.cache
        if cache is not None:
            lines = state.get("cache_lines", 0) if isinstance(state, dict) else 0
            cache.attach_journal(directory / self.JOURNAL, keep_lines=lines, n_percepts=2**self.n_sensors)

    def evaluate(self, individuals: Sequence[Any], first_index: int) -> list[Evaluation]:
        """Mean episode fitness over the run's seeds, with area, collisions and cache use."""
        tables = [self.table(ind) for ind in individuals]
        scored = self.evaluator.fitness(tables, self.seeds)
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
        self, config: gp.GPConfig, evaluator: Evaluator, seeds: Sequence[int], n_sensors: int
    ) -> None:
        super().__init__(evaluator, seeds, n_sensors)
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
        self, config: neural.NNConfig, evaluator: Evaluator, seeds: Sequence[int], n_sensors: int
    ) -> None:
        super().__init__(evaluator, seeds, n_sensors)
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
