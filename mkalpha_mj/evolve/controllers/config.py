"""The settings of a controller evolution run, ``mkalpha evolve gp|nn`` (paper §4, §5, §6).

:class:`EvolutionConfig` is everything that defines a run (saved whole in its ``config.json``;
:func:`config_from_json` reads it back); the run itself is
:func:`mkalpha_mj.evolve.controllers.run.run_evolution`.

Budgets: ``smoke`` (3 generation equivalents of tiny episodes, seconds: tests),
``quick`` (20 generation equivalents of full episodes, minutes: ``make demo``
and the studies) and ``paper`` (1000 generation equivalents = 50,000
evaluations of 10 x 600 decisions, the paper's GP budget).

Two labelled choices (docs/decisions.md D12.2 and D12.4), each ``paper`` by default (the committed
results were made with it, and its ``config.json`` is unchanged):

* ``protocol``: ``paper`` (10 fixed training episodes) or ``resampled`` (fresh
  episodes every generation equivalent, the reported best chosen on a fixed
  validation set; :mod:`mkalpha_mj.evolve.controllers.problems`). A
  ``resampled`` run's ``best_controller.json`` is the validation champion, its
  provenance gives ``validation_fitness`` and ``training_fitness``, and
  ``history.csv`` gains ``count_rescored`` and ``validation_fitness``;
* ``search``: ``paper`` (Table 3 as it stands) or ``strong``, ours: a
  population of 100, reseeding after 200 evaluations without a new best
  (which fires within ``quick``'s 1000; the paper's ``reseed_after`` is the
  whole quick budget), and no two members with the same table
  (``unique_tables``: a child repeating a member's table is bred again;
  ``history.csv`` gains ``count_refused_repeats``, those refused after 20 tries).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any, ClassVar

from mkalpha_mj.controllers import gp, neural
from mkalpha_mj.evolve.config_tree import flat_scene_json, read_config_tree, split_scene
from mkalpha_mj.evolve.controllers.problems import Resampling
from mkalpha_mj.evolve.loop.contract import SteadyStateConfig
from mkalpha_mj.util.safe_io import short
from mkalpha_mj.world.checks import check_counts, check_flags
from mkalpha_mj.world.config import Scene

__all__ = [
    "BUDGETS",
    "PROTOCOLS",
    "SEARCHES",
    "EvolutionConfig",
    "config_from_json",
]

KINDS = ("gp", "nn")
GENERATION = 50  # evaluations per generation equivalent (the population of Table 3)
BUDGETS: dict[str, dict[str, int]] = {
    "smoke": {"evaluations": 150, "runs": 2, "steps": 60, "checkpoint_every": 50},
    "quick": {"evaluations": 1000, "runs": 10, "steps": 600},
    "scale": {"evaluations": 10_000, "runs": 10, "steps": 600},
    "paper": {"evaluations": 50_000, "runs": 10, "steps": 600},
}
"""Evaluation budgets: ``scale`` is 200 generation equivalents (the conclusive study's floor for a claim,
docs/decisions.md D12.7), ``paper``
Table 3's 1000."""
PROTOCOLS = ("paper", "resampled")
SEARCHES = ("paper", "strong")
STRONG_POPULATION = 100
STRONG_RESEED_AFTER = 200
"""The ``strong`` search: population 100 and reseeding after 200 evaluations (4 GE) without a new best."""
_ADDED_DEFAULTS: dict[str, Any] = {
    "protocol": "paper",
    "validation_runs": 10,
    "validate_top": 5,
    "search": "paper",
    "unique_tables": False,
    "fidelity": "wheeled",
}
"""Fields added after results were committed: left out of ``config.json`` at these values,
so an earlier run's file still matches its config (and its checkpoint's fingerprint);
``fidelity`` is the scene's, left out of the flat form (:meth:`EvolutionConfig.legacy_json`)."""
MAX_EVALUATIONS = 10**8
MAX_RUNS = 10_000
MAX_STEPS = 100_000


@dataclass(frozen=True)
class EvolutionConfig:
    """Everything that defines a controller evolution run (saved whole in ``config.json``).

    Attributes:
        kind: ``gp`` or ``nn``.
        budget: The preset it came from (``smoke``, ``quick``, ``paper`` or ``custom``).
        evaluations: Fitness evaluations in all (1000 generation equivalents of 50 = 50,000).
        runs: Episodes per evaluation (10, §4).
        steps: Decisions per episode (600, §4; the scene's ``task.decisions`` follows it).
        batch_size: Children bred per batch, evaluated in parallel (a loop setting,
            never the worker count, so results do not depend on the machine).
        reseed_after: Evaluations without a new best before random reseeding (§4).
        checkpoint_every: Evaluations between checkpoints.
        protocol: Training protocol: ``paper`` (fixed episodes) or ``resampled``.
        validation_runs: Validation episodes (``resampled``).
        validate_top: Members scored on validation at each GE boundary (``resampled``).
        search: Which search settings the config came from: ``paper`` (Table 3) or
            ``strong`` (ours; :meth:`preset` sets population, reseeding and ``unique_tables``).
        unique_tables: Refuse a child whose table equals a member's (``strong``).
        gp: GP settings (Table 3).
        nn: Neural-network settings (Table 3, §5).
        scene: The scene every fitness episode runs in: sensor layout, the training
            arena (the maze, §4) and its seed, episode settings (noise, primitives,
            fitness weights), robot, arena settings and the physics ``fidelity``
            (``wheeled``, the reference, or ``planar``).
    """

    FLAT_GROUPS: ClassVar[tuple[str, ...]] = ("scene",)
    """``--set layout=...`` and a flat ``config.json`` set the scene's keys."""

    kind: str = "gp"
    budget: str = "quick"
    evaluations: int = 1000
    runs: int = 10
    steps: int = 600
    batch_size: int = 10
    reseed_after: int = 1000
    checkpoint_every: int = 250
    protocol: str = "paper"
    validation_runs: int = 10
    validate_top: int = 5
    search: str = "paper"
    unique_tables: bool = False
    gp: gp.GPConfig = field(default_factory=gp.GPConfig)
    nn: neural.NNConfig = field(default_factory=neural.NNConfig)
    scene: Scene = field(default_factory=Scene)

    def __post_init__(self) -> None:
        self.scene.check_robot_sensors("EvolutionConfig")
        if self.kind not in KINDS:
            raise ValueError(f"unknown controller kind {self.kind!r}; choose gp or nn")
        if self.budget not in (*BUDGETS, "custom"):
            raise ValueError(f"unknown budget {self.budget!r}; choose {', '.join(BUDGETS)} or custom")
        if self.runs < 1 or self.steps < 1:
            raise ValueError(f"runs and steps must be positive, got {self.runs} and {self.steps}")
        if self.protocol not in PROTOCOLS:
            raise ValueError(f"unknown protocol {self.protocol!r}; choose {' or '.join(PROTOCOLS)}")
        if self.search not in SEARCHES:
            raise ValueError(f"unknown search {self.search!r}; choose {' or '.join(SEARCHES)}")
        if self.validation_runs < 1 or self.validate_top < 1:
            raise ValueError(
                f"validation_runs and validate_top must be positive, got {self.validation_runs} "
                f"and {self.validate_top}"
            )
        if self.runs > MAX_RUNS or self.steps > MAX_STEPS or self.evaluations > MAX_EVALUATIONS:
            raise ValueError(
                f"runs, steps and evaluations must be at most {MAX_RUNS}, {MAX_STEPS} and "
                f"{MAX_EVALUATIONS}, got {short(self.runs)}, {short(self.steps)} and "
                f"{short(self.evaluations)}"
            )
        check_counts(self, 1, "validation_runs", "validate_top", high=MAX_RUNS)
        check_counts(self, 1, "batch_size", "reseed_after", "checkpoint_every", high=MAX_EVALUATIONS)
        check_flags(self, "unique_tables")
        if self.search == "strong":  # the label means the settings (docs/hardening.md, "Bounds")
            strong = (STRONG_POPULATION, STRONG_RESEED_AFTER, True)
            given = (self.population, self.reseed_after, self.unique_tables)
            if given != strong:
                raise ValueError(
                    f"search strong means population {STRONG_POPULATION}, reseed_after "
                    f"{STRONG_RESEED_AFTER} and unique_tables true, got {given[0]}, {given[1]} and "
                    f"{str(given[2]).lower()}; use --search strong (its preset sets them)"
                )
        if self.evaluations < self.population:
            raise ValueError(
                f"budget of {self.evaluations} evaluations is smaller than the population ({self.population})"
            )
        if self.scene.task.decisions != self.steps:
            object.__setattr__(self, "scene", self.scene.with_decisions(self.steps))

    @property
    def population(self) -> int:
        """Population size of the chosen kind."""
        return self.gp.population_size if self.kind == "gp" else self.nn.population

    @property
    def tournament_size(self) -> int:
        """Tournament size of the chosen kind (5-10% of the population, Table 3)."""
        return self.gp.tournament_size if self.kind == "gp" else self.nn.tournament_size

    @classmethod
    def preset(cls, kind: str, budget: str, search: str = "paper", **overrides: Any) -> EvolutionConfig:
        """A budget preset, with the ``search`` settings (``paper`` or ``strong``), any field overridden
        (a scene field, ``layout=`` or ``fidelity=``, overrides the scene's; ``None`` is no override)."""
        if budget not in BUDGETS:
            raise ValueError(f"unknown budget {budget!r}; choose {', '.join(BUDGETS)}")
        if search not in SEARCHES:
            raise ValueError(f"unknown search {search!r}; choose {' or '.join(SEARCHES)}")
        values: dict[str, Any] = {"kind": kind, "budget": budget, "search": search, **BUDGETS[budget]}
        if search == "strong":
            values.update(
                reseed_after=STRONG_RESEED_AFTER,
                unique_tables=True,
                gp=gp.GPConfig(population_size=STRONG_POPULATION),
                nn=neural.NNConfig(population=STRONG_POPULATION, tournament_size=STRONG_POPULATION // 10),
            )
        values.update({k: v for k, v in overrides.items() if v is not None})
        return cls(**split_scene(values))

    def loop(self) -> SteadyStateConfig:
        """The steady-state loop's settings."""
        return SteadyStateConfig(
            population_size=self.population,
            tournament_size=self.tournament_size,
            evaluations=self.evaluations,
            batch_size=self.batch_size,
            reseed_after=self.reseed_after,
            log_every=GENERATION,
            checkpoint_every=self.checkpoint_every,
            unique_phenotypes=self.unique_tables,
        )

    def resampling(self, seed: int) -> Resampling | None:
        """The ``resampled`` protocol's settings for a run of ``seed`` (``None`` for ``paper``)."""
        if self.protocol != "resampled":
            return None
        return Resampling(int(seed), self.runs, GENERATION, self.validation_runs, self.validate_top)

    def to_json(self) -> dict[str, Any]:
        """The whole config as JSON-ready data, the scene nested (fields added after results
        were committed left out at their defaults)."""
        data = asdict(self)
        data["gp"] = self.gp.to_dict()
        data["scene"] = self.scene.to_json()
        for name, default in _ADDED_DEFAULTS.items():
            if name in data and data[name] == default:
                del data[name]
        return data

    def legacy_json(self) -> dict[str, Any]:
        """The config in the flat form of runs made before the scene was nested (the scene's
        fields at the top level; the checkpoint fingerprint and committed runs' reuse use it)."""
        data = {k: v for k, v in self.to_json().items() if k != "scene"}
        data.update(flat_scene_json(self.scene))
        for name, default in _ADDED_DEFAULTS.items():
            if name in data and data[name] == default:
                del data[name]
        return data


def config_from_json(data: dict[str, Any]) -> EvolutionConfig:
    """Rebuild a config saved by :meth:`EvolutionConfig.to_json` (or the flat form of
    :meth:`~EvolutionConfig.legacy_json`, of runs made before the scene was nested)."""
    return read_config_tree(EvolutionConfig(), data, ("kind", "budget", "gp", "nn"), "an evolution config")
