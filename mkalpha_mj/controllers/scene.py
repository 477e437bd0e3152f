"""The scene a controller file was made in (docs/newcomer.md, "The controller file's scene").

A run command (``evolve gp|nn|climb|codesign``, ``online``) writes its best as a controller
file whose ``provenance`` already holds the arena, its seed, the episode length
(``steps``), the fidelity when not ``wheeled``, and the digest of the whole scene
(``scene``, :attr:`mkalpha_mj.world.config.Scene.key`). The settings that digest covers but the
provenance does not name, the robot, the task, the arena and the planar model's settings
that differ from the defaults, go in a top-level ``"scene"`` object, a partial tree of
:class:`~mkalpha_mj.world.config.Scene`::

    "scene": {"robot": {"diameter_m": 0.12, "sensor_cutoff_m": 0.15}}

It is left out when every such setting is at its default, so a run in the default scene
writes the bytes it wrote before the block existed. :func:`made_in` rebuilds the scene from
both and checks it against the digest: a file written before the block existed by a run
with other robot or task settings does not match, and is read as before (the command's
own defaults) with a note that the file cannot say its scene.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict
from typing import Any

from mkalpha_mj.util.overrides import apply_tree
from mkalpha_mj.world.config import Scene

__all__ = ["SCENE_GROUPS", "check_block", "made_in", "scene_block", "scene_text"]

SCENE_GROUPS = ("task", "robot", "arena_config", "planar")
"""The groups of settings a controller file's ``"scene"`` block may hold."""


def _group(scene: Scene, name: str) -> dict[str, Any]:
    if name == "robot":
        return scene.robot.every_field_json()
    data = asdict(getattr(scene, name))
    return {k: list(v) if isinstance(v, tuple) else v for k, v in data.items()}


def scene_block(scene: Scene) -> dict[str, Any] | None:
    """The ``"scene"`` block of a controller made in ``scene``: each setting of
    :data:`SCENE_GROUPS` that differs from the default (the episode length, ``steps`` of
    the provenance, left out; the planar settings only for the planar fidelity), or
    ``None`` when there is none."""
    default = Scene()
    block: dict[str, Any] = {}
    for name in SCENE_GROUPS:
        if name == "planar" and scene.fidelity != "planar":
            continue
        base = _group(default, name)
        changed = {k: v for k, v in _group(scene, name).items() if k != "decisions" and base.get(k) != v}
        if changed:
            block[name] = changed
    return block or None


def check_block(block: Any, layout: Any = None) -> dict[str, Any] | None:
    """Validate a file's ``"scene"`` block (``None`` when absent): an object of
    :data:`SCENE_GROUPS` that applies to the default scene, with the file's ``layout`` (text)
    when given (a genome has the block's robot's slot count; docs/robots.md).

    Raises:
        ValueError: One line naming the bad key or value.
    """
    if block is None:
        return None
    if not isinstance(block, Mapping):
        raise ValueError("'scene' must be an object")
    for name in block:
        if name not in SCENE_GROUPS:
            raise ValueError(f"'scene' has {str(name)[:40]!r}; it holds only {', '.join(SCENE_GROUPS)}")
    apply_tree(Scene(), {**block, "layout": layout} if isinstance(layout, str) else block, "'scene'")
    return {str(k): v for k, v in block.items()}


def made_in(layout: str, provenance: Mapping[str, Any], block: Mapping[str, Any] | None) -> Scene | None:
    """The scene a controller was made in, from its provenance and ``"scene"`` block, or
    ``None`` when the file cannot say (no arena in its provenance, or a digest that the
    rebuilt scene does not match: a file from before the block, made with other settings).

    Raises:
        ValueError: A block that contradicts the file's own digest (an edited file).
    """
    if "arena" not in provenance:
        return None
    digest = provenance.get("scene")
    # a climb's provenance does not name its fidelity: the digest tells which it was
    fidelities = [provenance["fidelity"]] if "fidelity" in provenance else ["wheeled", "planar"]
    for fidelity in fidelities:
        try:
            scene = Scene(
                arena=provenance["arena"], arena_seed=provenance.get("arena_seed", 0), fidelity=fidelity
            )
            steps = provenance.get("steps")
            if isinstance(steps, int) and not isinstance(steps, bool) and steps > 0:
                scene = scene.with_decisions(steps)
            # the layout with the block: a genome has the block's robot's slots (docs/robots.md)
            scene = apply_tree(scene, {**(block or {}), "layout": layout}, "'scene'")
        except (ValueError, TypeError):
            return None  # a provenance this reader does not know: as before, the command's defaults
        if not isinstance(digest, str) or digest == scene.key:
            return scene
    if block:
        raise ValueError(f"its 'scene' block does not give the scene of its provenance (digest {digest})")
    return None


def scene_text(block: Mapping[str, Any] | None) -> str:
    """The block as ``group.key=value`` settings, comma-separated (empty without one)."""
    if not block:
        return ""
    return ", ".join(f"{g}.{k}={v}" for g, values in block.items() for k, v in values.items())
