"""The simulated MKalpha's physical settings (paper §2): :class:`RobotConfig`.

Plain data, validated on construction and saved whole with every run; the MJCF
builder (:mod:`mkalpha_mj.mjcf`), the episode semantics (:mod:`mkalpha_mj.episode`)
and the run configs read it, and it knows nothing of MuJoCo.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

__all__ = ["RobotConfig"]


@dataclass(frozen=True)
class RobotConfig:
    """Physical settings of the simulated MKalpha (§2), and of the physics step.

    The paper gives the body (about 10 cm across, 10 cm tall), the drive (two
    DC motors, in-place turns) and the sensors (4 digital IR, 2 to 10 cm);
    masses, wheel sizes and motor constants are this project's assumptions.

    Attributes:
        diameter_m: Body diameter.
        height_m: Body height.
        mass_kg: Mass of the body (battery and board included).
        low_mass_share: Share of ``mass_kg`` in the motors and battery pack low in
            the body (the rest is the shell); it sets the height of the centre of mass.
        ground_clearance_m: Gap between the floor and the body's underside.
        wheel_radius_m: Drive wheel radius.
        wheel_track_m: Distance between the two wheel contact points.
        wheel_mass_kg: Mass of each wheel.
        wheel_armature: Reflected rotor inertia of each geared motor, added to its wheel joint.
        motor_kp: Position-servo stiffness of each motor (N m / rad).
        motor_kv: Position-servo damping of each motor (N m s / rad). With the
            defaults the servo is critically damped at about 30 rad/s for the
            wheel's total inertia (armature plus its share of the robot, about
            1.4e-4 kg m^2), which the 25 ms step resolves.
        motor_timeconst_s: Time constant of a first-order filter on each servo's
            target (0 for none): the target glides to the commanded angle instead
            of jumping there, so the motor torque stays small (peak about
            0.013 N m) and the tyres do not slip.
        sensor_height_m: Height of the IR sensors above the floor.
        sensor_cutoff_m: Rangefinder cutoff: the sensor's 10 cm maximum range.
        collision_release_m: Distance the bumper must clear before a collision ends.
        timestep_s: MuJoCo timestep.
        solver_warmstart: Start each step's constraint solve from the last step's
            forces (MuJoCo's default). ``False`` sets ``mjDSBL_WARMSTART``: about
            10% faster, positions differ by about 1e-7 m per episode, the motion
            figures unchanged (``logs/bench_wheeled_profile.md``).
        sleep: Let bodies at rest sleep (``mjENBL_SLEEP``): the loose objects of the
            complex arena then cost nothing until something touches them (about
            2x faster there); results differ where a sleeping object is touched.
    """

    diameter_m: float = 0.10
    height_m: float = 0.10
    mass_kg: float = 0.30
    low_mass_share: float = 0.6
    ground_clearance_m: float = 0.005
    wheel_radius_m: float = 0.015
    wheel_track_m: float = 0.06
    wheel_mass_kg: float = 0.01
    wheel_armature: float = 1e-4
    motor_kp: float = 0.126
    motor_kv: float = 0.0084
    motor_timeconst_s: float = 0.05
    sensor_height_m: float = 0.055
    sensor_cutoff_m: float = 0.10
    collision_release_m: float = 0.005
    timestep_s: float = 0.025
    solver_warmstart: bool = True
    sleep: bool = False

    def __post_init__(self) -> None:
        if not (math.isfinite(self.motor_timeconst_s) and self.motor_timeconst_s >= 0):
            raise ValueError(f"RobotConfig.motor_timeconst_s must be >= 0, got {self.motor_timeconst_s!r}")
        if not 0.0 <= self.low_mass_share < 1.0:
            raise ValueError(f"RobotConfig.low_mass_share must be in [0, 1), got {self.low_mass_share!r}")
        for name in ("solver_warmstart", "sleep"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"RobotConfig.{name} must be true or false, got {getattr(self, name)!r}")
        for name, value in self.__dict__.items():
            if name in ("low_mass_share", "motor_timeconst_s", "solver_warmstart", "sleep"):
                continue
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"RobotConfig.{name} must be a positive number, got {value!r}")
        radius = self.diameter_m / 2
        if self.wheel_track_m / 2 + self.wheel_radius_m > radius:
            raise ValueError(
                f"wheels (track {self.wheel_track_m} m, radius {self.wheel_radius_m} m) "
                f"stick out of the {self.diameter_m} m body"
            )
        if not self.ground_clearance_m < self.sensor_height_m < self.ground_clearance_m + self.height_m:
            raise ValueError(f"sensor_height_m={self.sensor_height_m} is not on the body")
        if self.timestep_s > 0.025:
            raise ValueError(f"timestep_s={self.timestep_s} is above the stable limit of 0.025 s")

    @property
    def radius_m(self) -> float:
        """Body radius."""
        return self.diameter_m / 2

    def to_json(self) -> dict[str, Any]:
        """The settings as JSON-ready data; fields added after results were committed are left
        out at their defaults, so earlier runs' ``config.json`` and scene keys still match."""
        return {k: v for k, v in asdict(self).items() if _ROBOT_ADDED_DEFAULTS.get(k, ...) != v}


_ROBOT_ADDED_DEFAULTS: dict[str, Any] = {"solver_warmstart": True, "sleep": False}
