"""The scene of the episode commands (``evaluate``, ``record``, ``mjcf``, ``export-c``): the
controller file's own scene, then the command's options, then ``--config``, then each
``--set`` (docs/newcomer.md, "The controller file's scene").

An option that moves the scene off the one the controller was made in (``--arena box`` for
a controller evolved in the maze: a test in an arena it never saw) is taken, with one line
on stderr naming both values; the same for the first setting ``--config``/``--set`` change.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Mapping, Sequence
from dataclasses import fields, replace
from typing import TYPE_CHECKING, Any

from mkalpha_mj.cli.options import CliError, given, track_given

if TYPE_CHECKING:
    from mkalpha_mj.controllers.files import Controller
    from mkalpha_mj.world.config import Scene

__all__ = ["add_scene_options", "resolve_scene", "track_scene"]


def add_scene_options(p: argparse.ArgumentParser) -> None:
    """``--config FILE`` and ``--set KEY=VALUE`` over the scene (the parser must be under
    :func:`~mkalpha_mj.cli.options.track_given` from its first option)."""
    p.add_argument(
        "--config",
        default=None,
        metavar="FILE",
        help="the scene's settings from a TOML or JSON file: a (partial) scene tree (robot, task, "
        "arena_config, planar, arena, arena_seed, fidelity) or a run's config.json (its scene)",
    )
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override one scene setting by its dotted key, e.g. robot.sensor_cutoff_m=0.15 "
        "(repeatable). Order: the controller file's scene, the command's options, --config, each --set",
    )


# option dest -> the scene field it sets
_OPTIONS = {"arena": "arena", "arena_seed": "arena_seed", "fidelity": "fidelity"}


def _note(text: str) -> None:
    print(f"note: {text}", file=sys.stderr)


def _scene_tree(tree: Mapping[str, Any]) -> dict[str, Any]:
    """The scene part of a ``--config`` tree: a run config's ``scene`` (nested), the scene keys
    at its top (a flat run config), or the tree itself."""
    from mkalpha_mj.world.config import Scene

    if isinstance(tree.get("scene"), Mapping):
        return dict(tree["scene"])
    names = {f.name for f in fields(Scene)}
    if any(k not in names for k in tree):  # a run config's other settings: only its scene applies
        return {k: v for k, v in tree.items() if k in names}
    return dict(tree)


def track_scene(p: argparse.ArgumentParser) -> None:
    """Note the options given on ``p`` (call first, before adding any)."""
    track_given(p)


def resolve_scene(
    args: argparse.Namespace,
    controller: Controller | None,
    layout: str,
    *,
    options: Mapping[str, str] = _OPTIONS,
) -> Scene:
    """The scene a command runs: the controller file's (or, when it cannot say, the
    defaults), then each given option of ``options`` (dest -> scene field), then
    ``--config`` and ``--set``; the episode length is the command's own (``--steps``).

    Raises:
        CliError: ``--config``/``--set`` changing the layout of a controller file.
        ValueError: A bad file, key or value, in one line.
    """
    from mkalpha_mj.util.overrides import apply_sets, apply_tree, first_difference, read_tree
    from mkalpha_mj.util.safe_io import short, short_path
    from mkalpha_mj.world.config import RobotConfig, Scene

    made = controller.made_in() if controller is not None else None
    chosen = given(args)
    if made is None:
        scene = Scene(**{field: getattr(args, dest) for dest, field in options.items()})
        # the layout with the file's robot, in one step: a genome has its robot's slots
        tree: dict[str, Any] = {"layout": layout}
        if controller is not None and controller.robot != RobotConfig():
            tree["robot"] = controller.robot.to_json()
        if controller is not None or (args.config is None and not args.overrides):
            scene = apply_tree(scene, tree, "--layout" if controller is None else str(args.controller))
        # else the layout goes with --config/--set below (--set robot.diameter_m=...)
        unsaid = controller is not None and "scene" in controller.provenance
        if unsaid and args.config is None and not args.overrides:
            _note(
                f"{args.controller}: its file does not record the settings of the scene it was made in; "
                "the defaults and the options run (give --config RUN/config.json for the run's own)"
            )
    else:
        scene = made
        for dest, field in options.items():
            if dest in chosen and getattr(args, dest) != getattr(made, field):
                option = "--" + dest.replace("_", "-")
                _note(
                    f"{option} {getattr(args, dest)}: the controller was made with {field} "
                    f"{getattr(made, field)}; running with {getattr(args, dest)}"
                )
                scene = replace(scene, **{field: getattr(args, dest)})
    before = scene
    if args.config is not None:
        tree, _ = read_tree(args.config)
        # the layout goes with the file's robot settings (docs/robots.md); its own layout wins
        given_tree = {"layout": layout, **_scene_tree(tree)}
        scene = apply_tree(scene, given_tree, f"--config {short_path(args.config)}")
    sets: Sequence[str] = [s.removeprefix("scene.") for s in args.overrides]
    if sets:
        scene = apply_sets(scene, [f"layout={layout}", *sets])
    if scene.layout != layout:
        raise CliError(f"--config/--set: layout {scene.layout}, but the controller's is {layout}")
    found = first_difference(before.with_decisions(1), scene.with_decisions(1))
    if made is not None and found is not None:
        key, old, new = found
        given_by = "--set" if args.overrides else "--config"
        _note(f"{given_by} {key}={short(new)}: the controller was made with {key} {short(old)}")
    return scene
