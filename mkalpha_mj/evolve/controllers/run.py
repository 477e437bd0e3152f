"""``mkalpha evolve gp|nn``: a controller evolution run with its files (paper §4, §5, §6).

A run writes, under its output directory:

* ``config.json``: the whole resolved config and the seed (the run's identity);
* ``history.csv``: one row per generation equivalent (50 evaluations): the
  evaluations so far, best and mean fitness, the best individual's
  ``area_covered`` and ``collisions`` (means over the 10 episodes), the
  episodes simulated and served by the cache in that row;
* ``best_controller.json``: the best individual as a controller file (kind
  ``gp`` with ``expr``, or ``nn`` with ``weights``; always with ``table``,
  ``layout`` and ``provenance``);
* ``checkpoint/checkpoint.json``: written atomically every
  ``checkpoint_every`` evaluations; ``resume=True`` continues from it and ends
  exactly as an uninterrupted run would (the fitness cache is only a speed-up:
  it is rebuilt, not saved).

The run's settings, its budgets and labelled choices are
:class:`mkalpha_mj.evolve.controllers.config.EvolutionConfig`'s.
"""

from __future__ import annotations

import csv
import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from mkalpha_mj import __version__
from mkalpha_mj.controllers.files import Controller, save_controller
from mkalpha_mj.evaluate.cache import FitnessCache
from mkalpha_mj.evaluate.evaluator import BACKENDS, Evaluator
from mkalpha_mj.evolve import rundir
from mkalpha_mj.evolve.controllers.config import EvolutionConfig, config_from_json
from mkalpha_mj.evolve.controllers.problems import GPProblem, NNProblem
from mkalpha_mj.evolve.loop.contract import Progress, RunResult
from mkalpha_mj.evolve.loop.files import CHECKPOINT_MAX_BYTES
from mkalpha_mj.evolve.loop.observers import EvolutionObserver, Observers
from mkalpha_mj.evolve.loop.steady_state import run
from mkalpha_mj.evolve.rundir import load_run_config
from mkalpha_mj.util.safe_io import atomic_write_text, read_json_file, short
from mkalpha_mj.world.layout import parse_layout
from mkalpha_mj.world.seeding import episode_seeds

if TYPE_CHECKING:
    from mkalpha_mj.sim.trace import EpisodeTrace

__all__ = [
    "EvolutionResult",
    "load_config",
    "run_evolution",
    "run_fingerprint",
]

RESUME_OPTIONS = {
    "kind": "kind",
    "seed": "--seed",
    "layout": "--layout",
    "budget": "--budget",
    "evaluations": "--evaluations",
    "checkpoint_every": "--checkpoint-every",
    "relational": "--no-relational",
    "fidelity": "--fidelity",
    "protocol": "--protocol",
    "search": "--search",
}
"""What defines a run, by its command-line name: a resumed run keeps its saved values."""


def load_config(out_dir: str | os.PathLike[str]) -> tuple[EvolutionConfig, int]:
    """The config and seed of an existing run directory (for ``--resume``)."""
    return load_run_config(out_dir, lambda data: config_from_json(data["config"]))


def run_fingerprint(config: EvolutionConfig) -> dict[str, Any]:
    """What the checkpoint's fingerprint says of the run besides its loop and seed: the config in
    the flat form of runs made before the scene was nested, so committed checkpoints still resume."""
    return {"kind": config.kind, "config": config.legacy_json()}


def check_resume_options(out_dir: str | os.PathLike[str], given: dict[str, Any]) -> EvolutionConfig:
    """Refuse run options given with ``--resume`` that differ from the saved run's.

    Args:
        out_dir: The run directory.
        given: The options the user gave, keyed as in :data:`RESUME_OPTIONS` (``layout``
            as text; ``relational`` False for ``--no-relational``).

    Returns:
        The saved config.

    Raises:
        ValueError: One line naming the first conflicting option and the saved value.
    """
    config, seed = load_config(out_dir)
    saved = {
        "kind": config.kind,
        "seed": seed,
        "layout": config.scene.layout,
        "budget": config.budget,
        "evaluations": config.evaluations,
        "checkpoint_every": config.checkpoint_every,
        "relational": config.gp.relational,
        "fidelity": config.scene.fidelity,
        "protocol": config.protocol,
        "search": config.search,
    }
    slots = (config.scene.robot.sensors, config.scene.robot.n_slots)
    rundir.check_resume_options(
        out_dir, given, saved, RESUME_OPTIONS, normalise={"layout": lambda v: parse_layout(v, *slots).spec}
    )
    return config


@dataclass
class EvolutionResult:
    """The outcome of :func:`run_evolution`."""

    controller: Controller
    fitness: float
    history: list[dict[str, Any]]
    out_dir: Path
    evaluations: int
    cache_hit_rate: float
    episodes_simulated: int
    wall_s: float
    resumed_from: int | None


HISTORY_COLUMNS = (
    "evaluations",
    "generation_equivalent",
    "best_fitness",
    "mean_fitness",
    "population_best",
    "best_area_covered",
    "best_collisions",
    "count_episodes",
    "count_cache_hits",
    "count_failed",
    "reseeds",
)


RESAMPLED_COLUMNS = ("count_rescored", "count_validated", "validation_fitness")
"""Columns a ``resampled`` run's ``history.csv`` adds: re-scores, validations, the champion's fitness."""


def write_history(rows: list[dict[str, Any]], path: Path, extra: Sequence[str] = ()) -> None:
    """``history.csv``: one row per generation equivalent, fixed columns (and ``extra`` ones)."""
    columns = (*HISTORY_COLUMNS, *extra)
    lines = [",".join(columns)]
    for row in rows:
        lines.append(",".join(_csv_value(row.get(c, "")) for c in columns))
    atomic_write_text(path, "\n".join(lines) + "\n")


def _csv_value(value: Any) -> str:
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else str(value)
    return str(value)


def _merge_validation(history: list[dict[str, Any]], log: Sequence[dict[str, Any]]) -> None:
    """Put the champion's validation fitness (and validations done) on the history row of each GE."""
    by_evaluations = {int(r["evaluations"]): r for r in log}
    for row in history:
        entry = by_evaluations.get(int(row["evaluations"]))
        if entry is not None:
            row["validation_fitness"] = entry["validation_fitness"]
            row["count_validated"] = entry["count_validated"]


def read_history(path: str | os.PathLike[str]) -> list[dict[str, str]]:
    """Rows of a ``history.csv``."""
    with open(path, newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def _best_episode(config: EvolutionConfig, seed: int, best: Controller) -> EpisodeTrace:
    """The recorded episode of the run's best controller (``trace.trace_recorded_episode``)."""
    from mkalpha_mj.sim import trace

    return trace.trace_recorded_episode(best.table, replace(config.scene, layout=best.layout.spec), seed)


def run_evolution(
    config: EvolutionConfig,
    seed: int,
    out_dir: str | os.PathLike[str],
    *,
    resume: bool = False,
    backend: str = "process",
    workers: int | None = None,
    address: str | None = None,
    progress: Callable[[str], None] | None = None,
    observers: Sequence[EvolutionObserver] = (),
) -> EvolutionResult:
    """Evolve a GP or NN controller and write the run's files.

    Everything is validated before the first file is written (docs/decisions.md D17), and the run
    directory is locked while the run works in it.

    Args:
        config: The run's settings (ignored on resume: the saved one is used).
        seed: Root seed (ignored on resume).
        out_dir: Run directory.
        resume: Continue the checkpoint in ``out_dir``.
        backend: Evaluation backend; results do not depend on it.
        workers: Worker count for the backend.
        address: Ray cluster address.
        progress: Called with a one-line status after each batch (a subscriber of the
            progress lines only).
        observers: Subscribers of the run (:class:`~mkalpha_mj.evolve.loop.observers.EvolutionObserver`):
            each new history row (on resume the checkpoint's rows first, in ``on_start``) and,
            at the end, the best controller; ``--record`` subscribes a
            :class:`mkalpha_mj.recording.RunRecording`.
    """
    out = Path(out_dir)
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}; choose one of {', '.join(BACKENDS)}")
    if resume:
        config, seed = load_config(out)
    else:
        rundir.refuse_existing(out)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {short(seed)}")
    config.loop()  # its settings are checked here, before any file is written
    rundir.check_run_outputs(out)
    scene = config.scene
    ev = Evaluator(scene, backend=backend, workers=workers, cache=FitnessCache(), address=address)
    with rundir.open_run(out, resume) as start, ev:
        return _evolve(config, int(seed), out, start, ev, Observers(observers, progress))


def _evolve(
    config: EvolutionConfig,
    seed: int,
    out: Path,
    start_as: rundir.RunStart,
    ev: Evaluator,
    report: Observers,
) -> EvolutionResult:
    import time

    scene = ev.scene
    layout = scene.sensor_layout
    seeds = episode_seeds(seed, "fitness", 0, config.runs)
    resampling = config.resampling(seed)
    start = time.perf_counter()
    cache = ev.cache
    assert cache is not None
    ckpt_dir = out / rundir.CHECKPOINT_DIR
    afresh, resume = start_as.afresh, start_as.resume
    if not resume:
        rundir.write_run_config(out, {"config": config.to_json(), "seed": int(seed), "version": __version__})
    problem: GPProblem | NNProblem
    if config.kind == "gp":
        problem = GPProblem(config.gp, ev, seeds, layout.n_sensors, resampling)
    else:
        problem = NNProblem(config.nn, ev, seeds, layout.n_sensors, resampling)
    if not resume:
        problem.start_journal(ckpt_dir)
    try:
        earlier: list[Any] = []
        if resume and report.observers:  # the rows before, for the subscribers (read only for them)
            saved = read_json_file(ckpt_dir / "checkpoint.json", CHECKPOINT_MAX_BYTES, "checkpoint")
            earlier = saved.get("history", []) if isinstance(saved, dict) else []
        report.on_start(earlier)
        if afresh:
            report.on_progress(
                f"evolve {config.kind}: no checkpoint in {out} yet; starting afresh from config.json"
            )

        def status(p: Progress) -> None:
            report.on_progress(
                f"evolve {config.kind}: {p.evaluations}/{p.budget} evaluations, "
                f"best {p.best_fitness:.2f}, mean {p.mean_fitness:.2f}, "
                f"cache {cache.hit_rate:.0%}"
            )

        if not resume:  # the bar from the start: the first population takes a while
            report.on_progress(
                f"evolve {config.kind}: 0/{config.evaluations} evaluations, scoring the first population"
            )
        result: RunResult[Any] = run(
            problem,
            config.loop(),
            seed,
            checkpoint_dir=ckpt_dir,
            resume=resume,
            fingerprint=run_fingerprint(config),
            progress_fn=status,
            history_fn=report.on_generation,
        )
        best, best_fitness = result.best, result.best_fitness
        extra_columns: tuple[str, ...] = ()
        if resampling is not None:  # the reported best: the validation champion, the last GE validated too
            problem.validate(result.population, result.fitness, result.evaluations)
            _merge_validation(result.history, problem.validation_log)
            best, best_fitness = problem.champion, problem.champion_validation
            extra_columns = RESAMPLED_COLUMNS
        if config.unique_tables:  # children still repeating a member's table after UNIQUE_TRIES re-breeds
            extra_columns += ("count_refused_repeats",)
        simulated = ev.timing.episodes_simulated
        cache.close()
        write_history(result.history, out / "history.csv", extra_columns)
        provenance = {
            "seed": int(seed),
            "budget": config.budget,
            "version": __version__,
            "kind": config.kind,
            "evaluations": result.evaluations,
            "fitness": best_fitness,
            "arena": scene.arena,
            "arena_seed": scene.arena_seed,
            "runs": config.runs,
            "steps": config.steps,
            "scene": scene.key,
        }
        if resampling is not None:
            provenance.update(
                protocol=config.protocol,
                validation_fitness=problem.champion_validation,
                training_fitness=problem.champion_training,
                validation_runs=config.validation_runs,
            )
        if config.search != "paper":
            provenance["search"] = config.search
        if scene.fidelity != "wheeled":
            provenance["fidelity"] = scene.fidelity
        if config.kind == "gp":
            controller = Controller.from_tree(best, layout, provenance, robot=scene.robot)
        else:
            controller = Controller.from_weights(
                best, layout, config.nn.hidden, provenance, robot=scene.robot
            )
        controller = controller.with_scene(scene)  # the settings off their defaults, if any
        save_controller(controller, out / "best_controller.json")
        report.on_finish(controller, lambda: _best_episode(config, int(seed), controller))
    finally:
        report.close()
    return EvolutionResult(
        controller=controller,
        fitness=best_fitness,
        history=result.history,
        out_dir=out,
        evaluations=result.evaluations,
        cache_hit_rate=cache.hit_rate,
        episodes_simulated=simulated,
        wall_s=time.perf_counter() - start,
        resumed_from=result.resumed_from,
    )
