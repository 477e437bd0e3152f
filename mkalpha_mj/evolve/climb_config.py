"""The settings of a hill-climbing run, ``mkalpha evolve climb`` (issue 13 item 1).

:class:`ClimbConfig` is everything that defines a climb (saved whole in its ``config.json``);
the algorithm is :func:`mkalpha_mj.evolve.hill_climb.hill_climb`, the run that writes its files
:func:`mkalpha_mj.evolve.climb_run.run_climb`.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

from mkalpha_mj.config import ArenaConfig, RobotConfig, TaskConfig
from mkalpha_mj.layout import parse_layout
from mkalpha_mj.rollout import Scene

__all__ = [
    "CLIMB_BUDGETS",
    "ClimbConfig",
]

CLIMB_BUDGETS: dict[str, dict[str, int]] = {
    "smoke": {"evaluations": 150, "runs": 2, "steps": 60},
    "quick": {"evaluations": 1000, "runs": 10, "steps": 600},
    "scale": {"evaluations": 10_000, "runs": 10, "steps": 600},
    "paper": {"evaluations": 50_000, "runs": 10, "steps": 600},
}
"""The evolution budgets (:data:`mkalpha_mj.evolve.controller_config.BUDGETS`), so a climb and a GP
run of the same budget spend the same evaluations on the same episodes."""


@dataclass(frozen=True)
class ClimbConfig:
    """Everything that defines a hill-climbing run (saved whole in ``config.json``).

    Attributes:
        budget: The preset it came from (``smoke``, ``quick``, ``paper`` or ``custom``).
        layout: Sensor layout (genome string, ``uniform`` or ``angles:...``).
        evaluations: Tables scored in all (starts included).
        runs: Training episodes per evaluation (10, §4).
        steps: Decisions per episode (600, §4).
        arena: The training arena.
        arena_seed: Which maze.
        batch_size: Neighbours scored per batch (see the module docstring).
        random_starts: Restart from random tables once the given starts are climbed.
        checkpoint_every: Evaluations between checkpoints (results do not depend on it).
        task: Episode settings.
        robot: Robot and physics settings.
        arena_config: Arena settings.
    """

    budget: str = "quick"
    layout: str = "101000010000010"
    evaluations: int = 1000
    runs: int = 10
    steps: int = 600
    arena: str = "maze"
    arena_seed: int = 0
    batch_size: int = 10
    random_starts: bool = True
    checkpoint_every: int = 250
    task: TaskConfig = field(default_factory=TaskConfig)
    robot: RobotConfig = field(default_factory=RobotConfig)
    arena_config: ArenaConfig = field(default_factory=ArenaConfig)
    fidelity: str = "wheeled"

    def __post_init__(self) -> None:
        if self.budget not in (*CLIMB_BUDGETS, "custom"):
            raise ValueError(f"unknown budget {self.budget!r}; choose {', '.join(CLIMB_BUDGETS)}")
        object.__setattr__(self, "layout", parse_layout(self.layout).spec)
        if min(self.evaluations, self.runs, self.steps, self.batch_size, self.checkpoint_every) < 1:
            raise ValueError(
                "evaluations, runs, steps, batch_size and checkpoint_every must be positive, got "
                f"{self.evaluations}, {self.runs}, {self.steps}, {self.batch_size}, {self.checkpoint_every}"
            )
        if self.task.decisions != self.steps:
            object.__setattr__(self, "task", TaskConfig(**{**asdict(self.task), "decisions": self.steps}))

    @classmethod
    def preset(cls, budget: str, **overrides: Any) -> ClimbConfig:
        """A budget preset with any field overridden."""
        if budget not in CLIMB_BUDGETS:
            raise ValueError(f"unknown budget {budget!r}; choose {', '.join(CLIMB_BUDGETS)}")
        values: dict[str, Any] = {"budget": budget, **CLIMB_BUDGETS[budget]}
        values.update({k: v for k, v in overrides.items() if v is not None})
        return cls(**values)

    def scene(self) -> Scene:
        """The scene every training episode runs in."""
        return Scene.of(self)

    def to_json(self) -> dict[str, Any]:
        """The whole config as JSON-ready data."""
        return {**asdict(self), "robot": self.robot.to_json()}
