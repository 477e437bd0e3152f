"""Rerun recordings of explore episodes and of evolution runs; the only module that imports rerun.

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

**Evolution files** (``--record FILE.rrd`` of the evolution commands)::

    with EvolutionRecorder("run.rrd", name="gp") as rec:
        for row in history:                 # one row per generation
            rec.log_generation(row)         # every finite number -> evolution/<key>
        rec.log_best_episode(trace)         # a trace.EpisodeTrace of the best controller

Generation rows are logged on the ``generation`` timeline only (the file's
blueprint selects it, so the fitness curves show on opening); the best episode
is logged as above on ``step``/``sim_time``, and its final state (pose, whole
trajectory, collisions, rays) once more at the last generation, so the 3D view
shows it on the ``generation`` timeline too. Select ``step`` to replay it.

**Live viewing.** Every writer takes ``live``, a viewer's gRPC url: the stream
then has two sinks, the file and the viewer, and both get each row as it is
logged (``--connect [URL]``/``--spawn`` of ``record``, ``ga``, ``evolve``,
``online``; :func:`live_url`). Servers bind 127.0.0.1 only.
"""

# ruff: noqa: E402 (rerun is imported after RUST_LOG is set, below)
from __future__ import annotations

import importlib.util
import math
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np

# rerun's own log lines (a full disk gives three) would break the one-line error contract;
# its failures surface as exceptions, turned into one line here. RUST_LOG=warn shows them again.
_USER_RUST_LOG = os.environ.get("RUST_LOG")
os.environ.setdefault("RUST_LOG", "off")
import rerun as rr
import rerun.blueprint as rrb

from mkalpha_mj.arenas import Arena, ObstacleSpec
from mkalpha_mj.episode import COMMANDS
from mkalpha_mj.mjcf import prism_mesh
from mkalpha_mj.safe_io import atomic_path, check_writable_output, one_line
from mkalpha_mj.trace import EpisodeTrace

__all__ = [
    "APP_ID",
    "EvolutionRecorder",
    "ScreenshotResult",
    "check_output",
    "episode_blueprint",
    "evolution_blueprint",
    "screenshot",
    "trajectory_every",
    "verify_rrd",
    "view",
    "viewer_binary",
    "write_episode",
]

APP_ID = "mkalpha"

WORLD = "world"
FLOOR = "world/arena/floor"
WALLS = "world/arena/walls"
PRISMS = "world/arena/prisms"
OBSTACLES = "world/obstacles"
ROBOT = "world/robot"
ROBOT_BODY = "world/robot/body"
ROBOT_HEADING = "world/robot/heading"
RAYS = "world/rays"
TRAJECTORY = "world/trajectory"
COLLISIONS = "world/collisions"
EVENTS = "log/events"
METRICS = "metrics"
DECISIONS = "decisions"
EVOLUTION = "evolution"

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
_SCREEN_SIZE = (1280, 800)
_TOAST_S = 2.5


# ------------------------------------------------------------------ blueprints
def _eye(bounds: tuple[float, float, float, float] | None) -> rrb.EyeControls3D | None:
    if bounds is None:
        return None
    x0, y0, x1, y1 = bounds
    cx, cy, span = (x0 + x1) / 2, (y0 + y1) / 2, max(x1 - x0, y1 - y0)
    return rrb.EyeControls3D(
        position=(cx, cy - 0.75 * span, 1.05 * span), look_target=(cx, cy, 0.0), eye_up=(0, 0, 1)
    )


def _episode_views(
    bounds: tuple[float, float, float, float] | None,
) -> tuple[rrb.Spatial3DView, list[rrb.View]]:
    """The 3D arena, and the side views: metrics, command and percept, events."""
    arena = rrb.Spatial3DView(origin=WORLD, name="arena", eye_controls=_eye(bounds))
    side: list[rrb.View] = [
        rrb.TimeSeriesView(origin=METRICS, name="metrics (§4)"),
        rrb.TimeSeriesView(
            origin=DECISIONS,
            name="command and percept",
            axis_y=rrb.ScalarAxis(range=(-0.5, 15.5)),
        ),
        rrb.TextLogView(origin="log", name="events"),
    ]
    return arena, side


def _panels(timeline: str) -> list[Any]:
    return [
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(state="collapsed", timeline=timeline),
    ]


def episode_blueprint(bounds: tuple[float, float, float, float] | None = None) -> rrb.Blueprint:
    """The default layout of an episode file: the 3D arena beside metrics, commands and events."""
    arena, side = _episode_views(bounds)
    return rrb.Blueprint(rrb.Horizontal(arena, rrb.Vertical(*side), column_shares=[3, 2]), *_panels("step"))


def evolution_blueprint() -> rrb.Blueprint:
    """The default layout of an evolution file: the best episode's arena beside the fitness
    curves, its metrics, commands and events."""
    arena, side = _episode_views(None)
    return rrb.Blueprint(
        rrb.Horizontal(
            arena,
            rrb.Vertical(rrb.TimeSeriesView(origin=EVOLUTION, name="evolution"), *side),
            column_shares=[3, 2],
        ),
        *_panels("generation"),
    )


# -------------------------------------------------------------------- episode
def trajectory_every(decisions: int) -> int:
    """Steps between re-logs of the whole trajectory: ``max(10, ceil(D / 50))``."""
    return max(10, math.ceil(decisions / 50))


def check_output(path: str | Path, suffix: str = ".rrd") -> Path:
    """Check that ``path`` can be written as a file ending in ``suffix``; return it.

    The test creates (and removes) a file beside it (:func:`mkalpha_mj.safe_io.check_writable_output`),
    so it holds for root too.

    Raises:
        ValueError: If it has another suffix, is a directory, or its directory is missing
            or not writable (one line naming the path).
    """
    return check_writable_output(path, suffix=suffix)


def _stream(
    path: Path, blueprint: rrb.Blueprint, recording_id: str | None, live: str | None = None
) -> rr.RecordingStream:
    """A recording stream saving to ``path`` (a temporary name: see :func:`atomic_path`), and
    to the viewer at ``live`` too when given."""
    try:
        rec = rr.RecordingStream(APP_ID, recording_id=recording_id, send_properties=False)
        if live is None:
            rec.save(path, default_blueprint=blueprint)
        else:  # two sinks: the file and the viewer, each gets everything as it is logged
            rec.set_sinks(rr.FileSink(str(path)), rr.GrpcSink(live), default_blueprint=blueprint)
        rec.set_log_time_enabled(False)
        rec.set_log_tick_enabled(False)
    except RuntimeError as exc:
        raise OSError(f"rerun cannot write {path}: {one_line(str(exc), total_limit=200)}") from None
    return rec


def _close(rec: rr.RecordingStream, path: Path, shown: Path) -> None:
    """Flush ``rec`` (writing to ``path``, a temporary name for ``shown``) and end it."""
    try:
        rec.flush(timeout_sec=60.0)
        rec.disconnect()
    except RuntimeError as exc:
        raise OSError(f"rerun could not write {shown}: {one_line(str(exc), total_limit=200)}") from None
    if not Path(path).is_file() or Path(path).stat().st_size == 0:
        raise OSError(f"rerun did not write {shown}")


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


def _log_episode(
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
        trace: The episode (:func:`mkalpha_mj.trace.trace_recorded_episode`).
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
        rec = _stream(tmp, episode_blueprint(trace.arena.bounds), recording_id, live)
        try:
            _log_episode(rec, trace)
        finally:
            _close(rec, tmp, out)
    return out


# ------------------------------------------------------------------- evolution
_KEY = re.compile(r"[^A-Za-z0-9_]+")
_INDEX_KEYS = frozenset({"generation", "evaluations", "generation_equivalent"})


class EvolutionRecorder:
    """Fitness curves of an evolution run and, at the end, an episode of its best controller.

    Usage (see the module docstring)::

        rec = EvolutionRecorder("logs/gp/run.rrd", name="gp")
        rec.log_generation({"generation": 0, "best_fitness": 12.0, "mean_fitness": 3.5})
        rec.log_best_episode(trace)
        rec.close()

    It is also a context manager that closes on exit. The file is complete
    (footer written) only after :meth:`close`.
    """

    def __init__(
        self,
        path: str | Path,
        *,
        name: str = "evolution",
        recording_id: str | None = None,
        live: str | None = None,
    ) -> None:
        """Open ``path`` for writing (its directory must exist); ``name`` titles the recording;
        ``live``, a viewer's gRPC url (:func:`live_url`), receives it too, row by row."""
        self.path = check_output(path)
        # written under a temporary name, renamed onto ``path`` by close(); an error discards it
        self._atomic = atomic_path(self.path)
        tmp = self._atomic.__enter__()
        try:
            self._rec = _stream(tmp, evolution_blueprint(), recording_id, live)
        except BaseException as exc:
            self._atomic.__exit__(type(exc), exc, exc.__traceback__)
            raise
        self._tmp = tmp
        self._rec.send_recording_name(name)
        self._generation = -1
        self._named: set[str] = set()
        self._closed = False

    def log_generation(self, row: Mapping[str, Any], generation: int | None = None) -> int:
        """Log one history row; return the generation index it was logged at.

        Args:
            row: One row of the run's history: every finite int or float value becomes
                ``evolution/<key>`` (keys made path-safe), except bools and the index
                columns ``generation``, ``evaluations``, ``generation_equivalent``.
            generation: Its index; default ``row["generation"]`` if that is an int,
                else one more than the previous row.

        Raises:
            ValueError: If the recorder is closed or the index does not increase.
        """
        if self._closed:
            raise ValueError(f"evolution recording {self.path} is closed")
        g = generation
        if g is None:
            value = row.get("generation")
            if isinstance(value, (int, np.integer)) and not isinstance(value, bool):
                g = int(value)
            else:
                g = self._generation + 1
        if g <= self._generation:
            raise ValueError(f"generation {g} does not follow generation {self._generation}")
        self._generation = int(g)
        self._rec.set_time("generation", sequence=self._generation)
        for key, value in row.items():
            if key in _INDEX_KEYS:
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float, np.number)):
                continue
            if not math.isfinite(float(value)):
                continue
            path = f"{EVOLUTION}/{_KEY.sub('_', str(key)).strip('_') or 'value'}"
            if path not in self._named:
                self._named.add(path)
                self._rec.log(path, rr.SeriesLines(names=str(key)), static=True)
            self._rec.log(path, rr.Scalars(float(value)))
        self._rec.reset_time()
        return self._generation

    def log_best_episode(self, trace: EpisodeTrace) -> None:
        """Log an episode of the best controller (also at the last generation, final state)."""
        if self._closed:
            raise ValueError(f"evolution recording {self.path} is closed")
        also = {"generation": max(self._generation, 0)}
        _log_episode(self._rec, trace, also_at=also)

    def close(self) -> None:
        """Flush and write the file's footer, then rename it into place; further calls do nothing."""
        self._finish(None)

    def _finish(self, exc: BaseException | None) -> None:
        if self._closed:
            return
        self._closed = True
        try:
            _close(self._rec, self._tmp, self.path)
        except BaseException as err:
            self._atomic.__exit__(type(err), err, err.__traceback__)
            raise
        if exc is None:
            self._atomic.__exit__(None, None, None)
        else:  # the caller failed: discard the unfinished recording
            self._atomic.__exit__(type(exc), exc, exc.__traceback__)

    def __enter__(self) -> EvolutionRecorder:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self._finish(exc)


# --------------------------------------------------------- files and the viewer
def record_curves(
    path: str | Path,
    rows: Sequence[Mapping[str, Any]],
    *,
    name: str,
    best: EpisodeTrace | None = None,
    live: str | None = None,
) -> Path:
    """An evolution recording from finished history rows, and optionally the best's episode.

    For the commands whose runs are not controller evolutions through
    :func:`mkalpha_mj.evolve.controller_run.run_evolution` (``mkalpha ga``, one
    row per 1000 evaluations with a column per variant; ``mkalpha online``, one
    row per simulated minute). Row ``i`` is logged at generation ``i``.
    """
    out = check_output(path)
    with EvolutionRecorder(out, name=name, live=live) as rec:
        for i, row in enumerate(rows):
            rec.log_generation(row, generation=i)
        if best is not None:
            rec.log_best_episode(best)
    return out


DEFAULT_LIVE_URL = "rerun+http://127.0.0.1:9876/proxy"


def live_url(connect: str | None = None, spawn: bool = False) -> str | None:
    """The gRPC url a recording streams to while its file is written, or None.

    Args:
        connect: A running viewer's url (``rerun+http://HOST:PORT/proxy``) or just its port;
            the viewer started with ``rerun`` listens on :data:`DEFAULT_LIVE_URL`.
        spawn: Start a viewer bound to 127.0.0.1 on a free port (it stays open after the
            command ends) and return its url.

    Raises:
        ValueError: Both given, a malformed url, or no display for a spawned viewer.
    """
    if connect is not None and spawn:
        raise ValueError("give --connect or --spawn, not both")
    if connect is not None:
        text = connect.strip()
        if text.isdigit():
            return f"rerun+http://127.0.0.1:{int(text)}/proxy"
        if not re.fullmatch(r"rerun(\+https?)?://[^/\s]+(/proxy)?", text):
            raise ValueError(f"--connect wants rerun+http://HOST:PORT/proxy or a port, got {connect!r}")
        return text if text.endswith("/proxy") else text + "/proxy"
    if not spawn:
        return None
    if sys.platform.startswith("linux") and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    ):
        raise ValueError(
            "no display for a spawned rerun viewer (DISPLAY and WAYLAND_DISPLAY are unset); use --connect"
        )
    exe = viewer_binary()
    _quiet_analytics(exe)
    port = _free_port()
    subprocess.Popen(
        [str(exe), "--bind", "127.0.0.1", "--port", str(port)],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env=_cli_env(),
        start_new_session=True,  # the viewer outlives the command
    )
    return f"rerun+http://127.0.0.1:{port}/proxy"


def viewer_binary() -> Path:
    """The rerun viewer/CLI binary itself (not the ``rerun`` wrapper script, whose child
    survives a kill)."""
    spec = importlib.util.find_spec("rerun_cli")
    if spec is None or spec.origin is None:
        raise OSError("the rerun_cli package of rerun-sdk is missing (reinstall rerun-sdk)")
    exe = Path(spec.origin).with_name("rerun.exe" if sys.platform == "win32" else "rerun")
    if not exe.is_file():
        raise OSError(f"the rerun binary is missing at {exe} (reinstall rerun-sdk)")
    return exe


_ANSI = re.compile(r"\x1b\[[0-9;]*[A-Za-z]")


def _cli_env() -> dict[str, str]:
    env = dict(os.environ)
    env["RUST_LOG"] = _USER_RUST_LOG or "error"  # the CLI's own reports, not the SDK's "off"
    env["NO_COLOR"] = "1"
    return env


def _quiet_analytics(exe: Path) -> None:
    """Run ``rerun analytics disable`` once if the user never configured analytics: the CLI
    otherwise prints a welcome banner on its first run (``make setup`` does the same)."""
    if os.name != "posix":
        return
    base = Path(os.environ.get("XDG_CONFIG_HOME") or Path.home() / ".config")
    if (base / "rerun" / "analytics.json").exists():
        return
    subprocess.run([str(exe), "analytics", "disable"], capture_output=True, timeout=30, check=False)


def verify_rrd(path: str | Path, timeout_s: float = 120.0) -> Path:
    """Check an ``.rrd`` file with ``rerun rrd verify`` (footers included) before using it.

    Raises:
        ValueError: If the file is missing, not a file, or not a valid, complete recording;
            the message is one line.
    """
    p = Path(path)
    if not p.exists():
        raise ValueError(f"{p}: no such file")
    if not p.is_file():
        raise ValueError(f"{p}: not a file")
    with p.open("rb") as fh:
        magic = fh.read(4)
    if magic != b"RRF2":
        raise ValueError(f"{p}: not a rerun .rrd file (no RRF2 header)")
    exe = viewer_binary()
    _quiet_analytics(exe)
    try:
        res = subprocess.run(
            [str(exe), "rrd", "verify", str(p)],
            capture_output=True,
            text=True,
            timeout=timeout_s,
            env=_cli_env(),
            check=False,
        )
    except subprocess.TimeoutExpired:
        raise ValueError(f"{p}: rerun rrd verify did not finish in {timeout_s:g} s") from None
    out = _ANSI.sub("", res.stdout + "\n" + res.stderr)
    if res.returncode != 0 or "1 file verified without error" not in out:
        lines = [ln.strip() for ln in out.splitlines() if ln.strip()]
        errors = [ln for ln in lines if "rror" in ln or "issing" in ln] or lines or ["unknown"]
        reason = errors[0].removeprefix("Error: ")
        raise ValueError(f"{p}: not a valid rerun recording: {reason}")
    return p


def view(path: str | Path, *, web: bool = False) -> int:
    """Open a recording in the rerun viewer (blocks until it is closed); servers bind 127.0.0.1.

    Args:
        path: The ``.rrd`` file; it is verified first.
        web: Serve the web viewer on 127.0.0.1 instead of opening a native window.

    Returns:
        The viewer's exit status.

    Raises:
        ValueError: On a missing or corrupt file, or no display for the native viewer.
    """
    p = verify_rrd(path)
    exe = viewer_binary()
    cmd = [str(exe), "--bind", "127.0.0.1"]
    if web:
        cmd += ["--web-viewer"]
    elif sys.platform.startswith("linux") and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    ):
        raise ValueError(
            "no display for the rerun viewer (DISPLAY and WAYLAND_DISPLAY are unset); "
            "use --web, or `mkalpha record ... --screenshot FILE.png`"
        )
    for port in VIEWER_PORTS if web else VIEWER_PORTS[:1]:
        _check_port_free(port)
    from mkalpha_mj.lifecycle import parent_death_signal

    # its own process group, killed on any exit of ours (Ctrl-C, SIGTERM via the CLI);
    # and it dies with us if we are killed outright
    proc = subprocess.Popen([*cmd, str(p)], start_new_session=True, preexec_fn=parent_death_signal)
    try:
        return proc.wait()
    finally:
        if proc.poll() is None:
            _kill_group(proc)


VIEWER_PORTS = (9876, 9090)
"""The viewer's gRPC port and (``--web``) its web viewer's port, on 127.0.0.1."""


def _check_port_free(port: int) -> None:
    """Refuse a port something already listens on (one line), before starting the viewer."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # TIME_WAIT is not "in use"
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            raise ValueError(
                f"port {port} on 127.0.0.1 is in use (another rerun viewer?); stop it and retry"
            ) from None


# ------------------------------------------------------------------ screenshot
@dataclass(frozen=True)
class ScreenshotResult:
    """What :func:`screenshot` produced.

    Attributes:
        path: The PNG written.
        seconds: Wall time from starting the viewer to the saved file.
        view_errors: ``"view name: summary"`` for each error a view reported.
        view_warnings: The same for warnings.
        timeline: The timeline the cursor was put on.
        time: Where the cursor was put (the last step).
    """

    path: Path
    seconds: float
    view_errors: tuple[str, ...]
    view_warnings: tuple[str, ...]
    timeline: str
    time: int


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@contextmanager
def _headless_viewer(port: int, log_path: Path, size: tuple[int, int]) -> Iterator[subprocess.Popen[bytes]]:
    """Start the viewer binary headless on 127.0.0.1:port in its own process group;
    kill the group on exit."""
    exe = viewer_binary()
    _quiet_analytics(exe)
    env = _cli_env()
    env["RERUN_APP_ONLY"] = "true"
    with log_path.open("wb") as log:
        proc = subprocess.Popen(
            [
                str(exe),
                "--headless",
                "--bind",
                "127.0.0.1",
                "--port",
                str(port),
                "--hide-welcome-screen",
                "--window-size",
                f"{size[0]}x{size[1]}",
                "--memory-limit",
                "1GiB",
            ],
            stdin=subprocess.DEVNULL,
            stdout=log,
            stderr=subprocess.STDOUT,
            env=env,
            start_new_session=True,
        )
    try:
        yield proc
    finally:
        _kill_group(proc)


def _kill_group(proc: subprocess.Popen[bytes]) -> None:
    for sig, wait in ((signal.SIGTERM, 5.0), (signal.SIGKILL, 5.0)):
        if proc.poll() is not None:
            break
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            break
        try:
            proc.wait(timeout=wait)
        except subprocess.TimeoutExpired:
            continue


def _viewer_reason(log_path: Path) -> str:
    """The telling line of the viewer's log: a panic or an error, else its last line."""
    try:
        text = _ANSI.sub("", log_path.read_text(errors="replace"))
    except OSError:
        return ""
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    for ln in lines:
        if "panicked at" in ln:
            hint = " (no usable Vulkan driver? Debian: apt install mesa-vulkan-drivers)"
            return ln + (hint if "render" in ln or "adapter" in ln else "")
    errors = [ln for ln in lines if "ERROR" in ln or ln.startswith("Error")]
    return (errors or lines or [""])[-1]


class _ViewerDiedError(OSError):
    """The headless viewer process exited early."""


def _until(deadline: float, what: str, log_path: Path, fn: Any) -> Any:
    """Call ``fn`` until it returns a truthy value; raise (with the viewer's last log line)."""
    last_error: Exception | None = None
    while time.monotonic() < deadline:
        try:
            value = fn()
        except _ViewerDiedError:
            raise
        except Exception as exc:  # the viewer is not answering yet
            last_error = exc
            value = None
        if value:
            return value
        time.sleep(0.2)
    why = _viewer_reason(log_path) or (str(last_error).splitlines()[0] if last_error else "")
    suffix = f": {why}" if why else ""
    raise OSError(f"headless rerun viewer: timed out waiting for {what}{suffix}")


def screenshot(
    rrd: str | Path,
    png: str | Path,
    *,
    timeline: str = "step",
    timeout_s: float = 90.0,
    size: tuple[int, int] = _SCREEN_SIZE,
) -> ScreenshotResult:
    """A PNG of a recording at its last time, without a display (the headless viewer).

    Starts the viewer binary itself headless on 127.0.0.1 at a free port (own process
    group), connects :class:`rerun.experimental.ViewerClient`, opens the file, waits
    until it has loaded with the whole ``timeline``, puts the time cursor at its end,
    saves a screenshot and kills the process group. Needs a Vulkan driver (Debian's
    ``mesa-vulkan-drivers`` gives a software one).

    Raises:
        ValueError: If the recording is missing or corrupt, or lacks ``timeline``.
        OSError: If the viewer does not start, load or shoot within ``timeout_s``.
    """
    from rerun.experimental import ViewerClient

    src = verify_rrd(rrd).resolve()
    out = check_output(png, ".png").resolve()
    start = time.monotonic()
    deadline = start + timeout_s
    with tempfile.TemporaryDirectory(prefix="mkalpha-shot-") as tmp:
        log_path = Path(tmp) / "viewer.log"
        shot = Path(tmp) / "shot.png"
        port = _free_port()
        with _headless_viewer(port, log_path, size) as proc:

            def answering() -> Any:
                if proc.poll() is not None:
                    raise_dead()
                viewer = ViewerClient(f"rerun+http://127.0.0.1:{port}/proxy")
                viewer.get_state()
                return viewer

            def raise_dead() -> None:
                msg = _viewer_reason(log_path) or f"exit status {proc.returncode}"
                raise _ViewerDiedError(f"headless rerun viewer exited: {msg}")

            client = _until(deadline, "the viewer to start", log_path, answering)
            answered = time.monotonic()
            client.open(str(src))

            def loaded() -> Any:
                if proc.poll() is not None:
                    raise_dead()
                state = client.get_state()
                if state.loading or not state.recordings:
                    return None
                for recording in state.recordings:
                    for tl in recording.timelines:
                        if tl.name == timeline and tl.end is not None:
                            return recording, tl
                return None

            recording, tl = _until(deadline, f"{src.name} to load", log_path, loaded)
            client.set_time(timeline, sequence=int(tl.end), play_state="paused", recording=recording.store_id)

            def at_end() -> Any:
                state = client.get_state()
                rec = next(r for r in state.recordings if r.store_id == recording.store_id)
                return state if rec.current_time == tl.end and state.views else None

            state = _until(deadline, "the time cursor", log_path, at_end)
            # the viewer's start-up toast ("Listening for gRPC connections") hides part of
            # the screen for about 1.5 s after it answers
            time.sleep(max(0.0, answered + _TOAST_S - time.monotonic()))
            client.save_screenshot(str(shot))
            _until(deadline, "the screenshot file", log_path, shot.is_file)
            state = client.get_state()
        reports = [(v.name or v.view_class, r) for v in state.views for r in v.reports]
        with atomic_path(out) as tmp_png:
            shutil.copyfile(shot, tmp_png)
    elapsed = time.monotonic() - start
    return ScreenshotResult(
        path=out,
        seconds=elapsed,
        view_errors=tuple(f"{n}: {r.summary}" for n, r in reports if r.severity == "error"),
        view_warnings=tuple(f"{n}: {r.summary}" for n, r in reports if r.severity != "error"),
        timeline=timeline,
        time=int(tl.end),
    )
