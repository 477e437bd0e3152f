"""More simulated sensors than the robot carries, and the robot's own count (docs/robots.md).

A :class:`Scene` may carry up to ``SIMULATED_MAX_SENSORS`` (8, a ``uint8_t`` percept) sensors,
so the co-design study can screen table controllers of 5 and 6 sensors on MKalpha; every run
config and controller file keeps its robot's ``robot.sensors`` (MKalpha's 4 by default).
"""

from __future__ import annotations

import pytest

from mkalpha_mj.controllers.table import reactive_table
from mkalpha_mj.evaluate.rollout import evaluate
from mkalpha_mj.evolve.climb.config import ClimbConfig
from mkalpha_mj.evolve.controllers.config import EvolutionConfig
from mkalpha_mj.evolve.online.config import OnlineConfig
from mkalpha_mj.world.config import Scene, TaskConfig
from mkalpha_mj.world.layout import ROBOT_SENSORS, SIMULATED_MAX_SENSORS, parse_layout

SIX = "110110000000011"


def test_a_six_sensor_scene_simulates_a_64_entry_table() -> None:
    scene = Scene(SIX, fidelity="planar", task=TaskConfig(decisions=40))
    assert scene.sensor_layout.n_sensors == 6 < SIMULATED_MAX_SENSORS == 8
    table = reactive_table(scene.sensor_layout.angles_deg)
    assert len(table) == 64
    df = evaluate([table], scene, episodes=2, backend="serial", seed=1)
    assert len(df) == 2 and (df["decisions"] == 40).all()
    assert df["encountered_cases"].max() <= 64


def test_nine_sensors_are_refused() -> None:
    """A ninth sensor does not fit the uint8_t percept: one line naming the count."""
    with pytest.raises(ValueError, match="9 sensors, more than max_sensors=8"):
        Scene("111111111000000")


@pytest.mark.parametrize("config", [EvolutionConfig, ClimbConfig, OnlineConfig])
def test_run_configs_keep_the_robots_four(config: type) -> None:
    with pytest.raises(ValueError, match=f"has 5 sensors; the robot carries at most {ROBOT_SENSORS}"):
        config(scene=Scene("111110000000000"))


def test_layout_text_outside_a_scene_keeps_four() -> None:
    with pytest.raises(ValueError, match="more than max_sensors=4"):
        parse_layout(SIX)
