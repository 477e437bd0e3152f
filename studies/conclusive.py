"""Study: the conclusive runs of issue 13 (paper §4, §5, §6 at 10 seeds and scale).

The layout claim (paper §6, experiment 1: the GA's layout against the uniform
one, and against our sensor GA's best) and the GP-against-NN claim (§5) at the
size a reviewer asks for: 10 seeds per arm at 200 generation equivalents (the
``scale`` budget, 10,000 evaluations), and 3 seeds per arm at the paper's 1000
(Table 3's 50,000 evaluations). Every run evolves in the validated planar
fidelity (``logs/fidelity/``) with the paper's search and training protocol
(Table 3, 10 fixed episodes); final bests are tested on unseen episodes in the
planar fidelity and re-scored in the wheeled one.

Arms: ``gp_paper_ga``, ``gp_uniform``, ``gp_our_ga`` (GP on each layout of
:data:`mkalpha_mj.studies_common.ARMS`) and ``nn_paper_ga`` (the GA-evolved
network on the paper's layout). Seeds pair across arms: seed ``s`` gives every
arm the same training episodes.

Runs live under ``<runs>/<budget>/<arm>/seed_<n>/`` (default
``logs/conclusive/runs``), are reused when finished with the same config,
resumed from their checkpoint when interrupted, and run now otherwise, in
seed-major order so that a partial set stays balanced across arms.

Run: ``python studies/conclusive.py --phase runs`` (the runs only, resumable),
then ``python studies/conclusive.py`` (the analysis; runs what is missing).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from mkalpha_mj import stats
from mkalpha_mj.claims import CLAIMS, paired_by
from mkalpha_mj.comparisons import Comparison, compare, holm
from mkalpha_mj.controllers.files import load_controller
from mkalpha_mj.episode import TaskConfig
from mkalpha_mj.evolve.climb_config import ClimbConfig
from mkalpha_mj.evolve.climb_run import run_climb
from mkalpha_mj.evolve.controller_config import EvolutionConfig
from mkalpha_mj.evolve.sensors_config import SensorGAConfig
from mkalpha_mj.evolve.sensors_ga import run_ga
from mkalpha_mj.layout import SensorLayout, parse_layout
from mkalpha_mj.motion_scores import score_motion
from mkalpha_mj.simulator import Scene
from mkalpha_mj.studies_common import (
    ARMS,
    PAPER_AREA,
    HelpFormatter,
    RunRecord,
    add_figure_format,
    ensure_run,
    load_run,
    md_table,
    open_settings,
    provenance_md,
    reference_tables,
    run_dir,
    save_figure,
    say,
    study_out,
    write_study_config,
)

OUT = Path("logs/conclusive")
RUN_ARMS: dict[str, tuple[str, str]] = {
    "gp_paper_ga": ("gp", "paper_ga"),
    "gp_uniform": ("gp", "uniform"),
    "gp_our_ga": ("gp", "our_ga"),
    "nn_paper_ga": ("nn", "paper_ga"),
}
"""Each arm's controller kind and layout (a key of :data:`mkalpha_mj.studies_common.ARMS`)."""
PLAN: dict[str, int] = {"scale": 10, "paper": 3}
"""Seeds per arm at each budget (issue 13, item 7)."""
SMOKE_PLAN: dict[str, int] = {"smoke": 2}
FIDELITY = "planar"
N_TEST = 100
"""Unseen test episodes per best (issue 13, item 2: at least 100)."""
REFERENCES = ("hand_reactive", "always_forward")
"""Reference tables tested beside the bests, per layout."""
CLIMB_BUDGET = "quick"
"""Budget of each ceiling climb (1000 evaluations)."""
COLLISION_WEIGHTS = (5.0, 10.0, 20.0, 40.0)
REGION_STARTS = (-22.5, 0.0)


@dataclass(frozen=True)
class Job:
    """One evolution run of the study."""

    arm: str
    budget: str
    seed: int

    def config(self, fidelity: str = FIDELITY) -> EvolutionConfig:
        """The run's config: the budget preset, the paper's search and protocol, the arm's layout."""
        kind, layout = RUN_ARMS[self.arm]
        return EvolutionConfig.preset(kind, self.budget, layout=ARMS[layout], fidelity=fidelity)


ORDER: tuple[tuple[str, ...], ...] = (("gp_paper_ga", "gp_uniform"), ("nn_paper_ga",), ("gp_our_ga",))
"""Which arms run first: the paper's own layout claim (§6) seed by seed, then the network of the GP
against NN claim (§7), then our GA's layout; so a study stopped early has whole pairs of the
paper's claims."""


def plan(budgets: dict[str, int]) -> list[Job]:
    """Every job, budget by budget (smallest first), then by :data:`ORDER`, seed-major within a group."""
    return [
        Job(arm, budget, seed)
        for budget, seeds in budgets.items()
        for group in ORDER
        for seed in range(seeds)
        for arm in group
    ]


def run_jobs(
    jobs: Sequence[Job],
    runs: Path,
    *,
    fidelity: str = FIDELITY,
    backend: str = "process",
    workers: int | None = None,
    deadline: float | None = None,
) -> list[RunRecord]:
    """Run (or reuse, or resume) each job; after ``deadline`` (``time.time()``) start none, and keep
    only the finished runs found on disk (so ``--hours 0`` analyses what is there)."""
    records = []
    for job in jobs:
        out = run_dir(runs, job.budget, job.arm, job.seed)
        if deadline is not None and time.time() > deadline:
            if (out / "best_controller.json").is_file() and (out / "history.csv").is_file():
                records.append(load_run(out, job.arm))  # past the deadline: finished runs only
            continue
        t0 = time.perf_counter()
        rec = ensure_run(
            job.arm,
            job.config(fidelity),
            job.seed,
            out,
            backend=backend,
            workers=workers,
        )
        state = "reused" if rec.reused else f"{time.perf_counter() - t0:.0f} s"
        print(
            f"conclusive: {job.arm} {job.budget} seed {job.seed}: "
            f"fitness {float(rec.final['best_fitness']):.1f} ({state})",
            file=sys.stderr,
            flush=True,
        )
        records.append(rec)
    return records


# ---------------------------------------------------------------- analysis
def finished_seeds(records: Sequence[RunRecord], budget: str) -> dict[str, list[int]]:
    """Per arm, the seeds whose run at ``budget`` is finished (a claim pairs the seeds both its arms have)."""
    return {arm: sorted(r.seed for r in records if r.arm == arm and _budget(r) == budget) for arm in RUN_ARMS}


def pairs(seeds: dict[str, list[int]], a: str, b: str) -> list[int]:
    """The seeds both arms finished."""
    return sorted(set(seeds[a]) & set(seeds[b]))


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
    so a rerun after more runs finished simulates only the new controllers.
    """
    labels, jobs = test_jobs(records, climbs)
    path = out / "test.csv"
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
        frame = pd.concat([keep, new], ignore_index=True)
    else:
        frame = old.merge(labels, on=KEY, how="inner")
    frame = frame.sort_values([*KEY, "run"], kind="stable").reset_index(drop=True)
    frame.to_csv(path, index=False, float_format="%.6g")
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


def final_frame(records: Sequence[RunRecord], test: pd.DataFrame) -> pd.DataFrame:
    """One row per run: training fitness, wall time, and the means of its best over the test episodes
    (``test_*`` planar, ``wheeled_*`` the wheeled re-score)."""
    means = test[test["name"] == "best"].groupby(KEY)[list(PER_RUN)].mean().reset_index()
    rows = []
    for r in records:
        row: dict[str, Any] = {
            "arm": r.arm,
            "kind": r.config.kind,
            "layout": r.config.scene.layout,
            "budget": _budget(r),
            "seed": r.seed,
            "train_fitness": float(r.final["best_fitness"]),
            "generation_equivalents": float(r.final["generation_equivalent"]),
            "cache_hit_rate": r.cache_hit_rate,
            "wall_s": r.wall_s,
            "table": "".join(map(str, r.controller.table)),
            "n_test": int(test[test["name"] == "best"].groupby(KEY).size().max()),
        }
        for fid, prefix in (("planar", "test"), ("wheeled", "wheeled")):
            m = means[(means["arm"] == r.arm) & (means["budget"] == _budget(r)) & (means["seed"] == r.seed)]
            m = m[m["fidelity"] == fid]
            for col in PER_RUN:
                row[f"{prefix}_{col}"] = float(m[col].iloc[0]) if len(m) else math.nan
        rows.append(row)
    return pd.DataFrame(rows)


# ------------------------------------------------------------- comparisons
@dataclass(frozen=True)
class Question:
    """One comparison of two arms on one metric; ``direction`` is the claim (``a`` above or below ``b``)."""

    key: str
    a: str
    b: str
    metric: str
    direction: stats.Direction
    text: str


CLAIM_KEYS = ("layout_scale", "our_layout_scale", "gp_vs_nn_scale")
"""The claims of this study, defined in :data:`mkalpha_mj.claims.CLAIMS` (primary metric ``test_fitness``)."""
SECONDARY: tuple[tuple[str, str, stats.Direction], ...] = (
    ("wheeled_fitness", "fitness re-scored in the wheeled fidelity", "greater"),
    ("test_forward_area_cells", "forward-only area (cells)", "greater"),
    ("test_area_cells", "area (cells, 2 cm)", "greater"),
    ("test_collisions_per_100_cells", "collisions per 100 cells", "less"),
    ("test_contact_share", "share of decisions in bumper contact", "less"),
    ("train_fitness", "training fitness (the GP's own episodes)", "greater"),
)


def _claims() -> list[Any]:
    return [c for c in CLAIMS if c.key in CLAIM_KEYS]


def comparisons(final: pd.DataFrame, budget: str) -> list[tuple[str, str, str, Comparison]]:
    """Every claim's comparison at ``budget`` on its primary metric, then on each secondary metric."""
    out = []
    sub = final[final["budget"] == budget]
    for c in _claims():
        a, b = paired_by(sub, "test_fitness", "arm", c.a, c.b)
        out.append(
            (
                c.key,
                "test_fitness",
                "primary",
                compare(a, b, paired=True, direction=c.direction, names=(c.a, c.b), metric="test_fitness"),
            )
        )
        for col, _, direction in SECONDARY:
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


def weight_sweep(test: pd.DataFrame, budget: str, task: TaskConfig) -> pd.DataFrame:
    """The layout claims re-scored with each collision weight (issue 13, item 6): the same controllers
    and test episodes, fitness ``area_weight * area - w * collisions``; evolution used the default."""
    best = test[(test["name"] == "best") & (test["fidelity"] == "planar") & (test["budget"] == budget)].copy()
    rows = []
    for w in COLLISION_WEIGHTS:
        best["fitness_w"] = task.area_weight * best["area_cells"] - w * best["collisions"]
        per_run = best.groupby(["arm", "seed"])["fitness_w"].mean().reset_index()
        for c in _claims():
            a, b = paired_by(per_run, "fitness_w", "arm", c.a, c.b)
            comp = compare(a, b, paired=True, direction=c.direction, names=(c.a, c.b), metric="fitness_w")
            rows.append({"collision_weight": w, "claim": c.key, **_comp_row(comp)})
    return pd.DataFrame(rows)


def _comp_row(c: Comparison) -> dict[str, Any]:
    return {
        "a": c.a,
        "b": c.b,
        "n": c.n_a,
        "mean_a": c.mean_a,
        "mean_b": c.mean_b,
        "difference": c.difference,
        "ci_low": c.ci.low,
        "ci_high": c.ci.high,
        "p_t": c.test.pvalue,
        "p_wilcoxon": c.rank_test.pvalue,
        "dz": c.effect,
        "a12": c.a12,
        "verdict": c.verdict,
    }


def cell_sizes(final: pd.DataFrame, budget: str) -> pd.DataFrame:
    """Area of the bests at 1, 2 and 4 cm cells (issue 13, item 6), beside the paper's 254."""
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
    (issue 13, item 6): per variant the GA's best and every tied exact optimum."""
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
    """Per GP layout arm and seed, a hill climb (issue 13, item 1) on the GP run's own training
    episodes, from the hand rule, that seed's GP best (and NN best, on its layout) at ``budget`` and
    random tables, at the
    ``quick`` climb budget (1000 evaluations, counted as the GP counts them)."""
    out = []
    for seed in seeds:
        for r in records:
            if r.seed != seed or _budget(r) != budget or r.config.kind != "gp":
                continue
            d = run_dir(runs, f"climb_{climb_budget}", r.arm, seed)
            others = [  # the NN best of the same seed and layout: a second start (issue 13, item 1)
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
                }
            )
    return out


def ceiling_table(
    climbs: Sequence[dict[str, Any]], test: pd.DataFrame, final: pd.DataFrame, budget: str
) -> pd.DataFrame:
    """Each climb beside its GP run: training and test fitness, and the GP's gap to the climb."""
    rows = []
    best = test[(test["name"] == "best") & (test["fidelity"] == "planar")]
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


# ----------------------------------------------------------------- outputs
def figure(final: pd.DataFrame, sweep: pd.DataFrame, budget: str, out: Path, fmt: str) -> Path:
    """Test fitness of every seed's best per arm (seeds joined across arms), and the weight sweep."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(12, 4.5))
    sub = final[final["budget"] == budget]
    arms = [a for a in RUN_ARMS if a in set(sub["arm"])]
    wide = sub.pivot_table(index="seed", columns="arm", values="test_fitness")
    for _, row in wide.iterrows():
        ax.plot(range(len(arms)), [row.get(a, np.nan) for a in arms], color="0.8", lw=0.8, zorder=1)
    for i, a in enumerate(arms):
        v = sub[sub["arm"] == a]["test_fitness"]
        ax.scatter(np.full(len(v), i), v, s=18, zorder=2)
        ax.errorbar(
            i + 0.15, v.mean(), yerr=v.std(ddof=1) if len(v) > 1 else 0, fmt="k_", capsize=4, zorder=3
        )
    ax.set_xticks(range(len(arms)), arms, rotation=15)
    ax.set_ylabel(f"fitness on {int(sub['n_test'].iloc[0]) if len(sub) else 0} unseen episodes (planar)")
    ax.set_title(f"each seed's best at budget {budget} (grey: one seed)")
    for claim, g in sweep.groupby("claim", sort=False):
        bx.errorbar(
            g["collision_weight"],
            g["difference"],
            yerr=[g["difference"] - g["ci_low"], g["ci_high"] - g["difference"]],
            marker="o",
            capsize=3,
            label=claim,
        )
    bx.axhline(0, color="k", lw=0.8)
    bx.set_xscale("log", base=2)
    bx.set_xlabel("collision weight in the re-scored fitness (evolved at 10)")
    bx.set_ylabel("mean difference a - b, 95% CI")
    bx.legend(fontsize=8)
    bx.set_title("the claims re-scored by collision weight")
    fig.tight_layout()
    path = save_figure(fig, out, "conclusive", fmt)
    plt.close(fig)
    return path


def _f(v: Any, d: int = 1) -> str:
    return stats.fmt(None if v is None or (isinstance(v, float) and not math.isfinite(v)) else float(v), d)


def _comp_cells(c: Comparison) -> list[str]:
    ci = f"[{_f(c.ci.low)}, {_f(c.ci.high)}]" if c.ci.defined else "n/a"
    return [
        f"{_f(c.mean_a)} vs {_f(c.mean_b)} (n = {c.n_a})",
        f"{_f(c.difference)} {ci}",
        stats.fmt_p(c.test.pvalue),
        stats.fmt_p(c.rank_test.pvalue),
        _f(c.effect, 2),
        _f(c.a12, 2),
        f"**{c.verdict}**",
    ]


def summary(
    out: Path,
    *,
    final: pd.DataFrame,
    test: pd.DataFrame,
    comps: dict[str, list[tuple[str, str, str, Comparison]]],
    sweep: pd.DataFrame,
    cells: pd.DataFrame,
    ceiling: pd.DataFrame,
    ga: pd.DataFrame,
    seeds: dict[str, dict[str, list[int]]],
    plan_seeds: dict[str, int],
    budget: str,
    config: EvolutionConfig,
    argv: Sequence[str] | None,
    seconds: float,
) -> str:
    """``summary.md``: the claims with their statistics, then every secondary table."""
    n_test = int(final["n_test"].max()) if len(final) else 0
    done = "; ".join(
        f"budget `{b}`: " + ", ".join(f"`{a}` {len(s)}" for a, s in per_arm.items()) + f" of {plan_seeds[b]}"
        for b, per_arm in seeds.items()
    )
    lines = [
        "# Study: the conclusive runs (issue 13; paper §5, §6, §7)",
        "",
        f"Finished runs per arm: {done}. A claim pairs the seeds both its arms finished (its `n` below). "
        "Every run evolves in the **planar** fidelity (validated in `logs/fidelity/`) with the paper's "
        "search (Table 3: population 50, tournaments, subtree crossover and mutation, reseeding after 1000 "
        "evaluations without a new best) and training protocol (10 fixed episodes of 600 decisions per "
        f"evaluation); each seed's best is tested on **{n_test} unseen maze episodes** (seed purpose "
        "`evaluate`, never trained on) in the planar fidelity and **re-scored in the wheeled** fidelity on "
        "the same episodes. Seeds pair across arms: seed *s* gives every arm the same training episodes.",
        "",
        "## Primary metrics (stated in `config.json` before any number)",
        "",
    ]
    for c in _claims():
        lines.append(
            f"- **{c.key}**: {c.text}. Primary metric: {c.metric}; claim: `{c.a}` "
            f"{'above' if c.direction == 'greater' else 'below'} `{c.b}`; paired by {c.pairing}."
        )
    lines += ["", "Settings the paper leaves open, with the values used:", "", *open_settings(config), ""]
    head = [
        "claim",
        "metric",
        "a vs b (means)",
        "difference [95% CI]",
        "p (paired t)",
        "p (Wilcoxon)",
        "dz",
        "A12",
        "verdict",
    ]
    for b in comps:
        rows = comps[b]
        if not rows:
            continue
        prim = [r for r in rows if r[2] == "primary"]
        adjusted = holm([r[3].test.pvalue for r in prim])
        lines += [f"## Claims at budget `{b}`", ""]
        lines += md_table(
            [*head[:-1], "p (Holm, 3 claims)", head[-1]],
            [
                [key, col, *_comp_cells(c)[:-1], stats.fmt_p(p), _comp_cells(c)[-1]]
                for (key, col, _, c), p in zip(prim, adjusted, strict=True)
            ],
        )
        lines += [
            "",
            f"Secondary metrics at budget `{b}` (not in the Holm family; each row's verdict in the "
            "direction that favours `a`):",
            "",
        ]
        lines += md_table(
            head, [[key, col, *_comp_cells(c)] for key, col, kind, c in rows if kind == "secondary"]
        )
        lines.append("")
    lines += [
        "Verdict (interval rule, `mkalpha_mj.stats.verdict`): **agrees** when the paired bootstrap 95% "
        "interval of the mean difference (10,000 resamples) excludes 0 in the claimed direction, "
        "**disagrees** when it excludes 0 in the other, **inconclusive** otherwise; p-values are "
        "given beside it.",
        "",
    ]
    sub = final[final["budget"] == budget]
    if len(sub) > 2 and sub["wheeled_fitness"].notna().all():
        rho = float(sub[["test_fitness", "wheeled_fitness"]].corr(method="spearman").iloc[0, 1])
        lines += [
            "## Planar training, wheeled re-scoring",
            "",
            f"Across the {len(sub)} runs at `{budget}`, Spearman correlation of the bests' planar and "
            "wheeled "
            f"test fitness: {rho:.2f}. Mean test fitness per arm, planar / wheeled:",
            "",
        ]
        lines += md_table(
            ["arm", "planar", "wheeled", "wheeled - planar"],
            [
                [
                    a,
                    _f(g["test_fitness"].mean()),
                    _f(g["wheeled_fitness"].mean()),
                    _f((g["wheeled_fitness"] - g["test_fitness"]).mean()),
                ]
                for a, g in sub.groupby("arm", sort=False)
            ],
        )
        lines += ["", "Does each claim's verdict hold when its bests are re-scored in the wheeled model?", ""]
        for key, col, _, c in comps.get(budget, []):
            if col != "wheeled_fitness":
                continue
            planar = next(x for k, m, _, x in comps[budget] if k == key and m == "test_fitness")
            same = "holds" if planar.verdict == c.verdict else "does **not** hold"
            lines.append(
                f"- `{key}`: planar **{planar.verdict}** ({_f(planar.difference)}), wheeled **{c.verdict}** "
                f"({_f(c.difference)} [{_f(c.ci.low)}, {_f(c.ci.high)}]): the planar verdict {same}."
            )
        lines += [
            "",
            "Where the two models part is measured in `logs/planar_walls/` "
            "(`python studies/planar_walls.py`): the planar chassis, free in the plane, slides further "
            "along a wall it pushes against than the robot on two wheels, and the bests evolved in it push "
            "into walls for most of their decisions. The primary verdicts above stay as declared (planar "
            "test fitness); where the wheeled re-score does not confirm one, that verdict is a property of "
            "the planar model, not evidence about the robot.",
            "",
        ]
    lines += ["## How the bests move (test episodes, planar; mean over seeds)", ""]
    mcols = [
        "test_fitness",
        "test_area_cells",
        "test_forward_area_cells",
        "test_collisions",
        "test_contact_share",
        "test_collisions_per_100_cells",
        "test_collisions_per_m",
        "test_path_m",
    ]
    mrows = [
        [a, *[_f(g[c].mean(), 2 if "share" in c or "per_m" in c else 1) for c in mcols]]
        for a, g in sub.groupby("arm", sort=False)
    ]
    ref = test[(test["name"] != "best") & (test["fidelity"] == "planar")]
    for (arm, name), g in ref.groupby(["arm", "name"], sort=False):
        vals = [
            g["fitness"].mean(),
            g["area_cells"].mean(),
            g["forward_area_cells"].mean(),
            g["collisions"].mean(),
            g["contact_share"].mean(),
            g["collisions_per_100_cells"].mean(),
            g["collisions_per_m"].mean(),
            g["path_m"].mean(),
        ]
        mrows.append(
            [
                f"{name} ({arm.removeprefix('ref_')})",
                *[_f(v, 2 if i in (4, 6) else 1) for i, v in enumerate(vals)],
            ]
        )
    lines += md_table(
        [
            "controller",
            "fitness",
            "area",
            "forward area",
            "collisions",
            "bumper contact",
            "coll. / 100 cells",
            "coll. / m",
            "path (m)",
        ],
        mrows,
    )
    lines.append("")
    if len(ceiling):
        lines += [
            "## The ceiling: hill climbing from the GP's best (issue 13, item 1)",
            "",
            "First-improvement hill climbing over one-entry table changes (`mkalpha evolve climb`), on the "
            "GP run's own training episodes, from the hand rule, that seed's GP best (on the paper layout "
            "also its NN best) and random tables. A "
            "positive "
            "gap is fitness the GP left on the table.",
            "",
        ]
        lines += md_table(
            [
                "GP arm",
                "seeds",
                "GP train",
                "climb train",
                "train gap",
                "GP test",
                "climb test",
                "test gap",
                "climbs ending at a local optimum",
            ],
            [
                [
                    a,
                    len(g),
                    _f(g["gp_train_fitness"].mean()),
                    _f(g["climb_train_fitness"].mean()),
                    _f(g["train_gap"].mean()),
                    _f(g["gp_test_fitness"].mean()),
                    _f(g["climb_test_fitness"].mean()),
                    _f(g["test_gap"].mean()),
                    f"{int(g['climb_local_optimum'].sum())}/{len(g)}",
                ]
                for a, g in ceiling.groupby("gp_arm", sort=False)
            ],
        )
        lines.append("")
    lines += [
        "## Sensitivity to the collision weight (issue 13, item 6)",
        "",
        "The same bests and test episodes, fitness re-scored as `area - w * collisions` (evolution used "
        "w = 10; "
        "this re-scores, it does not re-evolve):",
        "",
    ]
    lines += md_table(
        ["w", "claim", "a vs b", "difference [95% CI]", "dz", "verdict"],
        [
            [
                f"{r.collision_weight:g}",
                r.claim,
                f"{_f(r.mean_a)} vs {_f(r.mean_b)}",
                f"{_f(r.difference)} [{_f(r.ci_low)}, {_f(r.ci_high)}]",
                _f(r.dz, 2),
                f"**{r.verdict}**",
            ]
            for r in sweep.itertuples()
        ],
    )
    lines += [
        "",
        f"## Area at other cell sizes (issue 13, item 6; the paper's best covers {PAPER_AREA}, "
        "unit not given)",
        "",
    ]
    lines += md_table(
        ["arm", "cell (cm)", "mean area of the bests", "sd", "largest", "paper"],
        [[r.arm, r.cell_cm, _f(r.mean), _f(r.sd), _f(r.max), r.paper] for r in cells.itertuples()],
    )
    lines += [
        "",
        "## The sensor GA's region alignment (issue 13, item 6)",
        "",
        "Region 0 (forward, 45 degrees) starting at -22.5 degrees (centred on forward: our default) or "
        "at 0 (starting at forward). Every tied exact optimum is listed in `ga_alignment.csv`.",
        "",
    ]
    g1 = ga.drop_duplicates(["region_start_deg", "variant"])
    lines += md_table(
        [
            "region 0 starts at",
            "variant",
            "GA best",
            "reached the optimum",
            "tied optima",
            "first optima",
            "paper's genome optimal",
        ],
        [
            [
                f"{r.region_start_deg:g}",
                r.variant,
                f"`{r.ga_best}`",
                r.ga_reached_optimum,
                r.tied_optima,
                ", ".join(
                    f"`{x}`"
                    for x in ga[(ga.region_start_deg == r.region_start_deg) & (ga.variant == r.variant)][
                        "optimum"
                    ].head(3)
                ),
                r.paper_genome_optimal,
            ]
            for r in g1.itertuples()
        ],
    )
    walls = final["wall_s"].dropna()
    lines += [
        "",
        "## Runs",
        "",
        f"{len(final)} finished runs; wall time per run {_f(walls.mean(), 0)} s on average, "
        f"{_f(walls.sum() / 3600, 2)} h in all on this 2-core machine, shared with other work (each "
        "run's backend and workers are in its run_info.json)."
        if len(walls)
        else f"{len(final)} finished runs.",
        "",
    ]
    lines += md_table(
        ["arm", "budget", "runs", "training fitness", "test fitness", "cache hit rate", "wall s (mean)"],
        [
            [
                a,
                b,
                len(g),
                _f(g["train_fitness"].mean()),
                _f(g["test_fitness"].mean()),
                f"{g['cache_hit_rate'].mean():.0%}",
                _f(g["wall_s"].mean(), 0),
            ]
            for (a, b), g in final.groupby(["arm", "budget"], sort=False)
        ],
    )
    lines.append(provenance_md("conclusive", argv, seconds))
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], formatter_class=HelpFormatter)
    ap.add_argument("--phase", choices=["runs", "all"], default="all", help="runs only, or runs and analysis")
    ap.add_argument("--budget", choices=["smoke", "full"], default="full", help="smoke: 2 seeds, smoke size")
    ap.add_argument("--runs", type=Path, default=None, help="where the runs live (default <out>/runs)")
    ap.add_argument("--out", type=Path, default=None, help=f"output folder (default {OUT} at full size)")
    ap.add_argument("--test-episodes", type=int, default=None, help=f"unseen episodes per best ({N_TEST})")
    ap.add_argument("--eval-seed", type=int, default=0, help="root seed of the unseen episodes")
    ap.add_argument("--ceiling-seeds", type=int, default=3, help="seeds whose GP bests get a hill climb")
    ap.add_argument("--backend", default="process", help="serial, process, ray or batch")
    ap.add_argument("--workers", type=int, default=None, help="worker processes (default: all cores)")
    ap.add_argument("--hours", type=float, default=None, help="start no run after this many hours")
    ap.add_argument(
        "--arms",
        nargs="+",
        choices=list(RUN_ARMS),
        default=None,
        help="run only these arms' jobs (runners on disjoint arms can share the machine)",
    )
    ap.add_argument(
        "--fidelity",
        choices=["planar", "wheeled"],
        default=FIDELITY,
        help="the fidelity the runs evolve in; wheeled runs live in <out>/runs_wheeled and, for now, "
        "only --phase runs takes them (their analysis is not built yet)",
    )
    add_figure_format(ap)
    args = ap.parse_args(argv)
    if args.fidelity != FIDELITY and args.phase != "runs":
        raise SystemExit(
            f"conclusive: error: --fidelity {args.fidelity} runs only with --phase runs: the analysis "
            f"reads {FIDELITY}-evolved runs"
        )
    t0 = time.perf_counter()
    smoke = args.budget == "smoke"
    plan_seeds = SMOKE_PLAN if smoke else PLAN
    budget = next(iter(plan_seeds))
    n_test = args.test_episodes or (4 if smoke else N_TEST)
    if n_test < 2 or args.ceiling_seeds < 0:
        raise SystemExit(
            "conclusive: error: --test-episodes must be at least 2 and --ceiling-seeds not negative"
        )
    deadline = None if args.hours is None else time.time() + 3600 * args.hours
    workers = args.workers or os.cpu_count() or 1
    runs_name = "runs" if args.fidelity == FIDELITY else f"runs_{args.fidelity}"
    default_runs = (args.out or (OUT / "budget_smoke" if smoke else OUT)) / runs_name
    runs = args.runs or default_runs
    jobs = [j for j in plan(plan_seeds) if args.arms is None or j.arm in args.arms]
    records = run_jobs(
        jobs, runs, fidelity=args.fidelity, backend=args.backend, workers=args.workers, deadline=deadline
    )
    if args.phase == "runs":
        return 0
    seeds = {b: finished_seeds(records, b) for b in plan_seeds}
    primary = pairs(seeds[budget], "gp_paper_ga", "gp_uniform")
    if len(primary) < 2:
        raise SystemExit(
            f"conclusive: error: fewer than 2 seeds with both layout arms finished at {budget}; run more"
        )
    try:
        out = study_out(OUT, "scale", budget, args.out, len(primary))
    except ValueError as exc:
        raise SystemExit(f"conclusive: error: {exc}") from None
    out.mkdir(parents=True, exist_ok=True)
    used = list(records)
    write_study_config(
        out,
        "conclusive",
        budget,
        len(primary),
        finished_seeds=seeds,
        planned_seeds=plan_seeds,
        fidelity=FIDELITY,
        protocol="paper",
        search="paper",
        test_episodes=n_test,
        eval_seed=args.eval_seed,
        claims=[c.to_json() for c in _claims()],
        collision_weights=list(COLLISION_WEIGHTS),
        region_starts_deg=list(REGION_STARTS),
    )
    climb_budget = "smoke" if smoke else CLIMB_BUDGET
    climbs = ceiling_climbs(
        used, primary[: args.ceiling_seeds], runs, budget, climb_budget, args.backend, args.workers
    )
    test = test_frame(used, climbs, out, n_test, args.eval_seed, workers)
    final = final_frame(used, test)
    final.to_csv(out / "final.csv", index=False, float_format="%.6g")
    comps = {
        b: comparisons(final, b) for b in plan_seeds if len(pairs(seeds[b], "gp_paper_ga", "gp_uniform")) >= 2
    }
    pd.DataFrame(
        [
            {"budget": b, "claim": k, "metric": m, "role": role, **_comp_row(c)}
            for b, rows in comps.items()
            for k, m, role, c in rows
        ]
    ).to_csv(out / "comparisons.csv", index=False, float_format="%.6g")
    sweep = weight_sweep(test, budget, used[0].config.scene.task)
    sweep.to_csv(out / "collision_weight.csv", index=False, float_format="%.6g")
    cells = cell_sizes(final, budget)
    cells.to_csv(out / "cell_size.csv", index=False, float_format="%.6g")
    ceiling = ceiling_table(climbs, test, final, budget)
    ceiling.to_csv(out / "ceiling.csv", index=False, float_format="%.6g")
    ga = ga_alignment(0, "smoke" if smoke else "paper")
    ga.to_csv(out / "ga_alignment.csv", index=False)
    figure(final, sweep, budget, out, args.format)
    text = summary(
        out,
        final=final,
        test=test,
        comps=comps,
        sweep=sweep,
        cells=cells,
        ceiling=ceiling,
        ga=ga,
        seeds=seeds,
        plan_seeds=plan_seeds,
        budget=budget,
        config=used[0].config,
        argv=argv,
        seconds=time.perf_counter() - t0,
    )
    (out / "summary.md").write_text(text + "\n", encoding="utf-8")
    say(f"conclusive: wrote {out / 'summary.md'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
