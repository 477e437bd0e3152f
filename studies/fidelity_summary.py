"""The fidelity validation's figure and ``summary.md`` (docs/decisions.md D5.2, D24).

Turns the tables of :mod:`studies.fidelity` (``controllers.csv``: one row per controller, arena,
fidelity and seed set; ``agreement.csv``; ``timing.csv``; ``timestep_sweep.csv``) into
``fidelity.<fmt>`` (planar and the wheeled retest against wheeled, per arena) and ``summary.md``:
the agreement per arena, the verdict against the target (maze fitness rank correlation >= 0.9),
the planar timestep sweep and the cost. Reads nothing from disk and runs nothing.
"""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path
from typing import Any

import pandas as pd

from mkalpha_mj.world.config import PlanarConfig
from studies.common.output import md_table, save_figure

__all__ = ["ARENAS", "METRICS", "args_backend", "figure", "summary"]

ARENAS = ("maze", "box", "complex")
"""The arenas compared (``--arenas`` chooses among them), in the order of the tables and the figure."""
METRICS = ("area_cells", "collisions", "fitness")
"""The metrics compared, each a controller's mean over its episodes, in the order of the tables."""


def figure(frame: pd.DataFrame, out: Path, fmt: str) -> Path:
    """``fidelity.<fmt>``: per arena, fitness and collisions of planar (same seeds) and of the wheeled
    retest against wheeled, one point per controller."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    key = ["arm", "table", "arena"]
    w = frame[(frame.fidelity == "wheeled") & (frame.seed_set == "A")].set_index(key)
    p = frame[(frame.fidelity == "planar") & (frame.seed_set == "A")].set_index(key)
    r = frame[(frame.fidelity == "wheeled") & (frame.seed_set == "B")].set_index(key)
    fig, axes = plt.subplots(2, len(ARENAS), figsize=(4 * len(ARENAS), 7.5), squeeze=False)
    for j, arena in enumerate(ARENAS):
        for i, m in enumerate(("fitness", "collisions")):
            ax = axes[i][j]
            if arena not in w.index.get_level_values("arena"):
                ax.set_visible(False)
                continue
            wa = w.xs(arena, level="arena")[m]
            for other, style in (
                (r, {"c": "0.6", "marker": "x", "label": "wheeled retest (seeds B)"}),
                (p, {"c": "tab:blue", "marker": "o", "label": "planar (same seeds)"}),
            ):
                if arena in other.index.get_level_values("arena"):
                    oa = other.xs(arena, level="arena")[m].reindex(wa.index)
                    ax.scatter(wa, oa, s=10, alpha=0.7, **style)
            lo, hi = float(min(wa.min(), 0)), float(wa.max())
            ax.plot([lo, hi], [lo, hi], "k--", lw=0.8)
            ax.set_xlabel(f"wheeled {m} (seeds A)")
            ax.set_ylabel(m)
            ax.set_title(f"{arena}: {m}")
            if i == 0 and j == 0:
                ax.legend(fontsize=8)
    fig.tight_layout()
    path = save_figure(fig, out, "fidelity", fmt)
    plt.close(fig)
    return path


def args_backend(cfg: dict[str, Any]) -> str:
    """How the parts were run, for the cost section."""
    return f"backend {cfg.get('backend', 'process')}, {cfg.get('workers') or 'all'} workers"


def _fmt(x: float, digits: int = 2) -> str:
    return "n/a" if x != x else f"{x:.{digits}f}"


def summary(
    agree: pd.DataFrame, timing: pd.DataFrame, ctl: pd.DataFrame, cfg: dict[str, Any], sweep: pd.DataFrame
) -> str:
    """``summary.md``: the agreement per arena, the verdict, the planar timestep sweep (when ``sweep`` has
    rows) and the cost of the parts."""
    lines = [
        "# Planar fidelity against the wheeled reference (docs/decisions.md D5)",
        "",
        f"{len(ctl)} controllers ({', '.join(f'{n} {s}' for s, n in ctl['source'].value_counts().items())}) "
        f"over the three layouts; {cfg['episodes']} episodes of {cfg['decisions']} decisions per controller "
        "and arena, the same episode seeds (set A) in both fidelities; the wheeled model again on seed set B "
        "(the retest) gives the ceiling of agreement between two independent estimates. Planar settings: "
        + ", ".join(f"`{k}={v}`" for k, v in asdict(PlanarConfig()).items())
        + ".",
        "",
        "## Agreement per arena",
        "",
    ]
    rows = []
    for arena in ARENAS:
        for m in METRICS:
            g = agree[(agree.arena == arena) & (agree.metric == m)].set_index("comparison")
            if "planar_vs_wheeled" not in g.index:
                continue
            pv, rt = (
                g.loc["planar_vs_wheeled"],
                g.loc["wheeled_retest"] if "wheeled_retest" in g.index else None,
            )
            rows.append(
                [
                    arena,
                    m,
                    f"{pv.wheeled_mean:.1f}",
                    f"{pv.other_mean:.1f}",
                    f"{pv.bias:+.1f}",
                    f"{pv.mean_abs_diff:.1f} ({pv.relative_diff:.0%})",
                    _fmt(pv.spearman),
                    "n/a" if rt is None else _fmt(rt.spearman),
                    "" if m != "fitness" else f"{int(pv.top10_overlap)}/10",
                    "" if m != "fitness" or rt is None else f"{int(rt.top10_overlap)}/10",
                ]
            )
    lines += md_table(
        [
            "arena",
            "metric",
            "wheeled mean",
            "planar mean",
            "bias",
            "mean abs diff (rel.)",
            "Spearman planar/wheeled",
            "Spearman retest",
            "top-10 planar",
            "top-10 retest",
        ],
        rows,
    )
    maze = agree[(agree.arena == "maze") & (agree.metric == "fitness")].set_index("comparison")
    lines += ["", "## Verdict", ""]
    if "planar_vs_wheeled" in maze.index:
        rho = float(maze.loc["planar_vs_wheeled", "spearman"])
        target = "meets" if rho >= 0.9 else "misses"
        lines.append(
            f"- Maze fitness rank correlation planar/wheeled: {_fmt(rho)}; "
            f"the target is >= 0.9: it **{target}** it"
            + (
                f" (the wheeled retest reaches {_fmt(float(maze.loc['wheeled_retest', 'spearman']))})."
                if "wheeled_retest" in maze.index
                else "."
            )
        )
    for arena in ARENAS:
        g = agree[(agree.arena == arena) & (agree.comparison == "planar_vs_wheeled")].set_index("metric")
        if g.empty:
            continue
        worst = g["relative_diff"].idxmax()
        lines.append(
            f"- {arena}: fitness Spearman {_fmt(float(g.loc['fitness', 'spearman']))}; "
            f"collisions {g.loc['collisions', 'other_mean']:.2f} planar against "
            f"{g.loc['collisions', 'wheeled_mean']:.2f} wheeled, "
            f"area {g.loc['area_cells', 'other_mean']:.1f} "
            f"against {g.loc['area_cells', 'wheeled_mean']:.1f}; "
            f"the largest relative difference is in {worst} ({g.loc[worst, 'relative_diff']:.0%})."
        )
    lines += [
        "",
        "Where they disagree: per controller the two models' episodes diverge within a few dozen decisions "
        "(any millimetre of difference changes which cell the robot enters and when it meets a wall), so "
        "only the controllers' means can agree, up to the noise the retest shows. Any study that evolves in "
        "the planar fidelity re-scores its final bests in the wheeled one and reports both.",
        "",
        "## Cost",
        "",
    ]
    if not sweep.empty:
        lines[-2:-2] = [
            "## The planar timestep (maze, seeds A)",
            "",
            "Each timestep with its own step and turn scales from the chain rule "
            "(`mkalpha_mj.mjcf.planar_calibration.calibrated`); the default is the first row.",
            "",
            *md_table(
                [
                    "timestep s",
                    "steps a decision",
                    "scales",
                    "Spearman fitness",
                    "area p / w",
                    "collisions p / w",
                    "failed",
                    "episodes/s",
                ],
                [
                    [
                        f"{r.timestep_s:g}",
                        int(r.substeps),
                        f"{r.step_scale:.3f}, {r.turn_scale:.3f}",
                        _fmt(r.spearman_fitness, 3),
                        f"{r.area_planar:.1f} / {r.area_wheeled:.1f}",
                        f"{r.collisions_planar:.2f} / {r.collisions_wheeled:.2f}",
                        int(r.failed_episodes),
                        f"{r.episodes_per_s:.1f}",
                    ]
                    for r in sweep.itertuples()
                ],
            ),
            "",
        ]
    lines += [
        f"The parts of this study took {timing['wall_s'].sum():.0f} s of wall time in all "
        f"({args_backend(cfg)}). Each part was timed alone, but on a shared 2-core machine at "
        "different moments: read these rates as indications; `mkalpha bench` measures the "
        "fidelities side by side.",
        "",
    ]
    t = timing.groupby(["arena", "fidelity"])[["episodes", "wall_s"]].sum().reset_index()
    t["episodes_per_s"] = t["episodes"] / t["wall_s"]
    rows = [
        [r.arena, r.fidelity, str(int(r.episodes)), f"{r.wall_s:.0f}", f"{r.episodes_per_s:.1f}"]
        for r in t.itertuples()
    ]
    lines += md_table(["arena", "fidelity", "episodes", "wall s", "episodes/s"], rows)
    for arena in ARENAS:
        sub = t[t.arena == arena].set_index("fidelity")
        if {"wheeled", "planar"} <= set(sub.index):
            ratio = sub.loc["planar", "episodes_per_s"] / sub.loc["wheeled", "episodes_per_s"]
            lines.append(
                f"\n{arena}: planar runs {ratio:.1f}x as many episodes per second as wheeled "
                "(same backend, same run)."
            )
    return "\n".join(lines) + "\n"
