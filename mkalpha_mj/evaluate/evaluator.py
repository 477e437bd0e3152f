"""Evaluation backends with identical results: serial, process pool, Ray (docs/decisions.md D4).

:class:`Evaluator` runs (table, seed) episodes through one of three backends,
consulting the exact :class:`~mkalpha_mj.evaluate.cache.FitnessCache` first:

* ``serial``: in this process;
* ``process`` (the default): a pool of spawned worker processes, each building
  its model once per scene; a worker killed mid-evaluation breaks the pool,
  which is replaced, and only the chunks without a result are redone, so
  nothing is lost or counted twice (workers that die every time, doing
  nothing, are an error after :data:`MAX_FRUITLESS_RESTARTS` tries);
* ``ray`` (the ``[ray]`` extra): joins a cluster with ``address``, else starts a
  local Ray that listens on 127.0.0.1 only and dies with this process
  (:mod:`mkalpha_mj.evaluate.ray_backend`); task retries cover lost workers, and a
  lost raylet is :class:`WorkersDiedError`;
* ``batch``: in this process, every episode of a call as one simulation of a
  ``mujoco.batch.Batch`` stepped in ``workers`` C threads
  (:mod:`mkalpha_mj.sim.batch_engine`).

Every episode's seed comes from the caller (purpose, epoch, run), never from
the worker, so every backend and worker count gives the same bytes.
"""

from __future__ import annotations

import atexit
import importlib.util
import logging
import os
import resource
import time
from collections.abc import Sequence
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from mkalpha_mj.controllers.table import validate_table
from mkalpha_mj.evaluate.cache import FitnessCache
from mkalpha_mj.sim.episode import EpisodeResult
from mkalpha_mj.sim.simulator import Simulator
from mkalpha_mj.util.lifecycle import WorkersDiedError
from mkalpha_mj.world.config import Scene

__all__ = ["BACKENDS", "Evaluator", "Timing", "WorkersDiedError", "run_chunk"]

BACKENDS = ("serial", "process", "ray", "batch")
MAX_FRUITLESS_RESTARTS = 3
"""A pool that breaks this many times in a row with no chunk done is an error, not bad luck."""


_SIMULATORS: dict[str, Simulator] = {}
MAX_SIMULATORS = 64
"""Simulators a process keeps (about 11 MB each), least recently used dropped first: a search
over many layouts (``evolve codesign``, the layout landscape) builds one per layout."""


def _simulator(scene: Scene) -> Simulator:
    key = scene.key
    sim = _SIMULATORS.pop(key, None)
    if sim is None:
        sim = Simulator(scene)
        while len(_SIMULATORS) >= MAX_SIMULATORS:
            del _SIMULATORS[next(iter(_SIMULATORS))]
    _SIMULATORS[key] = sim  # most recently used last
    return sim


def _peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def run_chunk(
    scene: Scene, jobs: Sequence[tuple[tuple[int, ...], int]]
) -> tuple[list[EpisodeResult], int, float]:
    """Run (table, seed) jobs in this process; return results, pid and peak RSS in MB."""
    sim = _simulator(scene)
    results = [sim.result(table, seed) for table, seed in jobs]
    return results, os.getpid(), _peak_rss_mb()


@dataclass
class Timing:
    """Where an evaluator's time went (reported under ``timing``, never mixed with results)."""

    backend: str = "serial"
    workers: int = 1
    episodes_simulated: int = 0
    episodes_cached: int = 0
    wall_s: float = 0.0
    worker_restarts: int = 0
    peak_rss_mb_per_worker: float = 0.0

    def to_json(self) -> dict[str, Any]:
        """JSON-ready figures."""
        return asdict(self)


class Evaluator:
    """Evaluates tables on episode seeds through a backend, with the exact cache.

    Args:
        scene: The scene every episode runs in.
        backend: ``serial``, ``process``, ``ray`` or ``batch``.
        workers: Worker processes (``process``), parallel tasks (``ray``) or MuJoCo
            threads (``batch``); default: all cores.
        cache: A shared :class:`FitnessCache`, or ``None`` for a fresh one;
            ``False`` disables caching.
        chunk: Most episodes per task sent to a worker; a batch is cut finer when it
            has fewer than 8 tasks per worker, so that the last tasks do not leave
            workers idle (the tail costs about one task's time per batch).
        address: Ray cluster address (``ray`` only); default: a local Ray.
    """

    def __init__(
        self,
        scene: Scene,
        backend: str = "process",
        workers: int | None = None,
        cache: FitnessCache | bool | None = None,
        chunk: int = 5,
        address: str | None = None,
    ) -> None:
        if backend not in BACKENDS:
            raise ValueError(f"unknown backend {backend!r}; choose one of {', '.join(BACKENDS)}")
        if workers is not None and workers < 1:
            raise ValueError(f"workers must be at least 1, got {workers}")
        if chunk < 1:
            raise ValueError(f"chunk must be at least 1, got {chunk}")
        if backend == "ray" and importlib.util.find_spec("ray") is None:
            raise ValueError("the ray backend needs the [ray] extra: pip install 'mkalpha-mj[ray]'")
        self.scene = scene
        self.backend = backend
        self.workers = workers or (os.cpu_count() or 1)
        if backend == "serial":
            self.workers = 1
        self.cache: FitnessCache | None = (
            None if cache is False else (cache if isinstance(cache, FitnessCache) else FitnessCache())
        )
        self.chunk = chunk
        self.address = address
        self.timing = Timing(backend=backend, workers=self.workers)
        self._pool: ProcessPoolExecutor | None = None
        self._ray_fn: Any = None
        self._batch: Any = None  # the batch backend's BatchRunner
        self.kill_hook: Any = None  # tests: called with the pool after submission
        self.last_cached: list[int] = []  # per table of the last call: episodes from the cache

    # --------------------------------------------------------------- lifecycle
    def __enter__(self) -> Evaluator:
        return self

    def __exit__(self, *exc: object) -> None:
        if self._pool is not None and isinstance(exc[1], KeyboardInterrupt):
            # interrupted (Ctrl-C, or SIGTERM through the CLI): stop the workers now
            for proc in list((getattr(self._pool, "_processes", None) or {}).values()):
                proc.terminate()
        self.close()

    def close(self) -> None:
        """Stop worker processes."""
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def use_scene(self, scene: Scene) -> None:
        """Run later calls in ``scene`` (another layout of a co-evolution); pool and cache are kept."""
        if scene.key != self.scene.key:
            self.scene = scene
            self._batch = None  # the batch runner holds the old scene's model

    # -------------------------------------------------------------------- work
    def episodes(self, tables: Sequence[Sequence[int]], seeds: Sequence[int]) -> list[list[EpisodeResult]]:
        """Results of every table on every seed: ``out[i][r]`` for table i, seed r."""
        n = self.scene.sensor_layout.n_sensors
        checked = [validate_table(t, n) for t in tables]
        start = time.perf_counter()
        out: list[list[EpisodeResult | None]] = [[None] * len(seeds) for _ in checked]
        todo: dict[tuple[tuple[int, ...], int], list[tuple[int, int]]] = {}
        self.last_cached = [0] * len(checked)
        for i, table in enumerate(checked):
            for r, seed in enumerate(seeds):
                hit = self.cache.get(self.scene.key, seed, table) if self.cache else None
                if hit is not None:
                    out[i][r] = hit
                    self.last_cached[i] += 1
                    self.timing.episodes_cached += 1
                else:
                    todo.setdefault((table, seed), []).append((i, r))
        jobs = list(todo)
        results = self._run(jobs)
        for (table, seed), res in zip(jobs, results, strict=True):
            if self.cache is not None:
                self.cache.put(self.scene.key, seed, table, res)
            for i, r in todo[(table, seed)]:
                out[i][r] = res
        self.timing.episodes_simulated += len(jobs)
        self.timing.wall_s += time.perf_counter() - start
        return [[x for x in row if x is not None] for row in out]

    def _run(self, jobs: list[tuple[tuple[int, ...], int]]) -> list[EpisodeResult]:
        if not jobs:
            return []
        if self.backend == "serial":
            results, _, rss = run_chunk(self.scene, jobs)
            self.timing.peak_rss_mb_per_worker = max(self.timing.peak_rss_mb_per_worker, rss)
            return results
        if self.backend == "batch":
            if self._batch is None:
                from mkalpha_mj.sim.batch_engine import BatchRunner

                self._batch = BatchRunner(_simulator(self.scene), nthread=self.workers)
            results = self._batch.run(jobs)
            self.timing.peak_rss_mb_per_worker = max(self.timing.peak_rss_mb_per_worker, _peak_rss_mb())
            return results
        size = max(1, min(self.chunk, len(jobs) // (8 * self.workers)))
        chunks = [jobs[i : i + size] for i in range(0, len(jobs), size)]
        run = self._run_process if self.backend == "process" else self._run_ray
        parts = run(chunks)
        return [res for part in parts for res in part]

    def _ensure_pool(self) -> ProcessPoolExecutor:
        if self._pool is None:
            import multiprocessing

            from mkalpha_mj.util.lifecycle import die_with_parent

            # workers die with this process, however it dies (docs/decisions.md D17.6: no orphans)
            self._pool = ProcessPoolExecutor(
                max_workers=self.workers,
                mp_context=multiprocessing.get_context("spawn"),
                initializer=die_with_parent,
                initargs=(os.getpid(),),
            )
        return self._pool

    def _run_process(self, chunks: list[list[tuple[tuple[int, ...], int]]]) -> list[list[EpisodeResult]]:
        done: dict[int, list[EpisodeResult]] = {}
        fruitless = 0  # pool replacements in a row that finished no chunk
        while len(done) < len(chunks):
            if fruitless > MAX_FRUITLESS_RESTARTS:
                raise WorkersDiedError(
                    f"evaluation workers died {fruitless} times in a row without finishing any work; "
                    "they cannot run this scene (see the worker's error above)"
                )
            before = len(done)
            pool = self._ensure_pool()
            futures: dict[int, Future[Any]] = {
                i: pool.submit(run_chunk, self.scene, c) for i, c in enumerate(chunks) if i not in done
            }
            if self.kill_hook is not None:
                hook, self.kill_hook = self.kill_hook, None
                hook(pool)
            broken = False
            for i, fut in futures.items():
                try:
                    results, _pid, rss = fut.result()
                except BrokenProcessPool:
                    broken = True
                    continue
                done[i] = results
                self.timing.peak_rss_mb_per_worker = max(self.timing.peak_rss_mb_per_worker, rss)
            if broken:  # a worker died: replace the pool, redo only the chunks without a result
                if self._pool is not None:
                    self._pool.shutdown(wait=False, cancel_futures=True)
                self._pool = None
                self.timing.worker_restarts += 1
                fruitless = fruitless + 1 if len(done) == before else 0
        return [done[i] for i in range(len(chunks))]

    def _run_ray(self, chunks: list[list[tuple[tuple[int, ...], int]]]) -> list[list[EpisodeResult]]:
        try:
            import ray
        except ImportError:
            raise ValueError("the ray backend needs the [ray] extra: pip install 'mkalpha-mj[ray]'") from None
        from mkalpha_mj.evaluate import ray_backend

        if self._ray_fn is None:
            if not ray.is_initialized():
                if self.address:
                    ray.init(address=self.address, log_to_driver=False, logging_level=logging.WARNING)
                else:
                    ray_backend.start_local(self.workers)
            ray_backend.route_messages()  # stdout stays the command's own (--json)
            self._ray_fn = ray.remote(max_retries=3)(run_chunk)
        try:
            scene_ref = ray.put(self.scene)
            got = ray.get([self._ray_fn.remote(scene_ref, c) for c in chunks])
        except ray.exceptions.RayTaskError:
            raise  # run_chunk's own error (also an instance of its type), as in the other backends
        except ray.exceptions.RayError as exc:  # the raylet or the workers are gone for good
            if not self.address:
                # Ray's shutdown, now or at exit, would wait ~15 s on the dead raylet and end
                # the process (exit 1, C++ lines on stderr): the reaper stops what is left
                atexit.unregister(ray.shutdown)
            raise WorkersDiedError(ray_backend.lost(exc), exit_at_once=not self.address) from None
        parts = []
        for results, _pid, rss in got:
            parts.append(results)
            self.timing.peak_rss_mb_per_worker = max(self.timing.peak_rss_mb_per_worker, rss)
        return parts

    def fitness(
        self, tables: Sequence[Sequence[int]], seeds: Sequence[int]
    ) -> list[tuple[float, list[EpisodeResult]]]:
        """Each table's fitness (mean episode fitness over ``seeds``) and its episodes."""
        rows = self.episodes(tables, seeds)
        return [(float(np.mean([r.fitness for r in row])), row) for row in rows]
