"""Controller files: the JSON contract every tool reads and writes (docs/design.md, "Controller file").

A controller file is JSON with at least ``kind`` (``gp``, ``nn`` or ``table``),
``layout`` (the layout's text form: a genome string such as
``101000010000010``, ``uniform``, or ``angles:...``), the controller itself
and ``provenance`` (seed, budget, version...)::

    {"kind": "gp", "layout": "101000010000010", "expr": "(([0] | [1]) ^ 2)",
     "table": [2, 3, ...], "provenance": {"seed": 0, "budget": "quick", ...}}

* ``gp``: ``expr`` in the paper's notation (:mod:`mkalpha_mj.controllers.gp`);
* ``nn``: ``weights`` (a flat list) and optionally ``hidden`` (default 20);
* ``table``: ``table``, 2**N commands.

A controller made for a robot other than MKalpha gives it in its ``scene`` block's ``robot``
group (below); its genome then has that robot's slot count and up to ``robot.sensors``
sensors (docs/robots.md). A file without it is MKalpha's, as every file written before
robots were configurable.

A ``table`` field may accompany ``gp`` and ``nn`` files; it must then equal
the table compiled from the controller. A run's file may also hold a ``scene`` object:
the robot, task, arena and planar settings it was made with that differ from the
defaults (:mod:`mkalpha_mj.controllers.scene`; docs/newcomer.md). No pickle anywhere: files are data,
validated on load, and every problem is one ``ValueError`` line that names the
file and the bad value.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from mkalpha_mj import __version__
from mkalpha_mj.controllers import gp, neural
from mkalpha_mj.controllers.table import validate_table
from mkalpha_mj.util.overrides import apply_tree
from mkalpha_mj.util.safe_io import atomic_write_text, read_json_file, short
from mkalpha_mj.world.config import RobotConfig
from mkalpha_mj.world.layout import MAX_SENSORS, SensorLayout, parse_layout

if TYPE_CHECKING:
    from mkalpha_mj.world.config import Scene

__all__ = ["KINDS", "Controller", "controller_from_json", "load_controller", "save_controller"]

KINDS = ("gp", "nn", "table")
CONTROLLER_MAX_BYTES = 16 << 20
"""Largest controller file read (a 20-hidden-neuron network is about 8 kB)."""


@dataclass(frozen=True)
class Controller:
    """A validated controller: its kind, layout, table and source form.

    Attributes:
        kind: ``gp``, ``nn`` or ``table``.
        layout: The sensor layout it was evolved for.
        table: Command for each percept number (2**n_sensors entries).
        tree: The GP tree (kind ``gp``).
        weights: The network weights (kind ``nn``).
        hidden: Hidden neurons of the network (kind ``nn``).
        provenance: Where it came from (seed, budget, version, ...).
        scene: The settings of the scene it was made in that differ from the defaults
            (``None``: all at their defaults, or a file from before scenes were recorded).
        robot: The robot it was made for (MKalpha by default); written as the ``robot``
            group of the ``scene`` block.
    """

    kind: str
    layout: SensorLayout
    table: tuple[int, ...]
    tree: gp.Tree | None = None
    weights: tuple[float, ...] | None = None
    hidden: int = 20
    provenance: Mapping[str, Any] = field(default_factory=dict)
    scene: Mapping[str, Any] | None = None
    robot: RobotConfig = field(default_factory=RobotConfig)

    def __post_init__(self) -> None:
        # the robot, when not MKalpha's, is written as the scene block's robot group
        if self.robot != RobotConfig() and not (self.scene and "robot" in self.scene):
            default = RobotConfig().every_field_json()
            robot = {k: v for k, v in self.robot.every_field_json().items() if default.get(k) != v}
            object.__setattr__(self, "scene", {**(self.scene or {}), "robot": robot})

    @property
    def expr(self) -> str | None:
        """The GP expression in the paper's notation, if any."""
        return gp.to_text(self.tree) if self.tree is not None else None

    @classmethod
    def from_tree(
        cls,
        tree: gp.Tree | str,
        layout: SensorLayout | str,
        provenance: Mapping[str, Any] | None = None,
        robot: RobotConfig | None = None,
    ) -> Controller:
        """A ``gp`` controller from a tree or an expression, for ``robot`` (MKalpha by default)."""
        bot = robot or RobotConfig()
        lay = robot_layout(layout, bot)
        t = tree if isinstance(tree, gp.Tree) else gp.parse(tree, lay.n_sensors)  # parse refuses a non-string
        table = gp.table(t, lay.n_sensors)
        return cls("gp", lay, table, tree=t, provenance=_provenance(provenance), robot=bot)

    @classmethod
    def from_weights(
        cls,
        weights: Sequence[float],
        layout: SensorLayout | str,
        hidden: int = 20,
        provenance: Mapping[str, Any] | None = None,
        robot: RobotConfig | None = None,
    ) -> Controller:
        """An ``nn`` controller from its weights, for ``robot`` (MKalpha by default)."""
        bot = robot or RobotConfig()
        lay = robot_layout(layout, bot)
        w = neural.validate_weights(weights, lay.n_sensors, hidden)
        return cls(
            "nn",
            lay,
            neural.table(w, lay.n_sensors, hidden),
            weights=tuple(float(x) for x in w),
            hidden=hidden,
            provenance=_provenance(provenance),
            robot=bot,
        )

    @classmethod
    def from_table(
        cls,
        table: Sequence[int],
        layout: SensorLayout | str,
        provenance: Mapping[str, Any] | None = None,
        robot: RobotConfig | None = None,
    ) -> Controller:
        """A ``table`` controller, for ``robot`` (MKalpha by default)."""
        bot = robot or RobotConfig()
        lay = robot_layout(layout, bot)
        checked = validate_table(table, lay.n_sensors)
        return cls("table", lay, checked, provenance=_provenance(provenance), robot=bot)

    def to_json(self) -> dict[str, Any]:
        """The controller file's content."""
        out: dict[str, Any] = {"kind": self.kind, "layout": self.layout.spec}
        if self.tree is not None:
            out["expr"] = gp.to_text(self.tree)
        if self.weights is not None:
            out["weights"] = list(self.weights)
            out["hidden"] = self.hidden
        out["table"] = list(self.table)
        out["provenance"] = dict(self.provenance)
        if self.scene:
            out["scene"] = {k: dict(v) for k, v in self.scene.items()}
        return out

    def made_in(self) -> Scene | None:
        """The scene this controller was made in, or ``None`` when its file cannot say
        (:func:`mkalpha_mj.controllers.scene.made_in`)."""
        from mkalpha_mj.controllers.scene import made_in

        return made_in(self.layout.spec, self.provenance, self.scene)

    def with_scene(self, scene: Scene) -> Controller:
        """This controller recording ``scene`` as the one it was made in."""
        from mkalpha_mj.controllers.scene import scene_block

        return replace(self, scene=scene_block(scene), robot=scene.robot)


def robot_layout(layout: SensorLayout | str, robot: RobotConfig) -> SensorLayout:
    """``layout`` read for ``robot``: a genome of one gene per slot of its rim, and at most
    ``robot.sensors`` sensors.

    Raises:
        ValueError: Naming the layout, and its length and the robot's slot count if they differ.
    """
    lay = parse_layout(layout, MAX_SENSORS, robot.n_slots)
    if lay.n_sensors > robot.sensors:
        raise ValueError(
            f"layout {lay.spec!r} has {lay.n_sensors} sensors; "
            f"the robot carries at most {robot.sensors} (robot.sensors)"
        )
    return lay


def _provenance(value: Mapping[str, Any] | None) -> dict[str, Any]:
    out = {"version": __version__}
    if value:
        out.update(dict(value))
    return out


def controller_from_json(data: Any, source: str = "controller") -> Controller:
    """Validate a controller file's content.

    Raises:
        ValueError: One line naming ``source`` and what is wrong.
    """
    if not isinstance(data, Mapping):
        raise ValueError(f"{source}: a controller file must hold a JSON object")
    kind = data.get("kind")
    if kind not in KINDS:
        expected = ", ".join(KINDS)
        raise ValueError(f"{source}: unknown controller kind {short(repr(kind))}; expected one of {expected}")
    if "layout" not in data:
        raise ValueError(f"{source}: missing 'layout' (the genome string)")
    provenance = data.get("provenance", {})
    if not isinstance(provenance, Mapping):
        raise ValueError(f"{source}: 'provenance' must be an object")
    try:
        from mkalpha_mj.controllers.scene import check_block

        block = check_block(data["scene"], data["layout"]) if "scene" in data else None
        robot = RobotConfig()
        if block and "robot" in block:
            robot = apply_tree(robot, block["robot"], "'scene'")
        layout = robot_layout(data["layout"], robot)
        if kind == "gp":
            expr = data.get("expr")
            if not isinstance(expr, str):
                raise ValueError("a gp controller needs 'expr', a string in the paper's notation")
            tree = gp.parse(expr, layout.n_sensors)
            ctl = Controller(
                "gp",
                layout,
                gp.table(tree, layout.n_sensors),
                tree=tree,
                provenance=dict(provenance),
                robot=robot,
            )
        elif kind == "nn":
            hidden = data.get("hidden", 20)
            top = neural.MAX_HIDDEN
            if isinstance(hidden, bool) or not isinstance(hidden, int) or not 1 <= hidden <= top:
                raise ValueError(f"'hidden' must be an integer in 1..{top}, got {short(hidden)}")
            if "weights" not in data:
                raise ValueError("an nn controller needs 'weights'")
            w = neural.validate_weights(data["weights"], layout.n_sensors, hidden)
            ctl = Controller(
                "nn",
                layout,
                neural.table(w, layout.n_sensors, hidden),
                weights=tuple(float(x) for x in w),
                hidden=hidden,
                provenance=dict(provenance),
                robot=robot,
            )
        else:
            if "table" not in data:
                raise ValueError("a table controller needs 'table'")
            ctl = Controller(
                "table",
                layout,
                validate_table(data["table"], layout.n_sensors),
                provenance=dict(provenance),
                robot=robot,
            )
        if kind != "table" and "table" in data:
            given = validate_table(data["table"], layout.n_sensors)
            if given != ctl.table:
                raise ValueError(f"its 'table' does not match the table compiled from its {kind}")
        if block is not None:
            ctl = replace(ctl, scene=block)
            ctl.made_in()  # a block must agree with the provenance's scene digest
    except ValueError as exc:
        raise ValueError(f"{source}: {exc}") from None
    return ctl


def load_controller(path: str | os.PathLike[str]) -> Controller:
    """Read and validate a controller file.

    Raises:
        ValueError: A missing, unreadable, non-JSON or invalid file, in one line.
    """
    p = Path(path)
    data = read_json_file(p, CONTROLLER_MAX_BYTES, "controller file")
    try:
        return controller_from_json(data, str(p))
    except RecursionError:
        raise ValueError(f"{p}: the controller is nested too deeply") from None


def save_controller(controller: Controller, path: str | os.PathLike[str]) -> Path:
    """Write a controller file atomically."""
    p = Path(path)
    atomic_write_text(p, json.dumps(controller.to_json(), indent=2) + "\n")
    return p
