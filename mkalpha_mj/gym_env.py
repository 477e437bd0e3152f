"""The explore task as Gymnasium environments, through shimmy's dm-control wrapper.

Needs the ``gym`` extra (``pip install 'mkalpha-mj[gym]'``: gymnasium and shimmy)::

    import gymnasium
    from mkalpha_mj import gym_env

    gymnasium.register_envs(gym_env)            # importing it registers every id
    env = gymnasium.make("mkalpha_mj/Explore-v0", task_kwargs={"layout": "uniform"})
    # or, without the import: gymnasium.make("mkalpha_mj.gym_env:mkalpha_mj/Explore-v0")
    obs, info = env.reset(seed=3)               # the same episode for the same seed
    obs, reward, terminated, truncated, info = env.step(0)

One id per task of :data:`mkalpha_mj.tasks.SUITE`: ``Explore-v0`` (the paper's
maze), ``ExploreBox-v0``, ``ExploreComplex-v0``, each with a ``...Noiseless-v0``
twin. Observations are a ``Dict`` of ``percepts`` (Box 0..1) and ``ranges`` (Box
0..cutoff); the action is ``Discrete(4)`` (the commands); an episode ends
truncated after its 600 decisions. ``reset(seed=s)`` hands the task a
``RandomState(s)``, from which it draws the episode's seed, so it reproduces the
episode (:mod:`mkalpha_mj.tasks`); ``reset()`` alone goes on to the next episode.
"""

from __future__ import annotations

import contextlib
from typing import Any

from mkalpha_mj import tasks

__all__ = ["ENV_IDS", "make_env", "register_envs"]

NAMESPACE = "mkalpha_mj"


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
    try:
        from shimmy.dm_control_compatibility import DmControlCompatibilityV0
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError(
            "the Gymnasium environments need the gym extra: pip install 'mkalpha-mj[gym]'"
        ) from exc
    env = tasks.load(tasks.DOMAIN, task_name, task_kwargs, environment_kwargs)
    return DmControlCompatibilityV0(env, render_mode=render_mode, render_kwargs=render_kwargs)


def register_envs() -> None:
    """Register every suite task with Gymnasium (idempotent; done on import when gymnasium
    is installed, the Gymnasium 1.x convention: ``gymnasium.make("mkalpha_mj.gym_env:ID")``
    imports this module first)."""
    from gymnasium.envs.registration import register, registry

    for env_id, task_name in ENV_IDS.items():
        if env_id not in registry:
            register(env_id, entry_point=f"{__name__}:make_env", kwargs={"task_name": task_name})


with contextlib.suppress(ImportError):  # without the gym extra, make_env says what to install
    register_envs()
