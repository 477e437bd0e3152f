"""Controllers on unseen test episodes, recorded in full: the paper's metrics and the movement-normalised
ones (paper §4, §7; docs/decisions.md D12.2, D12.3 and D12.6).

:func:`mkalpha_mj.evaluate.rollout.score_unseen` gives a controller's scalar metrics on
the test episodes (:func:`mkalpha_mj.evaluate.unseen.unseen_seeds`) through the fast
evaluator. The study of docs/decisions.md D12 also needs, on the same episodes, how the
robot moved: forward-only area, share of decisions in bumper contact, path,
collisions per 100 cells and per metre (:func:`mkalpha_mj.sim.episode.motion_metrics`),
and the area at other cell sizes (the paper gives "254" without a unit). Those
need every decision's pose and command, so :func:`score_motion` runs each
episode recorded in full (:func:`mkalpha_mj.evaluate.unseen.unseen_episodes`, on the
engine proven identical to the dm-control task), in a pool of spawned worker
processes. Its scalar columns equal :func:`~mkalpha_mj.evaluate.rollout.score_unseen`'s
(tested), whatever the number of workers.
"""

from __future__ import annotations

import multiprocessing
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import pandas as pd

from mkalpha_mj.evaluate.unseen import unseen_episodes, unseen_seeds
from mkalpha_mj.sim.episode import EpisodeMetrics, cell_of, motion_metrics
from mkalpha_mj.util.lifecycle import die_with_parent
from mkalpha_mj.world.config import Scene

__all__ = ["CELL_SIZES_M", "MOTION_COLUMNS", "score_motion"]

CELL_SIZES_M: tuple[float, ...] = (0.01, 0.02, 0.04)
"""Cell sides at which the area is also counted (docs/decisions.md D12.6: 1, 2 and 4 cm)."""
MOTION_COLUMNS: tuple[str, ...] = (
    "forward_area_cells",
    "contact_share",
    "path_m",
    "collisions_per_100_cells",
    "collisions_per_m",
)


def _area_at(m: EpisodeMetrics, cell_m: float) -> int:
    """Distinct cells of side ``cell_m`` the centre ends a decision in (as ``area_cells`` counts them)."""
    return len({cell_of(x, y, cell_m) for x, y in m.trajectory[1:, :2].tolist()})


def _cell_column(cell_m: float) -> str:
    return f"area_cells_{round(cell_m * 1000):d}mm"


def _episode_row(m: EpisodeMetrics, scene: Scene, cell_sizes: Sequence[float]) -> dict[str, Any]:
    row: dict[str, Any] = dict(m.row())
    row.update(motion_metrics(m, scene.task))
    for c in cell_sizes:
        row[_cell_column(c)] = _area_at(m, c)
    return row


def _run_job(scene: Scene, table: tuple[int, ...], seeds: tuple[int, ...], cells: tuple[float, ...]) -> list:
    return [_episode_row(m, scene, cells) for m in unseen_episodes(scene, table, seeds)]


def score_motion(
    jobs: Sequence[tuple[Scene, Sequence[int]]],
    n_episodes: int,
    seed: int,
    *,
    workers: int = 1,
    cell_sizes: Sequence[float] = CELL_SIZES_M,
    chunk: int = 25,
) -> pd.DataFrame:
    """Each (scene, table) job on ``n_episodes`` test episodes, recorded in full.

    Args:
        jobs: Scenes (layout, fidelity, arena, task) and the command table to drive in each.
        n_episodes: Test episodes per job: ``unseen_seeds(seed, n_episodes)``.
        seed: Root seed of the test episodes.
        workers: Worker processes (1: in this process).
        cell_sizes: Cell sides (m) at which the area is also counted.
        chunk: Episodes per pool task.

    Returns:
        One row per (job, episode): ``job, run``, the scalar metrics of
        :meth:`mkalpha_mj.sim.episode.EpisodeResult.row`, :data:`MOTION_COLUMNS`
        and ``area_cells_<mm>mm`` per cell size; rows ordered by job then run.
    """
    if n_episodes < 1:
        raise ValueError(f"n_episodes must be at least 1, got {n_episodes}")
    if workers < 1:
        raise ValueError(f"workers must be at least 1, got {workers}")
    seeds = unseen_seeds(seed, n_episodes)
    cells = tuple(float(c) for c in cell_sizes)
    tasks = [
        (j, start, (scene, tuple(int(c) for c in table), seeds[start : start + chunk], cells))
        for j, (scene, table) in enumerate(jobs)
        for start in range(0, n_episodes, chunk)
    ]
    if workers == 1:
        results = [_run_job(*args) for _, _, args in tasks]
    else:
        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(workers, mp_context=ctx, initializer=die_with_parent) as pool:
            results = list(pool.map(_run_job, *zip(*(args for _, _, args in tasks), strict=True)))
    rows = []
    for (j, start, _), part in zip(tasks, results, strict=True):
        for k, row in enumerate(part):
            rows.append({"job": j, "run": start + k, **row})
    return pd.DataFrame(rows)
