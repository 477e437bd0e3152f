"""The conclusive study's test episodes and per-run rows (docs/decisions.md D12.5, D12.9; module split:
D24.2): the unseen test episodes of every best in both fidelities (``test.csv``), the re-score under
another collision rule (``test_<rule>.csv``) and one row per run (``final.csv``). Every function takes
the evolution fidelity ``evolved``; the other fidelity is the re-score. The claims' comparisons are
in :mod:`studies.conclusive_comparisons`, the ceiling climbs in :mod:`studies.conclusive_ceiling`."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from mkalpha_mj.controllers.reference import reference_tables
from mkalpha_mj.evaluate.motion_scores import score_motion
from mkalpha_mj.evaluate.unseen import unseen_seeds
from mkalpha_mj.world.config import Scene
from mkalpha_mj.world.layout import parse_layout
from studies.common.output import say
from studies.common.runs import ARMS, RunRecord
from studies.conclusive_plan import FIDELITY, PLAN_ARMS, REFERENCES, RESCORE, RUN_ARMS


def finished_seeds(
    records: Sequence[RunRecord], budget: str, arms: Sequence[str] | None = None
) -> dict[str, list[int]]:
    """Per arm the budget plans (``arms``, default :data:`PLAN_ARMS`), the seeds whose run at
    ``budget`` is finished (a claim pairs the seeds both its arms have)."""
    arms = PLAN_ARMS.get(budget, tuple(RUN_ARMS)) if arms is None else arms
    return {arm: sorted(r.seed for r in records if r.arm == arm and budget_of(r) == budget) for arm in arms}


def pairs(seeds: dict[str, list[int]], a: str, b: str) -> list[int]:
    """The seeds both arms finished (none for an arm the budget does not plan)."""
    return sorted(set(seeds.get(a, ())) & set(seeds.get(b, ())))


def budget_of(rec: RunRecord) -> str:
    """The budget a run was evolved at (``scale``, ``paper``, ``smoke``)."""
    return str(rec.config.budget)


def test_jobs(
    records: Sequence[RunRecord], climbs: Sequence[dict[str, Any]] = ()
) -> tuple[pd.DataFrame, list[tuple[Scene, tuple[int, ...]]]]:
    """What is tested: each run's best, each climb's best and each layout's reference tables, in
    both fidelities.

    Returns:
        A frame of labels (``arm, budget, seed, name, fidelity``; references have
        ``budget`` ``-`` and ``seed`` -1) and the (scene, table) jobs in the same order.
    """
    labels: list[dict[str, Any]] = []
    jobs: list[tuple[Scene, tuple[int, ...]]] = []
    base = records[0].config.scene
    for fidelity in ("planar", "wheeled"):
        for r in records:
            scene = replace(r.config.scene, fidelity=fidelity)
            labels.append(
                {"arm": r.arm, "budget": budget_of(r), "seed": r.seed, "name": "best", "fidelity": fidelity}
            )
            jobs.append((scene, r.controller.table))
        for c in climbs:
            labels.append(
                {
                    "arm": c["arm"],
                    "budget": c["budget"],
                    "seed": c["seed"],
                    "name": "best",
                    "fidelity": fidelity,
                }
            )
            jobs.append((replace(c["scene"], fidelity=fidelity), c["table"]))
        for layout in dict.fromkeys(lay for _, lay in RUN_ARMS.values()):
            scene = replace(base, layout=parse_layout(ARMS[layout]).spec, fidelity=fidelity)
            refs = reference_tables(ARMS[layout])
            for name in REFERENCES:
                labels.append(
                    {"arm": f"ref_{layout}", "budget": "-", "seed": -1, "name": name, "fidelity": fidelity}
                )
                jobs.append((scene, refs[name][0]))
    return pd.DataFrame(labels), jobs


KEY = ["arm", "budget", "seed", "name", "fidelity"]


def test_frame(
    records: Sequence[RunRecord],
    climbs: Sequence[dict[str, Any]],
    out: Path,
    episodes: int,
    eval_seed: int,
    workers: int,
) -> pd.DataFrame:
    """Every tested controller on ``episodes`` unseen maze episodes, one row per episode (``test.csv``).

    Rows already in ``out/test.csv`` (same key, same number of episodes) are reused,
    so a rerun after more runs finished simulates only the new controllers. The file is that cache:
    it is written at full precision, and ``episode_seed`` is rewritten from ``run`` as the exact
    integer ``unseen_seeds(eval_seed, episodes)[run]`` (an earlier file held it as a rounded float).
    """
    labels, jobs = test_jobs(records, climbs)
    return scored_frame(labels, jobs, out / "test.csv", episodes, eval_seed, workers)


def scored_frame(
    labels: pd.DataFrame,
    jobs: Sequence[tuple[Scene, tuple[int, ...]]],
    path: Path,
    episodes: int,
    eval_seed: int,
    workers: int,
) -> pd.DataFrame:
    """The (scene, table) ``jobs`` labelled by ``labels`` (columns :data:`KEY`) on ``episodes``
    unseen episodes, one row per episode, cached in ``path`` as :func:`test_frame` describes."""
    old = pd.read_csv(path, dtype={"budget": str}) if path.is_file() else pd.DataFrame(columns=KEY)
    done = old.groupby(KEY).size() if len(old) else pd.Series(dtype=int)
    todo = [i for i, row in labels.iterrows() if int(done.get(tuple(row[k] for k in KEY), 0)) != episodes]
    if todo:
        say(f"conclusive: testing {len(todo)} controllers on {episodes} unseen episodes")
        new = score_motion([jobs[i] for i in todo], episodes, eval_seed, workers=workers)
        lab = labels.iloc[todo].reset_index(drop=True)
        scores = new.drop(columns=["job"]).rename(columns={"seed": "episode_seed"})
        new = pd.concat([lab.iloc[new["job"]].reset_index(drop=True), scores], axis=1)
        keep = old.merge(labels, on=KEY, how="inner") if len(old) else old
        keep = keep[~keep.set_index(KEY).index.isin(lab.set_index(KEY).index)]
        frame = pd.concat([keep, new], ignore_index=True) if len(keep) else new  # no empty-frame dtype loss
    else:
        frame = old.merge(labels, on=KEY, how="inner")
    frame = frame.sort_values([*KEY, "run"], kind="stable").reset_index(drop=True)
    seeds = np.asarray(unseen_seeds(eval_seed, episodes), dtype=np.int64)
    frame["episode_seed"] = seeds[frame["run"].to_numpy(dtype=np.int64)]
    frame.to_csv(path, index=False)
    return frame


PER_RUN = (
    "fitness",
    "area_cells",
    "forward_area_cells",
    "collisions",
    "contact_share",
    "collisions_per_100_cells",
    "collisions_per_m",
    "path_m",
    "area_cells_10mm",
    "area_cells_40mm",
)


def _validation(r: RunRecord) -> float:
    """The reported best's fitness on the held-out validation episodes (``resampled`` protocol,
    docs/decisions.md D12.2); ``nan`` for a run trained on the paper's fixed episodes, whose reported best is
    its training best."""
    value = r.final.get("validation_fitness", math.nan) if r.config.protocol == "resampled" else math.nan
    return float(value) if pd.notna(value) else math.nan


RULE_COLUMNS = ("fitness", "collisions", "collisions_per_100_cells", "collisions_per_m")
"""The per-run means that depend on the collision rule (docs/collision-rule.md): those a re-score
under another rule adds to ``final.csv`` as ``<rule>_<column>``."""


def rule_jobs(
    records: Sequence[RunRecord], rule: str, evolved: str = FIDELITY
) -> tuple[pd.DataFrame, list[tuple[Scene, tuple[int, ...]]]]:
    """Each run's best in the evolution fidelity ``evolved`` with collisions counted by ``rule``
    (docs/collision-rule.md; the same episodes, only the count differs): labels as
    :func:`test_jobs`'s and the (scene, table) jobs."""
    labels, jobs = [], []
    for r in records:
        task = replace(r.config.scene.task, collision_rule=rule)
        scene = replace(r.config.scene, fidelity=evolved, task=task)
        labels.append(
            {"arm": r.arm, "budget": budget_of(r), "seed": r.seed, "name": "best", "fidelity": evolved}
        )
        jobs.append((scene, r.controller.table))
    return pd.DataFrame(labels, columns=KEY), jobs


def rule_frame(
    records: Sequence[RunRecord],
    rule: str,
    out: Path,
    episodes: int,
    eval_seed: int,
    workers: int,
    evolved: str = FIDELITY,
) -> pd.DataFrame:
    """Every run's best re-scored under collision rule ``rule`` on the unseen episodes of
    ``test.csv`` (its evolution fidelity), one row per episode (``test_<rule>.csv``, the same cache
    as :func:`test_frame`)."""
    labels, jobs = rule_jobs(records, rule, evolved)
    return scored_frame(labels, jobs, out / f"test_{rule}.csv", episodes, eval_seed, workers)


def final_frame(
    records: Sequence[RunRecord],
    test: pd.DataFrame,
    evolved: str = FIDELITY,
    rules: Mapping[str, pd.DataFrame] | None = None,
) -> pd.DataFrame:
    """One row per run: training fitness, wall time, and the means of its best over the test episodes
    (``test_*`` in the evolution fidelity ``evolved``, ``<other>_*`` the re-score in the other one:
    ``wheeled_*`` for planar-evolved runs), and for each frame of ``rules`` (:func:`rule_frame`,
    by rule) the means of :data:`RULE_COLUMNS` re-scored under that rule, ``<rule>_*``."""
    means = test[test["name"] == "best"].groupby(KEY)[list(PER_RUN)].mean().reset_index()
    rule_means = {
        rule: f.groupby(["arm", "budget", "seed"])[list(RULE_COLUMNS)].mean()
        for rule, f in (rules or {}).items()
    }
    rows = []
    for r in records:
        row: dict[str, Any] = {
            "arm": r.arm,
            "kind": r.config.kind,
            "layout": r.config.scene.layout,
            "budget": budget_of(r),
            "seed": r.seed,
            "train_fitness": float(r.final["best_fitness"]),
            "validation_fitness": _validation(r),
            "generation_equivalents": float(r.final["generation_equivalent"]),
            "cache_hit_rate": r.cache_hit_rate,
            "wall_s": r.wall_s,
            "table": "".join(map(str, r.controller.table)),
            "n_test": int(test[test["name"] == "best"].groupby(KEY).size().max()),
        }
        for fid, prefix in ((evolved, "test"), (RESCORE[evolved], RESCORE[evolved])):
            m = means[(means["arm"] == r.arm) & (means["budget"] == budget_of(r)) & (means["seed"] == r.seed)]
            m = m[m["fidelity"] == fid]
            for col in PER_RUN:
                row[f"{prefix}_{col}"] = float(m[col].iloc[0]) if len(m) else math.nan
        for rule, rm in rule_means.items():
            key = (r.arm, budget_of(r), r.seed)
            for col in RULE_COLUMNS:
                row[f"{rule}_{col}"] = float(rm.loc[key, col]) if key in rm.index else math.nan
        rows.append(row)
    return pd.DataFrame(rows)
