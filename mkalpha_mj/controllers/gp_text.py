"""Text form of GP equation trees: parse and print (paper §4, Table 2; docs/design.md "GP text form").

Grammar: ``[k]`` is input k, a decimal literal 0..32767 is a constant, binary
operators ``+ - * & | ^ << >> < > == <= >= !=``, prefix unary ``-`` and ``~``,
and parentheses. The Unicode asterisk ``∗`` (U+2217, as in the paper's text)
and minus sign ``−`` (U+2212) are read as ``*`` and ``-``.

Precedence is C's, so the exported C expression means the same thing
(highest first; binary operators are left-associative)::

    unary - ~           (prefix, right to left)
    *
    + -
    << >>
    < > <= >=
    == !=
    &
    ^
    |

Printing uses the paper's style: every binary operation in parentheses,
``(a + b)``; a unary operator's operand is parenthesised when it is itself
unary (``-(~[0])``, never ``--``, which C reads as decrement). So
``parse(to_text(t)) == t`` for every tree.

Both directions are loops over token and node lists (no recursion), so a
10,000-level expression gets a clean ``ValueError``, never a ``RecursionError``.
"""

from __future__ import annotations

from typing import NamedTuple

from mkalpha_mj.controllers.gp_tree import CONST, CONST_MAX, INPUT, OPS, Node, Tree
from mkalpha_mj.util.safe_io import short

__all__ = ["DEFAULT_MAX_FUNCTION_NODES", "PRECEDENCE", "parse", "to_text"]

DEFAULT_MAX_FUNCTION_NODES = 200
"""Table 3: "Limits: 200 Function Nodes"."""

PRECEDENCE: dict[str, int] = {
    "NEG": 11, "NOT": 11,
    "MUL": 10,
    "ADD": 9, "SUB": 9,
    "SHL": 8, "SHR": 8,
    "LT": 7, "GT": 7, "LTE": 7, "GTE": 7,
    "EQ": 6, "NEQ": 6,
    "AND": 5,
    "XOR": 4,
    "OR": 3,
}  # fmt: skip
"""Binding strength of each operator (C's order; larger binds tighter)."""

_BINARY_BY_SYMBOL = {s.symbol: s.name for s in OPS.values() if s.arity == 2}
_UNARY_BY_SYMBOL = {"-": "NEG", "~": "NOT"}
_SYMBOL = {s.name: s.symbol for s in OPS.values()}
_TWO_CHAR = frozenset(("<<", ">>", "<=", ">=", "==", "!="))
_ONE_CHAR = frozenset("+-*&|^<>~")
_ALIASES = {"\u2217": "*", "\u2212": "-"}


class _Token(NamedTuple):
    kind: str  # "leaf", "op", "(" or ")"
    text: str
    column: int  # 1-based
    node: Node | None = None


def _tokenize(text: str, n_sensors: int) -> list[_Token]:
    tokens: list[_Token] = []
    i, n = 0, len(text)
    while i < n:
        ch = _ALIASES.get(text[i], text[i])
        col = i + 1
        if ch.isspace():
            i += 1
        elif ch in "()":
            tokens.append(_Token(ch, ch, col))
            i += 1
        elif ch == "[":
            close = text.find("]", i + 1)
            if close < 0:
                raise ValueError(f"'[' at column {col} is never closed by ']'")
            inner = text[i + 1 : close].strip()
            if not (inner.isascii() and inner.isdigit()) or len(inner) > 6:
                raise ValueError(f"bad input index {short(text[i : close + 1])} at column {col}")
            k = int(inner)
            if k >= n_sensors:
                raise ValueError(
                    f"input index [{k}] at column {col} is at or beyond the sensor count "
                    f"{n_sensors} (valid indexes 0..{n_sensors - 1})"
                )
            tokens.append(_Token("leaf", text[i : close + 1], col, Node(INPUT, k)))
            i = close + 1
        elif ch.isascii() and ch.isdigit():
            j = i
            while j < n and text[j].isascii() and text[j].isdigit():
                j += 1
            if j - i > 6 or int(text[i:j]) > CONST_MAX:  # long digit strings are not parsed at all
                raise ValueError(f"constant {short(text[i:j])} at column {col} is outside 0..{CONST_MAX}")
            value = int(text[i:j])
            tokens.append(_Token("leaf", text[i:j], col, Node(CONST, value)))
            i = j
        elif text[i : i + 2] in _TWO_CHAR:
            tokens.append(_Token("op", text[i : i + 2], col))
            i += 2
        elif ch in _ONE_CHAR:
            tokens.append(_Token("op", ch, col))
            i += 1
        else:
            raise ValueError(f"unknown operator {text[i]!r} at column {col}")
    return tokens


def parse(text: str, n_sensors: int = 4, *, max_function_nodes: int = DEFAULT_MAX_FUNCTION_NODES) -> Tree:
    """Read an equation in the paper's notation (§4, Table 2) into a :class:`Tree`.

    Args:
        text: For example ``"((([1] + [2]) * [0]) & [1])"``.
        n_sensors: Number of inputs; ``[k]`` needs ``k < n_sensors``.
        max_function_nodes: Most operators allowed (Table 3: 200).

    Returns:
        The tree.

    Raises:
        ValueError: One line naming the problem: empty expression, unknown
            operator, unbalanced parentheses, an index at or beyond
            ``n_sensors``, more than ``max_function_nodes`` operators, or any
            other syntax error (with its column).
    """
    if not isinstance(text, str):
        raise ValueError(f"expression must be a string, got {type(text).__name__}")
    if isinstance(n_sensors, bool) or not isinstance(n_sensors, int) or n_sensors < 1:
        raise ValueError(f"n_sensors must be a positive integer, got {n_sensors!r}")
    if not text.strip():
        raise ValueError("empty expression")
    tokens = _tokenize(text, n_sensors)
    n_ops = sum(1 for t in tokens if t.kind == "op")
    if n_ops > max_function_nodes:
        raise ValueError(
            f"expression has {n_ops} function nodes, more than the limit of {max_function_nodes}"
        )
    return Tree(_shunting_yard(tokens))


def _shunting_yard(tokens: list[_Token]) -> list[Node]:
    """Dijkstra's shunting-yard algorithm, building prefix node lists on the output stack."""
    out: list[list[Node]] = []
    stack: list[tuple[str, int]] = []  # operator name or "(", with its column

    def apply(name: str) -> None:
        if OPS[name].arity == 1:
            out.append([Node(name), *out.pop()])
        else:
            right = out.pop()
            out.append([Node(name), *out.pop(), *right])

    expect_operand = True
    for tok in tokens:
        if expect_operand:
            if tok.kind == "leaf":
                assert tok.node is not None
                out.append([tok.node])
                expect_operand = False
            elif tok.kind == "(":
                stack.append(("(", tok.column))
            elif tok.kind == "op" and tok.text in _UNARY_BY_SYMBOL:
                stack.append((_UNARY_BY_SYMBOL[tok.text], tok.column))
            else:
                raise ValueError(f"expected an operand at column {tok.column}, got {tok.text!r}")
        elif tok.kind == "op" and tok.text in _BINARY_BY_SYMBOL:
            name = _BINARY_BY_SYMBOL[tok.text]
            prec = PRECEDENCE[name]
            while stack and stack[-1][0] != "(" and PRECEDENCE[stack[-1][0]] >= prec:
                apply(stack.pop()[0])
            stack.append((name, tok.column))
            expect_operand = True
        elif tok.kind == ")":
            while stack and stack[-1][0] != "(":
                apply(stack.pop()[0])
            if not stack:
                raise ValueError(f"unbalanced parentheses: ')' at column {tok.column} has no matching '('")
            stack.pop()
        else:
            raise ValueError(f"expected a binary operator or ')' at column {tok.column}, got {tok.text!r}")
    if expect_operand:
        raise ValueError("expression ends where an operand is expected")
    while stack:
        name, column = stack.pop()
        if name == "(":
            raise ValueError(f"unbalanced parentheses: '(' at column {column} is never closed")
        apply(name)
    assert len(out) == 1
    return out[0]


def to_text(tree: Tree) -> str:
    """Print a tree in the paper's notation, fully parenthesised (§4, Table 2).

    ``parse(to_text(tree)) == tree`` for every tree.
    """
    stack: list[tuple[str, bool]] = []  # (text, is a unary expression)
    for op, value in reversed(tree.nodes):
        if op == INPUT:
            stack.append((f"[{value}]", False))
        elif op == CONST:
            stack.append((str(value), False))
        elif OPS[op].arity == 1:
            operand, unary = stack.pop()
            stack.append((_SYMBOL[op] + (f"({operand})" if unary else operand), True))
        else:
            left, _ = stack.pop()
            right, _ = stack.pop()
            stack.append((f"({left} {_SYMBOL[op]} {right})", False))
    return stack[0][0]
