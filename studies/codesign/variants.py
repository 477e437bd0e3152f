"""The co-design study's future-work variants (docs/decisions.md D13.3 and D13.4): their tables and sections.

Each variant of :mod:`studies.codesign_landscape` has a ``*_frame`` that runs it
through the :class:`~studies.codesign.work.Landscape` (journalled) and returns its
CSV table, and a ``*_md`` that writes its section of ``summary.md``:

* ``failure``: one sensor stuck at 0 or 1 after evolution;
* ``robust``: the robustness sweep (:data:`~studies.codesign.work.ROBUSTNESS`);
* ``motion``: step length and turn range as genes;
* ``count``: 1 to 6 sensors;
* ``analog``: a detection threshold per sensor evolved with the table.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence
from typing import Any

import pandas as pd

from mkalpha_mj.analysis.comparisons import compare
from mkalpha_mj.world.layout import PAPER_GENOME
from studies.codesign.work import (
    ANALOG_THRESHOLDS_M,
    DIGITAL_THRESHOLD_M,
    MOTION_STEPS_M,
    MOTION_TURNS_DEG,
    N_SENSORS,
    N_SLOTS,
    ROBUSTNESS,
    Landscape,
    chosen_layouts,
)
from studies.common.output import md_table
from studies.common.runs import ARMS

ARM_OUR_GA = ARMS["our_ga"]


def failure_frame(
    args: argparse.Namespace, size: dict[str, Any], land: Landscape, frame: pd.DataFrame
) -> pd.DataFrame:
    """``failures.csv``: the top refined layouts (and the paper's and our GA's) with one sensor stuck."""
    refined = frame.dropna(subset=["refined_heldout"])
    chosen = refined.sort_values("refined_heldout", ascending=False).head(size["wheeled_top"] // 2)
    extra = refined[refined["genome"].isin([PAPER_GENOME, ARM_OUR_GA])]
    rows = []
    for r in pd.concat([chosen, extra]).drop_duplicates("genome").itertuples():
        e = land.failures(r.genome, r.refined_table)
        slots = [i for i, c in enumerate(r.genome) if c == "1"]
        for key, fit in e["scores"].items():
            k, v = (int(x) for x in key.split("_"))
            rows.append(
                {
                    "genome": r.genome,
                    "refined_rank": r.refined_rank,
                    "sensor": k,
                    "slot": slots[k],
                    "angle_deg": slots[k] * 360 / N_SLOTS,
                    "stuck_at": v,
                    "intact_heldout": r.refined_heldout,
                    "heldout": fit,
                    "drop": r.refined_heldout - fit,
                }
            )
    return pd.DataFrame(rows)


def robust_frame(land: Landscape, layouts: Sequence[str], tables: dict[str, str]) -> pd.DataFrame:
    """``robustness.csv``: each confirmed layout's refined table at every point of :data:`ROBUSTNESS`."""
    rows = []
    for g in layouts:
        for setting, values in ROBUSTNESS.items():
            for v in values:
                e = land.robust(g, tables[g], setting, v)
                rows.append(
                    {
                        "layout": g,
                        "setting": setting,
                        "value": v,
                        "default": e["phase"] == "robust default",
                        "fitness": e["fitness"],
                        "area": e["area"],
                        "collisions": e["collisions"],
                    }
                )
    return pd.DataFrame(rows)


def motion_frame(land: Landscape, layouts: Sequence[str], tables: dict[str, str]) -> pd.DataFrame:
    """``motion.csv``: each layout's table climbed again at every point of the motion grid."""
    rows = []
    for g in layouts:
        for step in MOTION_STEPS_M:
            for turns in MOTION_TURNS_DEG:
                e = land.motion(g, tables[g], step, turns)
                rows.append(
                    {
                        "layout": g,
                        "step_m": step,
                        "turn_deg_min": turns[0],
                        "turn_deg_max": turns[1],
                        "table": e["table"],
                        "train": e["train"],
                        "fitness": e["fitness"],
                        "area": e["area"],
                        "collisions": e["collisions"],
                    }
                )
    return pd.DataFrame(rows)


def count_frame(
    args: argparse.Namespace, size: dict[str, Any], land: Landscape, frame: pd.DataFrame
) -> pd.DataFrame:
    """``counts.csv``: per sensor count, the screened layouts' best and mean held-out fitness."""
    rows = []
    for n in args.counts:
        if n == N_SENSORS:
            held = frame["screened_heldout"]
            best = frame.loc[held.idxmax(), "genome"]
            screened = len(frame)
        else:
            k = math.comb(N_SLOTS, n)
            genomes = chosen_layouts(min(size["count_layouts"], k), [], args.seed, n)
            entries = [land.climb("screen", g, size["screen_evals"]) for g in genomes]
            held = pd.Series([e["heldout"] for e in entries])
            best = genomes[int(held.idxmax())]
            screened = len(genomes)
        rows.append(
            {
                "sensors": n,
                "layouts": screened,
                "of": math.comb(N_SLOTS, n),
                "best_heldout": float(held.max()),
                "best_genome": best,
                "mean_heldout": float(held.mean()),
            }
        )
    out = pd.DataFrame(rows)
    out["gain_over_one_fewer"] = out["best_heldout"].diff()
    return out


def robust_md(size: dict[str, Any], robust: pd.DataFrame, best: str) -> str:
    """The summary's robustness section: per layout, its default score, each setting's worst point
    and the mean over the whole sweep (most robust first)."""
    settings = list(dict.fromkeys(robust["setting"]))
    rows = []
    for g, part in robust.groupby("layout", sort=False):
        default = float(part.loc[part["default"], "fitness"].iloc[0])
        cells = []
        for st in settings:
            worst = part[part["setting"] == st].sort_values(["fitness", "value"]).iloc[0]
            cells.append(f"{worst['fitness']:.1f} at {worst['value']:g}")
        label = f"{g} (best refined)" if g == best else str(g)
        points = pd.concat([part[~part["default"]], part[part["default"]].head(1)])  # the default once
        rows.append([label, f"{default:.1f}", *cells, f"{points['fitness'].mean():.1f}"])
    rows.sort(key=lambda r: -float(r[-1]))
    values = "; ".join(
        f"`{st}` {', '.join(f'{v:g}' for v in robust.loc[robust['setting'] == st, 'value'].unique())}"
        for st in settings
    )
    lines = [
        "",
        "## Robustness sweep (domain randomisation, wheeled fidelity)",
        "",
        f"The confirmed layouts' refined tables, one setting changed at a time, {size['robust_runs']} "
        f"confirmation episodes per point (`robustness.csv`). Settings and values: {values}. Decision "
        "jitter varies each decision's length by up to that share of the 0.25 s period "
        "(`RobotConfig.decision_jitter`).",
        "",
        *md_table(["layout", "default", *[f"worst, {st}" for st in settings], "mean over the sweep"], rows),
        "",
        "Sorted by the mean over every point of the sweep (most robust first).",
        "",
    ]
    return "\n".join(lines)


def motion_md(size: dict[str, Any], motion: pd.DataFrame, best: str) -> str:
    """The summary's evolved-motion section: each layout's fitness at every (step, turn) point."""
    pairs = zip(motion["turn_deg_min"], motion["turn_deg_max"], strict=True)
    motion = motion.assign(turns=[f"{a:g}-{b:g}" for a, b in pairs])
    turns = list(dict.fromkeys(motion["turns"]))
    rows = []
    for (g, step), part in motion.groupby(["layout", "step_m"], sort=False):
        cells = [f"{part.loc[part['turns'] == t, 'fitness'].iloc[0]:.1f}" for t in turns]
        rows.append([f"{g} (best refined)" if g == best else str(g), f"{step * 100:g} cm", *cells])
    tops = []
    for g, part in motion.groupby("layout", sort=False):
        top = part.sort_values(["fitness", "step_m"], ascending=[False, True]).iloc[0]
        base = part[(part["step_m"] == 0.02) & (part["turns"] == "10-20")]
        ref = f"{base['fitness'].iloc[0]:.1f}" if len(base) else "n/a (not in the grid)"
        tops.append(
            f"* {g}: best {top['step_m'] * 100:g} cm, {top['turns']} deg: {top['fitness']:.1f} "
            f"(default {ref})"
        )
    lines = [
        "",
        "## Evolved motion: step length and turn range as genes (future work)",
        "",
        f"Each layout's refined table climbed again ({size['motion_evals']} evaluations from it and the hand "
        f"rule, wheeled fidelity, the training episodes) at every point of the grid, scored on "
        f"{size['robust_runs']} confirmation episodes (`motion.csv`). Turn range in degrees across:",
        "",
        *md_table(["layout", "step", *[f"turns {t}" for t in turns]], rows),
        "",
        *tops,
        "",
    ]
    return "\n".join(lines)


def failure_md(failures: pd.DataFrame) -> str:
    """The summary's section on a failed sensor: worst and mean drop per layout."""
    agg = (
        failures.groupby(["genome", "refined_rank", "intact_heldout"])["drop"]
        .agg(["max", "mean"])
        .reset_index()
        .sort_values("max")
    )
    rows = [[g, int(k), f"{i:.1f}", f"{m:.1f}", f"{a:.1f}"] for g, k, i, m, a in agg.itertuples(index=False)]
    lines = [
        "",
        "## One sensor failing after evolution (future work)",
        "",
        "Each layout's refined table with one sensor stuck at 0 or at 1 at every decision (noise "
        "included), on the refinement held-out episodes; sorted by the worst drop (most graceful first).",
        "",
        *md_table(["layout", "refined rank", "intact", "worst drop", "mean drop"], rows),
        "",
    ]
    return "\n".join(lines)


def count_md(counts: pd.DataFrame) -> str:
    """The summary's section on what each extra sensor buys (screened fitness)."""
    rows = [
        [
            int(r.sensors),
            f"{int(r.layouts)} of {int(r.of)}",
            r.best_genome,
            f"{r.best_heldout:.1f}",
            f"{r.mean_heldout:.1f}",
            "-" if not math.isfinite(r.gain_over_one_fewer) else f"{r.gain_over_one_fewer:+.1f}",
        ]
        for r in counts.itertuples()
    ]
    lines = [
        "",
        "## What each extra sensor buys (future work)",
        "",
        "Screened layouts of each count (held-out fitness of the screened best table, the same screening "
        "budget for every count; 5 and 6 sensors are simulated only: the robot, its controllers and its "
        "firmware carry 4).",
        "",
        *md_table(["sensors", "layouts", "best layout", "best", "mean", "gain over one fewer listed"], rows),
        "",
    ]
    return "\n".join(lines)


def analog_frame(land: Landscape, layouts: Sequence[str], tables: dict[str, str]) -> pd.DataFrame:
    """``analog.csv``: per layout, both arms of the analog variant (thresholds evolved, or kept at
    10 cm with the same evaluations spent on the table), scored on the confirmation episodes."""
    rows = []
    for g in layouts:
        for arm in ("digital", "analog"):
            e = land.analog(g, tables[g], arm)
            rows.append(
                {
                    "layout": g,
                    "arm": arm,
                    "thresholds_cm": " ".join(f"{100 * t:g}" for t in e["thresholds_m"]),
                    "table": e["table"],
                    "evaluations": e["evaluations"],
                    "train": e["train"],
                    "planar": e["planar"]["fitness"],
                    "wheeled": e["wheeled"]["fitness"],
                    "planar_area": e["planar"]["area"],
                    "planar_collisions": e["planar"]["collisions"],
                    "planar_episodes": e["planar"]["episode_fitness"],
                    "wheeled_episodes": e["wheeled"]["episode_fitness"],
                }
            )
    return pd.DataFrame(rows)


def analog_md(size: dict[str, Any], analog: pd.DataFrame, best: str) -> str:
    """The summary's analog-sensor section: per layout, analog minus digital on the confirmation
    episodes (paired by episode), in both fidelities."""
    rows = []
    verdicts: dict[str, list[str]] = {"planar": [], "wheeled": []}
    moved = 0
    for g, part in analog.groupby("layout", sort=False):
        dig = part[part["arm"] == "digital"].iloc[0]
        ana = part[part["arm"] == "analog"].iloc[0]
        moved += ana["thresholds_cm"] != dig["thresholds_cm"]
        cells = [f"{g} (best refined)" if g == best else str(g), ana["thresholds_cm"]]
        for fidelity in ("planar", "wheeled"):
            comp = compare(
                ana[f"{fidelity}_episodes"],
                dig[f"{fidelity}_episodes"],
                paired=True,
                direction="greater",
                names=("analog", "digital"),
                metric=f"{fidelity} fitness on the confirmation episodes",
            )
            cells += [f"{dig[fidelity]:.1f}", f"{ana[fidelity]:.1f}", comp.ci_text(), comp.verdict]
            verdicts[fidelity].append(comp.verdict)
        rows.append(cells)
    tally = "; ".join(
        f"{fidelity}: " + ", ".join(f"{v} {vs.count(v)}" for v in ("agrees", "disagrees", "inconclusive"))
        for fidelity, vs in verdicts.items()
    )
    evals = int(analog["evaluations"].max())
    lines = [
        "",
        "## Analog sensors: a threshold per sensor evolved with the table (future work)",
        "",
        f"Each confirmed layout's refined table, with sensors that read up to 15 cm and trigger below a "
        f"threshold of their own ({', '.join(f'{100 * t:g}' for t in ANALOG_THRESHOLDS_M)} cm; the digital "
        f"sensor is {100 * DIGITAL_THRESHOLD_M:g} cm). The analog arm runs {size['analog_rounds']} "
        f"round{'s' if size['analog_rounds'] != 1 else ''} of a first-improvement pass over the "
        f"thresholds (one sensor at a time) and "
        f"{size['analog_evals']} evaluations of the table climb; the digital arm keeps 10 cm and spends "
        f"the same {evals} evaluations on the table climb alone (planar fidelity, the training "
        f"episodes). Both scored on the {size['confirm_runs']} confirmation episodes, paired by episode "
        "(`analog.csv`); the percept stays a 4-bit number, so the controller and firmware are unchanged.",
        "",
        *md_table(
            [
                "layout",
                "thresholds (cm)",
                "planar digital",
                "planar analog",
                "analog - digital [95% CI]",
                "verdict",
                "wheeled digital",
                "wheeled analog",
                "analog - digital [95% CI]",
                "verdict",
            ],
            rows,
        ),
        "",
        f"The threshold search moved a threshold away from 10 cm on {moved} of {len(rows)} layouts. "
        f'Verdicts of analog minus digital over the layouts ({tally}); "agrees" means analog '
        "sensors scored higher. The thresholds are chosen on the training episodes only, so a "
        "threshold that fits them can lose on the confirmation episodes.",
        "",
    ]
    return "\n".join(lines)
