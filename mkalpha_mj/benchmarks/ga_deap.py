"""The sensor-placement GA of paper §3 written with DEAP, and the benchmark against it.

The same algorithm as :mod:`mkalpha_mj.evolve.sensors.ga` in DEAP's idiom:
``creator`` classes, a ``Toolbox``, ``tools.selTournament`` (size 3, two
parents), ``tools.cxOnePoint``, the four mutations written DEAP-style (in
place, on lists, with the ``random`` module), repair, and replace-worst, with
the same fitness terms (:meth:`FitnessModel.fitness_one`). It serves
``mkalpha bench`` (``ga_vs_deap``) and is not used for results.

DEAP draws from the global :mod:`random` module; :func:`run_deap_ga` seeds it
and puts the previous state back afterwards, so nothing else in the process
sees a change. DEAP is imported lazily (it is in the ``test`` extra only).

:func:`benchmark` times this project's GA, and its speed against this twin.
"""

from __future__ import annotations

import random
import statistics
import time
from operator import attrgetter
from typing import Any

import numpy as np

from mkalpha_mj.evolve.loop.contract import SteadyStateConfig
from mkalpha_mj.evolve.sensors.config import SensorGAConfig, build_model
from mkalpha_mj.evolve.sensors.fitness import FitnessModel, draw_strings
from mkalpha_mj.evolve.sensors.ga import SensorLayoutProblem, run_masks

__all__ = ["benchmark", "run_deap_ga"]


def _creator() -> tuple[Any, Any]:
    from deap import base, creator

    if not hasattr(creator, "MkalphaSensorFitness"):
        creator.create("MkalphaSensorFitness", base.Fitness, weights=(1.0,))
        creator.create("MkalphaSensorIndividual", list, fitness=creator.MkalphaSensorFitness)
    return base, creator


def _points(n: int) -> tuple[int, int]:
    i, j = random.sample(range(n), 2)
    return (i, j) if i < j else (j, i)


def _mut_insert(ind: list[int]) -> tuple[list[int]]:
    i, j = _points(len(ind))
    ind.insert(i + 1, ind.pop(j))
    return (ind,)


def _mut_inversion(ind: list[int]) -> tuple[list[int]]:
    i, j = _points(len(ind))
    ind[i : j + 1] = ind[i : j + 1][::-1]
    return (ind,)


def _mut_scramble(ind: list[int]) -> tuple[list[int]]:
    i, j = _points(len(ind))
    seg = ind[i : j + 1]
    random.shuffle(seg)
    ind[i : j + 1] = seg
    return (ind,)


def _mut_swap(ind: list[int]) -> tuple[list[int]]:
    i, j = _points(len(ind))
    ind[i], ind[j] = ind[j], ind[i]
    return (ind,)


_MUTATIONS = {
    "insert": _mut_insert,
    "inversion": _mut_inversion,
    "scramble": _mut_scramble,
    "swap": _mut_swap,
}


def run_deap_ga(model: FitnessModel, config: SensorGAConfig, seed: int = 0) -> tuple[str, float]:
    """Run the DEAP version for ``config.evaluations`` evaluations.

    Returns:
        The best genome string and its fitness.
    """
    base, creator = _creator()
    from deap import tools

    saved = random.getstate()
    random.seed(seed)
    try:
        return _run(model, config, base, creator, tools)
    finally:
        random.setstate(saved)


def _run(
    model: FitnessModel, config: SensorGAConfig, base: Any, creator: Any, tools: Any
) -> tuple[str, float]:
    n, lo, hi = model.n_slots, model.min_sensors, model.max_sensors
    ops = [_MUTATIONS[name] for name in config.mutation_ops]

    def individual() -> Any:
        ind = creator.MkalphaSensorIndividual([0] * n)
        for i in random.sample(range(n), random.randint(lo, hi)):
            ind[i] = 1
        return ind

    def mutate(ind: Any) -> tuple[Any]:
        return random.choice(ops)(ind)

    def repair(ind: Any) -> Any:
        ones = [i for i, g in enumerate(ind) if g]
        if len(ones) > hi:
            for i in random.sample(ones, len(ones) - hi):
                ind[i] = 0
        elif len(ones) < lo:
            for i in random.sample([i for i, g in enumerate(ind) if not g], lo - len(ones)):
                ind[i] = 1
        return ind

    def evaluate(ind: Any) -> tuple[float]:
        return (model.fitness_one(ind),)

    toolbox = base.Toolbox()
    toolbox.register("individual", individual)
    toolbox.register("population", tools.initRepeat, list, toolbox.individual)
    toolbox.register("select", tools.selTournament, tournsize=config.tournament_size)
    toolbox.register("mate", tools.cxOnePoint)
    toolbox.register("mutate", mutate)
    toolbox.register("evaluate", evaluate)

    pop = toolbox.population(n=config.population_size)
    for ind in pop:
        ind.fitness.values = toolbox.evaluate(ind)
    best = toolbox.clone(max(pop, key=attrgetter("fitness")))
    evaluations = len(pop)
    while evaluations < config.evaluations:
        child, other = (toolbox.clone(p) for p in toolbox.select(pop, 2))
        if random.random() < config.crossover_prob:
            child, _ = toolbox.mate(child, other)
        if random.random() < config.mutation_prob:
            (child,) = toolbox.mutate(child)
        repair(child)
        del child.fitness.values
        child.fitness.values = toolbox.evaluate(child)
        evaluations += 1
        worst = min(range(len(pop)), key=lambda i: pop[i].fitness)
        if child.fitness >= pop[worst].fitness:
            pop[worst] = child
        if child.fitness > best.fitness:
            best = toolbox.clone(child)
    return "".join(str(g) for g in best), float(best.fitness.values[0])


# ------------------------------------------------------------------------ benchmark
def benchmark(
    evaluations: int = 20_000, rounds: int = 3, seed: int = 0, with_deap: bool = True
) -> dict[str, float | None]:
    """GA speed, and its speed against the same GA written with DEAP (paper §3 settings).

    Both run the ``literal`` variant with population 200, tournament 3 and the
    paper's operators, on the same fitness terms, ``rounds`` times each,
    interleaved in this process; the ratio is the median of the per-round
    ratios (robust to load from other processes). Ours is :func:`~mkalpha_mj.evolve.sensors.ga.run_masks`
    (what :func:`~mkalpha_mj.evolve.sensors.ga.run_ga` runs: bit masks, each child evaluated through a memo
    of ``fitness_one``); the DEAP twin calls ``fitness_one`` for every child,
    as a DEAP user would. Without ``with_deap`` (DEAP is only in the ``test``
    extra) only this project's GA is timed.

    Returns:
        ``{"ga_evals_per_s": ..., "ga_vs_deap": ...}`` (``ga_vs_deap`` None without DEAP).
    """
    config = SensorGAConfig(evaluations=evaluations, budget="custom")
    strings = draw_strings(config.region_weights, config.n_strings, np.random.default_rng(seed))
    model = build_model(config, "literal", strings)
    loop = SteadyStateConfig(
        population_size=config.population_size,
        tournament_size=config.tournament_size,
        evaluations=evaluations,
        batch_size=1,
        log_every=config.log_every,
    )
    ours: list[float] = []
    ratios: list[float] = []
    for r in range(rounds):
        t0 = time.perf_counter()
        run_masks(SensorLayoutProblem(model, config), loop, seed + r)
        rate = evaluations / (time.perf_counter() - t0)
        ours.append(rate)
        if with_deap:
            t0 = time.perf_counter()
            run_deap_ga(model, config, seed=seed + r)
            deap_rate = evaluations / (time.perf_counter() - t0)
            ratios.append(rate / deap_rate)
    return {
        "ga_evals_per_s": statistics.median(ours),
        "ga_vs_deap": statistics.median(ratios) if ratios else None,
    }
