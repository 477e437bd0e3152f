"""Study: GP equation trees against the GA-evolved neural controller (paper §5, §6, Fig. 3; docs/decisions.md
D10).

Both searches run through the same steady-state loop with the same
population (50), crossover (0.95) and mutation (0.05) probabilities,
tournament (5 = 10%), fitness (10 episodes of 600 decisions in the training
maze, area covered minus 10 per collision) and evaluation engine (Table 3);
only the representation and its operators differ. Writes under
``logs/gp_vs_nn/`` (or ``--out``):

* ``runs/<budget>/gp/seed_<s>/``, ``runs/<budget>/nn/seed_<s>/``: each run's
  ``mkalpha evolve`` files (``config.json``, ``history.csv``,
  ``best_controller.json``) and ``run_info.json`` (its wall-clock time and
  episodes simulated), reused, resumed or run by
  :func:`studies.common.runs.ensure_run`;
* ``curves.csv``: per controller and generation equivalent, the mean, standard
  deviation, min and max over seeds of the best and the population-mean
  fitness and of the best's area covered and collisions;
* ``fitness.png`` (Fig. 3b) and ``exploration.png`` (Fig. 3a);
* ``levels.csv``: generation equivalents each run needed to first reach given
  fitness levels (fractions of the highest final best over all runs);
* ``test.csv``: each run's best on unseen episodes, in the maze and in the
  ``complex`` arena;
* ``summary.md``: the findings beside the paper's claim.

Run: ``python studies/gp_vs_nn.py`` (budget ``quick``, seeds 0-4: about 20
runs' worth of minutes on 2 cores). An interrupted study resumes: finished
runs are reused, checkpointed ones continued.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # `python studies/X.py`: the repo beside it

from mkalpha_mj.analysis import comparisons, stats
from mkalpha_mj.analysis.compare import generations_to_reach
from mkalpha_mj.controllers.files import Controller
from mkalpha_mj.evaluate.rollout import evaluate
from mkalpha_mj.evolve.controllers.config import EvolutionConfig
from mkalpha_mj.world.config import Scene
from studies.claims import claims_of, evaluate_claim
from studies.claims_text import claim_lines
from studies.common.contract import (
    EPISODES,
    add_backend,
    add_out,
    add_seeds,
    claim_folder,
    seeds_of,
    study_arguments,
)
from studies.common.options import add_figure_format, study_out
from studies.common.output import (
    FIGURE_DPI,
    collision_rule_of,
    finish_study,
    open_settings,
    save_figure,
    say,
)
from studies.common.runs import RunRecord, long_history, run_plan, spread
from studies.registry import SPECS

OUT = Path("logs/gp_vs_nn")
KINDS = ("gp", "nn")
LABELS = {"gp": "GP (equation trees)", "nn": "hybrid NN (4-20-4, GA weights)"}
COLORS = {"gp": "tab:blue", "nn": "tab:orange"}
LEVEL_FRACTIONS = (0.25, 0.5, 0.75, 0.9, 1.0)
"""Fitness levels of ``levels.csv``, as fractions of the highest final best over all runs
(this study's choice: the paper names no levels)."""
TEST_ARENAS = ("maze", "complex")
TEST_EPOCH = 1
"""Test episodes: ``episode_seed(run seed, "evaluate", 1, r)``, never a training episode."""


def main(argv: Sequence[str] | None = None) -> int:
    """Run (or reuse) the runs, then write the tables, figures and summary; returns 0."""
    spec = SPECS["gp_vs_nn"]
    ap = study_arguments("gp_vs_nn.py", __doc__)
    add_out(ap, spec.out, spec.committed_budget)
    add_seeds(ap, 5)
    ap.add_argument(
        "--budget", default=spec.committed_budget, choices=["smoke", "quick", "paper"], help="run size"
    )
    add_backend(ap)
    ap.add_argument("--test-runs", type=EPISODES, default=20, help="unseen episodes per best and arena")
    add_figure_format(ap)
    args = ap.parse_args(argv)
    args.seeds = seeds_of(args)
    args.out = study_out(spec.out, spec.committed_budget, args.budget, args.out, len(args.seeds))
    claim_folder(args.out, spec.key)
    t0 = time.perf_counter()

    configs = {kind: EvolutionConfig.preset(kind, args.budget) for kind in KINDS}
    records = run_plan(
        configs,
        args.budget,
        args.seeds,
        args.out / "runs",
        backend=args.backend,
        workers=args.workers,
        progress=lambda text: say(f"gp_vs_nn: {text}"),
    )

    hist = long_history(records)
    cols = ["best_fitness", "mean_fitness", "best_area_covered", "best_collisions"]
    curve = spread(hist, cols, ["arm", "generation_equivalent"])
    curve.to_csv(args.out / "curves.csv", index=False, float_format="%.6g")
    top = float(hist.groupby(["arm", "seed"])["best_fitness"].max().max())
    levels = [round(f * top, 3) for f in LEVEL_FRACTIONS]
    reach = generations_to_reach(hist, levels)
    reach.to_csv(args.out / "levels.csv", index=False, float_format="%.6g")
    test = _test_table(records, args.test_runs, args.backend, args.workers)
    test.to_csv(args.out / "test.csv", index=False, float_format="%.6g")
    _figures(curve, args.out, len(args.seeds), args.format)
    text = _summary(hist, curve, reach, test, records, args, time.perf_counter() - t0)
    finish_study(
        args.out,
        "gp_vs_nn",
        text,
        argv,
        time.perf_counter() - t0,
        args.budget,
        len(args.seeds),
        collision_rule=collision_rule_of(
            *records, *(_test_scene(r.controller, a) for r in records for a in TEST_ARENAS)
        ),
        seed_list=list(args.seeds),
        test_runs=args.test_runs,
        level_fractions=list(LEVEL_FRACTIONS),
        claims=[c.to_json() for c in claims_of("gp_vs_nn")],
    )
    print(args.out)
    return 0


def _test_scene(ctl: Controller, arena: str) -> Scene:
    """The scene of a best's unseen episodes in one test arena (the library's default task, 600 decisions)."""
    return Scene(ctl.layout.spec, arena).with_decisions(600)


def _test_table(records: list[RunRecord], n: int, backend: str, workers: int | None) -> pd.DataFrame:
    rows = []
    for rec in records:
        ctl = rec.controller
        row: dict[str, object] = {
            "arm": rec.arm,
            "seed": rec.seed,
            "table": "".join(map(str, ctl.table)),
            "train_fitness": float(rec.final["best_fitness"]),
        }
        for arena in TEST_ARENAS:
            scene = _test_scene(ctl, arena)
            frame = evaluate([ctl], scene, n, backend, seed=rec.seed, workers=workers, epoch=TEST_EPOCH)
            row[f"{arena}_fitness"] = float(frame["fitness"].mean())
            row[f"{arena}_area_cells"] = float(frame["area_cells"].mean())
            row[f"{arena}_collisions"] = float(frame["collisions"].mean())
        rows.append(row)
    return pd.DataFrame(rows)


def _figures(curve: pd.DataFrame, out: Path, n_seeds: int, fmt: str = "png") -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = [
        ("best_fitness", "best fitness so far"),
        ("mean_fitness", "population mean fitness"),
    ]
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.6), dpi=FIGURE_DPI)
    for ax, (col, title) in zip(axes, panels, strict=True):
        _band_plot(ax, curve, col)
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("generation equivalents (50 evaluations)")
    axes[0].set_ylabel("fitness (area cells - 10 x collisions)")
    axes[0].legend(fontsize=8, loc="lower right")
    fig.suptitle(f"GP vs hybrid NN (Fig. 3b): mean over {n_seeds} seeds, band min-max", fontsize=10)
    fig.tight_layout()
    save_figure(fig, out, "fitness", fmt)
    plt.close(fig)

    fig, axes = plt.subplots(1, 2, figsize=(9, 3.4), dpi=FIGURE_DPI)
    for ax, (col, title) in zip(
        axes,
        [("best_area_covered", "best's area covered (cells)"), ("best_collisions", "best's collisions")],
        strict=True,
    ):
        _band_plot(ax, curve, col)
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("generation equivalents")
    axes[0].legend(fontsize=8, loc="lower right")
    fig.suptitle("Exploration and collisions of the best (Fig. 3a), mean per episode", fontsize=10)
    fig.tight_layout()
    save_figure(fig, out, "exploration", fmt)
    plt.close(fig)


def _band_plot(ax: object, curve: pd.DataFrame, col: str) -> None:
    for kind in KINDS:
        c = curve[curve["arm"] == kind]
        x = c["generation_equivalent"]
        ax.plot(x, c[f"{col}_mean"], color=COLORS[kind], label=LABELS[kind])  # type: ignore[attr-defined]
        ax.fill_between(  # type: ignore[attr-defined]
            x, c[f"{col}_min"], c[f"{col}_max"], color=COLORS[kind], alpha=0.2, linewidth=0
        )


def _summary(
    hist: pd.DataFrame,
    curve: pd.DataFrame,
    reach: pd.DataFrame,
    test: pd.DataFrame,
    records: list[RunRecord],
    args: argparse.Namespace,
    seconds: float,
) -> str:
    seeds = args.seeds
    last = curve[curve["generation_equivalent"] == curve["generation_equivalent"].max()].set_index("arm")
    n_ge = int(curve["generation_equivalent"].max())
    cfg = EvolutionConfig.preset("gp", args.budget)
    lines = [
        "# Study: GP against the hybrid neural controller (paper §5, §6, Fig. 3)",
        "",
        f"`python studies/gp_vs_nn.py` (budget `{args.budget}`: {cfg.evaluations:,} evaluations = "
        f"{n_ge} generation equivalents of 50, each evaluation {cfg.runs} episodes x {cfg.steps} "
        f"decisions in the training maze; seeds {', '.join(map(str, seeds))}), {seconds:.0f} s for "
        "this invocation (runs already on disk are reused).",
        "",
        "Both controllers use the same loop, population 50, crossover 0.95, mutation 0.05, "
        f"tournament 5 (10%), the same {cfg.runs} fitness episodes per run and seed and the same "
        "fitness (area cells - 10 x collisions); only representation and operators differ. The network "
        "is 4 inputs (percept bits 0/1) - 20 tanh hidden units - 4 linear outputs, command = "
        "argmax; its genome is 184 floats; crossover is arithmetic or uniform (half each), "
        "mutation swap or Gaussian (sigma 0.3 on 10% of the weights; half each), initial "
        "weights N(0, 1): the defaults of `NNConfig`, this project's choices where Table 3 is "
        "silent. The paper's budget is 1000 generation equivalents; this study runs "
        f"{n_ge}, so it speaks for the early part of Fig. 3b only.",
        "",
        f"## Fitness after {n_ge} generation equivalents (`curves.csv`, `fitness.png`)",
        "",
        "| controller | best fitness: mean (min-max) | population mean: mean (min-max) | best's area "
        "(cells) | best's collisions |",
        "| --- | --- | --- | --- | --- |",
    ]
    for kind in KINDS:
        r = last.loc[kind]
        lines.append(
            f"| {kind} | {r['best_fitness_mean']:.1f} ({r['best_fitness_min']:.1f}-"
            f"{r['best_fitness_max']:.1f}) | {r['mean_fitness_mean']:.1f} "
            f"({r['mean_fitness_min']:.1f}-{r['mean_fitness_max']:.1f}) | "
            f"{r['best_area_covered_mean']:.1f} | {r['best_collisions_mean']:.2f} |"
        )
    per_seed = hist.groupby(["arm", "seed"])["best_fitness"].max().unstack("arm")
    gp_wins = int((per_seed["gp"] > per_seed["nn"]).sum())
    nn_wins = int((per_seed["nn"] > per_seed["gp"]).sum())
    ties = len(per_seed) - gp_wins - nn_wins
    ge = sorted(curve["generation_equivalent"].unique())
    ahead = []
    for g in ge:
        row = curve[curve["generation_equivalent"] == g].set_index("arm")
        ahead.append(row.loc["gp", "best_fitness_mean"] > row.loc["nn", "best_fitness_mean"])
    lines += [
        "",
        f"Seed by seed (same seed = same {cfg.runs} training episodes for both): GP's final best is "
        f"higher in {gp_wins}, the NN's in {nn_wins}, tied in {ties} of {len(per_seed)}. The GP's "
        f"mean best curve lies above the NN's at {sum(ahead)} of {len(ge)} logged generation "
        "equivalents.",
        "",
        _collapse(curve),
        "",
        "## Generation equivalents to reach a fitness level (`levels.csv`)",
        "",
        "Levels are fractions of the highest final best fitness of any run (the paper names none). "
        "`k/n`: the runs that reached the level within the budget; the median counts a run that "
        f"never reached it as infinitely late (a censored median: '> {n_ge}' when half or more did "
        "not), so slow runs are never dropped from it.",
        "",
        "| level (fraction) | fitness | GP: runs reaching | GP: median GE | NN: runs reaching | "
        "NN: median GE |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for frac, level in zip(LEVEL_FRACTIONS, sorted(reach["level"].unique()), strict=True):
        cells = []
        for kind in KINDS:
            sub = reach[(reach["arm"] == kind) & (reach["level"] == level)]
            cells.append(f"{int(sub['reached'].sum())}/{len(sub)}")
            med = stats.censored_median(sub["generation_equivalent"].to_numpy(dtype=float))
            cells.append("n/a" if med is None else f"> {n_ge}" if np.isinf(med) else f"{med:g}")
        lines.append(f"| {frac:g} | {level:g} | " + " | ".join(cells) + " |")
    lines += [
        "",
        f"## On unseen episodes (`test.csv`: {args.test_runs} episodes per arena, never trained on)",
        "",
        "| controller | training fitness | maze: fitness | maze: area | maze: collisions | complex: "
        "fitness | complex: area | complex: collisions |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for kind in KINDS:
        t = test[test["arm"] == kind]
        lines.append(
            f"| {kind} | {t['train_fitness'].mean():.1f} | {t['maze_fitness'].mean():.1f} | "
            f"{t['maze_area_cells'].mean():.1f} | {t['maze_collisions'].mean():.2f} | "
            f"{t['complex_fitness'].mean():.1f} | {t['complex_area_cells'].mean():.1f} | "
            f"{t['complex_collisions'].mean():.2f} |"
        )
    distinct = {kind: test.loc[test["arm"] == kind, "table"].nunique() for kind in KINDS}
    lines += [
        "",
        f"Distinct 16-entry tables among the bests: GP {distinct['gp']}, NN {distinct['nn']} "
        f"of {len(seeds)} each (with 4 digital percepts every controller is one of 4^16 tables, "
        "so the two representations search the same space of behaviours).",
        "",
        "## Cost (`run_info.json` per run)",
        "",
        "| controller | wall-clock s per run: mean | episodes simulated per run: mean | "
        "cache hit rate: mean |",
        "| --- | --- | --- | --- |",
    ]
    for kind in KINDS:
        recs = [r for r in records if r.arm == kind]
        walls = [r.wall_s for r in recs if r.wall_s is not None]
        wall = f"{sum(walls) / len(walls):.0f}" if walls else "n/a (runs made elsewhere)"
        eps = sum(_simulated(r) for r in recs) / len(recs)
        hit = sum(r.cache_hit_rate for r in recs) / len(recs)
        lines.append(f"| {kind} | {wall} | {eps:,.0f} | {hit:.0%} |")
    nn = EvolutionConfig.preset("nn", args.budget).nn
    lines += [
        "",
        "## The paper's claim",
        "",
        _verdict(last, gp_wins, nn_wins, len(per_seed), test),
        "",
        "## Settings the paper leaves open (shared by both controllers)",
        "",
        *open_settings(cfg),
        f"- Network (§5 and Table 3 give only '20 hidden neurons' and the operator names): "
        f"`NNConfig` hidden = {nn.hidden}, tanh hidden units, linear outputs, argmax command "
        f"(ties to the lowest); initial weights N(0, {nn.init_std:g}); a crossover is arithmetic "
        f"with probability {nn.arithmetic_share:g}, else uniform; a mutation is a swap with "
        f"probability {nn.swap_share:g}, else Gaussian (sigma {nn.sigma:g} on each weight with "
        f"probability {nn.per_weight:g}, at least one).",
        f"- Fitness levels of the table: fractions {', '.join(f'{f:g}' for f in LEVEL_FRACTIONS)} of "
        "the highest final best of any run.",
        "",
    ]
    return "\n".join(lines)


def _collapse(curve: pd.DataFrame) -> str:
    """When each kind's population mean came within 1% of its best (a converged population)."""
    parts = []
    for kind in KINDS:
        c = curve[curve["arm"] == kind]
        close = c[c["mean_fitness_mean"] >= c["best_fitness_mean"] - 0.01 * c["best_fitness_mean"].abs()]
        ge = f"generation equivalent {close['generation_equivalent'].iloc[0]:g}" if len(close) else "never"
        parts.append(f"{kind} at {ge}")
    return (
        "Population mean within 1% of the best (the population has collapsed onto the best's "
        f"behaviour; mean over seeds): {', '.join(parts)}. Beyond that point only mutation and "
        "reseeding can still move either search."
    )


def _simulated(rec: RunRecord) -> int:
    """Episodes a run simulated (the rest came from the exact fitness cache)."""
    h = rec.history
    return int(h["count_episodes"].sum() - h["count_cache_hits"].sum())


def _verdict(last: pd.DataFrame, gp_wins: int, nn_wins: int, n: int, test: pd.DataFrame) -> str:
    claim = (
        "Paper (§7, Fig. 3b): 'GP was able to generate a better control strategy than an evolved "
        "neural controller for equal number of generations'. "
    )
    (c,) = claims_of("gp_vs_nn")
    comp = evaluate_claim(c, Path("."), test)
    gp, nn = last.loc["gp", "best_fitness_mean"], last.loc["nn", "best_fitness_mean"]
    train = comparisons.compare(
        test.sort_values("seed").loc[lambda t: t["arm"] == "gp", "train_fitness"].to_numpy(),
        test.sort_values("seed").loc[lambda t: t["arm"] == "nn", "train_fitness"].to_numpy(),
        paired=True,
    )
    verdict = comp.verdict if comp is not None else "inconclusive"
    return "\n".join(
        [
            claim + f"Here: **{verdict}** (computed, symmetric rule below).",
            "",
            *claim_lines(c, comp),
            f"Secondary, the final best on its own training episodes: GP {gp:.1f}, NN {nn:.1f}, "
            f"difference {train.ci_text()} ({train.test_text()}); GP ahead in {gp_wins} of {n} seeds, "
            f"the NN in {nn_wins}.",
        ]
    )


if __name__ == "__main__":
    from studies.common.contract import run_study

    raise SystemExit(run_study("gp_vs_nn", main))
