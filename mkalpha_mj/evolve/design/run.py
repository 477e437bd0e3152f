"""``mkalpha design``: the best layout of a robot and its controller (docs/ceiling-and-design.md).

:func:`run_design` runs successive halving (:mod:`mkalpha_mj.evolve.design.halving`) over every
layout of the robot, each layout's work a ceiling search
(:mod:`mkalpha_mj.evolve.design.ceiling`); the finalists get the full ceiling search and
confirmation on test episodes in both fidelities, and the best finalist on validation is
the answer. The work is a list of jobs, each a pure function of the config, the seed and the
jobs before it, journalled as it finishes (:class:`~mkalpha_mj.evolve.design.rundir.DesignDir`),
so a killed run resumes to the same result. The files it writes are
:func:`mkalpha_mj.evolve.design.report.write_outputs`'.
"""

from __future__ import annotations

import contextlib
import os
import time
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from mkalpha_mj.controllers.table import reactive_table
from mkalpha_mj.evaluate.evaluator import Evaluator
from mkalpha_mj.evolve.design.ceiling import CeilingSettings, ceiling_search
from mkalpha_mj.evolve.design.config import DesignConfig
from mkalpha_mj.evolve.design.halving import (
    FINAL_EPOCH,
    REPEAT_EPOCH,
    RoundPlan,
    halving_schedule,
    survivors,
)
from mkalpha_mj.evolve.design.report import DesignResult, write_outputs
from mkalpha_mj.evolve.design.rundir import DesignDir
from mkalpha_mj.evolve.loop.files import CheckpointError
from mkalpha_mj.util.lifecycle import die_with_parent
from mkalpha_mj.util.overrides import apply_tree
from mkalpha_mj.world.seeding import child_rng, episode_seeds

__all__ = ["DESIGN_TAG", "DesignResult", "layout_search", "load_design", "run_design", "start_tables"]

DESIGN_TAG = 29
"""First spawn key of every layout search's generator: ``child_rng(seed, DESIGN_TAG, epoch, index)``."""
CONFIRM_PURPOSE = "evaluate"
"""The confirmation episodes are test episodes (those of ``unseen.csv``), never trained on."""


def load_design(out_dir: str | os.PathLike[str]) -> tuple[DesignConfig, int]:
    """The config and seed of the design run in ``out_dir`` (for ``--resume``)."""
    return _from_meta(DesignDir(out_dir).load(), out_dir)


def _from_meta(meta: dict[str, Any], out_dir: str | os.PathLike[str]) -> tuple[DesignConfig, int]:
    try:
        return apply_tree(DesignConfig(), meta["config"], "config.json"), int(meta["seed"])
    except (TypeError, ValueError) as exc:
        raise CheckpointError(f"{out_dir}/config.json is not a design run's: {exc}") from None


def start_tables(files: Sequence[str | os.PathLike[str]], universe: Sequence[str]) -> dict[str, list[Any]]:
    """Extra starts by layout from controller files (a directory: every ``best_controller.json``
    under it, sorted by path), e.g. GP and NN bests; each must be for a layout of ``universe``."""
    from mkalpha_mj.controllers.files import load_controller

    known = set(universe)
    out: dict[str, list[Any]] = {}
    for f in files:
        path = Path(f)
        paths = sorted(path.rglob("best_controller.json")) if path.is_dir() else [path]
        if not paths:
            raise ValueError(f"no best_controller.json under {path}")
        for p in paths:
            ctl = load_controller(p)
            if ctl.layout.spec not in known:
                raise ValueError(f"{p} is for layout {ctl.layout.spec}, not one of the layouts searched")
            out.setdefault(ctl.layout.spec, []).append([str(p), list(ctl.table)])
    return out


class _Work:
    """The jobs of one run, done in order, each recorded as it finishes."""

    def __init__(
        self,
        config: DesignConfig,
        seed: int,
        rundir: DesignDir,
        records: dict[str, dict[str, Any]],
        starts: dict[str, list[Any]],
        ev: Evaluator,
        progress: Callable[[str], None] | None,
        pool: ProcessPoolExecutor | None = None,
    ) -> None:
        self.pool = pool
        self.futures: dict[str, Future[dict[str, Any]]] = {}
        self.config = config
        self.seed = seed
        self.dir = rundir
        self.records = records
        self.starts = starts
        self.ev = ev
        self.progress = progress
        self.universe = config.universe()
        self.index = {g: k for k, g in enumerate(self.universe)}
        self.rounds = halving_schedule(len(self.universe), config.halving)
        self.planned = config.planned_seconds()
        self.done_plan = 0.0  # planned seconds of the jobs done
        self.session_plan = 0.0  # of those done in this process
        self.t0 = time.monotonic()

    def _plan_s(self, decisions: int) -> float:
        return decisions / self.config.decisions_per_second + self.config.seconds_per_layout

    def _tell(self, phase: str, done: int, total: int, best: float, decisions: int) -> None:
        """Progress, with the time left: the plan's remaining seconds at this session's pace."""
        self.done_plan += self._plan_s(decisions)
        if self.progress is None:
            return
        pace = (time.monotonic() - self.t0) / self.session_plan if self.session_plan else 0.0
        left = max(self.planned - self.done_plan, 0.0) * pace
        eta = f", about {left / 60:.1f} min left" if pace else ""
        self.progress(f"design {phase}: {done}/{total} layouts, best {best:.2f}{eta}")

    def prefetch(self, jobs: Sequence[tuple[str, str, CeilingSettings, int, Sequence[int] | None]]) -> None:
        """With a layout pool, start the searches of ``jobs`` (key, genome, settings, epoch,
        carry) not done yet in the workers; :meth:`search` then takes their results in order."""
        if self.pool is None:
            return
        for key, genome, settings, epoch, carry in jobs:
            if key not in self.records and key not in self.futures:
                args = (
                    self.config,
                    self.seed,
                    self.index[genome],
                    genome,
                    settings,
                    epoch,
                    carry,
                    self.starts,
                )
                self.futures[key] = self.pool.submit(_pool_search, args)

    def search(
        self, key: str, genome: str, settings: CeilingSettings, epoch: int, carry: Sequence[int] | None
    ) -> dict[str, Any]:
        """One layout's ceiling search (journalled under ``key``, in the order asked)."""
        if key in self.records:
            return self.records[key]
        future = self.futures.pop(key, None)
        if future is not None:
            data = future.result()
        else:
            data = layout_search(
                self.ev,
                self.config,
                self.seed,
                self.index[genome],
                genome,
                settings,
                epoch,
                carry,
                self.starts,
            )
        self.session_plan += self._plan_s(_decisions(settings, self.config.steps))
        entry = self.dir.record(key, data)
        self.records[key] = entry
        return entry

    def confirm(self, genome: str, table: Sequence[int], fidelity: str) -> dict[str, Any]:
        """A finalist's table on the test episodes in one fidelity (journalled)."""
        key = f"confirm:{fidelity}:{genome}"
        if key in self.records:
            return self.records[key]
        runs = self.config.halving.confirm_runs
        scene = replace(self.config.scene, layout=genome, fidelity=fidelity)
        self.ev.use_scene(scene)
        ((fit, results),) = self.ev.fitness(
            [tuple(table)], episode_seeds(self.seed, CONFIRM_PURPOSE, 0, runs)
        )
        self.session_plan += self._plan_s(runs * self.config.steps)
        entry = self.dir.record(
            key,
            {
                "layout": genome,
                "fidelity": fidelity,
                "fitness": fit,
                "sd": float(np.std([r.fitness for r in results], ddof=1)) if runs > 1 else 0.0,
                "area_cells": float(np.mean([r.area_cells for r in results])),
                "collisions": float(np.mean([r.collisions for r in results])),
                "failed": int(sum(r.failed for r in results)),
            },
        )
        self.records[key] = entry
        return entry

    def run(self) -> tuple[str, tuple[int, ...], float]:
        """Every job in order; the winner's layout, table and final score."""
        h = self.config.halving
        alive = list(self.universe)
        carry: dict[str, Sequence[int]] = {}
        for plan in self.rounds:
            settings = plan.settings(h)
            self.prefetch([(f"r{plan.index}:{g}", g, settings, plan.index, carry.get(g)) for g in alive])
            scores: dict[str, float] = {}
            best = -np.inf
            for k, g in enumerate(alive):
                e = self.search(f"r{plan.index}:{g}", g, settings, plan.index, carry.get(g))
                scores[g] = float(e["score"])
                carry[g] = e["table"]
                best = max(best, scores[g])
                self._tell(
                    f"round {plan.index}", k + 1, len(alive), best, _decisions(settings, self.config.steps)
                )
            if plan.index == 0 and h.repeat_layouts:
                self._repeat(plan, settings)
            alive = survivors(scores, plan.keep, self.universe)
        final = h.final_settings()
        # the finalists' long searches run here, on --backend's workers (a few of them would
        # leave most layout workers idle)
        finals: dict[str, float] = {}
        best = -np.inf
        for k, g in enumerate(alive):
            e = self.search(f"final:{g}", g, final, FINAL_EPOCH, carry.get(g))
            finals[g] = float(e["score"])
            best = max(best, finals[g])
            self._tell("final", k + 1, len(alive), best, _decisions(final, self.config.steps))
        for k, g in enumerate(alive):
            for fidelity in ("wheeled", "planar"):
                self.confirm(g, self.records[f"final:{g}"]["table"], fidelity)
            self._tell("confirmation", k + 1, len(alive), best, h.confirm_runs * self.config.steps)
            self.done_plan += self._plan_s(h.confirm_runs * self.config.steps)
        (winner,) = survivors(finals, 1, self.universe)
        return winner, tuple(self.records[f"final:{winner}"]["table"]), finals[winner]

    def _repeat(self, plan: RoundPlan, settings: CeilingSettings) -> None:
        """Round 0 again for a sample of layouts, on episodes of its own (the noise figure)."""
        n = min(self.config.halving.repeat_layouts, len(self.universe))
        pick = child_rng(self.seed, DESIGN_TAG, REPEAT_EPOCH).choice(
            len(self.universe), size=n, replace=False
        )
        sample = [self.universe[int(i)] for i in sorted(pick)]
        self.prefetch([(f"repeat:{g}", g, settings, REPEAT_EPOCH, None) for g in sample])
        best = -np.inf
        for k, g in enumerate(sample):
            e = self.search(f"repeat:{g}", g, settings, REPEAT_EPOCH, None)
            best = max(best, float(e["score"]))
            self._tell("repeated round 0", k + 1, n, best, _decisions(settings, self.config.steps))


def layout_search(
    ev: Evaluator,
    config: DesignConfig,
    seed: int,
    index: int,
    genome: str,
    settings: CeilingSettings,
    epoch: int,
    carry: Sequence[int] | None,
    extra: dict[str, list[Any]],
) -> dict[str, Any]:
    """One layout's ceiling search, a pure function of its arguments: from its previous table
    (``carry``), the hand rule and its extra starts, with the generator
    ``child_rng(seed, DESIGN_TAG, epoch, index)``; the journal entry's data."""
    scene = replace(config.scene, layout=genome)
    ev.use_scene(scene)
    starts: list[tuple[str, Sequence[int]]] = []
    if carry is not None:
        starts.append(("previous", tuple(carry)))
    hand = reactive_table(scene.sensor_layout.angles_deg)
    if carry is None or tuple(carry) != hand:
        starts.append(("hand_reactive", hand))
    starts += [(str(label), tuple(t)) for label, t in extra.get(genome, [])]
    rng = child_rng(seed, DESIGN_TAG, epoch, index)
    res = ceiling_search(ev, starts, settings, seed, rng, epoch=epoch)
    return {
        "layout": genome,
        "score": res.score,
        "train_fitness": res.train_fitness,
        "table": list(res.table),
        "evaluations": res.evaluations,
        "validation_evaluations": res.validation_evaluations,
        "climbs": len(res.climbs),
        "local_optimum": res.local_optimum,
    }


def _pool_search(args: tuple[Any, ...]) -> dict[str, Any]:
    """:func:`layout_search` in a layout worker, on a serial evaluator of its own."""
    config = args[0]
    with Evaluator(config.scene, backend="serial") as ev:
        return layout_search(ev, *args)


def _decisions(settings: CeilingSettings, steps: int) -> int:
    return (settings.evaluations * settings.runs + settings.validation_runs) * steps


def run_design(
    config: DesignConfig,
    seed: int,
    out_dir: str | os.PathLike[str],
    *,
    start_files: Sequence[str | os.PathLike[str]] = (),
    resume: bool = False,
    backend: str = "process",
    workers: int | None = None,
    address: str | None = None,
    progress: Callable[[str], None] | None = None,
    layout_workers: int = 1,
) -> DesignResult:
    """``mkalpha design``: successive halving over every layout, then the outputs.

    Args:
        config: The run's settings (ignored on resume: the saved ones are used). With
            ``config.minutes`` set and the run new, the sizes are scaled to it first
            (:meth:`DesignConfig.sized_for_minutes`) and saved so.
        seed: Root seed of every episode and search.
        out_dir: Run directory.
        start_files: Controller files or directories of extra starts (GP/NN bests).
        resume: Continue the run in ``out_dir``.
        backend: Evaluation backend; results do not depend on it.
        workers: Worker count for the backend.
        address: Ray cluster address (``ray`` backend).
        progress: Called with a one-line status after every job.
        layout_workers: Processes that run whole layout searches side by side (each on a
            serial evaluator; 1: none, the searches run here on ``backend``). Results do
            not depend on it: the journal is written in the same order either way.
    """
    from mkalpha_mj import __version__
    from mkalpha_mj.evaluate.cache import FitnessCache

    rundir = DesignDir(out_dir)
    t0 = time.monotonic()
    starts: dict[str, list[Any]] = {}
    if layout_workers < 1:
        raise ValueError(f"layout_workers must be at least 1, got {layout_workers}")
    if resume:
        rundir.load()  # a missing or corrupt run is refused before anything is written
    else:  # every check before anything is written
        if config.minutes > 0:
            config = config.sized_for_minutes(config.minutes)
        starts = start_tables(start_files, config.universe())
        if (Path(out_dir) / "config.json").exists():
            raise CheckpointError(
                f"{out_dir} already holds a run; use --resume to continue it or choose another --out"
            )
    with rundir.locked():
        if resume:
            meta = rundir.load()
            config, seed = _from_meta(meta, out_dir)
            starts = meta["starts"]
            records = rundir.read_journal()
        else:
            rundir.create(config.to_json(), seed, starts, __version__)
            records = {}
        cache = FitnessCache()
        with contextlib.ExitStack() as stack:
            ev = stack.enter_context(
                Evaluator(config.scene, backend=backend, workers=workers, cache=cache, address=address)
            )
            pool = None
            if layout_workers > 1:
                pool = stack.enter_context(ProcessPoolExecutor(layout_workers, initializer=die_with_parent))
                stack.callback(pool.shutdown, wait=True, cancel_futures=True)
            work = _Work(config, seed, rundir, records, starts, ev, progress, pool)
            winner, table, score = work.run()
            timing = ev.timing.to_json()
        result = DesignResult(
            winner, table, score, records, work.rounds, work.universe, time.monotonic() - t0
        )
        write_outputs(Path(out_dir), config, seed, result, timing)
    return result
