"""One compiled scene and the fast closed loop over it (paper §4).

:class:`Simulator` executes the same episode as :class:`mkalpha_mj.sim.task.Explore`
under dm-control (same draws, same reset sequence, same
:func:`mkalpha_mj.mjcf.scene_runtime.step_decision` per decision, same percept, collision and
coverage rules from :mod:`mkalpha_mj.sim.episode`), written as one tight loop
without dm-control's per-step overhead. ``tests/evaluate/test_rollout.py`` runs both on
the same seeds and requires identical metrics and trajectories.

With N digital percepts any controller is a table of 2**N commands
(:mod:`mkalpha_mj.controllers.table`); GP trees and networks are compiled to
one before simulating.

A physics blow-up (a non-finite state or any MuJoCo warning) ends the episode:
it is marked ``failed`` and scored :func:`mkalpha_mj.sim.episode.failed_fitness`,
never averaged in silently.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import mujoco
import numpy as np

from mkalpha_mj.mjcf.builder import build_model
from mkalpha_mj.mjcf.planar import planar_increments
from mkalpha_mj.mjcf.scene_runtime import apply_placement, step_decision
from mkalpha_mj.sim.episode import (
    BehaviourCounter,
    CollisionTracker,
    EpisodeDraws,
    EpisodeMetrics,
    EpisodeResult,
    blocked_move,
    cell_of,
    draw_episode,
    draw_substeps,
    failed_fitness,
    trajectory_of,
    wheel_increments,
)
from mkalpha_mj.world.arenas import scene_arena
from mkalpha_mj.world.config import Scene, substeps

__all__ = ["Simulator"]


# -------------------------------------------------------------------------- simulator
class Simulator:
    """One compiled scene and the fast closed loop over it (one per worker and scene)."""

    def __init__(self, scene: Scene, draw_cache: int = 64) -> None:
        self.scene = scene
        self.layout = scene.sensor_layout
        self.arena = scene_arena(scene)
        self.model, self.index = build_model(self.layout, self.arena, scene.robot, scene.planar_config)
        self.data = mujoco.MjData(self.model)
        self.n_sub = substeps(scene.task, scene.robot, scene.timestep_s)
        self._draws: dict[int, EpisodeDraws] = {}
        self._plans: dict[int, np.ndarray | None] = {}
        self._draw_cache = draw_cache

    def draws(self, seed: int) -> EpisodeDraws:
        """The episode's draws (memoised: placement and noise depend only on the seed)."""
        d = self._draws.get(seed)
        if d is None:
            d = draw_episode(
                self.arena, self.layout.n_sensors, self.scene.task, seed, self.scene.robot.radius_m
            )
            if len(self._draws) >= self._draw_cache:
                self._draws.pop(next(iter(self._draws)))
            self._draws[seed] = d
        return d

    def substep_plan(self, seed: int) -> np.ndarray | None:
        """Each decision's MuJoCo steps under the robot's decision jitter (``None``: ``n_sub``).

        Memoised like :meth:`draws` (the plan depends only on the seed).
        """
        jitter = self.scene.robot.decision_jitter
        if not jitter:
            return None
        if seed not in self._plans:
            if len(self._plans) >= self._draw_cache:
                self._plans.pop(next(iter(self._plans)))
            plan = draw_substeps(seed, self.n_sub, jitter, self.scene.task.decisions)
            if plan is not None:
                plan.flags.writeable = False  # shared by every episode of this seed
            self._plans[seed] = plan
        return self._plans[seed]

    def run(self, table: Sequence[int], seed: int, full: bool = False) -> EpisodeMetrics:
        """One episode under ``table``; ``full`` also keeps the per-decision arrays.

        The loop mirrors :class:`~mkalpha_mj.sim.task.Explore` step for step: reset
        and placement (plus the extra ``mj_forward`` of dm-control's reset
        context), then per decision: read the percept, consult the table, apply
        actuator noise, set the wheel targets, place the moving obstacles, step
        ``n_sub`` times, update collision and coverage.
        """
        task, robot, index = self.scene.task, self.scene.robot, self.index
        m, d = self.model, self.data
        draws = self.draws(seed)
        apply_placement(m, d, index, self.arena, draws.placement)
        mujoco.mj_forward(m, d)  # dm-control's reset_context ends with mj_forward
        lut = [int(c) for c in table]
        step, per_deg = wheel_increments(task, robot)
        planar = self.scene.planar_config
        if planar is not None:  # the planar chassis: x, y, yaw servos (mkalpha_mj.mjcf.planar)
            step, per_deg = planar_increments(planar, task.step_m)
            ax, ay, ath = index.planar_actuators
        lo = task.min_range_m
        his = robot.thresholds(self.layout.n_sensors)
        plan = self.substep_plan(seed)
        radr = index.range_adr
        cadr = index.contact_adr
        qa = index.qpos_adr
        wl, wr = index.wheel_qpos_adr
        al, ar = index.wheel_actuators
        flip = draws.flip_mask.tolist()
        spur = draws.spurious_mask.tolist()
        override = draws.override.tolist()
        turn = draws.turn_deg.tolist()
        movers = draws.movers
        mocap_rows = [index.obstacle_mocap[i] for i in movers]
        mover_xy = draws.mover_xy
        mocap_pos = d.mocap_pos
        ctrl = d.ctrl
        cell_m = task.cell_m
        n_sub = self.n_sub
        decisions = task.decisions

        seen = [False] * (1 << self.layout.n_sensors)
        consulted: list[int] = []
        cells: set[tuple[int, int]] = set()
        tracker = CollisionTracker()
        tally = BehaviourCounter(task)
        limit = tally.limit
        is_planar = planar is not None
        critical = 0
        poses = np.empty((decisions + 1, 6)) if full else None
        commands = np.empty(decisions, dtype=np.int64) if full else None
        percepts = np.empty(decisions, dtype=np.int64) if full else None
        contact = np.empty(decisions, dtype=bool) if full else None

        sd = d.sensordata.tolist()
        q = d.qpos.tolist()
        if poses is not None:
            poses[0] = _pose(q, qa, planar is not None)
        true = 0
        for k, a in enumerate(radr):
            if lo <= sd[a] < his[k]:
                true |= 1 << k
        p = (true ^ flip[0]) | spur[0]
        for t in range(decisions):
            if not seen[p]:
                seen[p] = True
                consulted.append(p)
            if p:
                critical += 1
            command = lut[p]
            if override[t] >= 0:
                command = override[t]
            if percepts is not None and commands is not None:
                percepts[t] = p
                commands[t] = command
            if planar is not None:
                x, y, yaw = q[qa], q[qa + 1], q[qa + 2]
                if command == 0 or command == 3:
                    s = step if command == 0 else -step
                    ctrl[ax] = x + s * math.cos(yaw)
                    ctrl[ay] = y + s * math.sin(yaw)
                    ctrl[ath] = yaw
                else:
                    w = turn[t] * per_deg
                    ctrl[ax] = x
                    ctrl[ay] = y
                    ctrl[ath] = yaw - w if command == 1 else yaw + w
            else:
                if command == 0:
                    left = right = step
                elif command == 3:
                    left = right = -step
                else:
                    w = turn[t] * per_deg
                    left, right = (w, -w) if command == 1 else (-w, w)
                ctrl[al] = q[wl] + left
                ctrl[ar] = q[wr] + right
            if movers:
                for j, row in enumerate(mocap_rows):
                    mocap_pos[row, :2] = mover_xy[t, j]
            step_decision(m, d, n_sub if plan is None else int(plan[t]))
            sd = d.sensordata.tolist()
            onset = tracker.update(sd[cadr], sd[cadr + 1])
            touching = tracker.in_contact
            if contact is not None:
                contact[t] = touching
            q0, q = q, d.qpos.tolist()
            cell = cell_of(q[qa], q[qa + 1], cell_m)
            cells.add(cell)
            tally.update(
                t,
                command,
                onset,
                touching,
                blocked_move(command, touching, q0, q, qa, is_planar, limit),
                cell,
            )
            if poses is not None:
                poses[t + 1] = _pose(q, qa, planar is not None)
            true = 0
            for k, a in enumerate(radr):
                if lo <= sd[a] < his[k]:
                    true |= 1 << k
            p = (true ^ flip[t + 1]) | spur[t + 1]
        failed = _blew_up(d)
        n_cells = len(cells)
        fitness = task.area_weight * n_cells - task.collision_penalty * tally.collisions
        return EpisodeMetrics(
            seed=int(seed),
            area_cells=n_cells,
            area_m2=n_cells * task.cell_m**2,
            collisions=tally.collisions,
            critical_decisions=critical,
            encountered_cases=len(consulted),
            decisions=decisions,
            fitness=failed_fitness(task) if failed else fitness,
            failed=failed,
            consulted=tuple(consulted),
            behaviour=tally.counts(),
            trajectory=trajectory_of(poses) if poses is not None else np.zeros((0, 3)),
            commands=commands if commands is not None else np.zeros(0, dtype=np.int64),
            percepts=percepts if percepts is not None else np.zeros(0, dtype=np.int64),
            collision_steps=tuple(tally.counted),
            in_contact=contact if contact is not None else np.zeros(0, dtype=bool),
        )

    def result(self, table: Sequence[int], seed: int) -> EpisodeResult:
        """The scalar result of one episode."""
        return self.run(table, seed).result()


def _pose(q: list[float], a: int, planar: bool) -> tuple[float, ...]:
    """(x, y, qw, qx, qy, qz) of the robot from ``qpos`` (free joint, or planar x, y, yaw)."""
    if planar:
        half = q[a + 2] / 2
        return (q[a], q[a + 1], math.cos(half), 0.0, 0.0, math.sin(half))
    return (q[a], q[a + 1], q[a + 3], q[a + 4], q[a + 5], q[a + 6])


def _blew_up(d: mujoco.MjData) -> bool:
    """Whether MuJoCo warned (any warning counter) or the state is not finite."""
    if any(w.number > 0 for w in d.warning):
        return True
    return not (np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel)))
