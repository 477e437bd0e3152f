"""Study: the sensor-placement GA of paper §3 (Table 1), taken at its word (docs/decisions.md D7).

Writes under ``logs/ga_sensor_layout/`` (or ``--out``):

* ``default_weights/``: every variant at the paper budget (200,000 evaluations
  each) with the configured region weights (``mkalpha ga --budget paper``);
* ``paper_weights_<variant>/``: that variant again, with the weights nearest
  the configured ones under which the paper's genome ``101000010000010`` is
  optimal in expectation (computed, not guessed: see ``summary.md`` there);
* ``paper_weights.csv``: for those weights, how often a run's 100 random
  strings leave the paper's genome an exact optimum (``--draws`` draws);
* ``seeds.csv``: the GA against the exact optimum over ``--seeds`` seeds at
  the quick budget, with the evaluations it needed;
* ``mujoco.csv``: each best layout compiled into a MuJoCo scene (box arena),
  with the rangefinder angles read back from the model;
* ``summary.md``: the study's findings.

Run: ``python studies/ga_sensor_layout.py`` (about a minute on one core).
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # `python studies/X.py`: the repo beside it

from mkalpha_mj.analysis.stats import censored_median
from mkalpha_mj.evolve.sensors.ga import (
    SensorGAConfig,
    SensorGAResult,
    optimal_share,
    run_ga,
)
from mkalpha_mj.evolve.sensors.report import REGION_NAMES
from mkalpha_mj.util.safe_io import bounded_int
from mkalpha_mj.world.layout import PAPER_GENOME
from studies.common.contract import SEED, SEED_COUNT, add_out, claim_folder, study_arguments
from studies.common.options import add_figure_format, study_out
from studies.common.output import finish_study, say
from studies.registry import SPECS

OUT = Path("logs/ga_sensor_layout")
DRAWS = bounded_int(1, 100_000)


def _write_csv(path: Path, header: Sequence[str], rows: Sequence[Sequence[object]]) -> None:
    with path.open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(header)
        w.writerows(rows)


def _mujoco_rows(result: SensorGAResult) -> list[list[object]]:
    """Compile each best layout into a scene and read its rangefinder angles back."""
    from mkalpha_mj.mjcf import builder as mjcf
    from mkalpha_mj.world.arenas import build_arena

    arena = build_arena("box", 0)
    rows: list[list[object]] = []
    for v in result.variants:
        model, index = mjcf.build_model(v.layout, arena)
        angles = [
            round(math.degrees(math.atan2(model.site_pos[i][1], model.site_pos[i][0])) % 360.0, 6)
            for i in index.site_ids
        ]
        rows.append(
            [
                v.variant,
                v.genome,
                len(index.sensor_names),
                " ".join(f"{a:g}" for a in angles),
                all(abs(a - b) < 1e-6 for a, b in zip(angles, v.layout.angles_deg, strict=True)),
            ]
        )
    return rows


def main(argv: Sequence[str] | None = None) -> int:
    """Run the study; returns 0."""
    spec = SPECS["ga_sensor_layout"]
    ap = study_arguments("ga_sensor_layout.py", __doc__)
    add_out(ap, spec.out, spec.committed_budget)
    ap.add_argument("--seed", type=SEED, default=0, help="root seed")
    ap.add_argument(
        "--budget",
        default=spec.committed_budget,
        choices=["smoke", "quick", "paper"],
        help="GA size of the main run",
    )
    ap.add_argument(
        "--seeds", type=SEED_COUNT, default=10, help="how many seeds of the quick-budget sweep (0..N-1)"
    )
    ap.add_argument("--draws", type=DRAWS, default=200, help="string draws per weight set")
    add_figure_format(ap)
    args = ap.parse_args(argv)
    args.out = study_out(spec.out, spec.committed_budget, args.budget, args.out, args.seeds)
    claim_folder(args.out, spec.study)
    t0 = time.perf_counter()

    main_run = run_ga(
        SensorGAConfig.preset(args.budget),
        args.seed,
        args.out / "default_weights",
        progress=say,
        figure_format=args.format,
    )

    share_rows: list[list[object]] = []
    reruns = {}
    for v in main_run.variants:
        w = v.weights_for_paper
        if w.weights is None:
            share_rows.append([v.variant, "", "", "", "", "", "", w.reason])
            continue
        cfg = SensorGAConfig.preset(args.budget, region_weights=w.weights, variants=(v.variant,))
        rerun = run_ga(
            cfg, args.seed, args.out / f"paper_weights_{v.variant}", figure_format=args.format
        ).variants[0]
        reruns[v.variant] = rerun
        share = optimal_share(cfg, v.variant, PAPER_GENOME, draws=args.draws, seed=args.seed)
        share_rows.append(
            [
                v.variant,
                " ".join(f"{x:g}" for x in w.weights),
                w.n_tied,
                f"{share:.3f}",
                rerun.paper_optimal,
                rerun.genome,
                rerun.genome == PAPER_GENOME,
                "",
            ]
        )
    _write_csv(
        args.out / "paper_weights.csv",
        [
            "variant",
            "weights",
            "genomes_tied_in_expectation",
            "share_of_draws_optimal",
            "paper_genome_optimal_in_this_run",
            "ga_best_with_these_weights",
            "ga_best_is_paper_genome",
            "note",
        ],
        share_rows,
    )

    seed_rows: list[list[Any]] = []
    for s in range(args.seeds):
        for v in run_ga(SensorGAConfig.preset("quick"), s).variants:
            seed_rows.append(
                [
                    s,
                    v.variant,
                    v.genome,
                    repr(v.fitness),
                    repr(v.optimum.fitness),
                    v.reached_optimum,
                    v.evaluations_to_optimum,
                    PAPER_GENOME in v.optimum,
                ]
            )
    _write_csv(
        args.out / "seeds.csv",
        [
            "seed",
            "variant",
            "ga_best",
            "fitness",
            "exact_optimum",
            "reached_optimum",
            "evaluations_to_optimum",
            "paper_genome_optimal",
        ],
        seed_rows,
    )

    mujoco_rows = _mujoco_rows(main_run)
    _write_csv(
        args.out / "mujoco.csv",
        ["variant", "genome", "rangefinders", "angles_in_model_deg", "angles_match"],
        mujoco_rows,
    )

    text = _summary(main_run, share_rows, seed_rows, mujoco_rows, args, time.perf_counter() - t0)
    finish_study(
        args.out,
        "ga_sensor_layout",
        text,
        argv,
        time.perf_counter() - t0,
        args.budget,
        args.seeds,
        collision_rule=None,  # no episode: the GA's fitness is formula (1), the MuJoCo check compiles only
        seed=args.seed,
        draws=args.draws,
        primary_metric="the GA best's fitness (1) against the exact optimum found by enumeration",
    )
    print(args.out)
    return 0


def _summary(
    main_run: SensorGAResult,
    share_rows: list[list[object]],
    seed_rows: list[list[Any]],
    mujoco_rows: list[list[object]],
    args: argparse.Namespace,
    seconds: float,
) -> str:
    cfg = main_run.config
    lines = [
        "# Study: sensor-placement GA (paper §3, Table 1)",
        "",
        f"`python studies/ga_sensor_layout.py` (seed {args.seed}, budget `{args.budget}`), "
        f"{seconds:.0f} s in all. Per-run details, tables and figures are in each "
        "sub-directory's `summary.md`.",
        "",
        "## The GA as Table 1 gives it, with our stated weights (`default_weights/`)",
        "",
        f"Weights {', '.join(f'{w:g}' for w in cfg.region_weights)} (forward first, CCW; "
        "only the forward 0.7 is the paper's).",
        "",
        "| variant | GA best | angles (deg) | fitness | exact optimum | reached | paper "
        "genome optimal | seconds for the budget |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for v in main_run.variants:
        lines.append(
            f"| {v.variant} | `{v.genome}` | "
            f"{', '.join(f'{a:g}' for a in v.layout.angles_deg)} | {v.fitness:.4f} | "
            f"{v.optimum.fitness:.4f} | {'yes' if v.reached_optimum else 'no'} | "
            f"{'yes' if v.paper_optimal else 'no'} | {v.seconds:.2f} |"
        )
    lit = main_run.by_variant("literal") if "literal" in cfg.variants else None
    if lit is not None:
        lines += [
            "",
            f"The literal formula (1) picks **{lit.layout.n_sensors} sensor"
            f"{'s' * (lit.layout.n_sensors != 1)}** (`{lit.genome}`): dividing by the "
            "number of sensors rewards using fewer.",
        ]
    lines += [
        "",
        "## Which weights make the paper's genome optimal (`paper_weights_*/`)",
        "",
        "| variant | weights needed | genomes tied (expectation) | share of string draws "
        "where it is optimal | optimal in this run's draw | GA best with these weights |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for r in share_rows:
        if r[1] == "":
            lines.append(f"| {r[0]} | none ({r[7]}) | | | | |")
        else:
            lines.append(f"| {r[0]} | {r[1]} | {r[2]} | {r[3]} | {'yes' if r[4] else 'no'} | `{r[5]}` |")
    lines += [
        "",
        "Weights nearest ours (least total change, forward held at 0.7) under which "
        "the paper's genome is optimal in expectation, and what that change amounts to:",
        "",
    ]
    for v in main_run.variants:
        w = v.weights_for_paper
        if w.weights is None:
            continue
        parts = []
        for region, (old, new) in w.changed.items():
            same = [
                REGION_NAMES[q]
                for q in range(len(w.weights))
                if q != region and abs(w.weights[q] - new) < 1e-9
            ]
            parts.append(
                f"{REGION_NAMES[region]} {old:g} -> {new:g}" + (f" (= {', '.join(same)})" if same else "")
            )
        lines.append(f"- {v.variant}: {'; '.join(parts) or 'no change'}.")
    lines += [
        "",
        "Where the genome is optimal only as a tie, a run's random strings break the "
        "tie by chance: the share column says how often in its favour.",
    ]
    reached = sum(1 for r in seed_rows if r[5] is True)
    needed = [int(r[6]) for r in seed_rows if r[6] is not None]
    # the median is over every run, a run that never reached the optimum counted as infinitely late
    med = censored_median([float(r[6]) if r[6] is not None else float("nan") for r in seed_rows])
    max_text = f"{max(needed):,}" if needed else "n/a"
    med_text = "n/a" if med is None else "not reached by half" if math.isinf(med) else f"{med:,g}"
    lines += [
        "",
        "## Does the GA reach the optimum? (`seeds.csv`)",
        "",
        f"{reached} of {len(seed_rows)} runs ({args.seeds} seeds x {len(cfg.variants)} "
        f"variants, quick budget) end at the exact optimum; the best first tied it after at "
        f"most {max_text} evaluations in the runs that did (median "
        f"over all runs, not-reached counted as infinite: {med_text}; logged every 100), "
        f"against a budget of {cfg.evaluations:,} per run at `{args.budget}` and a search "
        f"space of {main_run.variants[0].optimum.n_enumerated:,} genomes.",
        "",
        "## Handed to MuJoCo (`mujoco.csv`)",
        "",
    ]
    ok = all(r[4] is True for r in mujoco_rows)
    lines.append(
        f"Each best layout compiles into a box-arena scene; the rangefinder angles read back "
        f"from the model {'match' if ok else 'do NOT all match'} the layouts' angles "
        f"({', '.join(f'{r[0]}: {r[2]}' for r in mujoco_rows)} rangefinders). "
        "`mkalpha mjcf --layout <genome> -o scene.xml` writes the same scene."
    )
    lines.append("")
    return "\n".join(lines)


if __name__ == "__main__":
    from studies.common.contract import run_study

    raise SystemExit(run_study("ga_sensor_layout", main))
