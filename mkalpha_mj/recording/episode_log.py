"""Rerun recordings of explore episodes: timelines, entity paths, and :func:`write_episode`.

A recording is an ``.rrd`` file written without a viewer
(:class:`rerun.RecordingStream` with ``save``), with its default blueprint (a 3D
view beside time-series views and a text log) stored in the file. Open it with
``mkalpha view FILE.rrd``; ``mkalpha record ... --screenshot FILE.png`` shoots
it with the headless viewer (:func:`screenshot`).

**Timelines.** ``step`` (sequence): the decision index ``t = 0 .. D``, the
paper's step (§4: "each percept evaluation is considered as a step"); row ``t``
is the state before decision ``t`` (row ``D`` the final state). ``sim_time``
(duration): simulated seconds, ``t * decision_period_s``. Evolution files add
``generation`` (sequence). Wall-clock ``log_time``/``log_tick`` are not logged.

**Entity paths** (stable; the README copies this table):

================================  ============  ===============================================
path                              archetype     what
================================  ============  ===============================================
``world``                         ViewCoords    right-handed, +z up, metres (static)
``world/arena/floor``             Boxes3D       the floor under ``arena.bounds`` (static)
``world/arena/walls``             Boxes3D       every wall, one box each (static)
``world/arena/prisms``            Mesh3D        irregular pillars, trimesh hulls (static)
``world/obstacles/<name>``        Transform3D   obstacle pose: static if fixed, else per step
``world/obstacles/<name>/shape``  Cylinders3D   its shape in its own frame (static)
                                  or Boxes3D
``world/robot``                   Transform3D   robot pose per step (translation, quaternion)
``world/robot/body``              Cylinders3D   the 10 cm body, robot frame (static)
``world/robot/heading``           Arrows3D      the robot's forward (+x) axis (static)
``world/rays``                    Arrows3D      per step, one ray per sensor along its axis, as
                                                long as the reading (else the 10 cm cutoff);
                                                red if the percept bit the controller saw is 1
``world/trajectory``              LineStrips3D  the path so far, every ``k`` steps and at the end
``world/collisions``              Points3D      all collision points so far, at each onset
                                                (accumulated); empty at step 0
``log/events``                    TextLog       start, each collision (WARN), end with metrics
``metrics/area_cells``            Scalars       area covered so far, cells of ``cell_m`` (§4)
``metrics/collisions``            Scalars       collisions so far (§4)
``metrics/critical_decisions``    Scalars       decisions so far with any percept set (§4)
``metrics/encountered_cases``     Scalars       distinct percept numbers so far (§4)
``decisions/command``             Scalars       command of decision ``t`` (0 forward, 1 right,
                                                2 left, 3 backward)
``decisions/percept``             Scalars       noisy percept number the controller saw
``evolution/<key>``               Scalars       evolution files: numeric history columns
================================  ============  ===============================================

The trajectory is re-logged whole only every ``k = max(10, ceil(D / 50))``
steps (and at the last step), so a recording holds at most about 50 copies of
it and grows linearly with the episode, not quadratically.

**Live viewing.** Every writer takes ``live``, a viewer's gRPC url: the stream
then has two sinks, the file and the viewer, and both get each row as it is
logged (``--connect [URL]``/``--spawn`` of ``record``, ``ga``, ``evolve``,
``online``; :func:`live_url`). Servers bind 127.0.0.1 only.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import rerun as rr

from mkalpha_mj.mjcf.arena import prism_mesh
from mkalpha_mj.recording.blueprints import (
    COLLISIONS,
    DECISIONS,
    EVENTS,
    FLOOR,
    METRICS,
    OBSTACLES,
    PRISMS,
    RAYS,
    ROBOT,
    ROBOT_BODY,
    ROBOT_HEADING,
    TRAJECTORY,
    WALLS,
    WORLD,
    episode_blueprint,
)
from mkalpha_mj.recording.streams import check_output, close_stream, open_stream
from mkalpha_mj.sim.episode import COMMANDS
from mkalpha_mj.sim.trace import EpisodeTrace
from mkalpha_mj.util.safe_io import atomic_path
from mkalpha_mj.world.arena_geometry import ObstacleSpec
from mkalpha_mj.world.arenas import Arena

__all__ = ["log_episode", "trajectory_every", "write_episode"]

_WALL_RGB = (150, 150, 160)
_PRISM_RGB = (120, 130, 150)
_FLOOR_RGB = (210, 210, 204)
_OBSTACLE_RGB = {"fixed": (200, 120, 40), "moving": (150, 80, 200), "loose": (150, 110, 70)}
_ROBOT_RGBA = (25, 70, 190, 255)  # opaque and dark: a translucent light one washed out from the top
_RAY_ON = (230, 40, 40, 255)
_RAY_OFF = (40, 170, 80, 255)
_TRAJECTORY_RGB = (30, 90, 200)
_COLLISION_RGB = (230, 30, 30)
_LINE_Z = 0.003  # trajectory drawn just above the floor


def trajectory_every(decisions: int) -> int:
    """Steps between re-logs of the whole trajectory: ``max(10, ceil(D / 50))``."""
    return max(10, math.ceil(decisions / 50))


def _quat_xyzw(wxyz: np.ndarray) -> np.ndarray:
    """MuJoCo's (w, x, y, z) as rerun's (x, y, z, w)."""
    return np.asarray(wxyz, dtype=float)[..., [1, 2, 3, 0]]


def _transform(position: np.ndarray, wxyz: np.ndarray) -> rr.Transform3D:
    return rr.Transform3D(translation=position, quaternion=rr.Quaternion(xyzw=_quat_xyzw(wxyz)))


def _yaw_quats(yaws: Sequence[float]) -> np.ndarray:
    return np.array([[0.0, 0.0, math.sin(a / 2), math.cos(a / 2)] for a in yaws]).reshape(-1, 4)


def _log_arena(rec: rr.RecordingStream, arena: Arena) -> None:
    rec.log(WORLD, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    x0, y0, x1, y1 = arena.bounds
    margin = 0.1
    rec.log(
        FLOOR,
        rr.Boxes3D(
            centers=[((x0 + x1) / 2, (y0 + y1) / 2, -0.0025)],
            half_sizes=[((x1 - x0) / 2 + margin, (y1 - y0) / 2 + margin, 0.0025)],
            colors=[_FLOOR_RGB],
            fill_mode="solid",
        ),
        static=True,
    )
    if arena.walls:
        rec.log(
            WALLS,
            rr.Boxes3D(
                centers=[(w.center[0], w.center[1], w.height / 2) for w in arena.walls],
                half_sizes=[(w.half_size[0], w.half_size[1], w.height / 2) for w in arena.walls],
                quaternions=_yaw_quats([w.yaw for w in arena.walls]),
                colors=[_WALL_RGB] * len(arena.walls),
                labels=[w.name for w in arena.walls],
                show_labels=False,
                fill_mode="solid",
            ),
            static=True,
        )
    if arena.prisms:
        positions, normals = [], []
        for prism in arena.prisms:
            mesh = prism_mesh(prism)
            tri = np.asarray(mesh.vertices, dtype=float)[np.asarray(mesh.faces)]  # (F, 3, 3)
            positions.append(tri.reshape(-1, 3))  # unshared vertices: flat faces
            normals.append(np.repeat(np.asarray(mesh.face_normals, dtype=float), 3, axis=0))
        verts = np.vstack(positions)
        rec.log(
            PRISMS,
            rr.Mesh3D(
                vertex_positions=verts,
                triangle_indices=np.arange(verts.shape[0]).reshape(-1, 3),
                vertex_normals=np.vstack(normals),
                albedo_factor=_PRISM_RGB,
            ),
            static=True,
        )


def _obstacle_shape(obs: ObstacleSpec) -> Any:
    color = [_OBSTACLE_RGB[obs.motion]]
    if obs.shape == "cylinder":
        return rr.Cylinders3D(lengths=[obs.height], radii=[obs.size[0]], colors=color, fill_mode="solid")
    return rr.Boxes3D(
        half_sizes=[(obs.size[0], obs.size[1], obs.height / 2)], colors=color, fill_mode="solid"
    )


def _time_columns(trace: EpisodeTrace, rows: slice = slice(None)) -> list[rr.TimeColumn]:
    return [
        rr.TimeColumn("step", sequence=trace.steps[rows]),
        rr.TimeColumn("sim_time", duration=trace.sim_time[rows]),
    ]


def _set_time(rec: rr.RecordingStream, trace: EpisodeTrace, t: int) -> None:
    rec.set_time("step", sequence=int(t))
    rec.set_time("sim_time", duration=float(trace.sim_time[t]))


def _rays(trace: EpisodeTrace, rows: slice) -> Any:
    n = trace.layout.n_sensors
    vectors = trace.ray_directions[rows] * trace.ray_lengths()[rows][..., None]
    on = trace.percept_bits()[rows]
    colors = np.where(on[..., None], np.array(_RAY_ON), np.array(_RAY_OFF)).astype(np.uint8)
    count = vectors.shape[0]
    return rr.Arrows3D.columns(
        origins=trace.ray_origins[rows].reshape(-1, 3),
        vectors=vectors.reshape(-1, 3),
        colors=colors.reshape(-1, 4),
    ).partition([n] * count)


def _trajectory(trace: EpisodeTrace, t: int) -> rr.LineStrips3D:
    xy = trace.pose[: t + 1, :2]
    strip = np.column_stack([xy, np.full(xy.shape[0], _LINE_Z)])
    return rr.LineStrips3D([strip], colors=[_TRAJECTORY_RGB], radii=[0.003])


def _collisions(trace: EpisodeTrace, count: int) -> rr.Points3D:
    return rr.Points3D(
        trace.collision_points[:count].reshape(-1, 3),
        colors=[_COLLISION_RGB] * count,
        radii=[0.015] * count,
    )


def _summary(trace: EpisodeTrace) -> rr.TextLog:
    m = trace.metrics
    return rr.TextLog(
        f"end: area {m.area_cells} cells ({m.area_m2:.4f} m2), {m.collisions} collisions, "
        f"{m.critical_decisions} critical decisions, {m.encountered_cases} encountered "
        f"cases, fitness {m.fitness:g}",
        level="INFO",
    )


def log_episode(
    rec: rr.RecordingStream, trace: EpisodeTrace, also_at: Mapping[str, int] | None = None
) -> None:
    """Log one episode (see the module docstring); its final state again at ``also_at``."""
    _log_arena(rec, trace.arena)
    d = trace.decisions
    robot = trace.robot
    top = robot.ground_clearance_m + robot.height_m
    rec.log(
        ROBOT_BODY,
        rr.Cylinders3D(
            lengths=[robot.height_m],
            radii=[robot.diameter_m / 2],
            centers=[(0.0, 0.0, robot.ground_clearance_m + robot.height_m / 2)],
            colors=[_ROBOT_RGBA],
            fill_mode="solid",
        ),
        static=True,
    )
    rec.log(
        ROBOT_HEADING,
        rr.Arrows3D(
            origins=[(0.0, 0.0, top + 0.002)],
            vectors=[(robot.diameter_m / 2, 0.0, 0.0)],
            colors=[(250, 250, 250)],
            radii=[0.004],
        ),
        static=True,
    )
    everything = slice(None)
    rec.send_columns(
        ROBOT,
        indexes=_time_columns(trace),
        columns=rr.Transform3D.columns(translation=trace.position, quaternion=_quat_xyzw(trace.quaternion)),
    )
    rec.send_columns(RAYS, indexes=_time_columns(trace), columns=_rays(trace, everything))
    for i, obs in enumerate(trace.arena.obstacles):
        path = f"{OBSTACLES}/{obs.name}"
        rec.log(f"{path}/shape", _obstacle_shape(obs), static=True)
        pos, quat = trace.obstacle_position[:, i], trace.obstacle_quaternion[:, i]
        if obs.motion == "fixed":
            rec.log(path, _transform(pos[0], quat[0]), static=True)
        else:
            rec.send_columns(
                path,
                indexes=_time_columns(trace),
                columns=rr.Transform3D.columns(translation=pos, quaternion=_quat_xyzw(quat)),
            )
    scalars = {
        f"{METRICS}/area_cells": ("area covered (cells)", trace.area_cells),
        f"{METRICS}/collisions": ("collisions", trace.collisions),
        f"{METRICS}/critical_decisions": ("critical decisions", trace.critical_decisions),
        f"{METRICS}/encountered_cases": ("encountered cases", trace.encountered_cases),
        f"{DECISIONS}/percept": ("percept number", trace.percepts),
    }
    for path, (name, values) in scalars.items():
        rec.log(path, rr.SeriesLines(names=name), static=True)
        rec.send_columns(
            path,
            indexes=_time_columns(trace),
            columns=rr.Scalars.columns(scalars=np.asarray(values, dtype=float)),
        )
    command_path = f"{DECISIONS}/command"
    rec.log(command_path, rr.SeriesPoints(names="command", marker_sizes=2.0), static=True)
    rec.send_columns(
        command_path,
        indexes=_time_columns(trace, slice(0, d)),
        columns=rr.Scalars.columns(scalars=trace.commands.astype(float)),
    )

    every = trajectory_every(d)
    _set_time(rec, trace, 0)
    rec.log(
        EVENTS,
        rr.TextLog(
            f"episode seed {trace.seed}: layout {trace.layout.spec}, arena {trace.arena.name} "
            f"(seed {trace.arena.seed}), {d} decisions, table "
            f"{''.join(str(c) for c in trace.table)}",
            level="INFO",
        ),
    )
    rec.log(COLLISIONS, _collisions(trace, 0))
    for t in sorted({*range(every, d + 1, every), d}):
        _set_time(rec, trace, t)
        rec.log(TRAJECTORY, _trajectory(trace, t))
    for i, s in enumerate(trace.collision_steps):
        _set_time(rec, trace, s + 1)
        rec.log(COLLISIONS, _collisions(trace, i + 1))
        x, y = trace.pose[s + 1, :2]
        rec.log(
            EVENTS,
            rr.TextLog(
                f"collision {i + 1} at decision {s} (command {COMMANDS[int(trace.commands[s])]}),"
                f" robot at ({x:.3f}, {y:.3f}) m",
                level="WARN",
            ),
        )
    _set_time(rec, trace, d)
    rec.log(EVENTS, _summary(trace))
    rec.reset_time()
    if also_at:
        for name, value in also_at.items():
            rec.set_time(name, sequence=int(value))
        last = slice(d, d + 1)
        rec.log(ROBOT, _transform(trace.position[d], trace.quaternion[d]))
        rec.send_columns(
            RAYS,
            indexes=[rr.TimeColumn(k, sequence=[int(v)]) for k, v in also_at.items()],
            columns=_rays(trace, last),
        )
        rec.log(TRAJECTORY, _trajectory(trace, d))
        rec.log(COLLISIONS, _collisions(trace, len(trace.collision_steps)))
        rec.log(EVENTS, _summary(trace))
        for i, obs in enumerate(trace.arena.obstacles):
            if obs.motion != "fixed":
                rec.log(
                    f"{OBSTACLES}/{obs.name}",
                    _transform(trace.obstacle_position[d, i], trace.obstacle_quaternion[d, i]),
                )
        rec.reset_time()


def write_episode(
    trace: EpisodeTrace, path: str | Path, recording_id: str | None = None, live: str | None = None
) -> Path:
    """Write one episode as an ``.rrd`` file with its default blueprint.

    Args:
        trace: The episode (:func:`mkalpha_mj.sim.trace.trace_recorded_episode`).
        path: The ``.rrd`` file to write (its directory must exist).
        recording_id: Rerun's recording id (default: random).
        live: A viewer's gRPC url (:func:`live_url`) that receives the recording too.

    Returns:
        The path written.

    Raises:
        ValueError: If the output path is a directory or is not writable.
    """
    out = check_output(path)
    # written under a temporary name, renamed on success: a full disk leaves no corrupt .rrd
    with atomic_path(out) as tmp:
        rec = open_stream(tmp, episode_blueprint(trace.arena.bounds), recording_id, live)
        try:
            log_episode(rec, trace)
        finally:
            close_stream(rec, tmp, out)
    return out
