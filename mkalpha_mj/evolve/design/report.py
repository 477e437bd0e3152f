"""The files of a ``mkalpha design`` run (docs/ceiling-and-design.md, "Outputs").

:func:`write_outputs` writes, from the finished jobs alone (so a resumed run writes the
same bytes as an uninterrupted one): ``layout.json``, ``best_controller.json`` (with the
robot and scene it was designed for), ``scene.xml`` (MJCF), ``mkalpha_controller.h``,
``layouts.csv``, ``rounds.csv``, ``ranking.png`` and ``summary.md``; and ``timing.json``
(seconds and cache figures of the last session, which do depend on the machine and on
interruptions, so nothing else holds them).
"""

from __future__ import annotations

import csv
import io
import json
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from mkalpha_mj.evolve.design.halving import noise_figures
from mkalpha_mj.util.safe_io import atomic_write_text

if TYPE_CHECKING:
    from mkalpha_mj.evolve.design.config import DesignConfig
    from mkalpha_mj.evolve.design.halving import RoundPlan

__all__ = ["DesignResult", "round_costs", "write_outputs"]

FIGURE_DPI = 120


@dataclass
class DesignResult:
    """What :func:`run_design` found.

    Attributes:
        layout: The best layout's genome.
        table: Its controller's table.
        score: Its validation score in the final.
        records: Every finished job by key (the journal).
        rounds: The schedule.
        universe: Every layout, in order.
        wall_s: Seconds this process worked.
    """

    layout: str
    table: tuple[int, ...]
    score: float
    records: dict[str, dict[str, Any]]
    rounds: list[RoundPlan]
    universe: list[str]
    wall_s: float


def round_costs(result: DesignResult) -> list[dict[str, Any]]:
    """Per round (and the repeated round 0 and the final): layouts, evaluations (as the GP
    counts them), validation evaluations, the best and the cut-off score."""
    rows = []
    for plan in result.rounds:
        entries = [e for k, e in result.records.items() if k.startswith(f"r{plan.index}:")]
        scores = sorted((float(e["score"]) for e in entries), reverse=True)
        rows.append(
            {
                "stage": f"round {plan.index}",
                **plan.to_json(),
                "training_evaluations": sum(int(e["evaluations"]) for e in entries),
                "validation_evaluations": sum(int(e["validation_evaluations"]) for e in entries),
                "best_score": scores[0],
                "cut_score": scores[plan.keep - 1],
            }
        )
    for stage, prefix in (("repeated round 0", "repeat:"), ("final", "final:")):
        entries = [e for k, e in result.records.items() if k.startswith(prefix)]
        if not entries:
            continue
        rows.append(
            {
                "stage": stage,
                "round": "",
                "layouts": len(entries),
                "keep": 1 if stage == "final" else "",
                "evaluations": max(int(e["evaluations"]) for e in entries),
                "runs": "",
                "validation_runs": "",
                "training_evaluations": sum(int(e["evaluations"]) for e in entries),
                "validation_evaluations": sum(int(e["validation_evaluations"]) for e in entries),
                "best_score": max(float(e["score"]) for e in entries),
                "cut_score": "",
            }
        )
    return rows


def _csv(rows: list[dict[str, Any]], columns: list[str]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for r in rows:
        w.writerow([repr(r[c]) if isinstance(r[c], float) else r[c] for c in columns])
    return buf.getvalue()


def _layout_rows(result: DesignResult) -> list[dict[str, Any]]:
    rows = []
    for g in result.universe:
        scores = [result.records.get(f"r{p.index}:{g}") for p in result.rounds]
        reached = [e for e in scores if e is not None]
        final = result.records.get(f"final:{g}")
        last = final or (reached[-1] if reached else None)
        row: dict[str, Any] = {"layout": g, "rounds": len(reached)}
        for p, e in zip(result.rounds, scores, strict=True):
            row[f"score_r{p.index}"] = float(e["score"]) if e is not None else ""
        row["final_score"] = float(final["score"]) if final is not None else ""
        row["table"] = "".join(map(str, last["table"])) if last is not None else ""
        rows.append(row)
    return rows


def _figure(path: Path, result: DesignResult) -> None:
    """Every layout's round-0 score by rank, coloured by the rounds it survived; the
    finalists' final scores beside."""
    from matplotlib.figure import Figure

    rows = _layout_rows(result)
    fig = Figure(figsize=(8, 3.6))
    ax, ax2 = fig.subplots(1, 2, gridspec_kw={"width_ratios": [3, 1]})
    if result.rounds:
        r0 = sorted(rows, key=lambda r: -float(r["score_r0"]))
        x = np.arange(1, len(r0) + 1)
        sc = ax.scatter(
            x, [float(r["score_r0"]) for r in r0], c=[r["rounds"] for r in r0], s=6, cmap="viridis"
        )
        fig.colorbar(sc, ax=ax, label="rounds reached")
        ax.set_xscale("log")
    ax.set_xlabel("rank in round 0")
    ax.set_ylabel("validation score, round 0")
    ax.set_title(f"{len(result.universe)} layouts", fontsize=9)
    finals = [r for r in rows if r["final_score"] != ""]
    finals.sort(key=lambda r: -float(r["final_score"]))
    ax2.barh(range(len(finals)), [float(r["final_score"]) for r in finals], color="tab:orange")
    ax2.set_yticks(range(len(finals)), [r["layout"] for r in finals], fontsize=6)
    ax2.invert_yaxis()
    ax2.set_xlabel("final validation score")
    ax2.set_title("finalists", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=FIGURE_DPI, metadata={"Software": None})


def _fmt(v: Any) -> str:
    return f"{v:.2f}" if isinstance(v, float) else str(v)


def _summary(config: DesignConfig, seed: int, result: DesignResult, costs: list[dict[str, Any]]) -> str:
    h = config.halving
    rec = result.records
    robot = config.scene.robot
    slots = ", ".join(str(i) for i, b in enumerate(result.layout) if b == "1")
    n_final = sum(1 for k in rec if k.startswith("final:"))
    lines = [
        "# mkalpha design",
        "",
        f"Robot: diameter {robot.diameter_m} m, {config.slots} slots, {config.n_sensors} sensors, "
        f"sensor range {robot.sensor_cutoff_m} m; arena {config.scene.arena} "
        f"(seed {config.scene.arena_seed}), "
        f"{config.steps} decisions per episode; seed {seed}; budget {config.budget}"
        + (
            f", sized for {config.minutes:g} minutes at {config.decisions_per_second:g} decisions/s"
            if config.minutes
            else ""
        )
        + ".",
        "",
        f"**Best layout `{result.layout}`** (slots {slots}), "
        f"table `{''.join(map(str, result.table))}`, final validation score {result.score:.2f}.",
        "",
        f"All {len(result.universe)} layouts entered; {len(result.rounds)} rounds of successive halving, "
        f"then the full ceiling search ({h.final_evaluations} evaluations of {h.final_runs} episodes) "
        f"for the last {n_final}.",
        "",
        "## Cost per round",
        "",
        "| stage | layouts | kept | evaluations per layout | episodes per evaluation | validation episodes "
        "| training evaluations | validation evaluations | best score | cut-off score |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for c in costs:
        cells = [c["stage"], c["layouts"], c["keep"], c["evaluations"], c["runs"], c["validation_runs"]]
        cells += [c["training_evaluations"], c["validation_evaluations"], c["best_score"], c["cut_score"]]
        lines.append("| " + " | ".join(_fmt(v) for v in cells) + " |")
    train = sum(int(c["training_evaluations"]) for c in costs)
    val = sum(int(c["validation_evaluations"]) for c in costs)
    n_conf = sum(1 for k in rec if k.startswith("confirm:"))
    lines += [
        "",
        f"In all: {train} training evaluations (counted as the GP counts them), {val} validation "
        f"evaluations, {n_conf * h.confirm_runs} confirmation episodes; "
        f"{config.planned_decisions()} decisions and {config.planned_jobs()} layout jobs planned before "
        f"the cache ({config.planned_seconds() / 60:.1f} minutes at the fixed rates of "
        f"{config.decisions_per_second:g} decisions/s and {config.seconds_per_layout:g} s per layout job).",
        "",
        "## Noise",
        "",
    ]
    round0 = {e["layout"]: float(e["score"]) for k, e in rec.items() if k.startswith("r0:")}
    repeated = {e["layout"]: float(e["score"]) for k, e in rec.items() if k.startswith("repeat:")}
    noise = noise_figures(round0, repeated)
    lines += [
        f"- Mirror-image pairs in round 0: {noise['mirror_pairs']} pairs, absolute score difference "
        f"mean {noise['mirror_mean_abs_diff']:.2f}, sd {noise['mirror_sd_abs_diff']:.2f}.",
        f"- Round 0 repeated on other episodes for {noise['repeat_layouts']} layouts: mean absolute "
        f"difference {noise['repeat_mean_abs_diff']:.2f}, rank correlation {noise['repeat_spearman']:.2f}.",
        "",
        "## Finalists",
        "",
        f"Confirmed on {h.confirm_runs} test episodes (seed purpose `evaluate`) in each fidelity.",
        "",
        "| layout | final validation score | wheeled test fitness | planar test fitness | table |",
        "| --- | --- | --- | --- | --- |",
    ]
    finals = sorted((e for k, e in rec.items() if k.startswith("final:")), key=lambda e: -float(e["score"]))
    for e in finals:
        g = e["layout"]
        w, p = rec[f"confirm:wheeled:{g}"], rec[f"confirm:planar:{g}"]
        lines.append(
            f"| `{g}` | {float(e['score']):.2f} | {w['fitness']:.2f} (sd {w['sd']:.2f}) "
            f"| {p['fitness']:.2f} (sd {p['sd']:.2f}) | `{''.join(map(str, e['table']))}` |"
        )
    lines += [
        "",
        "Files: `layout.json`, `best_controller.json`, `scene.xml`, `mkalpha_controller.h`, "
        "`layouts.csv`, `rounds.csv`, `ranking.png`; the method is docs/ceiling-and-design.md.",
        "",
    ]
    return "\n".join(lines)


def write_outputs(
    out: Path, config: DesignConfig, seed: int, result: DesignResult, timing: dict[str, Any]
) -> None:
    """Write the run's files (see the module docstring)."""
    from mkalpha_mj.controllers.files import Controller, save_controller
    from mkalpha_mj.export.controller import write_header
    from mkalpha_mj.mjcf import builder as mjcf
    from mkalpha_mj.world.arenas import scene_arena

    scene = replace(config.scene, layout=result.layout)
    layout = scene.sensor_layout
    atomic_write_text(out / "layout.json", json.dumps(layout.to_json(), indent=2) + "\n")
    rec = result.records
    costs = round_costs(result)
    provenance = {
        "seed": int(seed),
        "budget": config.budget,
        "kind": "design",
        "evaluations": sum(int(c["training_evaluations"]) for c in costs),
        "score": result.score,
        "confirm_wheeled": rec[f"confirm:wheeled:{result.layout}"]["fitness"],
        "confirm_planar": rec[f"confirm:planar:{result.layout}"]["fitness"],
        "robot": scene.robot.to_json(),
        "scene": scene.to_json(),
        "scene_key": scene.key,
    }
    controller = Controller.from_table(result.table, layout, provenance, robot=scene.robot)
    save_controller(controller, out / "best_controller.json")
    write_header(controller, out)
    spec = mjcf.scene_spec(layout, scene_arena(scene), config=scene.robot)
    atomic_write_text(out / "scene.xml", spec.to_xml())
    rows = _layout_rows(result)
    columns = list(rows[0]) if rows else ["layout"]
    atomic_write_text(out / "layouts.csv", _csv(rows, columns))
    atomic_write_text(out / "rounds.csv", _csv(costs, list(costs[0]) if costs else ["stage"]))
    _figure(out / "ranking.png", result)
    atomic_write_text(out / "summary.md", _summary(config, seed, result, costs))
    timing = {**timing, "wall_s_this_session": result.wall_s}
    atomic_write_text(out / "timing.json", json.dumps(timing, indent=2, sort_keys=True, default=str) + "\n")
