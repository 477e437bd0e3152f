"""Sensor slots around the MKalpha rim and the layouts chosen among them (paper §3).

The robot's rim of diameter ``d`` holds ``floor(pi * d / l)`` slots for sensor
units of width ``l``: 15 slots for the paper's d = 10 cm and l = 2 cm. Slot ``i``
(zero-based) has its midpoint at ``i * 360 / n_slots`` degrees, counter-clockwise
from the robot's forward (+x) axis seen from above (docs/design.md, "Angles").

A :class:`SensorLayout` is the ordered list of sensor angles. Its order
(ascending slot index, i.e. ascending angle in [0, 360)) is the one order used
everywhere: observations, ``[k]`` in GP expressions, bit ``k`` of a percept
number, the exported C function's input bits and the firmware's pins.

Layouts are written as text in three ways (:func:`parse_layout`):

* a genome string such as ``101000010000010`` (slots 0, 2, 7, 13);
* ``uniform``: the paper's hand-designed layout, 4 sensors at 0/90/180/270 deg;
* ``angles:0,90,180,270``: arbitrary angles in degrees.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

__all__ = [
    "MAX_SENSORS",
    "PAPER_GENOME",
    "ROBOT_DIAMETER_M",
    "ROBOT_SENSORS",
    "SENSOR_UNIT_M",
    "SIMULATED_MAX_SENSORS",
    "SensorLayout",
    "n_slots",
    "parse_layout",
    "slot_angle_deg",
]

ROBOT_DIAMETER_M = 0.10
"""MKalpha's diameter, about 10 cm (paper §2)."""

SENSOR_UNIT_M = 0.02
"""Width ``l`` of one sensor unit on the rim (paper §3)."""

ROBOT_SENSORS = 4
"""MKalpha carries four infrared sensors (paper §2): the default of
:attr:`~mkalpha_mj.world.config.RobotConfig.sensors`, the most a run configuration's layout has unless
its robot says otherwise (docs/robots.md)."""

MAX_SENSORS = 8
"""The most sensors any robot may carry: the percept is one ``uint8_t`` on the robot's
ATmega328P (the C export and the firmware), so tables have at most 2^8 entries (docs/robots.md)."""

SIMULATED_MAX_SENSORS = MAX_SENSORS
"""The most sensors a simulated :class:`~mkalpha_mj.world.config.Scene` may carry, whatever its robot's
own count: the co-design study screens table controllers of more sensors than MKalpha carries
(paper §8, future work). Equal to :data:`MAX_SENSORS`."""

PAPER_GENOME = "101000010000010"
"""The GA's reported best layout, slots 0, 2, 7, 13 = 0, 48, 168, 312 deg (paper §3)."""

_ANGLE_DIGITS = 9  # angles are rounded to 1e-9 deg so that equal layouts compare equal


def n_slots(diameter_m: float = ROBOT_DIAMETER_M, sensor_size_m: float = SENSOR_UNIT_M) -> int:
    """Number of sensor slots on the rim, ``floor(pi * d / l)`` (paper §3).

    Args:
        diameter_m: Robot diameter ``d`` in metres.
        sensor_size_m: Sensor unit width ``l`` in metres.

    Returns:
        The slot count; 15 for the paper's robot.

    Raises:
        ValueError: If a size is not positive or the rim holds no slot.
    """
    if not (diameter_m > 0 and math.isfinite(diameter_m)):
        raise ValueError(f"robot diameter must be a positive number of metres, got {diameter_m!r}")
    if not (sensor_size_m > 0 and math.isfinite(sensor_size_m)):
        raise ValueError(f"sensor size must be a positive number of metres, got {sensor_size_m!r}")
    count = math.floor(math.pi * diameter_m / sensor_size_m + 1e-9)
    if count < 1:
        raise ValueError(f"a sensor of {sensor_size_m} m does not fit on a rim of diameter {diameter_m} m")
    return count


def slot_angle_deg(slot: int, slots: int) -> float:
    """Angle of slot ``slot``'s midpoint: ``slot * 360 / slots`` degrees CCW from forward."""
    if not 0 <= slot < slots:
        raise ValueError(f"slot index {slot} is outside 0..{slots - 1}")
    return slot * 360.0 / slots


def _normalise_angle(angle_deg: float) -> float:
    value = round(float(angle_deg) % 360.0, _ANGLE_DIGITS)
    return 0.0 if value >= 360.0 else value


@dataclass(frozen=True)
class SensorLayout:
    """Where the sensors sit on the rim, in the project's one sensor order.

    Attributes:
        angles_deg: Sensor angles in degrees, ascending in [0, 360).
        slots: The slot index of each sensor when the layout lies on the slot
            grid (made from a genome), else ``None``.
        n_slots: The number of slots on the rim.
    """

    angles_deg: tuple[float, ...]
    slots: tuple[int, ...] | None = None
    n_slots: int = 15

    def __post_init__(self) -> None:
        if not self.angles_deg:
            raise ValueError("a sensor layout needs at least one sensor, got none")
        if list(self.angles_deg) != sorted(self.angles_deg):
            raise ValueError(f"layout angles must be ascending, got {self.angles_deg}")
        if len(set(self.angles_deg)) != len(self.angles_deg):
            raise ValueError(f"two sensors share one angle in {self.angles_deg}")
        if any(not 0.0 <= a < 360.0 for a in self.angles_deg):
            raise ValueError(f"layout angles must lie in [0, 360), got {self.angles_deg}")
        if self.slots is not None and len(self.slots) != len(self.angles_deg):
            raise ValueError("slots and angles of a layout differ in length")

    # ----------------------------------------------------------------- builders
    @classmethod
    def from_genome(
        cls,
        genome: str | Sequence[int],
        slots: int | None = None,
        max_sensors: int = ROBOT_SENSORS,
    ) -> SensorLayout:
        """Build a layout from a bit-string genome over the slots (paper §3).

        Args:
            genome: ``"101000010000010"`` or a sequence of 0/1 integers, one per slot.
            slots: Expected genome length; defaults to :func:`n_slots` of the paper's robot.
            max_sensors: The most sensors allowed (ones in the genome).

        Raises:
            ValueError: On a wrong length, a character other than 0/1, no sensor,
                or more than ``max_sensors`` sensors; the message names the value.
        """
        expected = n_slots() if slots is None else slots
        bits = _genome_bits(genome)
        if len(bits) != expected:
            raise ValueError(
                f"genome {_show(genome)} has {len(bits)} genes, expected {expected} (one per slot)"
            )
        chosen = tuple(i for i, bit in enumerate(bits) if bit)
        if not chosen:
            raise ValueError(f"genome {_show(genome)} has no sensor")
        if len(chosen) > max_sensors:
            raise ValueError(
                f"genome {_show(genome)} has {len(chosen)} sensors, more than max_sensors={max_sensors}"
            )
        angles = tuple(_normalise_angle(slot_angle_deg(i, expected)) for i in chosen)
        return cls(angles_deg=angles, slots=chosen, n_slots=expected)

    @classmethod
    def from_angles(
        cls, angles_deg: Iterable[float], max_sensors: int = ROBOT_SENSORS, slots: int | None = None
    ) -> SensorLayout:
        """Build a layout from arbitrary angles in degrees (any order; sorted here)."""
        raw = [float(a) for a in angles_deg]
        if any(not math.isfinite(a) for a in raw):
            raise ValueError(f"sensor angles must be finite numbers, got {raw}")
        angles = tuple(sorted(_normalise_angle(a) for a in raw))
        if not angles:
            raise ValueError("a sensor layout needs at least one sensor, got none")
        if len(angles) > max_sensors:
            raise ValueError(f"{len(angles)} sensor angles given, more than max_sensors={max_sensors}")
        return cls(angles_deg=angles, slots=None, n_slots=n_slots() if slots is None else slots)

    @classmethod
    def uniform(cls, count: int = ROBOT_SENSORS) -> SensorLayout:
        """The paper's hand-designed layout: ``count`` sensors evenly spaced from 0 deg."""
        if count < 1:
            raise ValueError(f"a uniform layout needs at least one sensor, got {count}")
        return cls.from_angles([i * 360.0 / count for i in range(count)], max_sensors=count)

    # -------------------------------------------------------------- properties
    @property
    def n_sensors(self) -> int:
        """How many sensors the layout has."""
        return len(self.angles_deg)

    @property
    def genome(self) -> str | None:
        """The genome string when the layout lies on the slot grid, else ``None``."""
        if self.slots is None:
            return None
        chosen = set(self.slots)
        return "".join("1" if i in chosen else "0" for i in range(self.n_slots))

    @property
    def spec(self) -> str:
        """The text form that :func:`parse_layout` reads back to this layout."""
        if self.genome is not None:
            return self.genome
        if self == SensorLayout.uniform(self.n_sensors) and self.n_sensors == ROBOT_SENSORS:
            return "uniform"
        return "angles:" + ",".join(_format_angle(a) for a in self.angles_deg)

    @property
    def angles_rad(self) -> tuple[float, ...]:
        """Sensor angles in radians."""
        return tuple(math.radians(a) for a in self.angles_deg)

    def to_json(self) -> dict[str, object]:
        """A JSON-ready description of the layout."""
        return {
            "spec": self.spec,
            "genome": self.genome,
            "slots": list(self.slots) if self.slots is not None else None,
            "angles_deg": list(self.angles_deg),
            "n_slots": self.n_slots,
        }


def parse_layout(
    text: str | SensorLayout, max_sensors: int = ROBOT_SENSORS, slots: int | None = None
) -> SensorLayout:
    """Read a layout from its text form (genome, ``uniform`` or ``angles:...``).

    Args:
        text: The text form, or a layout (returned as it is when it fits ``slots``).
        max_sensors: The most sensors allowed.
        slots: The robot's slot count (:attr:`~mkalpha_mj.world.config.RobotConfig.n_slots`): a
            genome must have this many genes; ``None`` is MKalpha's 15.

    Raises:
        ValueError: Naming the bad text when it is none of the three forms, or a genome whose
            length is not ``slots`` (both lengths named).
    """
    if isinstance(text, SensorLayout):
        if slots is not None and text.slots is not None and text.n_slots != slots:
            raise ValueError(
                f"genome {text.genome!r} has {text.n_slots} genes, expected {slots} (one per slot)"
            )
        return text
    if not isinstance(text, str):
        raise ValueError(f"a layout must be given as text, got {text!r}")
    value = text.strip()
    if value == "uniform":
        return SensorLayout.uniform(ROBOT_SENSORS)
    if value.startswith("angles:"):
        parts = [p for p in value[len("angles:") :].split(",") if p.strip()]
        try:
            angles = [float(p) for p in parts]
        except ValueError:
            raise ValueError(f"layout {text!r}: angles must be numbers in degrees") from None
        return SensorLayout.from_angles(angles, max_sensors=max_sensors, slots=slots)
    return SensorLayout.from_genome(value, slots=slots, max_sensors=max_sensors)


def _genome_bits(genome: str | Sequence[int]) -> list[int]:
    if isinstance(genome, str):
        bad = sorted({c for c in genome if c not in "01"})
        if bad:
            raise ValueError(f"genome {genome!r} has characters other than 0/1: {''.join(bad)!r}")
        return [int(c) for c in genome]
    bits = list(genome)
    for bit in bits:
        if isinstance(bit, bool) or bit not in (0, 1):
            raise ValueError(f"genome {bits!r} has a gene other than 0/1: {bit!r}")
    return [int(b) for b in bits]


def _show(genome: str | Sequence[int]) -> str:
    return repr(genome) if isinstance(genome, str) else repr("".join(str(b) for b in genome))


def _format_angle(angle: float) -> str:
    return f"{angle:g}" if angle == round(angle, 6) else repr(angle)
