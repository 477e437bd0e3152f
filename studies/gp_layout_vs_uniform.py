"""Study: GP on the GA's sensor layout against the uniform layout (paper §6, experiment 1; docs/decisions.md
D11.1).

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

import math
import sys
import time
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # `python studies/X.py`: the repo beside it

from mkalpha_mj.controllers.files import Controller
from mkalpha_mj.controllers.reference import reference_tables
from mkalpha_mj.evaluate import rollout
from mkalpha_mj.evaluate.evaluator import Evaluator
from mkalpha_mj.evolve.controllers.config import BUDGETS
from mkalpha_mj.world.layout import parse_layout
from mkalpha_mj.world.seeding import episode_seeds
from studies.claims import claims_of
from studies.common.contract import EPISODES
from studies.common.options import parse_study_args, study_parser
from studies.common.output import (
    collision_rule_of,
    finish_study,
    plot_band,
    save_figure,
    say,
)
from studies.common.runs import (
    ARMS,
    RunRecord,
    load_run,
    long_history,
    paper_run_status,
    spread,
    study_runs,
)
from studies.gp_layout_vs_uniform_summary import summary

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
        "--eval-runs", type=EPISODES, default=None, help="unseen episodes per best (default 2 x budget's)"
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
    used: list[Any] = [*probe]  # every run whose scene gave episodes (and the paper run's, below)
    neighbours.to_csv(out / "neighbours.csv", index=False)
    _fitness_figure(hist, args.arms, out, args.format, records[0].config.runs, records[0].config.steps)
    _unseen_figure(final, unseen, args.arms, out, args.format)
    if status is not None and len(status["history"]):
        _paper_figure(status, out, args.format)
    if status is not None and status["controller"] is not None:
        from mkalpha_mj.evolve.controllers.run import load_config

        pcfg, pseed = load_config(args.paper_run)
        used.append(pcfg)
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
    text = summary(records, final, agg, unseen, neighbours, status, args, eval_runs, time.perf_counter() - t0)
    finish_study(
        out,
        "gp_layout_vs_uniform",
        text,
        argv,
        time.perf_counter() - t0,
        args.budget,
        args.seeds,
        collision_rule=collision_rule_of(*used),
        arms=list(args.arms),
        eval_runs=eval_runs,
        eval_seed=args.eval_seed,
        claims=[c.to_json() for c in claims_of("gp_layout_vs_uniform")],
    )
    print(out)
    return 0


if __name__ == "__main__":
    from studies.common.contract import run_study

    raise SystemExit(run_study("gp_layout_vs_uniform", main))
