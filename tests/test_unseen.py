"""The unseen test episodes (mkalpha_mj.unseen): one definition of the seeds, recorded in full."""

from __future__ import annotations

import numpy as np

from mkalpha_mj.config import Scene, TaskConfig
from mkalpha_mj.rollout import score_unseen
from mkalpha_mj.seeding import episode_seeds
from mkalpha_mj.simulator import Simulator
from mkalpha_mj.unseen import unseen_episodes, unseen_seeds

WANDER = (0, 1, 2, 3, 1, 2, 3, 0, 2, 3, 0, 1, 3, 0, 1, 2)


def test_unseen_seeds_are_the_evaluate_purpose_and_no_training_episode() -> None:
    """Invariant: the test episodes are episode_seed(seed, "evaluate", 0, r), a prefix of each
    other, and none is a fitness (training) episode of the same root seed."""
    assert unseen_seeds(5, 6) == episode_seeds(5, "evaluate", 0, 6)
    assert unseen_seeds(5, 6)[:3] == unseen_seeds(5, 3)
    assert not set(unseen_seeds(5, 50)) & set(episode_seeds(5, "fitness", 0, 50))


def test_unseen_episodes_are_fresh_simulator_runs_in_any_scene_order() -> None:
    """Invariant: the recorded episodes equal a fresh Simulator's full runs, also when two scenes
    alternate (the per-process simulator is rebuilt), and their scalars are score_unseen's rows."""
    scenes = [Scene(task=TaskConfig(decisions=40)), Scene(task=TaskConfig(decisions=40), fidelity="planar")]
    seeds = unseen_seeds(2, 3)
    for scene in (*scenes, scenes[0]):
        fresh = Simulator(scene)
        got = list(unseen_episodes(scene, WANDER, seeds))
        assert [m.seed for m in got] == list(seeds)
        for m in got:
            want = fresh.run(WANDER, m.seed, full=True)
            assert m.row() == want.row() and m.consulted == want.consulted
            assert np.array_equal(m.trajectory, want.trajectory) and np.array_equal(m.commands, want.commands)
    frame = score_unseen(WANDER, scenes[0], 3, 2)
    rows = [m.row() for m in unseen_episodes(scenes[0], WANDER, seeds)]
    assert frame[list(rows[0])].to_dict(orient="records") == rows
