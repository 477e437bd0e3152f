"""A ceiling for the controller searches: hill climbing over command tables (issue 13 item 1).

Every controller of a layout with N sensors is a table of 2^N commands (4^(2^N)
tables in all). This non-evolutionary optimiser climbs that space directly:
**first-improvement hill climbing** over the one-entry changes of a table
(each of the 2^N entries to each of the 3 other commands), with **restarts**,
on the same training episodes and exact fitness cache as a GP run of the same
seed (``episode_seeds(seed, "fitness", 0, runs)``), so its best says how far the
GP or NN best of that run is from a table the landscape holds.

* **Order.** Each scan of a table's neighbours visits them in a fresh random
  order from the climb's own stream (``SeedSequence(seed)``, first child); the
  first neighbour that scores strictly better becomes the current table. The
  neighbour that leads straight back to the previous table is known to be worse
  and is not scored.
* **Batches.** Neighbours are scored ``batch_size`` at a time (so a batch can run
  in parallel); within a batch the first improvement in scan order wins, and the
  whole batch counts. ``batch_size=1`` is the textbook algorithm. The batch size is
  a config value, never the worker count, so results do not depend on the machine.
* **Restarts.** A climb ends at a *local optimum* (a full scan found no better
  neighbour) or when the budget runs out. The next climb starts from the next
  given start (the hand-written reactive rule, GP/NN bests...), then from
  uniform random tables (the second child stream) until the budget is spent.
* **Budget.** Counted as the GP counts: one evaluation = one table scored on the
  training episodes, whether the cache serves its episodes or not; scoring a
  start counts too. The search stops at exactly ``evaluations`` (or earlier, with
  ``random_starts=False``, once every given start has reached its optimum).

The result is the best table, its training fitness, the history (evaluations ->
best), every climb (start, end, evaluations, local optimum or not), and whether
the best table's climb reached a local optimum (no one-entry change improves).
"""

from __future__ import annotations

import csv
import io
import json
import os
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from mkalpha_mj.arenas import ArenaConfig
from mkalpha_mj.controllers.table import N_COMMANDS, validate_table
from mkalpha_mj.episode import TaskConfig
from mkalpha_mj.layout import parse_layout
from mkalpha_mj.mjcf import RobotConfig
from mkalpha_mj.rollout import Evaluator, Scene

__all__ = ["Climb", "ClimbConfig", "ClimbResult", "hill_climb", "neighbours", "run_climb"]

CLIMB_BUDGETS: dict[str, dict[str, int]] = {
    "smoke": {"evaluations": 150, "runs": 2, "steps": 60},
    "quick": {"evaluations": 1000, "runs": 10, "steps": 600},
    "paper": {"evaluations": 50_000, "runs": 10, "steps": 600},
}
"""The evolution budgets (:data:`mkalpha_mj.evolve.controller_run.BUDGETS`), so a climb and a GP
run of the same budget spend the same evaluations on the same episodes."""


@dataclass(frozen=True)
class ClimbConfig:
    """Everything that defines a hill-climbing run (saved whole in ``config.json``).

    Attributes:
        budget: The preset it came from (``smoke``, ``quick``, ``paper`` or ``custom``).
        layout: Sensor layout (genome string, ``uniform`` or ``angles:...``).
        evaluations: Tables scored in all (starts included).
        runs: Training episodes per evaluation (10, §4).
        steps: Decisions per episode (600, §4).
        arena: The training arena.
        arena_seed: Which maze.
        batch_size: Neighbours scored per batch (see the module docstring).
        random_starts: Restart from random tables once the given starts are climbed.
        task: Episode settings.
        robot: Robot and physics settings.
        arena_config: Arena settings.
    """

    budget: str = "quick"
    layout: str = "101000010000010"
    evaluations: int = 1000
    runs: int = 10
    steps: int = 600
    arena: str = "maze"
    arena_seed: int = 0
    batch_size: int = 10
    random_starts: bool = True
    task: TaskConfig = field(default_factory=TaskConfig)
    robot: RobotConfig = field(default_factory=RobotConfig)
    arena_config: ArenaConfig = field(default_factory=ArenaConfig)

    def __post_init__(self) -> None:
        if self.budget not in (*CLIMB_BUDGETS, "custom"):
            raise ValueError(f"unknown budget {self.budget!r}; choose smoke, quick or paper")
        object.__setattr__(self, "layout", parse_layout(self.layout).spec)
        if self.evaluations < 1 or self.runs < 1 or self.steps < 1 or self.batch_size < 1:
            raise ValueError(
                "evaluations, runs, steps and batch_size must be positive, got "
                f"{self.evaluations}, {self.runs}, {self.steps}, {self.batch_size}"
            )
        if self.task.decisions != self.steps:
            object.__setattr__(self, "task", TaskConfig(**{**asdict(self.task), "decisions": self.steps}))

    @classmethod
    def preset(cls, budget: str, **overrides: Any) -> ClimbConfig:
        """A budget preset with any field overridden."""
        if budget not in CLIMB_BUDGETS:
            raise ValueError(f"unknown budget {budget!r}; choose smoke, quick or paper")
        values: dict[str, Any] = {"budget": budget, **CLIMB_BUDGETS[budget]}
        values.update({k: v for k, v in overrides.items() if v is not None})
        return cls(**values)

    def scene(self) -> Scene:
        """The scene every training episode runs in."""
        return Scene(self.layout, self.arena, self.arena_seed, self.task, self.robot, self.arena_config)

    def to_json(self) -> dict[str, Any]:
        """The whole config as JSON-ready data."""
        return asdict(self)


@dataclass(frozen=True)
class Climb:
    """One climb, from a start to where it stopped.

    Attributes:
        start: What it started from (``hand_reactive``, a file name, ``random_3``...).
        start_table: The starting table.
        start_fitness: Its training fitness.
        table: Where the climb ended.
        fitness: That table's training fitness.
        moves: Improving one-entry changes made.
        evaluations: Tables this climb scored (its start included).
        local_optimum: Whether it ended on a full scan without improvement.
    """

    start: str
    start_table: tuple[int, ...]
    start_fitness: float
    table: tuple[int, ...]
    fitness: float
    moves: int
    evaluations: int
    local_optimum: bool


@dataclass
class ClimbResult:
    """The outcome of :func:`hill_climb`.

    Attributes:
        table: The best table found.
        fitness: Its training fitness.
        local_optimum: Whether its climb verified that no one-entry change improves it.
        history: ``{"evaluations", "best_fitness"}`` at every new best.
        climbs: Every climb, in order.
        evaluations: Tables scored in all.
        episodes_cached: Episodes the fitness cache served.
        episodes_simulated: Episodes simulated.
    """

    table: tuple[int, ...]
    fitness: float
    local_optimum: bool
    history: list[dict[str, Any]]
    climbs: list[Climb]
    evaluations: int
    episodes_cached: int = 0
    episodes_simulated: int = 0


def neighbours(table: Sequence[int]) -> list[tuple[int, int]]:
    """Every one-entry change of ``table`` as (entry, new command), entry-major."""
    return [(i, c) for i in range(len(table)) for c in range(N_COMMANDS) if c != table[i]]


class _Scorer:
    """Scores tables on the training episodes, counting every table against the budget."""

    def __init__(self, evaluator: Evaluator, seeds: Sequence[int], budget: int) -> None:
        self.evaluator = evaluator
        self.seeds = tuple(seeds)
        self.budget = budget
        self.used = 0
        self.cached = 0
        self.simulated = 0

    @property
    def left(self) -> int:
        return self.budget - self.used

    def __call__(self, tables: Sequence[tuple[int, ...]]) -> list[float]:
        if len(tables) > self.left:
            raise RuntimeError("hill climb: a batch would exceed the budget")  # a bug, not bad input
        before = self.evaluator.timing.episodes_simulated
        scored = self.evaluator.fitness(tables, self.seeds)
        self.used += len(tables)
        self.cached += sum(self.evaluator.last_cached)
        self.simulated += self.evaluator.timing.episodes_simulated - before
        return [fit for fit, _ in scored]


def hill_climb(
    evaluator: Evaluator,
    seeds: Sequence[int],
    starts: Sequence[tuple[str, Sequence[int]]],
    evaluations: int,
    seed: int,
    *,
    batch_size: int = 10,
    random_starts: bool = True,
    progress_fn: Callable[[int, float], None] | None = None,
) -> ClimbResult:
    """First-improvement hill climbing over one-entry table changes, with restarts.

    Args:
        evaluator: Runs the episodes (its scene fixes the layout), with the exact cache.
        seeds: The training episodes every table is scored on.
        starts: ``(label, table)`` pairs climbed first, in order.
        evaluations: The budget: tables scored in all.
        seed: Root seed of the scan orders and the random starts.
        batch_size: Neighbours scored per batch.
        random_starts: Restart from uniform random tables once ``starts`` are done.
        progress_fn: Called with (evaluations so far, best fitness) after every batch.

    Returns:
        The best table and how it was found (see :class:`ClimbResult`).

    Raises:
        ValueError: On a bad table, budget or batch size.
    """
    if evaluations < 1 or batch_size < 1:
        raise ValueError(f"evaluations and batch_size must be positive, got {evaluations} and {batch_size}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    n_sensors = evaluator.scene.sensor_layout.n_sensors
    queue = [(str(label), validate_table(t, n_sensors)) for label, t in starts]
    if not queue and not random_starts:
        raise ValueError("hill climb needs a start: give starts or allow random_starts")
    order_ss, start_ss = np.random.SeedSequence(int(seed)).spawn(2)
    order_rng, start_rng = np.random.default_rng(order_ss), np.random.default_rng(start_ss)
    score = _Scorer(evaluator, seeds, evaluations)
    best_table: tuple[int, ...] | None = None
    best_fitness = -np.inf
    best_optimum = False
    history: list[dict[str, Any]] = []
    climbs: list[Climb] = []
    n_random = 0

    def note(table: tuple[int, ...], fit: float) -> bool:
        nonlocal best_table, best_fitness
        if fit > best_fitness:
            best_table, best_fitness = table, fit
            history.append({"evaluations": score.used, "best_fitness": fit})
            return True
        return False

    while score.left > 0:
        if queue:
            label, start = queue.pop(0)
        elif random_starts:
            label = f"random_{n_random}"
            start = tuple(int(c) for c in start_rng.integers(0, N_COMMANDS, size=1 << n_sensors))
            n_random += 1
        else:
            break
        used_before = score.used
        (start_fit,) = score([start])
        best_here = note(start, start_fit)
        current, current_fit, moves = start, start_fit, 0
        back: tuple[int, int] | None = None  # the change that leads back to the previous table
        optimum = False
        while score.left > 0:
            options = [m for m in neighbours(current) if m != back]
            order = order_rng.permutation(len(options))
            moved = False
            pos = 0
            while pos < len(order) and score.left > 0:
                chunk = [options[int(j)] for j in order[pos : pos + min(batch_size, score.left)]]
                tables = [_changed(current, i, c) for i, c in chunk]
                fits = score(tables)
                for (i, _c), table, fit in zip(chunk, tables, fits, strict=True):
                    if fit > current_fit:
                        back = (i, current[i])
                        current, current_fit, moves, moved = table, fit, moves + 1, True
                        best_here = note(table, fit) or best_here
                        break
                if progress_fn is not None:
                    progress_fn(score.used, float(best_fitness))
                if moved:
                    break
                pos += len(chunk)
            if not moved:
                optimum = pos >= len(order)
                break
        if best_here:  # this climb found the best so far: it ends on it
            best_optimum = optimum
        elif current == best_table and optimum:  # reached again, and verified this time
            best_optimum = True
        climbs.append(
            Climb(label, start, start_fit, current, current_fit, moves, score.used - used_before, optimum)
        )
    assert best_table is not None
    return ClimbResult(
        table=best_table,
        fitness=float(best_fitness),
        local_optimum=best_optimum,
        history=history,
        climbs=climbs,
        evaluations=score.used,
        episodes_cached=score.cached,
        episodes_simulated=score.simulated,
    )


def _changed(table: tuple[int, ...], entry: int, command: int) -> tuple[int, ...]:
    return (*table[:entry], command, *table[entry + 1 :])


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


def run_climb(
    config: ClimbConfig,
    seed: int,
    out_dir: str | os.PathLike[str],
    *,
    start_files: Sequence[str | os.PathLike[str]] = (),
    hand: bool = True,
    backend: str = "process",
    workers: int | None = None,
    address: str | None = None,
    progress: Callable[[str], None] | None = None,
) -> ClimbResult:
    """``mkalpha evolve climb``: climb from the hand rule, controller files and random tables.

    Writes ``config.json`` (config, seed, starts), ``history.csv`` (evaluations,
    best_fitness at every new best), ``climbs.csv`` (one row per climb) and
    ``best_controller.json`` (kind ``table``; provenance with ``fitness``,
    ``local_optimum`` and ``evaluations``). There is no checkpoint: a climb is
    re-run, not resumed, and a directory holding one is refused.

    Args:
        config: The run's settings.
        seed: Root seed: training episodes ``episode_seeds(seed, "fitness", 0, runs)``
            (those of a GP run of the same seed), scan orders and random starts.
        out_dir: Run directory.
        start_files: Controller files (GP/NN bests...) of the same layout to climb from.
        hand: Climb from the hand-written reactive rule first.
        backend: Evaluation backend; results do not depend on it.
        workers: Worker count for the backend.
        address: Ray cluster address (``ray`` backend).
        progress: Called with a one-line status after each batch.
    """
    from mkalpha_mj import __version__
    from mkalpha_mj.controllers.files import Controller, load_controller, save_controller
    from mkalpha_mj.controllers.table import reactive_table, table_text
    from mkalpha_mj.evolve.steady_state import atomic_write_text
    from mkalpha_mj.rollout import FitnessCache
    from mkalpha_mj.seeding import episode_seeds

    out = Path(out_dir)
    if (out / "config.json").exists():
        raise ValueError(f"{out} already holds a run; choose another --out")
    scene = config.scene()
    layout = scene.sensor_layout
    starts: list[tuple[str, Sequence[int]]] = []
    if hand:
        starts.append(("hand_reactive", reactive_table(layout.angles_deg)))
    for f in start_files:
        controller = load_controller(f)
        if controller.layout.spec != layout.spec:
            raise ValueError(f"{f} is for layout {controller.layout.spec}, the climb's is {layout.spec}")
        starts.append((str(f), controller.table))
    out.mkdir(parents=True, exist_ok=True)
    meta = {
        "config": config.to_json(),
        "seed": int(seed),
        "starts": [label for label, _ in starts],
        "version": __version__,
    }
    atomic_write_text(out / "config.json", json.dumps(meta, indent=2, sort_keys=True, default=str) + "\n")

    def report(done: int, best: float) -> None:
        if progress is not None:
            progress(f"evolve climb: {done}/{config.evaluations} evaluations, best {best:.2f}")

    seeds = episode_seeds(seed, "fitness", 0, config.runs)
    with Evaluator(scene, backend=backend, workers=workers, cache=FitnessCache(), address=address) as ev:
        result = hill_climb(
            ev,
            seeds,
            starts,
            config.evaluations,
            seed,
            batch_size=config.batch_size,
            random_starts=config.random_starts,
            progress_fn=report,
        )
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
        "arena": config.arena,
        "arena_seed": config.arena_seed,
        "runs": config.runs,
        "steps": config.steps,
        "scene": scene.key,
    }
    save_controller(Controller.from_table(result.table, layout, provenance), out / "best_controller.json")
    return result
