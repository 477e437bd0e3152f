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

The helpers reproduce the GP semantics (DESIGN.md "GP semantics",
:mod:`mkalpha_mj.controllers.gp`) exactly on a 16-bit ``int`` (AVR) and on
a 32-bit ``int`` (host) without undefined or implementation-defined
behaviour: every step is done on ``unsigned`` values and its low 16 bits are
read back as int16 by ``mkalpha_i16`` (two's complement, no signed overflow,
no narrowing of out-of-range values); negation is ``0u - x``; shift counts are
masked to 0..15; ``>>`` is an arithmetic shift built from unsigned shifts;
relational operators give 1 or 0.

The C text is in ``mkalpha_mj/templates`` (package data): the header
(``mkalpha_controller.h.in``), the expression form (``mkalpha_expression.h.in``)
and the helpers (``mkalpha_int16_helpers.h``); :func:`render_header` fills in the
controller's parts.

Text that reaches the header's comment (layout, the printed expression,
provenance) is sanitised by :func:`comment_safe`: printable ASCII only, no
``*/``, ``/*``, backslash or trigraph, so no input can end the comment early.
Files are written atomically (a temporary file renamed into place): on any
error nothing is written.

:func:`load_host_controller` compiles a header with the host's ``gcc`` and
loads it through :mod:`ctypes`, so the simulator can drive the robot with the
firmware's own C code.
"""

from __future__ import annotations

import ctypes
import json
import os
import shutil
import subprocess
import tempfile
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from string import Template
from typing import Any

from mkalpha_mj import __version__
from mkalpha_mj.controllers import files, gp
from mkalpha_mj.controllers.table import validate_table
from mkalpha_mj.layout import PAPER_GENOME, SensorLayout, parse_layout
from mkalpha_mj.safe_io import atomic_write_text

__all__ = [
    "C_HELPERS",
    "HEADER_NAME",
    "KINDS",
    "MAX_C_SENSORS",
    "CController",
    "c_statements",
    "comment_safe",
    "controller_from_file",
    "controller_from_mapping",
    "export_c",
    "from_controller",
    "from_expression",
    "from_table",
    "from_tree",
    "load_host_controller",
    "render_header",
    "write_header",
]

HEADER_NAME = "mkalpha_controller.h"
"""The file that :func:`write_header` writes into its directory."""

KINDS: tuple[str, ...] = tuple(files.KINDS)
"""Controller-file kinds (DESIGN.md "Controller file"): all export as a table."""

MAX_C_SENSORS = 8
"""``mkalpha_decide`` takes the percepts as ``uint8_t``: at most 8 sensors."""

_COMMENT_WIDTH = 76
_MAX_PROVENANCE_CHARS = 2000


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


# -------------------------------------------------------------------- C text
def _template(name: str) -> str:
    """A file of ``mkalpha_mj/templates`` (package data), as text."""
    return (resources.files("mkalpha_mj") / "templates" / name).read_text(encoding="ascii")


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


def render_header(ctl: CController) -> str:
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
    """
    n = ctl.n_sensors
    size = 1 << n
    expr_text = gp.to_text(ctl.tree) if ctl.tree is not None else None
    description = _layout_lines(ctl.layout)
    description.append(f" * Kind: {ctl.kind}")
    if expr_text is not None:
        description += _comment_lines("Expression", expr_text)
    description += _table_lines(ctl.table)
    description += _comment_lines("Provenance", ctl.provenance or "not given", _MAX_PROVENANCE_CHARS)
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


# ----------------------------------------------------------------------- host
def load_host_controller(
    header_path: str | os.PathLike[str],
    *,
    expression: bool = False,
    sanitize: bool = False,
    compiler: str | None = None,
) -> Callable[[int], int]:
    """Compile a generated header with the host C compiler and load it (ctypes).

    This lets the simulator drive the robot with the firmware's own C code
    (issue 8, "firmware in the loop").

    Args:
        header_path: A ``mkalpha_controller.h`` written by :func:`write_header`.
        expression: Build the expression form (``MKALPHA_USE_EXPRESSION``)
            instead of the table.
        sanitize: Build with UBSan (``-fsanitize=undefined
            -fno-sanitize-recover=all``): undefined behaviour aborts the process.
        compiler: The C compiler (default ``$CC`` or ``gcc``).

    Returns:
        ``decide(percepts) -> command`` for percepts ``0 .. 2**N - 1``.

    Raises:
        ValueError: If the header is missing or does not compile.
    """
    src = Path(header_path)
    try:
        header = src.read_bytes()
    except OSError as exc:
        raise ValueError(f"cannot read header {src}: {exc}") from None
    cc = compiler or os.environ.get("CC") or "gcc"
    if shutil.which(cc) is None:
        raise ValueError(f"C compiler {cc!r} not found (install gcc)")
    with tempfile.TemporaryDirectory(prefix="mkalpha_host_") as tmp:
        work = Path(tmp)
        (work / HEADER_NAME).write_bytes(header)
        (work / "host.c").write_text(
            f'#include "{HEADER_NAME}"\n'
            "uint8_t mkalpha_host_decide(uint8_t p);\n"
            "uint8_t mkalpha_host_decide(uint8_t p) { return mkalpha_decide(p); }\n"
            "unsigned mkalpha_host_n_sensors(void);\n"
            "unsigned mkalpha_host_n_sensors(void) { return MKALPHA_N_SENSORS; }\n",
            encoding="ascii",
        )
        lib = work / "libmkalpha_controller.so"
        cmd = [cc, "-std=c99", "-O2", "-shared", "-fPIC", "-Wall", "-Wextra", "-Werror"]
        if expression:
            cmd.append("-DMKALPHA_USE_EXPRESSION")
        if sanitize:
            cmd += ["-fsanitize=undefined", "-fno-sanitize-recover=all"]
        cmd += ["-o", str(lib), str(work / "host.c")]
        done = subprocess.run(cmd, capture_output=True, text=True, check=False)
        if done.returncode != 0:
            first = (done.stderr.strip().splitlines() or ["no output"])[0]
            raise ValueError(f"header {src} does not compile: {first}")
        dll = ctypes.CDLL(str(lib))  # mapped now; the file may go with the directory
    decide_c = dll.mkalpha_host_decide
    decide_c.argtypes = [ctypes.c_uint8]
    decide_c.restype = ctypes.c_uint8
    count = dll.mkalpha_host_n_sensors
    count.argtypes = []
    count.restype = ctypes.c_uint
    n_percepts = 1 << int(count())

    def decide(percepts: int) -> int:
        """The C controller's command for one percept number."""
        p = int(percepts)
        if not 0 <= p < n_percepts:
            raise ValueError(f"percept {percepts!r} is outside 0..{n_percepts - 1}")
        return int(decide_c(p))

    decide.library = dll  # type: ignore[attr-defined]  # keeps the library loaded
    return decide
