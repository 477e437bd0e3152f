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

Budgets: ``smoke`` (3 generation equivalents of tiny episodes, seconds: tests),
``quick`` (20 generation equivalents of full episodes, minutes: ``make demo``
and the studies) and ``paper`` (1000 generation equivalents = 50,000
evaluations of 10 x 600 decisions, the paper's GP budget).

Two labelled choices of issue 13, each ``paper`` by default (the committed
results were made with it, and its ``config.json`` is unchanged):

* ``protocol``: ``paper`` (10 fixed training episodes) or ``resampled`` (fresh
  episodes every generation equivalent, the reported best chosen on a fixed
  validation set; :mod:`mkalpha_mj.evolve.controller_problems`). A
  ``resampled`` run's ``best_controller.json`` is the validation champion, its
  provenance gives ``validation_fitness`` and ``training_fitness``, and
  ``history.csv`` gains ``count_rescored`` and ``validation_fitness``;
* ``search``: ``paper`` (Table 3 as it stands) or ``strong``, ours: a
  population of 100, reseeding after 200 evaluations without a new best
  (which fires within ``quick``'s 1000; the paper's ``reseed_after`` is the
  whole quick budget), and no two members with the same table
  (``unique_tables``: a child repeating a member's table is bred again;
  ``history.csv`` gains ``count_refused_repeats``, those refused after 20 tries).
"""

from __future__ import annotations

import csv
import json
import math
import os
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field, fields, is_dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from mkalpha_mj import __version__
from mkalpha_mj.arenas import ArenaConfig
from mkalpha_mj.controllers import gp, neural
from mkalpha_mj.controllers.files import Controller, save_controller
from mkalpha_mj.episode import TaskConfig
from mkalpha_mj.evolve.checkpoints import CHECKPOINT_MAX_BYTES, CheckpointError
from mkalpha_mj.evolve.controller_problems import GPProblem, NNProblem, Resampling
from mkalpha_mj.evolve.observers import EvolutionObserver, Observers
from mkalpha_mj.evolve.steady_state import Progress, RunResult, SteadyStateConfig, run
from mkalpha_mj.layout import parse_layout
from mkalpha_mj.lifecycle import lock_directory
from mkalpha_mj.planar import PlanarConfig
from mkalpha_mj.robot_config import RobotConfig
from mkalpha_mj.rollout import BACKENDS, Evaluator, FitnessCache, Scene
from mkalpha_mj.safe_io import atomic_write_text, clean_leftover_temporaries, read_json_file, short
from mkalpha_mj.seeding import episode_seeds

if TYPE_CHECKING:
    from mkalpha_mj.trace import EpisodeTrace

__all__ = [
    "BUDGETS",
    "PROTOCOLS",
    "SEARCHES",
    "EvolutionConfig",
    "EvolutionResult",
    "load_config",
    "run_evolution",
]

KINDS = ("gp", "nn")
GENERATION = 50  # evaluations per generation equivalent (the population of Table 3)
BUDGETS: dict[str, dict[str, int]] = {
    "smoke": {"evaluations": 150, "runs": 2, "steps": 60, "checkpoint_every": 50},
    "quick": {"evaluations": 1000, "runs": 10, "steps": 600},
    "scale": {"evaluations": 10_000, "runs": 10, "steps": 600},
    "paper": {"evaluations": 50_000, "runs": 10, "steps": 600},
}
"""Evaluation budgets: ``scale`` is 200 generation equivalents (issue 13's floor for a claim), ``paper``
Table 3's 1000."""
PROTOCOLS = ("paper", "resampled")
SEARCHES = ("paper", "strong")
STRONG_POPULATION = 100
STRONG_RESEED_AFTER = 200
"""The ``strong`` search: population 100 and reseeding after 200 evaluations (4 GE) without a new best."""
_ADDED_DEFAULTS: dict[str, Any] = {
    "protocol": "paper",
    "validation_runs": 10,
    "validate_top": 5,
    "search": "paper",
    "unique_tables": False,
    "fidelity": "wheeled",
}
"""Fields added after results were committed: left out of ``config.json`` at these values,
so an earlier run's file still matches its config (and its checkpoint's fingerprint)."""
MAX_EVALUATIONS = 10**8
MAX_RUNS = 10_000
MAX_STEPS = 100_000
CONFIG_MAX_BYTES = 1 << 20
"""Largest ``config.json`` read on resume."""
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


@dataclass(frozen=True)
class EvolutionConfig:
    """Everything that defines a controller evolution run (saved whole in ``config.json``).

    Attributes:
        kind: ``gp`` or ``nn``.
        budget: The preset it came from (``smoke``, ``quick``, ``paper`` or ``custom``).
        layout: Sensor layout (genome string, ``uniform`` or ``angles:...``).
        evaluations: Fitness evaluations in all (1000 generation equivalents of 50 = 50,000).
        runs: Episodes per evaluation (10, §4).
        steps: Decisions per episode (600, §4).
        arena: The training arena (the maze, §4).
        arena_seed: Which maze.
        batch_size: Children bred per batch, evaluated in parallel (a loop setting,
            never the worker count, so results do not depend on the machine).
        reseed_after: Evaluations without a new best before random reseeding (§4).
        checkpoint_every: Evaluations between checkpoints.
        protocol: Training protocol: ``paper`` (fixed episodes) or ``resampled``.
        validation_runs: Validation episodes (``resampled``).
        validate_top: Members scored on validation at each GE boundary (``resampled``).
        search: Which search settings the config came from: ``paper`` (Table 3) or
            ``strong`` (ours; :meth:`preset` sets population, reseeding and ``unique_tables``).
        unique_tables: Refuse a child whose table equals a member's (``strong``).
        gp: GP settings (Table 3).
        nn: Neural-network settings (Table 3, §5).
        task: Episode settings (noise, primitives, fitness weights).
        robot: Robot and physics settings.
        arena_config: Arena settings.
        fidelity: The physics model of the fitness episodes, ``wheeled`` (the
            reference, the default) or ``planar`` (:mod:`mkalpha_mj.planar`).
        planar: The planar fidelity's settings (used when ``fidelity`` is ``planar``).
    """

    kind: str = "gp"
    budget: str = "quick"
    layout: str = "101000010000010"
    evaluations: int = 1000
    runs: int = 10
    steps: int = 600
    arena: str = "maze"
    arena_seed: int = 0
    batch_size: int = 10
    reseed_after: int = 1000
    checkpoint_every: int = 250
    protocol: str = "paper"
    validation_runs: int = 10
    validate_top: int = 5
    search: str = "paper"
    unique_tables: bool = False
    gp: gp.GPConfig = field(default_factory=gp.GPConfig)
    nn: neural.NNConfig = field(default_factory=neural.NNConfig)
    task: TaskConfig = field(default_factory=TaskConfig)
    robot: RobotConfig = field(default_factory=RobotConfig)
    arena_config: ArenaConfig = field(default_factory=ArenaConfig)
    fidelity: str = "wheeled"
    planar: PlanarConfig = field(default_factory=PlanarConfig)

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"unknown controller kind {self.kind!r}; choose gp or nn")
        if self.budget not in (*BUDGETS, "custom"):
            raise ValueError(f"unknown budget {self.budget!r}; choose {', '.join(BUDGETS)} or custom")
        object.__setattr__(self, "layout", parse_layout(self.layout).spec)
        if self.runs < 1 or self.steps < 1:
            raise ValueError(f"runs and steps must be positive, got {self.runs} and {self.steps}")
        if self.protocol not in PROTOCOLS:
            raise ValueError(f"unknown protocol {self.protocol!r}; choose {' or '.join(PROTOCOLS)}")
        if self.search not in SEARCHES:
            raise ValueError(f"unknown search {self.search!r}; choose {' or '.join(SEARCHES)}")
        if self.validation_runs < 1 or self.validate_top < 1:
            raise ValueError(
                f"validation_runs and validate_top must be positive, got {self.validation_runs} "
                f"and {self.validate_top}"
            )
        if self.runs > MAX_RUNS or self.steps > MAX_STEPS or self.evaluations > MAX_EVALUATIONS:
            raise ValueError(
                f"runs, steps and evaluations must be at most {MAX_RUNS}, {MAX_STEPS} and "
                f"{MAX_EVALUATIONS}, got {short(self.runs)}, {short(self.steps)} and "
                f"{short(self.evaluations)}"
            )
        if self.evaluations < self.population:
            raise ValueError(
                f"budget of {self.evaluations} evaluations is smaller than the population ({self.population})"
            )
        if self.task.decisions != self.steps:
            object.__setattr__(self, "task", replace(self.task, decisions=self.steps))

    @property
    def population(self) -> int:
        """Population size of the chosen kind."""
        return self.gp.population_size if self.kind == "gp" else self.nn.population

    @property
    def tournament_size(self) -> int:
        """Tournament size of the chosen kind (5-10% of the population, Table 3)."""
        return self.gp.tournament_size if self.kind == "gp" else self.nn.tournament_size

    @classmethod
    def preset(cls, kind: str, budget: str, search: str = "paper", **overrides: Any) -> EvolutionConfig:
        """A budget preset, with the ``search`` settings (``paper`` or ``strong``), any field overridden."""
        if budget not in BUDGETS:
            raise ValueError(f"unknown budget {budget!r}; choose {', '.join(BUDGETS)}")
        if search not in SEARCHES:
            raise ValueError(f"unknown search {search!r}; choose {' or '.join(SEARCHES)}")
        values: dict[str, Any] = {"kind": kind, "budget": budget, "search": search, **BUDGETS[budget]}
        if search == "strong":
            values.update(
                reseed_after=STRONG_RESEED_AFTER,
                unique_tables=True,
                gp=gp.GPConfig(population_size=STRONG_POPULATION),
                nn=neural.NNConfig(population=STRONG_POPULATION, tournament_size=STRONG_POPULATION // 10),
            )
        values.update({k: v for k, v in overrides.items() if v is not None})
        return cls(**values)

    def scene(self) -> Scene:
        """The scene every fitness episode runs in."""
        return Scene.of(self)

    def loop(self) -> SteadyStateConfig:
        """The steady-state loop's settings."""
        return SteadyStateConfig(
            population_size=self.population,
            tournament_size=self.tournament_size,
            evaluations=self.evaluations,
            batch_size=self.batch_size,
            reseed_after=self.reseed_after,
            log_every=GENERATION,
            checkpoint_every=self.checkpoint_every,
            unique_phenotypes=self.unique_tables,
        )

    def resampling(self, seed: int) -> Resampling | None:
        """The ``resampled`` protocol's settings for a run of ``seed`` (``None`` for ``paper``)."""
        if self.protocol != "resampled":
            return None
        return Resampling(int(seed), self.runs, GENERATION, self.validation_runs, self.validate_top)

    def to_json(self) -> dict[str, Any]:
        """The whole config as JSON-ready data (later fields left out at their defaults)."""
        data = asdict(self)
        data["gp"] = self.gp.to_dict()
        data["robot"] = self.robot.to_json()
        if self.fidelity == "wheeled":
            del data["planar"]  # only a planar run has planar settings
        for name, default in _ADDED_DEFAULTS.items():
            if data[name] == default:
                del data[name]
        return data


def config_from_json(data: dict[str, Any]) -> EvolutionConfig:
    """Rebuild a config saved by :meth:`EvolutionConfig.to_json`."""
    try:
        values = dict(data)
        values["gp"] = gp.GPConfig.from_dict(values["gp"])
        values["nn"] = neural.NNConfig(**values["nn"])
        values["task"] = TaskConfig(**values["task"])
        values["robot"] = RobotConfig(**values["robot"])
        values["arena_config"] = ArenaConfig(**values["arena_config"])
        if "planar" in values:
            values["planar"] = PlanarConfig(**values["planar"])
        config = EvolutionConfig(**values)
        _check_field_types(config, EvolutionConfig(), "config")
        return config
    except (KeyError, TypeError, AttributeError, OverflowError, RecursionError) as exc:
        raise ValueError(f"config.json is not an evolution config ({short(str(exc), 120)})") from None


def _check_field_types(value: Any, default: Any, where: str) -> None:
    """Every scalar field of a saved config has its default's type (an int where an int goes:
    a config read from a file is checked as strictly as one built from options)."""
    for f in fields(value):
        got, want = getattr(value, f.name), getattr(default, f.name)
        name = f"{where}.{f.name}"
        if is_dataclass(want):
            _check_field_types(got, want, name)
        elif isinstance(want, bool):
            ok = isinstance(got, bool)
        elif isinstance(want, int):
            ok = isinstance(got, int) and not isinstance(got, bool)
        elif isinstance(want, float):
            ok = isinstance(got, (int, float)) and not isinstance(got, bool) and got == got  # not NaN
        elif isinstance(want, str):
            ok = isinstance(got, str)
        else:
            continue
        if not is_dataclass(want) and not ok:
            raise ValueError(f"{name} = {short(got)} is not of type {type(want).__name__}")


def load_config(out_dir: str | os.PathLike[str]) -> tuple[EvolutionConfig, int]:
    """The config and seed of an existing run directory (for ``--resume``)."""
    path = Path(out_dir) / "config.json"
    if not path.exists():
        raise CheckpointError(f"no run to resume in {out_dir} (config.json is missing)")
    try:
        data = read_json_file(path, CONFIG_MAX_BYTES, "run config")
        seed = data["seed"]
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise ValueError(f"seed {short(seed)} is not a non-negative integer")
        return config_from_json(data["config"]), seed
    except (KeyError, TypeError, ValueError) as exc:
        raise CheckpointError(f"{path} is corrupt or foreign: {short(str(exc), 160)}") from None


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
        "layout": config.layout,
        "budget": config.budget,
        "evaluations": config.evaluations,
        "checkpoint_every": config.checkpoint_every,
        "relational": config.gp.relational,
        "fidelity": config.fidelity,
        "protocol": config.protocol,
        "search": config.search,
    }
    for name, value in given.items():
        if name == "layout":
            value = parse_layout(value).spec
        if value != saved[name]:
            option = RESUME_OPTIONS[name]
            shown = "given" if name == "relational" else short(value)
            raise ValueError(
                f"--resume {short(str(out_dir), 80)}: {option} {shown} conflicts with the saved run's "
                f"{short(saved[name])}; omit it or give the saved value"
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
    from mkalpha_mj import trace

    return trace.trace_recorded_episode(
        best.table,
        best.layout,
        config.arena,
        arena_seed=config.arena_seed,
        seed=seed,
        steps=config.steps,
        task_config=config.task,
        robot_config=config.robot,
        fidelity=config.fidelity,
    )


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

    Everything is validated before the first file is written (issue 16), and the run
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
        observers: Subscribers of the run (:class:`~mkalpha_mj.evolve.observers.EvolutionObserver`):
            each new history row (on resume the checkpoint's rows first, in ``on_start``) and,
            at the end, the best controller; ``--record`` subscribes a
            :class:`mkalpha_mj.recording.RunRecording`.
    """
    out = Path(out_dir)
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}; choose one of {', '.join(BACKENDS)}")
    if resume:
        config, seed = load_config(out)
    elif (out / "checkpoint" / "checkpoint.json").exists():
        raise CheckpointError(
            f"{out} already holds a run; use --resume to continue it or choose another --out"
        )
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {short(seed)}")
    config.loop()  # its settings are checked here, before any file is written
    scene = config.scene()
    ev = Evaluator(scene, backend=backend, workers=workers, cache=FitnessCache(), address=address)
    out.mkdir(parents=True, exist_ok=True)
    with lock_directory(out), ev:
        return _evolve(config, int(seed), out, resume, ev, Observers(observers, progress))


def _evolve(
    config: EvolutionConfig,
    seed: int,
    out: Path,
    resume: bool,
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
    ckpt_dir = out / "checkpoint"
    clean_leftover_temporaries(out)
    clean_leftover_temporaries(ckpt_dir)
    has_checkpoint = (ckpt_dir / "checkpoint.json").exists()
    if not resume and has_checkpoint:  # another run got here first
        raise CheckpointError(
            f"{out} already holds a run; use --resume to continue it or choose another --out"
        )
    afresh = resume and not has_checkpoint
    resume = resume and has_checkpoint
    if not resume:
        atomic_write_text(
            out / "config.json",
            json.dumps(
                {"config": config.to_json(), "seed": int(seed), "version": __version__},
                indent=2,
                sort_keys=True,
                default=str,
            )
            + "\n",
        )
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

        result: RunResult[Any] = run(
            problem,
            config.loop(),
            seed,
            checkpoint_dir=ckpt_dir,
            resume=resume,
            fingerprint={"kind": config.kind, "config": config.to_json()},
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
            "arena": config.arena,
            "arena_seed": config.arena_seed,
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
        if config.fidelity != "wheeled":
            provenance["fidelity"] = config.fidelity
        if config.kind == "gp":
            controller = Controller.from_tree(best, layout, provenance)
        else:
            controller = Controller.from_weights(best, layout, config.nn.hidden, provenance)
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
