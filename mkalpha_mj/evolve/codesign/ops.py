"""The co-evolution genome (docs/decisions.md D13): a sensor layout and its controller, and their operators.

The paper designs in two stages: the sensor GA places the sensors (§3), then
the GP evolves a controller for that layout (§4). Co-evolution puts both in one
genome, a :class:`Design`: the layout as its ascending slots (the one sensor
order of the project: sensor k is bit k of a percept and ``[k]`` of a tree) and
a controller over those sensors, either a command table (2^N entries) or a GP
tree over ``[0] .. [N-1]``.

**Repair.** Whenever the layout changes, the controller is rewritten for the
new layout by :func:`heirs`, a rule that depends only on the old and new slots:

* a sensor on a slot the old layout also used *is* the old sensor: it keeps
  its meaning (its column of the table, its ``[k]`` in a tree), whatever its
  new index;
* every other new sensor takes over one old sensor that lost its slot, the
  pairs chosen nearest first (circular distance on the rim in slots; ties to
  the lower new slot, then the lower old slot): a sensor *moved* by the layout
  mutation keeps its role, and a crossover that shifts a sensor acts like a move;
* an old sensor left without heir (the layout shrank) reads 0, "nothing seen",
  the commonest percept; a new sensor left without predecessor (the layout
  grew) is ignored: the controller does the same whatever it reads, until
  variation gives it a use.

So for every reading of the sensors, a repaired controller answers what the
old controller answered on the matching old reading (:func:`repair_table`;
:func:`repair_tree` rewrites a tree the same way, ``[j]`` to ``[i]`` or to the
constant 0, and its table equals the repaired table).

**Operators** (one shape, pure, each takes its generator):

* layout mutation: :func:`move_sensor` (one sensor to a uniformly drawn free
  slot, the sensor GA's "move" in slot terms), and, when the sensor-count range
  allows, :func:`add_sensor` / :func:`remove_sensor`;
* layout crossover: :func:`layout_crossover`, 1-point crossover of the two
  15-bit masks (as the sensor GA, Table 1), the count repaired into the range by
  removing random sensors or adding random ones from the parents' other slots;
* controller variation in the child's layout, both parents repaired to it:
  tables by uniform crossover and one-entry changes (the hill climber's move);
  trees by :func:`mkalpha_mj.controllers.gp.breed` (subtree crossover, point and
  subtree mutation, §4).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from mkalpha_mj.controllers import gp
from mkalpha_mj.controllers.table import N_COMMANDS, validate_table

__all__ = [
    "Controller",
    "Design",
    "add_sensor",
    "genome_of",
    "heirs",
    "layout_crossover",
    "move_sensor",
    "random_slots",
    "remove_sensor",
    "repair",
    "repair_table",
    "repair_tree",
    "slots_of",
    "table_crossover",
    "table_mutation",
]

Controller = tuple[int, ...] | gp.Tree
"""A design's controller: a command table or a GP tree."""


@dataclass(frozen=True)
class Design:
    """One co-evolution individual: where the sensors are and what the robot does.

    Attributes:
        slots: The occupied slots, ascending (sensor k sits on ``slots[k]``).
        controller: A table of ``2 ** len(slots)`` commands, or a GP tree over
            ``[0] .. [len(slots) - 1]``.
    """

    slots: tuple[int, ...]
    controller: Controller

    @property
    def n_sensors(self) -> int:
        """Sensors of the layout."""
        return len(self.slots)

    def table(self) -> tuple[int, ...]:
        """The percept table the robot runs."""
        if isinstance(self.controller, gp.Tree):
            return gp.table(self.controller, self.n_sensors)
        return self.controller


def genome_of(slots: Sequence[int], n_slots: int) -> str:
    """The genome string of ``slots`` (``101000010000010`` for slots 0, 2, 7, 13 of 15)."""
    chosen = set(slots)
    return "".join("1" if i in chosen else "0" for i in range(n_slots))


def slots_of(genome: str) -> tuple[int, ...]:
    """The occupied slots of a genome string."""
    return tuple(i for i, c in enumerate(genome) if c == "1")


def random_slots(rng: np.random.Generator, n_slots: int, n_sensors: int) -> tuple[int, ...]:
    """``n_sensors`` distinct slots drawn uniformly, ascending."""
    return tuple(sorted(int(s) for s in rng.choice(n_slots, size=n_sensors, replace=False)))


# ------------------------------------------------------------------------- repair
def _circular(a: int, b: int, n_slots: int) -> int:
    d = abs(a - b) % n_slots
    return min(d, n_slots - d)


def heirs(old: Sequence[int], new: Sequence[int], n_slots: int) -> tuple[int | None, ...]:
    """For each new sensor, the index of the old sensor whose meaning it takes (or ``None``).

    Sensors on shared slots are the same sensor; the rest are paired nearest first
    (see the module docstring). Both layouts are ascending slot tuples.
    """
    out: list[int | None] = [None] * len(new)
    old_index = {s: j for j, s in enumerate(old)}
    free_new = []
    for i, s in enumerate(new):
        if s in old_index:
            out[i] = old_index.pop(s)
        else:
            free_new.append(i)
    free_old = sorted(old_index.values())
    pairs = sorted(
        (_circular(new[i], old[j], n_slots), new[i], old[j], i, j) for i in free_new for j in free_old
    )
    taken_new: set[int] = set()
    taken_old: set[int] = set()
    for _d, _sn, _so, i, j in pairs:
        if i not in taken_new and j not in taken_old:
            out[i] = j
            taken_new.add(i)
            taken_old.add(j)
    return tuple(out)


def repair_table(
    table: Sequence[int], old: Sequence[int], new: Sequence[int], n_slots: int
) -> tuple[int, ...]:
    """The table for layout ``new`` that keeps the meaning of ``table`` (made for ``old``).

    Entry ``p`` (a percept of the new sensors) is the old table's entry for the old
    percept whose bit ``j`` is new bit ``i`` where sensor ``i`` is heir of ``j``, and 0
    where ``j`` has no heir; new sensors without predecessor are ignored.
    """
    old_table = validate_table(table, len(old))
    h = heirs(old, new, n_slots)
    out = []
    for p in range(1 << len(new)):
        q = 0
        for i, j in enumerate(h):
            if j is not None and p >> i & 1:
                q |= 1 << j
        out.append(old_table[q])
    return tuple(out)


def repair_tree(tree: gp.Tree, old: Sequence[int], new: Sequence[int], n_slots: int) -> gp.Tree:
    """The tree for layout ``new``: ``[j]`` becomes ``[i]`` (i heir of j), or the constant 0.

    Leaves stay leaves, so depth and function nodes are unchanged, and
    ``gp.table(repair_tree(t, ...), len(new)) == repair_table(gp.table(t, len(old)), ...)``.
    """
    h = heirs(old, new, n_slots)
    heir_of = {j: i for i, j in enumerate(h) if j is not None}
    nodes = []
    for node in tree.nodes:
        if node.op == gp.INPUT:
            j = int(node.value)  # type: ignore[arg-type]
            node = gp.Node(gp.INPUT, heir_of[j]) if j in heir_of else gp.Node(gp.CONST, 0)
        nodes.append(node)
    return gp.Tree(tuple(nodes))


def repair(design: Design, new: Sequence[int], n_slots: int) -> Design:
    """``design``'s controller repaired for the layout ``new`` (the same design if unchanged)."""
    new = tuple(new)
    if new == design.slots:
        return design
    if isinstance(design.controller, gp.Tree):
        return Design(new, repair_tree(design.controller, design.slots, new, n_slots))
    return Design(new, repair_table(design.controller, design.slots, new, n_slots))


# ----------------------------------------------------------------- layout operators
def move_sensor(slots: Sequence[int], rng: np.random.Generator, n_slots: int) -> tuple[int, ...]:
    """One sensor (drawn uniformly) moved to a free slot (drawn uniformly)."""
    if len(slots) >= n_slots:
        return tuple(slots)
    k = int(rng.integers(len(slots)))
    free = [s for s in range(n_slots) if s not in slots]
    target = free[int(rng.integers(len(free)))]
    return tuple(sorted([*slots[:k], target, *slots[k + 1 :]]))


def add_sensor(slots: Sequence[int], rng: np.random.Generator, n_slots: int) -> tuple[int, ...]:
    """A sensor added on a free slot (drawn uniformly)."""
    free = [s for s in range(n_slots) if s not in slots]
    return tuple(sorted([*slots, free[int(rng.integers(len(free)))]]))


def remove_sensor(slots: Sequence[int], rng: np.random.Generator) -> tuple[int, ...]:
    """One sensor (drawn uniformly) removed."""
    k = int(rng.integers(len(slots)))
    return tuple(slots[:k]) + tuple(slots[k + 1 :])


def layout_crossover(
    a: Sequence[int],
    b: Sequence[int],
    rng: np.random.Generator,
    n_slots: int,
    min_sensors: int,
    max_sensors: int,
) -> tuple[int, ...]:
    """1-point crossover of the slot masks (a's genes before the cut, b's after), count repaired.

    The cut is drawn in ``1 .. n_slots - 1``. A child with more than
    ``max_sensors`` loses random sensors; one with fewer than ``min_sensors`` gains
    random slots of the parents' it lacks, then random free slots.
    """
    cut = int(rng.integers(1, n_slots))
    child = sorted({s for s in a if s < cut} | {s for s in b if s >= cut})
    while len(child) > max_sensors:
        child.pop(int(rng.integers(len(child))))
    spare = sorted((set(a) | set(b)) - set(child))
    while len(child) < min_sensors and spare:
        child.append(spare.pop(int(rng.integers(len(spare)))))
    free = [s for s in range(n_slots) if s not in child]
    while len(child) < min_sensors:
        child.append(free.pop(int(rng.integers(len(free)))))
    return tuple(sorted(child))


# ------------------------------------------------------------- table operators
def table_crossover(a: Sequence[int], b: Sequence[int], rng: np.random.Generator) -> tuple[int, ...]:
    """Uniform crossover of two tables of one length: each entry from either parent, 50/50."""
    if len(a) != len(b):
        raise ValueError(f"tables of {len(a)} and {len(b)} entries cannot cross over")
    pick = rng.random(len(a)) < 0.5
    return tuple(int(y if p else x) for x, y, p in zip(a, b, pick, strict=True))


def table_mutation(table: Sequence[int], rng: np.random.Generator) -> tuple[int, ...]:
    """One entry (drawn uniformly) changed to one of the 3 other commands (the hill climber's move)."""
    i = int(rng.integers(len(table)))
    command = (int(table[i]) + 1 + int(rng.integers(N_COMMANDS - 1))) % N_COMMANDS
    return (*table[:i], command, *table[i + 1 :])
