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
(:func:`~mkalpha_mj.evolve.bit_operators.repair`). The 100 desirability strings
are drawn **once per run** (from their own ``SeedSequence`` child) and shared by
all variants: the fitness is then a fixed function, so replace-worst and the
best-so-far are not fooled by a lucky draw, the GA's best can be compared with
the exact optimum by enumeration, and the fitness reduces to per-slot terms
computed once (:mod:`mkalpha_mj.evolve.sensor_fitness`).

Only the forward weight (0.7) is in the paper's text. The other seven
(:data:`DEFAULT_REGION_WEIGHTS`) are our assumption: desirability falling
linearly with the angle from forward, 0.15 per region, to 0.1 straight behind,
symmetric left and right. They are a config value, stated in every run's
``config.json`` and ``summary.md``; nothing was tuned to produce the paper's
genome.
"""

from __future__ import annotations

import heapq
import math
import statistics
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from mkalpha_mj.evolve.bit_operators import (
    MUTATION_CODES,
    MUTATIONS,
    Genome,
    breed,
    breed_mask,
    genome_mask,
    mask_genome,
    random_genome,
)
from mkalpha_mj.evolve.sensor_fitness import (
    FIXED_COUNT_VARIANTS,
    N_REGIONS,
    OPTIMUM_TOL,
    PAPER_POINTS,
    VARIANTS,
    FitnessModel,
    Optimum,
    WeightsForGenome,
    draw_strings,
    exact_optimum,
    genome_array,
    genome_text,
    slot_regions,
    weights_making_optimal,
)
from mkalpha_mj.evolve.steady_state import (
    SELECT_BLOCK,
    WORST_FITNESS,
    Evaluation,
    RunResult,
    SteadyStateConfig,
)
from mkalpha_mj.layout import (
    PAPER_GENOME,
    ROBOT_DIAMETER_M,
    ROBOT_SENSORS,
    SENSOR_UNIT_M,
    SensorLayout,
    n_slots,
)
from mkalpha_mj.seeding import check_seed, child_rng, child_seed, split_streams

__all__ = [
    "BUDGETS",
    "DEFAULT_REGION_WEIGHTS",
    "VARIANTS",
    "SensorGAConfig",
    "SensorGAResult",
    "SensorLayoutProblem",
    "VariantResult",
    "benchmark",
    "build_model",
    "optimal_share",
    "parse_region_weights",
    "run_ga",
    "run_masks",
]

DEFAULT_REGION_WEIGHTS = (0.7, 0.55, 0.4, 0.25, 0.1, 0.25, 0.4, 0.55)
"""Desirability of regions 0..7 (forward, then counter-clockwise: front-left,
left, back-left, back, back-right, right, front-right). 0.7 forward is the
paper's (§3); the rest is our stated assumption (see the module docstring)."""

BUDGETS: Mapping[str, int] = MappingProxyType({"smoke": 4_000, "quick": 20_000, "paper": 200_000})
"""Fitness evaluations per variant for each budget preset (paper: Table 1)."""

FINE_LOG_EVERY = 100
"""The loop logs this often (for the convergence figure); with one child per
batch the rows at multiples of ``log_every`` are the same either way."""

_NO_EXTRAS: Mapping[str, float | int | str] = MappingProxyType({})
_BATCH_VECTORISE = 8  # batches at least this long are scored with numpy
_UNIFORM_BLOCK = 2048  # children whose breeding uniforms are drawn per numpy call


@dataclass(frozen=True)
class SensorGAConfig:
    """Everything that defines a sensor-GA run; defaults are the paper's (§3, Table 1).

    Attributes:
        max_sensors: Sensors available (4, §2); fixed-count variants use exactly this many.
        robot_diameter_m: Robot diameter ``d`` (10 cm).
        sensor_size_m: Sensor unit width ``l`` (2 cm); slots = floor(pi d / l) = 15.
        region_weights: Desirability of the 8 regions, forward first, CCW.
        region_start_deg: Start of region 0 (forward); -22.5 centres it on forward.
        n_strings: Random desirability strings per run (100).
        points: Rubric (sensor & desired, sensor & not, no sensor & desired, neither).
        population_size: 200.
        tournament_size: 3.
        evaluations: Fitness evaluations per variant (200,000 for ``paper``).
        crossover_prob: 1-point crossover probability (paper: 0.8 to 1.0).
        mutation_prob: Probability of one mutation per child (0.9).
        mutation_ops: Mutations drawn from, uniformly.
        variants: Fitness variants to run (see :mod:`~mkalpha_mj.evolve.sensor_fitness`).
        sensor_cost: Points charged per sensor by ``sensor_cost`` (assumed 0.5, the
            size of the rubric's -0.5).
        redundancy_penalty: Points charged per neighbouring pair by ``redundancy``
            (assumed 1.0, half a hit).
        redundancy_within_deg: Sensors closer than this are neighbouring (45, one
            region: adjacent slots, 24 deg apart, are; slots 48 deg apart are not).
        log_every: Evaluations per history row (1000).
        budget: Name of the preset the run came from (``custom`` when overridden).
    """

    max_sensors: int = ROBOT_SENSORS
    robot_diameter_m: float = ROBOT_DIAMETER_M
    sensor_size_m: float = SENSOR_UNIT_M
    region_weights: tuple[float, ...] = DEFAULT_REGION_WEIGHTS
    region_start_deg: float = -22.5
    n_strings: int = 100
    points: tuple[float, float, float, float] = PAPER_POINTS
    population_size: int = 200
    tournament_size: int = 3
    evaluations: int = BUDGETS["paper"]
    crossover_prob: float = 0.9
    mutation_prob: float = 0.9
    mutation_ops: tuple[str, ...] = tuple(MUTATIONS)
    variants: tuple[str, ...] = VARIANTS
    sensor_cost: float = 0.5
    redundancy_penalty: float = 1.0
    redundancy_within_deg: float = 45.0
    log_every: int = 1000
    budget: str = "paper"

    def __post_init__(self) -> None:
        weights = _number_tuple(self.region_weights, "region_weights")
        if len(weights) != N_REGIONS:
            raise ValueError(
                f"region_weights must be {N_REGIONS} numbers (one per 45-degree region), "
                f"got {len(weights)}: {_fmt(weights)}"
            )
        for r, w in enumerate(weights):
            if not 0.0 <= w <= 1.0:
                raise ValueError(f"region weight {w:g} (region {r}) is outside [0, 1]")
        object.__setattr__(self, "region_weights", weights)
        points = _number_tuple(self.points, "points")
        if len(points) != 4:
            raise ValueError(f"points must be 4 numbers, got {len(points)}: {_fmt(points)}")
        object.__setattr__(self, "points", points)
        object.__setattr__(self, "mutation_ops", tuple(self.mutation_ops))
        object.__setattr__(self, "variants", tuple(self.variants))
        slots = n_slots(self.robot_diameter_m, self.sensor_size_m)
        if slots < 2:
            raise ValueError(f"the GA needs at least 2 slots, the robot has {slots}")
        _int_in("max_sensors", self.max_sensors, 1, slots)
        _int_in("n_strings", self.n_strings, 1, None)
        _int_in("population_size", self.population_size, 2, None)
        _int_in("tournament_size", self.tournament_size, 1, self.population_size)
        _int_in("evaluations", self.evaluations, 1, None)
        _int_in("log_every", self.log_every, 1, None)
        if self.evaluations < self.population_size:
            raise ValueError(
                f"budget of {self.evaluations} evaluations is smaller than the population "
                f"({self.population_size})"
            )
        for name in ("crossover_prob", "mutation_prob"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and 0.0 <= value <= 1.0):
                raise ValueError(f"{name}={value!r} is outside [0, 1]")
        for name in ("sensor_cost", "redundancy_penalty"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f"{name}={value!r} must be a non-negative number")
        if not 0.0 <= self.redundancy_within_deg <= 180.0:
            raise ValueError(f"redundancy_within_deg={self.redundancy_within_deg!r} is outside [0, 180]")
        if not math.isfinite(self.region_start_deg):
            raise ValueError(f"region_start_deg={self.region_start_deg!r} is not a number")
        _names_from("mutation_ops", self.mutation_ops, tuple(MUTATIONS))
        _names_from("variants", self.variants, VARIANTS)
        if self.budget not in (*BUDGETS, "custom"):
            raise ValueError(f"budget {self.budget!r} is not one of {', '.join(BUDGETS)}, custom")

    @classmethod
    def preset(cls, budget: str = "quick", **overrides: Any) -> SensorGAConfig:
        """The config of a budget preset (``smoke``, ``quick``, ``paper``), with overrides.

        Overriding ``evaluations`` or ``population_size`` makes the budget ``custom``.
        """
        if budget not in BUDGETS:
            raise ValueError(f"unknown budget {budget!r}; choose from {', '.join(BUDGETS)}")
        base = cls(evaluations=BUDGETS[budget], budget=budget)
        changes = {k: v for k, v in overrides.items() if v is not None}
        if {"evaluations", "population_size"} & changes.keys():
            changes.setdefault("budget", "custom")
        return replace(base, **changes)

    @property
    def n_slots(self) -> int:
        """Genes per genome, floor(pi d / l) (15 for the paper's robot)."""
        return n_slots(self.robot_diameter_m, self.sensor_size_m)

    def to_json(self) -> dict[str, Any]:
        """The whole config as JSON-ready data."""
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> SensorGAConfig:
        """The inverse of :meth:`to_json`, validated."""
        known = {f for f in cls.__dataclass_fields__}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValueError(f"unknown sensor-GA config keys: {', '.join(unknown)}")
        values: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v for k, v in data.items()}
        return cls(**values)


def parse_region_weights(text: str) -> tuple[float, ...]:
    """Region weights from text, ``"0.7,0.55,0.4,0.25,0.1,0.25,0.4,0.55"`` (forward first, CCW).

    Only the syntax is checked here; :class:`SensorGAConfig` checks count and range.

    Raises:
        ValueError: Naming the part that is not a number.
    """
    parts = [part.strip() for part in str(text).split(",")]
    out = []
    for part in parts:
        try:
            out.append(float(part))
        except ValueError:
            raise ValueError(f"region weight {part!r} in {text!r} is not a number") from None
    return tuple(out)


def _number_tuple(values: Any, name: str) -> tuple[float, ...]:
    try:
        items = list(values)
    except TypeError:
        raise ValueError(f"{name} must be a list of numbers, got {values!r}") from None
    out = []
    for v in items:
        if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)):
            raise ValueError(f"{name} must be numbers, got {v!r}")
        if not math.isfinite(float(v)):
            raise ValueError(f"{name} must be finite numbers, got {v!r}")
        out.append(float(v))
    return tuple(out)


def _int_in(name: str, value: Any, low: int, high: int | None) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{name} must be an integer, got {value!r}")
    if value < low or (high is not None and value > high):
        bound = f"{low}..{high}" if high is not None else f">= {low}"
        raise ValueError(f"{name}={value} is outside {bound}")


def _names_from(name: str, values: Sequence[str], allowed: Sequence[str]) -> None:
    if not values:
        raise ValueError(f"{name} must name at least one of {', '.join(allowed)}")
    for v in values:
        if v not in allowed:
            raise ValueError(f"unknown {name[:-1]} {v!r}; choose from {', '.join(allowed)}")
    if len(set(values)) != len(values):
        raise ValueError(f"{name} repeats a name: {', '.join(values)}")


def _fmt(values: Sequence[float]) -> str:
    return ",".join(f"{v:g}" for v in values)


# ------------------------------------------------------------------------ problem
def build_model(config: SensorGAConfig, variant: str, strings: np.ndarray) -> FitnessModel:
    """The fitness model of one variant for one run's desirability strings."""
    return FitnessModel.from_strings(
        variant,
        strings,
        slot_regions(config.n_slots, config.region_start_deg),
        config.max_sensors,
        points=config.points,
        sensor_cost=config.sensor_cost,
        redundancy_penalty=config.redundancy_penalty,
        redundancy_within_deg=config.redundancy_within_deg,
    )


class SensorLayoutProblem:
    """The sensor GA as a :class:`~mkalpha_mj.evolve.steady_state.Problem` (paper §3).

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
        """One child of two tournament winners (:func:`~mkalpha_mj.evolve.bit_operators.breed`)."""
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
    """:func:`~mkalpha_mj.evolve.steady_state.run` for the sensor GA, specialised for speed.

    The same loop, the same random streams and the same result (best, history
    rows, final population and fitness, bit for bit; the tests compare the two
    on every variant), for ``batch_size=1`` without reseeding or checkpoints,
    which is how :func:`run_ga` and :func:`benchmark` run it. What differs is
    only how the work is done:

    * genomes are bit masks (gene ``i`` in bit ``i``) bred by
      :func:`~mkalpha_mj.evolve.bit_operators.breed_mask` from the same
      uniforms :func:`~mkalpha_mj.evolve.bit_operators.breed` draws, taken
      from the breeding stream ``_UNIFORM_BLOCK`` children at a time (numpy
      fills an array from the stream in the order of single calls);
    * every child is **evaluated** through a memo of
      :meth:`~mkalpha_mj.evolve.sensor_fitness.FitnessModel.fitness_one`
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

    def emit(evaluations: int, flush: bool) -> None:  # steady_state._emit_rows, no extras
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
        if pos + n_drawn > len(drawn):  # steady_state._Contestants: blocks of SELECT_BLOCK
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


# ------------------------------------------------------------------------ results
@dataclass(frozen=True)
class VariantResult:
    """One variant's GA run and its exact optimum.

    Attributes:
        variant: The fitness variant.
        genome: The GA's best genome string.
        layout: The same as a :class:`SensorLayout`.
        fitness: Its fitness (vectorised formula).
        optimum: The exact optimum by enumeration (all genomes with 1..max sensors).
        reached_optimum: Whether the GA's best ties the optimum (within 1e-9).
        paper_fitness: Fitness of the paper's genome under this variant.
        paper_optimal: Whether the paper's genome is among the optima.
        weights_for_paper: The nearest weights making the paper's genome optimal.
        history: The loop's history rows, every ``FINE_LOG_EVERY`` evaluations (or
            ``log_every`` when that does not divide it); ``history.csv`` keeps every
            ``log_every``-th.
        evaluations_to_optimum: The first logged evaluation count at which the best
            so far ties the exact optimum (``None`` if never).
        evaluations: Evaluations spent.
        seconds: Wall time of the GA run.
    """

    variant: str
    genome: str
    layout: SensorLayout
    fitness: float
    optimum: Optimum
    reached_optimum: bool
    paper_fitness: float
    paper_optimal: bool
    weights_for_paper: WeightsForGenome
    history: list[dict[str, Any]] = field(repr=False)
    evaluations_to_optimum: int | None
    evaluations: int
    seconds: float


@dataclass(frozen=True)
class SensorGAResult:
    """A whole run: the config, the run's strings and one result per variant."""

    config: SensorGAConfig
    seed: int
    strings: np.ndarray = field(repr=False)
    variants: tuple[VariantResult, ...]

    def by_variant(self, variant: str) -> VariantResult:
        """The result of one variant."""
        for v in self.variants:
            if v.variant == variant:
                return v
        raise ValueError(f"variant {variant!r} was not run")


def run_ga(
    config: SensorGAConfig,
    seed: int = 0,
    out_dir: str | Path | None = None,
    progress: Callable[[str], None] | None = None,
    figure_format: str = "png",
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
        progress: Called with a line of text every ``log_every`` evaluations.
        figure_format: ``png``, ``svg`` or ``pdf`` for the figures under ``out_dir``.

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
    results = []
    for variant in config.variants:
        model = build_model(config, variant, strings)
        problem = SensorLayoutProblem(model, config)

        def report(row: dict[str, Any], variant: str = variant) -> None:
            if progress is not None and row["evaluations"] % config.log_every == 0:
                progress(
                    f"ga {variant}: {row['evaluations']}/{config.evaluations} evaluations, "
                    f"best {row['best_fitness']:.4f}"
                )

        t0 = time.perf_counter()
        out = run_masks(problem, loop, child_seed(seed, 1, VARIANTS.index(variant)), history_fn=report)
        seconds = time.perf_counter() - t0
        best = genome_text(out.best)
        fit = float(model.fitness(genome_array(best))[0])
        optimum = exact_optimum(model)
        reached_at = next(
            (
                int(r["evaluations"])
                for r in out.history
                if r["best_fitness"] >= optimum.fitness - OPTIMUM_TOL
            ),
            None,
        )
        paper_fit = float(model.fitness(paper)[0]) if paper is not None else math.nan
        results.append(
            VariantResult(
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
        )
    result = SensorGAResult(config, seed, strings, tuple(results))
    if out_dir is not None:
        from mkalpha_mj.evolve.sensors_report import write_outputs

        write_outputs(result, Path(out_dir), figure_format)
    return result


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
    _int_in("draws", draws, 1, None)
    hits = 0
    for d in range(draws):
        rng = child_rng(check_seed(seed), 2, d)
        strings = draw_strings(config.region_weights, config.n_strings, rng)
        hits += genome in exact_optimum(build_model(config, variant, strings))
    return hits / draws


# ------------------------------------------------------------------------ benchmark
def benchmark(
    evaluations: int = 20_000, rounds: int = 3, seed: int = 0, with_deap: bool = True
) -> dict[str, float | None]:
    """GA speed, and its speed against the same GA written with DEAP (paper §3 settings).

    Both run the ``literal`` variant with population 200, tournament 3 and the
    paper's operators, on the same fitness terms, ``rounds`` times each,
    interleaved in this process; the ratio is the median of the per-round
    ratios (robust to load from other processes). Ours is :func:`run_masks`
    (what :func:`run_ga` runs: bit masks, each child evaluated through a memo
    of ``fitness_one``); the DEAP twin calls ``fitness_one`` for every child,
    as a DEAP user would. Without ``with_deap`` (DEAP is only in the ``test``
    extra) only this project's GA is timed.

    Returns:
        ``{"ga_evals_per_s": ..., "ga_vs_deap": ...}`` (``ga_vs_deap`` None without DEAP).
    """
    if with_deap:
        from mkalpha_mj.evolve.ga_deap import run_deap_ga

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
