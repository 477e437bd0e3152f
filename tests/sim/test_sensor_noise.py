"""Analog sensor thresholds and decision jitter (docs/decisions.md D13.3 and D13.4).

``RobotConfig.sensor_thresholds_m`` gives each sensor its own detection distance (the
analog-sensor variant); ``RobotConfig.decision_jitter`` varies each decision's length
(the robustness sweep). At their defaults nothing changes (keys, draws, results); away
from them the serial engine, the batch engine and, for thresholds, the dm-control task
agree exactly.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from mkalpha_mj import tasks
from mkalpha_mj.sim.batch_engine import BatchRunner
from mkalpha_mj.sim.episode import draw_substeps, percept_number
from mkalpha_mj.sim.simulator import Simulator
from mkalpha_mj.util.overrides import apply_sets
from mkalpha_mj.world.config import RobotConfig, Scene, TaskConfig
from mkalpha_mj.world.seeding import episode_seed

WANDER = (0, 1, 2, 1, 2, 1, 2, 1, 1, 1, 2, 1, 2, 1, 2, 1)
ANALOG = RobotConfig(sensor_cutoff_m=0.15, sensor_thresholds_m=(0.05, 0.15, 0.08, 0.12))


def test_defaults_leave_keys_and_json_unchanged() -> None:
    robot = RobotConfig()
    assert "decision_jitter" not in robot.to_json()
    assert "sensor_thresholds_m" not in robot.to_json()
    assert "sensor_thresholds_m" not in robot.every_field_json()
    base = Scene("uniform")
    assert Scene("uniform", robot=RobotConfig(decision_jitter=0.0, sensor_thresholds_m=())).key == base.key
    keys = {
        base.key,
        Scene("uniform", robot=RobotConfig(decision_jitter=0.2)).key,
        Scene("uniform", robot=ANALOG).key,
    }
    assert len(keys) == 3


def test_thresholds_round_trip_through_json_and_set() -> None:
    text = json.dumps(ANALOG.to_json())
    again = RobotConfig(**json.loads(text))
    assert again == ANALOG and again.sensor_thresholds_m == (0.05, 0.15, 0.08, 0.12)
    scene = apply_sets(
        Scene("uniform"), ["robot.sensor_cutoff_m=0.15", "robot.sensor_thresholds_m=0.05,0.15,0.08,0.12"]
    )
    assert scene.robot == ANALOG


def test_percept_number_takes_one_cutoff_or_one_per_sensor() -> None:
    ranges = np.array([0.04, 0.09, 0.11, -1.0])
    assert percept_number(ranges, 0.02, 0.10) == 0b0011
    assert percept_number(ranges, 0.02, (0.03, 0.10, 0.12, 0.15)) == 0b0110
    assert RobotConfig().thresholds(4) == (0.10,) * 4


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"sensor_thresholds_m": (0.05, 0.2)}, r"sensor_thresholds_m\[1\]=0.2 must be in"),
        ({"sensor_thresholds_m": (0.0,)}, r"sensor_thresholds_m\[0\]=0.0"),
        ({"sensor_thresholds_m": "0.05"}, "must be a list of distances"),
        ({"sensor_thresholds_m": (0.05, True)}, "must hold numbers"),
        ({"decision_jitter": -0.1}, "decision_jitter must be >= 0"),
        ({"decision_jitter": 1.0}, r"decision_jitter must be in \[0, 1\)"),
    ],
)
def test_bad_values_get_one_line(kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match) as err:
        RobotConfig(**kwargs)
    assert "\n" not in str(err.value)


def test_a_threshold_per_sensor_must_match_the_layout() -> None:
    with pytest.raises(ValueError, match="sensor_thresholds_m has 2 values for 4 sensors"):
        Scene("uniform", robot=RobotConfig(sensor_thresholds_m=(0.05, 0.08)))


def test_thresholds_at_the_cutoff_are_the_digital_sensor() -> None:
    task = TaskConfig(decisions=120)
    digital = Simulator(Scene("uniform", task=task, fidelity="planar"))
    same = Simulator(
        Scene("uniform", task=task, fidelity="planar", robot=RobotConfig(sensor_thresholds_m=(0.10,) * 4))
    )
    for seed in (1, 2):
        assert digital.run(WANDER, seed).row() == same.run(WANDER, seed).row()


@pytest.mark.parametrize("fidelity", ["planar", "wheeled"])
def test_thresholds_agree_across_dm_control_serial_and_batch(fidelity: str) -> None:
    """Analog thresholds: the dm-control task, the serial engine and the batch engine give the same
    episode (percepts included), and the thresholds change what the robot sees."""
    scene = Scene("uniform", task=TaskConfig(decisions=150), fidelity=fidelity, robot=ANALOG)
    env = tasks.explore(scene, 9)
    sim = Simulator(scene)
    slow = tasks.run_table(env, WANDER)
    fast = sim.run(WANDER, episode_seed(9, "task", 0), full=True)
    assert slow.row() == fast.row()
    np.testing.assert_array_equal(slow.percepts, fast.percepts)
    seeds = (3, 4, 5)
    batch = BatchRunner(Simulator(scene)).run([(WANDER, s) for s in seeds])
    assert batch == [sim.result(WANDER, s) for s in seeds]
    digital = Simulator(dataclasses.replace(scene, robot=RobotConfig()))
    seen = [sim.run(WANDER, s, full=True).percepts for s in seeds]
    assert any(
        not np.array_equal(a, digital.run(WANDER, s, full=True).percepts)
        for a, s in zip(seen, seeds, strict=True)
    )


def test_the_jitter_plan_is_seeded_bounded_and_apart_from_the_episode_draws() -> None:
    assert draw_substeps(7, 10, 0.0, 50) is None
    plan = draw_substeps(7, 10, 0.3, 5000)
    assert plan is not None and plan.shape == (5000,)
    assert plan.min() >= 7 and plan.max() <= 13 and {7, 13} <= set(plan.tolist())
    assert abs(plan.mean() - 10) < 0.1
    again = draw_substeps(7, 10, 0.3, 5000)
    assert again is not None
    np.testing.assert_array_equal(plan, again)
    tiny = draw_substeps(7, 1, 0.9, 200)
    assert tiny is not None and tiny.min() >= 1
    base = Simulator(Scene("uniform", task=TaskConfig(decisions=60)))
    jit = Simulator(Scene("uniform", task=TaskConfig(decisions=60), robot=RobotConfig(decision_jitter=0.3)))
    a, b = base.draws(4), jit.draws(4)
    np.testing.assert_array_equal(a.placement.robot_xy, b.placement.robot_xy)
    np.testing.assert_array_equal(a.flip_mask, b.flip_mask)
    assert base.substep_plan(4) is None
    memo = jit.substep_plan(4)  # memoised per seed, read-only since every episode of the seed shares it
    assert memo is not None and memo is jit.substep_plan(4) and not memo.flags.writeable
    np.testing.assert_array_equal(memo, draw_substeps(4, jit.n_sub, 0.3, 60))


@pytest.mark.parametrize("fidelity", ["planar", "wheeled"])
def test_jitter_changes_the_episode_and_batch_equals_serial(fidelity: str) -> None:
    task = TaskConfig(decisions=150)
    base = Simulator(Scene("uniform", task=task, fidelity=fidelity))
    scene = Scene("uniform", task=task, fidelity=fidelity, robot=RobotConfig(decision_jitter=0.4))
    sim = Simulator(scene)
    seeds = (1, 2, 3, 4)
    serial = [sim.result(WANDER, s) for s in seeds]
    assert serial != [base.result(WANDER, s) for s in seeds]
    assert BatchRunner(Simulator(scene)).run([(WANDER, s) for s in seeds]) == serial
    assert BatchRunner(Simulator(scene), nthread=2).run([(WANDER, s) for s in seeds]) == serial


def test_the_dm_control_task_refuses_jitter_in_one_line() -> None:
    with pytest.raises(ValueError, match=r"decision_jitter=0\.2: dm-control steps every decision"):
        tasks.explore(Scene("uniform", robot=RobotConfig(decision_jitter=0.2)), 0)
