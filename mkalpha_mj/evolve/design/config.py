"""The settings of ``mkalpha design`` (docs/ceiling-and-design.md).

:class:`DesignConfig` is everything that defines a design run (saved whole in its
``config.json``): the scene (robot, arena, task; the layout's slot count and, unless
``sensors`` says otherwise, its sensor count define the layouts searched), the
successive-halving sizes (:class:`~mkalpha_mj.evolve.design.halving.HalvingConfig`) and, for
``--minutes``, the fixed rate that turns minutes into those sizes.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace
from math import comb
from typing import Any, ClassVar

from mkalpha_mj.evolve.config_tree import split_scene
from mkalpha_mj.evolve.design.halving import HalvingConfig, all_genomes, halving_schedule
from mkalpha_mj.world.checks import check_counts, check_non_negative, check_positive
from mkalpha_mj.world.config import Scene

__all__ = ["DESIGN_BUDGETS", "DesignConfig"]

DESIGN_BUDGETS: dict[str, dict[str, Any]] = {
    "smoke": {
        "steps": 40,
        "halving": {
            "evaluations": 2,
            "max_evaluations": 8,
            "runs": 1,
            "max_runs": 2,
            "validation_runs": 1,
            "max_validation_runs": 2,
            "final": 2,
            "final_evaluations": 24,
            "final_runs": 2,
            "final_validation_runs": 2,
            "confirm_runs": 2,
            "repeat_layouts": 4,
        },
    },
    "quick": {
        "steps": 200,
        "halving": {
            "evaluations": 2,
            "max_evaluations": 32,
            "runs": 1,
            "max_runs": 4,
            "validation_runs": 1,
            "max_validation_runs": 4,
            "final": 3,
            "final_evaluations": 300,
            "final_runs": 5,
            "final_validation_runs": 5,
            "confirm_runs": 10,
            "repeat_layouts": 16,
        },
    },
    "study": {
        "steps": 600,
        "halving": {
            "evaluations": 4,
            "max_evaluations": 256,
            "runs": 2,
            "max_runs": 10,
            "validation_runs": 2,
            "max_validation_runs": 10,
            "final": 4,
            "final_evaluations": 10_000,
            "final_runs": 10,
            "final_validation_runs": 10,
            "confirm_runs": 20,
            "repeat_layouts": 32,
        },
    },
}
"""``--budget`` presets. ``study``'s finalists get the ``scale`` budget of the GP runs
(10,000 evaluations of 10 episodes of 600 decisions)."""

MAX_SCALE = 1 << 20
"""The largest multiple of a preset's evaluations that ``--minutes`` sets."""


@dataclass(frozen=True)
class DesignConfig:
    """Everything that defines a design run (saved whole in ``config.json``).

    Attributes:
        budget: The preset it came from (``smoke``, ``quick``, ``study`` or ``custom``).
        sensors: Sensors per layout (0: as many as the scene's layout has).
        steps: Decisions per episode (the scene's ``task.decisions`` follows it).
        minutes: The time budget that set the halving's evaluations (0: none; the
            sizes are then the preset's or as set). Set once, when the run starts.
        decisions_per_second: The fixed rate that turns ``minutes`` into evaluations
            (decisions simulated per second, before the cache), recorded so that a
            resumed run and a rerun size themselves the same way.
        seconds_per_layout: The fixed cost of one layout's job besides its episodes (building
            its simulator, about 0.15 s here), counted in the plan the same way.
        candidates: Only these layouts (genome strings) enter, in this order (empty: every
            one of the C(slots, sensors)).
        halving: The successive halving's sizes.
        scene: Robot, arena and task of every episode (its robot's diameter gives the slots;
            its layout, unless ``sensors`` is set, the sensor count).
    """

    FLAT_GROUPS: ClassVar[tuple[str, ...]] = ("scene",)
    """``--set robot.diameter_m=...`` and ``--set task....`` set the scene's keys."""

    budget: str = "quick"
    sensors: int = 0
    steps: int = 200
    minutes: float = 0.0
    decisions_per_second: float = 4000.0
    seconds_per_layout: float = 0.2
    candidates: tuple[str, ...] = ()
    halving: HalvingConfig = field(default_factory=HalvingConfig)
    scene: Scene = field(default_factory=Scene)

    def __post_init__(self) -> None:
        if self.budget not in (*DESIGN_BUDGETS, "custom"):
            raise ValueError(f"unknown budget {self.budget!r}; choose {', '.join(DESIGN_BUDGETS)}")
        check_counts(self, 0, "sensors")
        check_counts(self, 1, "steps")
        check_non_negative(self, "minutes")
        check_positive(self, "decisions_per_second")
        check_non_negative(self, "seconds_per_layout")
        if not math.isfinite(self.minutes):
            raise ValueError(f"minutes must be a finite number, got {self.minutes!r}")
        self.scene.check_robot_sensors("DesignConfig")
        if self.sensors > self.slots:
            raise ValueError(f"sensors={self.sensors} do not fit on the robot's {self.slots} slots")
        # the layouts searched must be scenes of this robot (slots, sensor limit): one probe
        probe = "1" * self.n_sensors + "0" * (self.slots - self.n_sensors)
        replace(self.scene, layout=probe).check_robot_sensors("DesignConfig")
        self._check_candidates()
        if self.scene.task.decisions != self.steps:
            object.__setattr__(self, "scene", self.scene.with_decisions(self.steps))

    @classmethod
    def preset(cls, budget: str, **overrides: Any) -> DesignConfig:
        """A budget preset with fields overridden (``None`` is no override; a scene field
        overrides the scene's)."""
        if budget not in DESIGN_BUDGETS:
            raise ValueError(f"unknown budget {budget!r}; choose {', '.join(DESIGN_BUDGETS)}")
        p = DESIGN_BUDGETS[budget]
        values: dict[str, Any] = {
            "budget": budget,
            "steps": p["steps"],
            "halving": HalvingConfig(**p["halving"]),
        }
        values.update({k: v for k, v in overrides.items() if v is not None})
        return cls(**split_scene(values))

    # ------------------------------------------------------------ the layouts
    @property
    def slots(self) -> int:
        """Slots on the rim, ``floor(pi * d / l)`` of the robot's diameter and sensor unit width
        (paper §3; :attr:`~mkalpha_mj.world.config.RobotConfig.n_slots`, docs/robots.md)."""
        return self.scene.robot.n_slots

    @property
    def n_sensors(self) -> int:
        """Sensors per layout."""
        return self.sensors or self.scene.sensor_layout.n_sensors

    @property
    def n_layouts(self) -> int:
        """How many layouts enter: C(slots, sensors), or the candidates."""
        return len(self.candidates) if self.candidates else comb(self.slots, self.n_sensors)

    def universe(self) -> list[str]:
        """The layouts that enter, in order: the candidates, or every genome of
        :func:`~mkalpha_mj.evolve.design.halving.all_genomes`."""
        return list(self.candidates) if self.candidates else all_genomes(self.slots, self.n_sensors)

    def _check_candidates(self) -> None:
        object.__setattr__(self, "candidates", tuple(self.candidates))
        if len(set(self.candidates)) != len(self.candidates):
            raise ValueError("candidates: a layout is named twice")
        for g in self.candidates:
            if not isinstance(g, str):
                raise ValueError(f"candidates must be genome strings, got {g!r}")
            lay = replace(self.scene, layout=g).sensor_layout
            if lay.genome != g or lay.n_slots != self.slots or lay.n_sensors != self.n_sensors:
                raise ValueError(
                    f"candidate {g!r} is not a genome of {self.n_sensors} sensors on {self.slots} slots"
                )

    # ------------------------------------------------------------ the budget
    def planned_decisions(self) -> int:
        """Decisions the run plans to simulate before the cache: every round's training
        episodes and one validation set per layout, the repeated round 0, the finalists'
        full ceilings and their confirmations (both fidelities)."""
        h = self.halving
        rounds = halving_schedule(self.n_layouts, h)
        episodes = sum(r.planned_episodes() for r in rounds)
        if rounds:
            episodes += min(h.repeat_layouts, self.n_layouts) * (
                rounds[0].evaluations * rounds[0].runs + rounds[0].validation_runs
            )
        finalists = min(h.final, self.n_layouts)
        episodes += finalists * (h.final_evaluations * h.final_runs + h.final_validation_runs)
        episodes += finalists * 2 * h.confirm_runs
        return episodes * self.steps

    def planned_jobs(self) -> int:
        """Layout jobs the run plans: every round's layouts, the repeated round 0, the
        finalists' searches and their confirmations (two each)."""
        h = self.halving
        rounds = halving_schedule(self.n_layouts, h)
        repeat = min(h.repeat_layouts, self.n_layouts) if rounds else 0
        return sum(r.layouts for r in rounds) + repeat + 3 * min(h.final, self.n_layouts)

    def planned_seconds(self) -> float:
        """The plan's time at the fixed rates: decisions over ``decisions_per_second`` plus
        ``seconds_per_layout`` per layout job (one core, before the cache)."""
        return (
            self.planned_decisions() / self.decisions_per_second
            + self.planned_jobs() * self.seconds_per_layout
        )

    def sized_for_minutes(self, minutes: float) -> DesignConfig:
        """This config with its evaluations scaled to ``minutes`` at ``decisions_per_second``:
        round 0's evaluations, their cap and the finalists' evaluations all become ``k`` times
        this config's, ``k`` the largest integer whose plan (:meth:`planned_seconds`) fits.

        Raises:
            ValueError: When even ``k = 1`` does not fit (naming the minutes it needs).
        """
        if not (minutes > 0 and math.isfinite(minutes)):
            raise ValueError(f"--minutes must be a positive number, got {minutes!r}")
        budget = minutes * 60.0

        def scaled(k: int) -> DesignConfig:
            h = self.halving
            halving = replace(
                h,
                evaluations=h.evaluations * k,
                max_evaluations=h.max_evaluations * k,
                final_evaluations=h.final_evaluations * k,
            )
            return replace(self, halving=halving, minutes=float(minutes))

        if scaled(1).planned_seconds() > budget:
            need = scaled(1).planned_seconds() / 60.0
            raise ValueError(
                f"--minutes {minutes:g} is too short for {self.n_layouts} layouts at this budget: "
                f"it needs at least {need:.1f}"
            )
        lo, hi = 1, 2
        while hi <= MAX_SCALE and scaled(hi).planned_seconds() <= budget:
            lo, hi = hi, hi * 2
        hi = min(hi, MAX_SCALE + 1)
        while hi - lo > 1:
            mid = (lo + hi) // 2
            if scaled(mid).planned_seconds() <= budget:
                lo = mid
            else:
                hi = mid
        return scaled(lo)

    def to_json(self) -> dict[str, Any]:
        """The whole config as JSON-ready data, the scene nested."""
        return {
            **asdict(self),
            "candidates": list(self.candidates),
            "halving": asdict(self.halving),
            "scene": self.scene.to_json(),
        }
