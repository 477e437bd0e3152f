"""C code from a controller, for the MKalpha's ATmega328P (paper §2 and §4).

The paper puts on the robot "the set of motor control decisions for all
possible sensor trigger sequences" (§4): with N digital sensors, a table of
2**N commands. :func:`write_header` turns any controller (a GP tree, a plain
table or a controller file of kind ``gp``, ``nn`` or ``table``) into a
self-contained C99 header ``mkalpha_controller.h`` that provides::

    uint8_t mkalpha_decide(uint8_t percepts);   /* bit k = sensor k; 0..3 */

in two forms, chosen when the header is compiled:

* the table (default): 2**N bytes, in flash (``PROGMEM``, ``pgm_read_byte``)
  on AVR and plain ``static const`` memory elsewhere;
* the expression (``#define MKALPHA_USE_EXPRESSION``, GP trees only): the
  equation tree as straight-line C over int16-safe helpers, one statement per
  operator, generated from ``Tree.nodes`` (never from the user's text).

This module holds the exportable controller (:class:`CController`, from any
controller kind) and the file output; the C text, its int16-safe helpers and
the comment sanitising are :mod:`mkalpha_mj.c_header`'s, the host loader for
firmware-in-the-loop :mod:`mkalpha_mj.c_host`'s. Files are written atomically
(a temporary file renamed into place): on any error nothing is written.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mkalpha_mj.c_header import HEADER_NAME, MAX_C_SENSORS, render_header
from mkalpha_mj.controllers import files, gp
from mkalpha_mj.controllers.table import validate_table
from mkalpha_mj.layout import PAPER_GENOME, SensorLayout, parse_layout
from mkalpha_mj.safe_io import atomic_write_text

__all__ = [
    "KINDS",
    "CController",
    "controller_from_file",
    "controller_from_mapping",
    "export_c",
    "from_controller",
    "from_expression",
    "from_table",
    "from_tree",
    "write_header",
]

KINDS: tuple[str, ...] = tuple(files.KINDS)
"""Controller-file kinds (DESIGN.md "Controller file"): all export as a table."""


# ----------------------------------------------------------------------- model
@dataclass(frozen=True)
class CController:
    """A controller ready for C export (paper §4: the table the robot runs).

    Attributes:
        kind: ``"gp"``, ``"nn"`` or ``"table"``.
        layout: The sensor layout; its order gives bit k of a percept number.
        table: The command (0..3) for each percept ``0 .. 2**n_sensors - 1``.
        tree: The GP tree for kind ``gp`` (the expression form), else ``None``.
        provenance: Free text saying where the controller came from; it is
            sanitised before it reaches the header.
    """

    kind: str
    layout: SensorLayout
    table: tuple[int, ...]
    tree: gp.Tree | None = None
    provenance: str = ""

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"unknown controller kind {self.kind!r} (expected one of {KINDS})")
        n = self.layout.n_sensors
        if n > MAX_C_SENSORS:
            raise ValueError(f"layout has {n} sensors; the C export takes at most {MAX_C_SENSORS} (uint8_t)")
        object.__setattr__(self, "table", validate_table(self.table, n))
        if (self.tree is None) != (self.kind != "gp"):
            raise ValueError("a tree is given exactly for kind 'gp'")
        if self.tree is not None and gp.table(self.tree, n) != tuple(self.table):
            raise ValueError("the table disagrees with the tree's own table")

    @property
    def n_sensors(self) -> int:
        """Number of sensors N (the table has 2**N entries)."""
        return self.layout.n_sensors


def _layout(layout: str | SensorLayout | None) -> SensorLayout:
    return parse_layout(PAPER_GENOME if layout is None else layout)


def from_tree(tree: gp.Tree, layout: str | SensorLayout | None = None, provenance: str = "") -> CController:
    """A GP tree (paper §4) as an exportable controller; its table comes from :func:`gp.table`."""
    lay = _layout(layout)
    return CController("gp", lay, gp.table(tree, lay.n_sensors), tree, provenance)


def from_expression(text: str, layout: str | SensorLayout | None = None, provenance: str = "") -> CController:
    """Parse an expression in the paper's notation (Table 2) and wrap it for export.

    Raises:
        ValueError: One line, if the expression does not parse for the layout's sensors.
    """
    lay = _layout(layout)
    tree = gp.parse(text, lay.n_sensors)
    return from_tree(tree, lay, provenance)


def from_table(
    table: Sequence[int],
    layout: str | SensorLayout | None = None,
    provenance: str = "",
    kind: str = "table",
) -> CController:
    """A 2**N-entry decision table (any kind exports as one) wrapped for export."""
    lay = _layout(layout)
    return CController(kind, lay, validate_table(table, lay.n_sensors), None, provenance)


def from_controller(controller: files.Controller) -> CController:
    """A validated controller (:class:`mkalpha_mj.controllers.files.Controller`) for export.

    Kinds ``nn`` and ``table`` export their table; ``gp`` its table and tree.
    The provenance object becomes compact JSON text for the header's comment.
    """
    provenance = json.dumps(
        dict(controller.provenance),
        sort_keys=True,
        ensure_ascii=True,
        separators=(", ", ": "),
        default=str,
    )
    return CController(
        controller.kind, controller.layout, tuple(controller.table), controller.tree, provenance
    )


def controller_from_mapping(data: Any, source: str = "controller") -> CController:
    """Validate a controller-file object (DESIGN.md "Controller file") and wrap it.

    Validation is :func:`mkalpha_mj.controllers.files.controller_from_json`'s:
    ``kind`` ``gp`` (``expr``), ``nn`` (``weights``, ``hidden``) or ``table``
    (``table``), a ``layout`` that :func:`parse_layout` reads, an optional
    ``table`` that must equal the compiled one, ``provenance`` an object.

    Raises:
        ValueError: One line naming ``source`` and the bad field.
    """
    return from_controller(files.controller_from_json(data, source))


def controller_from_file(path: str | os.PathLike[str]) -> CController:
    """Read and validate a controller file (JSON; DESIGN.md "Controller file").

    Raises:
        ValueError: One line, for a missing or non-JSON file, an unknown kind, a
            bad layout, expression, weights or table.
    """
    return from_controller(files.load_controller(path))


# --------------------------------------------------------------------- output
def write_header(ctl: CController, out_dir: str | os.PathLike[str]) -> Path:
    """Write ``out_dir/mkalpha_controller.h`` atomically and return its path.

    The text is rendered first, then written to a temporary file in
    ``out_dir`` and renamed over the target, so an error leaves nothing
    behind (and an old header intact).
    """
    text = render_header(ctl)
    directory = Path(out_dir)
    directory.mkdir(parents=True, exist_ok=True)
    target = directory / HEADER_NAME
    atomic_write_text(target, text, encoding="ascii")
    return target


def export_c(
    controller: gp.Tree | Sequence[int] | Mapping[str, Any] | files.Controller | CController,
    out_dir: str | os.PathLike[str],
    *,
    layout: str | SensorLayout | None = None,
    provenance: str = "",
) -> Path:
    """Export any controller as ``out_dir/mkalpha_controller.h`` (paper §4).

    Args:
        controller: A GP :class:`~mkalpha_mj.controllers.gp.Tree`, a 2**N
            table, a controller-file object (``kind`` ``gp``/``nn``/``table``),
            a loaded :class:`~mkalpha_mj.controllers.files.Controller` or a
            ready :class:`CController`.
        out_dir: The directory to write into (created if missing).
        layout: The layout for a tree or a table (default the paper's genome
            ``101000010000010``); a controller file names its own.
        provenance: Where a tree or table came from (a file carries its own).

    Returns:
        The header's path.

    Raises:
        ValueError: On an invalid controller; nothing is written then.
    """
    if isinstance(controller, CController):
        ctl = controller
    elif isinstance(controller, files.Controller):
        ctl = from_controller(controller)
    elif isinstance(controller, gp.Tree):
        ctl = from_tree(controller, layout, provenance)
    elif isinstance(controller, Mapping):
        ctl = controller_from_mapping(controller)
    else:
        ctl = from_table(controller, layout, provenance)
    return write_header(ctl, out_dir)
