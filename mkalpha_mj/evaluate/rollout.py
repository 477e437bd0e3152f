"""The fast evaluation API: metrics of controllers over explore episodes (paper §4, docs/decisions.md D4).

Every experiment of the paper is a pile of fitness evaluations, each the mean
of 10 episodes of 600 decisions. :func:`evaluate` runs them fast and in
parallel with exactly the explore task's semantics. The pieces:

* :mod:`mkalpha_mj.world.config`: :class:`~mkalpha_mj.world.config.Scene` (everything but
  controller and seed), which every call here takes whole;
* :mod:`mkalpha_mj.sim.simulator`: :class:`~mkalpha_mj.sim.simulator.Simulator`, the
  closed loop proven identical to the dm-control task;
* :mod:`mkalpha_mj.evaluate.cache`: the exact :class:`~mkalpha_mj.evaluate.cache.FitnessCache`, and why the
  evaluation seeds make it exact;
* :mod:`mkalpha_mj.evaluate.evaluator`: :class:`Evaluator` and its ``serial``,
  ``process`` and ``ray`` backends, with identical results and fault handling.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import pandas as pd

from mkalpha_mj.controllers.files import Controller
from mkalpha_mj.controllers.table import validate_table
from mkalpha_mj.evaluate.evaluator import Evaluator
from mkalpha_mj.sim.behaviour import controller_descriptors, label
from mkalpha_mj.sim.episode import METRIC_COLUMNS
from mkalpha_mj.world.config import Scene
from mkalpha_mj.world.seeding import UNSEEN_PURPOSE, episode_seeds

__all__ = ["evaluate", "evaluate_report", "mean_metrics", "score_unseen"]


def _as_table(controller: Controller | Sequence[int], n_sensors: int) -> tuple[int, ...]:
    if isinstance(controller, Controller):
        if controller.layout.n_sensors != n_sensors:
            raise ValueError(f"controller has {controller.layout.n_sensors} sensors, the layout {n_sensors}")
        return controller.table
    return validate_table(controller, n_sensors)


def evaluate(
    controllers: Iterable[Controller | Sequence[int]],
    scene: Scene,
    episodes: int = 10,
    backend: str = "process",
    *,
    seed: int = 0,
    purpose: str = "evaluate",
    epoch: int = 0,
    workers: int | None = None,
    address: str | None = None,
    evaluator: Evaluator | None = None,
) -> pd.DataFrame:
    """Metrics of controllers in ``scene``: one row per (controller, episode), plus each
    controller's fitness.

    Args:
        controllers: Controllers or 2^N-entry tables, N the scene layout's sensors.
        scene: Layout, arena, episode (``task.decisions`` decisions each), robot, fidelity.
        episodes: How many episodes: episode ``r`` uses the seed
            ``episode_seed(seed, purpose, epoch, r)`` (the rows' ``run`` is ``r``).
        backend: ``serial``, ``process``, ``batch`` or ``ray``; results do not depend on it.
        seed: Root seed of the episodes.
        purpose: Seed purpose (``evaluate`` for unseen episodes, ``fitness`` for a run's own).
        epoch: Seed epoch.
        workers: Worker count of the backend.
        address: Ray cluster address.
        evaluator: An open evaluator of ``scene`` to use (then ``backend``, ``workers`` and
            ``address`` are its own).

    The frame's ``attrs["timing"]`` holds the backend's timing (kept out of the rows,
    so that two backends' frames compare equal).

    Returns:
        Columns ``controller, run, seed``, :data:`~mkalpha_mj.sim.episode.METRIC_COLUMNS`
        (the scalar metrics, then the behaviour descriptors of docs/collision-rule.md),
        ``controller_fitness``.
    """
    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise ValueError(f"episodes must be an integer of at least 1, got {episodes!r}")
    n_sensors = scene.sensor_layout.n_sensors
    tables = [_as_table(c, n_sensors) for c in controllers]
    seeds = episode_seeds(seed, purpose, epoch, episodes)
    own = evaluator is None
    ev = evaluator or Evaluator(scene, backend=backend, workers=workers, address=address)
    try:
        rows = []
        for i, (fit, results) in enumerate(ev.fitness(tables, seeds)):
            for r, res in enumerate(results):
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
    scene: Scene,
    episodes: int = 10,
    backend: str = "process",
    *,
    seed: int = 0,
    workers: int | None = None,
    address: str | None = None,
) -> dict[str, Any]:
    """What ``mkalpha evaluate --json`` prints: everything but ``timing`` is backend-independent
    (:func:`evaluate` of ``controller`` in ``scene``, ``episodes`` episodes of root ``seed``).

    ``runs`` and ``mean`` carry the behaviour descriptors beside the metrics, ``behaviour``
    the controller's label (docs/collision-rule.md), ``scene.collision_rule`` the rule."""
    frame = evaluate([controller], scene, episodes, backend, seed=seed, workers=workers, address=address)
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
            "arena": scene.arena,
            "arena_seed": scene.arena_seed,
            "runs": episodes,
            "steps": scene.task.decisions,
            "seed": seed,
            "fidelity": scene.fidelity,
            "collision_rule": scene.task.collision_rule,
        },
        "runs": [{k: (v.item() if hasattr(v, "item") else v) for k, v in r.items()} for r in rows],
        "mean": {k: float(v) for k, v in mean.items()},
        "fitness": float(frame["controller_fitness"].iloc[0]),
        "behaviour": label(controller_descriptors(frame)),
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
    """A controller on ``n_episodes`` test episodes of ``scene`` it never trained on (docs/decisions.md
    D12.2).

    The episodes are :func:`mkalpha_mj.evaluate.unseen.unseen_seeds` (``episode_seed(seed,
    "evaluate", 0, r)``), those of the GP studies' ``unseen.csv``: no training
    (``fitness``, ``resampled``) or validation episode is among them. This is
    :func:`evaluate` on the scene's own settings (task, robot, arena), one row
    per episode; :func:`mkalpha_mj.evaluate.unseen.unseen_episodes` records the same
    episodes in full.
    """
    with Evaluator(scene, backend=backend, workers=workers) as ev:
        return evaluate([controller], scene, n_episodes, seed=seed, purpose=UNSEEN_PURPOSE, evaluator=ev)
