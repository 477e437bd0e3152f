"""The explore task of the paper as a dm-control domain (paper §4), suite style.

The four parts of a dm_control suite domain, in their usual order: a function
that returns the model, a :class:`Physics` with small named read accessors, the
:class:`Explore` task, and one factory per task registered in ``SUITE``, read
by :func:`load`::

    from mkalpha_mj import tasks
    env = tasks.load("mkalpha", "explore", task_kwargs={"random": 0})
    timestep = env.reset()
    while not timestep.last():
        timestep = env.step(0)          # a command 0..3

``SUITE`` holds one task per arena, each with a noiseless twin: ``explore`` (the
paper's training maze), ``explore_box``, ``explore_complex``, and
``explore_noiseless``, ``explore_box_noiseless``, ``explore_complex_noiseless``.
:func:`load` takes dm_control.suite.load's arguments; ``task_kwargs`` name the scene's
settings (``layout``, ``arena_seed``, ``task_config``, ...: :func:`suite_scene`) for
:func:`explore`, the factory the library itself calls with a whole
:class:`~mkalpha_mj.world.config.Scene`.

**Observation**: ``percepts``, the noisy digital percept of each sensor (0/1,
layout order; bounded 0..1), and ``ranges``, the rangefinder readings in metres
(bounded 0..cutoff; **the cutoff, 0.1 m, when nothing is in range**: MuJoCo
reports -cutoff or +cutoff there, depending on whether a surface lies beyond
it). **Action**: one command, ``DiscreteArray(4)``: 0..3
(0 forward, 1 turn right, 2 turn left, 3 backward), executed as a motion
primitive over one decision period (:mod:`mkalpha_mj.sim.episode`). **Reward**:
newly covered area cells times ``area_weight`` minus ``collision_penalty`` per
collision onset; the episode's return is its fitness. **Start**: a random
pose in the free area with random heading; obstacles re-placed; all drawn
from the episode seed. **Termination**: none; an episode lasts ``decisions``
steps (600).

**Seeds** (``random``, as in the suite, or ``seed``). With an integer, episode
``k`` uses the episode seed ``episode_seed(seed, "task", k)``
(:mod:`mkalpha_mj.world.seeding`) and :meth:`Explore.seek` replays any episode. With a
``numpy.random.RandomState``, each reset draws its episode seed from it, and so
does any reset after a wrapper replaced the task's ``random`` state (as
shimmy's ``reset(seed=...)`` does): reseeding that state reproduces the episode.
"""

from __future__ import annotations

import collections
import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from dm_control.mujoco import engine, wrapper
from dm_control.rl import control
from dm_control.suite import base
from dm_env import specs

from mkalpha_mj.mjcf.builder import build_model
from mkalpha_mj.mjcf.planar import planar_increments
from mkalpha_mj.mjcf.scene_runtime import SceneIndex, apply_placement, step_decision
from mkalpha_mj.sim.episode import (
    BehaviourCounter,
    CollisionTracker,
    EpisodeDraws,
    EpisodeMetrics,
    blocked_move,
    cell_of,
    command_increments,
    draw_episode,
    percept_number,
    trajectory_of,
    wheel_increments,
    yaw_of,
)
from mkalpha_mj.world.arenas import Arena, scene_arena
from mkalpha_mj.world.config import (
    PlanarConfig,
    RobotConfig,
    Scene,
    TaskConfig,
    substeps,
)
from mkalpha_mj.world.layout import SensorLayout
from mkalpha_mj.world.seeding import episode_seed

__all__ = ["Explore", "Physics", "explore", "make_physics", "run_table"]



class Physics(engine.Physics):
    """MKalpha physics with named read accessors.

    ``legacy_step`` is off and ``step(n)`` is :func:`mkalpha_mj.mjcf.scene_runtime.step_decision`,
    exactly the call the fast engine makes.
    """

    legacy_step = False
    index: SceneIndex

    def step(self, nstep: int = 1) -> None:
        """One decision's worth of steps (``scene_runtime.step_decision``: sensors on the last only)."""
        with self.check_invalid_state():
            step_decision(self.model.ptr, self.data.ptr, nstep)

    def robot_pose(self) -> tuple[float, float, float]:
        """(x, y, yaw) of the robot's centre."""
        a = self.index.qpos_adr
        q = self.data.qpos
        if self.index.planar:
            return float(q[a]), float(q[a + 1]), float(q[a + 2])
        return float(q[a]), float(q[a + 1]), yaw_of(q[a + 3 : a + 7])

    def raw_pose(self) -> tuple[float, float, float, float, float, float]:
        """(x, y, qw, qx, qy, qz) of the robot (the planar fidelity's yaw as a quaternion)."""
        a = self.index.qpos_adr
        q = self.data.qpos
        if self.index.planar:
            half = float(q[a + 2]) / 2
            return float(q[a]), float(q[a + 1]), math.cos(half), 0.0, 0.0, math.sin(half)
        return (
            float(q[a]),
            float(q[a + 1]),
            float(q[a + 3]),
            float(q[a + 4]),
            float(q[a + 5]),
            float(q[a + 6]),
        )

    def ranges(self) -> np.ndarray:
        """Rangefinder readings in layout order (metres)."""
        return np.asarray(self.data.sensordata[list(self.index.range_adr)], dtype=float)

    def bumper_contact(self) -> tuple[float, float]:
        """(number of contacts found within the release gap, their minimum distance)."""
        a = self.index.contact_adr
        return float(self.data.sensordata[a]), float(self.data.sensordata[a + 1])


class Explore(base.Task):
    """Explore the arena: cover area, avoid collisions (paper §4)."""

    def __init__(
        self,
        layout: SensorLayout,
        arena: Arena,
        task: TaskConfig | None = None,
        robot: RobotConfig | None = None,
        seed: int | np.random.RandomState = 0,
        planar: PlanarConfig | None = None,
    ) -> None:
        if isinstance(seed, np.random.RandomState):
            super().__init__(random=seed)
            self.seed: int | None = None
            self._own_random: np.random.RandomState | None = None
        else:
            if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
                raise ValueError(f"seed (random) must be an integer or a numpy RandomState, got {seed!r}")
            super().__init__(random=np.random.RandomState(0))
            self.seed = int(seed)
            self._own_random = self.random  # replaced by a wrapper's reseed: draw from that
        self.layout = layout
        self.arena = arena
        self.config = task or TaskConfig()
        self.robot = robot or RobotConfig()
        if self.robot.decision_jitter:
            raise ValueError(
                f"decision_jitter={self.robot.decision_jitter}: dm-control steps every decision for the "
                "same time; decision jitter runs on the fast engines only (evaluate, not explore)"
            )
        self._thresholds = self.robot.thresholds(layout.n_sensors)
        self.planar = planar
        self._step, self._per_deg = wheel_increments(self.config, self.robot)
        if planar is not None:  # the planar chassis' increments (mkalpha_mj.mjcf.planar)
            self._step, self._per_deg = planar_increments(planar, self.config.step_m)
        self._next_episode = 0
        self._draws: EpisodeDraws | None = None
        self._percept = 0  # before the first reset (dm-control reads a spec from an observation)
        self.episode = -1

    # ----------------------------------------------------------- episode control
    def seek(self, episode: int) -> None:
        """Make the next reset start episode ``episode`` of this task's integer seed."""
        if episode < 0:
            raise ValueError(f"episode index must be >= 0, got {episode}")
        if self._draws_from_random():
            raise ValueError("seek needs a task made with an integer seed; reseed its RandomState instead")
        self._next_episode = int(episode)

    def _draws_from_random(self) -> bool:
        return self.seed is None or self.random is not self._own_random

    def episode_seed(self) -> int:
        """The seed of the next episode: from the integer seed's sequence, or drawn from
        the task's ``random`` state (see the module docstring). Advances to the next one."""
        self.episode = self._next_episode
        self._next_episode += 1
        if self._draws_from_random():
            return int(self.random.randint(0, 2**63 - 1, dtype=np.int64))
        assert self.seed is not None
        return episode_seed(self.seed, "task", self.episode)

    def initialize_episode(self, physics: Physics) -> None:
        """Place robot and obstacles from the next episode seed; reset the metrics."""
        seed = self.episode_seed()
        self._draws = draw_episode(self.arena, self.layout.n_sensors, self.config, seed, self.robot.radius_m)
        apply_placement(physics.model.ptr, physics.data.ptr, physics.index, self.arena, self._draws.placement)
        self._t = 0
        self._cells: set[tuple[int, int]] = set()
        self._tracker = CollisionTracker()
        self._tally = BehaviourCounter(self.config)
        self._q0: list[float] = []
        self._reward = 0.0
        self._seen = [False] * (1 << self.layout.n_sensors)
        self._consulted: list[int] = []
        self._critical = 0
        self._commands: list[int] = []
        self._percepts: list[int] = []
        self._in_contact: list[bool] = []
        self._poses = [physics.raw_pose()]
        self._percept = self._noisy_percept(physics)

    def _noisy_percept(self, physics: Physics) -> int:
        assert self._draws is not None
        true = percept_number(physics.ranges(), self.config.min_range_m, self._thresholds)
        t = self._t
        return int((true ^ self._draws.flip_mask[t]) | self._draws.spurious_mask[t])

    @property
    def collisions(self) -> int:
        """Collisions of the current episode so far, under the task's ``collision_rule``."""
        return self._tally.collisions

    @property
    def percept(self) -> int:
        """The noisy percept number the controller sees at the current decision."""
        return self._percept

    # ----------------------------------------------------------------- the step
    def action_spec(self, physics: Physics) -> specs.DiscreteArray:
        """One command, 0..3."""
        return specs.DiscreteArray(num_values=4, dtype=np.int64, name="command")

    def observation_spec(self, physics: Physics) -> collections.OrderedDict[str, specs.BoundedArray]:
        """``percepts`` in 0..1 and ``ranges`` in 0..cutoff, one entry per sensor."""
        n = self.layout.n_sensors
        return collections.OrderedDict(
            percepts=specs.BoundedArray((n,), np.float64, 0.0, 1.0, name="percepts"),
            ranges=specs.BoundedArray((n,), np.float64, 0.0, self.robot.sensor_cutoff_m, name="ranges"),
        )

    def before_step(self, action: Any, physics: Physics) -> None:
        """Execute the command as the paper's motion primitive; move the obstacles."""
        assert self._draws is not None
        command = _command(action)
        p = self._percept
        if not self._seen[p]:
            self._seen[p] = True
            self._consulted.append(p)
        if p:
            self._critical += 1
        self._percepts.append(p)
        t = self._t
        override = int(self._draws.override[t])
        if override >= 0:
            command = override
        self._commands.append(command)
        data, index = physics.data, physics.index
        self._q0 = data.qpos.tolist()
        if index.planar:
            _drive_planar(physics, command, float(self._draws.turn_deg[t]), self._step, self._per_deg)
        else:
            left, right = command_increments(
                command, float(self._draws.turn_deg[t]), self._step, self._per_deg
            )
            data.ctrl[index.wheel_actuators[0]] = data.qpos[index.wheel_qpos_adr[0]] + left
            data.ctrl[index.wheel_actuators[1]] = data.qpos[index.wheel_qpos_adr[1]] + right
        _move_obstacles(physics, self._draws, t)

    def after_step(self, physics: Physics) -> None:
        """Count the collision (under the task's rule) and the newly covered cell; read the next percept."""
        self._t += 1
        found, dist = physics.bumper_contact()
        onset = self._tracker.update(found, dist)
        touching = self._tracker.in_contact
        self._in_contact.append(touching)
        pose = physics.raw_pose()
        self._poses.append(pose)
        cell = cell_of(pose[0], pose[1], self.config.cell_m)
        new = cell not in self._cells
        if new:
            self._cells.add(cell)
        command, index = self._commands[-1], physics.index
        q1 = physics.data.qpos.tolist()
        blocked = blocked_move(
            command, touching, self._q0, q1, index.qpos_adr, index.planar, self._tally.limit
        )
        hit = self._tally.update(self._t - 1, command, onset, touching, blocked, cell)
        self._reward = (self.config.area_weight if new else 0.0) - (
            self.config.collision_penalty if hit else 0.0
        )
        if self._t < self.config.decisions + 1:
            self._percept = self._noisy_percept(physics)

    def get_observation(self, physics: Physics) -> collections.OrderedDict[str, np.ndarray]:
        """``percepts`` (noisy bits, layout order) and ``ranges`` (metres; the cutoff when
        nothing is in range)."""
        bits = np.array([(self._percept >> k) & 1 for k in range(self.layout.n_sensors)], dtype=float)
        cutoff = self.robot.sensor_cutoff_m
        raw = physics.ranges()
        ranges = np.where((raw < 0) | (raw > cutoff), cutoff, raw)
        return collections.OrderedDict(percepts=bits, ranges=ranges)

    def get_reward(self, physics: Physics) -> float:
        """New area minus the collision penalty of this decision."""
        return self._reward

    # -------------------------------------------------------------------- metrics
    def metrics(self) -> EpisodeMetrics:
        """The metrics of the current (or last) episode."""
        assert self._draws is not None, "no episode has started"
        cells = len(self._cells)
        return EpisodeMetrics(
            seed=self._draws.seed,
            area_cells=cells,
            area_m2=cells * self.config.cell_m**2,
            collisions=self._tally.collisions,
            critical_decisions=self._critical,
            encountered_cases=len(self._consulted),
            decisions=self._t,
            fitness=self.config.area_weight * cells - self.config.collision_penalty * self._tally.collisions,
            consulted=tuple(self._consulted),
            behaviour=self._tally.counts(),
            trajectory=trajectory_of(np.asarray(self._poses, dtype=float)),
            commands=np.asarray(self._commands, dtype=np.int64),
            percepts=np.asarray(self._percepts, dtype=np.int64),
            collision_steps=tuple(self._tally.counted),
            in_contact=np.asarray(self._in_contact, dtype=bool),
        )


def _command(action: Any) -> int:
    value = np.asarray(action)
    if value.size != 1:
        raise ValueError(f"a command is one integer 0..3, got {action!r}")
    flat = value.reshape(()).item()
    if isinstance(flat, float) and not flat.is_integer():
        raise ValueError(f"a command is one integer 0..3, got {action!r}")
    command = int(flat)
    if not 0 <= command <= 3:
        raise ValueError(f"command must be 0..3, got {command}")
    return command


def _drive_planar(physics: Physics, command: int, turn_deg: float, step: float, per_deg: float) -> None:
    """Set the planar chassis' x, y and yaw targets for one command (as the fast engine does)."""
    data, index = physics.data, physics.index
    a = index.qpos_adr
    ax, ay, ath = index.planar_actuators
    x, y, yaw = float(data.qpos[a]), float(data.qpos[a + 1]), float(data.qpos[a + 2])
    if command == 0 or command == 3:
        s = step if command == 0 else -step
        data.ctrl[ax] = x + s * math.cos(yaw)
        data.ctrl[ay] = y + s * math.sin(yaw)
        data.ctrl[ath] = yaw
    else:
        w = turn_deg * per_deg
        data.ctrl[ax] = x
        data.ctrl[ay] = y
        data.ctrl[ath] = yaw - w if command == 1 else yaw + w


def _move_obstacles(physics: Physics, draws: EpisodeDraws, t: int) -> None:
    """Put the moving obstacles where they are during decision ``t`` (mocap bodies)."""
    if draws.movers:
        mocap = physics.index.obstacle_mocap
        for j, i in enumerate(draws.movers):
            physics.data.mocap_pos[mocap[i], :2] = draws.mover_xy[t, j]


def make_physics(
    layout: SensorLayout, arena: Arena, robot: RobotConfig | None = None, planar: PlanarConfig | None = None
) -> Physics:
    """Compile the scene (planar with ``planar``) and wrap it as a :class:`Physics` that knows its index."""
    model, index = build_model(layout, arena, robot, planar)
    physics = Physics.from_model(wrapper.MjModel(model))
    physics.index = index
    return physics


def explore(
    scene: Scene | None = None,
    seed: int = 0,
    *,
    arena: Arena | None = None,
    environment_kwargs: dict[str, Any] | None = None,
    random: int | np.random.RandomState | None = None,
) -> control.Environment:
    """The explore task in ``scene`` (the paper's training maze by default).

    Args:
        scene: Layout, arena, episode, robot and arena settings, fidelity (``wheeled``, the
            reference, or ``planar``, :mod:`mkalpha_mj.mjcf.planar`).
        seed: Root seed of the episodes: episode ``k`` is ``episode_seed(seed, "task", k)``.
        arena: Hand-built arena geometry in place of the scene's (its ``arena`` and
            ``arena_seed`` are then unused).
        environment_kwargs: Keyword arguments of ``control.Environment``.
        random: The suite's name for the seed: when given, it replaces ``seed``; an integer
            is the same as ``seed``, a ``RandomState`` draws each episode's seed from itself.
    """
    scene = scene if scene is not None else Scene()
    geometry = arena if arena is not None else scene_arena(scene)
    task_cfg, robot_cfg, planar = scene.task, scene.robot, scene.planar_config
    physics = make_physics(scene.sensor_layout, geometry, robot_cfg, planar)
    task = Explore(
        scene.sensor_layout,
        geometry,
        task_cfg,
        robot_cfg,
        seed=seed if random is None else random,
        planar=planar,
    )
    n = substeps(task_cfg, robot_cfg, None if planar is None else planar.timestep_s)
    time_limit = (task_cfg.decisions - 0.5) * task_cfg.decision_period_s
    return control.Environment(
        physics,
        task,
        time_limit=time_limit,
        n_sub_steps=n,
        legacy_step=False,
        **(environment_kwargs or {}),
    )


def run_table(env: control.Environment, table: Sequence[int]) -> EpisodeMetrics:
    """Run one episode of ``env`` under a percept-to-command table; return its metrics."""
    task: Explore = env.task
    timestep = env.reset()
    while not timestep.last():
        timestep = env.step(table[task.percept])
    return task.metrics()
