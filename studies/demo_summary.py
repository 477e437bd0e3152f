"""The demo's figure and ``demo_summary.md`` (:mod:`studies.demo`; docs/decisions.md D14, D24).

Turns what the demo's stages found (:class:`studies.demo.Demo`: its stages' lines and wall times,
its notes) into ``demo.png`` (:func:`figure`: the GP run's fitness curve and the best controller
per arena) and ``DIR/demo_summary.md`` (:func:`write_summary`: one section per stage that ran).
Runs nothing.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from pathlib import Path

    from studies.demo import Demo

__all__ = ["figure", "write_summary"]


def figure(demo: Demo) -> None:
    """``demo.png``: the GP run's fitness curve, and the best controller per arena."""
    from matplotlib.figure import Figure

    hist = demo.notes["gp"]["history"]
    means = demo.notes["unseen"]["means"]
    fig = Figure(figsize=(9, 3.4))
    a, b = fig.subplots(1, 2)
    ge = [float(r["generation_equivalent"]) for r in hist]
    a.plot(ge, [float(r["best_fitness"]) for r in hist], label="best")
    a.plot(ge, [float(r["mean_fitness"]) for r in hist], label="population mean")
    a.set_xlabel("generation equivalents (50 evaluations)")
    task = demo.notes["gp"]["task"]
    a.set_ylabel(f"fitness ({task.area_weight:g} x cells - {task.collision_penalty:g} x collisions)")
    a.set_title("GP run (training maze)", fontsize=10)
    a.legend(fontsize=8)
    labels = [f"{m['arena']} {m['arena_seed']}" for m in means]
    xs = range(len(means))
    b.bar([x - 0.2 for x in xs], [m["area_cells"] for m in means], 0.4, label="area (cells)")
    b2 = b.twinx()
    b2.bar([x + 0.2 for x in xs], [m["collisions"] for m in means], 0.4, color="tab:red", label="collisions")
    b.set_xticks(list(xs), labels, fontsize=8)
    b.set_ylabel(f"area covered (cells of {task.cell_m * 100:g} cm)")
    b2.set_ylabel("collisions", color="tab:red")
    b.legend(handles=[*b.get_legend_handles_labels()[0], *b2.get_legend_handles_labels()[0]], fontsize=8)
    b.set_title(f"best controller, {demo.notes['unseen']['steps']} decisions", fontsize=10)
    fig.tight_layout()
    fig.savefig(demo.out / "demo.png", dpi=100)


def write_summary(demo: Demo, argv: Sequence[str]) -> Path:
    """``DIR/demo_summary.md``: the stages, their wall times and what each produced."""
    lay, gp_ = demo.notes.get("layout"), demo.notes.get("gp")
    lines = [
        "# Demo: the whole pipeline at a small budget",
        "",
        f"`python studies/demo.py {' '.join(argv)}` (seed {demo.seed}, budget `{demo.budget}`), "
        f"{sum(s for _, s, _ in demo.stages):.0f} s in all on {os.cpu_count()} cores (load average "
        f"{os.getloadavg()[0]:.1f} at the end). A small budget: these numbers show the pipeline "
        "working, they are not the studies' results.",
        "",
        "| stage | wall time (s) | result |",
        "| --- | --- | --- |",
    ]
    lines += [f"| {i}. {n} | {s:.1f} | {r} |" for i, (n, s, r) in enumerate(demo.stages, start=1)]
    if lay:
        lines += [
            "",
            f"## 1. Sensor layout (`ga/`, GA budget `{lay['ga_budget']}`)",
            "",
            f"Handed on: `{lay['genome']}` ({lay['angles']} deg), {lay['why']}. The paper's genome "
            f"is {'' if lay['paper_optimal'] else 'not '}among this run's fixed_count optima "
            "(with our stated region weights; see `logs/ga_sensor_layout/summary.md`).",
            "",
            "| variant | GA best | fitness | exact optimum |",
            "| --- | --- | --- | --- |",
        ]
        lines += [f"| {v} | `{g}` | {f:.4f} | {o:.4f} |" for v, g, f, o in lay["variants"]]
    if gp_:
        c = gp_["controller"]
        lines += [
            "",
            "## 2. GP run (`gp/`, `evolution.rrd`)",
            "",
            f"`{gp_['command']}`",
            "",
            f"Best after {gp_['evaluations']} evaluations ({gp_['evaluations'] // 50} generation "
            f"equivalents of 50): fitness {gp_['fitness']:.1f}, area {gp_['area']:.1f} cells of "
            f"{gp_['task'].cell_m * 100:g} cm and "
            f"{gp_['collisions']:.1f} collisions per episode of {demo.steps} "
            "decisions (mean of the fitness episodes; the paper's best covers 254 in 600 decisions "
            "after 1000 generation equivalents).",
            "",
            f"- expression: `{c.expr}`",
            f"- table (percepts 0..15): `{''.join(map(str, c.table))}`",
        ]
    if "unseen" in demo.notes:
        u = demo.notes["unseen"]
        lines += [
            "",
            f"## 3. Arenas it never saw (`unseen_arenas.csv`, {u['runs']} runs x {u['steps']} decisions)",
            "",
            "![demo](demo.png)",
            "",
            "| arena | seed | what | area (cells) | area (m2) | collisions | fitness |",
            "| --- | --- | --- | --- | --- | --- | --- |",
        ]
        lines += [
            f"| {m['arena']} | {m['arena_seed']} | {m['what']} | {m['area_cells']:.1f} | "
            f"{m['area_m2']:.4f} | {m['collisions']:.2f} | {m['fitness']:.1f} |"
            for m in u["means"]
        ]
        lines += [
            "",
            "`mkalpha evaluate gp/best_controller.json --arena A --arena-seed S --json` gives the same.",
        ]
    if "record" in demo.notes:
        r = demo.notes["record"]
        lines += [
            "",
            "## 4. Recording (`episode.rrd`)",
            "",
            f"{r['steps']} decisions in {r['arena']}: {r['area']} cells, {r['collisions']} collisions. "
            f"Open with `mkalpha view episode.rrd` (evolution: `mkalpha view evolution.rrd`). "
            f"Screenshot: {r['screenshot']}.",
        ]
        if (demo.out / "episode.png").is_file():
            lines += ["", "![episode](episode.png)"]
    if "firmware" in demo.notes:
        f = demo.notes["firmware"]
        lines += ["", f"## 5. Firmware (`{f['header']}`)", ""]
        if f["sizes"]:
            lines += ["| firmware | flash (bytes) | static SRAM (bytes) |", "| --- | --- | --- |"]
            lines += [f"| {e} | {fl} | {s} |" for e, fl, s in f["sizes"]]
        else:
            lines.append(f"Build {f['build']}.")
    path = demo.out / "demo_summary.md"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path
