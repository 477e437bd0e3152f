"""Controllers as plain tables: percept number -> command (paper §4).

"The set of motor control decisions for all possible sensor trigger
sequences" (§4): with N digital sensors every controller, GP tree or neural
network, is a function of 2**N percept numbers, so it compiles to a table of
2**N commands. That table is what the fast engine simulates, what the fitness
cache keys on, and what the robot stores.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

__all__ = ["N_COMMANDS", "reactive_table", "table_text", "validate_table"]

N_COMMANDS = 4


def validate_table(table: Sequence[Any] | Any, n_sensors: int) -> tuple[int, ...]:
    """The table as a tuple of ints, checked: 2**n_sensors entries, each 0..3.

    Raises:
        ValueError: Naming the wrong length or the first bad entry.
    """
    if isinstance(table, (str, bytes)) or not hasattr(table, "__len__"):
        raise ValueError(f"a table must be a list of {1 << n_sensors} commands, got {table!r}")
    expected = 1 << n_sensors
    if len(table) != expected:
        raise ValueError(f"table has {len(table)} entries, expected {expected} for {n_sensors} sensors")
    out = []
    for i, value in enumerate(table):
        if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value < N_COMMANDS:
            if hasattr(value, "item") and not isinstance(value, bool):
                value = value.item()
            if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value < N_COMMANDS:
                raise ValueError(f"table entry {i} is {value!r}; commands are integers 0..3")
        out.append(int(value))
    return tuple(out)


def table_text(table: Sequence[int]) -> str:
    """The table as one line of digits, percept 0 first (``mkalpha gp table``'s form)."""
    return "".join(str(int(c)) for c in table)


def reactive_table(angles_deg: Sequence[float]) -> tuple[int, ...]:
    """The hand-written reactive rule for sensors at ``angles_deg`` (bit k = sensor k).

    Forward unless a front-half sensor (cos(angle) > 0) is triggered; then turn
    away from the side with more triggered front sensors (left side: angles in
    (0, 180) deg), turning left when they balance or only straight ahead fires.
    """
    out = []
    for p in range(1 << len(angles_deg)):
        front = [a for k, a in enumerate(angles_deg) if p >> k & 1 and math.cos(math.radians(a)) > 1e-9]
        left = sum(1 for a in front if math.sin(math.radians(a)) > 1e-9)
        right = sum(1 for a in front if math.sin(math.radians(a)) < -1e-9)
        if not front:
            out.append(0)  # nothing ahead: forward
        elif left > right:
            out.append(1)  # more on the left: turn right
        else:
            out.append(2)  # more on the right, only straight ahead, or balanced: turn left
    return tuple(out)
