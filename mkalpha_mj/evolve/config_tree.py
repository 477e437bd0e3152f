"""The scene inside a run config, the flat form of runs made before it was nested, and the
range checks the run configs share (docs/decisions.md D6).

A run config (``EvolutionConfig``, ``ClimbConfig``, ``CodesignConfig``, ``OnlineConfig``) holds
the :class:`~mkalpha_mj.world.config.Scene` its episodes run in as one ``scene`` field. Runs committed
before that wrote the scene's fields at the config's own top level (``"layout"``, ``"task"``,
...): :func:`flat_scene_json` gives that flat form back (checkpoint fingerprints and the reuse
of committed runs are computed from it, so they do not change), and
:func:`~mkalpha_mj.util.overrides.apply_tree` reads it, through the config's ``FLAT_GROUPS``.

:func:`check_counts`, :func:`check_probabilities` and :func:`check_non_negative` are the
range checks of the run configs' ``__post_init__``, each a one-line ``ValueError`` naming
the field and its value.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import asdict, fields, is_dataclass, replace
from typing import Any, TypeVar

from mkalpha_mj.util.overrides import apply_tree
from mkalpha_mj.util.safe_io import short
from mkalpha_mj.world.config import Scene

T = TypeVar("T")

__all__ = [
    "SCENE_FIELDS",
    "flat_scene_json",
    "read_config_tree",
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
        "task": scene.task.to_json(),
        "robot": scene.robot.to_json(),
        "arena_config": scene.arena_config.to_json(),
    }
    if fidelity:
        data["fidelity"] = scene.fidelity
    if planar and scene.fidelity == "planar":
        data["planar"] = asdict(scene.planar)
    return data


# ------------------------------------------------------------------------- range checks


def read_config_tree(default: T, data: Any, required: Sequence[str], what: str) -> T:
    """A run config rebuilt from its saved ``config.json`` tree (nested, or the flat form of runs made
    before the scene was nested) over ``default``, every scalar of its default's type.

    Raises:
        ValueError: ``config.json is not WHAT (...)`` when a ``required`` key is missing or a value
            does not fit, one line.
    """
    if not isinstance(data, dict) or not all(k in data for k in required):
        keys = f"{', '.join(required[:-1])} or {required[-1]}" if len(required) > 1 else required[0]
        raise ValueError(f"config.json is not {what} ({keys} missing)")
    try:
        config = apply_tree(default, data, "config.json")
        _check_field_types(config, default, "config")
        return config
    except (KeyError, TypeError, AttributeError, OverflowError, RecursionError) as exc:
        raise ValueError(f"config.json is not {what} ({short(str(exc), 120)})") from None


def _check_field_types(value: Any, default: Any, where: str) -> None:
    """Every scalar field of a saved config has its default's type (an int where an int goes:
    a config read from a file is checked as strictly as one built from options)."""
    for f in fields(value):
        got, want = getattr(value, f.name), getattr(default, f.name)
        name = f"{where}.{f.name}"
        if is_dataclass(want):
            _check_field_types(got, want, name)
        elif isinstance(want, bool):
            ok = isinstance(got, bool)
        elif isinstance(want, int):
            ok = isinstance(got, int) and not isinstance(got, bool)
        elif isinstance(want, float):
            ok = isinstance(got, (int, float)) and not isinstance(got, bool) and got == got  # not NaN
        elif isinstance(want, str):
            ok = isinstance(got, str)
        else:
            continue
        if not is_dataclass(want) and not ok:
            raise ValueError(f"{name} = {short(got)} is not of type {type(want).__name__}")
