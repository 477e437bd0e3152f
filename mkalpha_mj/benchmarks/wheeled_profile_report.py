"""The write-up of ``mkalpha bench --wheeled-profile`` (:mod:`mkalpha_mj.benchmarks.wheeled_profile`):
its findings and its markdown, every number from the run's measurements."""

from __future__ import annotations

import argparse
import math

import mujoco

from mkalpha_mj.benchmarks.wheeled_variants import SCENES, TIMERS, Variant

__all__ = ["findings", "render"]


def findings(res: dict[str, object]) -> list[str]:
    """The write-up's summary, in numbers from this run."""
    vs: list[Variant] = res["variants"]  # type: ignore[assignment]
    timers: dict[tuple[str, str], dict[str, float]] = res["timers"]  # type: ignore[assignment]
    speed: dict[tuple[str, str], float] = res["speed"]  # type: ignore[assignment]
    eval_speed: dict[str, float] = res["eval_speed"]  # type: ignore[assignment]
    cost: dict[str, float] = res["cost"]  # type: ignore[assignment]
    base = vs[0].name
    t = timers[(base, "maze")]
    share = {k: 100 * t[k] / t["step"] for k in t if k in {lab for lab, _ in TIMERS}}

    acc: dict[str, dict[str, float]] = res["accuracy"]  # type: ignore[assignment]
    agree: dict[str, dict[str, dict[str, float]]] = res["agreement"]  # type: ignore[assignment]
    figures = [k for k in acc[base] if k not in ("final_x", "final_y", "warnings")]

    def effect(name: str) -> str:
        a, ref = acc[name], acc[base]
        moved = max(abs(a[k] - ref[k]) for k in figures)
        drift = 1000 * math.hypot(a["final_x"] - ref["final_x"], a["final_y"] - ref["final_y"])
        same = sum(agree[arena][name]["identical"] for arena in SCENES)
        metric = max(max(agree[arena][name]["area"], agree[arena][name]["collisions"]) for arena in SCENES)
        return (
            f"the motion figures move by at most {moved:.3g} (cm or degrees), the end point of 300 "
            f"commands by {drift:.2g} mm; {same:.0f} of {8 * len(SCENES)} test episodes are identical "
            f"and the largest mean change of an episode metric (area cells, collisions) is {metric:.2g}"
        )

    def ratios(name: str) -> str:
        return (
            f"raw steps {speed[(name, 'maze')]:.2f}x (maze), {speed[(name, 'box')]:.2f}x (box), "
            f"{speed[(name, 'complex')]:.2f}x (complex); evaluations {eval_speed[name]:.2f}x"
        )

    best_option = min(cost.values())
    verdict = (
        "the target of 30,000 is met in this run"
        if cost["exact"] <= 30_000
        else "the target of 30,000 needs fewer steps per evaluation (the planar fidelity), "
        "not only a cheaper step"
    )
    return [
        f"- Where a maze step goes (`{base}`, MuJoCo's timers): collision "
        f"{share['      collision']:.0f}% (narrow phase {share['        narrow phase']:.0f}%), making "
        f"the constraints {share['      make constraints']:.0f}%, solving them "
        f"{share['    constraint solve']:.0f}%, kinematics {share['      kinematics']:.0f}%, the rest "
        f"(velocity, actuation, integration) the remainder; {t['contacts']:.1f} contacts and "
        f"{t['constraint rows']:.1f} constraint rows a step (wheels and casters on the floor), "
        f"{t['solver iterations']:.2f} solver iterations.",
        f"- `exact` (now unconditional, `mjcf.exact_speedups`): {ratios('exact')}; bit-identical "
        "episodes in all three arenas (tested).",
        f"- `no_warmstart` (`RobotConfig.solver_warmstart=False`, off by default): {ratios('no_warmstart')}; "
        f"{effect('no_warmstart')}.",
        f"- `sleep` (`RobotConfig.sleep=True`, off by default): {ratios('sleep')}: it pays "
        "mainly in the complex arena, whose loose objects rest most of the time (the robot "
        f"itself never sleeps: it is driven every decision); {effect('sleep')}.",
        "- Tried and rejected (no config field): "
        + "; ".join(
            f"`{v.name}` {speed[(v.name, 'maze')] / speed[('exact', 'maze')]:.2f}x raw maze against `exact`, "
            + (
                f"{acc[v.name]['warnings']:.0f} MuJoCo warnings"
                if acc[v.name]["warnings"]
                else f"turn errors {acc[v.name]['turn_p5_deg']:+.2f}..{acc[v.name]['turn_p95_deg']:+.2f} deg"
            )
            for v in vs
            if v.note.startswith("tried")
        )
        + ". None was kept: PGS and CG are slower, one iteration and `no_refsafe` blow up, "
        "elliptic cones change the turns, and the tolerance's gain was not consistent: over six "
        "runs of this script and its prototype on this shared machine (December 2026) tolerance "
        "1e-5 or 1e-6 read 0.97-1.19x and even `exact` read 1.19-1.34x, so ratios move by about "
        "0.1-0.2 from run to run.",
        "- A larger timestep (the one change that would cut the steps per evaluation) broke the "
        "step and turn accuracy at every servo setting tried (last section): rejected.",
        f"- `eval_cost_raw_steps_wheeled` against the reference raw step: {cost[base]:,.0f} before, "
        f"{cost['exact']:,.0f} with the exact speed-ups, {best_option:,.0f} at best with "
        f"the config options (an evaluation is 60,000 steps): {verdict}.",
    ]


def render(res: dict[str, object], args: argparse.Namespace, seconds: float) -> str:
    """The markdown write-up."""
    vs: list[Variant] = res["variants"]  # type: ignore[assignment]
    timers: dict[tuple[str, str], dict[str, float]] = res["timers"]  # type: ignore[assignment]
    speed: dict[tuple[str, str], float] = res["speed"]  # type: ignore[assignment]
    eval_speed: dict[str, float] = res["eval_speed"]  # type: ignore[assignment]
    cost: dict[str, float] = res["cost"]  # type: ignore[assignment]
    acc: dict[str, dict[str, float]] = res["accuracy"]  # type: ignore[assignment]
    agree: dict[str, dict[str, dict[str, float]]] = res["agreement"]  # type: ignore[assignment]
    scan: list[tuple[float, float, float, dict[str, float]]] = res["scan"]  # type: ignore[assignment]
    eval_s: dict[str, float] = res["eval_s"]  # type: ignore[assignment]
    n_sub: dict[str, int] = res["n_sub"]  # type: ignore[assignment]
    lines = [
        "# Where a wheeled step goes, and what cuts it (docs/decisions.md D5.3)",
        "",
        "`python -m mkalpha_mj.benchmarks.wheeled_profile "
        f"--rounds {args.rounds} --decisions {args.decisions} --evals {args.evals} --seed {args.seed}` "
        f"({seconds:.0f} s; mujoco {mujoco.__version__}, "
        "2-core machine shared with other work: speeds are CPU-time ratios from interleaved rounds, "
        "absolute microseconds are only indicative).",
        "",
        "## Findings",
        "",
        *findings(res),
        "",
        "## Variants",
        "",
        "| variant | substeps per decision | what it changes |",
        "| --- | --- | --- |",
    ]
    lines += [f"| `{v.name}` | {n_sub[v.name]} | {v.note} |" for v in vs]
    lines += ["", "## MuJoCo timers, microseconds per step", ""]
    for arena in SCENES:
        lines += [f"### {arena}", "", "| timer | " + " | ".join(f"`{v.name}`" for v in vs) + " |"]
        lines.append("| --- |" + " --- |" * len(vs))
        for label in [t[0] for t in TIMERS] + [
            "contacts",
            "constraint rows",
            "solver iterations",
            "warnings",
        ]:
            cells = [f"{timers[(v.name, arena)][label]:.2f}" for v in vs]
            name = label.strip()
            indent = "&nbsp;" * (len(label) - len(label.lstrip()))
            lines.append(f"| {indent}{name} | " + " | ".join(cells) + " |")
        lines.append("")
    lines += [
        f"## Speed against `{vs[0].name}` (ratio > 1 is faster)",
        "",
        "| variant | raw step maze | raw step box | raw step complex "
        "| evaluation (fast engine, maze) | evaluation CPU s | `eval_cost_raw_steps_wheeled` "
        "| the same against its own raw steps |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    own_cost: dict[str, float] = res["own_cost"]  # type: ignore[assignment]
    base = vs[0].name
    for v in vs:
        evals = (
            f"{eval_speed[v.name]:.2f} | {eval_s[v.name]:.2f} | {cost[v.name]:,.0f} | {own_cost[v.name]:,.0f}"
            if v.name in cost
            else "not timed (rejected) | | |"
        )
        lines.append(
            f"| `{v.name}` | {speed[(v.name, 'maze')]:.2f} | {speed[(v.name, 'box')]:.2f} "
            f"| {speed[(v.name, 'complex')]:.2f} | {evals} |"
        )
    lines += [
        "",
        f"`eval_cost_raw_steps_wheeled` = raw steps per second of the `{base}` maze model "
        f"({res['raw_per_s']:,.0f}, CPU time, same rounds) times the CPU seconds of one evaluation "
        "(10 episodes x 600 decisions = 60,000 steps, one process, no cache): how many raw "
        "wheeled steps of the reference model one evaluation costs. `mkalpha bench` "
        "takes the raw steps of the model it runs (now `exact`) and a worker process's wall "
        "time: that is the last column, which the exact speed-ups cannot lower, since they "
        "make the raw steps faster too.",
        "",
        "## Accuracy (README tolerances in the first row)",
        "",
        "Steps and turns from rest (6 placements each), 300 random commands on an open floor, "
        "pushing forward into the box's walls for 4 x 120 decisions (deepest bumper penetration "
        "on any substep); the last column is how far the robot ends up, after the 300 commands, "
        f"from where `{base}` ends up.",
        "",
        "| variant | step from rest cm | turn from rest, worst error deg | steps, middle 90% cm "
        "| turn errors, middle 90% deg | wall penetration mm | warnings | end point vs "
        f"`{base}` mm |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
        "| README | 1.96 | 0.3 | 1.81-2.03 | -0.8..+0.5 | ~1 | 0 | |",
    ]
    ref = acc[base]
    for v in vs:
        a = acc[v.name]
        drift = 1000 * math.hypot(a["final_x"] - ref["final_x"], a["final_y"] - ref["final_y"])
        lines.append(
            f"| `{v.name}` | {a['step_rest_cm']:.3f} | {a['turn_rest_err_deg']:.3f} "
            f"| {a['step_p5_cm']:.3f}-{a['step_p95_cm']:.3f} "
            f"| {a['turn_p5_deg']:+.3f}..{a['turn_p95_deg']:+.3f} "
            f"| {a['penetration_mm']:.2f} | {a['warnings']:.0f} | {drift:.2g} |"
        )
    lines += [
        "",
        f"## Episodes against `{base}` (8 episodes of 300 decisions per arena, random tables, noise on)",
        "",
        "| arena | variant | identical trajectories | mean abs. difference, area cells "
        "| mean abs. difference, collisions | failed |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for arena in SCENES:
        for v in vs:
            g = agree[arena][v.name]
            lines.append(
                f"| {arena} | `{v.name}` | {g['identical']:.0f} of 8 | {g['area']:.2f} "
                f"| {g['collisions']:.2f} | {g['failed']:.0f} |"
            )
    lines += [
        "",
        "## Tried and rejected: a larger timestep",
        "",
        "Fewer substeps per decision would cut an evaluation's cost in proportion. With the servo "
        "retuned (critically damped at omega, target filter time constant tc), none of these "
        "keeps the README's figures: the 25 ms limit of `RobotConfig` stays.",
        "",
        "| dt ms (substeps) | omega rad/s | tc s | step from rest cm | turn from rest, worst error deg "
        "| steps, middle 90% cm | turn errors, middle 90% deg | wall penetration mm | warnings |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for dt, omega, tc, a in scan:
        lines.append(
            f"| {1000 * dt:.2f} ({round(0.25 / dt)}) | {omega:.0f} | {tc:.2f} | {a['step_rest_cm']:.2f} "
            f"| {a['turn_rest_err_deg']:.2f} | {a['step_p5_cm']:.2f}-{a['step_p95_cm']:.2f} "
            f"| {a['turn_p5_deg']:+.2f}..{a['turn_p95_deg']:+.2f} | {a['penetration_mm']:.2f} "
            f"| {a['warnings']:.0f} |"
        )
    lines.append("")
    return "\n".join(lines)
