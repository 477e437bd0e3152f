"""``mkalpha evolve codesign``: sensor layout and controller co-evolved in one genome (issue 14).

The paper's design is sequential: the sensor GA picks the layout by formula (1)
(§3), then the GP evolves a controller for it (§4). Here one genome, a
:class:`~mkalpha_mj.evolve.codesign_ops.Design`, holds both the layout (its
slots) and the controller (a command table, or a GP tree), and the one
steady-state loop of the project (:mod:`mkalpha_mj.evolve.steady_state`:
tournaments, replace-worst, reseeding, checkpoints) evolves it. Variation and
the controller's repair after a layout change are in
:mod:`~mkalpha_mj.evolve.codesign_ops`; a child is bred as follows:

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

**Fitness and budget** are the GP's (:mod:`mkalpha_mj.evolve.controller_problems`):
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

import json
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from mkalpha_mj import __version__
from mkalpha_mj.arenas import ArenaConfig
from mkalpha_mj.controllers import gp
from mkalpha_mj.controllers.files import Controller, save_controller
from mkalpha_mj.controllers.table import N_COMMANDS
from mkalpha_mj.episode import TaskConfig
from mkalpha_mj.evolve.codesign_ops import (
    Design,
    add_sensor,
    genome_of,
    layout_crossover,
    move_sensor,
    random_slots,
    remove_sensor,
    repair,
    table_crossover,
    table_mutation,
)
from mkalpha_mj.evolve.controller_config import BUDGETS, GENERATION, _check_field_types
from mkalpha_mj.evolve.controller_problems import ControllerProblem
from mkalpha_mj.evolve.controller_run import write_history
from mkalpha_mj.evolve.steady_state import (
    CheckpointError,
    Evaluation,
    Progress,
    SteadyStateConfig,
    run,
)
from mkalpha_mj.layout import ROBOT_SENSORS, n_slots
from mkalpha_mj.lifecycle import lock_directory
from mkalpha_mj.planar import PlanarConfig
from mkalpha_mj.robot_config import RobotConfig
from mkalpha_mj.rollout import BACKENDS, Evaluator, FitnessCache, Scene
from mkalpha_mj.safe_io import atomic_write_text, clean_leftover_temporaries, read_json_file, short
from mkalpha_mj.seeding import episode_seeds

__all__ = [
    "CONTROLLERS",
    "CodesignConfig",
    "CodesignProblem",
    "CodesignResult",
    "check_resume_options",
    "load_codesign",
    "run_codesign",
]

CONTROLLERS = ("table", "gp")
FIDELITIES = ("wheeled", "planar")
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


@dataclass(frozen=True)
class CodesignConfig:
    """Everything that defines a co-evolution run (saved whole in ``config.json``).

    Attributes:
        budget: The preset it came from (``smoke``, ``quick``, ``scale``, ``paper`` or ``custom``).
        controller: ``table`` (2^N commands) or ``gp`` (an equation tree, §4).
        min_sensors: Fewest sensors of a layout (4: the robot's).
        max_sensors: Most sensors of a layout (4; at most 4, the scene's limit).
        evaluations: Fitness evaluations in all, as the GP counts them.
        runs: Training episodes per evaluation (10, §4).
        steps: Decisions per episode (600, §4).
        arena: The training arena (the maze, §4).
        arena_seed: Which maze.
        batch_size: Children bred per batch (a loop setting, never the worker count).
        reseed_after: Evaluations without a new best before reseeding (the GP's).
        checkpoint_every: Evaluations between checkpoints (results do not depend on it).
        layout_crossover_prob: Chance of layout crossover when the parents' layouts differ
            (our choice: 0.5, so that controllers mostly cross within a layout).
        layout_mutation_prob: Chance of one layout mutation per child (our choice: 0.2,
            about the share of the GA's 0.9 per 15-gene genome per 4 genes changed).
        crossover_prob: Table crossover probability (Table 3: 0.95).
        table_mutation_prob: Chance of one one-entry change per table child (our choice: 0.5;
            a table has no other source of new commands).
        gp: GP settings (Table 3): population, tournament, tree variation.
        task: Episode settings.
        robot: Robot and physics settings.
        arena_config: Arena settings.
        fidelity: ``wheeled`` (the reference) or ``planar``.
        planar: The planar fidelity's settings.
    """

    budget: str = "quick"
    controller: str = "table"
    min_sensors: int = ROBOT_SENSORS
    max_sensors: int = ROBOT_SENSORS
    evaluations: int = 1000
    runs: int = 10
    steps: int = 600
    arena: str = "maze"
    arena_seed: int = 0
    batch_size: int = 10
    reseed_after: int = 1000
    checkpoint_every: int = 250
    layout_crossover_prob: float = 0.5
    layout_mutation_prob: float = 0.2
    crossover_prob: float = 0.95
    table_mutation_prob: float = 0.5
    gp: gp.GPConfig = field(default_factory=gp.GPConfig)
    task: TaskConfig = field(default_factory=TaskConfig)
    robot: RobotConfig = field(default_factory=RobotConfig)
    arena_config: ArenaConfig = field(default_factory=ArenaConfig)
    fidelity: str = "wheeled"
    planar: PlanarConfig = field(default_factory=PlanarConfig)

    def __post_init__(self) -> None:
        if self.budget not in (*BUDGETS, "custom"):
            raise ValueError(f"unknown budget {self.budget!r}; choose {', '.join(BUDGETS)} or custom")
        if self.controller not in CONTROLLERS:
            raise ValueError(f"unknown controller {self.controller!r}; choose {' or '.join(CONTROLLERS)}")
        if self.fidelity not in FIDELITIES:
            raise ValueError(f"unknown fidelity {self.fidelity!r}; choose {' or '.join(FIDELITIES)}")
        if not 1 <= self.min_sensors <= self.max_sensors <= ROBOT_SENSORS:
            raise ValueError(
                f"sensor count range {self.min_sensors}..{self.max_sensors} must lie within "
                f"1..{ROBOT_SENSORS}"
            )
        if min(self.runs, self.steps, self.batch_size, self.checkpoint_every, self.reseed_after) < 1:
            raise ValueError(
                "runs, steps, batch_size, checkpoint_every and reseed_after must be positive, got "
                f"{self.runs}, {self.steps}, {self.batch_size}, {self.checkpoint_every}, {self.reseed_after}"
            )
        for name in (
            "layout_crossover_prob",
            "layout_mutation_prob",
            "crossover_prob",
            "table_mutation_prob",
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0.0 <= value <= 1.0:
                raise ValueError(f"{name} = {short(value)} is outside [0, 1]")
        if self.evaluations < self.gp.population_size:
            raise ValueError(
                f"budget of {self.evaluations} evaluations is smaller than the population "
                f"({self.gp.population_size})"
            )
        if self.task.decisions != self.steps:
            object.__setattr__(self, "task", replace(self.task, decisions=self.steps))

    @classmethod
    def preset(cls, budget: str, **overrides: Any) -> CodesignConfig:
        """A budget preset (the GP's, :data:`~mkalpha_mj.evolve.controller_config.BUDGETS`), overridden."""
        if budget not in BUDGETS:
            raise ValueError(f"unknown budget {budget!r}; choose {', '.join(BUDGETS)}")
        values: dict[str, Any] = {"budget": budget, **BUDGETS[budget]}
        values.update({k: v for k, v in overrides.items() if v is not None})
        return cls(**values)

    @property
    def n_slots(self) -> int:
        """Slots on the rim (15 for the paper's robot)."""
        return n_slots()

    @property
    def sensors(self) -> str:
        """The sensor-count range as the CLI writes it (``4`` or ``2-4``)."""
        if self.min_sensors == self.max_sensors:
            return str(self.min_sensors)
        return f"{self.min_sensors}-{self.max_sensors}"

    def scene(self, slots: Sequence[int]) -> Scene:
        """The scene of a design with sensors on ``slots``."""
        return Scene(
            genome_of(slots, self.n_slots),
            self.arena,
            self.arena_seed,
            self.task,
            self.robot,
            self.arena_config,
            fidelity=self.fidelity,
            planar=self.planar,
        )

    def loop(self) -> SteadyStateConfig:
        """The steady-state loop's settings (the GP's)."""
        return SteadyStateConfig(
            population_size=self.gp.population_size,
            tournament_size=self.gp.tournament_size,
            evaluations=self.evaluations,
            batch_size=self.batch_size,
            reseed_after=self.reseed_after,
            log_every=GENERATION,
            checkpoint_every=self.checkpoint_every,
        )

    def to_json(self) -> dict[str, Any]:
        """The whole config as JSON-ready data."""
        data = asdict(self)
        data["gp"] = self.gp.to_dict()
        data["robot"] = self.robot.to_json()
        if self.fidelity == "wheeled":
            del data["planar"]
        return data


def parse_sensors(text: str) -> tuple[int, int]:
    """``4`` or ``2-4`` as (min, max) sensors.

    Raises:
        ValueError: On anything else, or a range outside 1..4.
    """
    parts = text.split("-")
    if len(parts) not in (1, 2) or not all(p.isascii() and p.isdigit() and len(p) <= 2 for p in parts):
        raise ValueError(f"--sensors {short(text)}: give a count N or a range MIN-MAX, e.g. 4 or 2-4")
    lo, hi = int(parts[0]), int(parts[-1])
    if not 1 <= lo <= hi <= ROBOT_SENSORS:
        raise ValueError(f"--sensors {short(text)}: the range must lie within 1..{ROBOT_SENSORS}")
    return lo, hi


def config_from_json(data: dict[str, Any]) -> CodesignConfig:
    """Rebuild a config saved by :meth:`CodesignConfig.to_json`."""
    try:
        values = dict(data)
        values["gp"] = gp.GPConfig.from_dict(values["gp"])
        values["task"] = TaskConfig(**values["task"])
        values["robot"] = RobotConfig(**values["robot"])
        values["arena_config"] = ArenaConfig(**values["arena_config"])
        if "planar" in values:
            values["planar"] = PlanarConfig(**values["planar"])
        config = CodesignConfig(**values)
        _check_field_types(config, CodesignConfig(), "config")
        return config
    except (KeyError, TypeError, AttributeError, OverflowError, RecursionError) as exc:
        raise ValueError(f"config.json is not a codesign config ({short(str(exc), 120)})") from None


def load_codesign(out_dir: str | os.PathLike[str]) -> tuple[CodesignConfig, int]:
    """The config and seed of an existing co-evolution directory (for ``--resume``)."""
    path = Path(out_dir) / "config.json"
    if not path.is_file():
        raise CheckpointError(f"no run to resume in {out_dir} (config.json is missing)")
    try:
        data = read_json_file(path, 1 << 20, "run config")
        seed = data["seed"]
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise ValueError(f"seed {short(seed)} is not a non-negative integer")
        if data.get("kind") != "codesign":
            raise ValueError("it is not a codesign run's")
        return config_from_json(data["config"]), seed
    except (KeyError, TypeError, ValueError) as exc:
        raise CheckpointError(f"{path} is corrupt or foreign: {short(str(exc), 160)}") from None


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
        "fidelity": config.fidelity,
        "controller": config.controller,
        "sensors": (config.min_sensors, config.max_sensors),
    }
    for name, value in given.items():
        if name == "sensors":
            value = parse_sensors(value)
        if value != saved[name]:
            raise ValueError(
                f"--resume {short(str(out_dir), 80)}: {RESUME_OPTIONS[name]} {short(value)} conflicts "
                f"with the saved run's {short(saved[name])}; omit it or give the saved value"
            )
    return config


# ------------------------------------------------------------------------ problem
class CodesignProblem(ControllerProblem):
    """Designs as a problem of the steady-state loop: the GP's evaluation, grouped by layout.

    Args:
        config: The run's settings.
        evaluator: Runs the episodes, with the exact cache shared by every layout.
        seeds: The training episodes.
    """

    def __init__(self, config: CodesignConfig, evaluator: Evaluator, seeds: Sequence[int]) -> None:
        super().__init__(evaluator, seeds, config.max_sensors)
        self.config = config
        self._scenes: dict[tuple[int, ...], Scene] = {}

    def scene(self, slots: tuple[int, ...]) -> Scene:
        """The scene of a layout (memoised)."""
        scene = self._scenes.get(slots)
        if scene is None:
            scene = self._scenes[slots] = self.config.scene(slots)
        return scene

    def table(self, individual: Design) -> tuple[int, ...]:
        return individual.table()

    def random_individual(self, rng: np.random.Generator, index: int) -> Design:
        c = self.config
        k = int(rng.integers(c.min_sensors, c.max_sensors + 1))
        slots = random_slots(rng, c.n_slots, k)
        if c.controller == "gp":
            return Design(slots, gp.random_individual(rng, c.gp, k, index))
        return Design(slots, tuple(int(x) for x in rng.integers(0, N_COMMANDS, size=1 << k)))

    def _layout_mutation(self, slots: tuple[int, ...], rng: np.random.Generator) -> tuple[int, ...]:
        c = self.config
        ops = ["move"] if len(slots) < c.n_slots else []
        if len(slots) < c.max_sensors:
            ops.append("add")
        if len(slots) > c.min_sensors:
            ops.append("remove")
        if not ops:
            return slots
        op = ops[int(rng.integers(len(ops)))]
        if op == "move":
            return move_sensor(slots, rng, c.n_slots)
        if op == "add":
            return add_sensor(slots, rng, c.n_slots)
        return remove_sensor(slots, rng)

    def breed(
        self,
        parents: Sequence[Design],
        parent_fitness: Sequence[float],
        fitness: np.ndarray,
        rng: np.random.Generator,
    ) -> Design:
        c = self.config
        first, second = parents[0], parents[-1]
        slots = first.slots
        if first.slots != second.slots and rng.random() < c.layout_crossover_prob:
            slots = layout_crossover(first.slots, second.slots, rng, c.n_slots, c.min_sensors, c.max_sensors)
        if rng.random() < c.layout_mutation_prob:
            slots = self._layout_mutation(slots, rng)
        a, b = repair(first, slots, c.n_slots), repair(second, slots, c.n_slots)
        if isinstance(a.controller, gp.Tree):
            pair = [a.controller, b.controller]
            child = gp.breed(pair, parent_fitness, fitness, rng, c.gp, len(slots))  # type: ignore[arg-type]
            return Design(slots, child)
        table = a.controller
        if rng.random() < c.crossover_prob:
            table = table_crossover(table, b.controller, rng)  # type: ignore[arg-type]
        if rng.random() < c.table_mutation_prob:
            table = table_mutation(table, rng)
        return Design(slots, table)

    def encode(self, individual: Design) -> dict[str, Any]:
        genome = genome_of(individual.slots, self.config.n_slots)
        if isinstance(individual.controller, gp.Tree):
            return {"layout": genome, "expr": gp.encode(individual.controller)}
        return {"layout": genome, "table": "".join(map(str, individual.controller))}

    def decode(self, data: Any) -> Design:
        from mkalpha_mj.controllers.table import validate_table
        from mkalpha_mj.layout import SensorLayout

        if not isinstance(data, dict) or not isinstance(data.get("layout"), str):
            raise ValueError(f"a design is {{'layout': GENOME, 'table' or 'expr': ...}}, got {short(data)}")
        c = self.config
        layout = SensorLayout.from_genome(data["layout"], c.n_slots, c.max_sensors)
        slots = tuple(i for i, ch in enumerate(data["layout"]) if ch == "1")
        if not c.min_sensors <= layout.n_sensors <= c.max_sensors:
            raise ValueError(f"design layout {short(data['layout'])} is outside the sensor range {c.sensors}")
        if c.controller == "gp":
            tree = gp.decode(data.get("expr"), len(slots), max_function_nodes=c.gp.max_function_nodes)
            return Design(slots, tree)
        text = data.get("table")
        if not isinstance(text, str) or not text.isascii() or not text.isdigit():
            raise ValueError(f"a table design needs 'table', a string of digits, got {short(text)}")
        return Design(slots, validate_table([int(ch) for ch in text], len(slots)))

    def evaluate(self, individuals: Sequence[Design], first_index: int) -> list[Evaluation]:
        """The GP's fitness of each design, in its own layout's scene (one call per layout)."""
        groups: dict[tuple[int, ...], list[int]] = {}
        for i, ind in enumerate(individuals):
            groups.setdefault(ind.slots, []).append(i)
        out: list[Evaluation | None] = [None] * len(individuals)
        for slots, members in groups.items():
            self.evaluator.use_scene(self.scene(slots))
            evaluations = super().evaluate([individuals[i] for i in members], first_index)
            genome = genome_of(slots, self.config.n_slots)
            for i, e in zip(members, evaluations, strict=True):
                out[i] = Evaluation(e.fitness, {**e.extras, "layout": genome})
        return [e for e in out if e is not None]


# ------------------------------------------------------------------------ the run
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
    elif (out / "checkpoint" / "checkpoint.json").exists() or (out / "config.json").exists():
        raise CheckpointError(
            f"{out} already holds a run; use --resume to continue it or choose another --out"
        )
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {short(seed)}")
    loop = config.loop()
    first_scene = config.scene(tuple(range(config.min_sensors)))
    ev = Evaluator(first_scene, backend=backend, workers=workers, cache=FitnessCache(), address=address)
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    with lock_directory(out), ev:
        ckpt_dir = out / "checkpoint"
        clean_leftover_temporaries(out)
        clean_leftover_temporaries(ckpt_dir)
        has_checkpoint = (ckpt_dir / "checkpoint.json").exists()
        resume = resume and has_checkpoint
        if not resume:
            meta = {"kind": "codesign", "config": config.to_json(), "seed": int(seed), "version": __version__}
            text = json.dumps(meta, indent=2, sort_keys=True, default=str) + "\n"
            atomic_write_text(out / "config.json", text)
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

        result = run(
            problem,
            loop,
            seed,
            checkpoint_dir=ckpt_dir,
            resume=resume,
            fingerprint={"kind": "codesign", "config": config.to_json()},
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
            "arena": config.arena,
            "arena_seed": config.arena_seed,
            "runs": config.runs,
            "steps": config.steps,
            "sensors": config.sensors,
            "scene": config.scene(best.slots).key,
        }
        if config.fidelity != "wheeled":
            provenance["fidelity"] = config.fidelity
        if isinstance(best.controller, gp.Tree):
            controller = Controller.from_tree(best.controller, genome, provenance)
        else:
            controller = Controller.from_table(best.controller, genome, provenance)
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
