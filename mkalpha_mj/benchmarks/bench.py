"""``mkalpha bench``: the performance figures, measured side by side in one run.

These machines are noisy (the same configuration reads anywhere from 50k to
95k steps/s within minutes, ``docs/design.md``, "MuJoCo facts"), so every figure
that is a ratio is measured in alternating rounds within this one process and
quoted from the medians of the rounds:

* ``raw_steps_per_s``: bare ``mj_step`` on the maze scene model, wheel targets
  changed every decision as the closed loop does;
* ``raw_decision_steps_per_s``, ``closed_loop_over_raw_decision``: the same with
  :func:`mkalpha_mj.mjcf.scene_runtime.step_decision` (sensors on a decision's last step only,
  as the closed loop steps), so the second ratio is the closed loop's own
  overhead alone, while ``closed_loop_over_raw`` also counts that saving;
* ``closed_loop_steps_per_s``, ``closed_loop_over_raw``: the fast engine's
  episodes (:class:`mkalpha_mj.sim.simulator.Simulator`), MuJoCo steps per second;
* ``dm_control_over_raw``: the same episodes through dm-control's
  ``Environment.step``;
* ``evals_per_s_1_worker``, ``evals_per_s_all_workers``, ``workers``,
  ``parallel_scaling``: fitness evaluations of the paper's size (10 runs x 600
  decisions), distinct controllers, no cache, one worker process against all;
* ``cache_hit_rate``: the exact fitness cache on a GP-like stream (a real
  steady-state GP run at the paper's episode size);
* ``paper_gp_budget_hours``: 50,000 evaluations at the measured parallel rate,
  the cache counted;
* ``peak_rss_mb_per_worker``: the workers' peak resident memory;
* per fidelity, ``evals_per_s_*_<fidelity>``, ``eval_cost_raw_steps_<fidelity>``,
  ``batch_over_process``, ``paper_gp_budget_minutes_<fidelity>``: see
  :func:`fidelity_figures`;
* ``ga_evals_per_s``, ``ga_vs_deap``: the sensor-placement GA against the
  same GA written with DEAP (:func:`mkalpha_mj.benchmarks.ga_deap.benchmark`).
"""

from __future__ import annotations

import os
import statistics
import sys
import time
from collections.abc import Callable
from typing import Any

import mujoco
import numpy as np

from mkalpha_mj.evaluate.cache import FitnessCache
from mkalpha_mj.evaluate.evaluator import Evaluator
from mkalpha_mj.mjcf.scene_runtime import step_decision
from mkalpha_mj.sim.simulator import Simulator
from mkalpha_mj.world.config import FIDELITIES, Scene
from mkalpha_mj.world.seeding import episode_seeds, tagged_rng

__all__ = ["run"]

PAPER_RUNS = 10
PAPER_STEPS = 600
PAPER_GP_EVALUATIONS = 50_000


def _random_tables(rng: np.random.Generator, n: int, n_sensors: int) -> list[tuple[int, ...]]:
    return [tuple(int(c) for c in rng.integers(0, 4, size=1 << n_sensors)) for _ in range(n)]


def _raw_steps_per_s(
    sim: Simulator, decisions: int, rng: np.random.Generator, step: Callable[..., None] = mujoco.mj_step
) -> float:
    m, d, idx = sim.model, sim.data, sim.index
    mujoco.mj_resetDataKeyframe(m, d, 0)
    wl, wr = idx.wheel_qpos_adr
    al, ar = idx.wheel_actuators
    moves = rng.uniform(-1.5, 1.5, size=(decisions, 2)).tolist()
    start = time.perf_counter()
    for dl, dr in moves:
        d.ctrl[al] = d.qpos[wl] + dl
        d.ctrl[ar] = d.qpos[wr] + dr
        step(m, d, sim.n_sub)
    return decisions * sim.n_sub / (time.perf_counter() - start)


def _closed_loop_steps_per_s(sim: Simulator, tables: list[tuple[int, ...]], seeds: list[int]) -> float:
    for s in seeds:
        sim.draws(s)  # draws are memoised per seed; time only the loop
    start = time.perf_counter()
    n = 0
    for table, seed in zip(tables, seeds, strict=True):
        n += sim.run(table, seed).decisions
    return n * sim.n_sub / (time.perf_counter() - start)


def _dm_control_steps_per_s(env: Any, table: tuple[int, ...], episodes: int) -> float:
    task = env.task
    start = time.perf_counter()
    n = 0
    for _ in range(episodes):
        ts = env.reset()
        while not ts.last():
            ts = env.step(table[task.percept])
            n += 1
    n_sub = env._n_sub_steps
    return n * n_sub / (time.perf_counter() - start)


def _evals_per_s(ev: Evaluator, tables: list[tuple[int, ...]], seeds: tuple[int, ...]) -> float:
    start = time.perf_counter()
    ev.fitness(tables, seeds)
    return len(tables) / (time.perf_counter() - start)


def _gp_stream_hit_rate(scene: Scene, evaluations: int, seed: int, workers: int) -> tuple[float, int]:
    from mkalpha_mj.controllers import gp
    from mkalpha_mj.evolve.controllers.problems import GPProblem
    from mkalpha_mj.evolve.loop.contract import SteadyStateConfig
    from mkalpha_mj.evolve.loop.steady_state import run as run_loop

    cfg = gp.GPConfig()
    cache = FitnessCache()
    with Evaluator(scene, backend="process", workers=workers, cache=cache) as ev:
        problem = GPProblem(
            cfg, ev, episode_seeds(seed, "bench", 1, PAPER_RUNS), scene.sensor_layout.n_sensors
        )
        loop = SteadyStateConfig(
            population_size=cfg.population_size,
            tournament_size=cfg.tournament_size,
            evaluations=evaluations,
            batch_size=10,
            log_every=50,
        )
        run_loop(problem, loop, seed)
        return cache.hit_rate, cache.lookups


def fidelity_figures(
    seed: int,
    quick: bool,
    workers: int,
    raw_steps_per_s: float,
    wheeled_hit_rate: float,
    say: Callable[[str], None],
) -> dict[str, Any]:
    """Per fidelity (``wheeled``, ``planar``; docs/decisions.md D5): evaluations per second of the paper's
    size on one worker process, on all workers (process pool) and on all threads (batch
    backend), measured in alternating rounds on the same controllers, and what follows:

    * ``eval_cost_raw_steps_<f>``: ``raw_steps_per_s`` (wheeled maze, this run) over
      the one-worker rate: how many raw wheeled steps one evaluation costs;
    * ``evals_per_s_all_workers_<f>``: the better of process and batch, ``best_backend_<f>``;
    * ``batch_over_process_<f>`` (``batch_over_process``: the wheeled one);
    * ``paper_gp_budget_minutes_<f>``: 50,000 evaluations at the best rate, the cache hit
      rate of a GP stream in that fidelity counted.
    """
    rng = tagged_rng(seed, 12)
    rounds = 2 if quick else 3
    runs = 2 if quick else PAPER_RUNS
    per_round = max(2, workers) if quick else 2 * workers
    scale = PAPER_RUNS / runs
    seeds = episode_seeds(seed, "bench", 3, runs)
    out: dict[str, Any] = {}
    for fidelity in FIDELITIES:
        scene = Scene(fidelity=fidelity)
        n = scene.sensor_layout.n_sensors
        rates: dict[str, list[float]] = {"one": [], "process": [], "batch": []}
        with (
            Evaluator(scene, backend="process", workers=1, cache=False) as ev1,
            Evaluator(scene, backend="process", workers=workers, cache=False) as evp,
            Evaluator(scene, backend="batch", workers=workers, cache=False) as evb,
        ):
            warm = _random_tables(rng, workers, n)
            for ev in (ev1, evp, evb):
                ev.fitness(warm, seeds[:1])  # start workers, build models and batches
            for r in range(rounds):
                say(f"bench: {fidelity} evaluation round {r + 1}/{rounds}")
                tables = _random_tables(rng, per_round, n)
                for name, ev in (("one", ev1), ("process", evp), ("batch", evb)):
                    rates[name].append(_evals_per_s(ev, tables, seeds) / scale)
        one = statistics.median(rates["one"])
        proc = statistics.median(rates["process"])
        batch = statistics.median(rates["batch"])
        best, backend = max((proc, "process"), (batch, "batch"))
        if fidelity == "wheeled":
            hit = wheeled_hit_rate
        else:
            say(f"bench: cache hit rate on a GP stream ({fidelity})")
            stream = scene if not quick else Scene(task=scene.task.__class__(decisions=60), fidelity=fidelity)
            hit, _ = _gp_stream_hit_rate(stream, 150 if quick else 1000, seed, workers)
        out |= {
            f"evals_per_s_1_worker_{fidelity}": one,
            f"evals_per_s_process_{fidelity}": proc,
            f"evals_per_s_batch_{fidelity}": batch,
            f"evals_per_s_all_workers_{fidelity}": best,
            f"best_backend_{fidelity}": backend,
            f"batch_over_process_{fidelity}": batch / proc,
            f"eval_cost_raw_steps_{fidelity}": raw_steps_per_s / one,
            f"cache_hit_rate_{fidelity}": hit,
            f"paper_gp_budget_minutes_{fidelity}": PAPER_GP_EVALUATIONS * (1.0 - hit) / best / 60.0,
        }
    out["batch_over_process"] = out["batch_over_process_wheeled"]
    return out


def ga_figures(quick: bool, say: Callable[[str], None]) -> dict[str, float | None]:
    """``ga_evals_per_s`` and ``ga_vs_deap``; without DEAP (only in the ``test`` extra) a
    one-line note on stderr and ``ga_vs_deap`` None."""
    from mkalpha_mj.benchmarks import ga_deap

    try:
        import deap  # noqa: F401
    except ImportError:
        with_deap = False
        print("mkalpha bench: deap is not installed (pip install deap): ga_vs_deap skipped", file=sys.stderr)
    else:
        with_deap = True
        say("bench: sensor GA against DEAP")
    return ga_deap.benchmark(
        evaluations=5000 if quick else 20000, rounds=2 if quick else 5, with_deap=with_deap
    )


def run(
    seed: int = 0,
    quick: bool = False,
    progress: Callable[[str], None] | None = None,
    workers: int | None = None,
) -> dict[str, Any]:
    """Measure every figure; ``quick`` shortens each measurement (a smoke run)."""
    say = progress or (lambda _text: None)
    rng = np.random.default_rng(seed)
    n_workers = workers or (os.cpu_count() or 1)
    scene = Scene()
    sim = Simulator(scene)
    n_sensors = scene.sensor_layout.n_sensors
    rounds = 2 if quick else 5
    episodes_per_round = 1 if quick else 4

    from mkalpha_mj import tasks

    env = tasks.explore(scene, seed)
    raw, raw_decision, closed, dmc = [], [], [], []
    for r in range(rounds):
        say(f"bench: physics round {r + 1}/{rounds}")
        seeds = list(episode_seeds(seed, "bench", 0, episodes_per_round * (r + 1)))[-episodes_per_round:]
        tables = _random_tables(rng, episodes_per_round, n_sensors)
        raw.append(_raw_steps_per_s(sim, PAPER_STEPS * episodes_per_round, rng))
        raw_decision.append(_raw_steps_per_s(sim, PAPER_STEPS * episodes_per_round, rng, step_decision))
        closed.append(_closed_loop_steps_per_s(sim, tables, seeds))
        dmc.append(_dm_control_steps_per_s(env, tables[0], 1))
    raw_med = statistics.median(raw)
    raw_decision_med = statistics.median(raw_decision)
    closed_med = statistics.median(closed)
    dmc_med = statistics.median(dmc)

    evals_per_round = max(2, n_workers) if quick else 4 * n_workers
    runs = 2 if quick else PAPER_RUNS
    eval_seeds = episode_seeds(seed, "bench", 2, runs)
    one, many = [], []
    rss = 0.0
    with (
        Evaluator(scene, backend="process", workers=1, cache=False) as ev1,
        Evaluator(scene, backend="process", workers=n_workers, cache=False) as evn,
    ):
        warm = _random_tables(rng, n_workers, n_sensors)
        ev1.fitness(warm[:1], eval_seeds[:1])  # start the workers, build their models
        evn.fitness(warm, eval_seeds[:1])
        for r in range(rounds):
            say(f"bench: evaluation round {r + 1}/{rounds}")
            tables = _random_tables(rng, evals_per_round, n_sensors)  # the same work for both
            one.append(_evals_per_s(ev1, tables, eval_seeds))
            many.append(_evals_per_s(evn, tables, eval_seeds))
        rss = max(ev1.timing.peak_rss_mb_per_worker, evn.timing.peak_rss_mb_per_worker)
    scale = PAPER_RUNS / runs  # quick mode scales its short evaluations to the paper's size
    e1 = statistics.median(one) / scale
    en = statistics.median(many) / scale

    say("bench: cache hit rate on a GP stream")
    stream_scene = scene if not quick else Scene(task=scene.task.__class__(decisions=60))
    hit_rate, lookups = _gp_stream_hit_rate(stream_scene, 150 if quick else 1000, seed, n_workers)
    effective = en / max(1e-9, 1.0 - hit_rate)
    fidelities = fidelity_figures(seed, quick, n_workers, raw_med, hit_rate, say)
    ga = ga_figures(quick, say)
    return {
        "raw_steps_per_s": raw_med,
        "closed_loop_steps_per_s": closed_med,
        "closed_loop_over_raw": closed_med / raw_med,
        "dm_control_over_raw": dmc_med / raw_med,
        "raw_decision_steps_per_s": raw_decision_med,
        "closed_loop_over_raw_decision": closed_med / raw_decision_med,
        "evals_per_s_1_worker": e1,
        "evals_per_s_all_workers": en,
        "workers": n_workers,
        "parallel_scaling": en / e1,
        "cache_hit_rate": hit_rate,
        "cache_lookups": lookups,
        "paper_gp_budget_hours": PAPER_GP_EVALUATIONS / effective / 3600.0,
        "peak_rss_mb_per_worker": rss,
        **fidelities,
        "ga_evals_per_s": ga["ga_evals_per_s"],
        "ga_vs_deap": ga["ga_vs_deap"],
        "quick": quick,
        "rounds": rounds,
        "timestep_s": scene.robot.timestep_s,
        "substeps_per_decision": sim.n_sub,
    }
