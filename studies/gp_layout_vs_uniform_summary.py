"""The summary of the layout study (paper §6, experiment 1; docs/decisions.md D11.1, D12).

Turns the tables of :mod:`studies.gp_layout_vs_uniform` (final bests, unseen
episodes, one-entry neighbours, the paper-budget run) into ``summary.md``: the
findings, the computed verdicts of the study's claims, and the paper's numbers
beside ours. Reads nothing from disk and runs nothing.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from studies.claims import claims_of, evaluate_claim
from studies.claims_text import claim_lines
from studies.common.output import (
    md_table,
    open_settings,
    pm,
)
from studies.common.runs import (
    ARM_TITLES,
    RunRecord,
    long_history,
)


def summary(
    records: Sequence[RunRecord],
    final: pd.DataFrame,
    agg: pd.DataFrame,
    unseen: pd.DataFrame,
    neighbours: pd.DataFrame,
    status: dict | None,
    args: argparse.Namespace,
    eval_runs: int,
    seconds: float,
) -> str:
    """The study's ``summary.md`` text (without the provenance footer ``main`` appends)."""
    cfg = records[0].config
    n_seeds = args.seeds
    gens = int(final["evaluations"].max()) // 50
    lines = [
        "# Study: GP on the GA's sensor layout against the uniform layout (paper §6, experiment 1)",
        "",
        f"`python studies/gp_layout_vs_uniform.py --budget {args.budget} --seeds {n_seeds}`: "
        f"{len(records)} GP runs ({', '.join(args.arms)}; seeds 0..{n_seeds - 1}; "
        f"{cfg.evaluations:,} evaluations = {gens} generation equivalents of {cfg.runs} x {cfg.steps} "
        f"decisions each), {seconds:.0f} s for the study itself"
        + (" (runs reused from `runs/`)" if all(r.reused for r in records) else "")
        + ".",
        "",
        "**The paper's claim (§6-§7):** with the same GP, the GA-evolved sensor arrangement gives a "
        "better average fitness after 600 decisions than the manually designed uniform one, shown "
        "over 1000 generation equivalents.",
        "",
        "Layouts (arms):",
        "",
    ]
    lines += [f"- `{a}`: {ARM_TITLES[a]}" for a in args.arms]
    lines += [
        "",
        "Every arm uses the same seeds, so seed *s* of each arm trains on the same 10 episodes "
        "(start poses, obstacle placements, noise draws) and uses the same random streams: seeds "
        "pair across arms.",
        "",
        "## Fitness over generation equivalents (`fitness.png`, `fitness_spread.csv`)",
        "",
        f"![fitness](fitness.{args.format})",
        "",
    ]
    rows = []
    checkpoints = sorted({1, max(1, gens // 4), max(1, gens // 2), gens})
    for arm in args.arms:
        a = agg[agg["arm"] == arm].set_index("generation_equivalent")
        cells = [f"`{arm}`"]
        for g in checkpoints:
            cells.append(
                f"{pm(a.at[float(g), 'best_fitness_mean'], a.at[float(g), 'best_fitness_std'])} / "
                f"{pm(a.at[float(g), 'mean_fitness_mean'], a.at[float(g), 'mean_fitness_std'])}"
            )
        rows.append(cells)
    lines += md_table(["arm"] + [f"gen. eq. {g}: best / pop. mean" for g in checkpoints], rows)
    lines += [
        "",
        f"Means ± standard deviation across the {n_seeds} seeds; fitness = area cells - "
        f"{cfg.scene.task.collision_penalty:g} x collisions, mean of the run's {cfg.runs} training episodes.",
        "",
        "## Each run's best, on its training episodes and on unseen ones (`final.csv`, `unseen.csv`)",
        "",
        f"Unseen: {eval_runs} new maze episodes of {cfg.steps} decisions (episode seeds "
        f"`episode_seed({args.eval_seed}, 'evaluate', 0, r)`, the same for every controller; new "
        "start poses, obstacle placements and noise).",
        "",
    ]
    rows = []
    for _, f in final.iterrows():
        rows.append(
            [
                f"`{f['arm']}`",
                f["seed"],
                f"{f['train_fitness']:.1f}",
                f"{f['train_area_cells']:.1f}",
                f"{f['train_collisions']:.1f}",
                pm(f["unseen_fitness"], f["unseen_fitness_std"]),
                f"{f['unseen_area_cells']:.1f}",
                f"{f['unseen_collisions']:.2f}",
                f"`{f['table']}`",
            ]
        )
    lines += md_table(
        [
            "arm",
            "seed",
            "train fitness",
            "train area",
            "train collisions",
            "unseen fitness",
            "unseen area",
            "unseen collisions",
            "table",
        ],
        rows,
    )
    lines += ["", "Per arm (mean ± std across seeds):", ""]
    rows = []
    for arm in args.arms:
        f = final[final["arm"] == arm]
        rows.append(
            [
                f"`{arm}`",
                pm(f["train_fitness"].mean(), f["train_fitness"].std()),
                pm(f["unseen_fitness"].mean(), f["unseen_fitness"].std()),
                pm(f["unseen_area_cells"].mean(), f["unseen_area_cells"].std()),
                pm(f["unseen_collisions"].mean(), f["unseen_collisions"].std(), 2),
            ]
        )
    lines += md_table(
        ["arm", "train fitness", "unseen fitness", "unseen area (cells)", "unseen collisions"], rows
    )
    lines += ["", "Reference controllers on the same unseen episodes (they give the numbers a scale):", ""]
    rows = []
    for arm in args.arms:
        u = unseen[unseen["arm"] == arm]
        for ref in ("always_forward", "random_table", "hand_reactive"):
            sel = u[u["name"].str.startswith(ref)]
            rows.append(
                [
                    f"`{arm}`",
                    ref,
                    pm(sel["fitness"].mean(), sel["fitness"].std()),
                    f"{sel['area_cells'].mean():.1f}",
                    f"{sel['collisions'].mean():.2f}",
                ]
            )
    lines += md_table(["layout", "controller", "fitness", "area (cells)", "collisions"], rows)
    lines += [
        "",
        "`random_table` pools 5 tables of uniform random commands; `hand_reactive` goes forward "
        "unless a front-half sensor fires, then turns away from the side with more triggered "
        "sensors (`mkalpha_mj.controllers.reference.reference_tables`).",
        "",
    ]
    lines += _verdict(final, unseen, args.arms)
    lines += _neighbour_section(neighbours, final, long_history(records))
    lines += _paper_section(status, args, unseen, final)
    lines += ["", "## Settings the paper leaves open (defaults used here)", ""]
    lines += open_settings(cfg)
    lines += [
        "- Insertion (§4: 'the individual with the worst fitness was removed'): the child replaces "
        "the worst only when it is at least as fit (`steady_state._insert`), so the population "
        "mean never falls except at reseeding.",
        "",
        "## Reproduce",
        "",
        "```",
        f"python studies/gp_layout_vs_uniform.py --budget {args.budget} --seeds {n_seeds}",
        f"# one run by hand: mkalpha evolve gp --budget {args.budget} --layout uniform --seed 0 --out DIR",
        "mkalpha evolve gp --budget paper --seed 0 --out logs/gp_paper_run   # the paper-budget run",
        "```",
        "",
    ]
    return "\n".join(lines)


def _verdict(final: pd.DataFrame, unseen: pd.DataFrame, arms: Sequence[str]) -> list[str]:
    lines = ["## Verdict", ""]
    if "paper_ga" not in arms or "uniform" not in arms:
        return [*lines, "Needs both the `paper_ga` and `uniform` arms.", ""]
    (claim,) = claims_of("gp_layout_vs_uniform")
    comp = evaluate_claim(claim, Path("."), final)
    lines += claim_lines(claim, comp)
    p = final[final["arm"] == "paper_ga"].set_index("seed")
    u = final[final["arm"] == "uniform"].set_index("seed")
    seeds = sorted(set(p.index) & set(u.index))
    diff = [float(p.at[x, "unseen_fitness"] - u.at[x, "unseen_fitness"]) for x in seeds]
    train = evaluate_claim(claim, Path("."), final.assign(unseen_fitness=final["train_fitness"]))
    lines += [
        f"Seed by seed, paper's GA layout minus uniform on unseen episodes: "
        f"{', '.join(f'{d:+.1f}' for d in diff)} (GA layout ahead in {sum(d > 0 for d in diff)} of "
        f"{len(seeds)}). Secondary, on each run's own training episodes: difference "
        f"{train.ci_text() if train else 'n/a'}, {train.test_text() if train else ''}.",
        "",
        f"The interval is a percentile bootstrap of the seed-paired differences; with {len(seeds)} "
        "seeds it is narrower than a t interval would be, so read it beside the paired t-test's p-value.",
        "",
    ]
    if "our_ga" in arms:
        o = final[final["arm"] == "our_ga"]["unseen_fitness"]
        pu = final[final["arm"] == "paper_ga"]["unseen_fitness"]
        uu = final[final["arm"] == "uniform"]["unseen_fitness"]
        lines.append(
            f"Our sensor GA's `fixed_count` best (`our_ga`) reaches {pm(o.mean(), o.std())} "
            f"on unseen episodes, against {pm(pu.mean(), pu.std())} (paper's GA layout) and "
            f"{pm(uu.mean(), uu.std())} (uniform)."
        )
    lines += [
        "",
        "The GP's bests against the hand-written reactive rule of the same layout (unseen episodes):",
        "",
    ]
    for arm in arms:
        gp_mean = final[final["arm"] == arm]["unseen_fitness"]
        ref = unseen[(unseen["arm"] == arm) & (unseen["name"] == "hand_reactive")]["fitness"].mean()
        beaten = int((gp_mean > ref).sum())
        lines.append(
            f"- `{arm}`: GP bests {pm(gp_mean.mean(), gp_mean.std())}, hand-written rule {ref:.1f}: "
            f"{beaten} of {len(gp_mean)} GP bests beat it."
        )
    return [*lines, ""]


def _neighbour_section(neighbours: pd.DataFrame, final: pd.DataFrame, hist: pd.DataFrame) -> list[str]:
    converged: dict[tuple[str, int], int | None] = {}
    last_gain: dict[tuple[str, int], int] = {}
    for (arm, seed), h in hist.groupby(["arm", "seed"]):
        same = h[h["mean_fitness"] >= h["best_fitness"] - 1e-9]
        converged[(arm, seed)] = int(same["generation_equivalent"].iloc[0]) if len(same) else None
        gains = h[h["best_fitness"].diff().fillna(1.0) > 0]["generation_equivalent"]
        last_gain[(arm, seed)] = int(gains.iloc[-1])
    stalled = final[final["final_mean_fitness"] >= final["train_fitness"] - 1e-9]
    fitter = neighbours[neighbours["fitter_neighbours"] > 0]
    # the medians are over the stalled runs only: the sentence is about them
    keys = [(a, int(x)) for a, x in zip(stalled["arm"], stalled["seed"], strict=True)]
    gens = [g for k in keys if (g := converged.get(k)) is not None]
    gains = [last_gain[k] for k in keys if k in last_gain]
    lines = [
        "## Where the GP stops (`neighbours.csv`)",
        "",
        f"At the end, the population mean equals the best in {len(stalled)} of {len(final)} runs: every "
        "individual has the best's fitness. "
        + (
            f"Those runs got there after {min(gens)} to {max(gens)} generation equivalents (median "
            f"{float(np.median(gens)):g}), and their best last improved at generation equivalent "
            f"{min(gains)} to {max(gains)} (median "
            f"{float(np.median(gains)):g}) of {int(final['evaluations'].max()) // 50}. "
            if gens
            else ""
        )
        + "Each best's one-entry neighbours (the tables that change one command), on the run's own "
        "training episodes:",
        "",
    ]
    rows = [
        [
            f"`{n['arm']}`",
            n["seed"],
            f"{n['best_fitness']:.1f}",
            f"{n['fitter_neighbours']} of {n['neighbours']}",
            f"{n['best_neighbour_fitness']:.1f}",
            n["best_neighbour_change"],
        ]
        for _, n in neighbours.iterrows()
    ]
    lines += md_table(["arm", "seed", "best", "fitter neighbours", "fittest neighbour", "its change"], rows)
    merged = neighbours.merge(final, on=["arm", "seed"])
    same = int(np.isclose(merged["best_fitness"], merged["train_fitness"], rtol=0, atol=1e-9).sum())
    lines += [
        "",
        f"The 'best' column is each best re-simulated now, with the library as it is; it equals the "
        f"fitness its run recorded in {same} of {len(merged)} runs"
        + (" (the runs reproduce exactly)." if same == len(merged) else ": **some runs do not reproduce**."),
    ]
    lines += [
        "",
        f"{len(fitter)} of {len(neighbours)} bests"
        + (" (the paper-budget run's included)" if "paper_run" in set(neighbours["arm"]) else "")
        + " have a fitter one-entry neighbour: "
        + (
            "those runs stopped short of even a local optimum of the 16-entry table space."
            if len(fitter)
            else "every best is a local optimum of the table space under one-entry changes."
        ),
        "",
    ]
    return lines


def _paper_section(
    status: dict | None, args: argparse.Namespace, unseen: pd.DataFrame, final: pd.DataFrame
) -> list[str]:
    lines = ["## The paper budget (`" + str(args.paper_run) + "`)", ""]
    if status is None:
        return [*lines, "No paper-budget run found there.", ""]
    h = status["history"]
    state = "finished" if status["finished"] else "**not finished** (read from its last checkpoint)"
    wall = status["wall_s"]
    lines += [
        f"One GP run at the paper budget, paper's GA layout, seed 0: {state}; "
        f"{status['evaluations']:,} of {status['budget']:,} evaluations "
        f"({status['evaluations'] // 50} generation equivalents).",
        "",
    ]
    rows = [
        ["evaluations done", f"{status['evaluations']:,}"],
        ["wall time", f"{wall:.0f} s ({wall / 60:.1f} min)" if wall else "not recorded"],
        ["cache hit rate (episodes served by the exact cache)", f"{status['cache_hit_rate']:.1%}"],
        ["best fitness", f"{status['best_fitness']:.1f}"],
    ]
    if len(h):
        last = h.iloc[-1]
        rows += [
            ["best's area (cells, mean of 10 training episodes)", f"{last['best_area_covered']:.1f}"],
            ["best's collisions", f"{last['best_collisions']:.1f}"],
            ["population mean at the end", f"{last['mean_fitness']:.1f}"],
            ["reseeds", f"{int(last['reseeds'])}"],
        ]
        improved = h[h["best_fitness"].diff().fillna(1) > 0]["generation_equivalent"]
        rows.append(
            ["generation equivalents where the best improved", ", ".join(f"{int(g)}" for g in improved)]
        )
    if "resimulated" in status:
        rows.append(["best re-simulated now on its training episodes", f"{status['resimulated']:.1f}"])
    u = unseen[unseen["name"] == "paper_run"]
    if len(u):
        quick = final[final["arm"] == "paper_ga"]["unseen_fitness"]
        rows.append(
            [
                f"best on the {len(u)} unseen episodes (fitness / area / collisions)",
                f"{u['fitness'].mean():.1f} ± {u['fitness'].std():.1f} / {u['area_cells'].mean():.1f} / "
                f"{u['collisions'].mean():.2f} ({args.budget}-budget bests of this layout: "
                f"{pm(quick.mean(), quick.std())})",
            ]
        )
    info = status.get("info") or {}
    if info.get("source"):
        rows.append(["wall time source", info["source"]])
    lines += md_table(["", "value"], rows)
    if status["controller"] is not None:
        c = status["controller"]
        lines += ["", f"Best: `{c.expr}` (table `{''.join(map(str, c.table))}`)."]
    lines += ["", "![paper run](paper_run.png)", ""]
    return lines
