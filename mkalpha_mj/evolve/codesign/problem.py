"""Designs as a problem of the steady-state loop (docs/decisions.md D13).

:class:`CodesignProblem` breeds a :class:`~mkalpha_mj.evolve.codesign.ops.Design` as
:mod:`mkalpha_mj.evolve.codesign.run` describes and scores it as the GP does
(:class:`~mkalpha_mj.evolve.controllers.problems.ControllerProblem`), in the scene of its
own layout.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from mkalpha_mj.controllers import gp
from mkalpha_mj.controllers.table import N_COMMANDS
from mkalpha_mj.evaluate.evaluator import Evaluator
from mkalpha_mj.evolve.codesign.config import CodesignConfig
from mkalpha_mj.evolve.codesign.ops import (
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
from mkalpha_mj.evolve.controllers.problems import ControllerProblem
from mkalpha_mj.evolve.loop.contract import Evaluation
from mkalpha_mj.util.safe_io import short
from mkalpha_mj.world.config import Scene

__all__ = [
    "CodesignProblem",
]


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
            scene = self._scenes[slots] = self.config.design_scene(slots)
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
        from mkalpha_mj.world.layout import SensorLayout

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
