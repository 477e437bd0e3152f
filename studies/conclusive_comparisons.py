"""The conclusive study's claims compared, and its sensitivity tables (docs/decisions.md D12.5, D12.6;
module split: D24.2): each claim's paired comparison on its primary and secondary metrics
(``comparisons.csv``), the claims re-scored by collision weight (``collision_weight.csv``), the
bests' area at other cell sizes (``cell_size.csv``) and the sensor GA's region alignment
(``ga_alignment.csv``). Every function takes the evolution fidelity ``evolved``; the other fidelity
is the re-score."""

from __future__ import annotations

import re
from collections.abc import Sequence
from typing import Any

import numpy as np
import pandas as pd

from mkalpha_mj.analysis import stats
from mkalpha_mj.analysis.comparisons import Comparison, compare
from mkalpha_mj.evolve.sensors.config import SensorGAConfig
from mkalpha_mj.evolve.sensors.ga import run_ga
from mkalpha_mj.world.config import TaskConfig
from mkalpha_mj.world.layout import SensorLayout
from studies.claims import MIN_VALUES, claims_of, paired_by
from studies.common.output import PAPER_AREA
from studies.conclusive_plan import COLLISION_WEIGHTS, FIDELITY, REGION_STARTS, RESCORE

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
    study stands in for ``scale``), of those read from ``final.csv`` (the re-run's other claims have
    tables of their own, :mod:`studies.rerun_other_claims`)."""
    mine = claims_of(study)
    if budget is None:
        return mine
    return [c for c in mine if (c.budget == "paper") == (budget == "paper") and c.source == "final.csv"]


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
