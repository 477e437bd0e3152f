"""The fast evaluation API: metrics of controllers over explore episodes (paper §4, issue 3).

Every experiment of the paper is a pile of fitness evaluations, each the mean
of 10 episodes of 600 decisions. :func:`evaluate` runs them fast and in
parallel with exactly the explore task's semantics. The pieces:

* :mod:`mkalpha_mj.simulator`: :class:`Scene` (everything but controller and
  seed) and :class:`Simulator`, the closed loop proven identical to the
  dm-control task;
* :mod:`mkalpha_mj.fitness_cache`: the exact :class:`FitnessCache`, and why the
  evaluation seeds make it exact;
* :mod:`mkalpha_mj.evaluator`: :class:`Evaluator` and its ``serial``,
  ``process`` and ``ray`` backends, with identical results and fault handling.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import asdict
from typing import Any

import pandas as pd

from mkalpha_mj.config import ArenaConfig, RobotConfig, TaskConfig
from mkalpha_mj.controllers.files import Controller
from mkalpha_mj.controllers.table import validate_table
from mkalpha_mj.episode import METRIC_COLUMNS, EpisodeResult
from mkalpha_mj.evaluator import BACKENDS, Evaluator, Timing, run_chunk
from mkalpha_mj.fitness_cache import FitnessCache
from mkalpha_mj.layout import SensorLayout, parse_layout
from mkalpha_mj.seeding import episode_seeds
from mkalpha_mj.simulator import Scene, Simulator
from mkalpha_mj.unseen import UNSEEN_PURPOSE

__all__ = [
    "BACKENDS",
    "METRIC_COLUMNS",
    "EpisodeResult",
    "Evaluator",
    "FitnessCache",
    "Scene",
    "Simulator",
    "Timing",
    "evaluate",
    "evaluate_report",
    "mean_metrics",
    "run_chunk",
    "score_unseen",
]


def _as_table(controller: Controller | Sequence[int], n_sensors: int) -> tuple[int, ...]:
    if isinstance(controller, Controller):
        if controller.layout.n_sensors != n_sensors:
            raise ValueError(f"controller has {controller.layout.n_sensors} sensors, the layout {n_sensors}")
        return controller.table
    return validate_table(controller, n_sensors)


def evaluate(
    controllers: Iterable[Controller | Sequence[int]],
    layout: str | SensorLayout = "101000010000010",
    arena: str = "maze",
    runs: int = 10,
    steps: int = 600,
    seed: int = 0,
    backend: str = "process",
    *,
    workers: int | None = None,
    arena_seed: int = 0,
    task: TaskConfig | None = None,
    robot: RobotConfig | None = None,
    arena_config: ArenaConfig | None = None,
    purpose: str = "evaluate",
    epoch: int = 0,
    address: str | None = None,
    evaluator: Evaluator | None = None,
    fidelity: str = "wheeled",
) -> pd.DataFrame:
    """Metrics of controllers: one row per (controller, run), plus each controller's fitness.

    Episode ``r`` uses the seed ``episode_seed(seed, purpose, epoch, r)``. The
    frame's ``attrs["timing"]`` holds the backend's timing (kept out of the rows,
    so that two backends' frames compare equal).

    Returns:
        Columns ``controller, run, seed, area_cells, area_m2, collisions,
        critical_decisions, encountered_cases, decisions, fitness, failed,
        controller_fitness``.
    """
    if runs < 1:
        raise ValueError(f"runs must be at least 1, got {runs}")
    if steps < 1:
        raise ValueError(f"steps must be at least 1, got {steps}")
    lay = parse_layout(layout)
    task_cfg = task or TaskConfig()
    if task_cfg.decisions != steps:
        task_cfg = TaskConfig(**{**asdict(task_cfg), "decisions": steps})
    scene = Scene(
        lay.spec,
        arena,
        arena_seed,
        task_cfg,
        robot or RobotConfig(),
        arena_config or ArenaConfig(),
        fidelity=fidelity,
    )
    tables = [_as_table(c, lay.n_sensors) for c in controllers]
    seeds = episode_seeds(seed, purpose, epoch, runs)
    own = evaluator is None
    ev = evaluator or Evaluator(scene, backend=backend, workers=workers, address=address)
    try:
        rows = []
        for i, (fit, episodes) in enumerate(ev.fitness(tables, seeds)):
            for r, res in enumerate(episodes):
                rows.append({"controller": i, "run": r, **res.row(), "controller_fitness": fit})
    finally:
        if own:
            ev.close()
    frame = pd.DataFrame(rows)
    frame.attrs["timing"] = ev.timing.to_json()
    return frame


def mean_metrics(frame: pd.DataFrame) -> pd.DataFrame:
    """Per-controller means of the episode metrics (``failed`` as a count)."""
    agg = {c: "mean" for c in METRIC_COLUMNS if c != "failed"}
    agg["failed"] = "sum"
    return frame.groupby("controller").agg(agg)


def evaluate_report(
    controller: Controller,
    arena: str = "maze",
    arena_seed: int = 0,
    runs: int = 10,
    steps: int = 600,
    seed: int = 0,
    backend: str = "process",
    workers: int | None = None,
    address: str | None = None,
    fidelity: str = "wheeled",
) -> dict[str, Any]:
    """What ``mkalpha evaluate --json`` prints: everything but ``timing`` is backend-independent."""
    frame = evaluate(
        [controller],
        controller.layout,
        arena,
        runs,
        steps,
        seed,
        backend,
        workers=workers,
        arena_seed=arena_seed,
        address=address,
        fidelity=fidelity,
    )
    rows = frame.drop(columns=["controller", "controller_fitness"]).to_dict(orient="records")
    mean = mean_metrics(frame).iloc[0].to_dict()
    return {
        "controller": {
            "kind": controller.kind,
            "layout": controller.layout.spec,
            "table": list(controller.table),
            "expr": controller.expr,
        },
        "scene": {
            "arena": arena,
            "arena_seed": arena_seed,
            "runs": runs,
            "steps": steps,
            "seed": seed,
            "fidelity": fidelity,
        },
        "runs": [{k: (v.item() if hasattr(v, "item") else v) for k, v in r.items()} for r in rows],
        "mean": {k: float(v) for k, v in mean.items()},
        "fitness": float(frame["controller_fitness"].iloc[0]),
        "failed_episodes": int(frame["failed"].sum()),
        "timing": frame.attrs["timing"],
    }


def score_unseen(
    controller: Controller | Sequence[int],
    scene: Scene,
    n_episodes: int,
    seed: int,
    backend: str = "serial",
    workers: int | None = None,
) -> pd.DataFrame:
    """A controller on ``n_episodes`` test episodes of ``scene`` it never trained on (issue 13).

    The episodes are :func:`mkalpha_mj.unseen.unseen_seeds` (``episode_seed(seed,
    "evaluate", 0, r)``), those of the GP studies' ``unseen.csv``: no training
    (``fitness``, ``resampled``) or validation episode is among them. This is
    :func:`evaluate` on the scene's own settings (task, robot, arena), one row
    per episode; :func:`mkalpha_mj.unseen.unseen_episodes` records the same
    episodes in full.
    """
    with Evaluator(scene, backend=backend, workers=workers) as ev:
        return evaluate(
            [controller],
            scene.layout,
            scene.arena,
            n_episodes,
            scene.task.decisions,
            seed,
            backend,
            arena_seed=scene.arena_seed,
            task=scene.task,
            robot=scene.robot,
            arena_config=scene.arena_config,
            purpose=UNSEEN_PURPOSE,
            epoch=0,
            evaluator=ev,
        )
