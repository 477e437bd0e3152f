"""Study: the offline GP against on-line evolution in the Nordin-Banzhaf style (paper §6, §7;
docs/decisions.md D10).

The paper tested its offline GP's best on the robot in the complex arena for 60
minutes, counted collisions per minute, and set them beside Nordin and
Banzhaf's on-line curve (their Fig. 7). Here both live in the same MuJoCo
``complex`` arena (140 x 180 cm), per seed from the same start pose with the
same noise draws (:func:`mkalpha_mj.evolve.online.life.life_seed`):

* ``offline``: the best GP controller of ``mkalpha evolve gp`` (by default
  the paper layout's runs of ``studies/conclusive.py``: budget ``scale``, 200
  generation equivalents, trained in the maze on 600-decision episodes in the
  planar fidelity; ``--runs``/``--budget``/``--fidelity``/``--arm`` choose
  others, run there if missing), driving unchanged for the whole life;
* ``online``: ``mkalpha online`` with its defaults: the population evolves
  while it drives;
* ``online_best``: the on-line run's final best, driving unchanged for a
  second life (the "converged control strategy", §7);
* ``always_forward`` and ``hand_reactive``: two simple tables for scale
  (:func:`mkalpha_mj.controllers.reference.reference_tables`);
* sensitivity variants of the on-line method, whose numbers the sources do
  not confirm: ``online_slice25`` (slices of 25 decisions), ``online_pop50``
  (population 50).

Writes under ``logs/offline_vs_online/`` (or ``--out``): each life's
``collisions_per_minute.csv`` (``<method>/seed_<s>/``; on-line runs with all
their ``mkalpha online`` files), ``minutes.csv`` (all lives, long form),
``lives.csv`` (one row per life: minutes until the collision rate stays below
each threshold, rates, cost), ``collisions_per_minute.png`` and ``summary.md``. Those rows, the figure
and the summary: :mod:`studies.offline_vs_online_summary`.

Run: ``python studies/offline_vs_online.py`` (a few minutes on 2 cores once
the offline runs exist).
"""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # `python studies/X.py`: the repo beside it

from mkalpha_mj.controllers.reference import reference_tables
from mkalpha_mj.evolve.controllers.config import EvolutionConfig
from mkalpha_mj.evolve.online.config import OnlineConfig
from mkalpha_mj.evolve.online.evolution import run_online
from mkalpha_mj.evolve.online.life import LifeResult, fixed_life
from mkalpha_mj.util.safe_io import bounded_int
from studies.claims import claims_of
from studies.common.contract import (
    BACKENDS,
    add_out,
    add_seeds,
    check_owner,
    claim_folder,
    seeds_of,
    study_arguments,
)
from studies.common.options import add_figure_format, study_out
from studies.common.output import collision_rule_of, finish_study, say
from studies.common.runs import ensure_run, run_dir
from studies.offline_vs_online_summary import SETTLE_MIN_LEFT, WINDOW, figure, life_row, summary
from studies.registry import SPECS

OUT = Path("logs/offline_vs_online")
RUNS = Path("logs/conclusive/runs")
"""The offline GP runs it reads at its committed folder (the conclusive study's)."""
MINUTES = bounded_int(1, 24 * 60)
VARIANTS: dict[str, dict[str, Any]] = {
    "online": {},
    "online_slice25": {"slice_decisions": 25},
    "online_pop50": {"population": 50},
}


def main(argv: Sequence[str] | None = None) -> int:
    """Live every life of the study, then write the tables, figure and summary; returns 0."""
    spec = SPECS["offline_vs_online"]
    ap = study_arguments("offline_vs_online.py", __doc__)
    add_out(ap, spec.out, spec.committed_budget)
    add_seeds(ap, 10)
    ap.add_argument("--minutes", type=MINUTES, default=60, help="simulated minutes of each on-line life")
    ap.add_argument(
        "--runs",
        type=Path,
        default=None,
        help=f"offline GP runs (default {RUNS} at the committed output folder, else OUT/runs)",
    )
    ap.add_argument(
        "--budget",
        default=spec.committed_budget,
        choices=["smoke", "quick", "scale", "paper"],
        help="size of missing offline runs",
    )
    ap.add_argument(
        "--fidelity",
        default="planar",
        choices=["wheeled", "planar"],
        help="fidelity the offline GP trained in (the lives are always wheeled dm-control episodes)",
    )
    ap.add_argument(
        "--arm",
        default="gp_paper_ga",
        help="the offline runs' folder name under <runs>/<budget>/ (gp_paper_ga for studies/conclusive.py)",
    )
    ap.add_argument("--backend", default="process", choices=BACKENDS, help="backend of missing offline runs")
    add_figure_format(ap)
    args = ap.parse_args(argv)
    args.seeds = seeds_of(args)
    label = args.budget if args.minutes == 60 else f"{args.budget}_{args.minutes}min"
    args.out = study_out(spec.out, spec.committed_budget, args.budget, args.out, len(args.seeds), label=label)
    check_owner(args.out, spec.key)
    if args.runs is None:
        args.runs = RUNS if args.out.resolve() == spec.out.resolve() else args.out / "runs"
    args.label = label
    claim_folder(args.out, spec.key)
    t0 = time.perf_counter()
    base = OnlineConfig(minutes=args.minutes)

    lives: list[dict[str, Any]] = []
    frames: list[pd.DataFrame] = []
    used: list[Any] = [base]  # what every episode ran with: the lives' configs, the offline runs

    def keep(method: str, seed: int, life: LifeResult, extra: dict[str, Any]) -> None:
        d = args.out / method / f"seed_{seed}"
        d.mkdir(parents=True, exist_ok=True)
        if not (d / "collisions_per_minute.csv").is_file() or method not in VARIANTS:
            life.minutes.to_csv(d / "collisions_per_minute.csv", index=False, float_format="%.6g")
        f = life.minutes.copy()
        f.insert(0, "seed", seed)
        f.insert(0, "method", method)
        frames.append(f)
        lives.append(life_row(method, seed, life, extra))

    for seed in args.seeds:
        say(f"offline_vs_online: seed {seed}")
        out = run_dir(args.runs, args.budget, args.arm, seed)
        config = EvolutionConfig.preset("gp", args.budget, fidelity=args.fidelity)
        rec = ensure_run("gp", config, seed, out, backend=args.backend)
        used.append(rec)
        ctl = rec.controller
        h = rec.history
        per_minute = base.decisions_per_minute
        steps = rec.config.steps
        keep(
            "offline",
            seed,
            fixed_life(ctl.table, base, seed),
            {
                "controller": ctl.expr,
                "training_wall_s": rec.wall_s,
                "training_robot_minutes": 0.0,
                "training_sim_minutes": (h["count_episodes"].sum() - h["count_cache_hits"].sum())
                * steps
                / per_minute,
                "training_nominal_minutes": h["count_episodes"].sum() * steps / per_minute,
            },
        )
        refs = reference_tables(base.scene.layout, seed)
        for name in ("always_forward", "hand_reactive"):
            table = refs[name][0]
            keep(name, seed, fixed_life(table, base, seed), {"controller": "".join(map(str, table))})
        for method, overrides in VARIANTS.items():
            cfg = replace(base, **overrides)
            used.append(cfg)
            res = run_online(cfg, seed, args.out / method / f"seed_{seed}")
            keep(
                method,
                seed,
                res,
                {
                    "controller": res.controller.expr if res.controller else "",
                    "training_wall_s": res.wall_s,
                    "training_robot_minutes": float(cfg.minutes),
                    "training_sim_minutes": float(cfg.minutes),
                    "tournaments": res.tournaments,
                },
            )
            if method == "online" and res.controller is not None:
                keep(
                    "online_best",
                    seed,
                    fixed_life(res.controller.table, base, seed),
                    {"controller": res.controller.expr},
                )
    minutes = pd.concat(frames, ignore_index=True)
    minutes.to_csv(args.out / "minutes.csv", index=False, float_format="%.6g")
    table = pd.DataFrame(lives)
    table.to_csv(args.out / "lives.csv", index=False, float_format="%.6g")
    figure(minutes, args.out, args.format)
    cfg_text = json.dumps(base.to_json(), sort_keys=True)
    text = summary(minutes, table, base, args, time.perf_counter() - t0, cfg_text, list(VARIANTS))
    finish_study(
        args.out,
        "offline_vs_online",
        text,
        argv,
        time.perf_counter() - t0,
        args.budget,
        len(args.seeds),
        run_label=args.label,
        collision_rule=collision_rule_of(*used),
        seed_list=list(args.seeds),
        minutes=args.minutes,
        offline_fidelity=args.fidelity,
        settle_window_min=WINDOW,
        settle_min_left_min=SETTLE_MIN_LEFT,
        claims=[c.to_json() for c in claims_of("offline_vs_online")],
    )
    print(args.out)
    return 0


if __name__ == "__main__":
    from studies.common.contract import run_study

    raise SystemExit(run_study("offline_vs_online", main))
