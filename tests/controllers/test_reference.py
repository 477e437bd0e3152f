"""mkalpha_mj.controllers.reference: the simple tables that give the evolved controllers a scale."""

from __future__ import annotations

from mkalpha_mj.controllers.reference import reference_tables
from mkalpha_mj.world.layout import PAPER_GENOME


def test_reference_tables() -> None:
    """Always-forward is all zeros; random tables are fixed per seed and valid; the reactive rule turns
    away from the triggered front side (paper layout: 48 deg is left, 312 deg right) and ignores the back."""
    refs = reference_tables(PAPER_GENOME, seed=3)
    assert refs["always_forward"] == [(0,) * 16]
    assert refs["random_table"] == reference_tables(PAPER_GENOME, seed=3)["random_table"]
    assert refs["random_table"] != reference_tables(PAPER_GENOME, seed=4)["random_table"]
    assert all(len(t) == 16 and set(t) <= {0, 1, 2, 3} for t in refs["random_table"])
    reactive = refs["hand_reactive"][0]
    assert reactive[0] == 0  # nothing seen: forward
    assert reactive[1 << 1] == 1  # 48 deg (front-left): turn right
    assert reactive[1 << 3] == 2  # 312 deg (front-right): turn left
    assert reactive[1 << 2] == 0  # 168 deg (behind): forward
    assert reactive[1 << 0] == 2  # straight ahead: turn left
