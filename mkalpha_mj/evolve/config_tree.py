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

from collections.abc import Mapping
from dataclasses import asdict, fields, replace
from typing import Any

from mkalpha_mj.config import Scene

__all__ = [
    "SCENE_FIELDS",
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
