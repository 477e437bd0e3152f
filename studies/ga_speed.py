"""Study: the sensor GA's speed before and after its fast loop, side by side (docs/decisions.md D5.5).

For every fitness variant at the paper budget (200,000 evaluations,
population 200), one process times, interleaved per round, the shared
steady-state loop (:func:`mkalpha_mj.evolve.loop.steady_state.run`, what
:func:`~mkalpha_mj.evolve.sensors.ga.run_ga` ran before) and its bit-mask
specialisation (:func:`~mkalpha_mj.evolve.sensors.ga.run_masks`, what it runs
now), checks that both give the same result, and reports wall and CPU
seconds. Then the DEAP twin (:mod:`mkalpha_mj.benchmarks.ga_deap`) against both
on the ``literal`` variant, as :func:`~mkalpha_mj.evolve.sensors.ga.benchmark`
measures ``ga_vs_deap`` (20,000 evaluations a round). Prints a markdown table;
writes nothing.

Run: ``python studies/ga_speed.py`` (about a minute on one core).
"""

from __future__ import annotations

import statistics
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # `python studies/X.py`: the repo beside it

from mkalpha_mj.benchmarks.ga_deap import run_deap_ga
from mkalpha_mj.evolve.loop.contract import SteadyStateConfig
from mkalpha_mj.evolve.loop.steady_state import run
from mkalpha_mj.evolve.sensors.fitness import VARIANTS, draw_strings
from mkalpha_mj.evolve.sensors.ga import SensorGAConfig, SensorLayoutProblem, build_model, run_masks


def _timed(fn: Callable[..., Any], *args: Any, **kw: Any) -> tuple[Any, float, float]:
    w, c = time.perf_counter(), time.process_time()
    out = fn(*args, **kw)
    return out, time.perf_counter() - w, time.process_time() - c


def main(argv: Sequence[str] | None = None) -> int:
    """Time both loops and the DEAP twin; returns 0."""
    from mkalpha_mj.util.safe_io import bounded_int
    from studies.common.contract import SEED, study_arguments

    ap = study_arguments("ga_speed.py", __doc__)
    ap.add_argument("--evaluations", type=bounded_int(200, 10_000_000), default=200_000, help="per variant")
    ap.add_argument("--rounds", type=bounded_int(1, 1000), default=1, help="interleaved rounds")
    ap.add_argument("--deap-rounds", type=bounded_int(1, 1000), default=5, help="rounds against DEAP")
    ap.add_argument("--seed", type=SEED, default=0, help="root seed")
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
    from studies.common.contract import run_study

    raise SystemExit(run_study("ga_speed", main))
