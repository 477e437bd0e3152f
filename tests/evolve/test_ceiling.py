"""The ceiling search (docs/ceiling-and-design.md, "The ceiling search")."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from mkalpha_mj.controllers.table import reactive_table
from mkalpha_mj.evaluate.evaluator import Evaluator
from mkalpha_mj.evolve.design.ceiling import CeilingSettings, ceiling_search, training_seeds, validation_seeds
from mkalpha_mj.world.config import Scene

TWO_SENSORS = "100000010000000"  # slots 0 and 7: 4-entry tables, 4^4 = 256 in all


@pytest.fixture(scope="module")
def small() -> Evaluator:
    scene = Scene(layout=TWO_SENSORS).with_decisions(40)
    with Evaluator(scene, backend="serial") as ev:
        yield ev


def test_finds_the_exhaustive_optimum_on_the_same_episodes(small: Evaluator) -> None:
    """On a 2-sensor layout every one of the 256 tables is scored on the training episodes;
    a ceiling search of fewer evaluations (120) on those episodes ends on a table of the
    optimum's fitness, spends exactly its budget, and reports that table's true fitness."""
    settings = CeilingSettings(evaluations=120, runs=2, validation_runs=0, resample=False, method="restarts")
    seeds = training_seeds(0, 0, 0, settings)
    tables = [tuple(t) for t in itertools.product(range(4), repeat=4)]
    fits = [f for f, _ in small.fitness(tables, seeds)]
    optimum = max(fits)
    assert sum(f == optimum for f in fits) < 5  # the optimum is rare: finding it is not luck of the draw
    hand = reactive_table(small.scene.sensor_layout.angles_deg)
    res = ceiling_search(small, [("hand_reactive", hand)], settings, 0, np.random.default_rng(1))
    assert res.evaluations == 120
    assert res.score == optimum
    assert fits[tables.index(res.table)] == optimum
    assert res.climbs[0].start == "hand_reactive"
    assert sum(c.evaluations for c in res.climbs) == 120


def test_unconsulted_entries_do_not_change_the_fitness(small: Evaluator) -> None:
    """What restricting the moves to consulted percepts rests on: changing an entry no
    training episode consulted leaves every episode, hence the fitness, unchanged."""
    seeds = training_seeds(0, 0, 0, CeilingSettings(runs=2, validation_runs=0, resample=False))
    table = (0, 0, 0, 0)
    ((fit, results),) = small.fitness([table], seeds)
    consulted = {p for r in results for p in r.consulted}
    unconsulted = sorted(set(range(4)) - consulted)
    assert unconsulted, "always forward should leave some percept unconsulted in 40 decisions"
    for i in unconsulted:
        for c in (1, 2, 3):
            other = tuple(c if k == i else v for k, v in enumerate(table))
            ((f2, r2),) = small.fitness([other], seeds)
            assert f2 == fit and [r.row() for r in r2] == [r.row() for r in results]


@pytest.mark.parametrize("method", ["ils", "restarts"])
def test_resampled_search_chooses_on_validation_and_is_deterministic(small: Evaluator, method: str) -> None:
    """With resampling every climb trains on its own episodes, the result is the climb end
    best on the validation set (whose score it reports), and the same generator seed gives
    the same search."""
    settings = CeilingSettings(evaluations=40, runs=1, validation_runs=2, method=method)
    assert training_seeds(0, 0, 0, settings) != training_seeds(0, 0, 1, settings)
    runs = [ceiling_search(small, [], settings, 0, np.random.default_rng(3)) for _ in range(2)]
    a, b = runs
    assert (a.table, a.score, a.evaluations, a.climbs) == (b.table, b.score, b.evaluations, b.climbs)
    assert a.evaluations == 40 and len(a.climbs) >= 2
    assert a.validation_evaluations == len(a.climbs)
    assert a.score == max(c.validation_fitness for c in a.climbs)
    ((val, _),) = small.fitness([a.table], validation_seeds(0, 0, settings))
    assert val == a.score


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"evaluations": 0}, "evaluations"),
        ({"method": "annealing"}, "unknown ceiling method"),
        ({"validation_runs": 0}, "needs validation episodes"),
    ],
)
def test_bad_settings_are_refused(kw: dict[str, object], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        CeilingSettings(**kw)  # type: ignore[arg-type]


def test_never_worse_on_validation_than_a_given_start(small: Evaluator) -> None:
    """Each given start is itself a validated candidate: the result's validation score is at
    least each start's, even when its climb (on its own training episodes) ends below it."""
    settings = CeilingSettings(evaluations=30, runs=1, validation_runs=3)
    starts = [("hand_reactive", reactive_table(small.scene.sensor_layout.angles_deg)), ("turn", (2, 2, 2, 2))]
    res = ceiling_search(small, starts, settings, 5, np.random.default_rng(0))
    val = validation_seeds(5, 0, settings)
    for _, table in starts:
        ((score, _),) = small.fitness([table], val)
        assert res.score >= score
    assert res.validation_evaluations >= len(res.climbs)
