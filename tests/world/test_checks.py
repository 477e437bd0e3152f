"""The one range validator of the configuration tree (mkalpha_mj.world.checks, docs/decisions.md D6)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from mkalpha_mj.world.checks import (
    check_counts,
    check_flags,
    check_non_negative,
    check_positive,
    check_probabilities,
)


@dataclass
class _Cfg:
    n: object = 3
    x: object = 0.5
    flag: object = True


@pytest.mark.parametrize(
    ("check", "value", "message"),
    [
        (lambda c: check_counts(c, 1, "n"), 0, "n must be an integer of at least 1, got 0"),
        (lambda c: check_counts(c, 1, "n"), True, "n must be an integer of at least 1, got True"),
        (lambda c: check_counts(c, 1, "n"), 2.0, "n must be an integer of at least 1, got 2.0"),
        (lambda c: check_positive(c, "n"), 0, "n must be positive, got 0"),
        (lambda c: check_positive(c, "n"), float("inf"), "n must be positive, got inf"),
        (lambda c: check_positive(c, "n"), "1", "n must be positive, got 1"),
        (lambda c: check_non_negative(c, "n"), -1e-9, "n must be >= 0, got -1e-09"),
        (lambda c: check_non_negative(c, "n"), float("nan"), "n must be >= 0, got nan"),
        (lambda c: check_probabilities(c, "n"), 1.01, "n must be a probability in [0, 1], got 1.01"),
        (lambda c: check_probabilities(c, "n"), False, "n must be a probability in [0, 1], got False"),
        (lambda c: check_flags(c, "n"), 1, "n must be true or false, got 1"),
    ],
)
def test_each_check_names_the_field_and_the_value(check: object, value: object, message: str) -> None:
    """A bad value is one ValueError naming the field and the value as given."""
    with pytest.raises(ValueError) as err:
        check(_Cfg(n=value))  # type: ignore[operator]
    assert str(err.value) == message


def test_good_values_pass_numpy_included() -> None:
    """Edge values that are allowed pass, numpy scalars too; only the named fields are read."""
    check_counts(_Cfg(n=np.int64(1)), 1, "n")
    check_positive(_Cfg(n=np.float64(1e-12)), "n")
    check_non_negative(_Cfg(n=0), "n")
    check_probabilities(_Cfg(n=0.0, x=1.0), "n", "x")
    check_flags(_Cfg(flag=False), "flag")
    check_positive(_Cfg(n=1, x="not checked"), "n")


def test_the_tree_shares_one_range_validator() -> None:
    """A bad value anywhere in the configuration tree gets the same message (mkalpha_mj.world.checks),
    whether the field is the task's, the arena's, the robot's or the planar chassis'."""
    from mkalpha_mj.world.config import ArenaConfig, PlanarConfig, RobotConfig, TaskConfig

    cases = [
        (lambda: TaskConfig(step_m=-0.1), "step_m must be positive, got -0.1"),
        (lambda: ArenaConfig(moving_path_m=0.0), "moving_path_m must be positive, got 0.0"),
        (lambda: RobotConfig(mass_kg=float("nan")), "mass_kg must be positive, got nan"),
        (lambda: PlanarConfig(omega=-1.0), "omega must be positive, got -1.0"),
        (lambda: TaskConfig(collision_penalty=-1.0), "collision_penalty must be >= 0, got -1.0"),
        (lambda: ArenaConfig(start_clearance_m=-0.01), "start_clearance_m must be >= 0, got -0.01"),
        (
            lambda: TaskConfig(sensor_error_prob=1.5),
            "sensor_error_prob must be a probability in [0, 1], got 1.5",
        ),
        (lambda: ArenaConfig(fixed_obstacles=-1), "fixed_obstacles must be an integer of at least 0, got -1"),
        (lambda: TaskConfig(decisions=True), "decisions must be an integer of at least 1, got True"),
    ]
    for make, message in cases:
        with pytest.raises(ValueError) as err:
            make()
        assert str(err.value) == message
