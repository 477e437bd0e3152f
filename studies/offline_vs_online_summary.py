"""The offline-against-on-line study's per-life metrics, figure and ``summary.md`` (paper §6, §7;
docs/decisions.md D10, D24).

Turns the lives of :mod:`studies.offline_vs_online` into one ``lives.csv`` row each (:func:`life_row`:
minutes until the collision rate stays below each threshold, first-10-minute and converged rates,
area, bumper contact), and the per-minute table ``minutes.csv`` with those rows into
``collisions_per_minute.<fmt>`` (:func:`figure`) and ``summary.md`` (:func:`summary`: the settings,
the table of lives, the cost of getting a controller and the computed verdicts of the study's claims,
:mod:`studies.claims`). Reads nothing from disk and runs nothing.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from mkalpha_mj.analysis import stats
from mkalpha_mj.analysis.compare import minutes_below
from mkalpha_mj.evolve.online.config import OnlineConfig
from mkalpha_mj.evolve.online.life import LifeResult
from studies.claims import claims_of, evaluate_claim
from studies.claims_text import claim_lines
from studies.common.output import FIGURE_DPI, save_figure

__all__ = [
    "COLORS",
    "CONVERGED_MINUTES",
    "SETTLE_MIN_LEFT",
    "THRESHOLDS",
    "WINDOW",
    "figure",
    "life_row",
    "summary",
]

THRESHOLDS = (1.0, 2.0, 5.0)
"""Collision rates (per minute) for "minutes until the rate stays below": round numbers
chosen before the runs, all reported (the paper gives no threshold)."""
WINDOW = 5
"""Trailing window (minutes) of the rate in ``minutes_below``."""
SETTLE_MIN_LEFT = 10
"""A life has settled below a rate only if it stays below it for at least this many minutes
to the end of the life (``minutes_below(min_left=...)``): a rate first reached in the last
minutes has not been shown to settle."""
CONVERGED_MINUTES = 10
"""The converged rate is the mean over the life's last 10 minutes."""
COLORS = {
    "offline": "tab:blue",
    "online": "tab:red",
    "online_best": "tab:purple",
    "always_forward": "tab:gray",
    "hand_reactive": "tab:brown",
    "online_slice25": "tab:orange",
    "online_pop50": "tab:green",
}
"""Each life's colour in the figure."""


def life_row(method: str, seed: int, life: LifeResult, extra: dict[str, Any]) -> dict[str, Any]:
    """One row of ``lives.csv``: the minutes until the rate stays below each of :data:`THRESHOLDS`, the
    first-10-minute and converged rates, collisions, area, bumper contact share, then ``extra``."""
    rates = life.minutes["collisions"].to_numpy(dtype=float)
    row: dict[str, Any] = {"method": method, "seed": seed}
    for th in THRESHOLDS:
        m = minutes_below(rates, th, WINDOW, min_left=min(SETTLE_MIN_LEFT, rates.size))
        row[f"minutes_below_{th:g}"] = np.nan if m is None else m
    row.update(
        {
            "first10_rate": float(rates[:CONVERGED_MINUTES].mean()),
            "converged_rate": float(rates[-CONVERGED_MINUTES:].mean()),
            "collisions": int(rates.sum()),
            "area_cells": int(life.minutes["area_cells"].iloc[-1]),
            "contact_share": float(life.minutes["contact_decisions"].sum() / life.metrics.decisions),
            "life_wall_s": life.wall_s,
            "failed": life.failed,
        }
    )
    row.update(extra)
    return row


def figure(minutes: pd.DataFrame, out: Path, fmt: str = "png") -> None:
    """``collisions_per_minute.<fmt>``: the smoothed collision rate and the area covered per minute of
    the main lives, and the on-line variants' rate (means over seeds, bands min-max)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    frame = minutes.sort_values(["method", "seed", "minute"]).copy()
    frame["smoothed"] = frame.groupby(["method", "seed"])["collisions"].transform(
        lambda c: c.rolling(WINDOW, min_periods=1).mean()
    )
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8), dpi=FIGURE_DPI)
    main = ("offline", "online", "online_best", "always_forward", "hand_reactive")
    panels = (
        (main, "smoothed", f"collisions per minute ({WINDOW}-min trailing mean)", ("offline", "online")),
        (main, "area_cells", "area covered since the start (cells)", ("offline", "online")),
        (
            ("online", "online_slice25", "online_pop50"),
            "smoothed",
            f"on-line variants: collisions per minute ({WINDOW}-min mean)",
            (),
        ),
    )
    for ax, (methods, col, title, bands) in zip(axes, panels, strict=True):
        for method in methods:
            sub = frame[frame["method"] == method]
            if sub.empty:
                continue
            g = sub.groupby("minute")[col]
            x = g.mean().index
            ax.plot(x, g.mean(), color=COLORS[method], label=method, linewidth=1.4)
            if method in bands or not bands:
                ax.fill_between(x, g.min(), g.max(), color=COLORS[method], alpha=0.12, linewidth=0)
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("simulated minute of the life")
        ax.legend(fontsize=7, loc="upper left")
    n = minutes["seed"].nunique()
    fig.suptitle(
        f"Complex arena, 60-minute lives, mean over {n} seeds (bands min-max); cf. Nordin-Banzhaf Fig. 7",
        fontsize=10,
    )
    fig.tight_layout()
    save_figure(fig, out, "collisions_per_minute", fmt)
    plt.close(fig)


def _mean(table: pd.DataFrame, method: str, col: str) -> float:
    return float(table.loc[table["method"] == method, col].mean())


def _reached(table: pd.DataFrame, method: str, col: str) -> str:
    """Censored median minute (a life that never settled counts as infinitely late) and k/n settled."""
    sub = table.loc[table["method"] == method, col]
    k = int(sub.notna().sum())
    med = stats.censored_median(sub.to_numpy(dtype=float))
    text = "never" if med is None or np.isinf(med) else f"{med:g}"
    return f"{text} ({k}/{len(sub)})"


def summary(
    minutes: pd.DataFrame,
    table: pd.DataFrame,
    base: OnlineConfig,
    args: argparse.Namespace,
    seconds: float,
    cfg_text: str,
    variants: Sequence[str],
) -> str:
    """``summary.md`` without its provenance: the settings, the table of lives, the cost of getting a
    controller and the verdicts of the paper's claims; ``variants`` are the on-line methods run (the
    first is the plain ``online``)."""
    per = base.decisions_per_minute
    keep_min = min(SETTLE_MIN_LEFT, args.minutes)
    methods = ["offline", "online", "online_best", "always_forward", "hand_reactive", *list(variants)[1:]]
    lines = [
        "# Study: offline GP against on-line evolution (paper §6, §7; Nordin and Banzhaf [5])",
        "",
        f"`python studies/offline_vs_online.py --budget {args.budget} --minutes {args.minutes}` "
        f"(run `{args.label}`: seeds {', '.join(map(str, args.seeds))}, "
        f"{args.minutes} simulated minutes per life, offline GP runs from `{args.runs}` at budget "
        f"`{args.budget}`, trained in the {args.fidelity} fidelity), {seconds:.0f} s for this invocation.",
        "",
        f"Every life is one dm-control episode in the `complex` arena; a decision lasts "
        f"{base.scene.task.decision_period_s:g} s of simulated time, so a minute is {per} decisions and "
        f"a life {base.decisions:,}. Per seed, all lives start from the same pose with the same "
        "noise draws. The on-line method's settings (`OnlineConfig` defaults, this project's "
        f"choices where the sources are silent): population {base.population}, tournaments of "
        f"{base.tournament_size} (2 breed, their 2 children replace the 2 worse), slices of "
        f"{base.slice_decisions} decisions, GP trees and operators of the offline GP (Table 3); "
        f"fitness per decision = {base.forward_pleasure:g} per forward command - "
        f"{base.sensor_pain:g} per triggered sensor - {base.contact_pain:g} while the bumper "
        f"touches - {base.collision_pain:g} per collision; the final best is the highest mean "
        f"slice fitness among individuals with at least {base.best_min_evaluations} slices.",
        "",
        f"Minutes until the collision rate stays below a threshold use the trailing {WINDOW}-minute "
        f"mean; a life counts as settled only if it then stays below for at least {keep_min} "
        f"minutes to the end (`SETTLE_MIN_LEFT`), so a rate first reached after minute "
        f"{args.minutes - keep_min + 1} is 'never'. The converged rate is the mean of the last "
        f"{CONVERGED_MINUTES} minutes. Minutes: median over seeds with a life that never settled "
        "counted as infinitely late ('never' when half or more did not); rates: mean over seeds; "
        "`(k/n)`: lives that settled. A fixed controller (offline, "
        "online_best, the references) does not learn during its life: its 'minutes until' only says "
        "when noise last pushed its rate above the threshold.",
        "",
        "| life | "
        + " | ".join(f"minutes until < {th:g}/min" for th in THRESHOLDS)
        + " | first 10 min: rate | converged rate | collisions | area (cells) | bumper touching |",
        "| --- | " + " | ".join("---" for _ in THRESHOLDS) + " | --- | --- | --- | --- | --- |",
    ]
    for m in methods:
        if not (table["method"] == m).any():
            continue
        cells = [_reached(table, m, f"minutes_below_{th:g}") for th in THRESHOLDS]
        lines.append(
            f"| {m} | "
            + " | ".join(cells)
            + f" | {_mean(table, m, 'first10_rate'):.2f} | {_mean(table, m, 'converged_rate'):.2f} | "
            f"{_mean(table, m, 'collisions'):.0f} | {_mean(table, m, 'area_cells'):.0f} | "
            f"{_mean(table, m, 'contact_share'):.0%} |"
        )
    off_train = _mean(table, "offline", "training_wall_s")
    off_sim = _mean(table, "offline", "training_sim_minutes")
    off_nominal = _mean(table, "offline", "training_nominal_minutes")
    on_wall = _mean(table, "online", "training_wall_s")
    lines += [
        "",
        "## Cost of getting a controller",
        "",
        "| method | on the robot | simulated experience | wall-clock here |",
        "| --- | --- | --- | --- |",
        f"| offline GP | 0 min (trained in simulation) | {off_nominal:,.0f} min of episodes scored "
        f"({off_sim:,.0f} min actually simulated, the exact fitness cache served the rest) | "
        f"{off_train:.0f} s of training on this machine |",
        f"| on-line | {args.minutes} min | {args.minutes} min | {on_wall:.0f} s to simulate the life; "
        f"{args.minutes} min on a real robot |",
        "",
        "## The paper's claims",
        "",
        *_verdicts(table, args.minutes),
        "",
        f"Figure: `collisions_per_minute.{args.format}`. Per life: `lives.csv`; per minute: `minutes.csv`.",
        "",
        "<details><summary>on-line config</summary>",
        "",
        f"```json\n{cfg_text}\n```",
        "",
        "</details>",
        "",
    ]
    return "\n".join(lines)


def _verdicts(table: pd.DataFrame, life_minutes: int = 60) -> list[str]:
    mid = THRESHOLDS[1]
    col = f"minutes_below_{mid:g}"
    on = table.loc[table["method"] == "online", col].to_numpy(dtype=float)
    n = len(on)
    n_in = int(((on >= 40) & (on <= 60)).sum())
    n_early = int((on < 40).sum())
    n_never = int(np.isnan(on).sum())
    # symmetric: agrees when most lives settle within 40-60 min, disagrees when most settle
    # outside it (earlier, or never with at least SETTLE_MIN_LEFT minutes to spare), else inconclusive
    if 2 * n_in > n:
        v1 = "agrees"
    elif 2 * (n - n_in) > n:
        v1 = "disagrees" + (
            ": here it settles sooner than the paper says" if n_early > n_never else ": most do not settle"
        )
    else:
        v1 = "inconclusive"
    out = [
        f"- *On-line needs 40 to 60 minutes to reach a good strategy.* Primary metric: the minute "
        f"from which the on-line life's {WINDOW}-minute rate stays below {mid:g} collisions/min with "
        f"at least {min(SETTLE_MIN_LEFT, life_minutes)} minutes left. It settled within 40-60 minutes "
        f"in {n_in} of {n} "
        f"lives, earlier in {n_early}, not within the life in {n_never}: **{v1}** (majority rule, "
        "a count of lives, not a test)."
    ]
    on_first = _mean(table, "online", "first10_rate")
    off_first = _mean(table, "offline", "first10_rate")
    on_conv, off_conv = _mean(table, "online", "converged_rate"), _mean(table, "offline", "converged_rate")
    (c_fast, c_small, c_cell) = claims_of("offline_vs_online")
    fast = evaluate_claim(c_fast, Path("."), table)
    v2 = f"**{fast.verdict}**" if fast is not None else "**inconclusive** (no data)"
    nominal = _mean(table, "offline", "training_nominal_minutes")
    out.append(
        f"- *Offline converges much faster.* Judged in robot time: the offline controller arrives "
        f"converged (trained in simulation, 0 minutes on the robot), so the question is whether its "
        f"first minutes are already as good as the on-line run after an hour. Its first 10 minutes: "
        f"{off_first:.2f} collisions/min, against the on-line run's {on_first:.2f} in its first 10 and "
        f"{on_conv:.2f} in its last 10: {v2}. (It needed {nominal:,.0f} minutes of simulated "
        "experience instead: see the cost table.)"
    )
    out += ["", *[f"  {x}" if x else x for x in claim_lines(c_fast, fast)]]
    best_conv = _mean(table, "online_best", "converged_rate")
    small = evaluate_claim(c_small, Path("."), table)
    cell = evaluate_claim(c_cell, Path("."), table)
    v3 = f"**{small.verdict}**" if small is not None else "**inconclusive** (no data)"
    out.append(
        f"- *The converged on-line controller keeps only a small advantage.* Converged rates (last "
        f"{CONVERGED_MINUTES} minutes): on-line {on_conv:.2f}/min, its final best driving unchanged "
        f"{best_conv:.2f}/min, offline {off_conv:.2f}/min. The claim tested is that an advantage "
        f"exists (on-line below offline; 'small' is not a number the paper gives): {v3}; per 100 "
        f"cells explored (movement-normalised): **{cell.verdict if cell else 'inconclusive'}**."
    )
    out += ["", *[f"  {x}" if x else x for x in claim_lines(c_small, small)]]
    out += [*[f"  {x}" if x else x for x in claim_lines(c_cell, cell)]]
    shown = ("offline", "online", "online_best", "always_forward")
    area = {m: _mean(table, m, "area_cells") for m in shown}
    touch = {m: _mean(table, m, "contact_share") for m in shown}
    fwd = _mean(table, "always_forward", "converged_rate")
    hand = _mean(table, "hand_reactive", "converged_rate")
    out += [
        "",
        "Collisions per minute, the paper's only measure here, rewards a robot that stops moving: "
        "a collision is the onset of a contact, so a robot pinned against a wall collides again "
        "only when noise briefly frees it. The always-forward table, which drives into a wall and "
        f"stays there (bumper touching {touch['always_forward']:.0%} of the time, "
        f"{area['always_forward']:.0f} cells in the hour), reaches {fwd:.2f}/min, better than every "
        f"evolved controller. The on-line run covers {area['online']:.0f} cells (bumper touching "
        f"{touch['online']:.0%} of its decisions) and its final best, driving unchanged, "
        f"{area['online_best']:.0f} ({touch['online_best']:.0%}), against the offline GP's "
        f"{area['offline']:.0f} ({touch['offline']:.0%}): the on-line final best's low rate comes "
        "from staying put. A hand-written reactive table (forward unless a front sensor fires, then "
        f"turn away) beats them all: {hand:.2f} collisions/min and "
        f"{_mean(table, 'hand_reactive', 'area_cells'):.0f} cells.",
    ]
    return out
