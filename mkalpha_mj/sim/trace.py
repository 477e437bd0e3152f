"""A per-decision trace of one explore episode, for recordings (paper §4); no rerun here.

:func:`trace_episode` runs one episode of a percept-to-command table through the
dm-control :class:`~mkalpha_mj.sim.task.Explore` task and samples the physics at
every decision boundary ``t = 0 .. D`` (``D`` decisions): the robot's pose, the
rangefinder readings, the noisy percept the controller sees, where each sensor
sits and looks, the obstacles, and the paper's §4 metrics so far (area covered,
collisions, critical decisions, encountered cases). Row ``t`` is the state
*before* decision ``t`` is taken (row ``D`` is the final state); the command of
decision ``t`` is ``commands[t]``.

The trace is built from the task's own bookkeeping, so it agrees with
:meth:`Explore.metrics`: ``trace.pose`` *is* ``metrics.trajectory``,
``trace.collisions[-1] == metrics.collisions``, ``trace.area_cells[-1] ==
metrics.area_cells``; :meth:`EpisodeTrace.check` asserts it.

:func:`trace_recorded_episode` is the one-call form used by ``mkalpha record``: a
controller, an arena and a root seed in, a trace out. Its episode seed is
``episode_seed(seed, "record", 0)`` (:mod:`mkalpha_mj.world.seeding`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from dm_control.rl import control

from mkalpha_mj import tasks
from mkalpha_mj.sim.episode import EpisodeMetrics, cell_of
from mkalpha_mj.world.arenas import Arena
from mkalpha_mj.world.config import RobotConfig, Scene, TaskConfig
from mkalpha_mj.world.layout import SensorLayout
from mkalpha_mj.world.seeding import episode_seed

__all__ = ["EpisodeTrace", "trace_episode", "trace_recorded_episode"]


@dataclass(frozen=True)
class EpisodeTrace:
    """What happened at each decision boundary of one episode (``D`` decisions, ``n`` sensors).

    Attributes:
        layout: The sensor layout (bit ``k`` of a percept is sensor ``k``).
        arena: The arena geometry.
        config: The task settings (decision period, cell size, ...).
        robot: The robot settings (sensor cutoff, size, ...).
        table: The controller's percept-to-command table.
        seed: The episode seed.
        sim_time: (D+1,) simulated time in seconds at each boundary.
        position: (D+1, 3) robot frame origin (x, y, z) in metres.
        quaternion: (D+1, 4) robot orientation (w, x, y, z).
        pose: (D+1, 3) x, y, yaw: the episode's trajectory (``metrics.trajectory``).
        ranges: (D+1, n) rangefinder readings in metres (negative when nothing is seen).
        percepts: (D+1,) the noisy percept number the controller sees at each boundary.
        ray_origins: (D+1, n, 3) world position of each sensor.
        ray_directions: (D+1, n, 3) unit direction each sensor looks along.
        commands: (D,) command executed at each decision (after actuator noise).
        area_cells: (D+1,) area covered so far, in cells of ``config.cell_m`` (§4).
        collisions: (D+1,) collisions so far (§4).
        critical_decisions: (D+1,) decisions so far taken with any percept set (§4).
        encountered_cases: (D+1,) distinct percept numbers consulted so far (§4).
        collision_steps: Decision index of each collision onset (``metrics.collision_steps``);
            the onset shows at boundary ``step + 1``.
        collision_points: (C, 3) where each collision happened: the deepest bumper contact
            at that boundary, or the robot's centre at bumper height if MuJoCo reports none.
        obstacle_position: (D+1, m, 3) centre of each obstacle (``arena.obstacles`` order).
        obstacle_quaternion: (D+1, m, 4) orientation (w, x, y, z) of each obstacle.
        metrics: The episode's metrics from the task.
    """

    layout: SensorLayout
    arena: Arena
    config: TaskConfig
    robot: RobotConfig
    table: tuple[int, ...]
    seed: int
    sim_time: np.ndarray
    position: np.ndarray
    quaternion: np.ndarray
    pose: np.ndarray
    ranges: np.ndarray
    percepts: np.ndarray
    ray_origins: np.ndarray
    ray_directions: np.ndarray
    commands: np.ndarray
    area_cells: np.ndarray
    collisions: np.ndarray
    critical_decisions: np.ndarray
    encountered_cases: np.ndarray
    collision_steps: tuple[int, ...]
    collision_points: np.ndarray
    obstacle_position: np.ndarray
    obstacle_quaternion: np.ndarray
    metrics: EpisodeMetrics

    @property
    def decisions(self) -> int:
        """Decisions in the episode (``D``)."""
        return int(self.commands.shape[0])

    @property
    def steps(self) -> np.ndarray:
        """(D+1,) decision index of each boundary: 0 .. D."""
        return np.arange(self.decisions + 1, dtype=np.int64)

    def percept_bits(self) -> np.ndarray:
        """(D+1, n) bit ``k`` of each percept: sensor ``k`` triggered (as the controller saw it)."""
        k = np.arange(self.layout.n_sensors)
        return ((self.percepts[:, None] >> k[None, :]) & 1).astype(bool)

    def ray_lengths(self) -> np.ndarray:
        """(D+1, n) each reading where the sensor sees something within its cutoff, else the
        cutoff."""
        cutoff = self.robot.sensor_cutoff_m
        seen = (self.ranges >= 0) & (self.ranges < cutoff)
        return np.where(seen, self.ranges, cutoff)

    def check(self) -> None:
        """Assert that the trace agrees with the task's metrics (trajectory, counts)."""
        m = self.metrics
        assert np.array_equal(self.pose, m.trajectory), "trace pose != metrics.trajectory"
        assert int(self.collisions[-1]) == m.collisions, "trace collisions != metrics"
        assert int(self.area_cells[-1]) == m.area_cells, "trace area != metrics"
        assert int(self.critical_decisions[-1]) == m.critical_decisions
        assert int(self.encountered_cases[-1]) == m.encountered_cases
        assert np.array_equal(self.percepts[:-1], m.percepts), "trace percepts != metrics"
        assert np.array_equal(self.commands, m.commands), "trace commands != metrics"
        assert len(self.collision_points) == m.collisions


def trace_episode(env: control.Environment, table: Sequence[int]) -> EpisodeTrace:
    """Run the next episode of ``env`` under ``table`` and trace every decision boundary.

    Args:
        env: An explore environment from :func:`mkalpha_mj.tasks.load`.
        table: Command for each percept number (``2**n_sensors`` entries, values 0..3).

    Returns:
        The trace; it agrees with ``env.task.metrics()`` (see :meth:`EpisodeTrace.check`).
    """
    task: tasks.Explore = env.task
    physics: tasks.Physics = env.physics
    n = task.layout.n_sensors
    tab = tuple(int(c) for c in table)
    if len(tab) != 1 << n:
        raise ValueError(f"a table for {n} sensors has {1 << n} entries, got {len(tab)}")
    if any(not 0 <= c <= 3 for c in tab):
        raise ValueError(f"table commands must be 0..3, got {list(tab)}")
    rows: dict[str, list[np.ndarray]] = {
        k: [] for k in ("time", "pos", "quat", "ranges", "origin", "dir", "contact", "opos", "oquat")
    }
    percepts: list[int] = []

    def sample() -> None:
        rows["time"].append(np.array(physics.data.time))
        a = physics.index.qpos_adr
        if physics.index.planar:  # x, y, yaw joints: the chassis frame's pose
            x, y, qw, qx, qy, qz = physics.raw_pose()
            rows["pos"].append(np.array([x, y, 0.0]))
            rows["quat"].append(np.array([qw, qx, qy, qz]))
        else:
            rows["pos"].append(physics.data.qpos[a : a + 3].copy())
            rows["quat"].append(physics.data.qpos[a + 3 : a + 7].copy())
        rows["ranges"].append(physics.ranges())
        sites = list(physics.index.site_ids)
        rows["origin"].append(physics.data.site_xpos[sites].copy())
        # a rangefinder casts along its site's +z axis: the third column of site_xmat
        rows["dir"].append(physics.data.site_xmat[sites].reshape(-1, 3, 3)[:, :, 2].copy())
        rows["contact"].append(_bumper_contact_point(physics))
        opos, oquat = _obstacle_poses(physics, task.arena)
        rows["opos"].append(opos)
        rows["oquat"].append(oquat)
        percepts.append(task.percept)

    timestep = env.reset()
    sample()
    while not timestep.last():
        timestep = env.step(tab[task.percept])
        sample()
    metrics = task.metrics()
    pose = metrics.trajectory
    steps = metrics.collision_steps
    d = metrics.decisions
    collisions = np.zeros(d + 1, dtype=np.int64)
    for s in steps:
        collisions[s + 1 :] += 1
    contact = np.asarray(rows["contact"])
    points = np.array(
        [
            contact[s + 1]
            if np.all(np.isfinite(contact[s + 1]))
            else [pose[s + 1, 0], pose[s + 1, 1], task.robot.sensor_height_m]
            for s in steps
        ],
        dtype=float,
    ).reshape(-1, 3)
    area, critical, cases = _running_metrics(pose, np.asarray(percepts[:-1]), task.config.cell_m)
    tr = EpisodeTrace(
        layout=task.layout,
        arena=task.arena,
        config=task.config,
        robot=task.robot,
        table=tab,
        seed=metrics.seed,
        sim_time=np.asarray(rows["time"], dtype=float),
        position=np.asarray(rows["pos"], dtype=float),
        quaternion=np.asarray(rows["quat"], dtype=float),
        pose=pose,
        ranges=np.asarray(rows["ranges"], dtype=float).reshape(d + 1, n),
        percepts=np.asarray(percepts, dtype=np.int64),
        ray_origins=np.asarray(rows["origin"], dtype=float).reshape(d + 1, n, 3),
        ray_directions=np.asarray(rows["dir"], dtype=float).reshape(d + 1, n, 3),
        commands=metrics.commands,
        area_cells=area,
        collisions=collisions,
        critical_decisions=critical,
        encountered_cases=cases,
        collision_steps=tuple(int(s) for s in steps),
        collision_points=points,
        obstacle_position=np.asarray(rows["opos"], dtype=float).reshape(d + 1, -1, 3),
        obstacle_quaternion=np.asarray(rows["oquat"], dtype=float).reshape(d + 1, -1, 4),
        metrics=metrics,
    )
    tr.check()
    return tr


def trace_recorded_episode(table: Sequence[int], scene: Scene, seed: int = 0) -> EpisodeTrace:
    """Trace the recorded episode of a controller in ``scene``: episode seed
    ``episode_seed(seed, "record", 0)``, ``scene.task.decisions`` decisions.

    Args:
        table: The controller's percept-to-command table (2^N entries, N the scene layout's sensors).
        scene: Layout, arena, episode, robot and arena settings, fidelity.
        seed: Root seed of the recording.

    Raises:
        ValueError: On a bad table or seed.
    """
    env = tasks.explore(scene, episode_seed(seed, "record", 0))
    return trace_episode(env, table)


def _running_metrics(
    pose: np.ndarray, percepts: np.ndarray, cell_m: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Area cells, critical decisions and encountered cases so far at each boundary (§4).

    Area counts the cells of the robot's centre at the end of each decision (not the
    start pose), as :class:`~mkalpha_mj.sim.task.Explore` does.
    """
    d = pose.shape[0] - 1
    area = np.zeros(d + 1, dtype=np.int64)
    critical = np.zeros(d + 1, dtype=np.int64)
    cases = np.zeros(d + 1, dtype=np.int64)
    cells: set[tuple[int, int]] = set()
    seen: set[int] = set()
    for t in range(1, d + 1):
        cells.add(cell_of(float(pose[t, 0]), float(pose[t, 1]), cell_m))
        p = int(percepts[t - 1])
        seen.add(p)
        area[t] = len(cells)
        critical[t] = critical[t - 1] + (1 if p else 0)
        cases[t] = len(seen)
    return area, critical, cases


def _bumper_contact_point(physics: tasks.Physics) -> np.ndarray:
    """The deepest penetrating contact of the bumper (dist <= 0), or NaNs if none."""
    bumper = physics.index.bumper_geom
    best, where = math.inf, np.full(3, np.nan)
    data = physics.data
    for i in range(int(data.ncon)):
        c = data.contact[i]
        if bumper in (int(c.geom1), int(c.geom2)) and c.dist <= 0 and c.dist < best:
            best, where = float(c.dist), np.array(c.pos, dtype=float)
    return where


def _obstacle_poses(physics: tasks.Physics, arena: Arena) -> tuple[np.ndarray, np.ndarray]:
    """(m, 3) positions and (m, 4) quaternions of the obstacles (mocap, or free joint if loose)."""
    index, data = physics.index, physics.data
    m = len(arena.obstacles)
    pos, quat = np.zeros((m, 3)), np.zeros((m, 4))
    for i, obs in enumerate(arena.obstacles):
        if obs.motion == "loose":
            q = index.obstacle_qpos_adr[i]
            pos[i], quat[i] = data.qpos[q : q + 3], data.qpos[q + 3 : q + 7]
        else:
            k = index.obstacle_mocap[i]
            pos[i], quat[i] = data.mocap_pos[k], data.mocap_quat[k]
    return pos, quat
