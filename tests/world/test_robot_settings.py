"""The robustness sweep's robot settings (docs/decisions.md D13.4): floor friction and motor gain.

At their defaults the model and the scene key are those of before the fields
existed (committed keys and results still match); away from them the physics
changes the way the field says.
"""

from __future__ import annotations

import dataclasses

import mujoco
import pytest

from mkalpha_mj.mjcf.planar_calibration import chain
from mkalpha_mj.sim.simulator import Simulator
from mkalpha_mj.world.config import RobotConfig, Scene


def _wheel_geoms(sim: Simulator) -> list[int]:
    m = sim.model
    named = [
        g for g in range(m.ngeom) if "wheel" in (mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or "")
    ]
    return [g for g in named if m.geom_contype[g]]  # the colliding tyres, not the visual discs


def test_defaults_leave_the_key_and_model_unchanged() -> None:
    robot = RobotConfig()
    assert "floor_friction" not in robot.to_json() and "motor_gain" not in robot.to_json()
    base = Scene("uniform")
    same = Scene("uniform", robot=RobotConfig(floor_friction=1.0, motor_gain=1.0))
    assert same.key == base.key
    slippery = Scene("uniform", robot=RobotConfig(floor_friction=0.3))
    weak = Scene("uniform", robot=RobotConfig(motor_gain=0.8))
    assert len({base.key, slippery.key, weak.key}) == 3
    assert slippery.robot.to_json()["floor_friction"] == 0.3


def test_floor_friction_sets_the_wheel_contact() -> None:
    default = Simulator(Scene("uniform", arena="box"))
    wheels = _wheel_geoms(default)
    assert len(wheels) == 2
    assert all(
        default.model.geom_priority[g] == 0 and default.model.geom_friction[g][0] == 1.0 for g in wheels
    )
    slippery = Simulator(Scene("uniform", arena="box", robot=RobotConfig(floor_friction=0.3)))
    assert all(slippery.model.geom_priority[g] == 1 for g in _wheel_geoms(slippery))
    assert all(slippery.model.geom_friction[g][0] == pytest.approx(0.3) for g in _wheel_geoms(slippery))


def test_motor_gain_scales_the_distance_driven() -> None:
    """Ten forward steps with half the gain cover about half the distance (the wheels turn half as far)."""
    scene = Scene("uniform", arena="box")
    full, _ = chain(scene, 0, 10)
    half, _ = chain(dataclasses.replace(scene, robot=RobotConfig(motor_gain=0.5)), 0, 10)
    assert full == pytest.approx(0.2, rel=0.1)
    assert half == pytest.approx(full / 2, rel=0.1)


def test_a_near_frictionless_floor_loses_ground() -> None:
    """On ice (friction 0.02) the spinning wheels slip: the robot covers less of a step than on the
    calibrated floor."""
    scene = Scene("uniform", arena="box")
    grip, _ = chain(scene, 0, 10)
    ice, _ = chain(dataclasses.replace(scene, robot=RobotConfig(floor_friction=0.02)), 0, 10)
    assert ice < 0.9 * grip


@pytest.mark.parametrize("field", ["floor_friction", "motor_gain"])
def test_bad_values_get_one_line(field: str) -> None:
    with pytest.raises(ValueError, match=field):
        RobotConfig(**{field: 0.0})
