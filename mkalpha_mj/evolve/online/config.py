"""The settings of the on-line evolution, ``mkalpha online`` (paper §6, §7, ref. [5]).

:class:`OnlineConfig` holds every number of the method (:mod:`mkalpha_mj.evolve.online.evolution`
says what each does), with its stated default; it is saved whole in the run's ``config.json``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace
from typing import Any, ClassVar

from mkalpha_mj.controllers import gp
from mkalpha_mj.evolve.config_tree import flat_scene_json
from mkalpha_mj.world.checks import check_counts, check_non_negative
from mkalpha_mj.world.config import Scene
from mkalpha_mj.world.layout import PAPER_GENOME

__all__ = [
    "OnlineConfig",
]


@dataclass(frozen=True)
class OnlineConfig:
    """Settings of the on-line evolution (saved whole in ``config.json``).

    Attributes:
        minutes: Simulated minutes of the life (60, §7).
        population: GP individuals on the robot (Nordin and Banzhaf: about 30;
            this project allows 30 to 50).
        tournament_size: Individuals per tournament (4, Nordin and Banzhaf); the
            better half breeds, its children replace the worse half.
        slice_decisions: Decisions each contestant drives (assumed 5, about a
            second: "a few decisions").
        forward_pleasure: Fitness per forward command (1: one 2 cm step, the
            same unit as an offline area cell).
        backward_pleasure: Fitness per backward command (0: the paper's robot
            "finds pleasure in moving forward", §3).
        sensor_pain: Fitness lost per triggered sensor per decision (assumed 0.5).
        contact_pain: Fitness lost per decision with the bumper touching
            (assumed 2: pushing into a wall, where the IR sensors see nothing
            below 2 cm, costs more than the forward command earns, so it is
            worse than turning away).
        collision_pain: Fitness lost per collision onset (10, the offline
            ``TaskConfig.collision_penalty``).
        best_min_evaluations: Slices an individual needs before it can be the
            final best (assumed 3).
        gp: GP settings (Table 3; ``population_size`` is set to ``population``).
        scene: The life's scene: the arena (``complex``, §6) and its seed, the sensor
            layout (the paper's GA genome), episode settings (noise, primitives, decision
            period; ``task.decisions`` is set to ``minutes`` times the decisions per minute),
            robot and arena settings; the life runs under dm-control, so ``wheeled`` only.
    """

    FLAT_GROUPS: ClassVar[tuple[str, ...]] = ("scene",)
    """``--set arena=box`` and a flat ``config.json`` set the scene's keys."""

    minutes: int = 60
    population: int = 30
    tournament_size: int = 4
    slice_decisions: int = 5
    forward_pleasure: float = 1.0
    backward_pleasure: float = 0.0
    sensor_pain: float = 0.5
    contact_pain: float = 2.0
    collision_pain: float = 10.0
    best_min_evaluations: int = 3
    gp: gp.GPConfig = field(default_factory=gp.GPConfig)
    scene: Scene = field(default_factory=lambda: Scene(PAPER_GENOME, "complex"))

    def __post_init__(self) -> None:
        self.scene.check_robot_sensors("OnlineConfig")
        check_counts(self, 1, "minutes", "slice_decisions", "best_min_evaluations")
        check_counts(self, 0, "population", "tournament_size")  # the bounds: a tournament, below
        if self.scene.fidelity != "wheeled":
            raise ValueError(
                f"the on-line life runs in the wheeled model only, got fidelity {self.scene.fidelity!r}"
            )
        if self.tournament_size < 2 or self.tournament_size % 2:
            raise ValueError(
                f"tournament_size must be an even number >= 2 (half breed, half are replaced), "
                f"got {self.tournament_size}"
            )
        if self.population < self.tournament_size:
            raise ValueError(
                f"population {self.population} is smaller than a tournament of {self.tournament_size}"
            )
        check_non_negative(
            self, "forward_pleasure", "backward_pleasure", "sensor_pain", "contact_pain", "collision_pain"
        )
        task = self.scene.task
        per_minute = 60.0 / task.decision_period_s
        if abs(per_minute - round(per_minute)) > 1e-9:
            raise ValueError(
                f"decision_period_s={task.decision_period_s} does not divide a minute into whole decisions"
            )
        if self.gp.population_size != self.population:
            object.__setattr__(self, "gp", replace(self.gp, population_size=self.population))
        decisions = self.minutes * round(per_minute)
        if task.decisions != decisions:
            object.__setattr__(self, "scene", self.scene.with_decisions(decisions))

    @property
    def decisions_per_minute(self) -> int:
        """Decisions in one simulated minute (``60 / decision_period_s``)."""
        return round(60.0 / self.scene.task.decision_period_s)

    @property
    def decisions(self) -> int:
        """Decisions in the whole life."""
        return self.scene.task.decisions

    def to_json(self) -> dict[str, Any]:
        """The whole config as JSON-ready data, the scene nested."""
        data = asdict(self)
        data["gp"] = self.gp.to_dict()
        data["scene"] = self.scene.to_json()
        return data

    def legacy_json(self) -> dict[str, Any]:
        """The flat form of runs made before the scene was nested (the scene's fields at the top
        level, every robot field, no fidelity)."""
        data = {k: v for k, v in self.to_json().items() if k != "scene"}
        flat = flat_scene_json(self.scene, fidelity=False, planar=False)
        return {**data, **flat, "robot": self.scene.robot.every_field_json()}
