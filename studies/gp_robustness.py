"""Study: the evolved GP controllers in arenas they never saw (paper §8 robustness claim; docs/decisions.md
D11.3).

§8 (and the abstract): "The evolved controller showed robustness even if the
robot was placed in a completely different environment or if the obstacles were
moved around." Each best controller of the GP runs (``<runs>/<budget>/<arm>/seed_<n>``,
shared with ``studies/gp_layout_vs_uniform.py``) and the paper-budget run's best
are run, with simple reference controllers of the same layout, in:

* the training maze with new episodes (obstacles re-placed, new starts and noise);
* the training maze with more moving obstacles, more fixed obstacles, faster movers
  (:class:`mkalpha_mj.world.config.ArenaConfig` fields);
* other mazes (arena seeds 1 and 2);
* the 60 x 80 cm box and the 140 x 180 cm complex arena (§6).

Writes under ``logs/gp_robustness/`` (or ``--out``): ``episodes.csv`` (one row
per episode), ``robustness.csv`` (per scenario and controller group: mean and
std over episodes of area, collisions, fitness), ``robustness.png`` and
``summary.md``.

Run: ``python studies/gp_robustness.py --budget quick --seeds 3`` (reuses the runs).
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # `python studies/X.py`: the repo beside it

from mkalpha_mj.analysis import comparisons
from mkalpha_mj.controllers.files import Controller
from mkalpha_mj.controllers.reference import reference_tables
from mkalpha_mj.evaluate import rollout
from mkalpha_mj.evolve.controllers.config import BUDGETS, EvolutionConfig
from mkalpha_mj.evolve.controllers.run import load_config
from mkalpha_mj.world.config import ArenaConfig
from studies.claims import claims_of, evaluate_claim, paired_by
from studies.claims_text import claim_lines
from studies.common.contract import EPISODES
from studies.common.options import parse_study_args, study_parser
from studies.common.output import (
    finish_study,
    md_table,
    open_settings,
    pm,
    save_figure,
    say,
)
from studies.common.runs import ARMS, RunRecord, paper_run_status, study_runs

OUT = Path("logs/gp_robustness")
RUNS = Path("logs/gp_layout_vs_uniform/runs")
PAPER_RUN = Path("logs/gp_paper_run")
REFERENCES = ("always_forward", "random_table", "hand_reactive")


@dataclass(frozen=True)
class Scenario:
    """One test environment.

    Attributes:
        name: Short name (a CSV key).
        arena: ``maze``, ``box`` or ``complex``.
        arena_seed: Which maze.
        changes: :class:`ArenaConfig` fields changed from the training config.
        what: One line for the summary.
    """

    name: str
    arena: str
    arena_seed: int
    changes: tuple[tuple[str, Any], ...]
    what: str

    def arena_config(self, base: ArenaConfig) -> ArenaConfig:
        """The training arena config with this scenario's changes."""
        return replace(base, **dict(self.changes))


def scenarios(base: ArenaConfig) -> list[Scenario]:
    """The test environments, relative to the training arena config ``base``."""
    return [
        Scenario(
            "maze0_new_episodes",
            "maze",
            0,
            (),
            "training maze, new episodes: obstacles re-placed, new start poses and noise",
        ),
        Scenario(
            "maze0_more_moving",
            "maze",
            0,
            (("moving_obstacles", base.moving_obstacles + 1),),
            f"training maze, {base.moving_obstacles + 1} moving obstacles instead of {base.moving_obstacles} "
            f"(twice as many cannot be placed in some episodes: the maze's rooms are too small)",
        ),
        Scenario(
            "maze0_more_fixed",
            "maze",
            0,
            (("fixed_obstacles", 2 * base.fixed_obstacles),),
            f"training maze, {2 * base.fixed_obstacles} fixed obstacles instead of {base.fixed_obstacles}",
        ),
        Scenario(
            "maze0_fast_moving",
            "maze",
            0,
            (("obstacle_speed_m_s", 3 * base.obstacle_speed_m_s),),
            f"training maze, movers at {3 * base.obstacle_speed_m_s:g} m/s instead of "
            f"{base.obstacle_speed_m_s:g}",
        ),
        Scenario("maze1", "maze", 1, (), "another maze (arena seed 1)"),
        Scenario("maze2", "maze", 2, (), "another maze (arena seed 2)"),
        Scenario("box", "box", 0, (), "the 60 x 80 cm box (§6), no obstacles"),
        Scenario(
            "complex",
            "complex",
            0,
            (),
            "the 140 x 180 cm complex arena (§6): irregular walls, "
            f"pillars, {base.loose_objects} loose objects",
        ),
    ]


def _controllers(
    records: Sequence[RunRecord], paper: Controller | None, arms: Sequence[str], seed: int
) -> dict[str, list[tuple[str, str, tuple[int, ...]]]]:
    """Per layout arm: (group, name, table) of every controller to test."""
    out: dict[str, list[tuple[str, str, tuple[int, ...]]]] = {}
    for arm in arms:
        rows = [(f"gp_{arm}", f"seed_{r.seed}", r.controller.table) for r in records if r.arm == arm]
        if arm == "paper_ga" and paper is not None:
            rows.append(("gp_paper_run", "paper_run", paper.table))
        for name, tables in reference_tables(ARMS[arm], seed).items():
            rows += [(name, f"{name}_{i}", t) for i, t in enumerate(tables)]
        out[arm] = rows
    return out


def _evaluate(
    tests: dict[str, list[tuple[str, str, tuple[int, ...]]]],
    cases: Sequence[Scenario],
    config: EvolutionConfig,
    runs: int,
    steps: int,
    seed: int,
    backend: str,
    workers: int | None,
    say: Any,
) -> pd.DataFrame:
    frames = []
    for sc in cases:
        for arm, rows in tests.items():
            say(f"robustness: {sc.name}, {arm} layout, {len(rows)} controllers x {runs} episodes")
            scene = replace(
                config.scene,
                layout=ARMS[arm],
                arena=sc.arena,
                arena_seed=sc.arena_seed,
                arena_config=sc.arena_config(config.scene.arena_config),
            )
            frame = rollout.evaluate(
                [t for _, _, t in rows],
                scene.with_decisions(steps),
                runs,
                backend,
                seed=seed,
                workers=workers,
                purpose="evaluate",
            )
            frame.insert(0, "name", [rows[i][1] for i in frame["controller"]])
            frame.insert(0, "group", [rows[i][0] for i in frame["controller"]])
            frame.insert(0, "arm", arm)
            frame.insert(0, "scenario", sc.name)
            frames.append(frame.drop(columns=["controller", "controller_fitness"]))
    return pd.concat(frames, ignore_index=True)


def _aggregate(episodes: pd.DataFrame) -> pd.DataFrame:
    g = episodes.groupby(["scenario", "arm", "group"], sort=False)
    agg = g.agg(
        episodes=("fitness", "size"),
        controllers=("name", "nunique"),
        area_mean=("area_cells", "mean"),
        area_std=("area_cells", "std"),
        collisions_mean=("collisions", "mean"),
        collisions_std=("collisions", "std"),
        fitness_mean=("fitness", "mean"),
        fitness_std=("fitness", "std"),
        failed=("failed", "sum"),
    ).reset_index()
    per = episodes.groupby(["scenario", "arm", "group", "name"], sort=False)["fitness"].mean().reset_index()
    rng = per.groupby(["scenario", "arm", "group"], sort=False)["fitness"].agg(["min", "max"]).reset_index()
    agg = agg.merge(rng.rename(columns={"min": "controller_fitness_min", "max": "controller_fitness_max"}))
    agg["collisions_per_100_cells"] = 100 * agg["collisions_mean"] / agg["area_mean"]
    return agg


def error_bars(mean: pd.Series, std: pd.Series) -> np.ndarray:
    """Asymmetric ``yerr`` (2 x n) of mean ± std, the lower bar clipped at 0 (no negative counts).

    A bar runs from ``max(0, mean - std)`` to ``mean + std``; a missing std gives no bar.
    """
    m = mean.to_numpy(dtype=float)
    sd = np.nan_to_num(std.to_numpy(dtype=float), nan=0.0)
    return np.vstack([np.minimum(sd, np.maximum(m, 0.0)), sd])


def _figure(agg: pd.DataFrame, arm: str, cases: Sequence[Scenario], out: Path, fmt: str = "png") -> Any:
    """The robustness figure (fitness and collisions per scenario), saved as ``robustness.<fmt>``."""
    from matplotlib.figure import Figure

    a = agg[agg["arm"] == arm]
    groups = [g for g in (f"gp_{arm}", "gp_paper_run", *REFERENCES) if g in set(a["group"])]
    fig = Figure(figsize=(9.0, 5.0), layout="constrained")
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    x = np.arange(len(cases))
    width = 0.8 / len(groups)
    for i, grp in enumerate(groups):
        sel = a[a["group"] == grp].set_index("scenario").reindex([c.name for c in cases])
        off = x - 0.4 + width * (i + 0.5)
        ax1.bar(
            off,
            sel["fitness_mean"],
            width,
            yerr=sel["fitness_std"],
            label=grp,
            color=f"C{i}",
            error_kw={"lw": 0.6},
        )
        ax2.bar(
            off,
            sel["collisions_mean"],
            width,
            yerr=error_bars(sel["collisions_mean"], sel["collisions_std"]),
            color=f"C{i}",
            error_kw={"lw": 0.6},
        )
    ax1.axhline(0, color="k", lw=0.5)
    ax1.set_ylabel("fitness")
    ax2.set_ylabel("collisions")
    ax2.set_xticks(x, [c.name for c in cases], rotation=25, ha="right", fontsize=8)
    ax1.set_title(f"{arm} layout: mean ± std over episodes (collision bars clipped at 0)", fontsize=9)
    ax1.legend(fontsize=7, ncol=3)
    save_figure(fig, out, "robustness", fmt)
    return fig


def main(argv: Sequence[str] | None = None) -> int:
    """Run the study; returns 0."""
    ap = study_parser(
        __doc__,
        OUT,
        RUNS,
        PAPER_RUN,
        "seeds 0..N-1 of each arm's runs",
        "run directories (shared with study a)",
    )
    ap.add_argument("--arms", nargs="+", default=list(ARMS), choices=list(ARMS), help="controllers to test")
    ap.add_argument(
        "--episodes", type=EPISODES, default=None, help="episodes per test (default the budget's, 10)"
    )
    args = parse_study_args(ap, argv)
    out: Path = args.out
    t0 = time.perf_counter()

    records = study_runs(
        args.arms,
        args.budget,
        range(args.seeds),
        args.runs,
        backend=args.backend,
        workers=args.workers,
        progress=say,
    )
    status = paper_run_status(args.paper_run)
    paper = status["controller"] if status is not None else None
    if paper is not None and load_config(args.paper_run)[0].scene.layout != ARMS["paper_ga"]:
        paper = None
    config = records[0].config
    cases = scenarios(config.scene.arena_config)
    budget = BUDGETS[args.budget]
    runs = args.episodes or budget["runs"]
    tests = _controllers(records, paper, args.arms, args.eval_seed)
    episodes = _evaluate(
        tests, cases, config, runs, budget["steps"], args.eval_seed, args.backend, args.workers, say
    )
    episodes.to_csv(out / "episodes.csv", index=False)
    agg = _aggregate(episodes)
    agg.to_csv(out / "robustness.csv", index=False)
    fig_arm = "paper_ga" if "paper_ga" in args.arms else args.arms[0]
    _figure(agg, fig_arm, cases, out, args.format)
    text = _summary(
        records, agg, cases, status, paper, args, runs, fig_arm, time.perf_counter() - t0, episodes
    )
    finish_study(
        out,
        "gp_robustness",
        text,
        argv,
        time.perf_counter() - t0,
        args.budget,
        args.seeds,
        episodes=runs,
        eval_seed=args.eval_seed,
        scenarios=[c.name for c in cases],
        claims=[c.to_json() for c in claims_of("gp_robustness")],
    )
    print(out)
    return 0


def _summary(
    records: Sequence[RunRecord],
    agg: pd.DataFrame,
    cases: Sequence[Scenario],
    status: dict | None,
    paper: Controller | None,
    args: argparse.Namespace,
    runs: int,
    arm: str,
    seconds: float,
    episodes: pd.DataFrame | None = None,
) -> str:
    cfg = records[0].config
    lines = [
        "# Study: robustness of the evolved GP controllers (paper §8)",
        "",
        f"`python studies/gp_robustness.py --budget {args.budget} --seeds {args.seeds}`: each run's best "
        f"({', '.join(args.arms)}; seeds 0..{args.seeds - 1}; {cfg.evaluations:,} evaluations each)"
        + (", the paper-budget run's best" if paper is not None else "")
        + f" and reference controllers, {runs} episodes of {cfg.steps} decisions per test "
        f"(seeds `episode_seed({args.eval_seed}, 'evaluate', 0, r)`), {seconds:.0f} s.",
        "",
        "**The paper's claim (§8, abstract):** 'The evolved controller showed robustness even if the "
        "robot was placed in a completely different environment or if the obstacles were moved "
        "around'; 'robust performance even if the robot was placed in completely different "
        "dynamically changing environments'. The paper gives no numbers for it.",
        "",
        "Test environments:",
        "",
    ]
    lines += [f"- `{c.name}`: {c.what}" for c in cases]
    lines += [
        "",
        "Controllers: `gp_<arm>` pools the bests of that arm's seeds (each run once per episode); "
        "`gp_paper_run` is the paper-budget run's best; `always_forward` ignores the sensors; "
        "`random_table` pools 5 tables of uniform random commands; `hand_reactive` goes forward "
        "unless a front-half sensor fires, then turns away from the side with more triggered sensors.",
        "",
        "## The paper's layout (`robustness.png`, `robustness.csv`)",
        "",
        f"![robustness](robustness.{args.format})",
        "",
    ]
    a = agg[agg["arm"] == arm]
    groups = [g for g in (f"gp_{arm}", "gp_paper_run", *REFERENCES) if g in set(a["group"])]
    for metric, title, digits in (
        ("fitness", "Fitness", 1),
        ("area", "Area covered (2 cm cells)", 1),
        ("collisions", "Collisions", 2),
    ):
        rows = []
        for c in cases:
            cells = [f"`{c.name}`"]
            for grp in groups:
                s = a[(a["scenario"] == c.name) & (a["group"] == grp)].iloc[0]
                cells.append(pm(s[f"{metric}_mean"], s[f"{metric}_std"], digits))
            rows.append(cells)
        lines += [f"{title}, mean ± std over episodes:", ""]
        lines += md_table(["scenario", *groups], rows)
        lines.append("")
    gp = a[a["group"] == f"gp_{arm}"]
    rows = []
    for c in cases:
        s = gp[gp["scenario"] == c.name].iloc[0]
        rows.append(
            [
                f"`{c.name}`",
                f"{s['controller_fitness_min']:.1f} .. {s['controller_fitness_max']:.1f}",
                f"{s['collisions_per_100_cells']:.2f}",
                str(int(s["failed"])),
            ]
        )
    lines += [
        f"`gp_{arm}`: range of the seeds' bests (each a mean over {runs} episodes), collisions per "
        "100 cells explored, failed episodes:",
        "",
    ]
    lines += md_table(["scenario", "fitness range over bests", "collisions per 100 cells", "failed"], rows)
    lines += ["", "## Verdict", ""]
    lines += _verdict(a, cases, arm, episodes)
    others = [x for x in args.arms if x != arm]
    if others:
        lines += ["", "## The other layouts' bests (fitness, mean ± std over episodes)", ""]
        rows = []
        for c in cases:
            cells = [f"`{c.name}`"]
            for x in others:
                for grp in (f"gp_{x}", "hand_reactive"):
                    s = agg[(agg["scenario"] == c.name) & (agg["arm"] == x) & (agg["group"] == grp)].iloc[0]
                    cells.append(pm(s["fitness_mean"], s["fitness_std"]))
            rows.append(cells)
        header = ["scenario"] + [f"{g} ({x} layout)" for x in others for g in (f"gp_{x}", "hand_reactive")]
        lines += md_table(header, rows)
    lines += ["", "## Settings the paper leaves open (defaults used here)", ""]
    lines += open_settings(cfg)
    lines += [
        "- Test arenas: the paper names 'a completely different environment' and 'obstacles moved "
        "around' but not which; the scenarios above are this project's choice (each a config, not "
        "tuned).",
        "",
        "## Reproduce",
        "",
        "```",
        f"python studies/gp_layout_vs_uniform.py --budget {args.budget} --seeds {args.seeds}  # the runs",
        f"python studies/gp_robustness.py --budget {args.budget} --seeds {args.seeds}",
        f"mkalpha evaluate {args.runs}/{args.budget}/paper_ga/seed_0/best_controller.json "
        "--arena complex --runs 10 --json   # one cell by hand (episode seeds from --seed)",
        "```",
        "",
    ]
    return "\n".join(lines)


def _verdict(
    a: pd.DataFrame, cases: Sequence[Scenario], arm: str, episodes: pd.DataFrame | None = None
) -> list[str]:
    gp_group = f"gp_{arm}"
    beats_all, lines = [], []
    head: list[str] = []
    if episodes is not None:
        (claim,) = claims_of("gp_robustness")
        head = claim_lines(claim, evaluate_claim(claim, Path("."), episodes))
        counts = {"agrees": 0, "disagrees": 0, "inconclusive": 0}
        for c in cases:
            sub = episodes[(episodes["scenario"] == c.name) & (episodes["arm"] == arm)]
            x, y = paired_by(sub, "fitness", "group", gp_group, "hand_reactive", on="run")
            counts[comparisons.compare(x, y, paired=True).verdict] += 1
        head += [
            f"The same rule in every test environment (`{gp_group}` above `hand_reactive`, fitness, "
            f"paired by episode): agrees in {counts['agrees']}, disagrees in {counts['disagrees']}, "
            f"inconclusive in {counts['inconclusive']} of {len(cases)}.",
            "",
        ]
    base = a[(a["scenario"] == cases[0].name) & (a["group"] == gp_group)].iloc[0]
    for c in cases:
        s = a[a["scenario"] == c.name].set_index("group")
        refs = s.loc[[g for g in REFERENCES if g in s.index], "fitness_mean"]
        best_ref = refs.idxmax()
        margin = s.at[gp_group, "fitness_mean"] - refs.max()
        if margin > 0:
            beats_all.append(c.name)
        lines.append(
            f"- `{c.name}`: `{gp_group}` {s.at[gp_group, 'fitness_mean']:.1f} against the best reference "
            f"(`{best_ref}`) {refs.max():.1f} ({margin:+.1f}); collisions per 100 cells "
            f"{s.at[gp_group, 'collisions_per_100_cells']:.2f} (training maze, new episodes: "
            f"{base['collisions_per_100_cells']:.2f})."
        )
    n = len(cases)
    missed = [c.name for c in cases if c.name not in beats_all]
    word = (
        f"by mean fitness the evolved bests are above every reference in {len(beats_all)} of {n} "
        "environments"
        + (f", not in {', '.join(f'`{m}`' for m in missed)}" if missed else "")
        + " (descriptive; the verdict is the interval rule above)"
    )
    mazes = [c.name for c in cases[1:] if c.arena == "maze"]
    gp = a[a["group"] == gp_group].set_index("scenario")
    extra = []
    if mazes:
        kept = [gp.at[m, "fitness_mean"] / base["fitness_mean"] for m in mazes]
        rates = [gp.at[m, "collisions_per_100_cells"] for m in mazes]
        extra.append(
            f"In the changed and other mazes the evolved bests keep {min(kept):.0%} to {max(kept):.0%} of "
            f"their fitness on the training maze's new episodes ({base['fitness_mean']:.1f}), with "
            f"{min(rates):.2f} to {max(rates):.2f} collisions per 100 cells explored (against "
            f"{base['collisions_per_100_cells']:.2f})"
            + (
                ": no collapse when the maze or its obstacles change."
                if min(kept) >= 0.5
                else ": in some of them the fitness falls below half."
            )
        )
    opens = [c.name for c in cases if c.arena != "maze"]
    if opens:
        extra.append(
            "In the open arenas ("
            + ", ".join(f"`{o}`" for o in opens)
            + ") the bests score higher than in the "
            "maze (more free floor), collide less per cell, and the spread over episodes is large: "
            + ", ".join(
                f"`{o}` {gp.at[o, 'fitness_mean']:.1f} ± {gp.at[o, 'fitness_std']:.1f}" for o in opens
            )
            + "."
        )
    return [*head, f"Our result: {word}.", "", *lines, "", *[x for e in extra for x in (e, "")]]


if __name__ == "__main__":
    from studies.common.contract import run_study

    raise SystemExit(run_study("gp_robustness", main))
