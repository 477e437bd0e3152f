"""The one configuration tree (docs/decisions.md D6): every frozen setting that defines an episode.

:class:`RobotConfig` (the robot and its physics step, paper §2), :class:`TaskConfig`
(the explore episode, §4 and §7), :class:`ArenaConfig` (the procedural arenas, §4
and §6) and :class:`PlanarConfig` (the planar fidelity's settings), held together by
:class:`Scene`, which every evaluation takes whole; the run configs
(``EvolutionConfig``, ``ClimbConfig``, ``OnlineConfig``, ``CodesignConfig``) nest a
``Scene``. Plain data validated on construction, saved whole in every run's
``config.json`` and read back by :mod:`mkalpha_mj.util.overrides`; it knows
nothing of MuJoCo.
"""

from __future__ import annotations

import functools
import hashlib
from dataclasses import asdict, dataclass, field, replace
from typing import Any

from mkalpha_mj.util.safe_io import MAZE_SEED_MAX
from mkalpha_mj.world.checks import (
    check_counts,
    check_non_negative,
    check_positive,
    check_probabilities,
    check_range,
)
from mkalpha_mj.world.layout import (
    SIMULATED_MAX_SENSORS,
    SensorLayout,
    parse_layout,
)
from mkalpha_mj.world.robot import MIN_TIMESTEP_S, ROBOT_RADIUS_M, RobotConfig

__all__ = [
    "COLLISION_RULES",
    "FIDELITIES",
    "ROBOT_RADIUS_M",
    "STUDY_COLLISION_RULE",
    "ArenaConfig",
    "PlanarConfig",
    "RobotConfig",
    "Scene",
    "TaskConfig",
    "substeps",
]


MAX_DECISIONS = 100_000
"""Most decisions per episode (as ``--steps``)."""
MAX_WEIGHT = 1e6
"""Largest fitness weight (``area_weight``, ``collision_penalty``): with at most
:data:`MAX_DECISIONS` collisions and an area of a few square metres, every fitness stays finite."""
MAX_MAZE_CELLS = 101
"""Most maze rows or columns (and rooms)."""
MAX_OBJECTS = 1000
"""Most obstacles or loose objects of one kind."""
_ARENA_LENGTHS = (
    "maze_cell_m",
    "wall_height_m",
    "wall_thickness_m",
    "obstacle_radius_m",
    "obstacle_height_m",
    "moving_path_m",
    "box_width_m",
    "box_depth_m",
)



COLLISION_RULES = ("onset", "blocked")
"""The collision rules (docs/collision-rule.md): ``onset`` counts each onset of bumper
contact, ``blocked`` each forward or backward move stopped by contact."""

STUDY_COLLISION_RULE = "blocked"
"""The rule the study's new runs name (docs/collision-rule.md, "Why blocked is the study's
default"); :class:`TaskConfig`'s own default stays ``onset`` so committed runs reproduce."""

_TASK_ADDED_DEFAULTS: dict[str, Any] = {"collision_rule": "onset", "blocked_progress": 0.5}


@dataclass(frozen=True)
class TaskConfig:
    """Settings of the explore episode; the paper's numbers where it gives them.

    Attributes:
        decisions: Decisions per episode (600, §4 and §7).
        decision_period_s: Simulated time one decision lasts (this project's choice,
            0.25 s: 240 decisions a minute, 8 cm/s on average when moving; the
            wheel servos need that long to finish a 2 cm stop-and-go step
            cleanly at the 25 ms physics step).
        step_m: Distance of one forward or backward step (this project's choice, 2 cm).
        turn_deg_min: Smallest in-place turn per decision (10 degrees, §7).
        turn_deg_max: Largest in-place turn per decision (20 degrees, §7).
        min_range_m: Nearest distance the IR sensor detects (2 cm, §2).
        sensor_error_prob: Probability that a percept bit flips (assumed 2%).
        faulty_trigger_prob: Probability that a bit is spuriously set (assumed 1%).
        actuator_error_prob: Probability that the command is replaced by a random one (assumed 2%).
        cell_m: Side of an area cell (2 cm, one step: the unit of the paper's "area 254").
        area_weight: Fitness per area cell.
        collision_penalty: Fitness lost per collision (assumed 10 cells).
        collision_rule: What one collision is (docs/collision-rule.md): ``onset`` (each
            onset of bumper contact, the rule of every run committed before the field)
            or ``blocked`` (each forward or backward decision stopped by contact).
        blocked_progress: A forward or backward decision ending in contact is blocked when
            its progress along the commanded direction is below this share of ``step_m``.
    """

    decisions: int = 600
    decision_period_s: float = 0.25
    step_m: float = 0.02
    turn_deg_min: float = 10.0
    turn_deg_max: float = 20.0
    min_range_m: float = 0.02
    sensor_error_prob: float = 0.02
    faulty_trigger_prob: float = 0.01
    actuator_error_prob: float = 0.02
    cell_m: float = 0.02
    area_weight: float = 1.0
    collision_penalty: float = 10.0
    collision_rule: str = "onset"
    blocked_progress: float = 0.5

    def __post_init__(self) -> None:
        if self.collision_rule not in COLLISION_RULES:
            raise ValueError(
                f"unknown collision_rule {self.collision_rule!r}; choose one of {', '.join(COLLISION_RULES)}"
            )
        if isinstance(self.blocked_progress, bool) or not 0.0 < self.blocked_progress <= 1.0:
            raise ValueError(f"blocked_progress must be in (0, 1], got {self.blocked_progress!r}")
        check_counts(self, 1, "decisions")
        check_positive(self, "decision_period_s", "step_m", "cell_m")
        if not 0 < self.turn_deg_min <= self.turn_deg_max < 180:
            raise ValueError(
                f"turn range {self.turn_deg_min}..{self.turn_deg_max} deg must satisfy 0 < min <= max < 180"
            )
        check_probabilities(self, "sensor_error_prob", "faulty_trigger_prob", "actuator_error_prob")
        check_non_negative(self, "min_range_m", "area_weight", "collision_penalty")
        # physical ranges (docs/hardening.md, "Bounds"); the weights keep every fitness finite
        check_counts(self, 1, "decisions", high=MAX_DECISIONS)
        check_range(self, 1e-3, 60.0, "decision_period_s")
        check_range(self, 1e-5, 1.0, "step_m")
        check_range(self, 0.0, 1.0, "min_range_m")
        check_range(self, 1e-3, 1.0, "cell_m")
        check_range(self, 0.0, MAX_WEIGHT, "area_weight", "collision_penalty")

    def to_json(self) -> dict[str, Any]:
        """The settings as JSON-ready data; the collision-rule fields are left out at their
        defaults (``onset``), so earlier runs' ``config.json`` and scene keys still match."""
        return {k: v for k, v in asdict(self).items() if _TASK_ADDED_DEFAULTS.get(k, ...) != v}

    def noiseless(self) -> TaskConfig:
        """The same settings with every noise probability at zero."""
        return TaskConfig(
            **{
                **self.__dict__,
                "sensor_error_prob": 0.0,
                "faulty_trigger_prob": 0.0,
                "actuator_error_prob": 0.0,
            }
        )


def substeps(task: TaskConfig, robot: RobotConfig, timestep_s: float | None = None) -> int:
    """MuJoCo steps per decision; the decision period must be a whole number of timesteps.

    ``timestep_s`` overrides the robot's (the planar fidelity has its own).
    """
    dt = robot.timestep_s if timestep_s is None else timestep_s
    ratio = task.decision_period_s / dt
    n = round(ratio)
    if n < 1 or abs(ratio - n) > 1e-6:
        raise ValueError(
            f"decision_period_s={task.decision_period_s} is not a whole number of timesteps of {dt} s"
        )
    return int(n)


@dataclass(frozen=True)
class ArenaConfig:
    """Settings of the procedural arenas (the defaults are this project's choices;
    the paper gives only the outer sizes of box and complex).

    Attributes:
        maze_rows: labmaze grid height in cells (odd).
        maze_cols: labmaze grid width in cells (odd).
        maze_cell_m: Cell size; corridors are one cell wide.
        maze_rooms: Most rooms in the maze (3 to 5 cells a side).
        wall_height_m: Height of every wall.
        wall_thickness_m: Thickness of the box and complex arena walls.
        fixed_obstacles: Fixed obstacles in the maze's rooms.
        moving_obstacles: Obstacles sliding across the maze's rooms.
        obstacle_radius_m: Radius of the maze's cylindrical obstacles.
        obstacle_height_m: Height of obstacles (above the sensors at 5.5 cm).
        obstacle_speed_m_s: Speed of moving obstacles.
        moving_path_m: Length of a moving obstacle's path.
        loose_objects: Loose objects in the complex arena.
        start_clearance_m: Extra gap between the robot and anything at the start.
        box_width_m: Inner width (x) of the box arena (60 cm, this project's choice).
        box_depth_m: Inner depth (y) of the box arena (80 cm).
    """

    maze_rows: int = 11
    maze_cols: int = 13
    maze_cell_m: float = 0.20
    maze_rooms: int = 3
    wall_height_m: float = 0.15
    wall_thickness_m: float = 0.02
    fixed_obstacles: int = 3
    moving_obstacles: int = 2
    obstacle_radius_m: float = 0.03
    obstacle_height_m: float = 0.12
    obstacle_speed_m_s: float = 0.05
    moving_path_m: float = 0.30
    loose_objects: int = 3
    start_clearance_m: float = 0.01
    box_width_m: float = 0.60
    box_depth_m: float = 0.80

    def __post_init__(self) -> None:
        check_counts(self, 5, "maze_rows", "maze_cols")
        for name in ("maze_rows", "maze_cols"):
            if getattr(self, name) % 2 == 0:
                raise ValueError(f"{name} must be an odd number >= 5, got {getattr(self, name)}")
        check_positive(
            self,
            "maze_cell_m",
            "wall_height_m",
            "wall_thickness_m",
            "obstacle_radius_m",
            "obstacle_height_m",
            "moving_path_m",
            "box_width_m",
            "box_depth_m",
        )
        check_counts(self, 0, "maze_rooms", "fixed_obstacles", "moving_obstacles", "loose_objects")
        check_non_negative(self, "obstacle_speed_m_s", "start_clearance_m")
        # physical ranges (docs/hardening.md, "Bounds"): an arena MuJoCo can build
        check_counts(self, 5, "maze_rows", "maze_cols", high=MAX_MAZE_CELLS)
        check_counts(self, 0, "maze_rooms", high=MAX_MAZE_CELLS)
        check_counts(self, 0, "fixed_obstacles", "moving_obstacles", "loose_objects", high=MAX_OBJECTS)
        check_range(self, 1e-3, 10.0, *_ARENA_LENGTHS)
        check_range(self, 0.0, 10.0, "obstacle_speed_m_s", "start_clearance_m")

    def check_robot(self, diameter_m: float) -> None:
        """Refuse arena sizes that leave no room for a robot of ``diameter_m`` (a maze corridor
        must hold it with 2 cm to spare; the box must hold it with 1 cm around).

        Raises:
            ValueError: Naming the size and the robot's diameter.
        """
        if self.maze_cell_m < diameter_m + 0.02:
            raise ValueError(
                f"maze_cell_m={self.maze_cell_m} leaves no room for the {diameter_m:g} m robot in a corridor"
            )
        for name in ("box_width_m", "box_depth_m"):
            if getattr(self, name) < diameter_m + 0.02:
                raise ValueError(
                    f"{name}={getattr(self, name)} leaves no room for the {diameter_m:g} m robot"
                )

    def to_json(self) -> dict[str, Any]:
        """The settings as JSON-ready data; the box's size is left out at its default (it was
        fixed when results were committed), so earlier configs and scene keys still match."""
        return {k: v for k, v in asdict(self).items() if _ARENA_ADDED_DEFAULTS.get(k, ...) != v}


_ARENA_ADDED_DEFAULTS: dict[str, Any] = {"box_width_m": 0.60, "box_depth_m": 0.80}


FIDELITIES = ("wheeled", "planar")


@dataclass(frozen=True)
class PlanarConfig:
    """Settings of the planar fidelity (this project's choices, calibrated against ``wheeled``).

    Attributes:
        timestep_s: MuJoCo timestep; the decision period must be a whole number of them.
        omega: Natural frequency (rad/s) of the critically damped x, y and yaw servos.
        damping_ratio: Their damping ratio (1: critical).
        timeconst_s: Time constant of a first-order filter on each servo's target
            (0 for none), as on the wheeled model's wheel servos: the target glides.
        step_scale: A step moves the target by this share of ``TaskConfig.step_m``
            (calibrated: the planar step then covers what a wheeled one does).
        turn_scale: A turn moves the yaw target by this share of the drawn angle (calibrated).
        contact_timeconst_s: Time constant of the bumper's contacts (0: MuJoCo's
            default, which its safety clamp raises to twice the timestep). Set, it is
            used as given (``mjDSBL_REFSAFE``): the wheeled model's contacts act at
            2 x 25 ms = 50 ms, which a 50 ms planar step would otherwise double.
        lateral_damping: Damping (N s/m) of the chassis' sideways velocity in its own frame
            (0 for none): the wheels' grip, which keeps a wheeled robot from sliding
            sideways along a wall it pushes against.
    """

    timestep_s: float = 0.05
    omega: float = 20.0
    damping_ratio: float = 1.0
    timeconst_s: float = 0.0
    step_scale: float = 0.919
    turn_scale: float = 0.931
    contact_timeconst_s: float = 0.05
    lateral_damping: float = 0.0

    def __post_init__(self) -> None:
        check_positive(self, *(name for name in self.__dict__ if name not in _MAY_BE_ZERO))
        check_non_negative(self, *_MAY_BE_ZERO)
        check_range(self, MIN_TIMESTEP_S, 0.25, "timestep_s")
        check_range(self, 0.0, 1e6, *(name for name in self.__dict__ if name != "timestep_s"))
        if self.timestep_s > 0.25:
            raise ValueError(f"PlanarConfig.timestep_s={self.timestep_s} is above 0.25 s")


_MAY_BE_ZERO = ("timeconst_s", "contact_timeconst_s", "lateral_damping")


@dataclass(frozen=True)
class Scene:
    """Everything that defines an episode except the controller and the seed.

    Attributes:
        layout: Layout text form (genome, ``uniform`` or ``angles:...``), of at most
            :data:`~mkalpha_mj.world.layout.SIMULATED_MAX_SENSORS` sensors; the run configs hold
            theirs to ``robot.sensors`` (:meth:`check_robot_sensors`). A genome has one gene
            per slot of ``robot`` (:attr:`RobotConfig.n_slots`).
        arena: Arena name.
        arena_seed: Arena seed (the maze layout).
        task: Episode settings.
        robot: Robot and physics settings.
        arena_config: Arena settings.
        fidelity: The physics model, ``wheeled`` (the reference) or ``planar``.
        planar: The planar fidelity's settings (used when ``fidelity`` is ``planar``).
    """

    layout: str = "101000010000010"
    arena: str = "maze"
    arena_seed: int = 0
    task: TaskConfig = field(default_factory=TaskConfig)
    robot: RobotConfig = field(default_factory=RobotConfig)
    arena_config: ArenaConfig = field(default_factory=ArenaConfig)
    fidelity: str = "wheeled"
    planar: PlanarConfig = field(default_factory=PlanarConfig)

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "layout", parse_layout(self.layout, SIMULATED_MAX_SENSORS, self.robot.n_slots).spec
        )
        if not self.task.min_range_m < self.robot.sensor_cutoff_m:
            raise ValueError(
                f"task.min_range_m={self.task.min_range_m} must be below the sensor range "
                f"robot.sensor_cutoff_m={self.robot.sensor_cutoff_m}"
            )
        self.arena_config.check_robot(self.robot.diameter_m)
        if self.arena not in ("maze", "box", "complex"):
            raise ValueError(f"unknown arena {self.arena!r}; choose one of maze, box, complex")
        if self.fidelity not in FIDELITIES:
            raise ValueError(f"unknown fidelity {self.fidelity!r}; choose one of {', '.join(FIDELITIES)}")
        check_counts(self, 0, "arena_seed", high=MAZE_SEED_MAX)  # labmaze takes a C int
        substeps(self.task, self.robot, self.timestep_s)
        self.robot.thresholds(self.sensor_layout.n_sensors)  # one per sensor, if any

    def with_decisions(self, decisions: int) -> Scene:
        """This scene with episodes of ``decisions`` decisions (its ``task.decisions``)."""
        if decisions == self.task.decisions:
            return self
        return replace(self, task=replace(self.task, decisions=decisions))

    @property
    def planar_config(self) -> PlanarConfig | None:
        """The planar settings when the fidelity is ``planar``, else ``None``."""
        return self.planar if self.fidelity == "planar" else None

    @property
    def timestep_s(self) -> float:
        """The MuJoCo timestep of this fidelity."""
        return self.planar.timestep_s if self.fidelity == "planar" else self.robot.timestep_s

    @functools.cached_property
    def key(self) -> str:
        """A digest of the whole scene: the cache and the workers key on it (computed once: the
        scene is frozen, and the evaluator asks for it per evaluation).

        A wheeled scene's key is what it was before fidelities existed (committed
        provenance records it): robot fields added since are left out at their
        defaults; a planar scene's key adds the planar settings.
        """
        robot = self.robot.to_json()
        parts: tuple[Any, ...] = (
            self.layout,
            self.arena,
            self.arena_seed,
            sorted(self.task.to_json().items()),
            sorted(robot.items()),
            sorted(self.arena_config.to_json().items()),
        )
        if self.fidelity != "wheeled":
            parts = (*parts, self.fidelity, sorted(asdict(self.planar).items()))
        return hashlib.sha256(repr(parts).encode()).hexdigest()[:16]

    def check_robot_sensors(self, owner: str) -> None:
        """Refuse a layout of more sensors than the robot carries (``robot.sensors``), for
        ``owner`` (a run config: its controllers, files and firmware read an N-bit percept;
        docs/robots.md).

        Raises:
            ValueError: Naming the layout and its sensor count.
        """
        n = self.sensor_layout.n_sensors
        if n > self.robot.sensors:
            raise ValueError(
                f"{owner}: layout {self.layout!r} has {n} sensors; the robot carries at most "
                f"{self.robot.sensors} (robot.sensors)"
            )

    @functools.cached_property
    def sensor_layout(self) -> SensorLayout:
        """The parsed layout (parsed once: the scene is frozen)."""
        return parse_layout(self.layout, SIMULATED_MAX_SENSORS, self.robot.n_slots)

    def to_json(self) -> dict[str, Any]:
        """JSON-ready description."""
        return {
            "layout": self.layout,
            "arena": self.arena,
            "arena_seed": self.arena_seed,
            "task": self.task.to_json(),
            "robot": self.robot.to_json(),
            "arena_config": self.arena_config.to_json(),
            "fidelity": self.fidelity,
            **({"planar": asdict(self.planar)} if self.fidelity == "planar" else {}),
        }
