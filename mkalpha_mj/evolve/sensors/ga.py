"""The sensor-placement GA of paper §3 (Table 1), run through the shared steady-state loop.

It runs in that loop's bit-mask specialisation :func:`run_masks` (same random
streams, same results, tested against the shared loop; about 3x faster).

Table 1, and what this module does with it:

==============  =========================================  ==========================
Table 1         setting                                    here
==============  =========================================  ==========================
Representation  bit string, one gene per slot              ``tuple`` of 0/1, 15 genes
Selection       tournament, size 3                         ``tournament_size=3``
Crossover       1-point, p = 0.8 to 1.0                    ``crossover_prob=0.9`` (the
                                                           middle of the range)
Mutation        insert/inversion/scramble/swap, p = 0.9    one drawn uniformly
Replacement     replace worst                              the shared loop
Termination     200,000 fitness evaluations                ``evaluations`` (``paper``)
Population      200                                        ``population_size=200``
==============  =========================================  ==========================

At most ``max_sensors`` (4) sensors is enforced by **repair**
(:func:`~mkalpha_mj.evolve.loop.bit_operators.repair`). The 100 desirability strings
are drawn **once per run** (from their own ``SeedSequence`` child) and shared by
all variants: the fitness is then a fixed function, so replace-worst and the
best-so-far are not fooled by a lucky draw, the GA's best can be compared with
the exact optimum by enumeration, and the fitness reduces to per-slot terms
computed once (:mod:`mkalpha_mj.evolve.sensors.fitness`).

The settings (:class:`~mkalpha_mj.evolve.sensors.config.SensorGAConfig`, with the
region weights we assume), a variant's fitness model and the result records are
:mod:`mkalpha_mj.evolve.sensors.config`; the run's files and figures
:mod:`mkalpha_mj.evolve.sensors.report`; the DEAP twin and the benchmark
:mod:`mkalpha_mj.benchmarks.ga_deap`. Imports go one way: config <- report <- GA <- DEAP twin.
"""

from __future__ import annotations

import heapq
import math
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from mkalpha_mj.evolve.loop.bit_operators import (
    MUTATION_CODES,
    Genome,
    breed,
    breed_mask,
    genome_mask,
    mask_genome,
    random_genome,
)
from mkalpha_mj.evolve.loop.contract import (
    Evaluation,
    RunResult,
    SteadyStateConfig,
)
from mkalpha_mj.evolve.loop.observers import EvolutionObserver, Observers
from mkalpha_mj.evolve.loop.state import SELECT_BLOCK, WORST_FITNESS
from mkalpha_mj.evolve.sensors.config import (
    SensorGAConfig,
    SensorGAResult,
    VariantResult,
    build_model,
    int_in,
)
from mkalpha_mj.evolve.sensors.fitness import (
    FIXED_COUNT_VARIANTS,
    OPTIMUM_TOL,
    VARIANTS,
    FitnessModel,
    draw_strings,
    exact_optimum,
    genome_array,
    genome_text,
)
from mkalpha_mj.evolve.sensors.report import curve_rows, write_outputs
from mkalpha_mj.evolve.sensors.weights import WeightsForGenome, weights_making_optimal
from mkalpha_mj.world.layout import (
    PAPER_GENOME,
    SensorLayout,
)
from mkalpha_mj.world.seeding import check_seed, child_rng, child_seed, split_streams

__all__ = [
    "SensorLayoutProblem",
    "optimal_share",
    "run_ga",
    "run_masks",
]

FINE_LOG_EVERY = 100
"""The loop logs this often (for the convergence figure); with one child per
batch the rows at multiples of ``log_every`` are the same either way."""


_NO_EXTRAS: Mapping[str, float | int | str] = MappingProxyType({})
_BATCH_VECTORISE = 8  # batches at least this long are scored with numpy
_UNIFORM_BLOCK = 2048  # children whose breeding uniforms are drawn per numpy call


# ------------------------------------------------------------------------ problem
class SensorLayoutProblem:
    """The sensor GA as a :class:`~mkalpha_mj.evolve.loop.contract.Problem` (paper §3).

    Breeding: 1-point crossover with ``crossover_prob`` (else the first parent
    is copied), then with ``mutation_prob`` one mutation drawn uniformly, then
    repair to the variant's sensor count.
    """

    def __init__(self, model: FitnessModel, config: SensorGAConfig) -> None:
        self.model = model
        self.crossover_prob = float(config.crossover_prob)
        self.mutation_prob = float(config.mutation_prob)
        self.mutations = tuple(config.mutation_ops)
        self.min_sensors = model.min_sensors
        self.max_sensors = model.max_sensors

    def random_individual(self, rng: np.random.Generator, index: int) -> Genome:
        """A random feasible genome (sensor count uniform over the allowed ones)."""
        return random_genome(self.model.n_slots, self.min_sensors, self.max_sensors, rng)

    def breed(
        self,
        parents: Sequence[Genome],
        parent_fitness: Sequence[float],
        fitness: np.ndarray,
        rng: np.random.Generator,
    ) -> Genome:
        """One child of two tournament winners (:func:`~mkalpha_mj.evolve.loop.bit_operators.breed`)."""
        return breed(
            parents[0],
            parents[1],
            rng,
            crossover_prob=self.crossover_prob,
            mutation_prob=self.mutation_prob,
            mutations=self.mutations,
            min_ones=self.min_sensors,
            max_ones=self.max_sensors,
        )

    def evaluate(self, individuals: Sequence[Genome], first_index: int) -> list[Evaluation]:
        """Fitness of a batch: numpy for long batches, plain Python for single children."""
        if len(individuals) >= _BATCH_VECTORISE:
            values = self.model.fitness(np.asarray(individuals, dtype=float)).tolist()
        else:
            values = [self.model.fitness_one(g) for g in individuals]
        return [Evaluation(v, _NO_EXTRAS) for v in values]

    def encode(self, individual: Genome) -> str:
        """The genome string."""
        return genome_text(individual)

    def decode(self, data: Any) -> Genome:
        """A genome from its string (validated by :class:`SensorLayout`)."""
        layout = SensorLayout.from_genome(str(data), slots=self.model.n_slots, max_sensors=self.max_sensors)
        return tuple(int(c) for c in str(layout.genome))


# ------------------------------------------------------------------------ the fast loop
def run_masks(
    problem: SensorLayoutProblem,
    config: SteadyStateConfig,
    seed: int,
    history_fn: Callable[[dict[str, Any]], None] | None = None,
) -> RunResult[Genome]:
    """:func:`~mkalpha_mj.evolve.loop.steady_state.run` for the sensor GA, specialised for speed.

    The same loop, the same random streams and the same result (best, history
    rows, final population and fitness, bit for bit; the tests compare the two
    on every variant), for ``batch_size=1`` without reseeding or checkpoints,
    which is how :func:`run_ga` and :func:`~mkalpha_mj.benchmarks.ga_deap.benchmark` run it. What differs is
    only how the work is done:

    * genomes are bit masks (gene ``i`` in bit ``i``) bred by
      :func:`~mkalpha_mj.evolve.loop.bit_operators.breed_mask` from the same
      uniforms :func:`~mkalpha_mj.evolve.loop.bit_operators.breed` draws, taken
      from the breeding stream ``_UNIFORM_BLOCK`` children at a time (numpy
      fills an array from the stream in the order of single calls);
    * every child is **evaluated** through a memo of
      :meth:`~mkalpha_mj.evolve.sensors.fitness.FitnessModel.fitness_one`
      keyed by its mask: the first time a genome is seen it is scored by that
      very function, later it is looked up (the fitness is a fixed function of
      the genome within a run, and at most ``C(15, 4) + ... + 15 = 1940``
      genomes are feasible). Each child counts as one evaluation either way,
      so the budget is the same as the shared loop's;
    * the worst member is kept in a heap of ``(fitness, index)``, whose top is
      ``argmin``'s answer (lowest index among equal fitness), instead of a scan
      per child; the fitness is a Python list, copied into numpy for each
      history row (so its mean is numpy's, as in the shared loop).

    Raises:
        ValueError: For a loop config this specialisation does not cover.
    """
    if config.batch_size != 1 or config.reseed_after is not None or config.n_parents < 2:
        raise ValueError(
            "run_masks covers batch_size=1, two or more parents, no reseeding; use steady_state.run"
        )
    check_seed(seed)
    model = problem.model
    n = model.n_slots
    pop_size, budget, every = config.population_size, config.evaluations, config.log_every
    init_rng, breed_rng, select_rng = split_streams(seed, 3)  # as steady_state

    population = [problem.random_individual(init_rng, i) for i in range(pop_size)]
    first = np.array([_clean(r.fitness) for r in problem.evaluate(population, 0)], dtype=float)
    best_i = int(np.argmax(first))
    best, best_fit = genome_mask(population[best_i]), float(first[best_i])
    masks = [genome_mask(g) for g in population]
    fit = first.tolist()
    heap = [(f, i) for i, f in enumerate(fit)]
    heapq.heapify(heap)
    history: list[dict[str, Any]] = []

    def emit(evaluations: int, flush: bool) -> None:  # loop_state.emit_rows, no extras
        rows_needed = evaluations // every - len(history) + (1 if flush and evaluations % every else 0)
        for _ in range(max(0, rows_needed)):
            arr = np.array(fit)
            finite = arr[np.isfinite(arr)]
            row: dict[str, Any] = {
                "evaluations": evaluations,
                "generation_equivalent": evaluations / every,
                "best_fitness": best_fit,
                "mean_fitness": float(finite.mean()) if finite.size else WORST_FITNESS,
                "population_best": float(arr.max()),
                "reseeds": 0,
            }
            history.append(row)
            if history_fn is not None:
                history_fn(row)

    evaluations = pop_size
    emit(evaluations, False)
    memo: dict[int, float] = {}
    fitness_one = model.fitness_one
    cx, mp = problem.crossover_prob, problem.mutation_prob
    codes = tuple(MUTATION_CODES[name] for name in problem.mutations)
    lo, hi = problem.min_sensors, problem.max_sensors
    size = config.tournament_size
    n_drawn = size * config.n_parents
    width = 6 + 2 * n
    drawn: list[int] = []
    pos = 0
    rows: list[list[float]] = []
    row_at = 0
    next_row = (len(history) + 1) * every
    heapreplace = heapq.heapreplace
    while evaluations < budget:
        if pos + n_drawn > len(drawn):  # loop_state.Contestants: blocks of SELECT_BLOCK
            drawn = drawn[pos:]
            pos = 0
            while len(drawn) < n_drawn:
                drawn += select_rng.integers(0, pop_size, size=SELECT_BLOCK).tolist()
        if row_at == len(rows):
            rows = breed_rng.random((min(_UNIFORM_BLOCK, budget - evaluations), width)).tolist()
            row_at = 0
        parents = []
        for start in range(pos, pos + n_drawn, size):  # tournaments; a tie goes to the first drawn
            w = drawn[start]
            wf = fit[w]
            for c in drawn[start + 1 : start + size]:
                if fit[c] > wf:
                    w, wf = c, fit[c]
            parents.append(masks[w])
        pos += n_drawn
        child = breed_mask(parents[0], parents[1], rows[row_at], n, cx, mp, codes, lo, hi)
        row_at += 1
        f = memo.get(child)
        if f is None:
            f = memo[child] = _clean(fitness_one(mask_genome(child, n)))
        evaluations += 1
        worst_f, worst = heap[0]
        if f >= worst_f:
            masks[worst] = child
            fit[worst] = f
            heapreplace(heap, (f, worst))
        if f > best_fit:
            best, best_fit = child, f
        if evaluations >= next_row or evaluations >= budget:
            emit(evaluations, evaluations >= budget)
            next_row = (len(history) + 1) * every
    return RunResult(
        best=mask_genome(best, n),
        best_fitness=best_fit,
        best_extras={},
        population=[mask_genome(m, n) for m in masks],
        fitness=np.array(fit, dtype=float),
        history=history,
        evaluations=evaluations,
        reseeds=0,
    )


def _clean(value: float) -> float:
    """NaN counts as the worst fitness (as in the shared loop)."""
    value = float(value)
    return WORST_FITNESS if math.isnan(value) else value


def run_ga(
    config: SensorGAConfig,
    seed: int = 0,
    out_dir: str | Path | None = None,
    progress: Callable[[str], None] | None = None,
    figure_format: str = "png",
    *,
    observers: Sequence[EvolutionObserver] = (),
) -> SensorGAResult:
    """Run the sensor GA for every configured variant and, if ``out_dir``, write the results.

    Seeds: ``SeedSequence(seed)`` child ``(0,)`` draws the desirability strings
    (once, shared by all variants); child ``(1, v)`` seeds the GA of variant
    ``v`` (its index in :data:`VARIANTS`, so a variant's run does not depend on
    which others are run).

    Args:
        config: The run's settings.
        seed: Root seed.
        out_dir: Where ``config.json``, ``history.csv``, ``best_layout.json``,
            ``summary.md`` and the figures go; ``None`` writes nothing.
        progress: Called with a line of text every ``log_every`` evaluations (a subscriber
            of the progress lines only).
        figure_format: ``png``, ``svg`` or ``pdf`` for the figures under ``out_dir``.
        observers: Subscribers of the run (:mod:`mkalpha_mj.evolve.loop.observers`): the progress
            lines, then, once every variant has run and the files are written, the curves
            (:func:`~mkalpha_mj.evolve.sensors.report.curve_rows`) and ``on_finish(None, None)``
            (a layout GA has no controller); ``--record`` subscribes a
            :class:`mkalpha_mj.recording.RunRecording`.

    Returns:
        The per-variant results.
    """
    seed = check_seed(seed)
    strings = draw_strings(
        config.region_weights,
        config.n_strings,
        child_rng(seed, 0),
    )
    loop = SteadyStateConfig(
        population_size=config.population_size,
        tournament_size=config.tournament_size,
        evaluations=config.evaluations,
        batch_size=1,
        reseed_after=None,
        log_every=math.gcd(config.log_every, FINE_LOG_EVERY),
        n_parents=2,
    )
    paper = genome_array(PAPER_GENOME) if config.n_slots == len(PAPER_GENOME) else None
    report = Observers(observers, progress)
    report.on_start([])
    try:
        variants = tuple(
            _run_variant(config, variant, strings, loop, seed, paper, report) for variant in config.variants
        )
        result = SensorGAResult(config, seed, strings, variants)
        if out_dir is not None:
            write_outputs(result, Path(out_dir), figure_format)
        for row in curve_rows(result) if report.observers else ():  # pivoted only for subscribers
            report.on_generation(row)
        report.on_finish(None, None)
    finally:
        report.close()
    return result


def _run_variant(
    config: SensorGAConfig,
    variant: str,
    strings: np.ndarray,
    loop: SteadyStateConfig,
    seed: int,
    paper: np.ndarray | None,
    report: Observers,
) -> VariantResult:
    """One variant's GA run and its comparison with the exact optimum and the paper's genome."""
    model = build_model(config, variant, strings)
    problem = SensorLayoutProblem(model, config)

    def status(row: dict[str, Any]) -> None:
        if row["evaluations"] % config.log_every == 0:
            report.on_progress(
                f"ga {variant}: {row['evaluations']}/{config.evaluations} evaluations, "
                f"best {row['best_fitness']:.4f}"
            )

    t0 = time.perf_counter()
    out = run_masks(problem, loop, child_seed(seed, 1, VARIANTS.index(variant)), history_fn=status)
    seconds = time.perf_counter() - t0
    best = genome_text(out.best)
    fit = float(model.fitness(genome_array(best))[0])
    optimum = exact_optimum(model)
    reached_at = next(
        (int(r["evaluations"]) for r in out.history if r["best_fitness"] >= optimum.fitness - OPTIMUM_TOL),
        None,
    )
    paper_fit = float(model.fitness(paper)[0]) if paper is not None else math.nan
    return VariantResult(
        variant=variant,
        genome=best,
        layout=SensorLayout.from_genome(best, config.n_slots, config.max_sensors),
        fitness=fit,
        optimum=optimum,
        reached_optimum=fit >= optimum.fitness - OPTIMUM_TOL,
        paper_fitness=paper_fit,
        paper_optimal=PAPER_GENOME in optimum,
        weights_for_paper=_weights_for_paper(model, config),
        history=out.history,
        evaluations_to_optimum=reached_at,
        evaluations=out.evaluations,
        seconds=seconds,
    )


def _weights_for_paper(model: FitnessModel, config: SensorGAConfig) -> WeightsForGenome:
    if config.n_slots != len(PAPER_GENOME) or PAPER_GENOME.count("1") > config.max_sensors:
        return WeightsForGenome(
            PAPER_GENOME,
            model.variant,
            None,
            {},
            None,
            False,
            0,
            reason="the paper's genome does not fit this robot",
        )
    if model.variant in FIXED_COUNT_VARIANTS and PAPER_GENOME.count("1") != config.max_sensors:
        return WeightsForGenome(
            PAPER_GENOME,
            model.variant,
            None,
            {},
            None,
            False,
            0,
            reason="the paper's genome has another sensor count",
        )
    return weights_making_optimal(model, PAPER_GENOME, config.region_weights)


def optimal_share(
    config: SensorGAConfig, variant: str, genome: str, draws: int = 200, seed: int = 0
) -> float:
    """Share of independent runs' string draws under which ``genome`` is an exact optimum.

    Each draw is ``config.n_strings`` strings from ``config.region_weights``
    (``SeedSequence(seed)`` child ``(2, d)`` for draw ``d``), scored by
    enumeration. Where a genome is optimal in expectation only as a tie, the
    100 random strings break the tie by chance: this measures how often in its
    favour.
    """
    int_in("draws", draws, 1, None)
    hits = 0
    for d in range(draws):
        rng = child_rng(check_seed(seed), 2, d)
        strings = draw_strings(config.region_weights, config.n_strings, rng)
        hits += genome in exact_optimum(build_model(config, variant, strings))
    return hits / draws
