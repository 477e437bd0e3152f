"""The settings of a hill-climbing run, ``mkalpha evolve climb`` (docs/decisions.md D12.1).

:class:`ClimbConfig` is everything that defines a climb (saved whole in its ``config.json``);
the algorithm is :func:`mkalpha_mj.evolve.climb.search.hill_climb`, the run that writes its files
:func:`mkalpha_mj.evolve.climb.run.run_climb`.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any, ClassVar

from mkalpha_mj.evolve.config_tree import flat_scene_json, split_scene
from mkalpha_mj.world.checks import check_counts
from mkalpha_mj.world.config import PlanarConfig, Scene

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
"""The evolution budgets (:data:`mkalpha_mj.evolve.controllers.config.BUDGETS`), so a climb and a GP
run of the same budget spend the same evaluations on the same episodes."""


@dataclass(frozen=True)
class ClimbConfig:
    """Everything that defines a hill-climbing run (saved whole in ``config.json``).

    Attributes:
        budget: The preset it came from (``smoke``, ``quick``, ``paper`` or ``custom``).
        evaluations: Tables scored in all (starts included).
        runs: Training episodes per evaluation (10, §4).
        steps: Decisions per episode (600, §4; the scene's ``task.decisions`` follows it).
        batch_size: Neighbours scored per batch (see the module docstring).
        random_starts: Restart from random tables once the given starts are climbed.
        checkpoint_every: Evaluations between checkpoints (results do not depend on it).
        scene: The scene every training episode runs in (layout, arena, episode, robot
            and arena settings, fidelity).
    """

    FLAT_GROUPS: ClassVar[tuple[str, ...]] = ("scene",)
    """``--set layout=...`` and a flat ``config.json`` set the scene's keys."""

    budget: str = "quick"
    evaluations: int = 1000
    runs: int = 10
    steps: int = 600
    batch_size: int = 10
    random_starts: bool = True
    checkpoint_every: int = 250
    scene: Scene = field(default_factory=Scene)

    def __post_init__(self) -> None:
        self.scene.check_robot_sensors("ClimbConfig")
        if self.budget not in (*CLIMB_BUDGETS, "custom"):
            raise ValueError(f"unknown budget {self.budget!r}; choose {', '.join(CLIMB_BUDGETS)}")
        check_counts(self, 1, "evaluations", "runs", "steps", "batch_size", "checkpoint_every")
        if self.scene.task.decisions != self.steps:
            object.__setattr__(self, "scene", self.scene.with_decisions(self.steps))

    @classmethod
    def preset(cls, budget: str, **overrides: Any) -> ClimbConfig:
        """A budget preset with any field overridden (a scene field, ``layout=`` or ``fidelity=``,
        overrides the scene's; ``None`` is no override)."""
        if budget not in CLIMB_BUDGETS:
            raise ValueError(f"unknown budget {budget!r}; choose {', '.join(CLIMB_BUDGETS)}")
        values: dict[str, Any] = {"budget": budget, **CLIMB_BUDGETS[budget]}
        values.update({k: v for k, v in overrides.items() if v is not None})
        return cls(**split_scene(values))

    def to_json(self) -> dict[str, Any]:
        """The whole config as JSON-ready data, the scene nested."""
        return {**asdict(self), "scene": self.scene.to_json()}

    def legacy_json(self) -> dict[str, Any]:
        """The flat form of climbs made before the scene was nested (the scene's fields at the
        top level; planar settings only where they differ from the defaults, which climbs made
        then always had; the checkpoint fingerprint uses it)."""
        data = {k: v for k, v in self.to_json().items() if k != "scene"}
        return {**data, **flat_scene_json(self.scene, planar=self.scene.planar != PlanarConfig())}
