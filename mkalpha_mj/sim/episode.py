"""The explore episode's semantics, shared by the dm-control task and the fast engine (paper §4).

One episode: the robot starts at a random pose in the free area of the arena
and makes ``decisions`` (600) decisions. At each decision it reads its digital
percepts, its controller answers a command (0 forward, 1 turn right, 2 turn
left, 3 backward), and the command is executed as the paper's motion
primitive over one decision period. "Each percept evaluation is considered as
a step irrespective of any manifestation of change in the state of the robot."

This module holds everything about an episode that is not physics:

* **Percepts** (docs/design.md, "Percepts"): sensor k is 1 when its rangefinder reads a distance
  ``d`` with ``min_range_m <= d < cutoff`` (2 cm to 10 cm); the percept number
  is ``sum(bit_k << k)``.
* **Noise** (§4: "sensor error probability, actuator error probability, faulty
  triggers"), each a config field: each bit flips with ``sensor_error_prob``;
  then each bit is spuriously set with ``faulty_trigger_prob``; the command is
  replaced by a uniformly random one with ``actuator_error_prob``. The noisy
  percept is what the controller sees, and what the metrics count.
* **Motion primitives** (§2, §7): at each decision both wheel servos get a
  target angle relative to where the wheels are: forward and backward turn
  both wheels by one step (2 cm) of tyre travel; a turn drives the wheels in
  opposite senses by the arc of an in-place rotation through an angle drawn
  uniformly from 10 to 20 degrees for that decision. The servos reach the
  target and stop within the decision period, so each primitive starts and
  ends near rest, as the robot's stop-and-go firmware does.
* **Metrics**: area covered (distinct grid cells of side ``cell_m`` occupied by
  the robot's centre at the end of each decision), collisions (under
  ``TaskConfig.collision_rule``, docs/collision-rule.md: onsets of bumper
  contact, see :class:`CollisionTracker`, or forward and backward moves stopped
  by contact, see :func:`blocked_move`), critical decisions (decisions with any
  percept set), encountered cases (distinct percept numbers seen), and the
  behaviour counts of :data:`BEHAVIOUR_COUNTS`.
* **Fitness** (§4, "weighted multi-objective"): ``area_weight * area_cells -
  collision_penalty * collisions``; it equals the episode's summed reward.

Every random quantity of an episode is drawn up front by :func:`draw_episode`
from one integer episode seed, in a fixed order (placement, then noise), so an
episode is a pure function of (controller, layout, arena, configs, seed).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from mkalpha_mj.sim.behaviour import DESCRIPTOR_COLUMNS
from mkalpha_mj.sim.collisions import (
    BEHAVIOUR_COUNTS,
    BehaviourCounter,
    CollisionTracker,
    blocked_move,
)
from mkalpha_mj.world.arenas import Arena
from mkalpha_mj.world.config import ROBOT_RADIUS_M, RobotConfig, TaskConfig
from mkalpha_mj.world.placement import EpisodePlacement, moving_positions, place_episode
from mkalpha_mj.world.seeding import check_seed, tagged_rng

__all__ = [
    "BEHAVIOUR_COUNTS",
    "COMMANDS",
    "DESCRIPTOR_COLUMNS",
    "METRIC_COLUMNS",
    "SCALAR_COLUMNS",
    "BehaviourCounter",
    "CollisionTracker",
    "EpisodeDraws",
    "EpisodeMetrics",
    "EpisodeResult",
    "blocked_move",
    "command_increments",
    "draw_episode",
    "draw_substeps",
    "failed_fitness",
    "motion_metrics",
    "percept_number",
    "wheel_increments",
]

COMMANDS = ("forward", "turn_right", "turn_left", "backward")


def wheel_increments(task: TaskConfig, robot: RobotConfig) -> tuple[float, float]:
    """Wheel angle increments (rad) of the primitives.

    Returns:
        ``(step, per_deg)``: a forward step turns both wheels by ``+step`` (backward
        by ``-step``); an in-place turn by ``a`` degrees turns the wheels by
        ``(+a, -a) * per_deg`` (turn right) or ``(-a, +a) * per_deg`` (turn left),
        both times :attr:`RobotConfig.motor_gain`.
    """
    gain = robot.motor_gain  # 1.0 by default: x 1.0 is exact, so default results are unchanged
    step = task.step_m / robot.wheel_radius_m * gain
    per_deg = math.radians(1.0) * (robot.wheel_track_m / 2) / robot.wheel_radius_m * gain
    return step, per_deg


def command_increments(command: int, turn_deg: float, step: float, per_deg: float) -> tuple[float, float]:
    """(left, right) wheel angle increments of one command (turn right = clockwise from above)."""
    if command == 0:
        return step, step
    if command == 3:
        return -step, -step
    w = turn_deg * per_deg
    return (w, -w) if command == 1 else (-w, w)


def percept_number(ranges: np.ndarray, min_range: float, cutoff: float | Sequence[float]) -> int:
    """The noiseless percept number of rangefinder readings (bit k = sensor k): sensor ``k``
    triggers at ``min_range <= d < cutoff`` (one cutoff, or one per sensor:
    :meth:`~mkalpha_mj.world.config.RobotConfig.thresholds`)."""
    cut = [float(cutoff)] * len(ranges) if isinstance(cutoff, (int, float)) else list(cutoff)
    p = 0
    for k, d in enumerate(ranges):
        if min_range <= d < cut[k]:
            p |= 1 << k
    return p


JITTER_TAG = 14
"""Tag of the decision-jitter stream (``SeedSequence([seed, 14])``): drawn apart from
:func:`draw_episode`'s stream, so a scene without jitter draws exactly as before."""


def draw_substeps(seed: int, n_sub: int, jitter: float, decisions: int) -> np.ndarray | None:
    """MuJoCo steps of each decision under decision jitter (``None`` without jitter).

    Decision ``t`` lasts ``max(1, round(n_sub * (1 + u_t)))`` steps, ``u_t`` uniform in
    ``[-jitter, jitter]`` (:attr:`~mkalpha_mj.world.config.RobotConfig.decision_jitter`).
    """
    if jitter == 0:
        return None
    u = tagged_rng(check_seed(seed, "episode seed"), JITTER_TAG).uniform(-jitter, jitter, size=decisions)
    return np.maximum(1, np.rint(n_sub * (1.0 + u))).astype(np.int64)


@dataclass(frozen=True)
class EpisodeDraws:
    """Everything random about one episode, drawn up front from its seed.

    Attributes:
        seed: The episode seed.
        placement: Start pose of the robot and the obstacles.
        flip_mask: (decisions + 1,) bits to flip in the percept number at each decision.
        spurious_mask: (decisions + 1,) bits spuriously set at each decision.
        override: (decisions,) random command that replaces the controller's, or -1.
        turn_deg: (decisions,) turn angle used if the decision is a turn.
        movers: Indices (in ``Arena.obstacles``) of the moving obstacles.
        mover_xy: (decisions, len(movers), 2) their positions during each decision.
    """

    seed: int
    placement: EpisodePlacement
    flip_mask: np.ndarray
    spurious_mask: np.ndarray
    override: np.ndarray
    turn_deg: np.ndarray
    movers: tuple[int, ...] = ()
    mover_xy: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 2)))


def draw_episode(
    arena: Arena, n_sensors: int, task: TaskConfig, seed: int, robot_radius_m: float = ROBOT_RADIUS_M
) -> EpisodeDraws:
    """Draw one episode's placement and noise from its integer seed (fixed order), for a robot
    of ``robot_radius_m`` (MKalpha's by default)."""
    rng = np.random.default_rng(np.random.SeedSequence(check_seed(seed, "episode seed")))
    placement = place_episode(arena, rng, robot_radius_m=robot_radius_m)
    rows = task.decisions + 1
    weights = 1 << np.arange(n_sensors)
    flips = rng.random((rows, n_sensors)) < task.sensor_error_prob
    spurious = rng.random((rows, n_sensors)) < task.faulty_trigger_prob
    act_error = rng.random(task.decisions) < task.actuator_error_prob
    act_random = rng.integers(0, len(COMMANDS), size=task.decisions)
    turn = rng.uniform(task.turn_deg_min, task.turn_deg_max, size=task.decisions)
    movers = tuple(i for i, o in enumerate(arena.obstacles) if o.motion == "moving")
    track = np.stack(
        [moving_positions(arena, placement, t * task.decision_period_s) for t in range(task.decisions)]
    )
    return EpisodeDraws(
        seed=int(seed),
        placement=placement,
        flip_mask=(flips @ weights).astype(np.int64),
        spurious_mask=(spurious @ weights).astype(np.int64),
        override=np.where(act_error, act_random, -1).astype(np.int64),
        turn_deg=turn,
        movers=movers,
        mover_xy=np.ascontiguousarray(track[:, list(movers), :]),
    )


def failed_fitness(task: TaskConfig) -> float:
    """The documented worst fitness of an episode whose physics blew up (NaN or a
    MuJoCo warning): a collision every decision and no area, below any real outcome."""
    return -task.collision_penalty * task.decisions - task.area_weight


SCALAR_COLUMNS = (
    "area_cells",
    "area_m2",
    "collisions",
    "critical_decisions",
    "encountered_cases",
    "decisions",
    "fitness",
    "failed",
)
"""The scalar outcome of an episode (after ``seed``): the fitness cache's journal records these."""

METRIC_COLUMNS = (*SCALAR_COLUMNS, *DESCRIPTOR_COLUMNS)
"""The metrics of an episode in table-column order (after ``seed``)."""


@dataclass(frozen=True)
class EpisodeResult:
    """The scalar outcome of one episode (§4: "collisions, critical decisions, area
    covered, encountered cases ... are recorded at each step"), plus the percepts it
    consulted (what the fitness cache needs).

    Attributes:
        seed: Episode seed.
        area_cells: Distinct cells entered by the robot's centre at decision ends.
        area_m2: The same in square metres.
        collisions: Collisions under the task's ``collision_rule``.
        critical_decisions: Decisions with any percept set.
        encountered_cases: Distinct percept numbers seen.
        decisions: Decisions made.
        fitness: ``area_weight * area_cells - collision_penalty * collisions``, or
            :func:`failed_fitness` when ``failed``.
        failed: Whether the physics blew up.
        consulted: Percept numbers in the order the controller first consulted them.
        behaviour: The :data:`BEHAVIOUR_COUNTS` (empty only for a result read from a fitness
            cache journal written before they were recorded).
    """

    seed: int
    area_cells: int
    area_m2: float
    collisions: int
    critical_decisions: int
    encountered_cases: int
    decisions: int
    fitness: float
    failed: bool = False
    consulted: tuple[int, ...] = ()
    behaviour: tuple[int, ...] = ()

    def row(self) -> dict[str, Any]:
        """The metrics as a flat dict (one table row): ``seed``, then :data:`METRIC_COLUMNS`
        (the descriptors NaN when :attr:`behaviour` was not recorded)."""
        from mkalpha_mj.sim.behaviour import episode_descriptors

        row: dict[str, Any] = {k: getattr(self, k) for k in ("seed", *SCALAR_COLUMNS)}
        row.update(episode_descriptors(self.behaviour, self.decisions))
        return row


@dataclass(frozen=True)
class EpisodeMetrics(EpisodeResult):
    """The per-episode record: the :class:`EpisodeResult` and, for a fully recorded
    episode, the per-decision arrays.

    Attributes:
        trajectory: (decisions + 1, 3) x, y, yaw of the robot at each decision boundary.
        commands: (decisions,) commands executed (after actuator noise).
        percepts: (decisions,) noisy percept numbers the controller saw.
        collision_steps: Decision indices counted as collisions under the rule (onsets, or
            blocked moves).
        in_contact: (decisions,) whether the bumper was in a collision (touching, not yet
            released) at the end of each decision.
    """

    trajectory: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    commands: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    percepts: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    collision_steps: tuple[int, ...] = ()
    in_contact: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))

    def result(self) -> EpisodeResult:
        """The scalar outcome alone, without the per-decision arrays."""
        return EpisodeResult(**{f.name: getattr(self, f.name) for f in fields(EpisodeResult)})


def motion_metrics(m: EpisodeMetrics, task: TaskConfig) -> dict[str, float | int]:
    """The movement-normalised metrics of one fully recorded episode (docs/decisions.md D12.3).

    The paper's area counts every cell the robot's centre ends a decision in, and
    collisions per minute reward a robot pinned to a wall; these put both beside
    how the robot moved:

    * ``forward_area_cells``: distinct cells in which the robot ends a decision whose
      executed command was forward (a robot that explores by backing up scores low);
    * ``contact_share``: share of decisions that end with the bumper in a collision;
    * ``path_m``: distance the centre travelled, summed over decisions;
    * ``collisions_per_100_cells``: ``100 * collisions / area_cells`` (``area_cells`` is
      at least 1 once a decision is made);
    * ``collisions_per_m``: collisions per metre travelled, the path floored at one
      step (``task.step_m``) so that a robot that never moves is not divided by zero.

    Args:
        m: An episode run with ``full=True`` (trajectory, commands, in-contact flags).
        task: Its task settings (cell size, step).
    """
    d = int(m.decisions)
    if m.trajectory.shape[0] != d + 1 or m.commands.shape[0] != d or m.in_contact.shape[0] != d:
        raise ValueError("motion_metrics needs an episode recorded in full (trajectory, commands, contact)")
    xy = m.trajectory[:, :2]
    steps = np.hypot(*np.diff(xy, axis=0).T) if d else np.zeros(0)
    ends = zip(xy[1:].tolist(), m.commands.tolist(), strict=True)
    forward = {cell_of(x, y, task.cell_m) for (x, y), c in ends if c == 0}
    path = float(steps.sum())
    return {
        "forward_area_cells": len(forward),
        "contact_share": float(np.mean(m.in_contact)) if d else 0.0,
        "path_m": path,
        "collisions_per_100_cells": 100.0 * m.collisions / max(1, m.area_cells),
        "collisions_per_m": m.collisions / max(path, task.step_m),
    }


def cell_of(x: float, y: float, cell_m: float) -> tuple[int, int]:
    """The area cell of a point."""
    return math.floor(x / cell_m), math.floor(y / cell_m)


def yaw_of(quat: np.ndarray) -> float:
    """Heading (rotation about +z) of a unit quaternion (w, x, y, z)."""
    return float(yaw_of_poses(np.asarray(quat, dtype=float)[None, [0, 0, 0, 1, 2, 3]])[0])


def yaw_of_poses(poses: np.ndarray) -> np.ndarray:
    """Headings of (n, 6) poses ``x, y, qw, qx, qy, qz`` (the one yaw formula of the project)."""
    w, x, y, z = poses[:, 2], poses[:, 3], poses[:, 4], poses[:, 5]
    return np.asarray(np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)))


def trajectory_of(poses: np.ndarray) -> np.ndarray:
    """(n, 3) x, y, yaw from (n, 6) raw poses."""
    return np.column_stack([poses[:, 0], poses[:, 1], yaw_of_poses(poses)])
