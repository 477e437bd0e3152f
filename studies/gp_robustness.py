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
``summary.md`` (the figure and the summary from :mod:`studies.gp_robustness_summary`).

Run: ``python studies/gp_robustness.py --budget quick --seeds 3`` (reuses the runs).
"""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # `python studies/X.py`: the repo beside it

from mkalpha_mj.controllers.files import Controller
from mkalpha_mj.controllers.reference import reference_tables
from mkalpha_mj.evaluate import rollout
from mkalpha_mj.evolve.controllers.config import BUDGETS, EvolutionConfig
from mkalpha_mj.evolve.controllers.run import load_config
from mkalpha_mj.world.config import ArenaConfig
from studies.claims import claims_of
from studies.common.contract import EPISODES
from studies.common.options import parse_study_args, study_parser
from studies.common.output import collision_rule_of, finish_study, say
from studies.common.runs import ARMS, RunRecord, paper_run_status, study_runs
from studies.gp_robustness_summary import figure, summary

OUT = Path("logs/gp_robustness")
RUNS = Path("logs/gp_layout_vs_uniform/runs")
PAPER_RUN = Path("logs/gp_paper_run")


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


def controllers_to_test(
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


def evaluate_scenarios(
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


def aggregate(episodes: pd.DataFrame) -> pd.DataFrame:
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
    tests = controllers_to_test(records, paper, args.arms, args.eval_seed)
    episodes = evaluate_scenarios(
        tests, cases, config, runs, budget["steps"], args.eval_seed, args.backend, args.workers, say
    )
    episodes.to_csv(out / "episodes.csv", index=False)
    agg = aggregate(episodes)
    agg.to_csv(out / "robustness.csv", index=False)
    fig_arm = "paper_ga" if "paper_ga" in args.arms else args.arms[0]
    figure(agg, fig_arm, cases, out, args.format)
    text = summary(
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
        collision_rule=collision_rule_of(config, *records),  # config: the scenarios' scenes
        episodes=runs,
        eval_seed=args.eval_seed,
        scenarios=[c.name for c in cases],
        claims=[c.to_json() for c in claims_of("gp_robustness")],
    )
    print(out)
    return 0


if __name__ == "__main__":
    from studies.common.contract import run_study

    raise SystemExit(run_study("gp_robustness", main))
