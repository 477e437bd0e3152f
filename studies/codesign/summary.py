"""The co-design study's figures and ``summary.md`` (docs/decisions.md D13), from its tables and journal.

Every number here is read from ``layouts.csv``'s frame, ``compare.csv``'s and
the journal (:mod:`studies.codesign.work`): nothing is re-simulated. Losses
of one layout against another are paired over episodes (the same seeds for
every layout) and judged by :func:`mkalpha_mj.analysis.comparisons.compare`; the
co-evolution claim pairs its runs with the sequential ones by seed.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from mkalpha_mj.analysis.comparisons import Comparison, compare
from mkalpha_mj.evolve.sensors.config import DEFAULT_REGION_WEIGHTS
from mkalpha_mj.evolve.sensors.fitness import VARIANTS
from mkalpha_mj.world.layout import PAPER_GENOME, SIMULATED_MAX_SENSORS, parse_layout
from studies.codesign.work import N_SENSORS, N_SLOTS, Journal
from studies.common.output import md_table, save_figure


def spearman(a: Sequence[float], b: Sequence[float]) -> float:
    """Spearman's rho (NaN with fewer than 3 pairs or a constant side)."""
    from scipy.stats import spearmanr

    x, y = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    keep = np.isfinite(x) & np.isfinite(y)
    x, y = x[keep], y[keep]
    if x.size < 3 or np.ptp(x) == 0 or np.ptp(y) == 0:
        return math.nan
    return float(spearmanr(x, y).statistic)


def _rho(value: float) -> str:
    return f"{value:.3f}" if math.isfinite(value) else "n/a (fewer than 3 pairs, or a constant side)"


def angles_text(genome: str) -> str:
    """The genome's sensor angles in degrees, space-separated."""
    return " ".join(f"{a:g}" for a in parse_layout(genome, SIMULATED_MAX_SENSORS).angles_deg)


# --------------------------------------------------------------------------- figures
def figures(frame: pd.DataFrame, marks: dict[str, str], uniform: float, out: Path, fmt: str) -> None:
    """``ranked``: every layout by screened held-out fitness, the named ones marked, the refined
    score beside each refined layout; ``slots_polar``: each slot's marginal effect;
    ``screen_vs_refined``: screened against refined held-out fitness."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ranked = frame.sort_values("screened_heldout", ascending=False).reset_index(drop=True)
    x = np.arange(1, len(ranked) + 1)
    fig, ax = plt.subplots(figsize=(8, 4.5))
    ax.plot(x, ranked["screened_heldout"], color="0.4", lw=1, label="every layout, screened")
    ref = ranked["refined_heldout"].notna().to_numpy()
    ax.scatter(
        x[ref], ranked.loc[ref, "refined_heldout"], s=8, color="0.7", label="refined score (refined layouts)"
    )
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for k, (label, genome) in enumerate(marks.items()):
        hit = ranked.index[ranked["genome"] == genome]
        if len(hit):
            i = int(hit[0])
            ax.plot(
                i + 1, ranked.loc[i, "screened_heldout"], "o", color=colours[k % len(colours)], label=label
            )
    if math.isfinite(uniform):
        ax.axhline(
            uniform, ls="--", color="k", lw=1, label="uniform, screened (0/90/180/270, not a slot genome)"
        )
    ax.set_title("Every 4-sensor layout, the best table its screening found")
    _finish(
        fig,
        ax,
        ("rank by screened held-out fitness (1 = best)", "held-out fitness (cells - 10 x collisions)"),
    )
    save_figure(fig, out, "ranked", fmt)
    plt.close(fig)

    effect = np.nan_to_num(slot_effects(frame))  # a slot no sampled layout uses (or all do): no bar
    fig = plt.figure(figsize=(5, 5))
    pax = fig.add_subplot(projection="polar")
    theta = np.radians([i * 360 / N_SLOTS for i in range(N_SLOTS)])
    pax.bar(theta, effect, width=np.radians(20), bottom=0.0, color=["C0" if e >= 0 else "C3" for e in effect])
    pax.set_theta_zero_location("E")  # type: ignore[attr-defined]  # forward (+x) to the right, counter-clockwise as the robot's angles
    pax.set_title(
        "Marginal effect of a sensor on each slot\n"
        "(screened held-out fitness with minus without; the ring at 0 = no effect)",
        fontsize=9,
    )
    fig.tight_layout()
    save_figure(fig, out, "slots_polar", fmt)
    plt.close(fig)

    both = frame.dropna(subset=["refined_heldout"])
    fig, ax = plt.subplots(figsize=(5, 4))
    for flag, colour, label in ((True, "C1", "random sample"), (False, "C0", "top, named")):
        part = both[both["sampled"] == flag]
        ax.scatter(part["screened_heldout"], part["refined_heldout"], s=12, color=colour, label=label)
    _finish(fig, ax, ("screened held-out fitness", "refined held-out fitness"))
    save_figure(fig, out, "screen_vs_refined", fmt)
    plt.close(fig)


def _finish(fig: Any, ax: Any, labels: tuple[str, str]) -> None:
    ax.set_xlabel(labels[0])
    ax.set_ylabel(labels[1])
    ax.legend(fontsize=7)
    fig.tight_layout()


def slot_effects(frame: pd.DataFrame) -> np.ndarray:
    """Per slot: mean screened held-out fitness of layouts with a sensor there minus of those without
    (every layout screened at the same budget, so the means compare)."""
    out = []
    for s in range(N_SLOTS):
        has = frame["genome"].str[s] == "1"
        if has.all() or not has.any():
            out.append(math.nan)
        else:
            col = frame["screened_heldout"]
            out.append(float(col[has].mean() - col[~has].mean()))
    return np.array(out)


# --------------------------------------------------------------------------- summary
def _rank_text(frame: pd.DataFrame, genome: str, column: str, rank: str) -> str:
    hit = frame[frame["genome"] == genome]
    if hit.empty:
        return "not a 4-sensor genome" if genome.count("1") != N_SENSORS else "not among the layouts screened"
    r = hit.iloc[0]
    if not math.isfinite(float(r[column])):
        return "not refined"
    of = int(frame[column].notna().sum())
    return f"rank {int(r[rank])} of {of} ({r[column]:.1f})"


def _would_rank(values: pd.Series, score: float) -> str:
    return f"{score:.1f}, would rank {int((values.dropna() > score).sum()) + 1}"


def loss_claim(journal: Journal, best: str, other: str, fidelity: str) -> Comparison | None:
    """``best`` minus ``other`` on the confirmation episodes in ``fidelity``, paired by episode."""
    a = journal.get(f"confirm_{fidelity}", best)
    b = journal.get(f"confirm_{fidelity}", other)
    if a is None or b is None:
        return None
    return compare(
        a["episode_fitness"],
        b["episode_fitness"],
        paired=True,
        direction="greater",
        names=(best, other),
        metric=f"{fidelity} fitness on the confirmation episodes",
    )


def _claim_row(label: str, comp: Comparison | None) -> list[str]:
    if comp is None:
        return [label, "not computed", "-", "-", "-"]
    return [label, comp.ci_text(), comp.test_text(), comp.effect_text(), comp.verdict]


def summary(
    args: argparse.Namespace,
    size: dict[str, Any],
    frame: pd.DataFrame,
    compare_frame: pd.DataFrame,
    ga_best: dict[str, str],
    uni: dict[str, Any],
    journal: Journal,
    best: str,
) -> str:
    """``summary.md``'s body: the answers of docs/decisions.md D13, with numbers (the caller appends
    provenance)."""
    n = len(frame)
    refined = frame.dropna(subset=["refined_heldout"])
    sample = frame[frame["sampled"]]
    top_screened = frame.sort_values("screened_heldout", ascending=False).iloc[0]
    lines = [
        f"# Sensor layout x controller: the ground truth, and co-evolution (docs/decisions.md D13; "
        f"budget {args.budget})",
        "",
        f"{n} four-sensor layouts{' (all of them)' if n == 1365 else ' (a seeded sample, not all 1,365)'} on "
        f"the 15 slots of §3, planar fidelity. Every layout gets the same **screening**: first-improvement "
        f"hill climbing over one-entry table changes from the hand-written reactive rule, "
        f"{size['screen_evals']} evaluations of {size['runs']} training episodes x {size['steps']} decisions "
        f"(seed {args.seed}, common to every layout), its best "
        f"table scored on {size['heldout_runs']} held-out "
        f"episodes (eval seed {args.eval_seed}). The top "
        f"{size['top_k']} by screened training fitness, a random "
        f"sample of {len(sample)} of the rest, the paper's "
        "layout, each GA variant's and uniform are **refined**: "
        f"a fresh climb of {size['refine_evals']} evaluations "
        "from the hand rule and the screened table, scored "
        f"on {size['refine_heldout_runs']} held-out episodes. "
        "The best refined layouts and the named ones are "
        f"scored again on {size['confirm_runs']} **confirmation** "
        "episodes no choice was made on, in the planar "
        "and the wheeled fidelity.",
        "",
        "Primary metric of every claim below: held-out fitness (cells - 10 x collisions per episode, the "
        "paper's fitness with this project's defaults); losses are on the confirmation episodes, paired by "
        "episode, with a paired bootstrap 95% CI and the symmetric verdict of "
        "`mkalpha_mj.analysis.comparisons`.",
        "",
        "## Where the paper's layout and our GA's rank",
        "",
        f"Screened (all {n} at the same budget; `rank` in `layouts.csv`):",
        "",
        f"* best screened layout: {top_screened['genome']} ({top_screened['angles']} deg), "
        f"{top_screened['screened_heldout']:.1f}",
        f"* the paper's {PAPER_GENOME}: {_rank_text(frame, PAPER_GENOME, 'screened_heldout', 'rank')}",
    ]
    for v, g in ga_best.items():
        lines.append(f"* our sensor GA, `{v}`: {g}: {_rank_text(frame, g, 'screened_heldout', 'rank')}")
    lines.append(
        "* uniform (0/90/180/270, off the slot grid): "
        f"{_would_rank(frame['screened_heldout'], uni['screen'])}"
    )
    b = frame[frame["genome"] == best].iloc[0]
    lines += [
        "",
        f"Refined ({len(refined)} layouts; `refined_rank`):",
        "",
        f"* **best refined layout (the ground truth of this budget): {best} ({b['angles']} deg), "
        f"{b['refined_heldout']:.1f}**",
        f"* the paper's: {_rank_text(frame, PAPER_GENOME, 'refined_heldout', 'refined_rank')}",
    ]
    for v, g in ga_best.items():
        lines.append(f"* our sensor GA, `{v}`: {_rank_text(frame, g, 'refined_heldout', 'refined_rank')}")
    lines.append(f"* uniform: {_would_rank(frame['refined_heldout'], uni['refine'])}")
    top_sel = refined.sort_values("refined_heldout", ascending=False).head(10)
    lines += [
        "",
        f"Of the {len(top_sel)} best refined layouts, {int(top_sel['selected'].sum())} were in the "
        f"screened top {size['top_k']} and {int(top_sel['sampled'].sum())} in the random sample.",
        "",
        "## Formula (1) against the true fitness",
        "",
    ]
    rows = [
        [
            v,
            _rho(spearman(frame[f"formula_{v}"], frame["screened_heldout"])),
            _rho(spearman(sample[f"formula_{v}"], sample["refined_heldout"])),
        ]
        for v in VARIANTS
    ]
    lines += md_table(
        [
            "variant",
            f"Spearman rho, screened held-out (all {n})",
            f"refined held-out (random sample of {len(sample)})",
        ],
        rows,
    )
    lines += [
        "",
        "With the count fixed at 4, `literal`, `fixed_count` and `sensor_cost` are each a rising function "
        "of the same mean points, so they order the layouts identically; `redundancy` also penalises "
        "neighbouring sensors. Scores are each variant's expectation under the region weights "
        f"{', '.join(f'{w:g}' for w in DEFAULT_REGION_WEIGHTS)} (forward first).",
        "",
        "## Screening against refinement",
        "",
        f"On the random sample of {len(sample)} (not chosen by screening): Spearman rho of screened against "
        f"refined held-out fitness {_rho(spearman(sample['screened_heldout'], sample['refined_heldout']))}, "
        "of training fitness "
        f"{_rho(spearman(sample['screened_train'], sample['refined_train']))}; refinement "
        f"gained {float((sample['refined_heldout'] - sample['screened_heldout']).mean()):+.1f} "
        "held-out fitness "
        "on average (figure `screen_vs_refined.png`).",
        "",
        "## What the sequential design loses",
        "",
        "The best refined layout minus each design's refined "
        f"table, on the {size['confirm_runs']} confirmation "
        "episodes (the best was chosen on the refinement held-out set, so this difference is not inflated by "
        "the choice):",
        "",
    ]
    named = [
        ("our GA's `fixed_count` layout (sequential design)", ga_best["fixed_count"]),
        ("the paper's layout", PAPER_GENOME),
        ("uniform", "uniform"),
    ]
    rows = []
    for fidelity in ("planar", "wheeled"):
        for label, g in named:
            if g == best:
                rows.append([f"{label}, {fidelity}", "is the best layout", "-", "-", "-"])
                continue
            rows.append(_claim_row(f"{label}, {fidelity}", loss_claim(journal, best, g, fidelity)))
    lines += md_table(["best minus", "difference [95% CI]", "tests", "effect", "verdict (best > it)"], rows)
    wheeled = frame.dropna(subset=["wheeled_heldout"])
    if len(wheeled):
        wbest = wheeled.sort_values("wheeled_heldout", ascending=False).iloc[0]
        lines += [
            "",
            "## The planar ranking in the wheeled fidelity",
            "",
            f"{len(wheeled)} refined layouts (the top "
            f"{size['wheeled_top']} and the named ones) re-scored on the "
            f"refinement held-out set in the wheeled fidelity: Spearman rho planar vs wheeled "
            f"{_rho(spearman(wheeled['refined_heldout'], wheeled['wheeled_heldout']))}; mean planar "
            f"{wheeled['refined_heldout'].mean():.1f}, wheeled {wheeled['wheeled_heldout'].mean():.1f}; "
            f"wheeled best {wbest['genome']} ({wbest['wheeled_heldout']:.1f}), the planar best {best} "
            f"{float(frame.loc[frame['genome'] == best, 'wheeled_heldout'].iloc[0]):.1f} in wheeled.",
        ]
    lines += co_evolution_md(size, frame, compare_frame, best)
    lines += cost_md(size, journal)
    return "\n".join(lines)


CO_ARMS: tuple[tuple[str, str], ...] = (
    ("codesign", "co-evolution (layout + GP tree)"),
    ("codesign_table", "co-evolution (layout + command table)"),
)
"""The co-evolution arms compared with the sequential design, and their labels."""


def co_evolution_md(size: dict[str, Any], frame: pd.DataFrame, cmp: pd.DataFrame, best: str) -> list[str]:
    """Each co-evolution arm against the sequential design, paired by seed, and the ground truth
    beside them (an arm absent from ``compare.csv`` is left out)."""
    seq = cmp[cmp["arm"] == "sequential"].sort_values("seed")
    arms = [(arm, label, cmp[cmp["arm"] == arm].sort_values("seed")) for arm, label in CO_ARMS]
    arms = [a for a in arms if len(a[2])]
    claims = []
    for arm, label, co in arms:
        comp = compare(
            co["heldout"].to_numpy(),
            seq["heldout"].to_numpy(),
            paired=True,
            direction="greater",
            names=(arm, "sequential"),
            metric="held-out fitness (refinement set)",
        )
        claims.append(_claim_row(f"{label} minus sequential (paired by seed)", comp))
    truth = float(frame.loc[frame["genome"] == best, "refined_heldout"].iloc[0])
    rows = [
        [
            label,
            f"{part['heldout'].mean():.1f}",
            f"{part['heldout'].std():.1f}" if len(part) > 1 else "-",
            str(len(part)),
        ]
        for label, part in (("sequential (GA layout, then GP)", seq), *[(lb, co) for _a, lb, co in arms])
    ]
    rows.append(["ground truth (best refined layout's table)", f"{truth:.1f}", "-", "-"])
    lines = [
        "",
        f"## Co-evolution vs sequential vs ground truth ({size['compare_evals']} evaluations per run)",
        "",
        f"Each run's best scored on the {size['refine_heldout_runs']} refinement held-out episodes. Equal "
        f"budgets: every arm spends {size['compare_evals']} "
        "simulated evaluations (the sequential GA's formula "
        "evaluations simulate nothing). The ground truth spent the whole landscape's evaluations.",
        "",
        *md_table(["design", "held-out fitness mean", "std", "seeds"], rows),
        "",
        *md_table(
            ["claim: co-evolution beats sequential", "difference [95% CI]", "tests", "effect", "verdict"],
            claims,
        ),
        "",
    ]
    for _arm, label, co in arms:
        lines += [
            f"Layouts {label} settled on: "
            + ", ".join(
                f"{r.layout} (screened: {_rank_text(frame, r.layout, 'screened_heldout', 'rank')})"
                for r in co.itertuples()
            ),
            "",
        ]
    return lines


def cost_md(size: dict[str, Any], journal: Journal) -> list[str]:
    """Measured wall time of each phase, from the journal."""
    rows = []
    phases = dict.fromkeys(p.split(" ")[0] for p, _ in journal.done)  # robust/motion points as one
    total = 0.0
    for phase in phases:
        walls = [
            w
            for (p, _), e in journal.done.items()
            if p.split(" ")[0] == phase
            for w in [e.get("wall_s")]
            if w
        ]
        if walls:
            total += sum(walls)
            rows.append([phase, str(len(walls)), f"{np.median(walls):.1f}", f"{sum(walls) / 60:.1f}"])
    rows.append(["all journalled work", "", "", f"{total / 60:.1f}"])
    return [
        "## Cost",
        "",
        *md_table(["phase", "entries", "median wall s", "total wall min"], rows),
        "",
        "Screening all 1,365 layouts at this budget: "
        f"{1365 * float(np.median(journal.walls('screen') or [math.nan])) / 3600:.2f} h "
        "of wall time at the median rate (the 2-worker pool of this machine).",
        "",
    ]
