"""Study: the planar fidelity validated on controllers evolved in each fidelity (docs/collision-rule.md).

``studies/fidelity.py`` compares the planar and wheeled models on random and committed
controllers. A study that evolves in the planar model needs more: its *evolved bests* must
score alike in both models, since evolution finds exactly where a model is wrong. This study
evolves GP runs of the paper's GA layout and of the uniform layout in each fidelity, under the
study's collision rule (:data:`mkalpha_mj.world.config.STUDY_COLLISION_RULE`), scores every best in
both fidelities on the same unseen episodes, and reports:

* per evolution fidelity, over its bests: Spearman's rank correlation of the fitness in the two
  models, the mean absolute gap ``mean |planar - wheeled|`` and the mean relative gap
  ``mean |planar - wheeled| / mean |wheeled|`` (the wheeled model is the reference);
* per cell of {evolved in} x {scored in}: the layout claim (paper's GA layout above uniform,
  paired by seed, :func:`mkalpha_mj.analysis.comparisons.compare`, small-n rule included) and the bests'
  behaviour labels (:mod:`mkalpha_mj.sim.behaviour`).

Runs live in ``<out>/runs/<fidelity>/<preset>/<arm>/seed_<n>/`` (ordinary ``mkalpha evolve gp``
folders, reused or resumed by :func:`studies.common.runs.ensure_run`). Writes ``scores.csv``,
``agreement.csv``, ``layout.csv``, ``config.json`` and ``summary.md`` under
``logs/fidelity/evolved/`` (``--budget scale``, 8 seeds per arm and fidelity, 200 GE each) or
``logs/fidelity/evolved/budget_smoke/`` (``--budget smoke``, seconds).

Run: ``python studies/fidelity_evolved.py --budget scale`` (32 runs of 200 GE: hours on 2 cores).
"""

from __future__ import annotations

import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from scipy.stats import spearmanr

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # `python studies/X.py`: the repo beside it

from mkalpha_mj.analysis.comparisons import compare
from mkalpha_mj.evaluate.rollout import evaluate
from mkalpha_mj.evaluate.unseen import UNSEEN_PURPOSE
from mkalpha_mj.evolve.controllers.config import EvolutionConfig
from mkalpha_mj.sim.behaviour import controller_descriptors, label
from mkalpha_mj.util.safe_io import bounded_int
from mkalpha_mj.world.config import FIDELITIES, STUDY_COLLISION_RULE
from studies.common.contract import (
    EPISODES,
    SEED,
    add_backend,
    add_out,
    check_owner,
    claim_folder,
    study_arguments,
)
from studies.common.options import study_out
from studies.common.output import collision_rule_of, md_table, provenance_md, say, write_study_config
from studies.common.runs import ARMS, RunRecord, ensure_run, run_dir
from studies.conclusive_comparisons import comparison_row
from studies.registry import SPECS

SPEC = SPECS["fidelity/evolved"]
OUT = SPEC.out
COMMITTED = SPEC.committed_budget
"""The budget whose results are committed under :data:`OUT` (:data:`studies.registry.SPECS`)."""
LAYOUT_ARMS = ("paper_ga", "uniform")
"""The layouts evolved (keys of :data:`studies.common.runs.ARMS`); the claim is paper_ga > uniform."""
BUDGETS: dict[str, dict[str, Any]] = {
    "smoke": {"preset": "smoke", "seeds": 2, "episodes": 3},
    "scale": {"preset": "scale", "seeds": 8, "episodes": 100},
}
TARGETS = {"spearman": 0.9, "relative_gap": 0.05}
"""What the fast model must reach on evolved bests (its validation's targets)."""


def run_config(arm: str, preset: str, fidelity: str, rule: str = STUDY_COLLISION_RULE) -> EvolutionConfig:
    """A GP run's config: the budget preset, the arm's layout, the evolution fidelity, the rule."""
    config = EvolutionConfig.preset("gp", preset, layout=ARMS[arm], fidelity=fidelity)
    task = replace(config.scene.task, collision_rule=rule)
    return replace(config, scene=replace(config.scene, task=task))


def evolve_runs(
    runs: Path, preset: str, seeds: int, *, backend: str = "process", workers: int | None = None
) -> dict[str, list[RunRecord]]:
    """Every run of each evolution fidelity (reused, resumed or run now), fidelity by fidelity.

    The planar runs go first: they take about a fifth of a wheeled run's time, so a study
    stopped early (and resumed later) has one fidelity's runs whole rather than a few of each.
    """
    out: dict[str, list[RunRecord]] = {}
    for fidelity in sorted(FIDELITIES, key=lambda f: f != "planar"):
        recs = []
        for seed in range(seeds):
            for arm in LAYOUT_ARMS:
                where = run_dir(runs / fidelity, preset, arm, seed)
                recs.append(
                    ensure_run(
                        arm, run_config(arm, preset, fidelity), seed, where, backend=backend, workers=workers
                    )
                )
                best = float(recs[-1].final["best_fitness"])
                say(f"fidelity_evolved: {fidelity} {arm} seed {seed}: best {best:.1f}")
        out[fidelity] = recs
    return out


def cross_scores(
    records: Mapping[str, Sequence[RunRecord]],
    episodes: int,
    eval_seed: int = 0,
    *,
    backend: str = "process",
    workers: int | None = None,
) -> pd.DataFrame:
    """Every best scored in every fidelity on the same unseen episodes (its run's scene otherwise).

    Returns:
        One row per (evolved, arm, seed, scored): the mean episode metrics and descriptors, and
        the behaviour ``label``.
    """
    rows = []
    for evolved, recs in records.items():
        for arm in LAYOUT_ARMS:
            mine = [r for r in recs if r.arm == arm]
            if not mine:
                continue
            for scored in FIDELITIES:
                scene = replace(mine[0].config.scene, fidelity=scored)
                tables = [r.controller.table for r in mine]
                frame = evaluate(
                    tables, scene, episodes, backend, seed=eval_seed, purpose=UNSEEN_PURPOSE, workers=workers
                )
                for i, r in enumerate(mine):
                    f = frame[frame["controller"] == i]
                    desc = controller_descriptors(f)
                    rows.append(
                        {
                            "evolved": evolved,
                            "arm": arm,
                            "seed": r.seed,
                            "scored": scored,
                            "collision_rule": scene.task.collision_rule,
                            "fitness": float(f["fitness"].mean()),
                            "area_cells": float(f["area_cells"].mean()),
                            "collisions": float(f["collisions"].mean()),
                            **desc,
                            "label": label(desc),
                            "table": "".join(str(c) for c in r.controller.table),
                        }
                    )
    return pd.DataFrame(rows)


def agreement(scores: pd.DataFrame) -> pd.DataFrame:
    """Per evolution fidelity, over its bests: Spearman of the two models' fitness, the mean absolute
    gap and the mean relative gap (over the mean |wheeled| fitness), and whether the targets hold."""
    rows = []
    for evolved, g in scores.groupby("evolved", sort=False):
        wide = g.pivot_table(index=["arm", "seed"], columns="scored", values="fitness")
        p, w = wide["planar"].to_numpy(), wide["wheeled"].to_numpy()
        rho = float(spearmanr(p, w).statistic) if len(p) > 2 and np.ptp(p) > 0 and np.ptp(w) > 0 else None
        gap = float(np.mean(np.abs(p - w)))
        scale = float(np.mean(np.abs(w)))
        rel = gap / scale if scale > 0 else None
        rows.append(
            {
                "evolved": evolved,
                "n_bests": len(p),
                "spearman": rho,
                "mean_abs_gap": gap,
                "mean_rel_gap": rel,
                "mean_bias": float(np.mean(p - w)),
                "meets_targets": bool(
                    rho is not None
                    and rho >= TARGETS["spearman"]
                    and rel is not None
                    and rel <= TARGETS["relative_gap"]
                ),
            }
        )
    return pd.DataFrame(rows)


_CELL_COLUMNS = ("n", "difference", "ci_low", "ci_high", "t_low", "t_high", "verdict", "verdict_from")
"""The columns of a comparison row (:func:`studies.conclusive_comparisons.comparison_row`) a
``layout.csv`` cell keeps."""


def layout_cells(scores: pd.DataFrame) -> pd.DataFrame:
    """The layout claim (paper's GA layout above uniform, paired by seed) in each {evolved in} x
    {scored in} cell, with the bests' labels; ``same_verdict`` says whether a cell's verdict is its
    evolution fidelity's own-model verdict."""
    rows = []
    for (evolved, scored), g in scores.groupby(["evolved", "scored"], sort=False):
        wide = g.pivot_table(index="seed", columns="arm", values="fitness").dropna()
        if not set(LAYOUT_ARMS) <= set(wide.columns):
            continue
        c = compare(
            wide["paper_ga"], wide["uniform"], paired=True, names=LAYOUT_ARMS, metric=f"{scored}_fitness"
        )
        labels = g["label"].value_counts()
        row = comparison_row(c)
        rows.append(
            {
                "evolved": evolved,
                "scored": scored,
                **{k: row[k] for k in _CELL_COLUMNS},
                "labels": ", ".join(f"{k} {v}" for k, v in labels.items()),
            }
        )
    out = pd.DataFrame(rows)
    if len(out):
        own = {r.evolved: r.verdict for r in out.itertuples() if r.evolved == r.scored}
        out["same_verdict"] = [own.get(e) == v for e, v in zip(out["evolved"], out["verdict"], strict=True)]
    return out


def _interval_text(r: Any) -> str:
    """``+12.0 [+3.0, +20.0] (t [-1.0, +25.0])`` of a layout row, or ``n/a``."""
    if r.ci_low is None or pd.isna(r.ci_low):
        return "n/a"
    return f"{r.difference:+.1f} [{r.ci_low:+.1f}, {r.ci_high:+.1f}] (t [{r.t_low:+.1f}, {r.t_high:+.1f}])"


def summary_text(
    agree: pd.DataFrame, cells: pd.DataFrame, budget: str, argv: Sequence[str] | None, seconds: float
) -> str:
    """The study's ``summary.md``: the two tables and what they say, computed from them."""
    lines = [
        "# The fast model on evolved controllers",
        "",
        f"Budget `{budget}`; collision rule `{STUDY_COLLISION_RULE}` (docs/collision-rule.md). Every best of "
        "each evolution fidelity scored in both models on the same unseen episodes.",
        "",
        "## Agreement over the bests",
        "",
        *md_table(
            [
                "evolved in",
                "bests",
                "Spearman",
                "mean |gap|",
                "relative gap",
                "bias (planar - wheeled)",
                "targets met",
            ],
            [
                [
                    r.evolved,
                    r.n_bests,
                    "n/a" if r.spearman is None or pd.isna(r.spearman) else f"{r.spearman:.2f}",
                    f"{r.mean_abs_gap:.1f}",
                    "n/a" if r.mean_rel_gap is None or pd.isna(r.mean_rel_gap) else f"{r.mean_rel_gap:.1%}",
                    f"{r.mean_bias:+.1f}",
                    "yes" if r.meets_targets else "no",
                ]
                for r in agree.itertuples()
            ],
        ),
        "",
        f"Targets: Spearman >= {TARGETS['spearman']}, relative gap <= {TARGETS['relative_gap']:.0%}, "
        "and the same layout verdict in every cell.",
        "",
        "## The layout claim in each cell",
        "",
        *md_table(
            [
                "evolved in",
                "scored in",
                "n",
                "paper_ga - uniform [bootstrap] (t)",
                "verdict",
                "same as own model",
                "labels",
            ],
            [
                [
                    r.evolved,
                    r.scored,
                    r.n,
                    _interval_text(r),
                    f"**{r.verdict}**" + (" (t)" if r.verdict_from == "t" else ""),
                    "yes" if r.same_verdict else "no",
                    r.labels,
                ]
                for r in cells.itertuples()
            ],
        ),
        "",
    ]
    ok = (
        bool(len(agree))
        and bool(agree["meets_targets"].all())
        and bool(len(cells))
        and bool(cells["same_verdict"].all())
    )
    lines.append(
        "The planar model meets the targets on evolved bests in both directions."
        if ok
        else "The planar model does not meet the targets on evolved bests: evolve in the wheeled model, "
        "or fix the planar chassis at walls and validate again."
    )
    lines += ["", provenance_md("fidelity_evolved", argv, seconds)]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    ap = study_arguments("fidelity_evolved.py", __doc__)
    ap.add_argument("--budget", choices=list(BUDGETS), default=COMMITTED, help="smoke: 2 seeds, smoke runs")
    ap.add_argument(
        "--runs",
        type=Path,
        default=None,
        help="where the runs live (default: <out>/runs)",
    )
    add_out(ap, OUT, COMMITTED)
    ap.add_argument(
        "--seeds",
        type=bounded_int(2, 1000),
        default=None,
        help="seeds per arm and fidelity (budget's default)",
    )
    ap.add_argument(
        "--episodes", type=EPISODES, default=None, help="unseen episodes per best (budget's default)"
    )
    ap.add_argument("--eval-seed", type=SEED, default=0, help="root seed of the unseen episodes")
    add_backend(ap)
    args = ap.parse_args(argv)
    b = BUDGETS[args.budget]
    seeds = b["seeds"] if args.seeds is None else args.seeds
    episodes = b["episodes"] if args.episodes is None else args.episodes
    out = study_out(OUT, COMMITTED, args.budget, args.out, seeds)
    check_owner(out, "fidelity_evolved")
    runs = args.runs or out / "runs"
    claim_folder(out, "fidelity_evolved")
    t0 = time.perf_counter()
    records = evolve_runs(runs, b["preset"], seeds, backend=args.backend, workers=args.workers)
    scores = cross_scores(records, episodes, args.eval_seed, backend=args.backend, workers=args.workers)
    agree, cells = agreement(scores), layout_cells(scores)
    out.mkdir(parents=True, exist_ok=True)
    scores.to_csv(out / "scores.csv", index=False, float_format="%.6g")
    agree.to_csv(out / "agreement.csv", index=False, float_format="%.6g")
    cells.to_csv(out / "layout.csv", index=False, float_format="%.6g")
    write_study_config(
        out,
        "fidelity_evolved",
        args.budget,
        seeds,
        collision_rule=collision_rule_of(*(r for recs in records.values() for r in recs)),
        preset=b["preset"],
        episodes=episodes,
        eval_seed=args.eval_seed,
        layouts={arm: ARMS[arm] for arm in LAYOUT_ARMS},
        runs=str(runs),
        targets=TARGETS,
    )
    (out / "summary.md").write_text(
        summary_text(agree, cells, args.budget, argv, time.perf_counter() - t0) + "\n", encoding="utf-8"
    )
    say(f"fidelity_evolved: wrote {out / 'summary.md'}")
    return 0


if __name__ == "__main__":
    from studies.common.contract import run_study

    raise SystemExit(run_study("fidelity_evolved", main))
