"""The co-design study's equal-budget comparison (docs/decisions.md D13.2, D24): ``compare.csv``.

The sequential design (our sensor GA's ``fixed_count`` layout, then the GP on it) against
co-evolution of the layout with a GP tree and with a command table, each arm run at
``compare_evals`` evaluations per seed (:data:`studies.codesign_landscape.BUDGETS`), every best
scored on the refinement held-out set through the :class:`~studies.codesign.work.Landscape`
(journalled). :mod:`studies.codesign.summary` judges the arms from the table.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

import pandas as pd

from mkalpha_mj.evolve.codesign.config import CodesignConfig
from mkalpha_mj.evolve.codesign.run import run_codesign
from mkalpha_mj.evolve.controllers.config import EvolutionConfig
from mkalpha_mj.evolve.controllers.run import run_evolution
from studies.codesign.work import Landscape

__all__ = ["COMPARE_ARMS", "compare_config", "comparison"]

COMPARE_ARMS: dict[str, str] = {
    "sequential": "our sensor GA's fixed_count layout, then `mkalpha evolve gp` on it",
    "codesign": "`mkalpha evolve codesign --controller gp` (layout + GP tree)",
    "codesign_table": "`mkalpha evolve codesign --controller table` (layout + command table)",
}
"""The arms of the equal-budget comparison, each run at ``compare_seeds`` seeds (paired by seed)."""


def compare_config(arm: str, size: dict[str, Any], ga_layout: str) -> EvolutionConfig | CodesignConfig:
    """The config of one arm's runs: the budget's preset at ``compare_evals`` evaluations and the
    study's decisions per episode, in the planar fidelity (``sequential``: the GP on ``ga_layout``)."""
    preset = size["compare_budget"]
    common = {"evaluations": size["compare_evals"], "steps": size["steps"], "fidelity": "planar"}
    if preset == "smoke":
        common["runs"] = size["runs"]
    if arm == "sequential":
        return EvolutionConfig.preset("gp", preset, layout=ga_layout, **common)
    return CodesignConfig.preset(preset, controller="gp" if arm == "codesign" else "table", **common)


def comparison(
    args: argparse.Namespace, size: dict[str, Any], land: Landscape, ga_layout: str, runs: Path
) -> pd.DataFrame:
    """The arms of :data:`COMPARE_ARMS` at equal budgets, per seed (each run resumes from its own
    checkpoint; each best scored on the refinement held-out set)."""
    rows = []
    for seed in range(size["compare_seeds"]):
        for arm in COMPARE_ARMS:
            run_dir = runs / arm / f"seed_{seed}"
            if not (run_dir / "best_controller.json").is_file():
                t0 = time.perf_counter()
                config = compare_config(arm, size, ga_layout)
                if isinstance(config, EvolutionConfig):
                    resume = (run_dir / "checkpoint" / "checkpoint.json").is_file()
                    run_evolution(
                        config, seed, run_dir, resume=resume, backend=args.backend, workers=args.workers
                    )
                else:
                    resume = (run_dir / "config.json").is_file()
                    run_codesign(
                        config, seed, run_dir, resume=resume, backend=args.backend, workers=args.workers
                    )
                wall = time.perf_counter() - t0
                land.journal.add({"phase": "compare_run", "layout": f"{arm}/seed_{seed}", "wall_s": wall})
            e = land.score_file(f"{arm}/seed_{seed}", run_dir / "best_controller.json")
            rows.append(
                {
                    "arm": arm,
                    "seed": seed,
                    "layout": e["design"],
                    "train": e["train"],
                    "heldout": e["fitness"],
                    "area": e["area"],
                    "collisions": e["collisions"],
                    "evaluations": size["compare_evals"],
                }
            )
    return pd.DataFrame(rows)
