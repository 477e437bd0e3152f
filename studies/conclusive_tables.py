"""The conclusive study's tables (docs/decisions.md D12.1, D12.2, D12.5, D12.6): the unseen test episodes of
every best,
one row per run, the claims' paired comparisons, the collision-weight and cell-size sweeps, the GA's
region alignment and the ceiling climbs. Every function takes the evolution fidelity ``evolved``;
the other fidelity is the re-score."""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from mkalpha_mj.analysis import stats
from mkalpha_mj.analysis.comparisons import Comparison, compare
from mkalpha_mj.controllers.files import load_controller
from mkalpha_mj.controllers.reference import reference_tables
from mkalpha_mj.evaluate.motion_scores import score_motion
from mkalpha_mj.evaluate.unseen import unseen_seeds
from mkalpha_mj.evolve.climb.config import ClimbConfig
from mkalpha_mj.evolve.climb.run import run_climb
from mkalpha_mj.evolve.sensors.config import SensorGAConfig
from mkalpha_mj.evolve.sensors.ga import run_ga
from mkalpha_mj.world.config import Scene, TaskConfig
from mkalpha_mj.world.layout import SensorLayout, parse_layout
from studies.claims import MIN_VALUES, claims_of, paired_by
from studies.common.output import (
    PAPER_AREA,
    say,
)
from studies.common.runs import ARMS, RunRecord, run_dir
from studies.conclusive_plan import (
    COLLISION_WEIGHTS,
    FIDELITY,
    PLAN_ARMS,
    REFERENCES,
    REGION_STARTS,
    RESCORE,
    RUN_ARMS,
)


# ---------------------------------------------------------------- analysis
def finished_seeds(
    records: Sequence[RunRecord], budget: str, arms: Sequence[str] | None = None
) -> dict[str, list[int]]:
    """Per arm the budget plans (``arms``, default :data:`PLAN_ARMS`), the seeds whose run at
    ``budget`` is finished (a claim pairs the seeds both its arms have)."""
    arms = PLAN_ARMS.get(budget, tuple(RUN_ARMS)) if arms is None else arms
    return {arm: sorted(r.seed for r in records if r.arm == arm and _budget(r) == budget) for arm in arms}


def pairs(seeds: dict[str, list[int]], a: str, b: str) -> list[int]:
    """The seeds both arms finished (none for an arm the budget does not plan)."""
    return sorted(set(seeds.get(a, ())) & set(seeds.get(b, ())))


def _budget(rec: RunRecord) -> str:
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
                {"arm": r.arm, "budget": _budget(r), "seed": r.seed, "name": "best", "fidelity": fidelity}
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
            {"arm": r.arm, "budget": _budget(r), "seed": r.seed, "name": "best", "fidelity": evolved}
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
            "budget": _budget(r),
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
            m = means[(means["arm"] == r.arm) & (means["budget"] == _budget(r)) & (means["seed"] == r.seed)]
            m = m[m["fidelity"] == fid]
            for col in PER_RUN:
                row[f"{prefix}_{col}"] = float(m[col].iloc[0]) if len(m) else math.nan
        for rule, rm in rule_means.items():
            key = (r.arm, _budget(r), r.seed)
            for col in RULE_COLUMNS:
                row[f"{rule}_{col}"] = float(rm.loc[key, col]) if key in rm.index else math.nan
        rows.append(row)
    return pd.DataFrame(rows)


# ------------------------------------------------------------- comparisons
SCALE_CLAIM_KEYS = (
    "layout_scale",
    "our_layout_scale",
    "gp_vs_nn_scale",
    "layout_strong_scale",
    "protocol_scale",
)
"""The claims judged at the ``scale`` budget (and, for the smoke study, at ``smoke``)."""
PAPER_CLAIM_KEYS = ("layout_paper", "our_layout_paper", "gp_vs_nn_paper")
"""The claims judged at the paper's 1000 GE (docs/decisions.md D12.7: 3 seeds per arm)."""
CLAIM_KEYS = SCALE_CLAIM_KEYS + PAPER_CLAIM_KEYS
"""The claims of this study, defined in :data:`studies.claims.CLAIMS` (primary metric ``test_fitness``)."""
SECONDARY: tuple[tuple[str, str, stats.Direction], ...] = (
    ("test_forward_area_cells", "forward-only area (cells)", "greater"),
    ("test_area_cells", "area (cells, 2 cm)", "greater"),
    ("test_collisions_per_100_cells", "collisions per 100 cells", "less"),
    ("test_contact_share", "share of decisions in bumper contact", "less"),
    ("train_fitness", "training fitness (the GP's own episodes)", "greater"),
)


def secondary(
    evolved: str = FIDELITY, rules: Sequence[str] = ()
) -> tuple[tuple[str, str, stats.Direction], ...]:
    """The secondary metrics of runs evolved in ``evolved``: the re-score in the other fidelity first,
    then the re-score under each collision rule of ``rules``."""
    other = RESCORE[evolved]
    by_rule: tuple[tuple[str, str, stats.Direction], ...] = tuple(
        (f"{r}_fitness", f"fitness with collisions counted by the `{r}` rule", "greater") for r in rules
    )
    return (
        (f"{other}_fitness", f"fitness re-scored in the {other} fidelity", "greater"),
        *by_rule,
        *SECONDARY,
    )


MIN_PAIRS = MIN_VALUES
"""Seeds both arms of a claim need before it is compared (fewer: listed as not computed)."""


def study_claims(budget: str | None = None, study: str = "conclusive") -> list[Any]:
    """The claims of ``study`` (:func:`studies.claims.claims_of`; all of them), or those judged at
    ``budget``: the paper-budget claims at ``paper``, the scale claims at any other budget (the smoke
    study stands in for ``scale``)."""
    mine = claims_of(study)
    if budget is None:
        return mine
    return [c for c in mine if (c.budget == "paper") == (budget == "paper")]


def _pairs(a: np.ndarray, b: np.ndarray) -> int:
    """How many seeds both arms have a value for."""
    return int(np.sum(np.isfinite(a) & np.isfinite(b)))


def claim_json(claim: Any, evolved: str = FIDELITY) -> dict[str, Any]:
    """A claim's definition for ``config.json``, its primary metric in the evolution fidelity."""
    data: dict[str, Any] = claim.to_json()
    data["primary_metric"] = metric_text(claim, evolved)
    return data


def metric_text(claim: Any, evolved: str = FIDELITY) -> str:
    """The claim's primary metric named in the fidelity the runs evolved (and are tested) in."""
    return re.sub(r"\b(planar|wheeled) fidelity", f"{evolved} fidelity", str(claim.metric))


def comparisons(
    final: pd.DataFrame,
    budget: str,
    evolved: str = FIDELITY,
    study: str = "conclusive",
    rules: Sequence[str] = (),
) -> list[tuple[str, str, str, Comparison]]:
    """Every claim of ``study`` at ``budget`` compared on its primary metric, then on each secondary
    metric (:func:`secondary`, with the re-scores under ``rules``)."""
    out = []
    sub = final[final["budget"] == budget]
    for c in study_claims(budget, study):
        a, b = paired_by(sub, "test_fitness", "arm", c.a, c.b)
        if _pairs(a, b) < MIN_PAIRS:
            continue
        out.append(
            (
                c.key,
                "test_fitness",
                "primary",
                compare(a, b, paired=True, direction=c.direction, names=(c.a, c.b), metric="test_fitness"),
            )
        )
        for col, _, direction in secondary(evolved, rules):
            a, b = paired_by(sub, col, "arm", c.a, c.b)
            out.append(
                (
                    c.key,
                    col,
                    "secondary",
                    compare(a, b, paired=True, direction=direction, names=(c.a, c.b), metric=col),
                )
            )
    return out


def weight_sweep(
    test: pd.DataFrame, budget: str, task: TaskConfig, evolved: str = FIDELITY, study: str = "conclusive"
) -> pd.DataFrame:
    """The layout claims re-scored with each collision weight (docs/decisions.md D12.6): the same controllers
    and test episodes (in the evolution fidelity), fitness ``area_weight * area - w * collisions``;
    evolution used the default."""
    best = test[(test["name"] == "best") & (test["fidelity"] == evolved) & (test["budget"] == budget)].copy()
    rows = []
    for w in COLLISION_WEIGHTS:
        best["fitness_w"] = task.area_weight * best["area_cells"] - w * best["collisions"]
        per_run = best.groupby(["arm", "seed"])["fitness_w"].mean().reset_index()
        for c in study_claims(budget, study):
            a, b = paired_by(per_run, "fitness_w", "arm", c.a, c.b)
            if _pairs(a, b) < MIN_PAIRS:
                continue
            comp = compare(a, b, paired=True, direction=c.direction, names=(c.a, c.b), metric="fitness_w")
            rows.append({"collision_weight": w, "claim": c.key, **comparison_row(comp)})
    return pd.DataFrame(rows)


def comparison_row(c: Comparison) -> dict[str, Any]:
    return {
        "a": c.a,
        "b": c.b,
        "n": c.n_a,
        "mean_a": c.mean_a,
        "mean_b": c.mean_b,
        "difference": c.difference,
        "ci_low": c.ci.low,
        "ci_high": c.ci.high,
        "t_low": c.t_ci.low if c.t_ci is not None else None,
        "t_high": c.t_ci.high if c.t_ci is not None else None,
        "verdict_from": c.verdict_from,
        "p_t": c.test.pvalue,
        "p_wilcoxon": c.rank_test.pvalue,
        "dz": c.effect,
        "a12": c.a12,
        "verdict": c.verdict,
    }


def cell_sizes(final: pd.DataFrame, budget: str) -> pd.DataFrame:
    """Area of the bests at 1, 2 and 4 cm cells (docs/decisions.md D12.6), beside the paper's 254."""
    sub = final[final["budget"] == budget]
    rows = []
    for arm, g in sub.groupby("arm", sort=False):
        for col, cm in (("test_area_cells_10mm", 1), ("test_area_cells", 2), ("test_area_cells_40mm", 4)):
            rows.append(
                {
                    "arm": arm,
                    "cell_cm": cm,
                    "mean": g[col].mean(),
                    "sd": g[col].std(),
                    "max": g[col].max(),
                    "paper": PAPER_AREA,
                }
            )
    return pd.DataFrame(rows)


def ga_alignment(seed: int = 0, budget: str = "paper") -> pd.DataFrame:
    """The sensor GA with region 0 starting at -22.5 (centred on forward, our default) and at 0 degrees
    (docs/decisions.md D12.6): per variant the GA's best and every tied exact optimum."""
    rows = []
    for start in REGION_STARTS:
        result = run_ga(SensorGAConfig.preset(budget, region_start_deg=start), seed)
        for v in result.variants:
            for g in v.optimum.genomes:
                rows.append(
                    {
                        "region_start_deg": start,
                        "variant": v.variant,
                        "ga_best": v.genome,
                        "ga_reached_optimum": v.reached_optimum,
                        "optimum_fitness": v.optimum.fitness,
                        "tied_optima": len(v.optimum.genomes),
                        "optimum": g,
                        "optimum_angles_deg": " ".join(
                            f"{a:g}" for a in SensorLayout.from_genome(g).angles_deg
                        ),
                        "paper_genome_optimal": v.paper_optimal,
                    }
                )
    return pd.DataFrame(rows)


# ----------------------------------------------------------------- ceiling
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
            if r.seed != seed or _budget(r) != budget or r.config.kind != "gp" or not paper:
                continue  # the ceiling measures the paper's search and protocol
            d = run_dir(runs, f"climb_{climb_budget}", r.arm, seed)
            others = [  # the NN best of the same seed and layout: a second start (docs/decisions.md D12.1)
                o.out_dir / "best_controller.json"
                for o in records
                if o.seed == seed
                and _budget(o) == budget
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
