"""The sensor GA's settings, fitness model and result records (paper §3, Table 1).

:class:`SensorGAConfig` (the paper's values as defaults, validated on construction),
:func:`build_model` (one variant's fitness model for a run's desirability strings) and
the result records :class:`VariantResult` and :class:`SensorGAResult`. The GA itself is
:mod:`mkalpha_mj.evolve.sensors.ga`, its files and figures
:mod:`mkalpha_mj.evolve.sensors.report`, the DEAP twin and the benchmark
:mod:`mkalpha_mj.benchmarks.ga_deap`.

Only the forward weight (0.7) is in the paper's text. The other seven
(:data:`DEFAULT_REGION_WEIGHTS`) are our assumption: desirability falling
linearly with the angle from forward, 0.15 per region, to 0.1 straight behind,
symmetric left and right. They are a config value, stated in every run's
``config.json`` and ``summary.md``; nothing was tuned to produce the paper's
genome.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field, fields, replace
from types import MappingProxyType
from typing import Any, ClassVar

import numpy as np

from mkalpha_mj.evolve.loop.bit_operators import (
    MUTATIONS,
)
from mkalpha_mj.evolve.sensors.fitness import (
    N_REGIONS,
    PAPER_POINTS,
    VARIANTS,
    FitnessModel,
    Optimum,
    slot_regions,
)
from mkalpha_mj.evolve.sensors.weights import WeightsForGenome
from mkalpha_mj.world.layout import (
    MAX_SENSORS,
    ROBOT_DIAMETER_M,
    ROBOT_SENSORS,
    SENSOR_UNIT_M,
    SensorLayout,
    n_slots,
)

__all__ = [
    "BUDGETS",
    "DEFAULT_REGION_WEIGHTS",
    "SensorGAConfig",
    "SensorGAResult",
    "VariantResult",
    "build_model",
    "parse_region_weights",
]

DEFAULT_REGION_WEIGHTS = (0.7, 0.55, 0.4, 0.25, 0.1, 0.25, 0.4, 0.55)
"""Desirability of regions 0..7 (forward, then counter-clockwise: front-left,
left, back-left, back, back-right, right, front-right). 0.7 forward is the
paper's (§3); the rest is our stated assumption (see the module docstring)."""

BUDGETS: Mapping[str, int] = MappingProxyType({"smoke": 4_000, "quick": 20_000, "paper": 200_000})
"""Fitness evaluations per variant for each budget preset (paper: Table 1)."""


@dataclass(frozen=True)
class SensorGAConfig:
    """Everything that defines a sensor-GA run; defaults are the paper's (§3, Table 1).

    Attributes:
        max_sensors: Sensors available (4, §2), 1 to
            :data:`~mkalpha_mj.world.layout.MAX_SENSORS`; fixed-count variants use exactly this many.
            Set as ``robot.sensors``.
        robot_diameter_m: Robot diameter ``d`` (10 cm). Set as ``robot.diameter_m``.
        sensor_size_m: Sensor unit width ``l`` (2 cm); slots = floor(pi d / l) = 15. Set as
            ``robot.sensor_unit_m``.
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
        variants: Fitness variants to run (see :mod:`~mkalpha_mj.evolve.sensors.fitness`).
        sensor_cost: Points charged per sensor by ``sensor_cost`` (assumed 0.5, the
            size of the rubric's -0.5).
        redundancy_penalty: Points charged per neighbouring pair by ``redundancy``
            (assumed 1.0, half a hit).
        redundancy_within_deg: Sensors closer than this are neighbouring (45, one
            region: adjacent slots, 24 deg apart, are; slots 48 deg apart are not).
        log_every: Evaluations per history row (1000).
        budget: Name of the preset the run came from (``custom`` when overridden).
    """

    KEY_ALIASES: ClassVar[Mapping[str, str]] = MappingProxyType(
        {
            "robot.diameter_m": "robot_diameter_m",
            "robot.sensor_unit_m": "sensor_size_m",
            "robot.sensors": "max_sensors",
        }
    )
    """The robot's keys, as every other command spells them (``--set robot.diameter_m=0.12``);
    the fields keep the names the committed runs' ``config.json`` has (docs/robots.md)."""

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
        int_in("max_sensors", self.max_sensors, 1, min(slots, MAX_SENSORS))
        int_in("n_strings", self.n_strings, 1, None)
        int_in("population_size", self.population_size, 2, None)
        int_in("tournament_size", self.tournament_size, 1, self.population_size)
        int_in("evaluations", self.evaluations, 1, None)
        int_in("log_every", self.log_every, 1, None)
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
        known = {f.name for f in fields(cls)}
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


def int_in(name: str, value: Any, low: int, high: int | None) -> None:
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
