"""Study: exploration and collisions of the GP's best over generations (paper §7, Fig. 3a; docs/decisions.md
D11.2).

Reads (or makes) the GP runs of the paper's GA layout that
``studies/gp_layout_vs_uniform.py`` uses (``<runs>/<budget>/paper_ga/seed_<n>``)
and the paper-budget run, and writes under ``logs/gp_exploration/`` (or ``--out``):

* ``exploration.csv``: per generation equivalent, mean / std / min / max across
  seeds of the best's area covered and collisions (means over its 10 training
  episodes, as in Fig. 3a where "each data point is the average of 10 simulation runs");
* ``exploration.png`` (the seeds) and ``exploration_paper_run.png`` (the
  paper-budget run over its generation equivalents);
* ``best_unseen.csv``: each seed's best on unseen maze episodes, with its area in
  cells and m², collisions and the share of decisions spent on each command;
* ``summary.md``: the best's area beside the paper's 254, the units, and whether
  "collisions become infrequent while more area is explored" holds.

Run: ``python studies/gp_exploration.py --budget quick --seeds 3`` (reuses the runs).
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

from mkalpha_mj.controllers.files import Controller
from mkalpha_mj.evaluate.unseen import unseen_episodes, unseen_seeds
from mkalpha_mj.evolve.controllers.config import BUDGETS, EvolutionConfig
from studies.claims import claims_of, evaluate_claim
from studies.claims_text import claim_lines
from studies.common.contract import EPISODES
from studies.common.options import parse_study_args, study_parser
from studies.common.output import (
    PAPER_AREA,
    collision_rule_of,
    finish_study,
    md_table,
    open_settings,
    plot_band,
    pm,
    save_figure,
    say,
)
from studies.common.runs import RunRecord, long_history, paper_run_status, spread, study_runs

OUT = Path("logs/gp_exploration")
RUNS = Path("logs/gp_layout_vs_uniform/runs")
PAPER_RUN = Path("logs/gp_paper_run")
ARM = "paper_ga"
PAPER_DECISIONS = 600  # the quota behind the paper's 254 (§7)


def best_on_unseen(
    controller: Controller, config: EvolutionConfig, runs: int, seed: int
) -> list[dict[str, float]]:
    """The controller on ``runs`` unseen episodes of its training scene: metrics and command shares."""
    scene = config.scene
    seeds = unseen_seeds(seed, runs)
    rows = []
    for r, (s, m) in enumerate(zip(seeds, unseen_episodes(scene, controller.table, seeds), strict=True)):
        shares = np.bincount(m.commands, minlength=4) / max(len(m.commands), 1)
        rows.append(
            {
                "run": r,
                "episode_seed": int(s),
                "area_cells": m.area_cells,
                "area_m2": m.area_m2,
                "collisions": m.collisions,
                "fitness": m.fitness,
                "critical_decisions": m.critical_decisions,
                "share_forward": float(shares[0]),
                "share_turn_right": float(shares[1]),
                "share_turn_left": float(shares[2]),
                "share_backward": float(shares[3]),
                "failed": m.failed,
            }
        )
    return rows


def exploration_figure(agg: pd.DataFrame, path: Path, title: str, fmt: str = "png") -> None:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.0, 4.6), layout="constrained")
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    plot_band(ax1, agg, "best_area_covered", "area covered (cells)", color="C0")
    plot_band(ax2, agg, "best_collisions", "collisions", color="C3")
    ax1.axhline(PAPER_AREA, color="k", ls=":", lw=0.8, label=f"paper's best: {PAPER_AREA}")
    ax1.set_ylabel("area (2 cm cells)")
    ax2.set_ylabel("collisions")
    ax2.set_xlabel("generation equivalents (50 evaluations)")
    ax1.set_title(title, fontsize=9)
    ax1.legend(fontsize=7)
    ax2.legend(fontsize=7)
    save_figure(fig, path.parent, path.stem, fmt)


def _signed(x: float) -> str:
    """A correlation as ``+0.38``, or ``n/a (constant)`` when it is undefined (never ``nan``)."""
    return "n/a (constant)" if not np.isfinite(x) else f"{x:+.2f}"


def _shares(u: pd.DataFrame) -> str:
    turn = u["share_turn_right"].mean() + u["share_turn_left"].mean()
    return f"{u['share_forward'].mean():.0%} / {turn:.0%} / {u['share_backward'].mean():.0%}"


def _rho(x: pd.Series, y: pd.Series) -> float:
    """Spearman's rank correlation (NaN when either side is constant)."""
    from scipy import stats

    if x.nunique() < 2 or y.nunique() < 2:
        return float("nan")
    return float(stats.spearmanr(x, y).statistic)


def trend_table(hist: pd.DataFrame) -> pd.DataFrame:
    """Per seed: the best's area and collisions at the first and last row, and their rank correlation."""
    rows = []
    for seed, h in hist.groupby("seed"):
        first, last = h.iloc[0], h.iloc[-1]
        rho_a = _rho(h["generation_equivalent"], h["best_area_covered"])
        rho_c = _rho(h["generation_equivalent"], h["best_collisions"])
        rows.append(
            {
                "seed": seed,
                "area_first": first["best_area_covered"],
                "area_last": last["best_area_covered"],
                "collisions_first": first["best_collisions"],
                "collisions_last": last["best_collisions"],
                "spearman_area": rho_a,
                "spearman_collisions": rho_c,
                "collisions_per_100_cells_first": 100 * first["best_collisions"] / first["best_area_covered"],
                "collisions_per_100_cells_last": 100 * last["best_collisions"] / last["best_area_covered"],
            }
        )
    return pd.DataFrame(rows)


def write_trend(
    records: Sequence[RunRecord], out: Path, title: str, fmt: str = "png"
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The runs' best area and collisions per generation equivalent over the seeds (``exploration.csv``,
    ``exploration.<fmt>`` titled ``title``) and each seed's first and last value (``trend.csv``);
    returns the long history and the trend."""
    hist = long_history(records)
    agg = spread(hist, ["best_area_covered", "best_collisions"], ["generation_equivalent"])
    agg.to_csv(out / "exploration.csv", index=False)
    exploration_figure(agg, out / "exploration.png", title, fmt=fmt)
    trend = trend_table(hist)
    trend.to_csv(out / "trend.csv", index=False)
    return hist, trend


def main(argv: Sequence[str] | None = None) -> int:
    """Run the study; returns 0."""
    ap = study_parser(__doc__, OUT, RUNS, PAPER_RUN, "seeds 0..N-1", "run directories (shared with study a)")
    ap.add_argument(
        "--eval-runs", type=EPISODES, default=None, help="unseen episodes per best (default 2 x budget's)"
    )
    args = parse_study_args(ap, argv)
    out: Path = args.out
    t0 = time.perf_counter()

    records = study_runs(
        [ARM],
        args.budget,
        range(args.seeds),
        args.runs,
        backend=args.backend,
        workers=args.workers,
        progress=say,
    )
    hist, trend = write_trend(
        records,
        out,
        f"GP best on the paper's layout: mean of {args.seeds} seeds, band = min..max ({args.budget})",
        args.format,
    )
    eval_runs = args.eval_runs or 2 * BUDGETS[args.budget]["runs"]
    unseen = []
    for r in records:
        for row in best_on_unseen(r.controller, r.config, eval_runs, args.eval_seed):
            unseen.append({"source": f"seed_{r.seed}", **row})
    status = paper_run_status(args.paper_run)
    paper_cfg = None
    if status is not None and len(status["history"]):
        ph = status["history"].copy()
        ph["n"] = 1
        for c in ("best_area_covered", "best_collisions"):
            ph[f"{c}_mean"] = ph[c]
        exploration_figure(
            ph,
            out / "exploration_paper_run.png",
            f"GP best, paper budget, seed 0: {status['evaluations']:,} evaluations"
            + ("" if status["finished"] else " (not finished)"),
            fmt=args.format,
        )
        if status["controller"] is not None:
            from mkalpha_mj.evolve.controllers.run import load_config

            paper_cfg, _ = load_config(args.paper_run)
            for row in best_on_unseen(status["controller"], paper_cfg, eval_runs, args.eval_seed):
                unseen.append({"source": "paper_run", **row})
    frame = pd.DataFrame(unseen)
    frame.to_csv(out / "best_unseen.csv", index=False)
    text = _summary(records, hist, trend, frame, status, args, eval_runs, time.perf_counter() - t0)
    finish_study(
        out,
        "gp_exploration",
        text,
        argv,
        time.perf_counter() - t0,
        args.budget,
        args.seeds,
        collision_rule=collision_rule_of(*records, *([paper_cfg] if paper_cfg is not None else [])),
        eval_runs=eval_runs,
        eval_seed=args.eval_seed,
        claims=[c.to_json() for c in claims_of("gp_exploration")],
    )
    print(out)
    return 0


def _summary(
    records: Sequence[RunRecord],
    hist: pd.DataFrame,
    trend: pd.DataFrame,
    unseen: pd.DataFrame,
    status: dict | None,
    args: argparse.Namespace,
    eval_runs: int,
    seconds: float,
) -> str:
    cfg = records[0].config
    cell = cfg.scene.task.cell_m
    steps = cfg.steps
    lines = [
        "# Study: exploration and collisions over generations (paper §7, Fig. 3a)",
        "",
        f"`python studies/gp_exploration.py --budget {args.budget} --seeds {args.seeds}`: the GP runs "
        f"of the paper's GA layout `{cfg.scene.layout}` (seeds 0..{args.seeds - 1}, {cfg.evaluations:,} "
        f"evaluations of {cfg.runs} x {steps} decisions each), {seconds:.0f} s for the study itself.",
        "",
        "**The paper's claims (§7):** 'During the first few generations, while the robot explores "
        "the map, it keeps colliding with different obstacles in its path, but as time goes on the "
        "number of collisions becomes more and more infrequent even as a greater area of the map "
        "was explored' (Fig. 3a); 'The GP based individual shows a maximum area covered of 254 "
        "given a quota of 600 decision steps.'",
        "",
        "## The best's area and collisions per generation equivalent (`exploration.csv`)",
        "",
        f"![exploration](exploration.{args.format})",
        "",
        "The best is the best-so-far individual by fitness; its area and collisions are means over "
        f"its {cfg.runs} training episodes. Per seed, first and last generation equivalent "
        "(`trend.csv`):",
        "",
    ]
    rows = [
        [
            int(t["seed"]),
            f"{t['area_first']:.1f} -> {t['area_last']:.1f}",
            f"{t['collisions_first']:.1f} -> {t['collisions_last']:.1f}",
            f"{t['collisions_per_100_cells_first']:.2f} -> {t['collisions_per_100_cells_last']:.2f}",
            _signed(t["spearman_area"]),
            _signed(t["spearman_collisions"]),
        ]
        for _, t in trend.iterrows()
    ]
    lines += md_table(
        [
            "seed",
            "area (cells)",
            "collisions",
            "collisions per 100 cells",
            "Spearman(area, gen.)",
            "Spearman(collisions, gen.)",
        ],
        rows,
    )
    area_up = int((trend["area_last"] > trend["area_first"]).sum())
    coll_down = int((trend["collisions_last"] < trend["collisions_first"]).sum())
    rate_down = int((trend["collisions_per_100_cells_last"] < trend["collisions_per_100_cells_first"]).sum())
    n = len(trend)
    lines += [
        "",
        f"Area rose in {area_up} of {n} seeds; collisions fell in {coll_down} of {n}; collisions per "
        f"100 cells fell in {rate_down} of {n}.",
        "",
    ]
    if status is not None and len(status["history"]):
        h = status["history"]
        first, last = h.iloc[0], h.iloc[-1]
        lines += [
            "The paper-budget run (seed 0, "
            f"{status['evaluations']:,} evaluations{'' if status['finished'] else ', not finished'}):",
            "",
            f"![paper run](exploration_paper_run.{args.format})",
            "",
            f"area {first['best_area_covered']:.1f} -> {last['best_area_covered']:.1f} cells, collisions "
            f"{first['best_collisions']:.1f} -> {last['best_collisions']:.1f} from generation equivalent "
            f"{int(first['generation_equivalent'])} to {int(last['generation_equivalent'])}.",
            "",
        ]
    falls, rises = claims_of("gp_exploration")
    c_fall = evaluate_claim(falls, Path("."), trend)
    c_rise = evaluate_claim(rises, Path("."), trend)
    verdict = (
        f"is judged per seed (paired first vs last GE, symmetric interval rule): collisions fall "
        f"**{c_fall.verdict if c_fall else 'inconclusive'}**, area rises "
        f"**{c_rise.verdict if c_rise else 'inconclusive'}**; per cell explored the collisions fell in "
        f"{rate_down} of {n} seeds. Averaged over the seeds the "
        f"best's area went {trend['area_first'].mean():.1f} -> {trend['area_last'].mean():.1f} cells and its "
        f"collisions {trend['collisions_first'].mean():.2f} -> {trend['collisions_last'].mean():.2f} per "
        f"{steps}-decision episode"
    )
    lines += ["## Verdict", "", f"'Collisions become infrequent while more area is explored' {verdict}.", ""]
    lines += claim_lines(falls, c_fall) + claim_lines(rises, c_rise)
    lines += [
        f"## The best's area in {steps} decisions, beside the paper's {PAPER_AREA}",
        "",
        f"Units: our area is the number of distinct square cells of side `TaskConfig.cell_m` = "
        f"{cell * 100:g} cm that the robot's centre occupies at the end of a decision. One forward "
        f"or backward step is {cfg.scene.task.step_m * 100:g} cm, one cell, so the area can grow by at most "
        f"one cell per decision: at most {steps} cells ({steps * cell**2:.3f} m²) in {steps} decisions, "
        "and in-place turns add nothing (the paper's reason (2) for its 'small ratio'). If the "
        f"paper's 254 is in the same unit it is {PAPER_AREA} x ({cell:g} m)² = "
        f"{PAPER_AREA * cell**2:.4f} m², {PAPER_AREA / PAPER_DECISIONS:.0%} of its "
        f"{PAPER_DECISIONS} decisions producing a new cell. The paper states no unit, so that "
        "comparison assumes ours.",
        "",
        f"On {eval_runs} unseen maze episodes (`best_unseen.csv`, seeds `episode_seed("
        f"{args.eval_seed}, 'evaluate', 0, r)`):",
        "",
    ]
    rows = []
    for source, u in unseen.groupby("source", sort=False):
        train = None
        if source.startswith("seed_"):
            rec = next(r for r in records if f"seed_{r.seed}" == source)
            train = rec.final["best_area_covered"]
        elif status is not None:
            train = status["history"].iloc[-1]["best_area_covered"]
        rows.append(
            [
                source,
                f"{train:.1f}" if train is not None else "",
                pm(u["area_cells"].mean(), u["area_cells"].std()),
                f"{u['area_m2'].mean():.4f}",
                f"{u['area_cells'].max():.0f}",
                f"{u['area_cells'].mean() / steps:.0%}",
                pm(u["collisions"].mean(), u["collisions"].std(), 2),
                _shares(u),
            ]
        )
    rows.append(
        [
            "paper (§7)",
            "",
            f"{PAPER_AREA} (maximum)",
            f"{PAPER_AREA * cell**2:.4f} if 2 cm cells",
            str(PAPER_AREA),
            f"{PAPER_AREA / PAPER_DECISIONS:.0%}",
            "not given",
            "not given",
        ]
    )
    lines += md_table(
        [
            "best of",
            "area, training (cells)",
            "area, unseen (cells)",
            "area, unseen (m²)",
            "max over episodes",
            "new cell per decision",
            "collisions, unseen",
            "forward / turn / backward decisions",
        ],
        rows,
    )
    mean_area = unseen["area_cells"].mean()
    tops = unseen.groupby("source")["area_cells"].max()
    back = sorted(src for src, u in unseen.groupby("source") if u["share_backward"].mean() > 0.5)
    lines += [
        "",
        f"Our bests cover {mean_area:.0f} cells on average against the paper's {PAPER_AREA}: "
        + ("more" if mean_area > PAPER_AREA else "less")
        + " than the paper's number (assuming the same unit). Arena sizes differ too (ours: "
        f"{cfg.scene.arena_config.maze_rows} x {cfg.scene.arena_config.maze_cols} cells of "
        f"{cfg.scene.arena_config.maze_cell_m:g} m); the paper gives neither its maze nor its unit, "
        "so the comparison is of orders of magnitude only. The paper's 'maximum area covered' may be "
        f"a best episode rather than a mean: our bests' best episodes reach {tops.min():.0f} "
        f"to {tops.max():.0f} cells.",
        "",
        (
            f"{len(back)} of {unseen['source'].nunique()} bests ({', '.join(back)}) drive backwards most of "
            "the time: the paper's layout has a sensor at 168 deg, almost straight behind, and a backward "
            "step covers a cell just as a forward one does."
            if back
            else "Every best drives mostly forwards."
        ),
        "",
        "## Settings the paper leaves open (defaults used here)",
        "",
    ]
    lines += open_settings(cfg)
    lines += [
        "",
        "## Reproduce",
        "",
        "```",
        f"python studies/gp_layout_vs_uniform.py --budget {args.budget} --seeds {args.seeds}  # the runs",
        f"python studies/gp_exploration.py --budget {args.budget} --seeds {args.seeds}",
        "```",
        "",
    ]
    return "\n".join(lines)


if __name__ == "__main__":
    from studies.common.contract import run_study

    raise SystemExit(run_study("gp_exploration", main))
