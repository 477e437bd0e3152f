"""GP equation trees as flat prefix sequences, and their exact int16 semantics (paper §4, Table 3).

This is the core of :mod:`mkalpha_mj.controllers.gp` (import from there); the
op table with the exact semantics is in that module's docstring.

A tree is a tuple of :class:`Node` in prefix (pre-order) order, as in DEAP:
an operator is followed by its operands' subtrees, left to right. Slicing a
subtree is slicing a range of the tuple, and every walk below is a plain loop
over that tuple (no recursion, so depth is never limited by Python).
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

__all__ = [
    "BINARY_OPS",
    "CONST",
    "CONST_MAX",
    "FUNCTION_OPS",
    "INPUT",
    "INT16_MAX",
    "INT16_MIN",
    "MAX_TABLE_INPUTS",
    "OPS",
    "RELATIONAL_OPS",
    "UNARY_OPS",
    "Node",
    "OpSpec",
    "Tree",
    "command",
    "evaluate",
    "table",
    "table_array",
    "values",
    "wrap16",
]

INT16_MIN = -32768
INT16_MAX = 32767
CONST_MAX = INT16_MAX
"""Largest constant leaf: literals are non-negative (``-3`` is NEG applied to 3)."""
MAX_TABLE_INPUTS = 16
"""Most inputs a table covers (2**16 percepts); the robot has 4."""

INPUT = "INPUT"
CONST = "CONST"


class OpSpec(NamedTuple):
    """One node kind: its name, text symbol, arity and family (Table 3)."""

    name: str
    symbol: str
    arity: int
    family: str  # "leaf", "unary", "bitwise", "arithmetic" or "relational"


OPS: Mapping[str, OpSpec] = {
    spec.name: spec
    for spec in (
        OpSpec(INPUT, "[k]", 0, "leaf"),
        OpSpec(CONST, "c", 0, "leaf"),
        OpSpec("NEG", "-", 1, "unary"),
        OpSpec("NOT", "~", 1, "unary"),
        OpSpec("AND", "&", 2, "bitwise"),
        OpSpec("OR", "|", 2, "bitwise"),
        OpSpec("XOR", "^", 2, "bitwise"),
        OpSpec("SHL", "<<", 2, "bitwise"),
        OpSpec("SHR", ">>", 2, "bitwise"),
        OpSpec("ADD", "+", 2, "arithmetic"),
        OpSpec("SUB", "-", 2, "arithmetic"),
        OpSpec("MUL", "*", 2, "arithmetic"),
        OpSpec("LT", "<", 2, "relational"),
        OpSpec("GT", ">", 2, "relational"),
        OpSpec("EQ", "==", 2, "relational"),
        OpSpec("LTE", "<=", 2, "relational"),
        OpSpec("GTE", ">=", 2, "relational"),
        OpSpec("NEQ", "!=", 2, "relational"),
    )
}
UNARY_OPS: tuple[str, ...] = ("NEG", "NOT")
RELATIONAL_OPS: tuple[str, ...] = ("LT", "GT", "EQ", "LTE", "GTE", "NEQ")
BINARY_OPS: tuple[str, ...] = tuple(n for n, s in OPS.items() if s.arity == 2)
FUNCTION_OPS: tuple[str, ...] = UNARY_OPS + BINARY_OPS
_ARITY: dict[str, int] = {n: s.arity for n, s in OPS.items()}


class Node(NamedTuple):
    """One node of a prefix tree.

    Attributes:
        op: A name of :data:`OPS` (``"INPUT"``, ``"CONST"``, ``"ADD"``, ...).
        value: The input index k for ``INPUT``, the constant for ``CONST``
            (0..32767), ``None`` for operators.
    """

    op: str
    value: int | None = None


@dataclass(frozen=True, slots=True)
class Tree:
    """An immutable GP equation tree (paper §4, Table 2) in prefix order.

    Equality and hashing are by structure (the node tuple). Construction checks
    that the nodes form exactly one well-formed tree.

    Attributes:
        nodes: The nodes in prefix order.
        n_function_nodes: Operators in the tree (the paper's limit of 200
            counts these; Table 3).
        depth: Edges on the longest root-to-leaf path (a lone leaf has depth 0).
        inputs_used: The input indexes ``k`` that occur as ``[k]``.
    """

    nodes: tuple[Node, ...]
    n_function_nodes: int = field(init=False, compare=False, repr=False)
    depth: int = field(init=False, compare=False, repr=False)
    inputs_used: frozenset[int] = field(init=False, compare=False, repr=False)
    _ends: tuple[int, ...] = field(init=False, compare=False, repr=False)
    _hash: int = field(init=False, compare=False, repr=False)

    def __init__(self, nodes: Iterable[Node | tuple[str, int | None]]) -> None:
        object.__setattr__(self, "nodes", tuple(_as_node(n) for n in nodes))
        self.__post_init__()

    def __post_init__(self) -> None:
        nodes = self.nodes
        if not nodes:
            raise ValueError("empty tree: a tree needs at least one node")
        n = len(nodes)
        ends = [0] * n
        depths: list[int] = []  # stack of (subtree depth) for subtrees right of i
        end_stack: list[int] = []
        inputs: set[int] = set()
        n_func = 0
        for i in range(n - 1, -1, -1):
            op, value = nodes[i]
            arity = _ARITY.get(op)
            if arity is None:
                raise ValueError(f"unknown operator {op!r} at node {i}")
            if arity == 0:
                _check_leaf(op, value, i)
                if op == INPUT:
                    inputs.add(int(value))  # type: ignore[arg-type]
                ends[i] = i + 1
                end_stack.append(i + 1)
                depths.append(0)
                continue
            if value is not None:
                raise ValueError(f"operator {op} at node {i} must have value None, got {value!r}")
            if len(end_stack) < arity:
                raise ValueError(f"operator {op} at node {i} is missing operands")
            n_func += 1
            d = 0
            end = 0
            for _ in range(arity):
                end = end_stack.pop()
                d = max(d, depths.pop())
            ends[i] = end
            end_stack.append(end)
            depths.append(d + 1)
        if len(end_stack) != 1:
            raise ValueError(f"nodes form {len(end_stack)} trees, not one")
        object.__setattr__(self, "n_function_nodes", n_func)
        object.__setattr__(self, "depth", depths[0])
        object.__setattr__(self, "inputs_used", frozenset(inputs))
        object.__setattr__(self, "_ends", tuple(ends))
        object.__setattr__(self, "_hash", hash(nodes))

    def __hash__(self) -> int:
        return self._hash

    def __reduce__(self) -> tuple[type[Tree], tuple[tuple[Node, ...]]]:
        # rebuild from the nodes: string hashes differ between processes, so _hash must not travel
        return Tree, (self.nodes,)

    def __len__(self) -> int:
        return len(self.nodes)

    def span(self, i: int) -> tuple[int, int]:
        """The half-open range ``[i, end)`` of the subtree rooted at node ``i``."""
        if not 0 <= i < len(self.nodes):
            raise ValueError(f"node index {i} is outside the tree of {len(self.nodes)} nodes")
        return i, self._ends[i]

    def subtree(self, i: int) -> Tree:
        """The subtree rooted at node ``i``."""
        start, end = self.span(i)
        return Tree(self.nodes[start:end])

    def replace(self, i: int, subtree: Tree) -> Tree:
        """A new tree with the subtree at node ``i`` replaced by ``subtree`` (self unchanged)."""
        start, end = self.span(i)
        return Tree(self.nodes[:start] + subtree.nodes + self.nodes[end:])

    def subtree_function_nodes(self) -> tuple[int, ...]:
        """For each node, the number of operators in the subtree rooted there."""
        is_func = [1 if _ARITY[op] else 0 for op, _ in self.nodes]
        prefix = [0]
        for f in is_func:
            prefix.append(prefix[-1] + f)
        return tuple(prefix[e] - prefix[i] for i, e in enumerate(self._ends))


def _as_node(n: Node | tuple[str, int | None]) -> Node:
    if type(n) is Node and (n.value is None or type(n.value) is int):
        return n
    op, value = n
    if isinstance(value, np.integer):
        value = int(value)
    return Node(op, value)


def _check_leaf(op: str, value: int | None, i: int) -> None:
    if type(value) is not int:
        raise ValueError(f"{op} leaf at node {i} needs an integer value, got {value!r}")
    if op == INPUT and not 0 <= value < MAX_TABLE_INPUTS:
        raise ValueError(f"input index [{value}] at node {i} is outside 0..{MAX_TABLE_INPUTS - 1}")
    if op == CONST and not 0 <= value <= CONST_MAX:
        raise ValueError(f"constant {value} at node {i} is outside 0..{CONST_MAX}")


# ------------------------------------------------------------------ scalar semantics
def wrap16(x: int) -> int:
    """``x`` reduced to int16 by two's-complement wrap-around."""
    return ((x + 0x8000) & 0xFFFF) - 0x8000


_UNARY_SCALAR: dict[str, Callable[[int], int]] = {
    "NEG": lambda a: wrap16(-a),
    "NOT": lambda a: ~a,
}
# On Python ints in int16 range, & | ^ and >> already give the int16 two's-complement result.
_BINARY_SCALAR: dict[str, Callable[[int, int], int]] = {
    "AND": lambda a, b: a & b,
    "OR": lambda a, b: a | b,
    "XOR": lambda a, b: a ^ b,
    "SHL": lambda a, b: wrap16(a << (b & 15)),
    "SHR": lambda a, b: a >> (b & 15),
    "ADD": lambda a, b: wrap16(a + b),
    "SUB": lambda a, b: wrap16(a - b),
    "MUL": lambda a, b: wrap16(a * b),
    "LT": lambda a, b: int(a < b),
    "GT": lambda a, b: int(a > b),
    "EQ": lambda a, b: int(a == b),
    "LTE": lambda a, b: int(a <= b),
    "GTE": lambda a, b: int(a >= b),
    "NEQ": lambda a, b: int(a != b),
}


def evaluate(tree: Tree, inputs: Sequence[int]) -> int:
    """The int16 value of ``tree`` for one percept (paper §4; docs/design.md "GP semantics").

    Iterative (a stack over the prefix tuple read right to left), so any depth works.

    Args:
        tree: The equation tree.
        inputs: ``inputs[k]`` is the value of ``[k]`` (0 or 1 for percepts;
            any int16 value is accepted).

    Returns:
        The value in -32768..32767.

    Raises:
        ValueError: If the tree reads an input that ``inputs`` lacks, or an
            input is outside int16.
    """
    vals = [int(v) for v in inputs]
    for v in vals:
        if not INT16_MIN <= v <= INT16_MAX:
            raise ValueError(f"input value {v} is outside int16")
    if tree.inputs_used and max(tree.inputs_used) >= len(vals):
        raise ValueError(f"tree reads input [{max(tree.inputs_used)}] but only {len(vals)} inputs were given")
    stack: list[int] = []
    push, pop = stack.append, stack.pop
    for op, value in reversed(tree.nodes):
        if op == INPUT:
            push(vals[value])  # type: ignore[index]
        elif op == CONST:
            push(value)  # type: ignore[arg-type]
        elif op in _UNARY_SCALAR:
            push(_UNARY_SCALAR[op](pop()))
        else:
            a = pop()
            push(_BINARY_SCALAR[op](a, pop()))
    return stack[0]


def command(tree: Tree, inputs: Sequence[int]) -> int:
    """The motor command for one percept: ``evaluate(tree, inputs) & 3`` (paper §4).

    0 forward, 1 turn right, 2 turn left, 3 backward (docs/design.md "Percepts").
    """
    return evaluate(tree, inputs) & 3


# ------------------------------------------------------------ vectorised semantics
def _shl(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    # shift the bit pattern as uint16 (well defined), then read it back as int16
    s = np.bitwise_and(b, 15).view(np.uint16)
    return np.left_shift(a.view(np.uint16), s).view(np.int16)


def _shr(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.right_shift(a, np.bitwise_and(b, 15))  # arithmetic on signed int16


def _rel(fn: Callable[[np.ndarray, np.ndarray], np.ndarray]) -> Callable[..., np.ndarray]:
    return lambda a, b: fn(a, b).astype(np.int16)


_UNARY_VEC: dict[str, Callable[[np.ndarray], np.ndarray]] = {
    "NEG": np.negative,
    "NOT": np.invert,
}
_BINARY_VEC: dict[str, Callable[[np.ndarray, np.ndarray], np.ndarray]] = {
    "AND": np.bitwise_and,
    "OR": np.bitwise_or,
    "XOR": np.bitwise_xor,
    "SHL": _shl,
    "SHR": _shr,
    "ADD": np.add,
    "SUB": np.subtract,
    "MUL": np.multiply,
    "LT": _rel(np.less),
    "GT": _rel(np.greater),
    "EQ": _rel(np.equal),
    "LTE": _rel(np.less_equal),
    "GTE": _rel(np.greater_equal),
    "NEQ": _rel(np.not_equal),
}


def _check_sensors(n_sensors: int) -> None:
    if isinstance(n_sensors, bool) or not isinstance(n_sensors, (int, np.integer)):
        raise ValueError(f"n_sensors must be an integer, got {n_sensors!r}")
    if not 1 <= n_sensors <= MAX_TABLE_INPUTS:
        raise ValueError(f"n_sensors must be in 1..{MAX_TABLE_INPUTS}, got {n_sensors}")


@functools.lru_cache(maxsize=MAX_TABLE_INPUTS)
def _input_bits(n_sensors: int) -> tuple[np.ndarray, ...]:
    """Read-only int16 arrays: element p of array k is bit k of percept p."""
    p = np.arange(1 << n_sensors, dtype=np.int32)
    bits = []
    for k in range(n_sensors):
        a = ((p >> k) & 1).astype(np.int16)
        a.flags.writeable = False
        bits.append(a)
    return tuple(bits)


@functools.lru_cache(maxsize=1024)
def _const_array(value: int, size: int) -> np.ndarray:
    a = np.full(size, value, dtype=np.int16)
    a.flags.writeable = False
    return a


def values(tree: Tree, n_sensors: int) -> np.ndarray:
    """The int16 values of ``tree`` for every percept ``0 .. 2**n_sensors - 1`` at once.

    Input ``[k]`` of percept ``p`` is ``(p >> k) & 1`` (docs/design.md "Percepts").
    numpy int16 arithmetic wraps exactly like :func:`evaluate`; shifts go
    through uint16 so that ``SHL`` of negative values is well defined.

    Args:
        tree: The equation tree.
        n_sensors: Number of inputs N (1..16).

    Returns:
        A new int16 array of length ``2**n_sensors``.

    Raises:
        ValueError: If ``n_sensors`` is out of range or the tree reads ``[k]`` with k >= N.
    """
    _check_sensors(n_sensors)
    if tree.inputs_used and max(tree.inputs_used) >= n_sensors:
        raise ValueError(
            f"input index [{max(tree.inputs_used)}] is at or beyond the sensor count {n_sensors} "
            f"(valid indexes 0..{n_sensors - 1})"
        )
    bits = _input_bits(n_sensors)
    size = 1 << n_sensors
    stack: list[np.ndarray] = []
    push, pop = stack.append, stack.pop
    unary, binary = _UNARY_VEC, _BINARY_VEC
    for op, value in reversed(tree.nodes):
        if op == INPUT:
            push(bits[value])  # type: ignore[index]
        elif op == CONST:
            push(_const_array(value, size))
        elif op in unary:
            push(unary[op](pop()))
        else:
            a = pop()
            push(binary[op](a, pop()))
    out = stack[0]
    return out.copy() if not out.flags.writeable else out


def table_array(tree: Tree, n_sensors: int) -> np.ndarray:
    """The commands (``value & 3``) for all percepts: a uint8 array of length ``2**n_sensors``."""
    return np.bitwise_and(values(tree, n_sensors), 3).astype(np.uint8)


def table(tree: Tree, n_sensors: int) -> tuple[int, ...]:
    """The controller's decision table: the command for each percept 0 .. 2**n_sensors - 1.

    This is what the real robot runs (paper §4: "the set of motor control
    decisions for all possible sensor trigger sequences"). Vectorised over
    all percepts; equal to ``command(tree, bits(p))`` for every p.
    """
    return tuple(table_array(tree, n_sensors).tolist())
