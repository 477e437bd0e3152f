"""Collisions and behaviour counts of an episode, one decision at a time (paper §4;
docs/collision-rule.md): the ``onset`` rule's :class:`CollisionTracker`, the ``blocked``
rule's :func:`blocked_move`, and the per-decision tallies of :class:`BehaviourCounter`.
Shared by the dm-control task and the fast engine through :mod:`mkalpha_mj.sim.episode`."""

from __future__ import annotations

import math
from collections.abc import Sequence

from mkalpha_mj.world.config import TaskConfig

__all__ = ["BEHAVIOUR_COUNTS", "BehaviourCounter", "CollisionTracker", "blocked_move", "floor_heading"]


class CollisionTracker:
    """Counts onsets of contact between the robot's bumper and walls or obstacles.

    A collision starts when the bumper touches (contact distance <= 0) while
    the robot was free, and ends only once the bumper is farther than
    :attr:`RobotConfig.collision_release_m` from everything (the contact
    sensor then finds no contact at all). The hysteresis makes a robot pushing
    into a wall, which chatters by a millimetre, one collision, not many. The
    state is sampled at the end of each decision, the paper's step (§4: data
    "are recorded at each step").
    """

    __slots__ = ("count", "in_contact")

    def __init__(self) -> None:
        self.in_contact = False
        self.count = 0

    def update(self, found: float, dist: float) -> bool:
        """Feed the contact sensor's (found, min distance); return True on an onset."""
        if self.in_contact:
            if found <= 0:
                self.in_contact = False
            return False
        if found > 0 and dist <= 0:
            self.in_contact = True
            self.count += 1
            return True
        return False


def floor_heading(q: Sequence[float], a: int, planar: bool) -> tuple[float, float]:
    """The unit heading on the floor of the robot whose pose starts at ``q[a]``.

    Args:
        q: The ``qpos`` values as Python floats (every engine passes ``qpos.tolist()`` rows,
            so the arithmetic, and hence every blocked-move decision, is the same in all).
        a: Address of the robot's pose: ``x, y, yaw`` (planar) or ``x, y, z, qw, qx, qy, qz``.
        planar: Whether the pose is the planar chassis' ``x, y, yaw``.
    """
    if planar:
        yaw = q[a + 2]
        return math.cos(yaw), math.sin(yaw)
    w, x, y, z = q[a + 3], q[a + 4], q[a + 5], q[a + 6]
    hx = 1.0 - 2.0 * (y * y + z * z)  # the body's forward axis, projected on the floor
    hy = 2.0 * (x * y + w * z)
    n = math.sqrt(hx * hx + hy * hy)
    return (hx / n, hy / n) if n > 0 else (1.0, 0.0)


def blocked_move(
    command: int,
    in_contact: bool,
    q0: Sequence[float],
    q1: Sequence[float],
    a: int,
    planar: bool,
    limit: float,
) -> bool:
    """Whether one decision is a blocked move (docs/collision-rule.md, rule ``blocked``).

    A decision is blocked when its executed command is forward or backward, the bumper is
    in contact at its end (:attr:`CollisionTracker.in_contact`), and the centre's progress
    along the commanded direction (the heading at the decision's start) is below ``limit``
    (``TaskConfig.blocked_progress * TaskConfig.step_m``).

    Args:
        command: The executed command (after actuator noise).
        in_contact: The bumper's contact state at the decision's end.
        q0: ``qpos`` at the decision's start (Python floats).
        q1: ``qpos`` at its end.
        a: Address of the robot's pose in ``q0`` and ``q1``.
        planar: Whether the pose is the planar chassis' (see :func:`floor_heading`).
        limit: Progress (m) below which the move counts as stopped.
    """
    if not in_contact or (command != 0 and command != 3):
        return False
    hx, hy = floor_heading(q0, a, planar)
    progress = (q1[a] - q0[a]) * hx + (q1[a + 1] - q0[a + 1]) * hy
    return (progress if command == 0 else -progress) < limit


BEHAVIOUR_COUNTS = (
    "contact_decisions",
    "blocked_moves",
    "forward_moves",
    "backward_moves",
    "forward_area_cells",
)
"""The integer behaviour counts every engine records per episode (``EpisodeResult.behaviour``,
in this order; :mod:`mkalpha_mj.sim.behaviour` turns them into descriptors)."""


class BehaviourCounter:
    """Per-decision tallies of an episode's behaviour and of its collisions under the task's
    rule (docs/collision-rule.md): every engine feeds it the same values in the same order.

    Attributes:
        counted: Decision indices counted as collisions under the rule.
    """

    __slots__ = ("backward", "blocked", "cells", "contact", "counted", "forward", "limit", "rule")

    def __init__(self, task: TaskConfig) -> None:
        self.rule = task.collision_rule
        self.limit = task.blocked_progress * task.step_m
        self.contact = self.blocked = self.forward = self.backward = 0
        self.cells: set[tuple[int, int]] = set()
        self.counted: list[int] = []

    def update(
        self, t: int, command: int, onset: bool, in_contact: bool, blocked: bool, cell: tuple[int, int]
    ) -> bool:
        """Tally decision ``t``; return whether it counts as a collision under the rule."""
        self.contact += in_contact
        self.blocked += blocked
        if command == 0:
            self.forward += 1
            self.cells.add(cell)
        elif command == 3:
            self.backward += 1
        hit = onset if self.rule == "onset" else blocked
        if hit:
            self.counted.append(t)
        return hit

    @property
    def collisions(self) -> int:
        """Collisions so far under the rule."""
        return len(self.counted)

    def counts(self) -> tuple[int, ...]:
        """The :data:`BEHAVIOUR_COUNTS` values."""
        return (self.contact, self.blocked, self.forward, self.backward, len(self.cells))
