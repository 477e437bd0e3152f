"""Study: the conclusive runs of docs/decisions.md D12 (paper §4, §5, §6 at 10 seeds and scale).

The layout claim (paper §6, experiment 1: the GA's layout against the uniform
one, and against our sensor GA's best) and the GP-against-NN claim (§5) at the
size a reviewer asks for: 10 seeds per arm at 200 generation equivalents (the
``scale`` budget, 10,000 evaluations), and 3 seeds per arm at the paper's 1000
(Table 3's 50,000 evaluations). Every run evolves in the validated planar
fidelity (``logs/fidelity/``) with the paper's search and training protocol
(Table 3, 10 fixed episodes); final bests are tested on unseen episodes in the
planar fidelity and re-scored in the wheeled one. ``--fidelity wheeled`` runs
the same plan evolving in the wheeled reference model (runs in
``logs/conclusive/runs_wheeled``, analysis in ``logs/conclusive/wheeled_evolved``):
there the primary metric is wheeled test fitness and the planar one is the
re-score. The evolution fidelity is the one parameter: every table, claim and
text below takes it.

Arms: ``gp_paper_ga``, ``gp_uniform``, ``gp_our_ga`` (GP on each layout of
:data:`studies.common.runs.ARMS`) and ``nn_paper_ga`` (the GA-evolved
network on the paper's layout); ``gp_paper_ga_strong`` and ``gp_uniform_strong``
(our stronger search, docs/decisions.md D12.4) and ``gp_paper_ga_resampled`` (our
``resampled`` training protocol, item 2). Seeds pair across arms: seed ``s``
gives every paper-protocol arm the same training episodes, and every arm the
same unseen test episodes.

Runs live under ``<runs>/<budget>/<arm>/seed_<n>/`` (default
``logs/conclusive/runs``), are reused when finished with the same config,
resumed from their checkpoint when interrupted, and run now otherwise, in
seed-major order so that a partial set stays balanced across arms.

Run: ``python studies/conclusive.py --phase runs`` (the runs only, resumable),
then ``python studies/conclusive.py`` (the analysis; runs what is missing).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # `python studies/X.py`: the repo beside it

from mkalpha_mj.evaluate.unseen import HELD_OUT_EPISODES, HELD_OUT_MAZES
from mkalpha_mj.util.safe_io import bounded_int
from mkalpha_mj.world.seeding import held_out_arena_seeds
from studies.common.contract import SEED, add_backend, add_out, check_owner, claim_folder, study_arguments
from studies.common.options import add_figure_format, study_out
from studies.common.output import (
    collision_rule_of,
    say,
    write_study_config,
)
from studies.conclusive_ceiling import ceiling_climbs, ceiling_methods, ceiling_table
from studies.conclusive_comparisons import (
    cell_sizes,
    claim_json,
    comparison_row,
    comparisons,
    ga_alignment,
    study_claims,
    weight_sweep,
)
from studies.conclusive_held_out import (
    behaviour_frame,
    comparisons_held_out,
    comparisons_held_out_frame,
    held_out_frame,
    held_out_part,
)
from studies.conclusive_parts import rules_part
from studies.conclusive_plan import (
    CLIMB_BUDGET,
    COLLISION_WEIGHTS,
    CONCLUSIVE,
    FIDELITY,
    N_TEST,
    REGION_STARTS,
    RESCORE,
    Seeds,
    Variant,
    progress_lines,
    protocol_of,
    run_jobs,
    search_of,
    seed_list,
)
from studies.conclusive_summary import TITLE, figure, summary
from studies.conclusive_tables import final_frame, finished_seeds, pairs, rule_frame, test_frame
from studies.registry import SPECS


def HOURS(text: str) -> float:  # noqa: N802  (an argparse type, named as the bounded ones)
    """An ``argparse`` type: hours, a finite number from 0 (start no run: analyse the finished
    ones) to a year."""
    import math

    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and 0 <= value <= 24 * 366):
        raise argparse.ArgumentTypeError(f"{text[:40]} is not a number of hours in [0, 8784]")
    return value


def parser(variant: Variant, prog: str, doc: str | None) -> argparse.ArgumentParser:
    """The command line of ``variant`` (:data:`CONCLUSIVE` or a re-run of it, ``studies/rerun_blocked.py``):
    the same options, each study's defaults (evolution fidelity, arms, folders)."""
    ap = study_arguments(prog, doc)
    ap.add_argument(
        "--phase",
        choices=["runs", "all", "status"],
        default="all",
        help="runs only, runs and analysis, or status: what the plan has finished and what is left",
    )
    ap.add_argument("--budget", choices=["smoke", "full"], default="full", help="smoke: 2 seeds, smoke size")
    ap.add_argument("--runs", type=Path, default=None, help="where the runs live (default <out>/runs)")
    add_out(ap, variant.out, "full")
    ap.add_argument(
        "--test-episodes",
        type=bounded_int(2, 10_000),
        default=None,
        help=f"unseen episodes per best ({N_TEST})",
    )
    ap.add_argument("--eval-seed", type=SEED, default=0, help="root seed of the unseen episodes")
    if variant.extras:
        ap.add_argument(
            "--ceiling-seeds",
            type=bounded_int(0, 1000),
            default=None,
            help="seeds whose GP bests get a hill climb (default 3 for planar runs, 0 for wheeled ones)",
        )
    ap.add_argument(
        "--held-out-mazes",
        type=bounded_int(0, 1000),
        default=None,
        help=f"held-out mazes each best is also tested in, 0: none ({HELD_OUT_MAZES}; 2 at smoke)",
    )
    ap.add_argument(
        "--held-out-episodes",
        type=bounded_int(1, 10_000),
        default=None,
        help=f"test episodes per held-out maze ({HELD_OUT_EPISODES}; 2 at smoke)",
    )
    add_backend(ap)
    ap.add_argument(
        "--hours",
        type=HOURS,
        default=None,
        help="start no run after this many hours (0: none, analyse the finished runs)",
    )
    ap.add_argument(
        "--arms",
        nargs="+",
        choices=list(variant.arms),
        default=None,
        help="run only these arms' jobs (runners on disjoint arms can share the machine)",
    )
    ap.add_argument(
        "--seed-list",
        nargs="+",
        type=SEED,
        default=None,
        help="run only these seeds' jobs (runners on disjoint seeds of one arm can share the machine)",
    )
    other = RESCORE[variant.fidelity]
    ap.add_argument(
        "--fidelity",
        choices=["planar", "wheeled"],
        default=variant.fidelity,
        help="the fidelity the runs evolve in (the primary metric's); "
        f"{other} runs live in <out>/runs_{other} and their analysis in {variant.out / f'{other}_evolved'}",
    )
    add_figure_format(ap)
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    return run(CONCLUSIVE, parser(CONCLUSIVE, "conclusive.py", __doc__).parse_args(argv), argv)


def run(variant: Variant, args: argparse.Namespace, argv: Sequence[str] | None) -> int:
    """The study ``variant`` with the parsed ``args`` (:func:`parser`): its runs (``--phase runs``),
    its status (``--phase status``) or its runs and analysis."""
    name = variant.study
    if args.seed_list is not None and args.phase == "all":
        raise ValueError("--seed-list selects runs only; give it with --phase runs")
    if args.out is not None:
        check_owner(args.out, name)
    evolved = args.fidelity
    ceiling_seeds = getattr(args, "ceiling_seeds", None)
    if ceiling_seeds is None:
        ceiling_seeds = 3 if evolved == FIDELITY and variant.extras else 0
    t0 = time.perf_counter()
    smoke = args.budget == "smoke"
    plan_seeds = variant.smoke if smoke else variant.seeds
    budget = next(iter(plan_seeds))
    n_test = args.test_episodes or (4 if smoke else N_TEST)
    n_mazes = (2 if smoke else HELD_OUT_MAZES) if args.held_out_mazes is None else args.held_out_mazes
    n_maze_episodes = args.held_out_episodes or (2 if smoke else HELD_OUT_EPISODES)
    deadline = None if args.hours is None else time.time() + 3600 * args.hours
    workers = args.workers or os.cpu_count() or 1
    runs_name = "runs" if evolved == variant.fidelity else f"runs_{evolved}"
    home = variant.out if evolved == variant.fidelity else variant.out / f"{evolved}_evolved"
    default_runs = (args.out or (variant.out / "budget_smoke" if smoke else variant.out)) / runs_name
    runs = args.runs or default_runs
    jobs = [
        j
        for j in variant.plan(smoke)
        if (args.arms is None or j.arm in args.arms) and (args.seed_list is None or j.seed in args.seed_list)
    ]
    if args.phase == "status":
        reference = None if smoke else (variant.rates_from or {}).get(evolved)
        print(f"{name}: {runs}", *progress_lines(jobs, runs, evolved, reference), sep="\n")
        return 0
    records = run_jobs(
        jobs,
        runs,
        fidelity=args.fidelity,
        backend=args.backend,
        workers=args.workers,
        deadline=deadline,
        rule=variant.rule,
        name=name,
    )
    if args.phase == "runs":
        return 0
    seeds = {b: finished_seeds(records, b, variant.budget_arm_list(b)) for b in plan_seeds}
    primary = pairs(seeds[budget], "gp_paper_ga", "gp_uniform")
    if len(primary) < 2:
        raise SystemExit(
            f"{name}: error: fewer than 2 seeds with both layout arms finished at {budget}; run more"
        )
    out = study_out(home, SPECS[name].committed_budget, budget, args.out, len(primary))
    claim_folder(out, name)
    used = list(records)
    rule = collision_rule_of(*used)  # the rule every run evolved under (docs/collision-rule.md)
    settings: dict[str, Any] = {
        "finished_seeds": seeds,
        "planned_seeds": dict(plan_seeds) if name == "conclusive" else _seed_lists(plan_seeds),
        "fidelity": evolved,
        "rescored_in": RESCORE[evolved],
        "protocol": "paper",
        "search": "paper",
        "arm_settings": {
            arm: {"search": search_of(arm), "protocol": protocol_of(arm)}
            for arm in variant.arms
            if (search_of(arm), protocol_of(arm)) != ("paper", "paper")
        },
        "test_episodes": n_test,
        "eval_seed": args.eval_seed,
    }
    if variant.rescore_rules:
        settings["rescored_rules"] = list(variant.rescore_rules)
    settings["claims"] = [claim_json(c, evolved) for c in study_claims(None, name)]
    settings["collision_weights"] = list(COLLISION_WEIGHTS)
    if variant.extras:
        settings["region_starts_deg"] = list(REGION_STARTS)
    settings["held_out_mazes"] = n_mazes
    settings["held_out_episodes"] = n_maze_episodes
    settings["held_out_arena_seeds"] = list(held_out_arena_seeds(args.eval_seed, n_mazes))
    write_study_config(out, name, budget, len(primary), collision_rule=rule, **settings)
    climb_budget = "smoke" if smoke else CLIMB_BUDGET
    climbs = ceiling_climbs(
        used, primary[:ceiling_seeds], runs, budget, climb_budget, args.backend, args.workers
    )
    test = test_frame(used, climbs, out, n_test, args.eval_seed, workers)
    by_rule = {
        r: rule_frame(used, r, out, n_test, args.eval_seed, workers, evolved) for r in variant.rescore_rules
    }
    final = final_frame(used, test, evolved, by_rule)
    final.to_csv(out / "final.csv", index=False, float_format="%.6g")
    comps = {  # a claim short of pairs is skipped
        b: comparisons(final, b, evolved, name, variant.rescore_rules) for b in plan_seeds
    }
    pd.DataFrame(
        [
            {"budget": b, "claim": k, "metric": m, "role": role, **comparison_row(c)}
            for b, rows in comps.items()
            for k, m, role, c in rows
        ]
    ).to_csv(out / "comparisons.csv", index=False, float_format="%.6g")
    held = (
        held_out_frame(used, out, n_mazes, n_maze_episodes, args.eval_seed, args.backend, args.workers)
        if n_mazes
        else None
    )
    behaviour = behaviour_frame(used, held, out, n_test, args.eval_seed, args.backend, args.workers, final)
    held_comps = comparisons_held_out(behaviour, list(plan_seeds), name)
    comparisons_held_out_frame(held_comps).to_csv(
        out / "comparisons_held_out.csv", index=False
    )  # full precision
    held_lines = (
        held_out_part(behaviour, held_comps, held, n_mazes, n_maze_episodes, evolved)
        if held is not None
        else []
    )
    sweep = weight_sweep(test, budget, used[0].config.scene.task, evolved, name)
    sweep.to_csv(out / "collision_weight.csv", index=False, float_format="%.6g")
    cells = cell_sizes(final, budget)
    cells.to_csv(out / "cell_size.csv", index=False, float_format="%.6g")
    ceiling = ceiling_table(climbs, test, final, budget, evolved)
    methods = ceiling_methods(climbs, test, budget, evolved)
    ga = None
    if variant.extras:
        ceiling.to_csv(out / "ceiling.csv", index=False, float_format="%.6g")
        methods.to_csv(out / "ceiling_methods.csv", index=False, float_format="%.6g")
        ga = ga_alignment(0, "smoke" if smoke else "paper")
        ga.to_csv(out / "ga_alignment.csv", index=False)
    figure(final, sweep, budget, out, args.format, evolved, name)
    more = (
        variant.more(
            variant,
            runs,
            out,
            list(plan_seeds),
            fidelity=evolved,
            smoke=smoke,
            eval_seed=args.eval_seed,
            backend=args.backend,
            workers=args.workers,
            fmt=args.format,
            argv=argv,
            n_test=n_test,
        )
        if variant.more is not None
        else []
    )
    text = summary(
        out,
        final=final,
        test=test,
        comps=comps,
        sweep=sweep,
        cells=cells,
        ceiling=ceiling,
        methods=methods,
        ga=ga,
        seeds=seeds,
        plan_seeds=plan_seeds,
        budget=budget,
        config=used[0].config,
        argv=argv,
        seconds=time.perf_counter() - t0,
        evolved=evolved,
        behaviour=behaviour,
        held_out=held_lines,
        study=name,
        title=variant.title or TITLE,
        arms=variant.arms,
        rule=variant.rule,
        notes=variant.notes,
        rule_part=[
            line
            for other in variant.rescore_rules
            for line in rules_part(comps, final, list(plan_seeds), rule, other, evolved)
        ],
        more=more,
    )
    (out / "summary.md").write_text(text + "\n", encoding="utf-8")
    say(f"{name}: wrote {out / 'summary.md'}")
    return 0


def _seed_lists(plan_seeds: Mapping[str, Seeds]) -> dict[str, list[int]]:
    """Per budget the seeds planned, each named (a budget may have seeds of its own)."""
    return {b: seed_list(s) for b, s in plan_seeds.items()}


if __name__ == "__main__":
    from studies.common.contract import run_study

    raise SystemExit(run_study("conclusive", main))
