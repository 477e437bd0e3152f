"""How the planar fidelity's step and turn scales are found (issue 12): chains of primitives.

:class:`mkalpha_mj.planar.PlanarConfig`'s ``step_scale`` and ``turn_scale`` make
the planar robot's primitives as long as the wheeled robot's. Both robots start
at rest in the middle of the open box and run a chain of equal commands (three
forward steps; three 15-degree left turns), each through its own drive, exactly
as the fast engine drives it; the scale is the wheeled chain over the planar
chain at scale 1 (a servo's free response is linear in its target, so one
measurement fixes it). :func:`calibrated` returns a config with both scales
set; the defaults of ``PlanarConfig`` are ``calibrated(PlanarConfig())`` rounded
to three decimals (``tests/test_planar.py`` checks it).
"""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np

from mkalpha_mj.episode import wheel_increments
from mkalpha_mj.mjcf import apply_placement
from mkalpha_mj.planar import PlanarConfig
from mkalpha_mj.simulator import Scene, Simulator

__all__ = ["CHAIN", "TURN_DEG", "calibrated", "chain"]

CHAIN = 3
"""Commands in a calibration chain."""
TURN_DEG = 15.0
"""The drawn angle of each calibration turn (the middle of the paper's 10-20 degrees)."""


def chain(
    scene: Scene, command: int, decisions: int = CHAIN, turn_deg: float = TURN_DEG
) -> tuple[float, float]:
    """Distance (m) and heading change (degrees) after ``decisions`` equal commands (0 forward,
    2 turn left) from rest in the middle of the box, through the scene's own drive."""
    if command not in (0, 2):
        raise ValueError(f"a calibration chain is of forward (0) or turn-left (2) commands, got {command}")
    sim = Simulator(dataclasses.replace(scene, arena="box"))
    m, d, idx = sim.model, sim.data, sim.index
    xmin, ymin, xmax, ymax = sim.arena.bounds
    start = dataclasses.replace(
        sim.draws(1).placement, robot_xy=np.array([(xmin + xmax) / 2, (ymin + ymax) / 2]), robot_yaw=0.0
    )
    apply_placement(m, d, idx, sim.arena, start)
    mujoco.mj_forward(m, d)
    a = idx.qpos_adr

    def pose() -> tuple[float, float, float]:
        if idx.planar:
            return float(d.qpos[a]), float(d.qpos[a + 1]), float(d.qpos[a + 2])
        w, z = float(d.qpos[a + 3]), float(d.qpos[a + 6])
        return float(d.qpos[a]), float(d.qpos[a + 1]), 2 * math.atan2(z, w)

    x0, y0, th0 = pose()
    planar = scene.planar_config
    for _ in range(decisions):
        x, y, th = pose()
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
        mujoco.mj_step(m, d, sim.n_sub)
    x, y, th = pose()
    return math.hypot(x - x0, y - y0), math.degrees(th - th0)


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
