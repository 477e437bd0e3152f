"""The settings of a co-evolution run, ``mkalpha evolve codesign`` (docs/decisions.md D13).

:class:`CodesignConfig` is everything that defines a run (saved whole in its ``config.json``;
:func:`config_from_json` reads it back, :func:`parse_sensors` reads ``--sensors``); the
run itself is :func:`mkalpha_mj.evolve.codesign.run.run_codesign`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass, field, replace
from typing import Any, ClassVar

from mkalpha_mj.controllers import gp
from mkalpha_mj.evolve.codesign.ops import genome_of
from mkalpha_mj.evolve.config_tree import flat_scene_json, read_config_tree, split_scene
from mkalpha_mj.evolve.controllers.config import BUDGETS, GENERATION
from mkalpha_mj.evolve.loop.contract import SteadyStateConfig
from mkalpha_mj.util.safe_io import short
from mkalpha_mj.world.checks import check_counts, check_probabilities
from mkalpha_mj.world.config import Scene
from mkalpha_mj.world.layout import MAX_SENSORS, ROBOT_SENSORS

__all__ = [
    "CONTROLLERS",
    "CodesignConfig",
    "config_from_json",
    "parse_sensors",
]

CONTROLLERS = ("table", "gp")


@dataclass(frozen=True)
class CodesignConfig:
    """Everything that defines a co-evolution run (saved whole in ``config.json``).

    Attributes:
        budget: The preset it came from (``smoke``, ``quick``, ``scale``, ``paper`` or ``custom``).
        controller: ``table`` (2^N commands) or ``gp`` (an equation tree, §4).
        min_sensors: Fewest sensors of a layout (4: the robot's).
        max_sensors: Most sensors of a layout (4; at most 4, the scene's limit).
        evaluations: Fitness evaluations in all, as the GP counts them.
        runs: Training episodes per evaluation (10, §4).
        steps: Decisions per episode (600, §4; the scene's ``task.decisions`` follows it).
        batch_size: Children bred per batch (a loop setting, never the worker count).
        reseed_after: Evaluations without a new best before reseeding (the GP's).
        checkpoint_every: Evaluations between checkpoints (results do not depend on it).
        layout_crossover_prob: Chance of layout crossover when the parents' layouts differ
            (our choice: 0.5, so that controllers mostly cross within a layout).
        layout_mutation_prob: Chance of one layout mutation per child (our choice: 0.2,
            about the share of the GA's 0.9 per 15-gene genome per 4 genes changed).
        crossover_prob: Table crossover probability (Table 3: 0.95).
        table_mutation_prob: Chance of one one-entry change per table child (our choice: 0.5;
            a table has no other source of new commands).
        gp: GP settings (Table 3): population, tournament, tree variation.
        scene: The scene of every design but its layout, which each design sets
            (:meth:`design_scene`; ``scene.layout`` stays at its default and is not saved):
            the training arena (the maze, §4) and its seed, episode, robot and arena
            settings, and the fidelity (``wheeled``, the reference, or ``planar``).
    """

    FLAT_GROUPS: ClassVar[tuple[str, ...]] = ("scene",)
    """``--set fidelity=planar`` and ``--set task.x=...`` set the scene's keys."""

    budget: str = "quick"
    controller: str = "table"
    min_sensors: int = ROBOT_SENSORS
    max_sensors: int = ROBOT_SENSORS
    evaluations: int = 1000
    runs: int = 10
    steps: int = 600
    batch_size: int = 10
    reseed_after: int = 1000
    checkpoint_every: int = 250
    layout_crossover_prob: float = 0.5
    layout_mutation_prob: float = 0.2
    crossover_prob: float = 0.95
    table_mutation_prob: float = 0.5
    gp: gp.GPConfig = field(default_factory=gp.GPConfig)
    scene: Scene = field(default_factory=Scene)

    def __post_init__(self) -> None:
        self.scene.check_robot_sensors("CodesignConfig")
        if self.budget not in (*BUDGETS, "custom"):
            raise ValueError(f"unknown budget {self.budget!r}; choose {', '.join(BUDGETS)} or custom")
        if self.controller not in CONTROLLERS:
            raise ValueError(f"unknown controller {self.controller!r}; choose {' or '.join(CONTROLLERS)}")
        if self.scene.layout != Scene().layout:
            raise ValueError(
                f"scene.layout {short(self.scene.layout)} cannot be set: co-design evolves the layout"
            )
        carried = self.scene.robot.sensors
        if not 1 <= self.min_sensors <= self.max_sensors <= carried:
            raise ValueError(
                f"sensor count range {self.min_sensors}..{self.max_sensors} must lie within "
                f"1..{carried} (robot.sensors={carried})"
            )
        check_counts(self, 1, "runs", "steps", "batch_size", "checkpoint_every", "reseed_after")
        check_probabilities(
            self, "layout_crossover_prob", "layout_mutation_prob", "crossover_prob", "table_mutation_prob"
        )
        if self.evaluations < self.gp.population_size:
            raise ValueError(
                f"budget of {self.evaluations} evaluations is smaller than the population "
                f"({self.gp.population_size})"
            )
        if self.scene.task.decisions != self.steps:
            object.__setattr__(self, "scene", self.scene.with_decisions(self.steps))

    @classmethod
    def preset(cls, budget: str, **overrides: Any) -> CodesignConfig:
        """A budget preset (the GP's, :data:`~mkalpha_mj.evolve.controllers.config.BUDGETS`), overridden."""
        if budget not in BUDGETS:
            raise ValueError(f"unknown budget {budget!r}; choose {', '.join(BUDGETS)}")
        values: dict[str, Any] = {"budget": budget, **BUDGETS[budget]}
        values.update({k: v for k, v in overrides.items() if v is not None})
        return cls(**split_scene(values))

    @property
    def n_slots(self) -> int:
        """Slots on the robot's rim, ``floor(pi d / l)`` (15 for the paper's robot)."""
        return self.scene.robot.n_slots

    @property
    def sensors(self) -> str:
        """The sensor-count range as the CLI writes it (``4`` or ``2-4``)."""
        if self.min_sensors == self.max_sensors:
            return str(self.min_sensors)
        return f"{self.min_sensors}-{self.max_sensors}"

    def design_scene(self, slots: Sequence[int]) -> Scene:
        """The scene of a design with sensors on ``slots``."""
        return replace(self.scene, layout=genome_of(slots, self.n_slots))

    def loop(self) -> SteadyStateConfig:
        """The steady-state loop's settings (the GP's)."""
        return SteadyStateConfig(
            population_size=self.gp.population_size,
            tournament_size=self.gp.tournament_size,
            evaluations=self.evaluations,
            batch_size=self.batch_size,
            reseed_after=self.reseed_after,
            log_every=GENERATION,
            checkpoint_every=self.checkpoint_every,
        )

    def to_json(self) -> dict[str, Any]:
        """The whole config as JSON-ready data, the scene nested (without its unused layout)."""
        data = asdict(self)
        data["gp"] = self.gp.to_dict()
        data["scene"] = {k: v for k, v in self.scene.to_json().items() if k != "layout"}
        return data

    def legacy_json(self) -> dict[str, Any]:
        """The flat form of runs made before the scene was nested (the checkpoint fingerprint
        uses it, so a run checkpointed then still resumes)."""
        data = {k: v for k, v in self.to_json().items() if k != "scene"}
        flat = flat_scene_json(self.scene)
        del flat["layout"]
        return {**data, **flat}


def parse_sensors(text: str) -> tuple[int, int]:
    """``4`` or ``2-4`` as (min, max) sensors.

    Raises:
        ValueError: On anything else, or a range outside 1..8 (the robot's own count is
            checked by :class:`CodesignConfig`).
    """
    parts = text.split("-")
    if len(parts) not in (1, 2) or not all(p.isascii() and p.isdigit() and len(p) <= 2 for p in parts):
        raise ValueError(f"--sensors {short(text)}: give a count N or a range MIN-MAX, e.g. 4 or 2-4")
    lo, hi = int(parts[0]), int(parts[-1])
    if not 1 <= lo <= hi <= MAX_SENSORS:
        raise ValueError(f"--sensors {short(text)}: the range must lie within 1..{MAX_SENSORS}")
    return lo, hi


def config_from_json(data: dict[str, Any]) -> CodesignConfig:
    """Rebuild a config saved by :meth:`CodesignConfig.to_json`."""
    return read_config_tree(CodesignConfig(), data, ("budget", "controller", "gp"), "a codesign config")
