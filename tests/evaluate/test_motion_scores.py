"""Full-episode test scores (mkalpha_mj.evaluate.motion_scores): the fast evaluator's numbers, plus motion."""

from __future__ import annotations

import pandas as pd
import pytest

from mkalpha_mj.controllers.reference import reference_tables
from mkalpha_mj.evaluate.motion_scores import MOTION_COLUMNS, score_motion
from mkalpha_mj.evaluate.rollout import score_unseen
from mkalpha_mj.world.config import Scene, TaskConfig

SCALARS = ["seed", "area_cells", "area_m2", "collisions", "critical_decisions", "decisions", "fitness"]


def _scene(fidelity: str) -> Scene:
    return Scene(task=TaskConfig(decisions=80), fidelity=fidelity)


@pytest.mark.parametrize("fidelity", ["planar", "wheeled"])
def test_scalar_columns_are_score_unseens(fidelity: str) -> None:
    """The same test episodes and the same scalar metrics as rollout.score_unseen, in both fidelities."""
    scene = _scene(fidelity)
    table = reference_tables(scene.layout)["hand_reactive"][0]
    full = score_motion([(scene, table)], 4, 3)
    fast = score_unseen(table, scene, 4, 3)
    pd.testing.assert_frame_equal(
        full[SCALARS].reset_index(drop=True), fast[SCALARS].reset_index(drop=True), check_dtype=False
    )
    assert set(MOTION_COLUMNS) <= set(full.columns)
    # the area at 2 cm cells is the task's own area (its cell_m is 2 cm)
    assert (full["area_cells_20mm"] == full["area_cells"]).all()
    assert (full["area_cells_10mm"] >= full["area_cells_20mm"]).all()
    assert (full["forward_area_cells"] <= full["area_cells"]).all()


def test_workers_do_not_change_the_rows() -> None:
    """One process or a pool of two, small chunks: the same frame, ordered by job then run."""
    scene = _scene("planar")
    refs = reference_tables(scene.layout)
    jobs = [(scene, refs["hand_reactive"][0]), (scene, refs["always_forward"][0])]
    one = score_motion(jobs, 3, 11, workers=1)
    two = score_motion(jobs, 3, 11, workers=2, chunk=2)
    pd.testing.assert_frame_equal(one, two)
    assert one[["job", "run"]].values.tolist() == [[j, r] for j in range(2) for r in range(3)]


def test_bad_sizes_are_refused() -> None:
    with pytest.raises(ValueError, match="n_episodes"):
        score_motion([], 0, 0)
    with pytest.raises(ValueError, match="workers"):
        score_motion([], 1, 0, workers=0)
