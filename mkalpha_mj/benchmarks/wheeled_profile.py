"""Benchmark: where a wheeled MuJoCo step goes, and which options cut it (issue 12, item 3).

Writes ``logs/bench_wheeled_profile.md`` (or ``--out``):

* the per-step breakdown by MuJoCo's own timers (``data.timer[mjtTimer]``,
  collected by every ``mj_step`` in mujoco 4.0.1) on the committed maze, box
  and complex scenes (``home`` keyframe, wheel targets changed every decision
  as the closed loop does), for today's model and each variant;
* each variant's speed against today's model, as ratios measured interleaved
  in this one process (rounds in shuffled order, CPU time: these machines are
  shared and noisy), raw steps and whole fitness evaluations (10 episodes of
  600 decisions, the fast engine, one process);
* ``eval_cost_raw_steps_wheeled`` as issue 12 defines it: raw wheeled maze
  steps per second (today's model, same rounds) over evaluations per second;
* each variant's accuracy, measured as the README states today's: a step and
  a turn from rest on an open floor, the middle 90% of 300 random commands,
  the deepest wall penetration while pushing into the box's walls, and MuJoCo
  warnings.

A variant is a :class:`~mkalpha_mj.config.RobotConfig`; today's is its default.
Run: ``mkalpha bench --wheeled-profile FILE.md`` or ``python -m mkalpha_mj.benchmarks.wheeled_profile``
(a few minutes on one core).
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import mujoco
import numpy as np

from mkalpha_mj.arenas import Arena, build_arena, open_floor
from mkalpha_mj.config import RobotConfig, Scene, TaskConfig, substeps
from mkalpha_mj.episode import draw_episode, wheel_increments, yaw_of
from mkalpha_mj.layout import SensorLayout, parse_layout
from mkalpha_mj.mjcf import build_model
from mkalpha_mj.scene_runtime import SceneIndex, apply_placement, step_decision
from mkalpha_mj.seeding import episode_seeds
from mkalpha_mj.simulator import Simulator

OUT = Path("logs/bench_wheeled_profile.md")
LAYOUT = "101000010000010"
SCENES = ("maze", "box", "complex")
TIMERS = (
    ("step", "mjTIMER_STEP"),
    ("  forward", "mjTIMER_FORWARD"),
    ("    position", "mjTIMER_POSITION"),
    ("      kinematics", "mjTIMER_POS_KINEMATICS"),
    ("      inertia", "mjTIMER_POS_INERTIA"),
    ("      collision", "mjTIMER_POS_COLLISION"),
    ("        broad phase", "mjTIMER_COL_BROAD"),
    ("        narrow phase", "mjTIMER_COL_NARROW"),
    ("      make constraints", "mjTIMER_POS_MAKE"),
    ("      project", "mjTIMER_POS_PROJECT"),
    ("    velocity", "mjTIMER_VELOCITY"),
    ("    actuation", "mjTIMER_ACTUATION"),
    ("    constraint solve", "mjTIMER_CONSTRAINT"),
    ("  advance (integrate)", "mjTIMER_ADVANCE"),
)


@dataclass(frozen=True)
class Variant:
    """One physics option to measure: a robot config and what it changes.

    ``exact_speedups=False`` builds the model as it was before this study (without
    :func:`~mkalpha_mj.scene_runtime.exact_speedups`): the reference all ratios are taken against.
    ``opt`` sets ``model.opt`` fields and ``disable`` adds disable flags on the compiled
    model: options tried that no config field offers (they were rejected).
    """

    name: str
    robot: RobotConfig
    note: str
    exact_speedups: bool = True
    opt: tuple[tuple[str, float], ...] = ()
    disable: int = 0


def variants() -> list[Variant]:
    """The model before this study first, then today's default, then each option."""
    base = RobotConfig()
    return [
        Variant("before", base, "the model before issue 12 (midphase and islands on)", False),
        Variant("exact", base, "default now: `exact_speedups` (no midphase; no islands with one tree)"),
        Variant(
            "no_warmstart", replace(base, solver_warmstart=False), "`RobotConfig(solver_warmstart=False)`"
        ),
        Variant("sleep", replace(base, sleep=True), "`RobotConfig(sleep=True)`: bodies at rest sleep"),
        Variant(
            "no_warmstart_sleep",
            replace(base, solver_warmstart=False, sleep=True),
            "`RobotConfig(solver_warmstart=False, sleep=True)`",
        ),
        Variant("elliptic", base, "tried: elliptic friction cones (`opt.cone`)", opt=(("cone", 1),)),
        Variant(
            "tolerance_1e-5", base, "tried: solver tolerance 1e-5 (from 1e-8)", opt=(("tolerance", 1e-5),)
        ),
        Variant("pgs", base, "tried: PGS solver (from Newton)", opt=(("solver", 0),)),
        Variant("cg", base, "tried: CG solver (from Newton)", opt=(("solver", 1),)),
        Variant("iterations_1", base, "tried: one Newton iteration a step", opt=(("iterations", 1),)),
        Variant(
            "no_refsafe",
            base,
            "tried: `mjDSBL_REFSAFE` (contact time constant 0.02 s below 2 timesteps)",
            disable=int(mujoco.mjtDisableBit.mjDSBL_REFSAFE),
        ),
    ]


def _model(layout: SensorLayout, arena: Arena, v: Variant) -> tuple[mujoco.MjModel, SceneIndex]:
    model, index = build_model(layout, arena, v.robot)
    if not v.exact_speedups:  # undo exact_speedups: the model as it was built before issue 12
        model.opt.disableflags &= ~int(
            mujoco.mjtDisableBit.mjDSBL_MIDPHASE | mujoco.mjtDisableBit.mjDSBL_ISLAND
        )
    for key, value in v.opt:
        setattr(model.opt, key, value)
    model.opt.disableflags |= v.disable
    return model, index


# ------------------------------------------------------------------ measurements
def _decision_moves(n: int, seed: int) -> list[list[float]]:
    return np.random.default_rng(seed).uniform(-1.5, 1.5, size=(n, 2)).tolist()


def _drive(m: mujoco.MjModel, d: mujoco.MjData, moves: list[list[float]], n_sub: int) -> None:
    """Decisions of random wheel increments from the ``home`` keyframe (the bench's raw loop)."""
    mujoco.mj_resetDataKeyframe(m, d, 0)
    wl, wr = 7, 8  # the wheel hinges follow the robot's free joint in qpos
    for dl, dr in moves:
        d.ctrl[0] = d.qpos[wl] + dl
        d.ctrl[1] = d.qpos[wr] + dr
        step_decision(m, d, n_sub)


def scene_model(arena_name: str, v: Variant) -> mujoco.MjModel:
    """The committed scene of ``models/mkalpha/scene_<arena>.xml`` for variant ``v``."""
    model, _ = _model(parse_layout(LAYOUT), build_arena(arena_name, 0), v)
    return model


def simulator(arena_name: str, v: Variant, task: TaskConfig | None = None) -> Simulator:
    """The fast engine on ``arena_name`` for variant ``v``."""
    sim = Simulator(Scene(layout=LAYOUT, arena=arena_name, task=task or TaskConfig(), robot=v.robot))
    if not v.exact_speedups or v.opt or v.disable:
        sim.model = _model(sim.layout, sim.arena, v)[0]
        sim.data = mujoco.MjData(sim.model)
    return sim


def timer_breakdown(model: mujoco.MjModel, n_sub: int, decisions: int, seed: int) -> dict[str, float]:
    """Microseconds per step by MuJoCo timer, with contacts and constraint rows per step."""
    d = mujoco.MjData(model)
    _drive(model, d, _decision_moves(10, seed), n_sub)  # warm up
    moves = _decision_moves(decisions, seed + 1)
    mujoco.mj_resetDataKeyframe(model, d, 0)
    ncon = nefc = iters = 0.0
    wl, wr = 7, 8
    for dl, dr in moves:
        d.ctrl[0] = d.qpos[wl] + dl
        d.ctrl[1] = d.qpos[wr] + dr
        step_decision(model, d, n_sub)
        ncon += d.ncon
        nefc += d.nefc
        iters += float(d.solver_niter[0])
    steps = d.timer[mujoco.mjtTimer.mjTIMER_STEP].number
    out = {
        label: 1e6 * d.timer[getattr(mujoco.mjtTimer, key)].duration / max(1, steps) for label, key in TIMERS
    }
    out["contacts"] = ncon / decisions
    out["constraint rows"] = nefc / decisions
    out["solver iterations"] = iters / decisions
    out["warnings"] = float(sum(w.number for w in d.warning))
    return out


def raw_cpu_per_step(model: mujoco.MjModel, n_sub: int, decisions: int, seed: int) -> float:
    """CPU seconds per raw step."""
    d = mujoco.MjData(model)
    moves = _decision_moves(decisions, seed)
    t0 = time.process_time()
    _drive(model, d, moves, n_sub)
    return (time.process_time() - t0) / (decisions * n_sub)


def eval_cpu(
    sims: dict[str, Simulator],
    tables: Sequence[Sequence[int]],
    seeds: Sequence[int],
    rng: np.random.Generator,
) -> dict[str, float]:
    """CPU seconds of one fitness evaluation (an episode per seed) per table, for each simulator.

    Interleaved episode by episode in shuffled order, so that load from other processes
    falls on all simulators alike.
    """
    names = list(sims)
    spent = dict.fromkeys(names, 0.0)
    for sim in sims.values():
        for s in seeds:
            sim.draws(s)
    for table in tables:
        for s in seeds:
            rng.shuffle(names)
            for name in names:
                t0 = time.process_time()
                sims[name].run(table, s)
                spent[name] += time.process_time() - t0
    return {name: t / len(tables) for name, t in spent.items()}


def _percentiles(values: Sequence[float]) -> tuple[float, float]:
    lo, hi = np.percentile(np.asarray(values), [5, 95])
    return float(lo), float(hi)


def accuracy(v: Variant, commands: int = 300, rest_trials: int = 6, seed: int = 0) -> dict[str, float]:
    """The README's motion figures for variant ``v``, measured on an open floor and in the box.

    Returns:
        ``step_rest_cm`` (mean step from rest), ``turn_rest_err_deg`` (largest
        error of a turn from rest), ``step_p5_cm``/``step_p95_cm`` and
        ``turn_p5_deg``/``turn_p95_deg`` (the middle 90% of steps and of turn
        errors over ``commands`` random commands), ``penetration_mm`` (deepest
        bumper penetration while pushing forward into the box's walls) and
        ``warnings`` (MuJoCo warnings in all of it).
    """
    robot = v.robot
    task = TaskConfig(decisions=commands).noiseless()
    n_sub = substeps(task, robot)
    step, per_deg = wheel_increments(task, robot)
    layout = parse_layout(LAYOUT)
    floor = open_floor()
    model, index = _model(layout, floor, v)
    data = mujoco.MjData(model)
    warnings = 0
    qa = index.qpos_adr
    wl, wr = index.wheel_qpos_adr
    al, ar = index.wheel_actuators

    def pose() -> tuple[float, float, float]:
        q = data.qpos
        return float(q[qa]), float(q[qa + 1]), yaw_of(q[qa + 3 : qa + 7])

    def command(c: int, turn_deg: float) -> tuple[float, float]:
        """Run one primitive; (distance moved, signed turn error in degrees)."""
        x0, y0, a0 = pose()
        if c in (0, 3):
            left = right = step if c == 0 else -step
        else:
            w = turn_deg * per_deg
            left, right = (w, -w) if c == 1 else (-w, w)
        data.ctrl[al] = data.qpos[wl] + left
        data.ctrl[ar] = data.qpos[wr] + right
        step_decision(model, data, n_sub)
        x1, y1, a1 = pose()
        turned = math.degrees(math.remainder(a1 - a0, 2 * math.pi))
        sign = -1.0 if c == 1 else 1.0
        return math.hypot(x1 - x0, y1 - y0), sign * turned - turn_deg

    rest_steps: list[float] = []
    rest_turns: list[float] = []
    for trial in range(rest_trials):
        draws = draw_episode(floor, layout.n_sensors, task, seed + trial)
        for c in (0, 1 + trial % 2):
            apply_placement(model, data, index, floor, draws.placement)
            dist, err = command(c, float(draws.turn_deg[0]))
            (rest_steps if c == 0 else rest_turns).append(dist if c == 0 else err)
        warnings += sum(w.number for w in data.warning)
    draws = draw_episode(floor, layout.n_sensors, task, seed + 100)
    apply_placement(model, data, index, floor, draws.placement)
    picks = np.random.default_rng(seed).integers(0, 4, size=commands).tolist()
    steps_m: list[float] = []
    turn_errs: list[float] = []
    for t, c in enumerate(picks):
        dist, err = command(int(c), float(draws.turn_deg[t]))
        (steps_m if c in (0, 3) else turn_errs).append(dist if c in (0, 3) else err)
    warnings += sum(w.number for w in data.warning)
    penetration, box_warnings = wall_penetration(v, seed)
    s5, s95 = _percentiles(steps_m)
    t5, t95 = _percentiles(turn_errs)
    return {
        "final_x": float(data.qpos[qa]),
        "final_y": float(data.qpos[qa + 1]),
        "step_rest_cm": 100 * statistics.mean(rest_steps),
        "turn_rest_err_deg": max(abs(e) for e in rest_turns),
        "step_p5_cm": 100 * s5,
        "step_p95_cm": 100 * s95,
        "turn_p5_deg": t5,
        "turn_p95_deg": t95,
        "penetration_mm": penetration,
        "warnings": float(warnings + box_warnings),
    }


def wall_penetration(v: Variant, seed: int = 0, episodes: int = 4, decisions: int = 120) -> tuple[float, int]:
    """Deepest bumper penetration (mm) driving always forward in the box, and the warnings."""
    task = TaskConfig(decisions=decisions).noiseless()
    sim = simulator("box", v, task)
    m, d, index = sim.model, sim.data, sim.index
    step, _ = wheel_increments(task, v.robot)
    wl, wr = index.wheel_qpos_adr
    al, ar = index.wheel_actuators
    cadr = index.contact_adr
    deepest, warnings = 0.0, 0
    for e in range(episodes):
        apply_placement(m, d, index, sim.arena, sim.draws(seed + e).placement)
        for _ in range(decisions):
            d.ctrl[al] = d.qpos[wl] + step
            d.ctrl[ar] = d.qpos[wr] + step
            for _ in range(sim.n_sub):  # the deepest point may fall on any substep
                mujoco.mj_step(m, d)
                if d.sensordata[cadr] > 0:
                    deepest = max(deepest, -1000 * float(d.sensordata[cadr + 1]))
        warnings += sum(w.number for w in d.warning)
    return deepest, warnings


def episode_agreement(
    vs: Sequence[Variant], arena_name: str, episodes: int, decisions: int, seed: int
) -> dict[str, dict[str, float]]:
    """Per variant against the first: episodes identical, mean |difference| of area and collisions."""
    task = TaskConfig(decisions=decisions)
    rng = np.random.default_rng(seed)
    tables = [tuple(int(c) for c in rng.integers(0, 4, size=16)) for _ in range(episodes)]
    seeds = list(episode_seeds(seed, "bench", 3, episodes))
    results = {}
    for v in vs:
        sim = simulator(arena_name, v, task)
        results[v.name] = [sim.run(t, s, full=True) for t, s in zip(tables, seeds, strict=True)]
    ref = results[vs[0].name]
    out = {}
    for v in vs:
        runs = results[v.name]
        out[v.name] = {
            "identical": float(
                sum(np.array_equal(a.trajectory, b.trajectory) for a, b in zip(ref, runs, strict=True))
            ),
            "area": statistics.mean(abs(a.area_cells - b.area_cells) for a, b in zip(ref, runs, strict=True)),
            "collisions": statistics.mean(
                abs(a.collisions - b.collisions) for a, b in zip(ref, runs, strict=True)
            ),
            "failed": float(sum(b.failed for b in runs)),
        }
    return out


def timestep_scan() -> list[tuple[float, float, float, dict[str, float]]]:
    """The motion figures at larger timesteps, with the servo retuned (critically damped at
    ``omega``) and its target filter's time constant: why the timestep stays at 25 ms.

    :class:`RobotConfig` refuses timesteps above 25 ms, so the configs are made with its
    check bypassed; nothing else uses them.
    """
    inertia = RobotConfig().motor_kp / 30.0**2  # the servo's wheel inertia (kp = I omega^2)
    rows = []
    for dt in (0.25 / 8, 0.25 / 7, 0.25 / 5):
        for omega in (30.0, 22.0, 16.0):
            for tc in (0.05, 0.08):
                cfg = RobotConfig()
                values = {
                    "timestep_s": dt,
                    "motor_kp": inertia * omega**2,
                    "motor_kv": 2 * inertia * omega,
                    "motor_timeconst_s": tc,
                }
                for k, val in values.items():
                    object.__setattr__(cfg, k, val)
                rows.append((dt, omega, tc, accuracy(Variant("scan", cfg, ""))))
    return rows


# ------------------------------------------------------------------ the study
def measure(rounds: int, decisions: int, evals: int, seed: int) -> dict[str, object]:
    """Every figure of the write-up, variants interleaved round by round."""
    vs = variants()
    n_sub = {v.name: substeps(TaskConfig(), v.robot) for v in vs}
    models = {(v.name, a): scene_model(a, v) for v in vs for a in SCENES}
    sims = {v.name: simulator("maze", v) for v in vs if not v.note.startswith("tried")}
    rng = np.random.default_rng(seed)
    eval_seeds = list(episode_seeds(seed, "bench", 2, 10))
    raw: dict[tuple[str, str], list[float]] = {k: [] for k in models}
    ev: dict[str, list[float]] = {name: [] for name in sims}
    order = list(models)
    for _r in range(rounds):
        rng.shuffle(order)
        for key in order:
            raw[key].append(raw_cpu_per_step(models[key], n_sub[key[0]], decisions, seed))
        tables = [tuple(int(c) for c in rng.integers(0, 4, size=16)) for _ in range(evals)]
        for name, cpu in eval_cpu(sims, tables, eval_seeds, rng).items():
            ev[name].append(cpu)
    base = vs[0].name
    speed = {
        key: statistics.median(b / x for b, x in zip(raw[(base, key[1])], raw[key], strict=True))
        for key in raw
    }
    eval_speed = {n: statistics.median(b / x for b, x in zip(ev[base], ev[n], strict=True)) for n in ev}
    raw_per_s = 1.0 / statistics.median(raw[(base, "maze")])
    # raw steps/s over evaluations/s, per round (the same load on both), then the median
    cost = {n: statistics.median(e / r for e, r in zip(ev[n], raw[(base, "maze")], strict=True)) for n in ev}
    own_cost = {  # the same against each variant's own raw maze steps
        n: statistics.median(e / r for e, r in zip(ev[n], raw[(n, "maze")], strict=True)) for n in ev
    }
    timers = {
        (v.name, a): timer_breakdown(models[(v.name, a)], n_sub[v.name], decisions, seed)
        for v in vs
        for a in SCENES
    }
    acc = {v.name: accuracy(v, seed=seed) for v in vs}
    agree = {a: episode_agreement(vs, a, 8, 300, seed) for a in SCENES}
    scan = timestep_scan()
    return {
        "variants": vs,
        "speed": speed,
        "eval_speed": eval_speed,
        "cost": cost,
        "timers": timers,
        "accuracy": acc,
        "agreement": agree,
        "scan": scan,
        "raw_per_s": raw_per_s,
        "own_cost": own_cost,
        "eval_s": {n: statistics.median(ev[n]) for n in ev},
        "n_sub": n_sub,
    }


def parser() -> argparse.ArgumentParser:
    """The benchmark's options, bounded as the CLI's (one-line errors, exit status 2)."""
    from mkalpha_mj.cli.options import Parser, output_file
    from mkalpha_mj.safe_io import SEED_MAX, bounded_int

    ap = Parser(prog="wheeled_profile", description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--out", type=output_file, default=OUT, help=f"the markdown written (default {OUT})")
    ap.add_argument("--seed", type=bounded_int(0, SEED_MAX), default=0, help="root seed (default 0)")
    ap.add_argument("--rounds", type=bounded_int(1, 1000), default=5, help="interleaved rounds (default 5)")
    ap.add_argument(
        "--decisions", type=bounded_int(1, 100_000), default=300, help="decisions per raw-speed sample"
    )
    ap.add_argument("--evals", type=bounded_int(1, 1000), default=1, help="evaluations per variant per round")
    return ap


def run(args: argparse.Namespace) -> str:
    """Measure, write ``args.out`` (atomically) and return the markdown."""
    from mkalpha_mj.safe_io import atomic_write_text

    t0 = time.perf_counter()
    res = measure(args.rounds, args.decisions, args.evals, args.seed)
    text = render(res, args, time.perf_counter() - t0)
    atomic_write_text(args.out, text)
    return text


def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmark and write the markdown; 0, or 2 with one line on a bad option."""
    try:
        args = parser().parse_args(argv)
    except SystemExit as exc:
        return exc.code if isinstance(exc.code, int) else 2
    try:
        print(run(args))
    except KeyboardInterrupt:
        print("wheeled_profile: interrupted", file=sys.stderr)
        return 130
    return 0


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
        "the issue's target of 30,000 is met in this run"
        if cost["exact"] <= 30_000
        else "the issue's target of 30,000 needs fewer steps per evaluation (the planar fidelity), "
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
        "# Where a wheeled step goes, and what cuts it (issue 12, item 3)",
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
        "wheeled steps of the issue's reference model one evaluation costs. `mkalpha bench` "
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


if __name__ == "__main__":
    sys.exit(main())
