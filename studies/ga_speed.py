"""Study: the sensor GA's speed before and after its fast loop, side by side (issue 12, item 5).

For every fitness variant at the paper budget (200,000 evaluations,
population 200), one process times, interleaved per round, the shared
steady-state loop (:func:`mkalpha_mj.evolve.steady_state.run`, what
:func:`~mkalpha_mj.evolve.sensors_ga.run_ga` ran before) and its bit-mask
specialisation (:func:`~mkalpha_mj.evolve.sensors_ga.run_masks`, what it runs
now), checks that both give the same result, and reports wall and CPU
seconds. Then the DEAP twin (:mod:`mkalpha_mj.benchmarks.ga_deap`) against both
on the ``literal`` variant, as :func:`~mkalpha_mj.evolve.sensors_ga.benchmark`
measures ``ga_vs_deap`` (20,000 evaluations a round). Prints a markdown table;
writes nothing.

Run: ``python studies/ga_speed.py`` (about a minute on one core).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from mkalpha_mj.benchmarks.ga_deap import run_deap_ga
from mkalpha_mj.evolve.loop_types import SteadyStateConfig
from mkalpha_mj.evolve.sensor_fitness import VARIANTS, draw_strings
from mkalpha_mj.evolve.sensors_ga import SensorGAConfig, SensorLayoutProblem, build_model, run_masks
from mkalpha_mj.evolve.steady_state import run


def _timed(fn: Callable[..., Any], *args: Any, **kw: Any) -> tuple[Any, float, float]:
    w, c = time.perf_counter(), time.process_time()
    out = fn(*args, **kw)
    return out, time.perf_counter() - w, time.process_time() - c


def main(argv: Sequence[str] | None = None) -> int:
    """Time both loops and the DEAP twin; returns 0."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--evaluations", type=int, default=200_000)
    ap.add_argument("--rounds", type=int, default=1)
    ap.add_argument("--deap-rounds", type=int, default=5)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    config = SensorGAConfig(evaluations=args.evaluations, budget="custom")
    strings = draw_strings(config.region_weights, config.n_strings, np.random.default_rng(args.seed))
    loop = SteadyStateConfig(
        population_size=config.population_size,
        tournament_size=config.tournament_size,
        evaluations=args.evaluations,
        log_every=100,
    )
    print("| variant | shared loop s (cpu) | run_masks s (cpu) | speed-up (cpu) | same result |")
    print("| --- | --- | --- | --- | --- |")
    for variant in VARIANTS:
        problem = SensorLayoutProblem(build_model(config, variant, strings), config)
        for r in range(args.rounds):
            a, aw, ac = _timed(run, problem, loop, args.seed + r)
            b, bw, bc = _timed(run_masks, problem, loop, args.seed + r)
            same = a.history == b.history and a.best == b.best and a.population == b.population
            print(f"| {variant} | {aw:.2f} ({ac:.2f}) | {bw:.2f} ({bc:.2f}) | {ac / bc:.2f} | {same} |")
    deap_config = SensorGAConfig(evaluations=20_000, budget="custom")
    deap_loop = SteadyStateConfig(200, 3, 20_000, log_every=deap_config.log_every)
    problem = SensorLayoutProblem(build_model(deap_config, "literal", strings), deap_config)
    old, new = [], []
    for r in range(args.deap_rounds):
        _, _, ac = _timed(run, problem, deap_loop, args.seed + r)
        _, _, bc = _timed(run_masks, problem, deap_loop, args.seed + r)
        _, _, dc = _timed(run_deap_ga, problem.model, deap_config, seed=args.seed + r)
        old.append(dc / ac)
        new.append(dc / bc)
    print()
    print(f"ga_vs_deap (literal, 20,000 evaluations, median of {args.deap_rounds} rounds, cpu time):")
    print(f"shared loop {statistics.median(old):.2f} (range {min(old):.2f}-{max(old):.2f}); ", end="")
    print(f"run_masks {statistics.median(new):.2f} (range {min(new):.2f}-{max(new):.2f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
