"""The ceiling against the GP's bests (mkalpha_mj/benchmarks/ceiling_vs_gp.py): on two smoke GP
runs and their test episodes, the ceiling's table is scored on exactly those episodes, and each
row's numbers follow from the per-episode fitnesses."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from mkalpha_mj import cli
from mkalpha_mj.benchmarks.ceiling_vs_gp import measure
from mkalpha_mj.controllers.files import load_controller
from mkalpha_mj.evaluate.evaluator import Evaluator
from mkalpha_mj.evolve.controllers.run import load_config
from mkalpha_mj.evolve.design.ceiling import CeilingSettings
from mkalpha_mj.world.seeding import episode_seeds


def test_ceiling_rows_are_scored_on_the_gp_test_episodes(tmp_path: Path) -> None:
    runs = tmp_path / "runs"
    for seed in (0, 1):
        argv = ["-q", "evolve", "gp", "--budget", "smoke", "--evaluations", "60", "--backend", "serial"]
        assert cli.main([*argv, "--seed", str(seed), "-o", str(runs / "gp_paper_ga" / f"seed_{seed}")]) == 0
    episodes = [int(s) for s in episode_seeds(7, "evaluate", 0, 4)]
    test = pd.DataFrame(
        [
            {"arm": "gp_paper_ga", "budget": "smoke", "name": "best", "seed": s, "run": r, "episode_seed": e}
            for s in (0, 1)
            for r, e in enumerate(episodes)
        ]
    )
    test.to_csv(tmp_path / "test.csv", index=False)
    settings = CeilingSettings(evaluations=12, runs=1, validation_runs=1)
    out = measure(
        runs, tmp_path / "test.csv", arms=["gp_paper_ga"], seeds=[0], settings=settings, budget="smoke",
        workers=1, progress=False,
    )
    (row,) = out["rows"]
    assert out["settings"]["test_episodes"] == 4 and row["evaluations"] == 12
    config, _ = load_config(runs / "gp_paper_ga" / "seed_0")
    with Evaluator(config.scene, backend="serial") as ev:
        table = tuple(int(c) for c in row["table"])
        folder = runs / "gp_paper_ga"
        gp = {s: load_controller(folder / f"seed_{s}" / "best_controller.json").table for s in (0, 1)}
        scores = {name: ev.fitness([t], episodes)[0][0] for name, t in [("ceiling", table), *gp.items()]}
    top = max((0, 1), key=lambda s: scores[s])
    assert row["best_gp_seed"] == top
    assert np.isclose(row["ceiling_test_fitness"], scores["ceiling"])
    assert np.isclose(row["difference"], scores["ceiling"] - scores[top])
    assert np.isclose(row["mean_gp_test_fitness"], (scores[0] + scores[1]) / 2)
    assert row["gp_bests_below_ceiling"] == sum(scores[s] < scores["ceiling"] for s in (0, 1))
    assert row["verdict"] in ("agrees", "disagrees", "inconclusive")
