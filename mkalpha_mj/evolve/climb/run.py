"""``mkalpha evolve climb``: a hill-climbing run with its files (docs/decisions.md D12.1).

:func:`run_climb` climbs (:func:`mkalpha_mj.evolve.climb.search.hill_climb`) from the starts
:func:`start_tables` reads, with the settings of a
:class:`~mkalpha_mj.evolve.climb.config.ClimbConfig`, and writes the run directory;
:func:`load_climb` reads one back for ``--resume``.
"""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from mkalpha_mj.evaluate.evaluator import Evaluator
from mkalpha_mj.evolve import rundir
from mkalpha_mj.evolve.climb.config import ClimbConfig
from mkalpha_mj.evolve.climb.search import ClimbResult, hill_climb
from mkalpha_mj.evolve.rundir import load_run_config
from mkalpha_mj.util.overrides import apply_tree
from mkalpha_mj.util.safe_io import atomic_write_text
from mkalpha_mj.world.layout import SensorLayout, parse_layout
from mkalpha_mj.world.seeding import check_seed

__all__ = [
    "check_resume_options",
    "load_climb",
    "run_climb",
    "start_tables",
]

CLIMB_COLUMNS = (
    "climb",
    "start",
    "start_fitness",
    "fitness",
    "moves",
    "evaluations",
    "local_optimum",
    "start_table",
    "table",
)


RESUME_OPTIONS = {
    "seed": "--seed",
    "layout": "--layout",
    "budget": "--budget",
    "evaluations": "--evaluations",
    "checkpoint_every": "--checkpoint-every",
    "fidelity": "--fidelity",
    "random_starts": "--no-random-starts",
    "start": "--start",
    "hand": "--no-hand",
}
"""What defines a climb, by its command-line name: a resumed climb keeps its saved values."""


def load_climb(out_dir: str | os.PathLike[str]) -> tuple[ClimbConfig, int, list[tuple[str, tuple[int, ...]]]]:
    """The config, seed and starts of an existing climb directory (for ``--resume``)."""
    starts: list[tuple[str, tuple[int, ...]]] = []

    def parse(data: dict[str, Any]) -> ClimbConfig:
        if not isinstance(data["config"], dict) or "budget" not in data["config"]:
            raise ValueError("no climb config in it")
        config = apply_tree(ClimbConfig(), data["config"], "config.json")  # nested, or the flat form
        starts.extend((str(label), tuple(int(c) for c in table)) for label, table in data["starts"])
        return config

    config, seed = load_run_config(out_dir, parse, "climb")
    return config, seed, starts


def check_resume_options(out_dir: str | os.PathLike[str], given: dict[str, Any]) -> ClimbConfig:
    """Refuse run options given with ``--resume`` that differ from the saved climb's (one line).

    ``given`` is keyed as :data:`RESUME_OPTIONS`: ``layout`` as text, ``random_starts`` and
    ``hand`` as the flags' meaning, ``start`` the list of start files (refused when given: the
    saved climb keeps the starts it read).
    """
    config, seed, starts = load_climb(out_dir)
    saved = {
        "seed": seed,
        "layout": config.scene.layout,
        "budget": config.budget,
        "evaluations": config.evaluations,
        "checkpoint_every": config.checkpoint_every,
        "fidelity": config.scene.fidelity,
        "random_starts": config.random_starts,
        "start": [],
        "hand": bool(starts) and starts[0][0] == "hand_reactive",
    }
    robot = config.scene.robot
    rundir.check_resume_options(
        out_dir,
        given,
        saved,
        RESUME_OPTIONS,
        normalise={"layout": lambda v: parse_layout(v, robot.sensors, robot.n_slots).spec},
        hidden=frozenset({"random_starts", "start", "hand"}),
    )
    return config


def start_tables(
    layout: str | SensorLayout, start_files: Sequence[str | os.PathLike[str]] = (), hand: bool = True
) -> list[tuple[str, tuple[int, ...]]]:
    """The starts of a climb: the hand-written rule, then each controller file in order.

    A directory stands for every ``best_controller.json`` under it (sorted by path)
    made for ``layout``; a file made for another layout is an error.
    """
    from mkalpha_mj.controllers.files import load_controller
    from mkalpha_mj.controllers.table import reactive_table

    lay = parse_layout(layout)
    starts: list[tuple[str, tuple[int, ...]]] = []
    if hand:
        starts.append(("hand_reactive", reactive_table(lay.angles_deg)))
    for f in start_files:
        path = Path(f)
        if path.is_dir():
            files = sorted(path.rglob("best_controller.json"))
            mine = [
                (str(c), ctl.table)
                for c, ctl in ((c, load_controller(c)) for c in files)
                if ctl.layout.spec == lay.spec
            ]
            if not mine:
                raise ValueError(f"no best_controller.json for layout {lay.spec} under {path}")
            starts.extend(mine)
            continue
        controller = load_controller(path)
        if controller.layout.spec != lay.spec:
            raise ValueError(f"{path} is for layout {controller.layout.spec}, the climb's is {lay.spec}")
        starts.append((str(path), controller.table))
    return starts


def run_climb(
    config: ClimbConfig,
    seed: int,
    out_dir: str | os.PathLike[str],
    *,
    start_files: Sequence[str | os.PathLike[str]] = (),
    hand: bool = True,
    resume: bool = False,
    backend: str = "process",
    workers: int | None = None,
    address: str | None = None,
    progress: Callable[[str], None] | None = None,
) -> ClimbResult:
    """``mkalpha evolve climb``: climb from the hand rule, controller files and random tables.

    Writes ``config.json`` (config, seed, the start tables), ``history.csv``
    (evaluations, best_fitness at every new best), ``climbs.csv`` (one row per
    climb), ``best_controller.json`` (kind ``table``; provenance with
    ``fitness``, ``local_optimum`` and ``evaluations``) and
    ``checkpoint/checkpoint.json`` every ``config.checkpoint_every`` evaluations;
    ``resume=True`` continues it and ends exactly as an uninterrupted climb.

    Args:
        config: The run's settings (ignored on resume: the saved one is used).
        seed: Root seed: training episodes ``episode_seeds(seed, "fitness", 0, runs)``
            (those of a GP run of the same seed), scan orders and random starts.
        out_dir: Run directory.
        start_files: Controller files or directories (see :func:`start_tables`).
        hand: Climb from the hand-written reactive rule first.
        resume: Continue the checkpoint in ``out_dir`` (config, seed and starts from its
            ``config.json``).
        backend: Evaluation backend; results do not depend on it.
        workers: Worker count for the backend.
        address: Ray cluster address (``ray`` backend).
        progress: Called with a one-line status after each batch.
    """
    from mkalpha_mj import __version__
    from mkalpha_mj.controllers.files import Controller, save_controller
    from mkalpha_mj.controllers.table import table_text
    from mkalpha_mj.evaluate.cache import FitnessCache
    from mkalpha_mj.world.seeding import episode_seeds

    out = Path(out_dir)
    if resume:
        config, seed, starts = load_climb(out)
    else:
        rundir.refuse_existing(out)
        starts = start_tables(config.scene.sensor_layout, start_files, hand)
    check_seed(seed)
    rundir.check_run_outputs(out, ("climbs.csv",))
    scene = config.scene
    layout = scene.sensor_layout

    def report(done: int, best: float) -> None:
        if progress is not None:
            progress(f"evolve climb: {done}/{config.evaluations} evaluations, best {best:.2f}")

    seeds = episode_seeds(seed, "fitness", 0, config.runs)
    # the flat form, as before the scene was nested: committed checkpoints still resume
    run_settings = {k: v for k, v in config.legacy_json().items() if k != "checkpoint_every"}
    cache = FitnessCache()
    ev = Evaluator(scene, backend=backend, workers=workers, cache=cache, address=address)
    with rundir.open_run(out, resume) as start_as, ev:
        if not start_as.resume:
            meta = {
                "config": config.to_json(),
                "seed": int(seed),
                "starts": [[label, list(table)] for label, table in starts],
                "version": __version__,
            }
            rundir.write_run_config(out, meta)
        if start_as.afresh and progress is not None:
            progress(f"evolve climb: no checkpoint in {out} yet; starting afresh from config.json")
        result = hill_climb(
            ev,
            seeds,
            starts,
            config.evaluations,
            seed,
            batch_size=config.batch_size,
            random_starts=config.random_starts,
            progress_fn=report,
            checkpoint_dir=out / "checkpoint",
            checkpoint_every=config.checkpoint_every,
            resume=start_as.resume,
            fingerprint=run_settings,
        )
        cache.close()
        lines = ["evaluations,best_fitness"] + [
            f"{r['evaluations']},{r['best_fitness']!r}" for r in result.history
        ]
        atomic_write_text(out / "history.csv", "\n".join(lines) + "\n")
        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        writer.writerow(CLIMB_COLUMNS)
        for k, c in enumerate(result.climbs):
            fits = (repr(c.start_fitness), repr(c.fitness))
            tables = (table_text(c.start_table), table_text(c.table))
            writer.writerow((k, c.start, *fits, c.moves, c.evaluations, c.local_optimum, *tables))
        atomic_write_text(out / "climbs.csv", buf.getvalue())
        provenance = {
            "seed": int(seed),
            "budget": config.budget,
            "kind": "climb",
            "evaluations": result.evaluations,
            "fitness": result.fitness,
            "local_optimum": result.local_optimum,
            "arena": scene.arena,
            "arena_seed": scene.arena_seed,
            "runs": config.runs,
            "steps": config.steps,
            "scene": scene.key,
        }
        controller = Controller.from_table(result.table, layout, provenance, robot=scene.robot)
        controller = controller.with_scene(scene)
        save_controller(controller, out / "best_controller.json")
    return result
