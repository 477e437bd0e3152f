"""Movement-normalised metrics (docs/decisions.md D12.3): forward-only area, contact share, collisions
per 100 cells and per metre, from fully recorded episodes."""

from __future__ import annotations

import numpy as np
import pytest

from mkalpha_mj.sim.episode import EpisodeMetrics, motion_metrics
from mkalpha_mj.sim.simulator import Simulator
from mkalpha_mj.world.config import Scene, TaskConfig


def _episode(
    xy: list[tuple[float, float]], commands: list[int], contact: list[bool], collisions: int
) -> EpisodeMetrics:
    d = len(commands)
    traj = np.array([(x, y, 0.0) for x, y in xy])
    cells = {(int(np.floor(x / 0.02)), int(np.floor(y / 0.02))) for x, y in xy[1:]}
    return EpisodeMetrics(
        seed=0,
        area_cells=len(cells),
        area_m2=len(cells) * 0.02**2,
        collisions=collisions,
        critical_decisions=0,
        encountered_cases=1,
        decisions=d,
        fitness=0.0,
        trajectory=traj,
        commands=np.array(commands),
        percepts=np.zeros(d, dtype=np.int64),
        in_contact=np.array(contact),
    )


def test_hand_built_episode() -> None:
    """Four decisions: forward 2 cm, backward 2 cm (back into the first cell), forward 2 cm,
    turn in place; one collision, in contact at the last two decision ends. Area is 2 cells,
    forward-only area 1 (both forward decisions end in the same cell), the path is 6 cm,
    contact share 1/2, collisions per 100 cells 100 / 2 and per metre 1 / 0.06."""
    xy = [(0.01, 0.01), (0.03, 0.01), (0.01, 0.01), (0.03, 0.01), (0.03, 0.01)]
    m = _episode(xy, [0, 3, 0, 1], [False, False, True, True], collisions=1)
    out = motion_metrics(m, TaskConfig())
    assert out["forward_area_cells"] == 1  # both forward decisions end in cell (1, 0)
    assert m.area_cells == 2
    assert out["path_m"] == pytest.approx(0.06)
    assert out["contact_share"] == 0.5
    assert out["collisions_per_100_cells"] == pytest.approx(50.0)
    assert out["collisions_per_m"] == pytest.approx(1 / 0.06)


def test_a_robot_that_never_moves_is_not_divided_by_zero() -> None:
    """Pinned in place for 3 decisions with a collision: the path is floored at one step."""
    m = _episode([(0.0, 0.0)] * 4, [0, 0, 0], [True, True, True], collisions=1)
    out = motion_metrics(m, TaskConfig())
    assert out["path_m"] == 0.0 and out["contact_share"] == 1.0
    assert out["collisions_per_m"] == pytest.approx(1 / TaskConfig().step_m)


def test_needs_a_full_episode() -> None:
    """A scalar-only episode (run without full=True) is refused, naming what is missing."""
    m = Simulator(Scene(task=TaskConfig(decisions=10))).run((0,) * 16, 1)
    with pytest.raises(ValueError, match="recorded in full"):
        motion_metrics(m, TaskConfig())


@pytest.mark.parametrize("fidelity", ["wheeled", "planar"])
def test_real_episode_is_consistent(fidelity: str) -> None:
    """On a real episode: forward-only area never exceeds area, the contact flags start after
    the first onset and count at least one decision per collision, and always-backward has no
    forward-only area at all."""
    task = TaskConfig(decisions=120)
    sim = Simulator(Scene(task=task, arena="box", fidelity=fidelity))
    m = sim.run((0,) * 16, 5, full=True)
    out = motion_metrics(m, task)
    assert 0 <= out["forward_area_cells"] <= m.area_cells
    assert int(m.in_contact.sum()) >= m.collisions
    if m.collision_steps:
        assert not m.in_contact[: m.collision_steps[0]].any() and m.in_contact[m.collision_steps[0]]
    back = sim.run((3,) * 16, 5, full=True)
    assert motion_metrics(back, task)["forward_area_cells"] <= int(np.sum(back.commands == 0))
