"""Five and six simulated sensors (issue 14, item 3: what each extra sensor buys), and the robot's four.

A :class:`Scene` may carry up to ``SIMULATED_MAX_SENSORS`` sensors, so the
co-design study can screen table controllers of 5 and 6 sensors; every run
config, the CLI and controller files keep the robot's 4 (a 4-bit percept).
"""

from __future__ import annotations

import pytest

from mkalpha_mj.config import Scene, TaskConfig
from mkalpha_mj.controllers.table import reactive_table
from mkalpha_mj.evolve.climb_config import ClimbConfig
from mkalpha_mj.evolve.controller_config import EvolutionConfig
from mkalpha_mj.evolve.online_config import OnlineConfig
from mkalpha_mj.layout import ROBOT_SENSORS, SIMULATED_MAX_SENSORS, parse_layout
from mkalpha_mj.rollout import evaluate

SIX = "110110000000011"


def test_a_six_sensor_scene_simulates_a_64_entry_table() -> None:
    scene = Scene(SIX, fidelity="planar", task=TaskConfig(decisions=40))
    assert scene.sensor_layout.n_sensors == 6 == SIMULATED_MAX_SENSORS
    table = reactive_table(scene.sensor_layout.angles_deg)
    assert len(table) == 64
    df = evaluate([table], scene, episodes=2, backend="serial", seed=1)
    assert len(df) == 2 and (df["decisions"] == 40).all()
    assert df["encountered_cases"].max() <= 64


def test_seven_sensors_are_refused() -> None:
    with pytest.raises(ValueError, match="7 sensors, more than max_sensors=6"):
        Scene("111111100000000")


@pytest.mark.parametrize("config", [EvolutionConfig, ClimbConfig, OnlineConfig])
def test_run_configs_keep_the_robots_four(config: type) -> None:
    with pytest.raises(ValueError, match=f"has 5 sensors; the robot carries at most {ROBOT_SENSORS}"):
        config(scene=Scene("111110000000000"))


def test_layout_text_outside_a_scene_keeps_four() -> None:
    with pytest.raises(ValueError, match="more than max_sensors=4"):
        parse_layout(SIX)
