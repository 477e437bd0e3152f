"""Study: ground truth of layout x controller, and co-evolution against the sequential design
(docs/decisions.md D13).

The paper designs in two stages: the sensor GA picks the layout by formula (1)
(§3), then the GP evolves a controller for it (§4). This study measures that
choice against the whole design space of four sensors on 15 slots,
C(15, 4) = 1,365 layouts, in the planar fidelity (validated in ``logs/fidelity/``),
with the best layouts re-scored in the wheeled one:

1. **screen** every layout at one small, stated budget: the best table that
   ``screen_evals`` evaluations of the table optimiser find
   (:func:`mkalpha_mj.evolve.climb.search.hill_climb`: first-improvement hill
   climbing over one-entry changes from the hand-written reactive rule), on the
   training episodes of seed ``--seed`` (shared by every layout: common random
   numbers), evaluations counted as the GP counts them; its table scored on
   ``heldout_runs`` held-out episodes. Every layout's screened score is
   comparable with every other's: the landscape, its ranking and the slots'
   marginal effects are computed from it;
2. **refine** the top ``top_k`` layouts by screened *training* fitness, a
   random sample of ``sample`` others, and the paper's, uniform and each GA
   variant's layout, with ``refine_evals`` evaluations (a fresh climb from the
   hand rule and the screened table), scored on ``refine_heldout_runs``
   held-out episodes. Spearman's rho of screened against refined fitness on the
   random sample says how well screening ranks;
3. **confirm**: the ``confirm_top`` best refined layouts (by refined held-out
   fitness) and the named ones are scored on ``confirm_runs`` fresh episodes in
   the planar and the wheeled fidelity; the loss of the sequential design
   against the best layout is measured there, paired by episode, so choosing
   the best on the same episodes does not inflate it; the top ``wheeled_top``
   refined layouts are also re-scored in the wheeled fidelity on the
   refinement held-out set (rank agreement of the two models);
4. **formula (1)**: every layout's expected score under each sensor-GA variant
   (:mod:`mkalpha_mj.evolve.sensors.fitness`, the region weights' expectation),
   and Spearman's rho against the true fitness;
5. **compare** at equal evaluation budgets (``compare_evals`` per run,
   ``compare_seeds`` seeds, paired by seed): the sequential design (our sensor
   GA's ``fixed_count`` layout, then ``mkalpha evolve gp`` on it), co-evolution
   of the layout with a GP tree (``mkalpha evolve codesign --controller gp``)
   and with a command table (``--controller table``), and the ground truth
   (the best refined layout's table, found with the whole landscape's
   evaluations), every best scored on the refinement held-out set.

The episode sets and the work are in :mod:`studies.codesign.work`, the refinement sets and
``layouts.csv`` in :mod:`studies.codesign.layouts`, the equal-budget comparison in
:mod:`studies.codesign.comparison`, the figures and the summary in :mod:`studies.codesign.summary`,
the future-work variants' tables and sections in :mod:`studies.codesign.variants`.

Future-work variants of the paper (§8), as options:

* ``--robustness``: the confirmed layouts' tables across :data:`~studies.codesign.work.ROBUSTNESS`
  (sensor range and noise, floor friction, motor gain, decision jitter; wheeled fidelity):
  ``robustness.csv``;
* ``--analog``: analog sensors, a detection threshold per sensor
  (:data:`~studies.codesign.work.ANALOG_THRESHOLDS_M`) searched with the confirmed layouts'
  tables, against a digital control given the same evaluations: ``analog.csv``;
* ``--failures``: the top ``wheeled_top // 2`` refined layouts' tables (and the
  paper's and our GA's) with each sensor stuck at 0 and at 1 at every
  decision, noise included (the table looked up with that bit forced):
  ``failures.csv`` and which layouts degrade gracefully;
* ``--sensor-counts 1,2,3,4,5,6``: the layouts of each other count screened as the
  4-sensor ones (all 15 single sensors; a seeded sample of ``count_layouts`` of
  the 105 pairs, 455 triples, 3,003 quintuples and 5,005 sextuples; 20 each at ``full``):
  ``counts.csv``, what each extra sensor buys. 5 and 6 sensors are simulated
  only (:data:`~mkalpha_mj.world.layout.SIMULATED_MAX_SENSORS`): the robot and every
  run config carry 4;
* ``--motion``: evolved motion, step length and turn range as genes: the best
  refined layout's and the paper's tables climbed again at every point
  of a grid (:data:`~studies.codesign.work.MOTION_STEPS_M` x
  :data:`~studies.codesign.work.MOTION_TURNS_DEG`) in the wheeled fidelity (the
  planar one was calibrated at the 2 cm step and 10-20 degree turns only):
  ``motion.csv``; the grid is searched whole, the table by the climb at each point.

Outputs under ``logs/codesign/`` (or ``--out``): ``layouts.csv`` (one row per
layout: genome, angles, formula (1) per variant, screened and refined
fitness, ranks, area, collisions, wheeled re-score), ``compare.csv``,
``ranked.png`` (every layout ranked, the paper's, uniform and each GA
variant's best marked), ``slots_polar.png`` (each slot's marginal effect),
``screen_vs_refined.png``, ``summary.md`` and ``config.json``.

**Resumable.** Each layout's screening, refinement and scores are appended to a
JSON-lines journal under ``<out>/work/`` as soon as they are done (one line,
flushed and fsynced); a killed study continues at the first layout not in it,
and the comparison runs resume from their own checkpoints
(``<out>/work/runs/<arm>/seed_<n>``). ``work/`` is not committed.

**Budgets** (``--budget``; :data:`BUDGETS`): ``smoke`` (a handful of layouts
at toy sizes, a minute: tests), ``quick`` (60 layouts at full episode size) and
``full`` (all 1,365; the committed size). An earlier ``full`` design (100
screening evaluations of 10 episodes a layout, 1,000-evaluation refinements)
measured 112 s a layout and would have needed about 62 h on this 2-core
machine; the committed one screens at 11 evaluations of 5 episodes (about
3 s a layout) and states so. ``summary.md`` gives each phase's measured time.

Run: ``python studies/codesign_landscape.py --budget full`` (resumable: run it
again after an interruption).
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # `python studies/X.py`: the repo beside it

from mkalpha_mj.evolve.sensors.config import SensorGAConfig
from mkalpha_mj.evolve.sensors.ga import run_ga
from mkalpha_mj.util.safe_io import bounded_int
from mkalpha_mj.world.layout import PAPER_GENOME, SIMULATED_MAX_SENSORS
from studies.codesign.comparison import COMPARE_ARMS, compare_config, comparison
from studies.codesign.layouts import landscape_frame, refine_sets
from studies.codesign.summary import figures, summary
from studies.codesign.variants import (
    analog_frame,
    analog_md,
    count_frame,
    count_md,
    failure_frame,
    failure_md,
    motion_frame,
    motion_md,
    robust_frame,
    robust_md,
)
from studies.codesign.work import (
    ANALOG_THRESHOLDS_M,
    MOTION_STEPS_M,
    MOTION_TURNS_DEG,
    N_SENSORS,
    ROBUSTNESS,
    Journal,
    Landscape,
    chosen_layouts,
)
from studies.common.contract import SEED, add_backend, add_out, claim_folder, study_arguments
from studies.common.options import add_figure_format, study_out
from studies.common.output import collision_rule_of, say, write_study_config, write_summary
from studies.registry import SPECS

STUDY = "codesign_landscape"
OUT = Path("logs/codesign")
UNIFORM = "uniform"

BUDGETS: dict[str, dict[str, Any]] = {
    "smoke": {
        "layouts": 8,
        "screen_evals": 12,
        "refine_evals": 24,
        "top_k": 2,
        "sample": 3,
        "runs": 2,
        "steps": 30,
        "heldout_runs": 2,
        "refine_heldout_runs": 3,
        "confirm_runs": 3,
        "confirm_top": 2,
        "robust_runs": 2,
        "count_layouts": 8,
        "motion_evals": 6,
        "analog_rounds": 1,
        "analog_evals": 6,
        "wheeled_top": 2,
        "compare_seeds": 1,
        "compare_evals": 50,
        "compare_budget": "smoke",
        "ga_budget": "smoke",
    },
    "quick": {
        "layouts": 60,
        "screen_evals": 50,
        "refine_evals": 200,
        "top_k": 8,
        "sample": 8,
        "runs": 10,
        "steps": 600,
        "heldout_runs": 10,
        "refine_heldout_runs": 20,
        "confirm_runs": 20,
        "confirm_top": 3,
        "robust_runs": 10,
        "count_layouts": 30,
        "motion_evals": 20,
        "analog_rounds": 2,
        "analog_evals": 20,
        "wheeled_top": 5,
        "compare_seeds": 2,
        "compare_evals": 200,
        "compare_budget": "quick",
        "ga_budget": "paper",
    },
    "full": {
        "layouts": 1365,
        "screen_evals": 11,
        "refine_evals": 100,
        "top_k": 20,
        "sample": 20,
        "runs": 5,
        "steps": 600,
        "heldout_runs": 10,
        "refine_heldout_runs": 30,
        "confirm_runs": 50,
        "confirm_top": 5,
        "robust_runs": 20,
        "count_layouts": 20,
        "motion_evals": 20,
        "analog_rounds": 2,
        "analog_evals": 40,
        "wheeled_top": 20,
        "compare_seeds": 10,
        "compare_evals": 200,
        "compare_budget": "quick",
        "ga_budget": "paper",
    },
}
"""Study sizes. ``layouts``: how many of the 1,365 (a seeded sample always holding the
paper's and the GA variants' layouts, all of them at ``full``); ``*_evals``: evaluations
per climb or run; ``runs`` x ``steps``: a training evaluation; ``heldout_runs``,
``refine_heldout_runs``, ``confirm_runs``: the screening, refinement and confirmation
episode sets; ``confirm_top``: refined layouts confirmed besides the named ones; ``robust_runs``: episodes per
point of the robustness sweep; ``count_layouts``: layouts screened per other sensor count (all of
them where there are fewer); ``motion_evals``: the table climb at each point of the
evolved-motion grid; ``analog_rounds`` x (threshold pass + ``analog_evals``): the analog-sensor
variant's search;
``compare_budget``: the preset the comparison runs take their episode sizes from."""
RESULTS_BUDGET = {"smoke": "smoke", "quick": "quick", "full": "paper"}
"""The study budget as :func:`~studies.common.options.study_out` orders budgets
(``full`` is the committed one, ``logs/codesign/``)."""


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    ap = study_arguments("codesign_landscape.py", __doc__)
    ap.add_argument("--budget", choices=list(BUDGETS), default="quick", help="smoke, quick or full")
    ap.add_argument("--seed", type=SEED, default=0, help="root seed of the training episodes and climbs")
    ap.add_argument("--eval-seed", type=SEED, default=0, help="root seed of the held-out episodes")
    add_out(ap, OUT, "full")
    add_backend(ap)
    ap.add_argument(
        "--failures",
        action="store_true",
        help="future work: score the top layouts' tables with each sensor stuck at 0 and at 1",
    )
    ap.add_argument(
        "--motion",
        action="store_true",
        help="future work: step length and turn range as genes (a grid, the table climbed at each point)",
    )
    ap.add_argument(
        "--analog",
        action="store_true",
        help="future work: a detection threshold per sensor evolved with the table (confirmed layouts)",
    )
    ap.add_argument(
        "--robustness",
        action="store_true",
        help="score the confirmed layouts' tables across the robustness sweep (wheeled fidelity)",
    )
    ap.add_argument(
        "--sensor-counts",
        default="4",
        help="future work: comma-separated sensor counts within 1..8 to screen (4 is the landscape)",
    )
    add_figure_format(ap)
    args = ap.parse_args(argv)
    count = bounded_int(1, SIMULATED_MAX_SENSORS)
    try:
        args.counts = sorted({count(c) for c in args.sensor_counts.split(",")})
    except argparse.ArgumentTypeError:
        ap.error(
            f"--sensor-counts {args.sensor_counts[:40]!r} is not a comma-separated list of integers "
            f"within 1..{SIMULATED_MAX_SENSORS} (the scene's limit)"
        )
    size = BUDGETS[args.budget]
    spec = SPECS["codesign"]
    args.out = study_out(
        spec.out, spec.committed_budget, RESULTS_BUDGET[args.budget], args.out, size["compare_seeds"]
    )
    claim_folder(args.out, spec.study)
    return args


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(argv)
    size = BUDGETS[args.budget]
    t_start = time.perf_counter()
    out: Path = args.out
    work = out / "work"
    ga = run_ga(SensorGAConfig.preset(size["ga_budget"]), seed=args.seed)
    ga_best = {v.variant: v.genome for v in ga.variants}
    genomes = chosen_layouts(size["layouts"], [PAPER_GENOME, *ga_best.values()], args.seed)
    journal = Journal(work / "journal.jsonl")
    land = Landscape(args, size, journal)
    try:
        say(f"{STUDY}: screening {len(genomes)} layouts at {size['screen_evals']} evaluations each")
        for i, g in enumerate(genomes):
            e = land.climb("screen", g, size["screen_evals"])
            if i % 10 == 0 or i == len(genomes) - 1:
                say(f"  {i + 1}/{len(genomes)} {g}: train {e['train']:.1f}, held-out {e['heldout']:.1f}")
        top, sample = refine_sets(args, size, genomes, journal)
        special = [g for g in dict.fromkeys([PAPER_GENOME, *ga_best.values()]) if g in genomes]
        to_refine = list(dict.fromkeys([*top, *sample, *special]))
        say(f"{STUDY}: refining {len(to_refine)} layouts at {size['refine_evals']} evaluations each")
        for g in [*to_refine, UNIFORM]:
            s = land.climb("screen", g, size["screen_evals"])
            land.climb("refine", g, size["refine_evals"], [("screened", [int(c) for c in s["table"]])])
        uni = {
            "screen": journal.done[("screen", UNIFORM)]["heldout"],
            "refine": journal.done[("refine", UNIFORM)]["heldout"],
        }
        frame = landscape_frame(genomes, journal, top, sample)
        best = str(
            frame.sort_values(["refined_heldout", "genome"], ascending=[False, True]).iloc[0]["genome"]
        )
        by_refined = frame.dropna(subset=["refined_heldout"]).sort_values("refined_heldout", ascending=False)
        tables = dict(zip(by_refined["genome"], by_refined["refined_table"], strict=True))
        tables[UNIFORM] = journal.done[("refine", UNIFORM)]["table"]
        named = [*special, UNIFORM]
        say(f"{STUDY}: wheeled re-scores and confirmation episodes")
        for g in dict.fromkeys([*by_refined["genome"].head(size["wheeled_top"]), *named]):
            land.wheeled(g, tables[g])
        for g in dict.fromkeys([*by_refined["genome"].head(size["confirm_top"]), *named]):
            for fidelity in ("planar", "wheeled"):
                land.confirm(g, tables[g], fidelity)
        frame = landscape_frame(genomes, journal, top, sample)
        compare = comparison(args, size, land, ga_best["fixed_count"], work / "runs")
        failures = failure_frame(args, size, land, frame) if args.failures else None
        confirmed = list(dict.fromkeys([*by_refined["genome"].head(size["confirm_top"]), *named]))
        robust = robust_frame(land, confirmed, tables) if args.robustness else None
        moved = [best, *[g for g in (PAPER_GENOME,) if g in tables]]
        motion = motion_frame(land, list(dict.fromkeys(moved)), tables) if args.motion else None
        counts = count_frame(args, size, land, frame) if args.counts != [N_SENSORS] else None
        analog = analog_frame(land, confirmed, tables) if args.analog else None
    finally:
        land.close()
        journal.close()
    frame.to_csv(out / "layouts.csv", index=False, float_format="%.6g")
    compare.to_csv(out / "compare.csv", index=False, float_format="%.6g")
    by_genome: dict[str, list[str]] = {PAPER_GENOME: ["paper's GA layout"]}
    for v, g in ga_best.items():
        if g.count("1") == N_SENSORS:
            by_genome.setdefault(g, []).append(f"GA best, {v}")
    by_genome.setdefault(best, []).append("best refined")
    marks = {" = ".join(labels): g for g, labels in by_genome.items()}  # one mark per layout
    figures(frame, marks, float(uni["screen"]), out, args.format)
    seconds = time.perf_counter() - t_start
    write_study_config(
        out,
        STUDY,
        RESULTS_BUDGET[args.budget],
        size["compare_seeds"],
        # the landscape's episodes (every scene of land) and the comparison's runs
        collision_rule=collision_rule_of(
            land.task, *(compare_config(arm, size, ga_best["fixed_count"]) for arm in COMPARE_ARMS)
        ),
        study_budget=args.budget,
        sizes=size,
        seed=args.seed,
        eval_seed=args.eval_seed,
        fidelity="planar",
        rescore_fidelity="wheeled",
        primary_metric="held-out fitness (cells - 10 x collisions), confirmation episodes for losses",
        ga_best=ga_best,
        failures=bool(args.failures),
        robustness={k: list(v) for k, v in ROBUSTNESS.items()} if args.robustness else None,
        motion={"step_m": list(MOTION_STEPS_M), "turn_deg": [list(t) for t in MOTION_TURNS_DEG]}
        if args.motion
        else None,
        sensor_counts=args.counts,
        analog_thresholds_m=list(ANALOG_THRESHOLDS_M) if args.analog else None,
        compare_arms=COMPARE_ARMS,
    )
    text = summary(args, size, frame, compare, ga_best, uni, journal, best)
    if failures is not None:
        failures.to_csv(out / "failures.csv", index=False, float_format="%.6g")
        text += failure_md(failures)
    if motion is not None:
        motion.to_csv(out / "motion.csv", index=False, float_format="%.6g")
        text += motion_md(size, motion, best)
    if robust is not None:
        robust.to_csv(out / "robustness.csv", index=False, float_format="%.6g")
        text += robust_md(size, robust, best)
    if counts is not None:
        counts.to_csv(out / "counts.csv", index=False, float_format="%.6g")
        text += count_md(counts)
    if analog is not None:
        analog.drop(columns=["planar_episodes", "wheeled_episodes"]).to_csv(
            out / "analog.csv", index=False, float_format="%.6g"
        )
        text += analog_md(size, analog, best)
    write_summary(out, STUDY, text, argv, seconds)
    say(f"{STUDY}: wrote {out / 'summary.md'}")
    return 0


if __name__ == "__main__":
    from studies.common.contract import run_study

    raise SystemExit(run_study("codesign_landscape", main))
