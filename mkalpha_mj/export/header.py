"""The C text of an exported controller: ``mkalpha_controller.h`` (paper §2 and §4).

The helpers reproduce the GP semantics (docs/design.md "GP semantics",
:mod:`mkalpha_mj.controllers.gp`) exactly on a 16-bit ``int`` (AVR) and on
a 32-bit ``int`` (host) without undefined or implementation-defined
behaviour: every step is done on ``unsigned`` values and its low 16 bits are
read back as int16 by ``mkalpha_i16`` (two's complement, no signed overflow,
no narrowing of out-of-range values); negation is ``0u - x``; shift counts are
masked to 0..15; ``>>`` is an arithmetic shift built from unsigned shifts;
relational operators give 1 or 0.

The C text is in ``mkalpha_mj/export/templates`` (package data): the header
(``mkalpha_controller.h.in``), the expression form (``mkalpha_expression.h.in``)
and the helpers (``mkalpha_int16_helpers.h``); :func:`render_header` fills in the
parts of a controller of the library's one model
(:class:`~mkalpha_mj.controllers.files.Controller`), after
:func:`check_exportable` has checked it.

Text that reaches the header's comment (layout, the printed expression,
provenance as compact JSON, :func:`provenance_text`) is sanitised by
:func:`comment_safe`: printable ASCII only, no ``*/``, ``/*``, backslash or
trigraph, so no input can end the comment early.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from importlib import resources
from string import Template

from mkalpha_mj import __version__
from mkalpha_mj.controllers import gp
from mkalpha_mj.controllers.files import KINDS, Controller
from mkalpha_mj.controllers.table import validate_table
from mkalpha_mj.world.layout import SensorLayout

__all__ = [
    "C_HELPERS",
    "HEADER_NAME",
    "MAX_C_SENSORS",
    "c_statements",
    "check_exportable",
    "comment_safe",
    "provenance_text",
    "render_header",
]

HEADER_NAME = "mkalpha_controller.h"
"""The file that :func:`mkalpha_mj.export.controller.write_header` writes into its directory."""

MAX_C_SENSORS = 8
"""``mkalpha_decide`` takes the percepts as ``uint8_t``: at most 8 sensors."""

_COMMENT_WIDTH = 76
_MAX_PROVENANCE_CHARS = 2000


def _template(name: str) -> str:
    """A file of ``mkalpha_mj/export/templates`` (package data), as text."""
    return (resources.files("mkalpha_mj.export") / "templates" / name).read_text(encoding="ascii")


C_HELPERS = _template("mkalpha_int16_helpers.h")
"""The int16-safe C helpers, one per GP operator (names ``mkalpha_<op>``;
``templates/mkalpha_int16_helpers.h``)."""

_C_FUNCTION: dict[str, str] = {
    "NEG": "mkalpha_neg",
    "NOT": "mkalpha_not",
    "ADD": "mkalpha_add",
    "SUB": "mkalpha_sub",
    "MUL": "mkalpha_mul",
    "AND": "mkalpha_and",
    "OR": "mkalpha_or",
    "XOR": "mkalpha_xor",
    "SHL": "mkalpha_shl",
    "SHR": "mkalpha_shr",
    "LT": "mkalpha_lt",
    "GT": "mkalpha_gt",
    "EQ": "mkalpha_eq",
    "LTE": "mkalpha_lte",
    "GTE": "mkalpha_gte",
    "NEQ": "mkalpha_neq",
}


def _c_constant(value: int) -> str:
    """A C literal of an int16 constant that means the same on 16- and 32-bit int."""
    if type(value) is not int or not gp.INT16_MIN <= value <= gp.INT16_MAX:
        raise ValueError(f"constant {value!r} is outside int16")
    if value == gp.INT16_MIN:
        return "(-32767-1)"
    return f"({value})" if value < 0 else str(value)


def c_statements(tree: gp.Tree, percepts: str = "percepts") -> tuple[list[str], str]:
    """Straight-line C for a GP tree, built from its prefix nodes (never from text).

    A loop over ``tree.nodes`` read right to left (no recursion, so any depth
    works): each leaf becomes an operand, each operator one statement
    ``const int16_t nI = mkalpha_<op>(...);`` over the int16-safe helpers,
    where I is the operator's index in ``tree.nodes`` (``n0`` is the root).

    Args:
        tree: The equation tree.
        percepts: The C name of the ``uint8_t`` percept variable.

    Returns:
        The statements and the C operand that holds the tree's value.

    Raises:
        ValueError: On an operator with no C helper or a constant outside int16.
    """
    lines: list[str] = []
    stack: list[str] = []
    nodes = tree.nodes
    for index in range(len(nodes) - 1, -1, -1):
        op, value = nodes[index]
        if op == gp.INPUT:
            if type(value) is not int or not 0 <= value < MAX_C_SENSORS:
                raise ValueError(f"input index {value!r} is outside 0..{MAX_C_SENSORS - 1}")
            stack.append(f"mkalpha_in({percepts}, {value}u)")
        elif op == gp.CONST:
            stack.append(_c_constant(value))  # type: ignore[arg-type]
        else:
            fn = _C_FUNCTION.get(op)
            if fn is None:
                raise ValueError(f"operator {op!r} has no C helper")
            arity = gp.OPS[op].arity
            args = [stack.pop() for _ in range(arity)]  # first popped = left operand
            name = f"n{index}"  # named after its node: n0 is the root
            lines.append(f"const int16_t {name} = {fn}({', '.join(args)});")
            stack.append(name)
    if len(stack) != 1:
        raise ValueError(f"tree nodes form {len(stack)} trees, not one")
    return lines, stack[0]


def comment_safe(text: str, limit: int | None = None) -> str:
    """``text`` made harmless inside a C block comment.

    Only printable ASCII survives; any other character, and the backslash,
    becomes ``<U+XXXX>``. ``*/`` and ``/*`` are split by a space, and ``??``
    (a trigraph start) by ``<U+003F>``, repeatedly until none is left. So the
    result never ends the comment, never starts a nested one, never splices
    lines and holds no newline.

    Args:
        text: Any text (provenance, a printed expression, a layout).
        limit: Cut the result to about this many characters (``None``: no cut).
    """
    out = []
    for ch in str(text):
        code = ord(ch)
        out.append(ch if 0x20 <= code < 0x7F and ch != "\\" else f"<U+{code:04X}>")
    safe = "".join(out)
    while "*/" in safe or "/*" in safe or "??" in safe:
        safe = safe.replace("*/", "* /").replace("/*", "/ *").replace("??", "?<U+003F>")
    if limit is not None and len(safe) > limit:
        safe = safe[:limit] + " ...(cut)"
    return safe


def _comment_lines(label: str, text: str, limit: int | None = None) -> list[str]:
    """A labelled, sanitised paragraph wrapped to the comment width."""
    body = comment_safe(text, limit)
    first = f"{label}: "
    width = _COMMENT_WIDTH - 3
    lines: list[str] = []
    rest = body
    prefix = first
    while True:
        room = width - len(prefix)
        if len(rest) <= room:
            lines.append((prefix + rest).rstrip())
            break
        cut = rest.rfind(" ", 0, room + 1)
        if cut <= 0:
            cut = room
        lines.append((prefix + rest[:cut]).rstrip())
        rest = rest[cut:].lstrip(" ")
        prefix = "    "
    return [f" * {line}".rstrip() for line in lines]


def _layout_lines(layout: SensorLayout) -> list[str]:
    lines = _comment_lines(
        "Layout", f"{layout.spec} ({layout.n_sensors} sensors; sensor order = ascending slot)"
    )
    for k, angle in enumerate(layout.angles_deg):
        slot = f"slot {layout.slots[k]}, " if layout.slots is not None else ""
        lines.append(f" *   bit {k} = sensor {k}: {slot}{angle:g} deg")
    return lines


def _table_lines(table: Sequence[int]) -> list[str]:
    lines = [" * Table (percept: command):"]
    row: list[str] = []
    for p, cmd in enumerate(table):
        row.append(f"{p}:{cmd}")
        if len(row) == 8:
            lines.append(" *   " + " ".join(row))
            row = []
    if row:
        lines.append(" *   " + " ".join(row))
    return lines


_HEADER = Template(_template("mkalpha_controller.h.in"))
"""The header (``templates/mkalpha_controller.h.in``); :func:`render_header` fills it."""
_EXPRESSION = Template(_template("mkalpha_expression.h.in"))
"""The expression form of a GP tree (``templates/mkalpha_expression.h.in``)."""


def _c_table_rows(table: Sequence[int]) -> list[str]:
    items = [str(int(c)) for c in table]
    return ["    " + ", ".join(items[i : i + 16]) + "," for i in range(0, len(items), 16)]


def check_exportable(controller: Controller) -> None:
    """Check that a controller can become a header (paper §4: the table the robot runs).

    Its kind is one of the controller file's, its layout has at most
    :data:`MAX_C_SENSORS` sensors, its table has 2**N commands 0..3, it has a
    tree exactly when it is of kind ``gp``, and the tree's own table is the table.

    Raises:
        ValueError: One line naming the first problem.
    """
    if controller.kind not in KINDS:
        raise ValueError(f"unknown controller kind {controller.kind!r} (expected one of {KINDS})")
    n = controller.layout.n_sensors
    if n > MAX_C_SENSORS:
        raise ValueError(f"layout has {n} sensors; the C export takes at most {MAX_C_SENSORS} (uint8_t)")
    validate_table(controller.table, n)
    if (controller.tree is None) != (controller.kind != "gp"):
        raise ValueError("a tree is given exactly for kind 'gp'")
    if controller.tree is not None and gp.table(controller.tree, n) != tuple(controller.table):
        raise ValueError("the table disagrees with the tree's own table")


def provenance_text(controller: Controller) -> str:
    """The controller's provenance as the header's comment gives it: compact, sorted JSON."""
    return json.dumps(
        dict(controller.provenance),
        sort_keys=True,
        ensure_ascii=True,
        separators=(", ", ": "),
        default=str,
    )


def render_header(ctl: Controller) -> str:
    """The text of ``mkalpha_controller.h`` for a controller (paper §2, §4).

    The header is plain C99 (and valid C++ for the Arduino sketch), needs
    only ``<stdint.h>`` (and ``<avr/pgmspace.h>`` on AVR), and defines:

    * ``MKALPHA_N_SENSORS``, ``MKALPHA_N_PERCEPTS``, ``MKALPHA_HAS_EXPRESSION``;
    * ``<name>_table``: the 2**N commands (``PROGMEM`` on AVR);
    * ``<name>_from_table(p)`` and, for GP trees, ``<name>_value(p)`` (the
      int16 value) and ``<name>_from_expression(p)``;
    * ``<name>(p)``: one of the two forms, the expression when
      ``MKALPHA_USE_EXPRESSION`` is defined.

    ``<name>`` is ``MKALPHA_DECIDE``, ``mkalpha_decide`` unless defined before
    the include. To put several controllers into one program, define a
    different ``MKALPHA_DECIDE`` and ``#undef MKALPHA_CONTROLLER_H`` before
    each include (the helpers have their own guard).

    The text is ``templates/mkalpha_controller.h.in`` with the comment, the table rows
    and, for GP trees, ``templates/mkalpha_expression.h.in`` filled in.

    Raises:
        ValueError: If :func:`check_exportable` rejects the controller.
    """
    check_exportable(ctl)
    n = ctl.layout.n_sensors
    size = 1 << n
    expr_text = gp.to_text(ctl.tree) if ctl.tree is not None else None
    description = _layout_lines(ctl.layout)
    description.append(f" * Kind: {ctl.kind}")
    if expr_text is not None:
        description += _comment_lines("Expression", expr_text)
    description += _table_lines(ctl.table)
    description += _comment_lines("Provenance", provenance_text(ctl), _MAX_PROVENANCE_CHARS)
    if ctl.scene:  # made off the default robot or task: the firmware's builder must know
        from mkalpha_mj.controllers.scene import scene_text

        scene = scene_text(ctl.scene)
        description += _comment_lines("Scene (off the defaults)", scene, _MAX_PROVENANCE_CHARS)
    expression = ""
    choice = f'#error "MKALPHA_USE_EXPRESSION: this controller (kind {ctl.kind}) has only the table"'
    if ctl.tree is not None:
        statements, result = c_statements(ctl.tree)
        uses_input = any("percepts" in line for line in [*statements, result])
        body = [*([] if uses_input else ["(void)percepts;"]), *statements, f"return {result};"]
        expression = _EXPRESSION.substitute(
            helpers=C_HELPERS, statements="\n".join(f"    {line}" for line in body)
        )
        choice = "    return MKALPHA_CAT(MKALPHA_DECIDE, _from_expression)(percepts);"
    return _HEADER.substitute(
        header_name=HEADER_NAME,
        version=__version__,
        n_sensors=n,
        n_percepts=size,
        percept_mask=size - 1,
        forms="has it" if expr_text is not None else f"kind {ctl.kind}, table only",
        description="\n".join(description),
        has_expression=1 if expr_text is not None else 0,
        table_rows="\n".join(_c_table_rows(ctl.table)),
        expression=expression,
        expression_choice=choice,
    )
