"""The robot's settings (paper §2; docs/robots.md): :class:`RobotConfig`, its geometry, physics
step, sensors and the robustness knobs, validated on construction and part of every
:class:`~mkalpha_mj.world.config.Scene` (which re-exports it, with the tree's other parts)."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

from mkalpha_mj.world.checks import (
    check_counts,
    check_flags,
    check_non_negative,
    check_positive,
    check_probabilities,
    check_range,
)
from mkalpha_mj.world.layout import MAX_SENSORS, ROBOT_SENSORS, SENSOR_UNIT_M, n_slots

__all__ = ["MIN_TIMESTEP_S", "ROBOT_RADIUS_M", "RobotConfig"]

ROBOT_RADIUS_M = 0.05
"""MKalpha's radius (10 cm across, §2): the default robot's; a scene uses its own robot's."""

MIN_TIMESTEP_S = 1e-5
"""Smallest MuJoCo timestep accepted (10 us; the reference is 25 ms)."""
_ROBOT_LENGTHS = (
    "diameter_m",
    "height_m",
    "ground_clearance_m",
    "wheel_radius_m",
    "wheel_track_m",
    "sensor_height_m",
    "sensor_cutoff_m",
    "collision_release_m",
)


@dataclass(frozen=True)
class RobotConfig:
    """Physical settings of the simulated MKalpha (§2), and of the physics step.

    The paper gives the body (about 10 cm across, 10 cm tall), the drive (two
    DC motors, in-place turns) and the sensors (4 digital IR, 2 to 10 cm);
    masses, wheel sizes and motor constants are this project's assumptions.

    Attributes:
        diameter_m: Body diameter ``d`` (10 cm); with ``sensor_unit_m`` it gives the rim's
            slots, ``floor(pi d / l)`` (§3; docs/robots.md).
        sensor_unit_m: Width ``l`` of one sensor unit on the rim (2 cm, §3).
        sensors: Sensors the robot carries (4, §2), 1 to
            :data:`~mkalpha_mj.world.layout.MAX_SENSORS` (8: the percept is one ``uint8_t``);
            a run configuration's layout has at most this many.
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
        floor_friction: Sliding friction of the drive wheels on the floor (wheeled
            fidelity; MuJoCo's coefficient, 1 as calibrated). Away from 1 the wheel
            geoms get ``priority=1`` so that their value, not the larger of the
            pair's, is the contact's: the robustness sweep's slippery and grippy floors
            (docs/decisions.md D13).
        motor_gain: Wheel rotation per commanded rotation (1: the motors turn the
            wheels as commanded): a step or turn drives the wheels ``motor_gain``
            times as far, the miscalibrated or weakening motor of the robustness
            sweep (docs/decisions.md D13.4). Wheeled fidelity only (the planar chassis has no wheels).
        decision_jitter: Share by which each decision's duration varies (0: every decision
            lasts ``TaskConfig.decision_period_s``): a decision lasts the period times
            ``1 + u``, ``u`` uniform in ``[-decision_jitter, decision_jitter]`` drawn per
            decision from the episode seed, rounded to whole timesteps (at least one). The
            uneven control loop of the robustness sweep (docs/decisions.md D13.4); the moving obstacles keep
            their nominal schedule. The fast engines (``Simulator``, ``batch``) only.
        sensor_thresholds_m: One detection distance per sensor, in layout order (empty: every
            sensor triggers below ``sensor_cutoff_m``, the digital sensor of §2). The analog
            sensors of the paper's future work (§8, docs/decisions.md D13.3): each sensor reads a distance
            up to ``sensor_cutoff_m`` and its percept bit is set below its own threshold, so
            the percept stays digital on the robot. Each must be in
            ``(0, sensor_cutoff_m]``; the scene checks their count against its layout.
    """

    diameter_m: float = 0.10
    sensor_unit_m: float = SENSOR_UNIT_M
    sensors: int = ROBOT_SENSORS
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
    floor_friction: float = 1.0
    motor_gain: float = 1.0
    decision_jitter: float = 0.0
    sensor_thresholds_m: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "sensor_thresholds_m", _thresholds(self.sensor_thresholds_m))
        check_non_negative(self, "motor_timeconst_s", "decision_jitter")
        check_counts(self, 1, "sensors")
        if self.sensors > MAX_SENSORS:
            raise ValueError(
                f"sensors={self.sensors} is more than {MAX_SENSORS}, the most a uint8_t percept holds"
            )
        if not self.decision_jitter < 1.0:
            raise ValueError(f"decision_jitter must be in [0, 1), got {self.decision_jitter!r}")
        for k, v in enumerate(self.sensor_thresholds_m):
            if not 0.0 < v <= self.sensor_cutoff_m:
                raise ValueError(
                    f"sensor_thresholds_m[{k}]={v!r} must be in (0, sensor_cutoff_m={self.sensor_cutoff_m}]"
                )
        check_probabilities(self, "low_mass_share")
        if not self.low_mass_share < 1.0:
            raise ValueError(f"low_mass_share must be in [0, 1), got {self.low_mass_share!r}")
        check_flags(self, "solver_warmstart", "sleep")
        _other = (
            "low_mass_share",
            "motor_timeconst_s",
            "solver_warmstart",
            "sleep",
            "decision_jitter",
            "sensor_thresholds_m",
            "sensors",
        )
        check_positive(self, *(name for name in self.__dict__ if name not in _other))
        # physical ranges (docs/hardening.md, "Bounds"): a robot MuJoCo can step
        check_range(self, MIN_TIMESTEP_S, 0.025, "timestep_s")
        check_range(self, 1e-6, 1000.0, "mass_kg", "wheel_mass_kg")
        check_range(self, 1e-5, 10.0, *_ROBOT_LENGTHS, "sensor_unit_m")
        check_range(self, 0.0, 10.0, "motor_timeconst_s", "wheel_armature")
        check_range(self, 0.0, 1000.0, "motor_kp", "motor_kv", "motor_gain", "floor_friction")
        slots = n_slots(self.diameter_m, self.sensor_unit_m)
        if self.sensors > slots:
            raise ValueError(
                f"sensors={self.sensors} do not fit the {slots} slots of a {self.diameter_m} m rim "
                f"with {self.sensor_unit_m} m sensor units"
            )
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

    @property
    def n_slots(self) -> int:
        """Sensor slots on the rim, ``floor(pi d / l)`` (§3): a genome's length (15 for MKalpha)."""
        return n_slots(self.diameter_m, self.sensor_unit_m)

    def thresholds(self, n_sensors: int) -> tuple[float, ...]:
        """Each sensor's detection distance: ``sensor_thresholds_m``, or the cutoff for all."""
        if not self.sensor_thresholds_m:
            return (self.sensor_cutoff_m,) * n_sensors
        if len(self.sensor_thresholds_m) != n_sensors:
            raise ValueError(
                f"sensor_thresholds_m has {len(self.sensor_thresholds_m)} values for {n_sensors} sensors"
            )
        return self.sensor_thresholds_m

    def to_json(self) -> dict[str, Any]:
        """The settings as JSON-ready data; fields added after results were committed are left
        out at their defaults, so earlier runs' ``config.json`` and scene keys still match."""
        return self._json(_ROBOT_ADDED_DEFAULTS)

    def every_field_json(self) -> dict[str, Any]:
        """Every field (the on-line runs' flat form), except those added for the robustness
        sweep while at their defaults: committed on-line configs predate them."""
        return self._json(_ROBUSTNESS_DEFAULTS)

    def _json(self, omitted: dict[str, Any]) -> dict[str, Any]:
        """Every field as JSON-ready data except those of ``omitted`` at their value there."""
        return {k: _plain(v) for k, v in asdict(self).items() if omitted.get(k, ...) != v}


def _thresholds(value: Any) -> tuple[float, ...]:
    """``sensor_thresholds_m`` as a tuple of floats (a JSON file gives a list)."""
    if isinstance(value, (str, bytes)) or not hasattr(value, "__iter__"):
        raise ValueError(f"sensor_thresholds_m must be a list of distances in metres, got {value!r}")
    out = []
    for v in value:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ValueError(f"sensor_thresholds_m must hold numbers, got {v!r}")
        out.append(float(v))
    return tuple(out)


def _plain(value: Any) -> Any:
    """A field's JSON form (tuples as lists, so a file read back compares equal)."""
    return list(value) if isinstance(value, tuple) else value


_ROBUSTNESS_DEFAULTS: dict[str, Any] = {
    "floor_friction": 1.0,
    "motor_gain": 1.0,
    "decision_jitter": 0.0,
    "sensor_thresholds_m": (),
}
_GEOMETRY_DEFAULTS: dict[str, Any] = {"sensor_unit_m": SENSOR_UNIT_M, "sensors": ROBOT_SENSORS}
"""The robot fields added for robots other than MKalpha (docs/robots.md): left out of every saved
form while at MKalpha's values, so committed configs and scene keys stay as they were."""
_ROBUSTNESS_DEFAULTS.update(_GEOMETRY_DEFAULTS)
_ROBOT_ADDED_DEFAULTS: dict[str, Any] = {"solver_warmstart": True, "sleep": False, **_ROBUSTNESS_DEFAULTS}
