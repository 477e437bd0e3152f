"""A controller on unseen test episodes: which episodes, and each one recorded in full (paper §4, §7).

The paper scores each controller as "the average of 10 simulation runs" (§4)
and then asks how it generalises. Here the test episodes of a scene are
:func:`unseen_seeds`: ``episode_seed(seed, "evaluate", 0, r)`` for
``r < n_episodes`` (DESIGN.md, "Randomness"). No training episode (purposes
``fitness`` and ``resampled``) or validation episode is among them, whatever
the root seeds, because the purpose is part of every episode seed.

Every unseen-episode evaluation takes its episodes from here:

* :func:`mkalpha_mj.rollout.score_unseen`, the scalar metrics through the fast
  :class:`~mkalpha_mj.evaluator.Evaluator` (any backend, with the fitness
  cache); ``rollout.evaluate``'s default purpose and epoch are these seeds';
* :func:`unseen_episodes`, the episodes recorded in full (poses, commands,
  percepts, contact) on :class:`~mkalpha_mj.simulator.Simulator`, for what
  the scalars do not hold: :func:`mkalpha_mj.motion_scores.score_motion` and
  the studies' command shares and wall motions.

Both engines give the same scalar metrics on the same seeds (tested).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence

from mkalpha_mj.config import Scene
from mkalpha_mj.episode import EpisodeMetrics
from mkalpha_mj.seeding import episode_seeds
from mkalpha_mj.simulator import Simulator

__all__ = ["UNSEEN_PURPOSE", "unseen_episodes", "unseen_seeds"]

UNSEEN_PURPOSE = "evaluate"
"""The seed purpose of the test episodes (:data:`mkalpha_mj.seeding.PURPOSES`)."""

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

    One :class:`~mkalpha_mj.simulator.Simulator` per process serves the scene
    (rebuilt when the scene changes); an episode is a pure function of scene,
    table and seed, so reusing it changes no result.

    Args:
        scene: Layout, fidelity, arena, task and robot.
        table: The command for each percept number.
        seeds: Episode seeds, usually ``unseen_seeds(seed, n)`` or a slice of it.

    Yields:
        :class:`~mkalpha_mj.episode.EpisodeMetrics` with the per-decision arrays, in seed order.
    """
    sim = _simulator(scene)
    for s in seeds:
        yield sim.run(table, s, full=True)
