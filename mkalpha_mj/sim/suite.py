"""The ``mkalpha`` domain as a dm-control suite (dm_control suite style): the tasks by name in
:data:`SUITE` (``explore``, ``explore_box``, ``explore_complex`` and their ``_noiseless``
twins), :func:`load` as ``dm_control.suite.load`` takes it, and :func:`suite_scene`, the scene
of a task's ``task_kwargs``. The public face is :mod:`mkalpha_mj.tasks`."""

from __future__ import annotations

from typing import Any

import numpy as np
from dm_control.rl import control
from dm_control.utils import containers

from mkalpha_mj.sim.task import explore
from mkalpha_mj.world.arenas import Arena
from mkalpha_mj.world.config import FIDELITIES, ArenaConfig, PlanarConfig, RobotConfig, Scene, TaskConfig
from mkalpha_mj.world.layout import SensorLayout, parse_layout

__all__ = ["DOMAIN", "SUITE", "load", "suite_scene"]

DOMAIN = "mkalpha"
SUITE = containers.TaggedTasks()


def suite_scene(
    arena: str | Arena = "maze",
    *,
    layout: str | SensorLayout = "101000010000010",
    arena_seed: int = 0,
    task_config: TaskConfig | None = None,
    robot_config: RobotConfig | None = None,
    arena_config: ArenaConfig | None = None,
    fidelity: str = "wheeled",
    planar_config: PlanarConfig | None = None,
) -> tuple[Scene, Arena | None]:
    """The scene (and hand-built geometry, if ``arena`` is one) of a suite task's ``task_kwargs``:
    the names :func:`load` and the Gymnasium environments take (``layout``, ``task_config``, ...)."""
    if fidelity not in FIDELITIES:
        raise ValueError(f"unknown fidelity {fidelity!r}; choose one of {', '.join(FIDELITIES)}")
    robot = robot_config or RobotConfig()
    scene = Scene(
        parse_layout(layout, robot.sensors, robot.n_slots).spec,
        "maze" if isinstance(arena, Arena) else arena,
        arena_seed,
        task_config or TaskConfig(),
        robot,
        arena_config or ArenaConfig(),
        fidelity=fidelity,
        planar=planar_config or PlanarConfig(),
    )
    return scene, arena if isinstance(arena, Arena) else None


def _suite_task(arena: str, noisy: bool) -> Any:
    def factory(
        random: int | np.random.RandomState | None = None,
        environment_kwargs: dict[str, Any] | None = None,
        **task_kwargs: Any,
    ) -> control.Environment:
        cfg = task_kwargs.pop("task_config", None) or TaskConfig()
        scene, geometry = suite_scene(
            task_kwargs.pop("arena", arena), task_config=cfg if noisy else cfg.noiseless(), **task_kwargs
        )
        return explore(scene, arena=geometry, environment_kwargs=environment_kwargs, random=random)

    name = "explore" + ("" if arena == "maze" else f"_{arena}") + ("" if noisy else "_noiseless")
    factory.__name__ = factory.__qualname__ = name
    factory.__doc__ = f"The explore task in the {arena} arena" + (
        " with the paper's noise." if noisy else " without noise (percepts and commands exact)."
    )
    return factory


for _arena in ("maze", "box", "complex"):
    for _noisy in (True, False):
        SUITE.add("benchmarking" if _noisy else "noiseless")(_suite_task(_arena, _noisy))


def load(
    domain_name: str,
    task_name: str,
    task_kwargs: dict[str, Any] | None = None,
    environment_kwargs: dict[str, Any] | None = None,
    visualize_reward: bool = False,
) -> control.Environment:
    """A task of the ``mkalpha`` domain by name, as ``dm_control.suite.load`` takes it.

    Args:
        domain_name: ``"mkalpha"``.
        task_name: A name in ``SUITE`` (``explore``, ``explore_box``, ...).
        task_kwargs: ``random`` (the seed) and the scene's settings by :func:`suite_scene`'s
            names (``layout``, ``arena``, ``arena_seed``, ``task_config``, ...).
        environment_kwargs: Keyword arguments of ``control.Environment``.
        visualize_reward: Stored on the task, as the suite does (no geom changes colour).
    """
    if domain_name != DOMAIN:
        raise ValueError(f"unknown domain {domain_name!r}; this one is {DOMAIN!r}")
    if task_name not in SUITE:
        raise ValueError(f"unknown task {task_name!r}; choose one of {', '.join(SUITE)}")
    env: control.Environment = SUITE[task_name](environment_kwargs=environment_kwargs, **(task_kwargs or {}))
    env.task.visualize_reward = visualize_reward
    return env
