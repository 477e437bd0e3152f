"""The dm-control explore task (paper §4), with dm_control's suite-test invariants."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mkalpha_mj import tasks
from mkalpha_mj.world.arenas import open_floor
from mkalpha_mj.world.config import Scene, TaskConfig
from mkalpha_mj.world.layout import PAPER_GENOME
from mkalpha_mj.world.placement import EpisodePlacement

SHORT = TaskConfig(decisions=40)


@pytest.mark.parametrize("arena", ["maze", "box", "complex"])
def test_observations_match_their_spec_and_are_finite(arena: str) -> None:
    """Every observation of an episode has the spec's shape and dtype and is finite."""
    env = tasks.explore(Scene(arena=arena, task=SHORT), 1)
    spec = env.observation_spec()
    ts = env.reset()
    rng = np.random.default_rng(0)
    while True:
        for name, array_spec in spec.items():
            value = ts.observation[name]
            array_spec.validate(value)
            assert np.all(np.isfinite(value))
        assert set(np.unique(ts.observation["percepts"])) <= {0.0, 1.0}
        if ts.last():
            break
        ts = env.step(int(rng.integers(0, 4)))
    env.action_spec().validate(np.int64(2))


def _rollout(seed: int, actions: list[int]) -> tuple[np.ndarray, list[float]]:
    env = tasks.explore(Scene(task=SHORT), seed)
    ts = env.reset()
    rewards = []
    for a in actions:
        ts = env.step(a)
        rewards.append(ts.reward)
    return env.task.metrics().trajectory, rewards


def test_same_seed_and_actions_give_the_same_trajectory() -> None:
    """Determinism: identical seeds and actions give an identical trajectory and rewards."""
    actions = list(np.random.default_rng(3).integers(0, 4, size=40))
    a = _rollout(5, actions)
    b = _rollout(5, actions)
    c = _rollout(6, actions)
    np.testing.assert_array_equal(a[0], b[0])
    assert a[1] == b[1]
    assert not np.array_equal(a[0], c[0])


def test_reset_restores_the_start() -> None:
    """Replaying an episode (seek) restores its start exactly: pose, obstacles, observation."""
    env = tasks.explore(Scene(task=SHORT), 2)
    first = env.reset()
    qpos0, mocap0 = env.physics.data.qpos.copy(), env.physics.data.mocap_pos.copy()
    for _ in range(10):
        env.step(0)
    env.task.seek(0)
    again = env.reset()
    np.testing.assert_array_equal(env.physics.data.qpos, qpos0)
    np.testing.assert_array_equal(env.physics.data.mocap_pos, mocap0)
    for name in first.observation:
        np.testing.assert_array_equal(first.observation[name], again.observation[name])
    assert env.task.metrics().decisions == 0


def test_an_episode_lasts_its_decisions_and_returns_its_fitness() -> None:
    """600 decisions by default (here 40); the summed reward equals the episode's fitness."""
    env = tasks.explore(Scene(task=SHORT), 0)
    ts = env.reset()
    total, steps = 0.0, 0
    while not ts.last():
        ts = env.step(0)
        total += ts.reward
        steps += 1
    metrics = env.task.metrics()
    assert steps == metrics.decisions == 40
    assert total == pytest.approx(metrics.fitness)


def _env_at_rest(config: TaskConfig) -> tuple[object, tasks.Explore]:
    env = tasks.explore(Scene(task=config.noiseless()), 0, arena=open_floor())
    env.reset()
    return env, env.task


def test_forward_moves_about_one_step_and_back_returns() -> None:
    """Forward moves about one 2 cm step straight ahead; backward comes back."""
    env, _task = _env_at_rest(TaskConfig(decisions=10))
    x0, y0, yaw0 = env.physics.robot_pose()  # type: ignore[attr-defined]
    env.step(0)  # type: ignore[attr-defined]
    x1, y1, _yaw1 = env.physics.robot_pose()  # type: ignore[attr-defined]
    moved = math.hypot(x1 - x0, y1 - y0)
    assert 0.017 < moved < 0.022
    heading = math.atan2(y1 - y0, x1 - x0)
    assert abs(math.remainder(heading - yaw0, 2 * math.pi)) < math.radians(3)
    env.step(3)  # type: ignore[attr-defined]
    x2, y2, _ = env.physics.robot_pose()  # type: ignore[attr-defined]
    assert math.hypot(x2 - x0, y2 - y0) < 0.004


@pytest.mark.parametrize(("command", "sign"), [(1, -1.0), (2, 1.0)])
def test_a_turn_rotates_10_to_20_degrees_in_place(command: int, sign: float) -> None:
    """From rest, turn right (1) is clockwise and turn left (2) counter-clockwise, by the
    decision's drawn angle (10-20 degrees, within 1.5 degrees), staying in place."""
    for seed_episode in range(3):
        env, task = _env_at_rest(TaskConfig(decisions=10))
        task.seek(seed_episode)
        env.reset()  # type: ignore[attr-defined]
        x0, y0, yaw0 = env.physics.robot_pose()  # type: ignore[attr-defined]
        env.step(command)  # type: ignore[attr-defined]
        x1, y1, yaw1 = env.physics.robot_pose()  # type: ignore[attr-defined]
        turned = math.degrees(math.remainder(yaw1 - yaw0, 2 * math.pi))
        drawn = float(task._draws.turn_deg[0])  # type: ignore[union-attr]
        assert 10.0 <= drawn <= 20.0
        assert sign * turned == pytest.approx(drawn, abs=1.5)
        assert 8.5 <= abs(turned) <= 21.5
        assert math.hypot(x1 - x0, y1 - y0) < 0.003


def test_driving_into_a_wall_counts_exactly_one_collision() -> None:
    """Pushing into a wall for many decisions is one collision onset, not many."""
    from mkalpha_mj.world.arenas import build_arena

    box = build_arena("box")
    config = TaskConfig(decisions=60).noiseless()
    env = tasks.explore(Scene(task=config), 0, arena=box)
    env.reset()
    # put the robot 10 cm from the east wall, facing it
    placement = env.task._draws.placement  # type: ignore[union-attr]
    start = EpisodePlacement(
        placement.obstacle_xy,
        placement.obstacle_yaw,
        placement.path_start,
        placement.path_end,
        placement.path_phase,
        np.array([0.45, 0.40]),
        0.0,
    )
    from mkalpha_mj.mjcf.scene_runtime import apply_placement

    apply_placement(env.physics.model.ptr, env.physics.data.ptr, env.physics.index, box, start)
    for _ in range(60):
        env.step(0)
    metrics = env.task.metrics()
    assert metrics.collisions == 1
    assert env.physics.robot_pose()[0] == pytest.approx(0.55, abs=0.003)


def test_moving_obstacles_move_deterministically_in_the_task() -> None:
    """In the training maze the movers change place during an episode, identically per seed."""

    def mocap_track(seed: int) -> np.ndarray:
        env = tasks.explore(Scene(task=SHORT), seed)
        env.reset()
        out = []
        for _ in range(20):
            env.step(1)
            out.append(env.physics.data.mocap_pos.copy())
        return np.array(out)

    a, b = mocap_track(4), mocap_track(4)
    np.testing.assert_array_equal(a, b)
    assert np.ptp(a[:, :, :2], axis=0).max() > 0.02  # some obstacle moved by more than 2 cm


@pytest.mark.parametrize("bad", [4, -1, 1.5, [0, 1]])
def test_bad_commands_are_refused(bad: object) -> None:
    """A command outside 0..3 (or not one integer) is a ValueError naming it."""
    env = tasks.explore(Scene(task=SHORT), 0)
    env.reset()
    with pytest.raises(ValueError, match="command"):
        env.step(bad)


def test_bad_options_are_refused() -> None:
    """Unknown task, layout or arena names and impossible configs are ValueErrors."""
    with pytest.raises(ValueError, match="unknown task"):
        tasks.load("mkalpha", "dance")
    with pytest.raises(ValueError, match="unknown domain"):
        tasks.load("cartpole", "explore")
    with pytest.raises(ValueError, match="RandomState"):
        tasks.explore(random=1.5)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="genes"):
        tasks.explore(Scene(layout=PAPER_GENOME + "0"))
    with pytest.raises(ValueError, match="unknown arena"):
        tasks.explore(Scene(arena="kitchen"))
    with pytest.raises(ValueError, match="probability"):
        TaskConfig(sensor_error_prob=1.5)
    with pytest.raises(ValueError, match="whole number"):
        tasks.explore(Scene(task=TaskConfig(decision_period_s=0.21)))


# ------------------------------------------------------------ suite conventions
def _metrics_under(env: object, table: list[int]) -> tuple[np.ndarray, int]:
    m = tasks.run_table(env, table)  # type: ignore[arg-type]
    return m.trajectory, m.collisions


WANDER = [0, 1, 2, 1, 2, 1, 2, 1, 3, 1, 2, 1, 2, 1, 2, 1]


def test_load_takes_the_suite_signature_and_an_integer_random_is_the_seed() -> None:
    """tasks.load(domain, task, task_kwargs=..., environment_kwargs=...) as dm_control.suite.load;
    task_kwargs={"random": 7} gives episode k = episode_seed(7, "task", k), exactly the episode
    the library's own factory tasks.explore(scene, 7) runs."""
    env = tasks.load("mkalpha", "explore", task_kwargs={"random": 7, "task_config": SHORT})
    ref = tasks.explore(Scene(task=SHORT), 7)
    for _ in range(2):
        a, b = _metrics_under(env, WANDER), _metrics_under(ref, WANDER)
        np.testing.assert_array_equal(a[0], b[0])
        assert a[1] == b[1]
    assert env.task.seed == 7 and env.task.episode == 1
    env = tasks.load(
        "mkalpha", "explore", environment_kwargs={"flat_observation": True}, visualize_reward=True
    )
    assert env.task.visualize_reward is True
    assert set(env.reset().observation) == {"observations"}  # environment_kwargs reached control


def test_suite_has_every_arena_and_noise_variant_and_each_runs_to_spec() -> None:
    """SUITE names one task per arena plus a noiseless twin of each; every one runs an episode
    whose observations validate against their bounded specs (dm_control's suite test)."""
    expected = {"explore", "explore_box", "explore_complex"}
    assert set(tasks.SUITE) == expected | {f"{n}_noiseless" for n in expected}
    for name in tasks.SUITE:
        env = tasks.load("mkalpha", name, task_kwargs={"random": 1, "task_config": TaskConfig(decisions=5)})
        arena = {"explore": "maze", "explore_box": "box", "explore_complex": "complex"}
        assert env.task.arena.name == arena[name.removesuffix("_noiseless")]
        noiseless = env.task.config == env.task.config.noiseless()
        assert noiseless is name.endswith("_noiseless")
        spec = env.observation_spec()
        ts = env.reset()
        while True:
            for key, array_spec in spec.items():
                array_spec.validate(ts.observation[key])
            if ts.last():
                break
            ts = env.step(1)


def test_specs_are_bounded_and_the_action_is_discrete() -> None:
    """The action is DiscreteArray(4); percepts are bounded 0..1 and ranges 0..cutoff."""
    from dm_env import specs

    env = tasks.explore(Scene(task=SHORT), 0)
    action = env.action_spec()
    assert isinstance(action, specs.DiscreteArray) and action.num_values == 4
    obs = env.observation_spec()
    for key, high in (("percepts", 1.0), ("ranges", 0.10)):
        assert isinstance(obs[key], specs.BoundedArray)
        np.testing.assert_array_equal(obs[key].minimum, 0.0)
        np.testing.assert_array_equal(obs[key].maximum, high)
        assert obs[key].shape == (4,)


def test_ranges_read_the_cutoff_when_nothing_is_in_range() -> None:
    """Where a rangefinder sees nothing within its cutoff (MuJoCo: -cutoff with nothing beyond,
    +cutoff with a surface beyond), the observation reads the cutoff, one value; elsewhere it
    reads the distance itself."""
    env = tasks.explore(Scene(task=SHORT), 0, arena=open_floor())
    ts = env.reset()
    raw = env.physics.ranges()
    assert np.all(raw < 0)  # an open floor: nothing anywhere
    np.testing.assert_array_equal(ts.observation["ranges"], 0.10)
    env = tasks.explore(Scene(task=SHORT), 0)
    seen_near = False
    ts = env.reset()
    for _ in range(40):
        raw = env.physics.ranges()
        obs = ts.observation["ranges"]
        near = (raw >= 0) & (raw < 0.10)
        np.testing.assert_array_equal(obs[near], raw[near])
        np.testing.assert_array_equal(obs[~near], 0.10)
        seen_near |= bool(near.any())
        ts = env.step(0)
    assert seen_near


def test_a_random_state_draws_the_episode_and_reseeding_reproduces_it() -> None:
    """random=RandomState(s): reseeding the task's state with the same s gives the same
    episode, another s another one; replacing the state of an integer-seeded task (what
    shimmy's reset(seed=...) does) switches it to drawing from that state."""
    env = tasks.explore(Scene(task=SHORT), random=np.random.RandomState(3))
    a = _metrics_under(env, WANDER)
    env.task._random = np.random.RandomState(3)
    b = _metrics_under(env, WANDER)
    env.task._random = np.random.RandomState(4)
    c = _metrics_under(env, WANDER)
    np.testing.assert_array_equal(a[0], b[0])
    assert not np.array_equal(a[0], c[0])
    with pytest.raises(ValueError, match="integer seed"):
        env.task.seek(0)
    seeded = tasks.explore(Scene(task=SHORT), 5)
    seeded.task._random = np.random.RandomState(3)
    np.testing.assert_array_equal(_metrics_under(seeded, WANDER)[0], a[0])
