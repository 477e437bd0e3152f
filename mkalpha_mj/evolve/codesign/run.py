"""``mkalpha evolve codesign``: sensor layout and controller co-evolved in one genome (docs/decisions.md D13).

The paper's design is sequential: the sensor GA picks the layout by formula (1)
(§3), then the GP evolves a controller for it (§4). Here one genome, a
:class:`~mkalpha_mj.evolve.codesign.ops.Design`, holds both the layout (its
slots) and the controller (a command table, or a GP tree), and the one
steady-state loop of the project (:mod:`mkalpha_mj.evolve.loop.steady_state`:
tournaments, replace-worst, reseeding, checkpoints) evolves it. Variation and
the controller's repair after a layout change are in
:mod:`~mkalpha_mj.evolve.codesign.ops`; a child is bred as follows:

1. its layout: with ``layout_crossover_prob`` (when the two parents' layouts
   differ) the 1-point crossover of theirs, else the first parent's; then with
   ``layout_mutation_prob`` one layout mutation (a sensor moved to a free slot;
   with a sensor-count range, also one added or removed, the three drawn
   uniformly among those the range allows);
2. both parents' controllers repaired to that layout (kept sensors keep their
   meaning);
3. its controller from them as the controller searches breed: a tree by
   :func:`mkalpha_mj.controllers.gp.breed` (Table 3's probabilities), a table by
   uniform crossover with ``crossover_prob`` and one one-entry change with
   ``table_mutation_prob``.

**Fitness and budget** are the GP's (:mod:`mkalpha_mj.evolve.controllers.problems`):
one evaluation is one design's table scored on the run's training episodes
``episode_seeds(seed, "fitness", 0, runs)`` (those of a GP run or a climb of the
same seed), in the scene of its own layout, through the same evaluator and
exact fitness cache (keyed by scene, so one cache serves every layout); the
same budgets (``smoke``, ``quick``, ``scale``, ``paper``), population (50) and
tournament (Table 3).

A run writes ``config.json``, ``history.csv`` (the GP's columns and
``best_layout``, the best design's genome), ``best_controller.json`` (kind
``table`` or ``gp``, with its layout, which ``mkalpha evaluate`` and
``mkalpha export-c`` read) and ``checkpoint/`` (the loop's checkpoint and the
cache journal); ``resume=True`` ends exactly as an uninterrupted run.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mkalpha_mj import __version__
from mkalpha_mj.controllers import gp
from mkalpha_mj.controllers.files import Controller, save_controller
from mkalpha_mj.evaluate.cache import FitnessCache
from mkalpha_mj.evaluate.evaluator import BACKENDS, Evaluator
from mkalpha_mj.evolve import rundir
from mkalpha_mj.evolve.codesign.config import CodesignConfig, config_from_json, parse_sensors
from mkalpha_mj.evolve.codesign.ops import Design, genome_of
from mkalpha_mj.evolve.codesign.problem import CodesignProblem
from mkalpha_mj.evolve.controllers.run import write_history
from mkalpha_mj.evolve.loop.contract import Progress
from mkalpha_mj.evolve.loop.steady_state import run
from mkalpha_mj.evolve.rundir import load_run_config
from mkalpha_mj.util.safe_io import short
from mkalpha_mj.world.seeding import episode_seeds

__all__ = [
    "CodesignResult",
    "check_resume_options",
    "load_codesign",
    "run_codesign",
]

CODESIGN_COLUMNS = ("best_layout",)
"""The column ``history.csv`` adds to the GP's: the best design's layout genome."""
RESUME_OPTIONS = {
    "seed": "--seed",
    "budget": "--budget",
    "evaluations": "--evaluations",
    "checkpoint_every": "--checkpoint-every",
    "fidelity": "--fidelity",
    "controller": "--controller",
    "sensors": "--sensors",
}
"""What defines a run, by its command-line name: a resumed run keeps its saved values."""


def load_codesign(out_dir: str | os.PathLike[str]) -> tuple[CodesignConfig, int]:
    """The config and seed of an existing co-evolution directory (for ``--resume``)."""

    def parse(data: dict[str, Any]) -> CodesignConfig:
        if data.get("kind") != "codesign":
            raise ValueError("it is not a codesign run's")
        return config_from_json(data["config"])

    return load_run_config(out_dir, parse, "run")


def check_resume_options(out_dir: str | os.PathLike[str], given: dict[str, Any]) -> CodesignConfig:
    """Refuse run options given with ``--resume`` that differ from the saved run's (one line).

    ``given`` is keyed as :data:`RESUME_OPTIONS` (``sensors`` as its text).
    """
    config, seed = load_codesign(out_dir)
    saved = {
        "seed": seed,
        "budget": config.budget,
        "evaluations": config.evaluations,
        "checkpoint_every": config.checkpoint_every,
        "fidelity": config.scene.fidelity,
        "controller": config.controller,
        "sensors": (config.min_sensors, config.max_sensors),
    }
    rundir.check_resume_options(out_dir, given, saved, RESUME_OPTIONS, normalise={"sensors": parse_sensors})
    return config


@dataclass
class CodesignResult:
    """The outcome of :func:`run_codesign`."""

    controller: Controller
    fitness: float
    history: list[dict[str, Any]]
    out_dir: Path
    evaluations: int
    cache_hit_rate: float
    episodes_simulated: int
    layouts_seen: int
    wall_s: float
    resumed_from: int | None


def run_codesign(
    config: CodesignConfig,
    seed: int,
    out_dir: str | os.PathLike[str],
    *,
    resume: bool = False,
    backend: str = "process",
    workers: int | None = None,
    address: str | None = None,
    progress: Callable[[str], None] | None = None,
) -> CodesignResult:
    """Co-evolve layout and controller and write the run's files (see the module docstring).

    Args:
        config: The run's settings (ignored on resume: the saved one is used).
        seed: Root seed (ignored on resume): training episodes, loop streams.
        out_dir: Run directory.
        resume: Continue the checkpoint in ``out_dir``.
        backend: Evaluation backend; results do not depend on it.
        workers: Worker count for the backend.
        address: Ray cluster address.
        progress: Called with a one-line status after each batch.
    """
    out = Path(out_dir)
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}; choose one of {', '.join(BACKENDS)}")
    if resume:
        config, seed = load_codesign(out)
    else:
        rundir.refuse_existing(out)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {short(seed)}")
    loop = config.loop()
    first_scene = config.design_scene(tuple(range(config.min_sensors)))
    rundir.check_run_outputs(out)
    ev = Evaluator(first_scene, backend=backend, workers=workers, cache=FitnessCache(), address=address)
    start = time.perf_counter()
    with rundir.open_run(out, resume) as start_as, ev:
        ckpt_dir = out / rundir.CHECKPOINT_DIR
        resume = start_as.resume
        if not resume:
            meta = {"kind": "codesign", "config": config.to_json(), "seed": int(seed), "version": __version__}
            rundir.write_run_config(out, meta)
        seeds = episode_seeds(seed, "fitness", 0, config.runs)
        problem = CodesignProblem(config, ev, seeds)
        if not resume:
            problem.start_journal(ckpt_dir)
        cache = ev.cache
        assert cache is not None

        def report(p: Progress) -> None:
            if progress is not None:
                progress(
                    f"evolve codesign: {p.evaluations}/{p.budget} evaluations, best {p.best_fitness:.2f}, "
                    f"mean {p.mean_fitness:.2f}, cache {cache.hit_rate:.0%}"
                )

        if progress is not None and not resume:  # the bar from the start
            progress(f"evolve codesign: 0/{config.evaluations} evaluations, scoring the first population")
        result = run(
            problem,
            loop,
            seed,
            checkpoint_dir=ckpt_dir,
            resume=resume,
            # the flat form, as before the scene was nested: a checkpoint made then still resumes
            fingerprint={"kind": "codesign", "config": config.legacy_json()},
            progress_fn=report,
        )
        simulated = ev.timing.episodes_simulated
        cache.close()
        write_history(result.history, out / "history.csv", CODESIGN_COLUMNS)
        best: Design = result.best
        genome = genome_of(best.slots, config.n_slots)
        provenance = {
            "seed": int(seed),
            "budget": config.budget,
            "version": __version__,
            "kind": "codesign",
            "controller": config.controller,
            "evaluations": result.evaluations,
            "fitness": result.best_fitness,
            "arena": config.scene.arena,
            "arena_seed": config.scene.arena_seed,
            "runs": config.runs,
            "steps": config.steps,
            "sensors": config.sensors,
            "scene": config.design_scene(best.slots).key,
        }
        if config.scene.fidelity != "wheeled":
            provenance["fidelity"] = config.scene.fidelity
        if isinstance(best.controller, gp.Tree):
            controller = Controller.from_tree(best.controller, genome, provenance, robot=config.scene.robot)
        else:
            controller = Controller.from_table(best.controller, genome, provenance, robot=config.scene.robot)
        controller = controller.with_scene(config.design_scene(best.slots))
        save_controller(controller, out / "best_controller.json")
    layouts = {r.get("best_layout") for r in result.history}
    return CodesignResult(
        controller=controller,
        fitness=result.best_fitness,
        history=result.history,
        out_dir=out,
        evaluations=result.evaluations,
        cache_hit_rate=cache.hit_rate,
        episodes_simulated=simulated,
        layouts_seen=len(layouts),
        wall_s=time.perf_counter() - start,
        resumed_from=result.resumed_from,
    )
