"""The robustness study's figure and ``summary.md`` (paper §8; docs/decisions.md D11.3, D24).

Turns the tables of :mod:`studies.gp_robustness` (``episodes.csv``: one row per episode;
``robustness.csv``: per scenario and controller group) into ``robustness.<fmt>`` (fitness and
collisions per scenario) and ``summary.md``: the test environments, the tables per metric, the
computed verdict of the study's claim (:mod:`studies.claims`) in every environment, and the
settings the paper leaves open. Reads nothing from disk and runs nothing.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from mkalpha_mj.analysis import comparisons
from studies.claims import claims_of, evaluate_claim, paired_by
from studies.claims_text import claim_lines
from studies.common.output import md_table, open_settings, pm, save_figure
from studies.common.runs import RunRecord

if TYPE_CHECKING:
    from mkalpha_mj.controllers.files import Controller
    from studies.gp_robustness import Scenario

__all__ = ["REFERENCES", "error_bars", "figure", "summary"]

REFERENCES = ("always_forward", "random_table", "hand_reactive")
"""The reference controller groups, in the order the figure and tables show them."""


def error_bars(mean: pd.Series, std: pd.Series) -> np.ndarray:
    """Asymmetric ``yerr`` (2 x n) of mean ± std, the lower bar clipped at 0 (no negative counts).

    A bar runs from ``max(0, mean - std)`` to ``mean + std``; a missing std gives no bar.
    """
    m = mean.to_numpy(dtype=float)
    sd = np.nan_to_num(std.to_numpy(dtype=float), nan=0.0)
    return np.vstack([np.minimum(sd, np.maximum(m, 0.0)), sd])


def figure(agg: pd.DataFrame, arm: str, cases: Sequence[Scenario], out: Path, fmt: str = "png") -> Any:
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


def summary(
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
    """``summary.md``: the tables of ``agg`` for layout ``arm``, the verdict (with the claim computed from
    ``episodes`` when given), the other layouts' bests, the open settings and how to reproduce."""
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
