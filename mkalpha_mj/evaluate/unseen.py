"""A controller on unseen test episodes: which episodes, and each one recorded in full (paper §4, §7).

The paper scores each controller as "the average of 10 simulation runs" (§4)
and then asks how it generalises. Here the test episodes of a scene are
:func:`unseen_seeds`: ``episode_seed(seed, "evaluate", 0, r)`` for
``r < n_episodes`` (docs/design.md, "Randomness"). No training episode (purposes
``fitness`` and ``resampled``) or validation episode is among them, whatever
the root seeds, because the purpose is part of every episode seed.

Every unseen-episode evaluation takes its episodes from here:

* :func:`mkalpha_mj.evaluate.rollout.score_unseen`, the scalar metrics through the fast
  :class:`~mkalpha_mj.evaluate.evaluator.Evaluator` (any backend, with the fitness
  cache); ``rollout.evaluate``'s default purpose and epoch are these seeds';
* :func:`unseen_episodes`, the episodes recorded in full (poses, commands,
  percepts, contact) on :class:`~mkalpha_mj.sim.simulator.Simulator`, for what
  the scalars do not hold: :func:`mkalpha_mj.evaluate.motion_scores.score_motion` and
  the studies' command shares and wall motions.

Both engines give the same scalar metrics on the same seeds (tested).

**Held-out mazes** (docs/collision-rule.md, "Held-out mazes"). Unseen episodes
are new starts and noise in the training maze. :func:`held_out_scenes` gives the
scene in mazes never trained in (arena seeds from
:func:`mkalpha_mj.world.seeding.held_out_arena_seeds`), :func:`held_out_seeds` their
test episodes (purpose ``evaluate``, epoch ``1 + maze index``: none is an
unseen episode of the training maze), :func:`score_held_out` a controller on
them, and :func:`held_out_report` a metric there beside the training maze's
unseen episodes.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import replace
from typing import TYPE_CHECKING, Any

from mkalpha_mj.sim.episode import EpisodeMetrics
from mkalpha_mj.sim.simulator import Simulator
from mkalpha_mj.world.config import Scene
from mkalpha_mj.world.seeding import HELD_OUT_FLOOR, UNSEEN_PURPOSE, episode_seeds, held_out_arena_seeds

if TYPE_CHECKING:
    import pandas as pd

    from mkalpha_mj.controllers.files import Controller

__all__ = [
    "HELD_OUT_EPISODES",
    "HELD_OUT_MAZES",
    "UNSEEN_PURPOSE",
    "held_out_report",
    "held_out_scenes",
    "held_out_seeds",
    "score_held_out",
    "unseen_episodes",
    "unseen_seeds",
]

HELD_OUT_MAZES = 10
"""Held-out mazes a controller is tested in unless told (docs/collision-rule.md)."""
HELD_OUT_EPISODES = 10
"""Test episodes in each held-out maze unless told."""


_SIMULATORS: dict[str, Simulator] = {}
"""This process's simulator of the last scene used (a worker keeps its compiled model)."""


def unseen_seeds(seed: int, n_episodes: int) -> tuple[int, ...]:
    """The seeds of ``n_episodes`` test episodes: ``episode_seed(seed, "evaluate", 0, r)``.

    Raises:
        ValueError: On a negative seed.
    """
    return episode_seeds(seed, UNSEEN_PURPOSE, 0, n_episodes)


def _simulator(scene: Scene) -> Simulator:
    sim = _SIMULATORS.get(scene.key)
    if sim is None:
        _SIMULATORS.clear()
        sim = _SIMULATORS[scene.key] = Simulator(scene)
    return sim


def unseen_episodes(scene: Scene, table: Sequence[int], seeds: Sequence[int]) -> Iterator[EpisodeMetrics]:
    """The episodes of ``seeds`` (from :func:`unseen_seeds`) under ``table``, each recorded in full.

    One :class:`~mkalpha_mj.sim.simulator.Simulator` per process serves the scene
    (rebuilt when the scene changes); an episode is a pure function of scene,
    table and seed, so reusing it changes no result.

    Args:
        scene: Layout, fidelity, arena, task and robot.
        table: The command for each percept number.
        seeds: Episode seeds, usually ``unseen_seeds(seed, n)`` or a slice of it.

    Yields:
        :class:`~mkalpha_mj.sim.episode.EpisodeMetrics` with the per-decision arrays, in seed order.
    """
    sim = _simulator(scene)
    for s in seeds:
        yield sim.run(table, s, full=True)


def held_out_scenes(scene: Scene, seed: int, n_mazes: int = HELD_OUT_MAZES) -> list[Scene]:
    """``scene`` in each of ``n_mazes`` held-out mazes (arena seeds
    :func:`~mkalpha_mj.world.seeding.held_out_arena_seeds` of ``seed``; all else unchanged).

    Raises:
        ValueError: When ``scene`` is not a maze, or already in a held-out maze.
    """
    if scene.arena != "maze":
        raise ValueError(f"held-out mazes need a maze scene, got arena {scene.arena!r}")
    if scene.arena_seed >= HELD_OUT_FLOOR:
        raise ValueError(f"arena seed {scene.arena_seed} is a held-out maze's, not a training maze's")
    return [replace(scene, arena_seed=s) for s in held_out_arena_seeds(seed, n_mazes)]


def held_out_seeds(seed: int, maze: int, n_episodes: int = HELD_OUT_EPISODES) -> tuple[int, ...]:
    """The test episodes of held-out maze number ``maze``: ``episode_seed(seed, "evaluate", 1 + maze, r)``
    (epoch 0 is the training maze's unseen episodes)."""
    return episode_seeds(seed, UNSEEN_PURPOSE, 1 + maze, n_episodes)


def score_held_out(
    controller: Controller | Sequence[int],
    scene: Scene,
    seed: int,
    n_mazes: int = HELD_OUT_MAZES,
    n_episodes: int = HELD_OUT_EPISODES,
    backend: str = "serial",
    workers: int | None = None,
) -> pd.DataFrame:
    """A controller on ``n_episodes`` test episodes in each of ``n_mazes`` held-out mazes.

    Returns:
        One row per (maze, episode): ``maze, arena_seed``, then the columns of
        :func:`mkalpha_mj.evaluate.rollout.evaluate` (``run`` is the episode's index in its maze).
    """
    import pandas as pd

    from mkalpha_mj.evaluate.evaluator import Evaluator
    from mkalpha_mj.evaluate.rollout import evaluate

    frames = []
    for i, maze in enumerate(held_out_scenes(scene, seed, n_mazes)):
        with Evaluator(maze, backend=backend, workers=workers) as ev:
            f = evaluate(
                [controller], maze, n_episodes, seed=seed, purpose=UNSEEN_PURPOSE, epoch=1 + i, evaluator=ev
            )
        f.insert(0, "arena_seed", maze.arena_seed)
        f.insert(0, "maze", i)
        frames.append(f)
    return pd.concat(frames, ignore_index=True)


def held_out_report(
    controller: Controller | Sequence[int],
    scene: Scene,
    seed: int,
    metric: str = "fitness",
    *,
    n_unseen: int = 100,
    n_mazes: int = HELD_OUT_MAZES,
    n_episodes: int = HELD_OUT_EPISODES,
    backend: str = "serial",
    workers: int | None = None,
) -> dict[str, Any]:
    """A metric on held-out mazes beside the training maze's unseen episodes.

    Args:
        controller: The controller (or table) to test.
        scene: Its training scene (a maze; the training arena seed).
        seed: Root seed of the test episodes and of the held-out mazes.
        metric: A column of :func:`mkalpha_mj.evaluate.rollout.evaluate` (``fitness``, ``area_cells``,
            ``collisions``, a behaviour descriptor, ...).
        n_unseen: Unseen episodes in the training maze (:func:`unseen_seeds`).
        n_mazes: Held-out mazes.
        n_episodes: Test episodes per held-out maze.
        backend: Evaluation backend (results do not depend on it).
        workers: Its workers.

    Returns:
        ``metric``, ``training_maze`` (the mean over the unseen episodes), ``held_out`` (the
        mean over all held-out episodes), ``held_out_per_maze`` (one mean per maze, in order),
        ``arena_seeds``, ``n_unseen``, ``n_mazes``, ``n_episodes``.

    Raises:
        ValueError: On an unknown metric.
    """
    from mkalpha_mj.evaluate.rollout import score_unseen

    train = score_unseen(controller, scene, n_unseen, seed, backend=backend, workers=workers)
    if metric not in train.columns or metric in ("controller", "run", "seed"):
        raise ValueError(f"unknown metric {metric!r}; choose a column of rollout.evaluate")
    held = score_held_out(controller, scene, seed, n_mazes, n_episodes, backend=backend, workers=workers)
    per_maze = held.groupby("maze")[metric].mean()
    return {
        "metric": metric,
        "training_maze": float(train[metric].mean()),
        "held_out": float(held[metric].mean()),
        "held_out_per_maze": [float(v) for v in per_maze.tolist()],
        "arena_seeds": [int(s) for s in held.groupby("maze")["arena_seed"].first().tolist()],
        "n_unseen": n_unseen,
        "n_mazes": n_mazes,
        "n_episodes": n_episodes,
    }
