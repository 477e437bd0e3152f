"""How the planar fidelity's step and turn scales are found (docs/decisions.md D5): chains of primitives.

:class:`mkalpha_mj.world.config.PlanarConfig`'s ``step_scale`` and ``turn_scale`` make
the planar robot's primitives as long as the wheeled robot's. Both robots start
at rest in the middle of the open box and run a chain of equal commands (three
forward steps; three 15-degree left turns), each through its own drive, exactly
as the fast engine drives it; the scale is the wheeled chain over the planar
chain at scale 1 (a servo's free response is linear in its target, so one
measurement fixes it). :func:`calibrated` returns a config with both scales
set; the defaults of ``PlanarConfig`` are ``calibrated(PlanarConfig())`` rounded
to three decimals (``tests/mjcf/test_planar.py`` checks it).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np

from mkalpha_mj.mjcf.scene_runtime import apply_placement
from mkalpha_mj.sim.episode import wheel_increments
from mkalpha_mj.sim.simulator import Simulator
from mkalpha_mj.world.config import PlanarConfig, Scene

__all__ = ["CHAIN", "TURN_DEG", "WALL_ANGLES_DEG", "WallSlide", "calibrated", "chain", "wall_slide"]

CHAIN = 3
"""Commands in a calibration chain."""
TURN_DEG = 15.0
"""The drawn angle of each calibration turn (the middle of the paper's 10-20 degrees)."""
WALL_ANGLES_DEG: tuple[float, ...] = (10.0, 20.0, 30.0, 45.0, 60.0, 75.0)
"""Headings, from a wall's normal, at which :func:`wall_slide` drives into it."""
WALL_STEPS = 12
"""Forward steps of a wall-slide primitive."""


def chain(
    scene: Scene, command: int, decisions: int = CHAIN, turn_deg: float = TURN_DEG
) -> tuple[float, float]:
    """Distance (m) and heading change (degrees) after ``decisions`` equal commands (0 forward,
    2 turn left) from rest in the middle of the box, through the scene's own drive."""
    if command not in (0, 2):
        raise ValueError(f"a calibration chain is of forward (0) or turn-left (2) commands, got {command}")
    sim = _start(scene, lambda b: ((b[0] + b[2]) / 2, (b[1] + b[3]) / 2), 0.0)
    x0, y0, th0 = _pose(sim)
    for _ in range(decisions):
        _drive(sim, scene, command, turn_deg)
    x, y, th = _pose(sim)
    return math.hypot(x - x0, y - y0), math.degrees(th - th0)


@dataclass(frozen=True)
class WallSlide:
    """Where a robot ends after driving forward into a wall at an angle (:func:`wall_slide`).

    Attributes:
        slide_mm: Displacement of the centre along the wall.
        push_mm: Displacement towards the wall (the gap closed, plus any sinking in).
        yaw_deg: Heading change (negative: turned towards the wall's normal).
    """

    slide_mm: float
    push_mm: float
    yaw_deg: float


def _start(scene: Scene, xy_of: Callable[[tuple[float, ...]], tuple[float, float]], yaw: float) -> Simulator:
    """A simulator of ``scene`` in the open box, the robot at rest at ``xy_of(bounds)`` heading ``yaw``."""
    sim = Simulator(dataclasses.replace(scene, arena="box"))
    m, d, idx = sim.model, sim.data, sim.index
    xy = np.array(xy_of(sim.arena.bounds))
    start = dataclasses.replace(sim.draws(1).placement, robot_xy=xy, robot_yaw=yaw)
    apply_placement(m, d, idx, sim.arena, start)
    mujoco.mj_forward(m, d)
    return sim


def _pose(sim: Simulator) -> tuple[float, float, float]:
    d, idx, a = sim.data, sim.index, sim.index.qpos_adr
    if idx.planar:
        return float(d.qpos[a]), float(d.qpos[a + 1]), float(d.qpos[a + 2])
    w, z = float(d.qpos[a + 3]), float(d.qpos[a + 6])
    return float(d.qpos[a]), float(d.qpos[a + 1]), 2 * math.atan2(z, w)


def _drive(sim: Simulator, scene: Scene, command: int, turn_deg: float = TURN_DEG) -> None:
    """One forward (0) or turn-left (2) decision through the scene's own drive, as the engine drives it."""
    d, idx = sim.data, sim.index
    x, y, th = _pose(sim)
    planar = scene.planar_config
    if planar is not None:
        ax, ay, ath = idx.planar_actuators
        if command == 0:
            s = planar.step_scale * scene.task.step_m
            d.ctrl[ax], d.ctrl[ay], d.ctrl[ath] = x + s * math.cos(th), y + s * math.sin(th), th
        else:
            d.ctrl[ax], d.ctrl[ay] = x, y
            d.ctrl[ath] = th + math.radians(turn_deg) * planar.turn_scale
    else:
        step, per_deg = wheel_increments(scene.task, scene.robot)
        (wl, wr), (al, ar) = idx.wheel_qpos_adr, idx.wheel_actuators
        left, right = (step, step) if command == 0 else (-turn_deg * per_deg, turn_deg * per_deg)
        d.ctrl[al], d.ctrl[ar] = d.qpos[wl] + left, d.qpos[wr] + right
    mujoco.mj_step(sim.model, d, sim.n_sub)


def wall_slide(scene: Scene, angle_deg: float, steps: int = WALL_STEPS, gap_m: float = 0.01) -> WallSlide:
    """Drive ``steps`` forward steps into the box's east wall, heading ``angle_deg`` from its normal.

    The robot starts at rest ``gap_m`` from the wall, its heading turned ``angle_deg``
    towards +y; every step is the scene's own forward primitive (wheel targets for
    ``wheeled``, chassis targets for ``planar``). This is how far each fidelity lets
    a robot that keeps pushing slide along a wall, the motion that the planar
    chassis, free in the plane, may get more of than a robot on two wheels that
    cannot slip sideways without overcoming the tyres' grip.
    """
    radius = scene.robot.diameter_m / 2
    sim = _start(scene, lambda b: (b[2] - radius - gap_m, (b[1] + b[3]) / 2), math.radians(angle_deg))
    x0, y0, th0 = _pose(sim)
    for _ in range(steps):
        _drive(sim, scene, 0)
    x, y, th = _pose(sim)
    return WallSlide(1000 * (y - y0), 1000 * (x - x0), math.degrees(th - th0))


def calibrated(planar: PlanarConfig, wheeled: Scene | None = None) -> PlanarConfig:
    """``planar`` with the step and turn scales that match the wheeled chains of ``wheeled``."""
    ref = wheeled or Scene()
    unit = dataclasses.replace(planar, step_scale=1.0, turn_scale=1.0)
    trial = dataclasses.replace(ref, fidelity="planar", planar=unit)
    dist_w, _ = chain(ref, 0)
    _, turn_w = chain(ref, 2)
    dist_p, _ = chain(trial, 0)
    _, turn_p = chain(trial, 2)
    return dataclasses.replace(planar, step_scale=dist_w / dist_p, turn_scale=turn_w / turn_p)
