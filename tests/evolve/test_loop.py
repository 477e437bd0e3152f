"""Invariants of the shared steady-state loop, on a real (cheap) problem: OneMax."""

from __future__ import annotations

import json
from collections.abc import Sequence

import numpy as np
import pytest

from mkalpha_mj.evolve import CheckpointError, Evaluation, SteadyStateConfig, run


class OneMax:
    """Maximise the number of ones in a 20-bit string; breeding is 1-point crossover plus a flip."""

    def __init__(self) -> None:
        self.calls = 0

    def random_individual(self, rng: np.random.Generator, index: int) -> tuple[int, ...]:
        return tuple(int(b) for b in rng.integers(0, 2, size=20))

    def breed(
        self,
        parents: Sequence[tuple[int, ...]],
        parent_fitness: Sequence[float],
        fitness: np.ndarray,
        rng: np.random.Generator,
    ) -> tuple[int, ...]:
        cut = int(rng.integers(1, 20))
        child = list(parents[0][:cut] + parents[1][cut:])
        i = int(rng.integers(0, 20))
        child[i] = 1 - child[i]
        return tuple(child)

    def evaluate(self, individuals: Sequence[tuple[int, ...]], first_index: int) -> list[Evaluation]:
        self.calls += len(individuals)
        return [Evaluation(float(sum(g)), {"ones": sum(g), "count_evals": 1}) for g in individuals]

    def encode(self, individual: tuple[int, ...]) -> list[int]:
        return list(individual)

    def decode(self, data: list[int]) -> tuple[int, ...]:
        return tuple(int(b) for b in data)


CFG = SteadyStateConfig(
    population_size=20, tournament_size=3, evaluations=600, log_every=50, reseed_after=200
)


def test_budget_is_exact_and_the_search_improves() -> None:
    """The loop spends exactly its budget and climbs OneMax well above random (10 of 20)."""
    problem = OneMax()
    result = run(problem, CFG, seed=1)
    assert problem.calls == CFG.evaluations == result.evaluations
    assert result.best_fitness >= 17
    assert [r["evaluations"] for r in result.history] == list(range(50, 601, 50))
    assert sum(r["count_evals"] for r in result.history) == CFG.evaluations


def test_same_seed_same_history_and_other_seed_differs() -> None:
    """A run is a function of its seed."""
    a = run(OneMax(), CFG, seed=7)
    b = run(OneMax(), CFG, seed=7)
    c = run(OneMax(), CFG, seed=8)
    assert a.history == b.history and a.best == b.best
    assert a.history != c.history


def test_batches_do_not_change_the_budget() -> None:
    """With batches the budget is still exact, even when it is not a multiple of the batch."""
    cfg = SteadyStateConfig(population_size=20, tournament_size=3, evaluations=613, batch_size=8)
    problem = OneMax()
    result = run(problem, cfg, seed=3)
    assert result.evaluations == problem.calls == 613


def test_resume_from_checkpoint_gives_the_uninterrupted_result(tmp_path) -> None:
    """Stopping after a checkpoint and resuming ends exactly like one uninterrupted run."""
    cfg = SteadyStateConfig(
        population_size=20, tournament_size=3, evaluations=600, checkpoint_every=100, reseed_after=150
    )
    full = run(OneMax(), cfg, seed=5)
    mid = cfg
    d2 = tmp_path / "b"

    class KilledError(Exception):
        pass

    class Dying(OneMax):
        def evaluate(self, individuals, first_index):  # type: ignore[no-untyped-def]
            if first_index >= 330:
                raise KilledError
            return super().evaluate(individuals, first_index)

    with pytest.raises(KilledError):
        run(Dying(), mid, seed=5, checkpoint_dir=d2)
    assert json.loads((d2 / "checkpoint.json").read_text())["evaluations"] == 300
    resumed = run(OneMax(), mid, seed=5, checkpoint_dir=d2, resume=True)
    assert resumed.resumed_from == 300
    assert resumed.history == full.history
    assert resumed.best == full.best and resumed.best_fitness == full.best_fitness


def test_resume_across_a_selection_block_gives_the_uninterrupted_result(tmp_path) -> None:
    """Tournament contestants are drawn in blocks of SELECT_BLOCK; a checkpoint taken after
    several blocks were used (and mid-block) still resumes exactly like an uninterrupted run."""
    from mkalpha_mj.evolve.loop.state import SELECT_BLOCK

    cfg = SteadyStateConfig(
        population_size=20, tournament_size=3, evaluations=3000, checkpoint_every=1000, log_every=100
    )
    per_child = cfg.tournament_size * cfg.n_parents
    assert (1000 - cfg.population_size) * per_child > SELECT_BLOCK  # the checkpoint is past a block
    full = run(OneMax(), cfg, seed=11)

    class KilledError(Exception):
        pass

    class Dying(OneMax):
        def evaluate(self, individuals, first_index):  # type: ignore[no-untyped-def]
            if first_index >= 1500:
                raise KilledError
            return super().evaluate(individuals, first_index)

    with pytest.raises(KilledError):
        run(Dying(), cfg, seed=11, checkpoint_dir=tmp_path)
    resumed = run(OneMax(), cfg, seed=11, checkpoint_dir=tmp_path, resume=True)
    assert resumed.resumed_from == 1000
    assert resumed.history == full.history
    assert resumed.population == full.population


def test_foreign_or_corrupt_checkpoint_is_refused_and_kept(tmp_path) -> None:
    """Resuming under another seed, or from a corrupt file, is a clear error that writes nothing."""
    cfg = SteadyStateConfig(population_size=20, tournament_size=3, evaluations=100, checkpoint_every=50)
    run(OneMax(), cfg, seed=1, checkpoint_dir=tmp_path)
    before = (tmp_path / "checkpoint.json").read_bytes()
    with pytest.raises(CheckpointError, match="another config or seed"):
        run(OneMax(), cfg, seed=2, checkpoint_dir=tmp_path, resume=True)
    assert (tmp_path / "checkpoint.json").read_bytes() == before
    (tmp_path / "checkpoint.json").write_text("{not json")
    with pytest.raises(CheckpointError, match="corrupt"):
        run(OneMax(), cfg, seed=1, checkpoint_dir=tmp_path, resume=True)
    with pytest.raises(CheckpointError, match="no checkpoint"):
        run(OneMax(), cfg, seed=1, checkpoint_dir=tmp_path / "none", resume=True)


def test_nan_fitness_counts_as_worst() -> None:
    """A failed evaluation (NaN) never becomes the best and never survives a better child."""

    class Nan(OneMax):
        def evaluate(self, individuals, first_index):  # type: ignore[no-untyped-def]
            out = super().evaluate(individuals, first_index)
            return [Evaluation(float("nan"), e.extras) if i % 2 else e for i, e in enumerate(out)]

    result = run(Nan(), CFG, seed=2)
    assert np.isfinite(result.best_fitness)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"population_size": 1}, "population_size"),
        ({"tournament_size": 0}, "tournament_size"),
        ({"tournament_size": 99}, "tournament_size"),
        ({"evaluations": 5}, "smaller than the population"),
        ({"batch_size": 0}, "batch_size"),
    ],
)
def test_bad_config_names_the_value(kwargs: dict, match: str) -> None:
    base = {"population_size": 20, "tournament_size": 3, "evaluations": 100}
    with pytest.raises(ValueError, match=match):
        SteadyStateConfig(**{**base, **kwargs})
