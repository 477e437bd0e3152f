"""The robot's one long life: a single dm-control episode logged per simulated minute (paper §6, §7).

A life (:mod:`mkalpha_mj.evolve.online.evolution`'s "One life", "Time" and "Fitness from the robot's own
senses") is stepped a decision at a time by whatever drives it: the on-line evolution
(:func:`mkalpha_mj.evolve.online.evolution.run_online`) or one fixed controller (:func:`fixed_life`), with
the same episode for the same root seed (:func:`life_seed`). Collisions are counted as offline,
by the explore task under the scene's ``task.collision_rule`` (docs/collision-rule.md); a physics blow-up
(dm-control's ``PhysicsError``) ends the life early.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from mkalpha_mj.controllers.table import validate_table
from mkalpha_mj.evolve.online.config import OnlineConfig
from mkalpha_mj.sim.episode import CollisionTracker, EpisodeMetrics, cell_of
from mkalpha_mj.world.seeding import episode_seed

__all__ = [
    "MINUTE_COLUMNS",
    "LifeResult",
    "fixed_life",
    "life_seed",
]

MINUTE_COLUMNS = (
    "minute",
    "collisions",
    "contact_decisions",
    "forward_share",
    "sensor_triggers",
    "mean_decision_fitness",
    "area_cells",
    "distance_m",
)
"""Columns of ``collisions_per_minute.csv`` shared by on-line and fixed lives: the
minute (1-based), collision onsets in it, decisions with the bumper touching,
share of forward commands, triggered sensors per decision, mean pleasure minus
pain per decision, distinct area cells covered since the start of the life, and
the path length of the robot's centre in that minute."""


def life_seed(seed: int) -> int:
    """The episode seed of the life of root seed ``seed`` (start pose, loose objects, noise).

    The dm-control task is made with ``episode_seed(seed, "online", 0)`` and its
    first (only) episode then has ``episode_seed(that, "task", 0)``; a fixed
    controller's life with the same root seed starts from the same pose with
    the same noise draws.
    """
    return episode_seed(episode_seed(seed, "online", 0), "task", 0)


@dataclass
class LifeResult:
    """A life's per-minute log and the dm-control task's own metrics of it.

    Attributes:
        minutes: One row per simulated minute, :data:`MINUTE_COLUMNS` first.
        metrics: The explore task's metrics of the whole life (trajectory,
            commands, percepts, collision onsets).
        resets: Environment resets during the life (1: the start).
        failed: Whether the physics blew up before the end.
        wall_s: Wall-clock seconds.
        sim_time_s: The physics clock at the end (a reset would have restarted it).
    """

    minutes: pd.DataFrame
    metrics: EpisodeMetrics
    resets: int
    failed: bool
    wall_s: float
    sim_time_s: float


class _Life:
    """The robot's one dm-control episode, stepped a decision at a time, with per-minute tallies."""

    def __init__(self, config: OnlineConfig, seed: int) -> None:
        from mkalpha_mj import tasks

        self.config = config
        self.env = tasks.explore(config.scene, episode_seed(seed, "online", 0))
        self.env.reset()
        self.task = self.env.task
        self.physics = self.env.physics
        self.tracker = CollisionTracker()
        self.t = 0
        self.failed = False
        m = config.minutes
        self.collisions = np.zeros(m, dtype=np.int64)
        self.contact = np.zeros(m, dtype=np.int64)
        self.forward = np.zeros(m, dtype=np.int64)
        self.triggers = np.zeros(m, dtype=np.int64)
        self.fitness = np.zeros(m)
        self._bits = [bin(p).count("1") for p in range(1 << config.scene.sensor_layout.n_sensors)]
        c = config
        self._pleasure = (c.forward_pleasure, 0.0, 0.0, c.backward_pleasure)

    @property
    def done(self) -> bool:
        return self.failed or self.t >= self.config.decisions

    def step(self, table: Sequence[int]) -> float:
        """One decision under ``table``; returns its pleasure minus pain."""
        from dm_control.rl.control import PhysicsError

        c = self.config
        p = self.task.percept
        command = int(table[p])
        before = self.task.collisions
        try:
            self.env.step(command)
        except PhysicsError:
            self.failed = True
            return 0.0
        found, dist = self.physics.bumper_contact()
        self.tracker.update(found, dist)
        touching = self.tracker.in_contact
        counted = self.task.collisions - before  # 0 or 1, under the task's collision rule
        k = self.t // c.decisions_per_minute
        f = (
            self._pleasure[command]
            - c.sensor_pain * self._bits[p]
            - (c.contact_pain if touching else 0.0)
            - (c.collision_pain if counted else 0.0)
        )
        self.collisions[k] += counted
        self.contact[k] += touching
        self.forward[k] += command == 0
        self.triggers[k] += self._bits[p]
        self.fitness[k] += f
        self.t += 1
        return f

    def finish(self, wall_s: float) -> LifeResult:
        """The per-minute table, checked against the task's own collision count."""
        metrics = self.task.metrics()
        if metrics.collisions != int(self.collisions.sum()) and not self.failed:
            raise RuntimeError(
                f"collision tally {int(self.collisions.sum())} differs from the task's {metrics.collisions}"
            )
        per = self.config.decisions_per_minute
        n_min = -(-self.t // per)
        xy = metrics.trajectory[:, :2]
        cells: set[tuple[int, int]] = set()
        area, dist = [], []
        for k in range(n_min):
            lo, hi = k * per, min((k + 1) * per, self.t)
            for x, y in xy[lo + 1 : hi + 1]:
                cells.add(cell_of(float(x), float(y), self.config.scene.task.cell_m))
            area.append(len(cells))
            dist.append(float(np.linalg.norm(np.diff(xy[lo : hi + 1], axis=0), axis=1).sum()))
        counts = np.array([min(per, self.t - k * per) for k in range(n_min)], dtype=float)
        frame = pd.DataFrame(
            {
                "minute": np.arange(1, n_min + 1),
                "collisions": self.collisions[:n_min],
                "contact_decisions": self.contact[:n_min],
                "forward_share": self.forward[:n_min] / counts,
                "sensor_triggers": self.triggers[:n_min] / counts,
                "mean_decision_fitness": self.fitness[:n_min] / counts,
                "area_cells": area,
                "distance_m": dist,
            }
        )
        return LifeResult(
            frame, metrics, self.task.episode + 1, self.failed, wall_s, float(self.physics.data.time)
        )


def fixed_life(table: Sequence[int], config: OnlineConfig | None = None, seed: int = 0) -> LifeResult:
    """The life of one fixed controller: the same episode as
    :func:`~mkalpha_mj.evolve.online.evolution.run_online` with ``seed``, driven throughout by ``table``
    (no evolution), logged the same way.

    Args:
        table: The controller's percept table.
        config: Arena, minutes, pleasure and pain settings (the population ones are unused).
        seed: Root seed; the same as an on-line run's gives the same start and noise.
    """
    cfg = config or OnlineConfig()
    lut = validate_table(table, cfg.scene.sensor_layout.n_sensors)
    start = time.perf_counter()
    life = _Life(cfg, seed)
    while not life.done:
        life.step(lut)
    return life.finish(time.perf_counter() - start)
