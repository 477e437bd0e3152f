"""The conclusive study's ceiling (docs/decisions.md D12.1; module split: D24.2): per GP layout arm and
seed, hill climbs from the GP's best, the NN best of its layout, the hand rule and random tables on
the GP run's own training episodes (``runs/climb_<budget>/``), each climb beside its GP run
(``ceiling.csv``) and each start's gap to the best table found (``ceiling_methods.csv``)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from mkalpha_mj.controllers.files import load_controller
from mkalpha_mj.evolve.climb.config import ClimbConfig
from mkalpha_mj.evolve.climb.run import run_climb
from studies.common.output import say
from studies.common.runs import RunRecord, run_dir
from studies.conclusive_plan import FIDELITY, REFERENCES, RUN_ARMS
from studies.conclusive_tables import budget_of


def ceiling_climbs(
    records: Sequence[RunRecord],
    seeds: Sequence[int],
    runs: Path,
    budget: str,
    climb_budget: str,
    backend: str,
    workers: int | None,
) -> list[dict[str, Any]]:
    """Per GP layout arm and seed, a hill climb (docs/decisions.md D12.1) on the GP run's own training
    episodes, from the hand rule, that seed's GP best (and NN best, on its layout) at ``budget`` and
    random tables, at the
    ``quick`` climb budget (1000 evaluations, counted as the GP counts them)."""
    out = []
    for seed in seeds:
        for r in records:
            paper = r.config.search == "paper" and r.config.protocol == "paper"
            if r.seed != seed or budget_of(r) != budget or r.config.kind != "gp" or not paper:
                continue  # the ceiling measures the paper's search and protocol
            d = run_dir(runs, f"climb_{climb_budget}", r.arm, seed)
            others = [  # the NN best of the same seed and layout: a second start (docs/decisions.md D12.1)
                o.out_dir / "best_controller.json"
                for o in records
                if o.seed == seed
                and budget_of(o) == budget
                and o.config.kind != "gp"
                and o.config.scene.layout == r.config.scene.layout
            ]
            scene = r.config.scene
            config = ClimbConfig.preset(climb_budget, layout=scene.layout, fidelity=scene.fidelity)
            if not (d / "best_controller.json").is_file():
                resume = (d / "checkpoint" / "checkpoint.json").is_file()
                say(f"conclusive: climb {r.arm} seed {seed}")
                run_climb(
                    config,
                    seed,
                    d,
                    start_files=[r.out_dir / "best_controller.json", *others],
                    resume=resume,
                    backend=backend,
                    workers=workers,
                )
            ctl = load_controller(d / "best_controller.json")
            out.append(
                {
                    "arm": f"climb_{r.arm.removeprefix('gp_')}",
                    "gp_arm": r.arm,
                    "seed": seed,
                    "train_fitness": float(ctl.provenance["fitness"]),
                    "gp_train_fitness": float(r.final["best_fitness"]),
                    "local_optimum": bool(ctl.provenance.get("local_optimum", False)),
                    "scene": r.config.scene,
                    "table": ctl.table,
                    "budget": f"climb_{climb_budget}",
                    "dir": d,
                }
            )
    return out


def ceiling_table(
    climbs: Sequence[dict[str, Any]],
    test: pd.DataFrame,
    final: pd.DataFrame,
    budget: str,
    evolved: str = FIDELITY,
) -> pd.DataFrame:
    """Each climb beside its GP run: training and test fitness (in the evolution fidelity), and the
    GP's gap to the climb."""
    rows = []
    best = test[(test["name"] == "best") & (test["fidelity"] == evolved)]
    for c in climbs:
        t = best[(best["arm"] == c["arm"]) & (best["seed"] == c["seed"])]["fitness"].mean()
        f = final[(final["arm"] == c["gp_arm"]) & (final["seed"] == c["seed"]) & (final["budget"] == budget)]
        gp_test = float(f["test_fitness"].iloc[0]) if len(f) else math.nan
        rows.append(
            {
                "gp_arm": c["gp_arm"],
                "seed": c["seed"],
                "gp_train_fitness": c["gp_train_fitness"],
                "climb_train_fitness": c["train_fitness"],
                "train_gap": c["train_fitness"] - c["gp_train_fitness"],
                "gp_test_fitness": gp_test,
                "climb_test_fitness": float(t),
                "test_gap": float(t) - gp_test,
                "climb_local_optimum": c["local_optimum"],
            }
        )
    return pd.DataFrame(rows)


START_METHODS = ("GP best", "NN best", "hand rule", "random table")
"""The climbs' starts, in the order :func:`ceiling_methods` reports them."""


def _start_method(start: str) -> tuple[str, str]:
    """A ``climbs.csv`` start as (method, arm whose best it is, or ``""``)."""
    if start in REFERENCES:
        return "hand rule", ""
    if start.startswith("random_"):
        return "random table", ""
    arm = Path(start).parent.parent.name  # <runs>/<budget>/<arm>/seed_<s>/best_controller.json
    return ("GP best" if RUN_ARMS.get(arm, ("gp", ""))[0] == "gp" else "NN best"), arm


def ceiling_methods(
    climbs: Sequence[dict[str, Any]],
    test: pd.DataFrame,
    budget: str,
    evolved: str = FIDELITY,
) -> pd.DataFrame:
    """Each method's gap to the best table found (docs/decisions.md D12.1): one row per climb start of each
    climb seed (the GP best, the NN best on its layout, the hand rule, random tables), with the
    start's training fitness, where its own climb ended, the best table of all that seed's climbs,
    and on the test episodes (in ``evolved``) the start's fitness beside the best table's. Random
    starts are not tested (``nan``)."""
    tested = test[test["fidelity"] == evolved].groupby(["arm", "budget", "seed", "name"])["fitness"].mean()

    def mean_test(arm: str, run_budget: str, seed: int, name: str) -> float:
        return float(tested.get((arm, run_budget, seed, name), math.nan))

    rows = []
    for c in climbs:
        starts = pd.read_csv(c["dir"] / "climbs.csv", dtype={"start_table": str, "table": str})
        best_test = mean_test(c["arm"], c["budget"], c["seed"], "best")
        layout = c["gp_arm"].removeprefix("gp_")
        for s in starts.itertuples():
            method, arm = _start_method(str(s.start))
            if method == "hand rule":
                start_test = mean_test(f"ref_{layout}", "-", -1, str(s.start))
            elif arm:
                start_test = mean_test(arm, budget, c["seed"], "best")
            else:
                start_test = math.nan
            rows.append(
                {
                    "gp_arm": c["gp_arm"],
                    "seed": c["seed"],
                    "method": method,
                    "start_train_fitness": float(s.start_fitness),
                    "climbed_train_fitness": float(s.fitness),
                    "best_train_fitness": c["train_fitness"],
                    "train_gap": c["train_fitness"] - float(s.start_fitness),
                    "start_test_fitness": start_test,
                    "best_test_fitness": best_test,
                    "test_gap": best_test - start_test,
                    "evaluations": int(s.evaluations),
                    "local_optimum": bool(s.local_optimum),
                }
            )
    return pd.DataFrame(rows)
