"""Does the ceiling search reach the GP's bests? A measurement (docs/ceiling-and-design.md,
"The ceiling against the GP's bests").

For each layout arm of a finished set of GP runs (``RUNS/<arm>/seed_<n>/``, e.g. the
conclusive study's ``logs/conclusive/runs/scale``), it runs the ceiling search
(:func:`mkalpha_mj.evolve.design.ceiling.ceiling_search`, restarts, resampled training
episodes, choice on validation episodes) from the hand rule only, in the runs' own scene (read
from their ``config.json``: layout, fidelity, collision rule, episode length), and scores its
table on the very test episodes the GP bests were scored on (``TEST``, the study's
``test.csv``: its ``episode_seed`` column). It never sees a GP best.

Primary metric, named before the run: per arm and ceiling seed, the paired difference over test
episodes of the ceiling's table minus the arm's best GP best (the seed with the highest test
mean), with a paired bootstrap 95% interval; verdict (:func:`mkalpha_mj.analysis.comparisons.compare`,
symmetric): ``agrees`` (the ceiling is above the GP's best), ``disagrees`` (below) or
``inconclusive``. Beside it: the GP bests' mean and the hand rule::

    python -m mkalpha_mj.benchmarks.ceiling_vs_gp --runs logs/conclusive/runs/scale \\
        --test logs/conclusive/test.csv --json logs/ceiling_vs_gp.json
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from mkalpha_mj.analysis.comparisons import compare
from mkalpha_mj.controllers.files import load_controller
from mkalpha_mj.controllers.table import reactive_table
from mkalpha_mj.evaluate.evaluator import Evaluator
from mkalpha_mj.evolve.controllers.run import load_config
from mkalpha_mj.evolve.design.ceiling import CeilingSettings, ceiling_search
from mkalpha_mj.world.seeding import child_rng

__all__ = ["measure"]

ARMS = ("gp_paper_ga", "gp_uniform", "gp_our_ga")
"""The layout arms of the conclusive study (paper §6)."""


def _test_episodes(test: pd.DataFrame, arm: str, budget: str) -> list[int]:
    rows = test[(test["arm"] == arm) & (test["budget"] == budget) & (test["name"] == "best")]
    first = rows[rows["seed"] == rows["seed"].min()].sort_values("run")
    return [int(s) for s in first["episode_seed"]]


def measure(
    runs: Path,
    test_csv: Path,
    *,
    arms: Sequence[str] = ARMS,
    seeds: Sequence[int] = (0, 1),
    settings: CeilingSettings | None = None,
    budget: str = "scale",
    workers: int | None = None,
    progress: bool = True,
) -> dict[str, Any]:
    """The ceiling of each arm's layout against its GP bests, on the same test episodes."""
    settings = settings or CeilingSettings(evaluations=3000, runs=10, validation_runs=10)
    test = pd.read_csv(test_csv)
    rows: list[dict[str, Any]] = []
    for arm in arms:
        folders = sorted((runs / arm).glob("seed_*"), key=lambda p: int(p.name.split("_")[1]))
        config, _ = load_config(folders[0])
        scene = config.scene
        episodes = _test_episodes(test, arm, budget)
        bests = {
            int(f.name.split("_")[1]): load_controller(f / "best_controller.json").table for f in folders
        }
        hand = reactive_table(scene.sensor_layout.angles_deg)
        with Evaluator(scene, backend="process", workers=workers) as ev:
            gp_scores = ev.fitness(list(bests.values()), episodes)
            gp = {s: np.array([r.fitness for r in eps]) for s, (_, eps) in zip(bests, gp_scores, strict=True)}
            top = max(gp, key=lambda s: float(gp[s].mean()))
            (_, hand_eps), = ev.fitness([hand], episodes)
            hand_fit = np.array([r.fitness for r in hand_eps])
            for seed in seeds:
                t0 = time.perf_counter()
                res = ceiling_search(ev, [("hand", hand)], settings, 1000 + seed, child_rng(seed, 29, 1))
                wall = time.perf_counter() - t0
                (_, eps), = ev.fitness([res.table], episodes)
                fit = np.array([r.fitness for r in eps])
                c = compare(fit, gp[top], paired=True, names=("ceiling", "best GP"), metric="test fitness")
                lo, hi = c.ci.low, c.ci.high
                row = {
                    "arm": arm,
                    "layout": scene.layout,
                    "ceiling_seed": seed,
                    "ceiling_test_fitness": float(fit.mean()),
                    "best_gp_seed": top,
                    "best_gp_test_fitness": float(gp[top].mean()),
                    "mean_gp_test_fitness": float(np.mean([v.mean() for v in gp.values()])),
                    "gp_bests_below_ceiling": int(sum(v.mean() < fit.mean() for v in gp.values())),
                    "hand_test_fitness": float(hand_fit.mean()),
                    "difference": c.difference,
                    "ci_low": lo,
                    "ci_high": hi,
                    "effect_dz": c.effect,
                    "verdict": c.verdict,
                    "table": "".join(map(str, res.table)),
                    "evaluations": res.evaluations,
                    "wall_s": round(wall, 1),
                }
                rows.append(row)
                if progress:
                    print(
                        f"ceiling_vs_gp: {arm} seed {seed}: ceiling {row['ceiling_test_fitness']:.2f}, "
                        f"best GP {row['best_gp_test_fitness']:.2f} (diff {c.difference:+.2f} "
                        f"[{lo}, {hi}], {c.verdict}), {wall:.0f} s",
                        file=sys.stderr,
                        flush=True,
                    )
    return {
        "settings": {
            **asdict(settings),
            "budget": budget,
            "seeds": list(seeds),
            "test_episodes": len(episodes),
        },
        "scene_collision_rule": scene.task.collision_rule,
        "fidelity": scene.fidelity,
        "rows": rows,
    }


def main(argv: Sequence[str] | None = None) -> int:
    """Run the measurement and print (and with ``--json`` write) its rows."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", type=Path, required=True, help="folder of <arm>/seed_<n>/ GP runs")
    p.add_argument("--test", type=Path, required=True, help="the study's test.csv (episode seeds)")
    p.add_argument("--json", type=Path, default=None, help="write the result here")
    p.add_argument("--evaluations", type=int, default=3000, help="ceiling budget (default 3000)")
    p.add_argument("--seeds", type=int, default=2, help="ceiling seeds per arm (default 2)")
    p.add_argument("--workers", type=int, default=None)
    args = p.parse_args(argv)
    settings = CeilingSettings(evaluations=args.evaluations, runs=10, validation_runs=10)
    t0 = time.perf_counter()
    out = measure(args.runs, args.test, seeds=range(args.seeds), settings=settings, workers=args.workers)
    out["wall_s"] = round(time.perf_counter() - t0, 1)
    text = json.dumps(out, indent=2)
    if args.json is not None:
        from mkalpha_mj.util.safe_io import atomic_write_text

        atomic_write_text(args.json, text + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
