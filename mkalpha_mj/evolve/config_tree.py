"""The scene inside a run config, the flat form of runs made before it was nested, and the
range checks the run configs share (issue 11).

A run config (``EvolutionConfig``, ``ClimbConfig``, ``CodesignConfig``, ``OnlineConfig``) holds
the :class:`~mkalpha_mj.config.Scene` its episodes run in as one ``scene`` field. Runs committed
before that wrote the scene's fields at the config's own top level (``"layout"``, ``"task"``,
...): :func:`flat_scene_json` gives that flat form back (checkpoint fingerprints and the reuse
of committed runs are computed from it, so they do not change), and
:func:`~mkalpha_mj.config_override.apply_tree` reads it, through the config's ``FLAT_GROUPS``.

:func:`check_counts`, :func:`check_probabilities` and :func:`check_non_negative` are the
range checks of the run configs' ``__post_init__``, each a one-line ``ValueError`` naming
the field and its value.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, fields, replace
from typing import Any

import numpy as np

from mkalpha_mj.config import Scene
from mkalpha_mj.safe_io import short

__all__ = [
    "SCENE_FIELDS",
    "check_counts",
    "check_non_negative",
    "check_probabilities",
    "flat_scene_json",
    "split_scene",
]

SCENE_FIELDS = tuple(f.name for f in fields(Scene))
"""The scene's own settings, each also a key of a run config's flat form."""


def split_scene(values: Mapping[str, Any], base: Scene | None = None) -> dict[str, Any]:
    """``values`` (keyword settings of a run config) with every scene field among them moved into
    its ``scene`` (``base``, or the one ``values`` gives, or the default scene); ``None`` values
    are left out (a preset's unset options)."""
    out = {k: v for k, v in values.items() if k not in SCENE_FIELDS and v is not None}
    changes = {k: v for k, v in values.items() if k in SCENE_FIELDS and v is not None}
    scene = out.get("scene", base if base is not None else Scene())
    if changes:
        scene = replace(scene, **changes)
    out["scene"] = scene
    return out


def flat_scene_json(scene: Scene, *, fidelity: bool = True, planar: bool = True) -> dict[str, Any]:
    """The scene's fields as a flat run config wrote them: ``fidelity`` (when asked for) and
    ``planar`` (when asked for and the scene is planar) included."""
    data: dict[str, Any] = {
        "layout": scene.layout,
        "arena": scene.arena,
        "arena_seed": scene.arena_seed,
        "task": asdict(scene.task),
        "robot": scene.robot.to_json(),
        "arena_config": asdict(scene.arena_config),
    }
    if fidelity:
        data["fidelity"] = scene.fidelity
    if planar and scene.fidelity == "planar":
        data["planar"] = asdict(scene.planar)
    return data


# ------------------------------------------------------------------------- range checks
def check_counts(config: Any, low: int, *names: str) -> None:
    """Each named field of ``config`` is an integer (not a bool) of at least ``low``.

    Raises:
        ValueError: ``NAME must be an integer of at least LOW, got VALUE`` for the first that is not.
    """
    for name in names:
        value = getattr(config, name)
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
            raise ValueError(f"{name} must be an integer of at least {low}, got {short(value)}")


def check_probabilities(config: Any, *names: str) -> None:
    """Each named field of ``config`` is a number in [0, 1].

    Raises:
        ValueError: ``NAME = VALUE is outside [0, 1]`` for the first that is not.
    """
    for name in names:
        value = getattr(config, name)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0.0 <= value <= 1.0:
            raise ValueError(f"{name} = {short(value)} is outside [0, 1]")


def check_non_negative(config: Any, *names: str) -> None:
    """Each named field of ``config`` is a finite number of at least 0.

    Raises:
        ValueError: ``NAME must be a non-negative number, got VALUE`` for the first that is not.
    """
    for name in names:
        value = getattr(config, name)
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        if not (ok and math.isfinite(value) and value >= 0):
            raise ValueError(f"{name} must be a non-negative number, got {short(value)}")
