"""Reference controllers: simple tables that give the evolved controllers a scale (paper §7, §8).

The studies compare every evolved controller with these (``studies/``), and
so do the motion scores' tests: always forward, random tables, and a
hand-written reactive rule (:func:`mkalpha_mj.controllers.table.reactive_table`).
"""

from __future__ import annotations

from mkalpha_mj.controllers.table import reactive_table
from mkalpha_mj.world.layout import SensorLayout, parse_layout
from mkalpha_mj.world.seeding import tagged_rng

__all__ = ["RANDOM_TABLES_TAG", "reference_tables"]

RANDOM_TABLES_TAG = 0x5EED
"""The stream tag of :func:`reference_tables`' random tables (:func:`mkalpha_mj.world.seeding.tagged_rng`)."""


def reference_tables(
    layout: SensorLayout | str, seed: int = 0, random_tables: int = 5
) -> dict[str, list[tuple[int, ...]]]:
    """Simple controllers as tables, to give the evolved ones a scale (§7, §8).

    * ``always_forward``: command 0 for every percept;
    * ``random_table``: ``random_tables`` tables of uniform random commands,
      drawn from ``SeedSequence([seed, 0x5EED])``;
    * ``hand_reactive``: forward unless a front-half sensor (cos(angle) > 0) is
      triggered; then turn away from the side with more triggered front sensors
      (left side: angles in (0, 180) deg), turning left when they balance.

    Returns:
        Name -> list of tables (one table, except for the random ones).
    """
    lay = parse_layout(layout)
    n = 1 << lay.n_sensors
    rng = tagged_rng(seed, RANDOM_TABLES_TAG)
    randoms = [tuple(int(c) for c in rng.integers(0, 4, size=n)) for _ in range(random_tables)]
    reactive = reactive_table(lay.angles_deg)
    return {"always_forward": [(0,) * n], "random_table": randoms, "hand_reactive": [reactive]}
