"""Benchmark: where a wheeled MuJoCo step goes, and which options cut it (docs/decisions.md D5.3).

Writes ``logs/bench_wheeled_profile.md`` (or ``--out``):

* the per-step breakdown by MuJoCo's own timers (``data.timer[mjtTimer]``,
  collected by every ``mj_step`` in mujoco 4.0.1) on the committed maze, box
  and complex scenes (``home`` keyframe, wheel targets changed every decision
  as the closed loop does), for today's model and each variant;
* each variant's speed against today's model, as ratios measured interleaved
  in this one process (rounds in shuffled order, CPU time: these machines are
  shared and noisy), raw steps and whole fitness evaluations (10 episodes of
  600 decisions, the fast engine, one process);
* ``eval_cost_raw_steps_wheeled`` as docs/decisions.md D5 defines it: raw wheeled maze
  steps per second (today's model, same rounds) over evaluations per second;
* each variant's accuracy, measured as the README states today's: a step and
  a turn from rest on an open floor, the middle 90% of 300 random commands,
  the deepest wall penetration while pushing into the box's walls, and MuJoCo
  warnings.

A variant is a :class:`~mkalpha_mj.world.config.RobotConfig`; today's is its default.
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
from pathlib import Path

import mujoco
import numpy as np

from mkalpha_mj.benchmarks.wheeled_variants import SCENES, TIMERS, Variant, variants
from mkalpha_mj.mjcf.builder import build_model
from mkalpha_mj.mjcf.scene_runtime import SceneIndex, apply_placement, step_decision
from mkalpha_mj.sim.episode import draw_episode, wheel_increments, yaw_of
from mkalpha_mj.sim.simulator import Simulator
from mkalpha_mj.world.arenas import Arena, build_arena, open_floor
from mkalpha_mj.world.config import RobotConfig, Scene, TaskConfig, substeps
from mkalpha_mj.world.layout import SensorLayout, parse_layout
from mkalpha_mj.world.seeding import episode_seeds

OUT = Path("logs/bench_wheeled_profile.md")
LAYOUT = "101000010000010"
def _model(layout: SensorLayout, arena: Arena, v: Variant) -> tuple[mujoco.MjModel, SceneIndex]:
    model, index = build_model(layout, arena, v.robot)
    if not v.exact_speedups:  # undo exact_speedups: the model as it was built before docs/decisions.md D5.3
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
    from mkalpha_mj.util.safe_io import SEED_MAX, bounded_int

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
    from mkalpha_mj.benchmarks.wheeled_profile_report import render
    from mkalpha_mj.util.safe_io import atomic_write_text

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


if __name__ == "__main__":
    sys.exit(main())
