"""The one range validator of the configuration tree (docs/decisions.md D6): every config's ``__post_init__``
checks its fields through these, so a bad value gets the same one-line message wherever it is set
(a constructor, ``--set``, ``--config`` or a saved ``config.json``).

Each takes the config and the names of its fields to check, and raises ``ValueError`` naming
the first bad field and its value (cut to a readable length).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from mkalpha_mj.util.safe_io import short

__all__ = [
    "check_counts",
    "check_flags",
    "check_non_negative",
    "check_positive",
    "check_probabilities",
    "check_range",
]


def _number(value: Any) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)


def _finite(value: Any) -> bool:
    """``math.isfinite``, False for an integer too large for a float (a 400-digit TOML
    integer) rather than an ``OverflowError``."""
    try:
        return math.isfinite(value)
    except OverflowError:
        return False


def check_counts(config: Any, low: int, *names: str, high: int | None = None) -> None:
    """Each named field is an integer (not a bool) of at least ``low`` (and at most ``high``).

    Raises:
        ValueError: ``NAME must be an integer of at least LOW, got VALUE`` (above ``high``:
            ``in LOW..HIGH``) for the first that is not.
    """
    for name in names:
        value = getattr(config, name)
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
            raise ValueError(f"{name} must be an integer of at least {low}, got {short(value)}")
        if high is not None and value > high:
            raise ValueError(f"{name} must be an integer in {low}..{high}, got {short(value)}")


def check_range(config: Any, low: float, high: float, *names: str) -> None:
    """Each named field is a finite number in ``[low, high]``: the physical range a setting
    is declared with (docs/hardening.md, "Bounds"), so a value that would make the physics
    or the fitness run away (a 1e-300 s timestep, a 1e300 kg robot, an area weight that makes
    every fitness infinite) is refused where it is set.

    Raises:
        ValueError: ``NAME must be in [LOW, HIGH], got VALUE`` for the first that is not.
    """
    for name in names:
        value = getattr(config, name)
        if not (_number(value) and _finite(value) and low <= value <= high):
            raise ValueError(f"{name} must be in [{low:g}, {high:g}], got {short(value)}")


def check_positive(config: Any, *names: str) -> None:
    """Each named field is a finite number above 0.

    Raises:
        ValueError: ``NAME must be positive, got VALUE`` for the first that is not.
    """
    for name in names:
        value = getattr(config, name)
        if not (_number(value) and _finite(value) and value > 0):
            raise ValueError(f"{name} must be positive, got {short(value)}")


def check_non_negative(config: Any, *names: str) -> None:
    """Each named field is a finite number of at least 0.

    Raises:
        ValueError: ``NAME must be >= 0, got VALUE`` for the first that is not.
    """
    for name in names:
        value = getattr(config, name)
        if not (_number(value) and _finite(value) and value >= 0):
            raise ValueError(f"{name} must be >= 0, got {short(value)}")


def check_probabilities(config: Any, *names: str) -> None:
    """Each named field is a number in [0, 1].

    Raises:
        ValueError: ``NAME must be a probability in [0, 1], got VALUE`` for the first that is not.
    """
    for name in names:
        value = getattr(config, name)
        if not (_number(value) and _finite(value) and 0.0 <= value <= 1.0):
            raise ValueError(f"{name} must be a probability in [0, 1], got {short(value)}")


def check_flags(config: Any, *names: str) -> None:
    """Each named field is a bool.

    Raises:
        ValueError: ``NAME must be true or false, got VALUE`` for the first that is not.
    """
    for name in names:
        value = getattr(config, name)
        if not isinstance(value, bool):
            raise ValueError(f"{name} must be true or false, got {short(value)}")
