"""The sections of the conclusive study's ``summary.md`` on its checks (docs/decisions.md D12.1, D12.6,
D12.9; module split: D24.2): the ceiling climbs and each start's gap to the best table found, the
claims re-scored by collision weight, the area at other cell sizes and the sensor GA's region
alignment. Each part is a list of markdown lines; :func:`studies.conclusive_summary.summary` joins
them."""

from __future__ import annotations

import pandas as pd

from studies.common.output import PAPER_AREA, md_table
from studies.conclusive_ceiling import START_METHODS
from studies.conclusive_parts import num


def ceiling_part(ceiling: pd.DataFrame) -> list[str]:
    """The ceiling (``ceiling.csv``): per GP arm the GP's best against its hill climbs, on training and
    test; none without climbs."""
    if not len(ceiling):
        return []
    lines = [
        "## The ceiling: hill climbing from the GP's best (docs/decisions.md D12.1)",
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
                num(g["gp_train_fitness"].mean()),
                num(g["climb_train_fitness"].mean()),
                num(g["train_gap"].mean()),
                num(g["gp_test_fitness"].mean()),
                num(g["climb_test_fitness"].mean()),
                num(g["test_gap"].mean()),
                f"{int(g['climb_local_optimum'].sum())}/{len(g)}",
            ]
            for a, g in ceiling.groupby("gp_arm", sort=False)
        ],
    )
    return [*lines, ""]


def methods_part(methods: pd.DataFrame, gp_evaluations: int) -> list[str]:
    """Each method's gap to the best table its seed's climbs found (docs/decisions.md D12.1), mean over seeds
    (and over random starts), on training and on the test episodes."""
    per_seed = methods.groupby(["gp_arm", "seed"])["evaluations"].sum()
    spent = f"{int(per_seed.min()):,}"
    if per_seed.max() != per_seed.min():
        spent += f" to {int(per_seed.max()):,}"
    lines = [
        "Each method's gap to the best table found (`ceiling_methods.csv`): per layout, the mean over "
        "seeds of the best table of all that seed's climbs minus each start (a start's own climb may "
        "end below the best; random starts are first averaged within their seed). The climbs of one "
        f"seed spent {spent} evaluations in all, counted as the GP counts its {gp_evaluations:,} "
        "(one evaluation: one table on the run's 10 training episodes, cache hits included). Random "
        "starts are not tested.",
        "",
    ]
    cols = [
        "start_train_fitness",
        "climbed_train_fitness",
        "best_train_fitness",
        "train_gap",
        "start_test_fitness",
        "best_test_fitness",
        "test_gap",
    ]
    order = {m: i for i, m in enumerate(START_METHODS)}
    arms = list(dict.fromkeys(methods["gp_arm"]))
    rows = []
    for (arm, method), g in sorted(
        methods.groupby(["gp_arm", "method"], sort=False),
        key=lambda kv: (arms.index(kv[0][0]), order.get(kv[0][1], len(order))),
    ):
        m = g.groupby("seed")[cols].mean().mean()  # a seed's random starts count once
        rows.append([arm, method, len(g), *(num(m[c]) if pd.notna(m[c]) else "-" for c in cols)])
    lines += md_table(
        [
            "layout (GP arm)",
            "start",
            "climbs",
            "start train",
            "its climb ends",
            "best found, train",
            "gap, train",
            "start test",
            "best found, test",
            "gap, test",
        ],
        rows,
    )
    lines.append("")
    return lines


def sweep_part(sweep: pd.DataFrame) -> list[str]:
    """The claims re-scored by collision weight (``collision_weight.csv``)."""
    lines = [
        "## Sensitivity to the collision weight (docs/decisions.md D12.6)",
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
                f"{num(r.mean_a)} vs {num(r.mean_b)}",
                f"{num(r.difference)} [{num(r.ci_low)}, {num(r.ci_high)}]",
                num(r.dz, 2),
                f"**{r.verdict}**",
            ]
            for r in sweep.itertuples()
        ],
    )
    return lines


def cells_part(cells: pd.DataFrame) -> list[str]:
    """The bests' area at other cell sizes (``cell_size.csv``), beside the paper's."""
    lines = [
        "",
        f"## Area at other cell sizes (docs/decisions.md D12.6; the paper's best covers {PAPER_AREA}, "
        "unit not given)",
        "",
    ]
    lines += md_table(
        ["arm", "cell (cm)", "mean area of the bests", "sd", "largest", "paper"],
        [[r.arm, r.cell_cm, num(r.mean), num(r.sd), num(r.max), r.paper] for r in cells.itertuples()],
    )
    return lines


def ga_part(ga: pd.DataFrame) -> list[str]:
    """The sensor GA's region alignment (docs/decisions.md D12.6): each variant's best and tied optima."""
    lines = [
        "",
        "## The sensor GA's region alignment (docs/decisions.md D12.6)",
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
    return lines
