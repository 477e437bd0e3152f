"""The unseen test episodes (mkalpha_mj.evaluate.unseen): one definition of the seeds, recorded in full."""

from __future__ import annotations

import numpy as np

from mkalpha_mj.evaluate.rollout import score_unseen
from mkalpha_mj.evaluate.unseen import unseen_episodes, unseen_seeds
from mkalpha_mj.sim.simulator import Simulator
from mkalpha_mj.world.config import Scene, TaskConfig
from mkalpha_mj.world.seeding import episode_seeds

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


def _arena_seeds_in(node: object) -> list[int]:
    """Every ``arena_seed`` value in a JSON tree."""
    if isinstance(node, dict):
        found = [int(v) for k, v in node.items() if k == "arena_seed" and isinstance(v, int)]
        return found + [s for v in node.values() for s in _arena_seeds_in(v)]
    if isinstance(node, list):
        return [s for v in node for s in _arena_seeds_in(v)]
    return []


def test_held_out_maze_seeds_are_never_a_training_arena_seed() -> None:
    """Invariant (docs/collision-rule.md, "Held-out mazes"): held-out arena seeds are distinct,
    in [HELD_OUT_FLOOR, 2**31), a prefix of longer lists, and none is an arena seed of any
    committed run's config.json (the training mazes); their episodes are not the training
    maze's unseen episodes."""
    import json
    from pathlib import Path

    from mkalpha_mj.evaluate.unseen import held_out_seeds
    from mkalpha_mj.world.seeding import HELD_OUT_FLOOR, held_out_arena_seeds

    held = held_out_arena_seeds(0, 200)
    assert len(set(held)) == 200 and all(HELD_OUT_FLOOR <= s < 2**31 for s in held)
    assert held_out_arena_seeds(0, 10) == held[:10] != held_out_arena_seeds(1, 10)
    logs = Path(__file__).resolve().parents[2] / "logs"
    trained = {s for p in logs.rglob("config.json") for s in _arena_seeds_in(json.loads(p.read_text()))}
    assert 0 in trained and all(s < HELD_OUT_FLOOR for s in trained)
    for root in range(5):
        assert not set(held_out_arena_seeds(root, 50)) & trained
    assert not set(held_out_seeds(5, 0, 20)) & set(unseen_seeds(5, 100))
    assert held_out_seeds(5, 0, 5) != held_out_seeds(5, 1, 5)


def test_a_metric_on_held_out_mazes_beside_the_training_maze() -> None:
    """Invariant: score_held_out runs the controller in other mazes (other geometry) on their own
    episodes, each row that maze's evaluate row; held_out_report's means are those rows' means
    and the training maze's unseen episodes'; a non-maze scene is refused."""
    import pytest

    from mkalpha_mj.evaluate.rollout import evaluate
    from mkalpha_mj.evaluate.unseen import held_out_report, held_out_scenes, score_held_out
    from mkalpha_mj.world.arenas import scene_arena

    scene = Scene(task=TaskConfig(decisions=40))
    mazes = held_out_scenes(scene, 3, 2)
    walls = [scene_arena(s).walls for s in (scene, *mazes)]
    assert all(not np.array_equal(np.asarray(walls[0]), np.asarray(w)) for w in walls[1:])
    held = score_held_out(WANDER, scene, 3, n_mazes=2, n_episodes=2)
    assert list(held["arena_seed"].unique()) == [m.arena_seed for m in mazes]
    direct = evaluate([WANDER], mazes[1], 2, "serial", seed=3, epoch=2)
    got = held[held["maze"] == 1].drop(columns=["maze", "arena_seed"]).reset_index(drop=True)
    assert got.to_csv() == direct.to_csv()
    report = held_out_report(WANDER, scene, 3, "area_cells", n_unseen=3, n_mazes=2, n_episodes=2)
    assert report["held_out"] == pytest.approx(float(held["area_cells"].mean()))
    assert report["held_out_per_maze"] == pytest.approx(held.groupby("maze")["area_cells"].mean().tolist())
    assert report["training_maze"] == pytest.approx(
        float(score_unseen(WANDER, scene, 3, 3)["area_cells"].mean())
    )
    with pytest.raises(ValueError, match="need a maze scene"):
        held_out_scenes(Scene(arena="box"), 0)
    with pytest.raises(ValueError, match="unknown metric 'speed'"):
        held_out_report(WANDER, scene, 3, "speed", n_unseen=2, n_mazes=1, n_episodes=1)
