"""GP equation-tree controllers (paper §4, Tables 2 and 3): the public API.

A controller is an integer equation over the percept bits ``[0] .. [N-1]``
whose value, masked to two bits, is the motor command (0 forward, 1 turn
right, 2 turn left, 3 backward). Trees are flat prefix tuples of
:class:`Node` (DEAP's representation, without ``eval``, global random state,
classes made at import or in-place changes).

Node set and exact semantics (the spec the C export must match). All values
are int16; ``wrap(x)`` is two's-complement wrap-around to -32768..32767,
applied after every operation; ``s = b & 15`` is the masked shift count taken
from b's two's-complement bits (so b = -1 shifts by 15, b = 16 by 0).

========  ======  =====  ==========  ============================================
op        text    arity  family      value
========  ======  =====  ==========  ============================================
INPUT     ``[k]``     0  leaf        percept bit k: ``(p >> k) & 1``
CONST     ``c``       0  leaf        the literal c, 0..32767 (``-3`` is NEG of 3)
NEG       ``-a``      1  unary       ``wrap(-a)``  (NEG -32768 = -32768)
NOT       ``~a``      1  unary       ``~a`` (bitwise complement, = -a - 1)
AND       ``&``       2  bitwise     ``a & b``
OR        ``|``       2  bitwise     ``a | b``
XOR       ``^``       2  bitwise     ``a ^ b``
SHL       ``<<``      2  bitwise     ``wrap(a << s)``: uint16 bits of a shifted left by s
SHR       ``>>``      2  bitwise     ``a >> s``, arithmetic (sign bit copied in)
ADD       ``+``       2  arithmetic  ``wrap(a + b)``
SUB       ``-``       2  arithmetic  ``wrap(a - b)``
MUL       ``*``       2  arithmetic  ``wrap(a * b)`` (low 16 bits of the product)
LT        ``<``       2  relational  1 if a < b else 0 (signed)
GT        ``>``       2  relational  1 if a > b else 0
EQ        ``==``      2  relational  1 if a == b else 0
LTE       ``<=``      2  relational  1 if a <= b else 0
GTE       ``>=``      2  relational  1 if a >= b else 0
NEQ       ``!=``      2  relational  1 if a != b else 0
========  ======  =====  ==========  ============================================

``a`` is the first (left) operand, ``b`` the second; in prefix order a node
is followed by a's subtree, then b's. The command is ``value & 3`` on the
two's-complement bits (value -1 gives 3).

Where things live (all re-exported here, import from this module):

* :mod:`~mkalpha_mj.controllers.gp_tree`: :class:`Node`, :class:`Tree`,
  :func:`evaluate`, :func:`command`, :func:`values`, :func:`table`;
* :mod:`~mkalpha_mj.controllers.gp_text`: :func:`parse`, :func:`to_text`,
  the precedence (C's) and the printing rules;
* :mod:`~mkalpha_mj.controllers.gp_config`: :class:`GPConfig` (Table 3);
* :mod:`~mkalpha_mj.controllers.gp_random`: :func:`random_tree`,
  :func:`initial_population` (80% complete, 20% partial);
* :mod:`~mkalpha_mj.controllers.gp_ops`: :func:`crossover`,
  :func:`point_mutation`, :func:`subtree_mutation`, :func:`breed` and the
  depth- and fitness-dependent probabilities.

Example::

    >>> t = parse("((([1] + [2]) * [0]) & [1])")
    >>> [n.op for n in t.nodes]
    ['AND', 'MUL', 'ADD', 'INPUT', 'INPUT', 'INPUT', 'INPUT']
    >>> "".join(map(str, table(t, 4)))
    '0001000000010000'
"""

from __future__ import annotations

from typing import Any

from mkalpha_mj.controllers.gp_config import GPConfig
from mkalpha_mj.controllers.gp_ops import (
    breed,
    crossover,
    crossover_probability,
    depth_factor,
    fitness_quantile,
    mutation_probability,
    point_mutation,
    subtree_mutation,
    subtree_mutation_probability,
)
from mkalpha_mj.controllers.gp_random import (
    initial_population,
    random_individual,
    random_subtree,
    random_tree,
)
from mkalpha_mj.controllers.gp_text import DEFAULT_MAX_FUNCTION_NODES, PRECEDENCE, parse, to_text
from mkalpha_mj.controllers.gp_tree import (
    BINARY_OPS,
    CONST,
    CONST_MAX,
    FUNCTION_OPS,
    INPUT,
    INT16_MAX,
    INT16_MIN,
    MAX_TABLE_INPUTS,
    OPS,
    RELATIONAL_OPS,
    UNARY_OPS,
    Node,
    OpSpec,
    Tree,
    command,
    evaluate,
    table,
    table_array,
    values,
    wrap16,
)

__all__ = [
    "BINARY_OPS",
    "CONST",
    "CONST_MAX",
    "DEFAULT_MAX_FUNCTION_NODES",
    "FUNCTION_OPS",
    "INPUT",
    "INT16_MAX",
    "INT16_MIN",
    "MAX_TABLE_INPUTS",
    "OPS",
    "PRECEDENCE",
    "RELATIONAL_OPS",
    "UNARY_OPS",
    "GPConfig",
    "Node",
    "OpSpec",
    "Tree",
    "breed",
    "command",
    "crossover",
    "crossover_probability",
    "decode",
    "depth_factor",
    "encode",
    "evaluate",
    "fitness_quantile",
    "initial_population",
    "mutation_probability",
    "parse",
    "point_mutation",
    "random_individual",
    "random_subtree",
    "random_tree",
    "subtree_mutation",
    "subtree_mutation_probability",
    "table",
    "table_array",
    "to_text",
    "values",
    "wrap16",
]


def encode(tree: Tree) -> str:
    """A JSON-ready form of a tree: its text form (the controller file's ``expr``)."""
    return to_text(tree)


def decode(data: Any, n_sensors: int = 4, *, max_function_nodes: int = DEFAULT_MAX_FUNCTION_NODES) -> Tree:
    """The inverse of :func:`encode`, validated like :func:`parse`.

    Raises:
        ValueError: If ``data`` is not a string or not a valid expression.
    """
    if not isinstance(data, str):
        raise ValueError(f"a GP tree is stored as an expression string, got {type(data).__name__}")
    return parse(data, n_sensors, max_function_nodes=max_function_nodes)
