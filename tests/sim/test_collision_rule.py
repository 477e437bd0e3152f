"""The collision rules (docs/collision-rule.md): ``onset`` and ``blocked``, per decision and
on hand-built episodes, and the settings that select them."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from mkalpha_mj import tasks
from mkalpha_mj.mjcf.scene_runtime import apply_placement
from mkalpha_mj.sim.episode import BehaviourCounter, blocked_move
from mkalpha_mj.util.overrides import apply_tree
from mkalpha_mj.world.arenas import build_arena
from mkalpha_mj.world.config import STUDY_COLLISION_RULE, Scene, TaskConfig
from mkalpha_mj.world.placement import EpisodePlacement

LIMIT = 0.5 * 0.02  # blocked_progress x step_m at the defaults


def _planar(x: float, y: float, yaw: float) -> list[float]:
    return [x, y, yaw]


def _free(x: float, y: float, yaw: float) -> list[float]:
    return [x, y, 0.05, math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]


@pytest.mark.parametrize("pose", [_planar, _free])
def test_a_move_is_blocked_only_in_contact_short_of_half_a_step(pose) -> None:  # type: ignore[no-untyped-def]
    """Invariant: forward or backward, in contact, progress along the start heading below
    the limit; turns and free moves never; the heading is the start's (yaw 90 degrees here)."""
    planar = pose is _planar
    q0 = pose(0.0, 0.0, math.pi / 2)
    ahead_short = pose(0.0, 0.004, math.pi / 2)  # 4 mm along +y, the heading
    ahead_full = pose(0.0, 0.019, math.pi / 2)
    sideways = pose(0.019, 0.0, math.pi / 2)  # slid 19 mm, but across the heading
    back_full = pose(0.0, -0.019, math.pi / 2)
    assert blocked_move(0, True, q0, ahead_short, 0, planar, LIMIT)
    assert not blocked_move(0, True, q0, ahead_full, 0, planar, LIMIT)
    assert blocked_move(0, True, q0, sideways, 0, planar, LIMIT)
    assert not blocked_move(0, False, q0, ahead_short, 0, planar, LIMIT)  # no contact
    assert not blocked_move(3, True, q0, back_full, 0, planar, LIMIT)
    assert blocked_move(3, True, q0, ahead_short, 0, planar, LIMIT)  # backward, but went ahead
    for turn in (1, 2):
        assert not blocked_move(turn, True, q0, q0, 0, planar, LIMIT)
    shifted = [9.0, *q0]  # the pose's address is honoured
    assert blocked_move(0, True, shifted, [9.0, *ahead_short], 1, planar, LIMIT)


def test_the_counter_counts_by_its_rule() -> None:
    """A hand-built sequence (onset, then pushing, then a free turn and a forward move):
    ``onset`` counts the one onset, ``blocked`` the blocked moves; the behaviour counts are
    the same under both rules."""
    #          t: command, onset, in_contact, blocked, cell
    steps = [
        (0, False, False, False, (0, 0)),
        (0, True, True, False, (1, 0)),
        (0, False, True, True, (1, 0)),
        (0, False, True, True, (1, 0)),
        (3, False, True, True, (1, 0)),
        (1, False, True, False, (1, 0)),
        (3, False, False, False, (0, 0)),
    ]
    out = {}
    for rule in ("onset", "blocked"):
        c = BehaviourCounter(TaskConfig(collision_rule=rule))
        hits = [c.update(t, *s) for t, s in enumerate(steps)]
        out[rule] = (c.collisions, c.counted, hits, c.counts())
    assert out["onset"][:2] == (1, [1])
    assert out["blocked"][:2] == (3, [2, 3, 4])
    assert out["onset"][3] == out["blocked"][3] == (5, 3, 4, 2, 2)  # contact, blocked, fwd, back, cells


def _push_along_the_wall(rule: str, decisions: int = 60):  # type: ignore[no-untyped-def]
    """The box arena, noiseless: the robot 10 cm from the east wall, heading 20 degrees off
    the wall's normal, driving forward for every decision."""
    box = build_arena("box")
    env = tasks.explore(
        Scene(task=TaskConfig(decisions=decisions, collision_rule=rule).noiseless()), 0, arena=box
    )
    env.reset()
    p = env.task._draws.placement  # type: ignore[union-attr]
    start = EpisodePlacement(
        p.obstacle_xy, p.obstacle_yaw, p.path_start, p.path_end, p.path_phase, np.array([0.45, 0.30]), 0.35
    )
    apply_placement(env.physics.model.ptr, env.physics.data.ptr, env.physics.index, box, start)
    total = 0.0
    for _ in range(decisions):
        total += env.step(0).reward or 0.0
    return env.task.metrics(), total


def test_pushing_along_a_wall_is_one_onset_and_many_blocked_moves() -> None:
    """Invariant (docs/collision-rule.md): one episode, two rules. Driving into a wall at an
    angle for 60 decisions touches once (``onset``: 1 collision) and is stopped at most of
    the decisions after the touch (``blocked``: one collision per blocked move); the physics,
    trajectory and contact state do not depend on the rule, and the summed reward is the
    fitness under each."""
    onset, r_onset = _push_along_the_wall("onset")
    blocked, r_blocked = _push_along_the_wall("blocked")
    np.testing.assert_array_equal(onset.trajectory, blocked.trajectory)
    np.testing.assert_array_equal(onset.in_contact, blocked.in_contact)
    assert onset.behaviour == blocked.behaviour
    contact, n_blocked, forward, backward, _cells = onset.behaviour
    assert onset.collisions == 1 and forward == 60 and backward == 0
    assert blocked.collisions == n_blocked >= 40
    assert contact >= n_blocked and all(onset.in_contact[list(blocked.collision_steps)])
    assert min(blocked.collision_steps) > onset.collision_steps[0]
    assert r_onset == onset.fitness and r_blocked == blocked.fitness
    assert blocked.fitness == onset.fitness - 10.0 * (n_blocked - 1)


def test_the_rule_is_a_setting_that_old_configs_read_as_onset() -> None:
    """A config without the field is ``onset``, and an ``onset`` scene's key and JSON are what
    they were before the field (committed runs reproduce); ``blocked`` is written and keyed
    (the fitness cache never mixes the rules); a bad rule is one line naming it."""
    old = Scene().to_json()
    assert "collision_rule" not in old["task"] and "blocked_progress" not in old["task"]
    assert apply_tree(Scene(), old, "config.json").task.collision_rule == "onset"
    study = Scene(task=TaskConfig(collision_rule=STUDY_COLLISION_RULE))
    assert STUDY_COLLISION_RULE == "blocked"
    assert study.to_json()["task"]["collision_rule"] == "blocked"
    assert study.key != Scene().key
    assert Scene(task=TaskConfig(blocked_progress=0.4, collision_rule="blocked")).key != study.key
    back = apply_tree(Scene(), json.loads(json.dumps(study.to_json())), "config.json")
    assert back == study
    with pytest.raises(ValueError, match="unknown collision_rule 'touch'"):
        TaskConfig(collision_rule="touch")
    with pytest.raises(ValueError, match="blocked_progress must be in"):
        TaskConfig(blocked_progress=0.0)
