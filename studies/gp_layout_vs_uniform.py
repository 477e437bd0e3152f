"""Study: GP on the GA's sensor layout against the uniform layout (paper §6, experiment 1; issue 5, 7a).

Same GP, same budget, same seeds; only the sensor layout differs. Three arms:
the paper's GA layout ``101000010000010``, the uniform layout (0/90/180/270
deg), and our own sensor GA's ``fixed_count`` best ``110000000000011``
(``logs/ga_sensor_layout/summary.md``). Writes under ``logs/gp_layout_vs_uniform/``
(or ``--out``):

* ``runs/<budget>/<arm>/seed_<n>/``: the ``mkalpha evolve gp`` runs (reused when
  finished with the same settings, resumed when interrupted);
* ``history.csv``: every run's history, with ``arm`` and ``seed``;
* ``fitness_spread.csv``: per arm and generation equivalent, mean / std / min /
  max across seeds of the best and the population-mean fitness;
* ``unseen.csv``: each run's best (and the reference controllers) on episodes
  it never saw (``purpose="evaluate"``), one row per episode;
* ``final.csv``: one row per run: training and unseen fitness, area, collisions;
* ``fitness.png``, ``unseen.png`` and, when the paper-budget run is there,
  ``paper_run.png``; ``summary.md``: the findings beside the paper's claims.

Run: ``python studies/gp_layout_vs_uniform.py --budget quick --seeds 3``
(9 quick runs, about 15 minutes on 2 idle cores).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # `python studies/X.py`: the repo beside it

from mkalpha_mj import rollout
from mkalpha_mj.claims import claim_lines, claims_of, evaluate_claim
from mkalpha_mj.controllers.files import Controller
from mkalpha_mj.controllers.reference import reference_tables
from mkalpha_mj.evaluator import Evaluator
from mkalpha_mj.evolve.controller_config import BUDGETS
from mkalpha_mj.layout import parse_layout
from mkalpha_mj.seeding import episode_seeds
from studies.common.options import parse_study_args, study_parser
from studies.common.output import (
    md_table,
    open_settings,
    plot_band,
    pm,
    provenance_md,
    save_figure,
    say,
    write_study_config,
)
from studies.common.runs import (
    ARM_TITLES,
    ARMS,
    RunRecord,
    load_run,
    long_history,
    paper_run_status,
    spread,
    study_runs,
)

OUT = Path("logs/gp_layout_vs_uniform")
PAPER_RUN = Path("logs/gp_paper_run")


def _unseen(
    records: Sequence[RunRecord],
    arms: Sequence[str],
    runs: int,
    steps: int,
    seed: int,
    backend: str,
    workers: int | None,
    paper: Controller | None = None,
) -> pd.DataFrame:
    """Every run's best, the paper-budget run's best and the reference controllers of each layout,
    on unseen maze episodes."""
    frames = []
    for arm in arms:
        mine = [r for r in records if r.arm == arm]
        refs = reference_tables(ARMS[arm], seed)
        names = [f"gp_seed_{r.seed}" for r in mine]
        tables: list = [r.controller for r in mine]
        if paper is not None and paper.layout.spec == parse_layout(ARMS[arm]).spec:
            names.append("paper_run")
            tables.append(paper)
        for name, group in refs.items():
            for i, t in enumerate(group):
                names.append(name if len(group) == 1 else f"{name}_{i}")
                tables.append(t)
        cfg = mine[0].config
        scene = replace(cfg.scene, layout=ARMS[arm]).with_decisions(steps)
        frame = rollout.evaluate(tables, scene, runs, backend, seed=seed, workers=workers, purpose="evaluate")
        frame.insert(0, "name", [names[i] for i in frame["controller"]])
        frame.insert(0, "arm", arm)
        frames.append(frame.drop(columns=["controller"]))
    return pd.concat(frames, ignore_index=True)


def _neighbours(records: Sequence[RunRecord], backend: str, workers: int | None) -> pd.DataFrame:
    """Each best's one-entry neighbours (every table that changes one command) on its training episodes.

    A diagnostic of where the GP stopped: if some neighbour is fitter, the run
    ended short of even a local optimum of the table space.
    """
    rows = []
    for r in records:
        cfg = r.config
        best = r.controller.table
        seeds = episode_seeds(r.seed, "fitness", 0, cfg.runs)
        changes = [(p, c) for p in range(len(best)) for c in range(4) if c != best[p]]
        tables = [(*best[:p], c, *best[p + 1 :]) for p, c in changes]
        with Evaluator(cfg.scene, backend=backend, workers=workers) as ev:
            base = ev.fitness([best], seeds)[0][0]
            fits = [f for f, _ in ev.fitness(tables, seeds)]
        i = int(np.argmax(fits))
        rows.append(
            {
                "arm": r.arm,
                "seed": r.seed,
                "best_fitness": base,
                "neighbours": len(tables),
                "fitter_neighbours": int(sum(f > base for f in fits)),
                "best_neighbour_fitness": fits[i],
                "best_neighbour_change": f"percept {changes[i][0]}: {best[changes[i][0]]} -> {changes[i][1]}",
            }
        )
    return pd.DataFrame(rows)


def _final(records: Sequence[RunRecord], unseen: pd.DataFrame) -> pd.DataFrame:
    rows = []
    for r in records:
        u = unseen[(unseen["arm"] == r.arm) & (unseen["name"] == f"gp_seed_{r.seed}")]
        last = r.final
        rows.append(
            {
                "arm": r.arm,
                "layout": ARMS[r.arm],
                "seed": r.seed,
                "evaluations": int(last["evaluations"]),
                "train_fitness": float(last["best_fitness"]),
                "train_area_cells": float(last["best_area_covered"]),
                "train_collisions": float(last["best_collisions"]),
                "final_mean_fitness": float(last["mean_fitness"]),
                "unseen_fitness": float(u["fitness"].mean()),
                "unseen_fitness_std": float(u["fitness"].std()),
                "unseen_area_cells": float(u["area_cells"].mean()),
                "unseen_collisions": float(u["collisions"].mean()),
                "unseen_failed": int(u["failed"].sum()),
                "cache_hit_rate": r.cache_hit_rate,
                "wall_s": r.wall_s if r.wall_s is not None else math.nan,
                "expr": r.controller.expr,
                "table": "".join(map(str, r.controller.table)),
            }
        )
    return pd.DataFrame(rows)


def _fitness_figure(
    hist: pd.DataFrame, arms: Sequence[str], out: Path, fmt: str, runs: int, steps: int
) -> None:
    from matplotlib.figure import Figure

    agg = spread(hist, ["best_fitness", "mean_fitness"], ["arm", "generation_equivalent"])
    fig = Figure(figsize=(7.0, 4.2), layout="constrained")
    ax = fig.subplots()
    for i, arm in enumerate(arms):
        a = agg[agg["arm"] == arm]
        color = f"C{i}"
        plot_band(ax, a, "best_fitness", f"{arm}: best", color=color)
        plot_band(ax, a, "mean_fitness", f"{arm}: population mean", color=color, ls="--")
    n = int(agg["n"].max())
    ax.set_xlabel("generation equivalents (50 evaluations)")
    ax.set_ylabel(f"fitness after {steps} decisions (mean of {runs} episodes)")
    ax.set_title(f"GP fitness by sensor layout: mean of {n} seeds, band = min..max", fontsize=9)
    ax.legend(fontsize=7, ncol=2)
    save_figure(fig, out, "fitness", fmt)


def _unseen_figure(
    final: pd.DataFrame, unseen: pd.DataFrame, arms: Sequence[str], out: Path, fmt: str
) -> None:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.0, 3.6), layout="constrained")
    ax = fig.subplots()
    for i, arm in enumerate(arms):
        f = final[final["arm"] == arm]
        jitter = np.linspace(-0.12, 0.12, max(len(f), 1))
        ax.scatter(i - 0.2 + jitter, f["train_fitness"], color=f"C{i}", marker="o", label=None)
        ax.scatter(i + 0.2 + jitter, f["unseen_fitness"], color=f"C{i}", marker="^")
        for name, marker in (("always_forward", "x"), ("hand_reactive", "+")):
            u = unseen[(unseen["arm"] == arm) & (unseen["name"] == name)]
            ax.scatter([i + 0.4], [u["fitness"].mean()], color="k", marker=marker)
    ax.scatter([], [], color="gray", marker="o", label="best, training episodes")
    ax.scatter([], [], color="gray", marker="^", label="best, unseen episodes")
    ax.scatter([], [], color="k", marker="x", label="always forward (unseen)")
    ax.scatter([], [], color="k", marker="+", label="hand-written reactive (unseen)")
    ax.set_xticks(range(len(arms)), list(arms))
    ax.set_ylabel("fitness (mean over episodes)")
    ax.set_title("each seed's best: training vs unseen maze episodes", fontsize=9)
    ax.legend(fontsize=7)
    save_figure(fig, out, "unseen", fmt)


def _paper_figure(status: dict, out: Path, fmt: str) -> None:
    from matplotlib.figure import Figure

    h = status["history"]
    fig = Figure(figsize=(7.0, 3.6), layout="constrained")
    ax = fig.subplots()
    ax.plot(h["generation_equivalent"], h["best_fitness"], label="best")
    ax.plot(h["generation_equivalent"], h["mean_fitness"], "--", label="population mean")
    ax.set_xlabel("generation equivalents (50 evaluations)")
    ax.set_ylabel("fitness")
    state = "finished" if status["finished"] else "still running (checkpoint)"
    ax.set_title(
        f"paper budget, paper's layout, seed 0: {status['evaluations']:,} of {status['budget']:,} "
        f"evaluations ({state})",
        fontsize=9,
    )
    ax.legend(fontsize=7)
    save_figure(fig, out, "paper_run", fmt)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the study; returns 0."""
    ap = study_parser(
        __doc__, OUT, None, PAPER_RUN, "seeds 0..N-1 for each layout", "run directories (default OUT/runs)"
    )
    ap.add_argument("--arms", nargs="+", default=list(ARMS), choices=list(ARMS), help="layouts to run")
    ap.add_argument(
        "--eval-runs", type=int, default=None, help="unseen episodes per best (default 2 x budget's)"
    )
    args = parse_study_args(ap, argv)
    out: Path = args.out
    runs_dir = args.runs or out / "runs"
    t0 = time.perf_counter()

    records = study_runs(
        args.arms,
        args.budget,
        range(args.seeds),
        runs_dir,
        backend=args.backend,
        workers=args.workers,
        progress=say,
    )
    hist = long_history(records)
    hist.to_csv(out / "history.csv", index=False)
    agg = spread(hist, ["best_fitness", "mean_fitness"], ["arm", "generation_equivalent"])
    agg.to_csv(out / "fitness_spread.csv", index=False)
    budget = BUDGETS[args.budget]
    eval_runs = args.eval_runs or 2 * budget["runs"]
    say(f"unseen episodes: {eval_runs} x {budget['steps']} decisions per controller")
    status = paper_run_status(args.paper_run)
    paper = status["controller"] if status is not None else None
    unseen = _unseen(
        records, args.arms, eval_runs, budget["steps"], args.eval_seed, args.backend, args.workers, paper
    )
    unseen.to_csv(out / "unseen.csv", index=False)
    final = _final(records, unseen)
    final.to_csv(out / "final.csv", index=False)
    say("one-entry neighbours of each best")
    probe = list(records)
    if status is not None and status["finished"]:
        probe.append(load_run(args.paper_run, "paper_run"))
    neighbours = _neighbours(probe, args.backend, args.workers)
    neighbours.to_csv(out / "neighbours.csv", index=False)
    _fitness_figure(hist, args.arms, out, args.format, records[0].config.runs, records[0].config.steps)
    _unseen_figure(final, unseen, args.arms, out, args.format)
    if status is not None and len(status["history"]):
        _paper_figure(status, out, args.format)
    if status is not None and status["controller"] is not None:
        from mkalpha_mj.evolve.controller_run import load_config

        pcfg, pseed = load_config(args.paper_run)
        again = rollout.evaluate(
            [status["controller"]],
            pcfg.scene,
            pcfg.runs,
            args.backend,
            seed=pseed,
            workers=args.workers,
            purpose="fitness",
        )
        status["resimulated"] = float(again["controller_fitness"].iloc[0])
    text = _summary(
        records, final, agg, unseen, neighbours, status, args, eval_runs, time.perf_counter() - t0
    )
    write_study_config(
        out,
        "gp_layout_vs_uniform",
        args.budget,
        args.seeds,
        arms=list(args.arms),
        eval_runs=eval_runs,
        eval_seed=args.eval_seed,
        claims=[c.to_json() for c in claims_of("gp_layout_vs_uniform")],
        wall_s=round(time.perf_counter() - t0, 1),
    )
    text += provenance_md("gp_layout_vs_uniform", argv, time.perf_counter() - t0)
    (out / "summary.md").write_text(text, encoding="utf-8")
    print(out)
    return 0


def _summary(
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


if __name__ == "__main__":
    raise SystemExit(main())
