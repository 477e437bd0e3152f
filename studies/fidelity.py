"""Study: the planar fidelity against the wheeled reference, on the same episodes (docs/decisions.md D5.2).

The ``planar`` fidelity (:mod:`mkalpha_mj.mjcf.planar`) is about three times
cheaper than the ``wheeled`` model. Before any study evolves in it, this study
measures how far its results are from the wheeled model's:

* controllers: for each of the three studied layouts (the paper's GA layout,
  uniform, our GA's), random command tables, always-forward, the hand-written
  reactive rule and every committed GP, NN and on-line best of that layout;
* every arena (maze, box, complex), the same episode seeds in both fidelities
  (purpose ``fidelity``: same starts, noise draws and obstacle paths);
* a **retest**: the wheeled model again on a second set of episode seeds, so
  that the wheeled-against-wheeled agreement (how well two independent
  estimates of the same controller agree) gives the ceiling that any model can
  reach with this many episodes.

Per arena and metric (area, collisions, fitness: the mean over a controller's
episodes) it reports the mean absolute and relative difference, the mean bias
(planar minus wheeled), Spearman's rank correlation over controllers and the
overlap of the top 10 by fitness; the same for the retest.

Writes under ``logs/fidelity/`` (``--budget paper``, the committed one; other
budgets go to ``logs/fidelity/budget_<b>/``): ``controllers.csv`` (one row per
controller, arena, fidelity and seed set), ``agreement.csv``, ``timing.csv``,
``fidelity.png``, ``config.json`` and ``summary.md`` (the figure and the summary from
:mod:`studies.fidelity_summary`). Each (arena, fidelity,
seed set) is written to ``parts/`` as it finishes, and a rerun reuses the
finished parts, so a killed run resumes where it stopped.

Run: ``python studies/fidelity.py`` (about 40 minutes on 2 cores), or
``--budget smoke`` (seconds).
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from scipy.stats import spearmanr

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # `python studies/X.py`: the repo beside it

from mkalpha_mj.controllers.files import load_controller
from mkalpha_mj.controllers.reference import reference_tables
from mkalpha_mj.evaluate.evaluator import Evaluator
from mkalpha_mj.mjcf.planar_calibration import calibrated
from mkalpha_mj.world.config import PlanarConfig, Scene, TaskConfig
from mkalpha_mj.world.seeding import episode_seeds
from studies.common.contract import SEED, add_backend, add_out, claim_folder, study_arguments
from studies.common.options import add_figure_format, study_out
from studies.common.output import finish_study
from studies.common.runs import ARMS
from studies.fidelity_summary import ARENAS, METRICS, figure, summary
from studies.registry import SPECS

OUT = Path("logs/fidelity")
LOGS = Path("logs")
SETS = {"A": 0, "B": 1}  # episode seed sets: A for both fidelities, B the wheeled retest
BUDGETS: dict[str, dict[str, Any]] = {
    "smoke": {"random": {"paper_ga": 4, "uniform": 2, "our_ga": 2}, "episodes": 2, "decisions": 40},
    "quick": {"random": {"paper_ga": 30, "uniform": 10, "our_ga": 10}, "episodes": 4, "decisions": 600},
    "paper": {"random": {"paper_ga": 90, "uniform": 45, "our_ga": 45}, "episodes": 10, "decisions": 600},
}
TOP = 10
SWEEP_TIMESTEPS = (0.0625, 0.125)
"""Planar timesteps tried beside the default (maze only), each with its own calibrated scales."""


def controllers(budget: str, logs: Path = LOGS) -> pd.DataFrame:
    """The controllers compared: ``arm, name, source, table`` (table as a digit string)."""
    rows = []
    for arm, layout in ARMS.items():
        refs = reference_tables(layout, seed=11, random_tables=BUDGETS[budget]["random"][arm])
        rows.append(
            {"arm": arm, "name": "always_forward", "source": "reference", "table": refs["always_forward"][0]}
        )
        rows.append(
            {"arm": arm, "name": "hand_reactive", "source": "reference", "table": refs["hand_reactive"][0]}
        )
        for i, t in enumerate(refs["random_table"]):
            rows.append({"arm": arm, "name": f"random_{i}", "source": "random", "table": t})
        if budget == "smoke":
            continue
        spec = Scene(layout=layout).layout
        for path in sorted(logs.rglob("best_controller.json")):
            rel = path.relative_to(logs)
            if "budget_" in str(rel) or rel.parts[0] in ("demo", "fidelity"):
                continue
            c = load_controller(path)
            if c.layout.spec == spec:
                rows.append({"arm": arm, "name": str(rel.parent), "source": c.kind, "table": c.table})
    frame = pd.DataFrame(rows)
    frame["table"] = frame["table"].map(lambda t: "".join(str(int(c)) for c in t))
    return frame.drop_duplicates(subset=["arm", "table"]).reset_index(drop=True)


def _task(cfg: dict[str, Any]) -> TaskConfig:
    """The task of every episode the study scores: the library's default, at the budget's decisions."""
    return TaskConfig(decisions=cfg["decisions"])


def _part(
    ctl: pd.DataFrame,
    arena: str,
    fidelity: str,
    seed_set: str,
    cfg: dict[str, Any],
    args: argparse.Namespace,
    planar: PlanarConfig | None = None,
) -> pd.DataFrame:
    """Mean metrics of every controller in one arena, fidelity and seed set (plus its wall time)."""
    task = _task(cfg)
    planar = planar or PlanarConfig()
    seeds = episode_seeds(args.seed, "fidelity", SETS[seed_set], cfg["episodes"])
    frames = []
    start = time.perf_counter()
    episodes = 0
    for arm, group in ctl.groupby("arm", sort=False):
        scene = Scene(layout=ARMS[str(arm)], arena=arena, task=task, fidelity=fidelity, planar=planar)
        tables = [tuple(int(c) for c in t) for t in group["table"]]
        with Evaluator(scene, backend=args.backend, workers=args.workers, cache=False) as ev:
            rows = ev.episodes(tables, seeds)
        episodes += len(tables) * len(seeds)
        for (_, c), eps in zip(group.iterrows(), rows, strict=True):
            frames.append(
                {
                    "arm": arm,
                    "name": c["name"],
                    "source": c["source"],
                    "table": c["table"],
                    "arena": arena,
                    "fidelity": fidelity,
                    "seed_set": seed_set,
                    **{m: float(np.mean([getattr(e, m) for e in eps])) for m in METRICS},
                    "failed": int(sum(e.failed for e in eps)),
                }
            )
    out = pd.DataFrame(frames)
    out.attrs["wall_s"] = time.perf_counter() - start
    out.attrs["episodes"] = episodes
    return out


def agreement(frame: pd.DataFrame) -> pd.DataFrame:
    """Per arena and metric: planar against wheeled (same seeds), and the wheeled retest."""
    key = ["arm", "table", "arena"]
    w = frame[(frame.fidelity == "wheeled") & (frame.seed_set == "A")].set_index(key)
    rows = []
    pairs = {
        "planar_vs_wheeled": frame[(frame.fidelity == "planar") & (frame.seed_set == "A")].set_index(key),
        "wheeled_retest": frame[(frame.fidelity == "wheeled") & (frame.seed_set == "B")].set_index(key),
    }
    for comparison, other in pairs.items():
        joined = w.merge(other, left_index=True, right_index=True, suffixes=("", "_o"))
        for arena, g in joined.groupby(level="arena"):
            for m in METRICS:
                a, b = g[m].to_numpy(), g[f"{m}_o"].to_numpy()
                scale = float(np.mean(np.abs(a))) or 1.0
                rho = spearmanr(a, b).statistic if len(a) > 2 and np.std(a) > 0 and np.std(b) > 0 else np.nan
                top = len(set(np.argsort(-a)[:TOP]) & set(np.argsort(-b)[:TOP])) if m == "fitness" else np.nan
                rows.append(
                    {
                        "comparison": comparison,
                        "arena": arena,
                        "metric": m,
                        "controllers": len(a),
                        "wheeled_mean": float(np.mean(a)),
                        "other_mean": float(np.mean(b)),
                        "bias": float(np.mean(b - a)),
                        "mean_abs_diff": float(np.mean(np.abs(b - a))),
                        "relative_diff": float(np.mean(np.abs(b - a))) / scale,
                        "spearman": float(rho),
                        "top10_overlap": top,
                    }
                )
    return pd.DataFrame(rows)


def _sweep(
    ctl: pd.DataFrame, frame: pd.DataFrame, cfg: dict[str, Any], args: argparse.Namespace, parts: Path
) -> pd.DataFrame:
    """The planar timestep sweep in the maze: each timestep calibrated by the chain rule, run on
    seed set A, compared with wheeled; the default's row comes from the main parts."""
    w = frame[(frame.arena == "maze") & (frame.fidelity == "wheeled") & (frame.seed_set == "A")]
    rows = []
    base = PlanarConfig()
    for dt in (base.timestep_s, *SWEEP_TIMESTEPS):
        if dt == base.timestep_s:
            p = frame[(frame.arena == "maze") & (frame.fidelity == "planar") & (frame.seed_set == "A")]
            planar = base
            t = pd.read_csv(parts / "maze_planar_A.timing.csv")
        else:
            planar = calibrated(replace(base, timestep_s=dt))
            path, tpath = parts / f"maze_planar_dt{dt:g}_A.csv", parts / f"maze_planar_dt{dt:g}_A.timing.csv"
            if path.is_file() and tpath.is_file():
                p, t = pd.read_csv(path, dtype={"table": str}), pd.read_csv(tpath)
            else:
                print(f"fidelity: maze planar dt {dt:g} seeds A", file=sys.stderr)
                p = _part(ctl, "maze", "planar", "A", cfg, args, planar)
                t = pd.DataFrame([{"episodes": p.attrs["episodes"], "wall_s": p.attrs["wall_s"]}])
                p.to_csv(path, index=False, float_format="%.6g")
                t.to_csv(tpath, index=False, float_format="%.6g")
        m = w.merge(p, on=["arm", "table"], suffixes=("_w", "_p"))
        rows.append(
            {
                "timestep_s": dt,
                "substeps": round(0.25 / dt),
                "step_scale": planar.step_scale,
                "turn_scale": planar.turn_scale,
                "spearman_fitness": float(spearmanr(m.fitness_w, m.fitness_p).statistic),
                "area_planar": float(m.area_cells_p.mean()),
                "area_wheeled": float(m.area_cells_w.mean()),
                "collisions_planar": float(m.collisions_p.mean()),
                "collisions_wheeled": float(m.collisions_w.mean()),
                "failed_episodes": int(m.failed_p.sum()),
                "episodes_per_s": float(t["episodes"].sum() / t["wall_s"].sum()),
            }
        )
    return pd.DataFrame(rows)


def main(argv: Sequence[str] | None = None) -> int:
    spec = SPECS["fidelity"]
    ap = study_arguments("fidelity.py", __doc__)
    ap.add_argument("--budget", default=spec.committed_budget, choices=list(BUDGETS), help="study size")
    add_out(ap, spec.out, spec.committed_budget)
    ap.add_argument("--seed", type=SEED, default=0, help="root seed of the episodes")
    ap.add_argument("--arenas", nargs="+", default=list(ARENAS), choices=ARENAS, help="arenas")
    add_backend(ap)
    ap.add_argument("--logs", type=Path, default=LOGS, help="where the committed bests are read from")
    add_figure_format(ap)
    args = ap.parse_args(argv)
    args.out = study_out(spec.out, spec.committed_budget, args.budget, args.out)
    claim_folder(args.out, spec.study)
    parts = args.out / "parts"
    parts.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    cfg = {**BUDGETS[args.budget], "backend": args.backend, "workers": args.workers}
    ctl = controllers(args.budget, args.logs)
    frames, timing = [], []
    for arena in args.arenas:
        for fidelity, seed_set in (("wheeled", "A"), ("planar", "A"), ("wheeled", "B")):
            path = parts / f"{arena}_{fidelity}_{seed_set}.csv"
            tpath = parts / f"{arena}_{fidelity}_{seed_set}.timing.csv"
            if path.is_file() and tpath.is_file():
                part, tpart = pd.read_csv(path, dtype={"table": str}), pd.read_csv(tpath)
            else:
                print(
                    f"fidelity: {arena} {fidelity} seeds {seed_set} ({len(ctl)} controllers)", file=sys.stderr
                )
                part = _part(ctl, arena, fidelity, seed_set, cfg, args)
                tpart = pd.DataFrame(
                    [
                        {
                            "arena": arena,
                            "fidelity": fidelity,
                            "seed_set": seed_set,
                            "episodes": part.attrs["episodes"],
                            "wall_s": part.attrs["wall_s"],
                        }
                    ]
                )
                part.to_csv(path, index=False, float_format="%.6g")
                tpart.to_csv(tpath, index=False, float_format="%.6g")
            frames.append(part)
            timing.append(tpart)
    frame = pd.concat(frames, ignore_index=True)
    tim = pd.concat(timing, ignore_index=True)
    sweep = _sweep(ctl, frame, cfg, args, parts) if "maze" in args.arenas else pd.DataFrame()
    agree = agreement(frame)
    frame.to_csv(args.out / "controllers.csv", index=False, float_format="%.6g")
    agree.to_csv(args.out / "agreement.csv", index=False, float_format="%.6g")
    tim.to_csv(args.out / "timing.csv", index=False, float_format="%.6g")
    sweep.to_csv(args.out / "timestep_sweep.csv", index=False, float_format="%.6g")
    figure(frame, args.out, args.format)
    wall = time.perf_counter() - t0
    finish_study(
        args.out,
        "fidelity",
        summary(agree, tim, ctl, cfg, sweep),
        argv,
        wall,
        args.budget,
        1,
        collision_rule=_task(cfg).collision_rule,
        episodes=cfg["episodes"],
        decisions=cfg["decisions"],
        controllers=len(ctl),
        arenas=list(args.arenas),
        backend=args.backend,
        fidelities={"reference": "wheeled", "candidate": "planar"},
        planar=asdict(PlanarConfig()),
        primary_metric="Spearman rank correlation of controller mean fitness, planar vs wheeled, maze",
    )
    print(args.out / "summary.md")
    return 0


if __name__ == "__main__":
    from studies.common.contract import run_study

    raise SystemExit(run_study("fidelity", main))
