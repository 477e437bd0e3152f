"""The Gymnasium environments (mkalpha_mj.sim.gym_env): registered, checked by gymnasium itself."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest
from helpers.common import require

from mkalpha_mj.sim import gym_env
from mkalpha_mj.world.config import TaskConfig


@pytest.fixture(autouse=True)
def _gym_extra() -> None:
    have = all(importlib.util.find_spec(m) is not None for m in ("gymnasium", "shimmy", "imageio"))
    require(have, "the gym extra (gymnasium, shimmy, imageio) is not installed (make test installs it)")


def _gymnasium():  # type: ignore[no-untyped-def]
    import gymnasium

    return gymnasium


SHORT = {"task_config": TaskConfig(decisions=12)}


def test_every_suite_task_is_registered() -> None:
    """One Gymnasium id per SUITE task, under the mkalpha_mj namespace; make() with the
    module prefix ("mkalpha_mj.sim.gym_env:ID") works in a fresh interpreter."""
    gymnasium = _gymnasium()
    gym_env.register_envs()
    gym_env.register_envs()  # idempotent
    assert "mkalpha_mj/Explore-v0" in gymnasium.registry
    assert set(gym_env.ENV_IDS.values()) == {
        "explore",
        "explore_noiseless",
        "explore_box",
        "explore_box_noiseless",
        "explore_complex",
        "explore_complex_noiseless",
    }
    for env_id in gym_env.ENV_IDS:
        assert env_id in gymnasium.registry
    code = (
        "import gymnasium; env = gymnasium.make('mkalpha_mj.sim.gym_env:mkalpha_mj/ExploreBox-v0'); "
        "print(env.action_space)"
    )
    import os
    import subprocess
    import sys
    from pathlib import Path

    root = str(Path(__file__).resolve().parents[2])
    done = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        env={**os.environ, "PYTHONPATH": root},
        timeout=300,
        check=False,
    )
    assert done.returncode == 0 and "Discrete(4)" in done.stdout, done.stderr[-2000:]


def test_spec_metadata_and_observations_match_the_task() -> None:
    """A decision is 0.25 s, so render_fps is 4; the registered spec truncates at the task's
    600 decisions; observations are float32 and inside their float32 spaces."""
    gymnasium = _gymnasium()
    env = gymnasium.make("mkalpha_mj/ExploreBox-v0", task_kwargs=SHORT)
    assert env.metadata["render_fps"] == 4
    assert env.unwrapped.metadata["render_fps"] == 4
    assert env.spec.max_episode_steps == 600 == TaskConfig().decisions
    for key in ("percepts", "ranges"):
        assert env.observation_space[key].dtype == np.float32
    obs, _ = env.reset(seed=1)
    for _ in range(3):
        assert all(value.dtype == np.float32 for value in obs.values())
        assert obs in env.observation_space
        obs, *_ = env.step(0)


def test_check_env_gives_no_warning() -> None:
    """check_env on the unwrapped environment, render check included, warns about nothing
    (every warning is an error here)."""
    import warnings

    from gymnasium.utils.env_checker import check_env

    gymnasium = _gymnasium()
    env = gymnasium.make("mkalpha_mj/Explore-v0", task_kwargs=SHORT)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)


def test_the_environment_passes_gymnasiums_check_env() -> None:
    """gymnasium.utils.env_checker.check_env passes (on main: "Deterministic step observations
    are not equivalent for the same seed and action")."""
    from gymnasium.utils.env_checker import check_env

    gymnasium = _gymnasium()
    gym_env.register_envs()
    env = gymnasium.make("mkalpha_mj/Explore-v0", task_kwargs=SHORT)
    check_env(env.unwrapped, skip_render_check=True)
    assert isinstance(env.action_space, gymnasium.spaces.Discrete) and env.action_space.n == 4
    assert env.observation_space["percepts"].high.max() == 1.0
    assert env.observation_space["ranges"].high.max() == pytest.approx(0.10)


def test_reset_with_a_seed_reproduces_the_episode_and_it_ends_truncated() -> None:
    """reset(seed=3) twice gives the same episode (observations, rewards) under the same
    actions, seed 4 another; after its decisions the episode ends truncated, not terminated."""
    env = gym_env.make_env("explore", task_kwargs=SHORT)
    actions = [0, 1, 0, 2, 0, 0, 3, 0, 1, 0, 0, 2]

    def episode(seed: int) -> tuple[list[np.ndarray], list[float], bool]:
        obs, _ = env.reset(seed=seed)
        seen, rewards = [obs["ranges"]], []
        for a in actions:
            obs, reward, terminated, truncated, _ = env.step(a)
            seen.append(obs["ranges"])
            rewards.append(reward)
            assert not terminated
        return seen, rewards, truncated

    a, b, c = episode(3), episode(3), episode(4)
    np.testing.assert_array_equal(np.array(a[0]), np.array(b[0]))
    assert a[1] == b[1] and a[2] is True
    assert not np.array_equal(np.array(a[0]), np.array(c[0]))


@pytest.mark.parametrize("rule", ["onset", "blocked"])
def test_the_gymnasium_reward_counts_collisions_by_the_tasks_rule(rule: str) -> None:
    """Invariant (docs/collision-rule.md): a forward-only Gymnasium episode's summed reward is
    the fitness the fast engine gives the same episode under the same collision rule, and
    the task's collision count is the engine's."""
    from mkalpha_mj.sim.simulator import Simulator
    from mkalpha_mj.world.config import Scene

    config = TaskConfig(decisions=80, collision_rule=rule)
    env = gym_env.make_env("explore", task_kwargs={"task_config": config})
    env.reset(seed=3)
    total = 0.0
    for _ in range(config.decisions):
        total += float(env.step(0)[1])
    m = env.unwrapped._env.task.metrics()
    fast = Simulator(Scene(task=config)).run((0,) * 16, m.seed)
    assert (m.collisions, m.behaviour) == (fast.collisions, fast.behaviour)
    assert total == pytest.approx(fast.fitness, abs=1e-9)
    if rule == "blocked":
        assert fast.collisions == fast.behaviour[1] > 5
