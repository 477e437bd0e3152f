"""The explore task as Gymnasium environments, through shimmy's dm-control wrapper.

Needs the ``gym`` extra (from a clone, ``pip install -e '.[gym]'``: gymnasium and shimmy)::

    import gymnasium
    from mkalpha_mj.sim import gym_env

    gymnasium.register_envs(gym_env)            # importing it registers every id
    env = gymnasium.make("mkalpha_mj/Explore-v0", task_kwargs={"layout": "uniform"})
    # or, without the import: gymnasium.make("mkalpha_mj.sim.gym_env:mkalpha_mj/Explore-v0")
    obs, info = env.reset(seed=3)               # the same episode for the same seed
    obs, reward, terminated, truncated, info = env.step(0)

One id per task of :data:`mkalpha_mj.tasks.SUITE`: ``Explore-v0`` (the paper's
maze), ``ExploreBox-v0``, ``ExploreComplex-v0``, each with a ``...Noiseless-v0``
twin. Observations are a ``Dict`` of ``percepts`` (Box 0..1) and ``ranges`` (Box
0..cutoff), both ``float32``; the action is ``Discrete(4)`` (the commands); an episode
ends truncated after its 600 decisions (registered as ``max_episode_steps``, so
``env.spec`` says it too). ``metadata["render_fps"]`` is 4, one frame per decision
(0.25 s). ``gymnasium.utils.env_checker.check_env(env.unwrapped)`` passes with no
warning (on the wrapped env Gymnasium warns that it is wrapped). ``reset(seed=s)`` hands the task a
``RandomState(s)``, from which it draws the episode's seed, so it reproduces the
episode (:mod:`mkalpha_mj.sim.task`); ``reset()`` alone goes on to the next episode.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from mkalpha_mj import tasks
from mkalpha_mj.world.config import TaskConfig

__all__ = ["ENV_IDS", "MAX_EPISODE_STEPS", "make_env", "register_envs"]

NAMESPACE = "mkalpha_mj"
MAX_EPISODE_STEPS = TaskConfig().decisions
"""Decisions of an episode with the default task (600), registered as ``max_episode_steps``."""


def _env_id(task_name: str) -> str:
    words = task_name.split("_")
    return f"{NAMESPACE}/{''.join(w.capitalize() for w in words)}-v0"


ENV_IDS: dict[str, str] = {_env_id(name): name for name in tasks.SUITE}


def make_env(
    task_name: str = "explore",
    task_kwargs: dict[str, Any] | None = None,
    environment_kwargs: dict[str, Any] | None = None,
    render_mode: str | None = None,
    render_kwargs: dict[str, Any] | None = None,
) -> Any:
    """A Gymnasium environment of one suite task (``shimmy.DmControlCompatibilityV0``)."""
    if _MKalphaEnv is None:  # pragma: no cover - depends on the environment
        raise ImportError("the Gymnasium environments need the gym extra: pip install -e '.[gym]' in a clone")
    env = tasks.load(tasks.DOMAIN, task_name, task_kwargs, environment_kwargs)
    return _MKalphaEnv(env, render_mode=render_mode, render_kwargs=render_kwargs)


def _float32_space(space: Any) -> Any:
    """A ``Dict`` of ``Box`` spaces with the same bounds in ``float32``."""
    from gymnasium import spaces

    return spaces.Dict(
        {
            key: spaces.Box(
                low=box.low.astype(np.float32), high=box.high.astype(np.float32), dtype=np.float32
            )
            for key, box in space.spaces.items()
        }
    )


def _float32(obs: Any) -> dict[str, np.ndarray]:
    """An observation dict with every array in ``float32``."""
    return {key: np.asarray(value, dtype=np.float32) for key, value in obs.items()}


def register_envs() -> None:
    """Register every suite task with Gymnasium (idempotent; done on import when gymnasium
    is installed, the Gymnasium 1.x convention: ``gymnasium.make("mkalpha_mj.sim.gym_env:ID")``
    imports this module first)."""
    from gymnasium.envs.registration import register, registry

    for env_id, task_name in ENV_IDS.items():
        if env_id not in registry:
            register(
                env_id,
                entry_point=f"{__name__}:make_env",
                kwargs={"task_name": task_name},
                max_episode_steps=MAX_EPISODE_STEPS,
            )


_MKalphaEnv: Any = None
try:
    from shimmy.dm_control_compatibility import DmControlCompatibilityV0
except ImportError:  # without the gym extra, make_env says what to install
    pass
else:

    class _MKalphaEnv(DmControlCompatibilityV0):  # type: ignore[no-redef]
        """shimmy's wrapper with float32 observations and one rendered frame per decision."""

        def __init__(
            self, env: Any, render_mode: str | None = None, render_kwargs: dict[str, Any] | None = None
        ) -> None:
            super().__init__(env, render_mode=render_mode, render_kwargs=render_kwargs)
            # shimmy writes 1000 x the control timestep (250) into the class's shared metadata
            fps = round(1.0 / env.control_timestep())
            self.metadata: dict[str, Any] = {**DmControlCompatibilityV0.metadata, "render_fps": fps}
            self.observation_space: Any = _float32_space(self.observation_space)

        def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
            obs, info = super().reset(**kwargs)
            return _float32(obs), info

        def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
            obs, reward, terminated, truncated, info = super().step(action)
            return _float32(obs), reward, terminated, truncated, info

    register_envs()
