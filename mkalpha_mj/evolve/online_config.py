"""The settings of the on-line evolution, ``mkalpha online`` (paper §6, §7, ref. [5]).

:class:`OnlineConfig` holds every number of the method (:mod:`mkalpha_mj.evolve.online`
says what each does), with its stated default; it is saved whole in the run's ``config.json``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np

from mkalpha_mj.arenas import ARENA_NAMES
from mkalpha_mj.config import ArenaConfig, RobotConfig, TaskConfig
from mkalpha_mj.controllers import gp
from mkalpha_mj.layout import PAPER_GENOME, parse_layout

__all__ = [
    "OnlineConfig",
]


@dataclass(frozen=True)
class OnlineConfig:
    """Settings of the on-line evolution (saved whole in ``config.json``).

    Attributes:
        minutes: Simulated minutes of the life (60, §7).
        arena: Arena of the life (``complex``, §6).
        arena_seed: Arena seed.
        layout: Sensor layout (the paper's GA genome).
        population: GP individuals on the robot (Nordin and Banzhaf: about 30;
            the issue allows 30 to 50).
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
        task: Episode settings (noise, primitives, decision period; ``decisions``
            is set to ``minutes`` times the decisions per minute).
        robot: Robot and physics settings.
        arena_config: Arena settings.
    """

    minutes: int = 60
    arena: str = "complex"
    arena_seed: int = 0
    layout: str = PAPER_GENOME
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
    task: TaskConfig = field(default_factory=TaskConfig)
    robot: RobotConfig = field(default_factory=RobotConfig)
    arena_config: ArenaConfig = field(default_factory=ArenaConfig)

    def __post_init__(self) -> None:
        for name in ("minutes", "population", "tournament_size", "slice_decisions", "best_min_evaluations"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
                raise ValueError(f"{name} must be an integer, got {value!r}")
        if self.minutes < 1:
            raise ValueError(f"minutes must be at least 1, got {self.minutes}")
        if self.arena not in ARENA_NAMES:
            raise ValueError(f"unknown arena {self.arena!r}; choose one of {', '.join(ARENA_NAMES)}")
        object.__setattr__(self, "layout", parse_layout(self.layout).spec)
        if self.tournament_size < 2 or self.tournament_size % 2:
            raise ValueError(
                f"tournament_size must be an even number >= 2 (half breed, half are replaced), "
                f"got {self.tournament_size}"
            )
        if self.population < self.tournament_size:
            raise ValueError(
                f"population {self.population} is smaller than a tournament of {self.tournament_size}"
            )
        if self.slice_decisions < 1:
            raise ValueError(f"slice_decisions must be at least 1, got {self.slice_decisions}")
        if self.best_min_evaluations < 1:
            raise ValueError(f"best_min_evaluations must be at least 1, got {self.best_min_evaluations}")
        for name in (
            "forward_pleasure",
            "backward_pleasure",
            "sensor_pain",
            "contact_pain",
            "collision_pain",
        ):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be a non-negative number, got {value!r}")
        per_minute = 60.0 / self.task.decision_period_s
        if abs(per_minute - round(per_minute)) > 1e-9:
            raise ValueError(
                f"decision_period_s={self.task.decision_period_s} does not divide a minute "
                "into whole decisions"
            )
        if self.gp.population_size != self.population:
            object.__setattr__(self, "gp", replace(self.gp, population_size=self.population))
        decisions = self.minutes * round(per_minute)
        if self.task.decisions != decisions:
            object.__setattr__(self, "task", replace(self.task, decisions=decisions))

    @property
    def decisions_per_minute(self) -> int:
        """Decisions in one simulated minute (``60 / decision_period_s``)."""
        return round(60.0 / self.task.decision_period_s)

    @property
    def decisions(self) -> int:
        """Decisions in the whole life."""
        return self.task.decisions

    def to_json(self) -> dict[str, Any]:
        """The whole config as JSON-ready data."""
        data = asdict(self)
        data["gp"] = self.gp.to_dict()
        return data
