"""Invariants of the GP equation trees (paper §4, Tables 2 and 3; docs/design.md "GP semantics",
"GP text form" and ``mkalpha gp table``)."""

from __future__ import annotations

import itertools
import json
import os
import pickle
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mkalpha_mj.cli import main
from mkalpha_mj.controllers.gp import (
    BINARY_OPS,
    CONST,
    INPUT,
    OPS,
    RELATIONAL_OPS,
    UNARY_OPS,
    GPConfig,
    Node,
    Tree,
    breed,
    command,
    crossover,
    crossover_probability,
    decode,
    encode,
    evaluate,
    fitness_quantile,
    initial_population,
    mutation_probability,
    parse,
    point_mutation,
    random_tree,
    subtree_mutation,
    subtree_mutation_probability,
    table,
    to_text,
    values,
)

COMPLETE = "((([1] + [3])^([2] | [0])) + (([0]^[1])^([0] + [1])))"
PARTIAL = "((([1] + [2]) \u2217 [0]) &[1])"  # the paper's text has a Unicode asterisk


# ------------------------------------------------------------------------ helpers
def c(v: int) -> list[Node]:
    """Prefix nodes of the int16 value v built from non-negative constants (~x = -x - 1)."""
    return [Node(CONST, v)] if v >= 0 else [Node("NOT"), Node(CONST, ~v)]


def op2(name: str, a: int, b: int) -> Tree:
    return Tree([Node(name), *c(a), *c(b)])


def bits(p: int, n: int) -> list[int]:
    return [(p >> k) & 1 for k in range(n)]


# ----------------------------------------------------------------- exact values
@pytest.mark.parametrize(
    ("name", "a", "b", "expected"),
    [
        ("ADD", 32767, 1, -32768),
        ("ADD", -32768, -1, 32767),
        ("SUB", -32768, 1, 32767),
        ("SUB", 0, -32768, -32768),
        ("MUL", 300, 300, 90000 - 65536),
        ("MUL", 256, 256, 0),
        ("MUL", 182, 182, 33124 - 65536),
        ("MUL", -32768, -1, -32768),
        ("MUL", -3, 7, -21),
        ("AND", -1, 5, 5),
        ("OR", -8, 3, -5),
        ("XOR", -1, 5, -6),
        ("SHL", 1, 14, 16384),
        ("SHL", 1, 15, -32768),
        ("SHL", 3, 15, -32768),
        ("SHL", -1, 15, -32768),
        ("SHL", 16384, 1, -32768),
        ("SHL", 1, 16, 1),  # count masked: 16 & 15 = 0
        ("SHL", 1, 17, 2),
        ("SHL", 1, -1, -32768),  # -1 & 15 = 15
        ("SHL", 5, -16, 5),  # -16 & 15 = 0
        ("SHL", -32768, 1, 0),
        ("SHR", -32768, 15, -1),  # arithmetic: the sign bit is copied in
        ("SHR", -32768, 16, -32768),
        ("SHR", -32768, 14, -2),
        ("SHR", 32767, 15, 0),
        ("SHR", -5, 1, -3),
        ("SHR", -1, 7, -1),
        ("SHR", 16, -1, 0),
        ("SHR", 16, -16, 16),
        ("SHR", 16, 2, 4),
        ("LT", -1, 0, 1),
        ("LT", 0, -1, 0),
        ("LT", -32768, 32767, 1),
        ("GT", 32767, -32768, 1),
        ("GT", 3, 3, 0),
        ("EQ", 3, 3, 1),
        ("EQ", -1, 65535 & 0x7FFF, 0),
        ("LTE", 3, 3, 1),
        ("LTE", 4, 3, 0),
        ("GTE", 3, 3, 1),
        ("GTE", -4, 3, 0),
        ("NEQ", 2, 3, 1),
        ("NEQ", -2, -2, 0),
    ],
)
def test_binary_operator_exact_int16_values(name: str, a: int, b: int, expected: int) -> None:
    """Each binary operator gives the exact int16 result of docs/design.md's "GP semantics" (wrap-around,
    shift count b & 15, arithmetic >>, relational 1/0), in the scalar and the vectorised path."""
    tree = op2(name, a, b)
    assert evaluate(tree, []) == expected
    assert values(tree, 1).tolist() == [expected, expected]


@pytest.mark.parametrize(
    ("nodes", "expected"),
    [
        ([Node("NEG"), *c(-32768)], -32768),
        ([Node("NEG"), *c(32767)], -32767),
        ([Node("NEG"), Node(CONST, 0)], 0),
        ([Node("NOT"), Node(CONST, 0)], -1),
        ([Node("NOT"), *c(-32768)], 32767),
        ([Node("NEG"), Node("NEG"), Node(CONST, 5)], 5),
    ],
)
def test_unary_operator_exact_values(nodes: list[Node], expected: int) -> None:
    """NEG wraps (NEG -32768 is -32768) and NOT is the bitwise complement."""
    assert evaluate(Tree(nodes), []) == expected
    assert values(Tree(nodes), 1).tolist() == [expected] * 2


@pytest.mark.parametrize(
    ("value", "cmd"), [(0, 0), (1, 1), (6, 2), (7, 3), (-1, 3), (-2, 2), (-4, 0), (-32768, 0), (32767, 3)]
)
def test_command_is_value_and_3(value: int, cmd: int) -> None:
    """The command is the low two bits of the two's-complement value."""
    tree = Tree(c(value))
    assert evaluate(tree, []) == value
    assert command(tree, []) == cmd
    assert table(tree, 1) == (cmd, cmd)


def test_hand_built_tree_with_inputs() -> None:
    """``(([0] * 300) * ([1] + 300))`` overflows only where both inputs are set, and ``[k]``
    reads ``inputs[k]``."""
    tree = Tree(
        [
            Node("MUL"),
            Node("MUL"),
            Node(INPUT, 0),
            Node(CONST, 300),
            Node("ADD"),
            Node(INPUT, 1),
            Node(CONST, 300),
        ]
    )
    assert [evaluate(tree, bits(p, 2)) for p in range(4)] == [0, 90000 - 65536, 0, 90300 - 65536]
    assert values(tree, 2).tolist() == [0, 90000 - 65536, 0, 90300 - 65536]
    assert tree.depth == 2 and tree.n_function_nodes == 3 and tree.inputs_used == {0, 1}


# ------------------------------------------------------------- the paper's trees
def test_paper_examples_parse_with_their_tables() -> None:
    """Table 2's complete tree uses all four inputs, the partial one three, and their command
    tables (hand-checked at percepts 3 and 14) are as computed by the paper's semantics."""
    complete, partial = parse(COMPLETE), parse(PARTIAL)
    assert complete.inputs_used == {0, 1, 2, 3} and partial.inputs_used == {0, 1, 2}
    assert complete.n_function_nodes == 7 and partial.n_function_nodes == 3
    assert [n.op for n in partial.nodes] == ["AND", "MUL", "ADD", INPUT, INPUT, INPUT, INPUT]
    # percept 3: [0]=[1]=1 -> ((1+0)^(0|1)) + ((1^1)^(1+1)) = 0 + 2 = 2
    # percept 14: [1]=[2]=[3]=1 -> ((1+1)^(1|0)) + ((0^1)^(0+1)) = 3 + 0 = 3
    assert table(complete, 4) == tuple(int(d) for d in "0112110210210031")
    # (([1]+[2])*[0]) & [1] is 1 only when [0] = [1] = 1 and [2] = 0: percepts 3 and 11
    assert table(partial, 4) == tuple(int(d) for d in "0001000000010000")
    assert to_text(partial) == "((([1] + [2]) * [0]) & [1])"
    assert parse(to_text(complete)) == complete


@pytest.mark.parametrize(
    ("text", "same_as", "value"),
    [
        ("[0] + [1] * [2]", "([0] + ([1] * [2]))", None),
        ("6 - 3 - 2", "((6 - 3) - 2)", 1),
        ("1 << 2 + 1", "(1 << (2 + 1))", 8),
        ("1 | 2 ^ 3 & 4", "(1 | (2 ^ (3 & 4)))", 3),
        ("3 & 1 == 1", "(3 & (1 == 1))", 1),
        ("1 < 2 == 1", "((1 < 2) == 1)", 1),
        ("2 == 2 != 0", "((2 == 2) != 0)", 1),
        ("-2 * 3", "((-2) * 3)", -6),
        ("~1 + 1", "((~1) + 1)", -1),
        ("- -3", "-(-3)", 3),
        ("-~3", "-(~3)", 4),
        ("8 >> 1 < 5", "((8 >> 1) < 5)", 1),
        ("((([0])))", "[0]", None),
    ],
)
def test_c_precedence_and_left_associativity(text: str, same_as: str, value: int | None) -> None:
    """Unparenthesised input follows C's precedence (unary, *, + -, << >>, < > <= >=, == !=,
    &, ^, |) and binary operators associate to the left."""
    tree = parse(text)
    assert tree == parse(same_as)
    if value is not None:
        assert evaluate(tree, []) == value


def test_printing_never_writes_double_minus() -> None:
    """Nested unary operators print with parentheses (``--`` is C's decrement)."""
    tree = Tree([Node("NEG"), Node("NEG"), Node("NOT"), Node("NEG"), Node(INPUT, 2)])
    text = to_text(tree)
    assert text == "-(-(~(-[2])))"
    assert "--" not in text and parse(text) == tree


# ------------------------------------------------------------ random tree strategy
_leaf = st.one_of(
    st.builds(Node, st.just(INPUT), st.integers(0, 3)),
    st.builds(
        Node,
        st.just(CONST),
        st.one_of(st.sampled_from([0, 1, 2, 3, 15, 16, 255, 256, 32767]), st.integers(0, 32767)),
    ),
)


def _extend(children: st.SearchStrategy[list[Node]]) -> st.SearchStrategy[list[Node]]:
    unary = st.tuples(st.sampled_from(UNARY_OPS), children).map(lambda t: [Node(t[0]), *t[1]])
    binary = st.tuples(st.sampled_from(BINARY_OPS), children, children).map(
        lambda t: [Node(t[0]), *t[1], *t[2]]
    )
    return st.one_of(unary, binary)


trees = st.recursive(_leaf.map(lambda n: [n]), _extend, max_leaves=40).map(Tree)


@settings(max_examples=300, deadline=None)
@given(trees)
def test_text_round_trip(tree: Tree) -> None:
    """parse(to_text(t)) == t for every tree (docs/design.md "GP text form"), and so is the JSON form."""
    assert parse(to_text(tree)) == tree
    assert decode(json.loads(json.dumps(encode(tree)))) == tree


@settings(max_examples=300, deadline=None)
@given(trees)
def test_vectorised_table_equals_scalar_evaluate(tree: Tree) -> None:
    """The numpy evaluation over all 16 percepts equals the scalar evaluation of each percept."""
    vec = values(tree, 4)
    assert vec.dtype == np.int16
    assert vec.tolist() == [evaluate(tree, bits(p, 4)) for p in range(16)]
    assert table(tree, 4) == tuple(command(tree, bits(p, 4)) for p in range(16))


def test_vectorised_operators_match_scalar_on_edge_values() -> None:
    """Every operator agrees between numpy and scalar paths on all pairs of int16 edge values."""
    edges = [
        0,
        1,
        2,
        3,
        7,
        14,
        15,
        16,
        17,
        255,
        256,
        12345,
        32766,
        32767,
        -1,
        -2,
        -15,
        -16,
        -17,
        -256,
        -12345,
        -32767,
        -32768,
    ]
    for name in BINARY_OPS:
        for a in edges:
            for b in edges:
                tree = op2(name, a, b)
                assert values(tree, 1)[0] == evaluate(tree, []), (name, a, b)
    for name in UNARY_OPS:
        for a in edges:
            tree = Tree([Node(name), *c(a)])
            assert values(tree, 1)[0] == evaluate(tree, []), (name, a)


def test_table_bit_order_and_sizes() -> None:
    """Bit k of the percept number is input [k]; the table has 2^N entries."""
    for k in range(5):
        assert table(parse(f"[{k}]", 5), 5) == tuple((p >> k) & 1 for p in range(32))
    assert len(table(parse("[0]"), 1)) == 2
    assert len(table(parse("[0]"), 10)) == 1024


def test_tree_is_immutable_hashable_and_structural() -> None:
    """Trees equal by structure hash equally; attributes cannot be set."""
    a, b = parse("([0] + 1)"), Tree([("ADD", None), ("INPUT", 0), ("CONST", 1)])
    assert a == b and hash(a) == hash(b) and len({a, b}) == 1
    assert a != parse("(1 + [0])")
    with pytest.raises(AttributeError):
        a.nodes = ()  # type: ignore[misc]


# ---------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    ("text", "n_sensors", "message"),
    [
        ("", 4, "empty expression"),
        ("   \t", 4, "empty expression"),
        ("(([0] + [1])", 4, "unbalanced parentheses"),
        ("[0] + [1])", 4, "unbalanced parentheses"),
        ("[0] @ [1]", 4, "unknown operator '@'"),
        ("[0] ! [1]", 4, "unknown operator '!'"),
        ("[0] = [1]", 4, "unknown operator '='"),
        ("[4]", 4, "input index [4] at column 1 is at or beyond the sensor count 4"),
        ("([0] + [2])", 2, "input index [2] at column 8"),
        (" + ".join(["[0]"] * 202), 4, "201 function nodes, more than the limit of 200"),
        ("[0] +", 4, "operand"),
        ("[0] [1]", 4, "expected a binary operator"),
        ("()", 4, "expected an operand"),
        ("[x]", 4, "bad input index"),
        ("[1", 4, "never closed"),
        ("40000", 4, "outside 0..32767"),
    ],
)
def test_bad_input_is_one_line_value_error(text: str, n_sensors: int, message: str) -> None:
    """Each malformed expression gets a one-line ValueError that names the problem."""
    with pytest.raises(ValueError) as info:
        parse(text, n_sensors)
    assert message in str(info.value)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("(" * 10_000 + "[0]", "unbalanced parentheses"),
        ("[0]" + ")" * 10_000, "unbalanced parentheses"),
        ("-(" * 10_000 + "[0]" + ")" * 10_000, "10000 function nodes"),
        ("~" * 10_000 + "[0]", "10000 function nodes"),
        ("([0] + " * 10_000 + "1" + ")" * 10_000, "10000 function nodes"),
    ],
)
def test_ten_thousand_levels_give_a_clean_error(text: str, message: str) -> None:
    """10,000-level nesting is a one-line ValueError, never a RecursionError or a crash."""
    with pytest.raises(ValueError, match=message.replace("(", r"\(")):
        parse(text)


def test_ten_thousand_levels_are_handled_iteratively() -> None:
    """Deep but legal input works: 10,000 redundant parentheses parse, and a 10,000-deep tree
    evaluates, prints and parses back (with the node limit lifted) without recursion."""
    assert parse("(" * 10_000 + "[3]" + ")" * 10_000) == Tree([Node(INPUT, 3)])
    deep = Tree([Node("NEG")] * 9_999 + [Node("NOT"), Node(INPUT, 0)])
    assert deep.depth == 10_000
    assert evaluate(deep, [1]) == 2  # NEG applied 9,999 times to ~1 = -2
    assert table(deep, 1) == (1, 2)
    assert parse(to_text(deep), 1, max_function_nodes=10_000) == deep


@pytest.mark.parametrize(
    ("nodes", "message"),
    [
        ([], "empty tree"),
        ([Node("ADD"), Node(CONST, 1)], "missing operands"),
        ([Node(CONST, 1), Node(CONST, 2)], "2 trees"),
        ([Node("POW"), Node(CONST, 1), Node(CONST, 2)], "unknown operator 'POW'"),
        ([Node(CONST, 40000)], "outside 0..32767"),
        ([Node(INPUT, -1)], "outside 0..15"),
        ([Node(INPUT, None)], "needs an integer"),
        ([Node("NEG", 3), Node(CONST, 1)], "must have value None"),
    ],
)
def test_malformed_node_sequences_are_rejected(nodes: list[Node], message: str) -> None:
    """A Tree is always one well-formed prefix tree of known nodes."""
    with pytest.raises(ValueError, match=message):
        Tree(nodes)


def test_evaluate_and_table_reject_missing_inputs() -> None:
    """Reading [k] without an input k, or tabulating it with N <= k sensors, is a ValueError."""
    tree = parse("([0] + [3])")
    with pytest.raises(ValueError, match=r"reads input \[3\]"):
        evaluate(tree, [0, 1, 0])
    with pytest.raises(ValueError, match="sensor count 3"):
        table(tree, 3)
    with pytest.raises(ValueError, match="n_sensors"):
        table(tree, 0)


# --------------------------------------------------------------------------- CLI
def test_cli_gp_table_prints_one_line_per_expression(capsys: pytest.CaptureFixture[str]) -> None:
    """``mkalpha gp table`` prints 2^N digits per expression, bit k of the percept being [k]."""
    assert main(["gp", "table", COMPLETE, PARTIAL]) == 0
    assert capsys.readouterr().out == "0112110210210031\n0001000000010000\n"
    assert main(["gp", "table", "--sensors", "2", "--", "-[1]", "~[0]"]) == 0
    assert capsys.readouterr().out == "0033\n3232\n"


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["gp", "table", "[4]"], "sensor count 4"),
        (["gp", "table", "[1]", "--sensors", "1"], "sensor count 1"),
        (["gp", "table", "[0]", "([0] +"], "expression 2: "),
        (["gp", "table", ""], "empty expression"),
        (["gp", "table", "[0] $ 1"], "unknown operator '$'"),
        (["gp", "table", "[0]", "--sensors", "17"], "n_sensors"),
    ],
)
def test_cli_gp_table_errors(argv: list[str], message: str, capsys: pytest.CaptureFixture[str]) -> None:
    """Bad expressions exit with status 2 and one stderr line naming the problem, no output."""
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert message in captured.err and captured.err.count("\n") == 1
    assert captured.err.startswith("mkalpha gp: error: ")


def test_cli_console_script_exit_status() -> None:
    """The installed entry point gives exit status 2 and no traceback for a bad index."""
    proc = subprocess.run(
        [sys.executable, "-m", "mkalpha_mj.cli", "gp", "table", "[9]"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr.strip().count("\n") == 0 and "Traceback" not in proc.stderr


# ------------------------------------------------------------ config and population
def test_config_defaults_are_table_3() -> None:
    """GPConfig's defaults are Table 3's: population 50, crossover 0.95, mutation 0.05, 200
    function nodes, constants 0..3, relational operators on, tournament 10% of 50 = 5."""
    cfg = GPConfig()
    assert (cfg.population_size, cfg.crossover_prob, cfg.mutation_prob) == (50, 0.95, 0.05)
    assert (cfg.max_function_nodes, cfg.const_min, cfg.const_max) == (200, 0, 3)
    assert cfg.tournament_size == 5 and cfg.n_complete == 40
    assert set(RELATIONAL_OPS) <= set(cfg.function_set)
    assert not set(RELATIONAL_OPS) & set(GPConfig(relational=False).function_set)
    assert GPConfig.from_dict(json.loads(json.dumps(cfg.to_dict()))) == cfg


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"crossover_prob": 1.5}, "crossover_prob"),
        ({"mutation_prob": -0.1}, "mutation_prob"),
        ({"population_size": 1}, "population_size"),
        ({"population_size": 50.0}, "population_size must be int"),
        ({"relational": 1}, "relational must be bool"),
        ({"const_min": 4, "const_max": 3}, "const_min"),
        ({"const_max": 40000}, "const_max"),
        ({"init_min_depth": 6}, "init_min_depth"),
        ({"init_max_depth": 8}, "more than max_function_nodes"),
        ({"tournament_fraction": 0.0}, "tournament_fraction"),
        ({"mutation_fitness_gain": -1.0}, "mutation_fitness_gain"),
        ({"depth_reference": 0}, "depth_reference"),
    ],
)
def test_config_rejects_bad_values(changes: dict[str, object], message: str) -> None:
    """Each out-of-range setting is a ValueError naming the field."""
    with pytest.raises(ValueError, match=message):
        GPConfig(**changes)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="unknown GPConfig field"):
        GPConfig.from_dict({"crossover": 0.9})


def _check_valid(tree: Tree, cfg: GPConfig, n_sensors: int) -> None:
    assert isinstance(tree, Tree)
    assert tree.n_function_nodes <= cfg.max_function_nodes
    assert tree.inputs_used <= set(range(n_sensors))
    assert all(n.op in cfg.function_set for n in tree.nodes if OPS[n.op].arity)
    assert Tree(tree.nodes) == tree and parse(to_text(tree), n_sensors) == tree
    assert len(table(tree, n_sensors)) == 2**n_sensors


@pytest.mark.parametrize("n_sensors", [1, 2, 4, 7, 16])
def test_initial_population_is_80_percent_complete(n_sensors: int) -> None:
    """The initial population has exactly 40 complete trees (every input used) and 10 partial
    ones (a non-empty proper subset), all within the depth range and the 200-node limit, with
    constants from 0..3 (§4)."""
    cfg = GPConfig(relational=False)
    pop = initial_population(np.random.default_rng(n_sensors), cfg, n_sensors)
    everything = frozenset(range(n_sensors))
    assert len(pop) == 50
    assert all(t.inputs_used == everything for t in pop[:40])
    if n_sensors > 1:
        assert all(t.inputs_used and t.inputs_used < everything for t in pop[40:])
    low = max(cfg.init_min_depth, int(np.ceil(np.log2(n_sensors))))
    for t in pop:
        _check_valid(t, cfg, n_sensors)
        assert t.depth <= max(cfg.init_max_depth, low)
        assert all(0 <= n.value <= 3 for n in t.nodes if n.op == CONST)  # type: ignore[operator]
    assert max(t.depth for t in pop) >= low + 1  # the depths really are ramped


def test_random_trees_are_a_function_of_the_generator() -> None:
    """The same seed gives the same trees; another seed gives others."""
    cfg = GPConfig()
    a = initial_population(np.random.default_rng(5), cfg, 4)
    b = initial_population(np.random.default_rng(5), cfg, 4)
    c_ = initial_population(np.random.default_rng(6), cfg, 4)
    assert a == b and a != c_


# ------------------------------------------------------------------------ variation
def _population(seed: int, cfg: GPConfig, n: int = 4) -> list[Tree]:
    return initial_population(np.random.default_rng(seed), cfg, n)


def test_crossover_makes_a_receiver_with_a_donor_subtree() -> None:
    """A crossover child is the receiver with one subtree replaced by one of the donor's, and
    both parents are unchanged."""
    cfg = GPConfig()
    pop = _population(1, cfg)
    rng = np.random.default_rng(2)
    for a, b in itertools.pairwise(pop):
        texts = (to_text(a), to_text(b))
        child = crossover(a, b, rng, cfg)
        assert (to_text(a), to_text(b)) == texts
        _check_valid(child, cfg, 4)
        donor_subtrees = {b.subtree(j) for j in range(len(b))}
        assert any(
            child == a.replace(i, s)
            for i in range(len(a))
            for s in donor_subtrees
            if len(child) == len(a) - (a.span(i)[1] - i) + len(s)
        )


def test_crossover_respects_the_function_node_limit() -> None:
    """Two parents of 199 function nodes never give a child above 200."""
    big = parse(" + ".join(["[0]"] * 100) + " - " + " * ".join(["[1]"] * 100))
    assert big.n_function_nodes == 199
    cfg = GPConfig()
    rng = np.random.default_rng(0)
    for _ in range(200):
        assert crossover(big, big, rng, cfg).n_function_nodes <= 200
    with pytest.raises(ValueError, match="201 function nodes"):
        crossover(parse("[0]"), parse(" + ".join(["[0]"] * 202), max_function_nodes=201), rng, cfg)


def test_point_mutation_changes_one_node_to_a_like_one() -> None:
    """Point mutation changes exactly one node: an operator to another of the same arity (from
    the active set), an index to another index < N, a constant to another constant in range."""
    cfg = GPConfig(relational=False)
    rng = np.random.default_rng(3)
    kinds = set()
    for tree in _population(4, cfg):
        for _ in range(5):
            child = point_mutation(tree, rng, cfg, 4)
            _check_valid(child, cfg, 4)
            diff = [i for i, (x, y) in enumerate(zip(tree.nodes, child.nodes, strict=True)) if x != y]
            assert len(diff) == 1
            old, new = tree.nodes[diff[0]], child.nodes[diff[0]]
            assert OPS[old.op].arity == OPS[new.op].arity
            if old.op in (INPUT, CONST):
                assert new.op == old.op and new.value != old.value
            assert new.op not in RELATIONAL_OPS
            kinds.add(old.op if old.op in (INPUT, CONST) else OPS[old.op].arity)
    assert kinds == {INPUT, CONST, 1, 2}


def _one_subtree_replaced(tree: Tree, child: Tree, max_depth: int) -> bool:
    """Whether child is tree with one subtree replaced by a tree of depth <= max_depth."""
    for i in range(len(tree)):
        tail = tree.nodes[tree.span(i)[1] :]
        width = len(child) - i - len(tail)
        if width < 1 or child.nodes[:i] != tree.nodes[:i] or child.nodes[i + width :] != tail:
            continue
        try:
            inserted = Tree(child.nodes[i : i + width])
        except ValueError:
            continue
        if inserted.depth <= max_depth:
            return True
    return False


def test_subtree_mutation_inserts_a_short_subtree() -> None:
    """Subtree mutation keeps the tree outside one subtree and puts in a subtree of depth <= 2;
    it stays within the limit even on a tree at the limit."""
    cfg = GPConfig()
    rng = np.random.default_rng(8)
    for tree in _population(9, cfg):
        child = subtree_mutation(tree, rng, cfg, 4)
        _check_valid(child, cfg, 4)
        assert _one_subtree_replaced(tree, child, cfg.subtree_max_depth), to_text(child)
    assert not _one_subtree_replaced(parse("([0] + 1)"), parse("((([1] + 1) + 1) + 2)"), 2)
    full = parse(" + ".join(["[0]"] * 201))
    assert full.n_function_nodes == 200
    for _ in range(50):
        assert subtree_mutation(full, rng, cfg, 4).n_function_nodes <= 200


def test_breed_is_pure_deterministic_and_valid() -> None:
    """breed leaves its parents, their fitness and the population fitness unchanged, gives the
    same child for the same generator state, and every child is valid within the limits."""
    cfg = GPConfig(subtree_mutation_prob=0.5)
    pop = _population(11, cfg)
    fitness = np.linspace(0.0, 1.0, len(pop))
    fitness_before = fitness.copy()
    rng_a, rng_b = np.random.default_rng(12), np.random.default_rng(12)
    changed = 0
    for k in range(200):
        parents = [pop[k % 50], pop[(7 * k + 3) % 50]]
        before = list(parents)
        pf = [float(fitness[k % 50]), float(fitness[(7 * k + 3) % 50])]
        child = breed(parents, pf, fitness, rng_a, cfg, 4)
        assert child == breed(parents, pf, fitness, rng_b, cfg, 4)
        assert parents == before and np.array_equal(fitness, fitness_before)
        _check_valid(child, cfg, 4)
        changed += child != parents[0]
    assert changed > 150  # crossover at 0.95 x depth factor changes most children


def test_variation_rejects_inputs_beyond_the_sensors() -> None:
    """A parent reading [3] cannot be mutated for a 2-sensor layout."""
    cfg = GPConfig()
    with pytest.raises(ValueError, match="sensor count 2"):
        point_mutation(parse("([3] + 1)"), np.random.default_rng(0), cfg, 2)
    with pytest.raises(ValueError, match="sensor count 2"):
        breed([parse("1"), parse("[3]")], [0.0, 0.0], [0.0], np.random.default_rng(0), cfg, 2)


def test_probabilities_follow_depth_and_fitness() -> None:
    """Crossover is proportional to depth up to depth_reference; mutation falls with the fitness
    quantile from mutation_prob * (1 + gain) for the worst to mutation_prob for the best; -inf
    and NaN count as the worst."""
    cfg = GPConfig()
    assert crossover_probability(parse("[0]"), cfg) == 0.0
    assert crossover_probability(parse("([0] + [1])"), cfg) == pytest.approx(0.95 / 4)
    assert crossover_probability(parse("(((([0] + 1) + 1) + 1) + 1)"), cfg) == 0.95
    pop = [-np.inf, 1.0, 2.0, 3.0, 4.0]
    probs = [mutation_probability(f, pop, cfg) for f in pop]
    assert probs[0] == pytest.approx(0.10) and probs[-1] == pytest.approx(0.05)
    assert all(x > y for x, y in itertools.pairwise(probs))
    assert fitness_quantile(float("nan"), pop) == 0.0 and fitness_quantile(3.0, pop) == 0.75
    deep = parse("(((([0] + 1) + 1) + 1) + 1)")
    assert subtree_mutation_probability(deep, 4.0, pop, cfg) == pytest.approx(0.005)
    assert subtree_mutation_probability(parse("([0] + 1)"), -np.inf, pop, cfg) == pytest.approx(0.005 * 2 / 4)


def test_random_tree_respects_a_custom_constant_range() -> None:
    """Constants come from const_min..const_max and partial trees read only their subset."""
    cfg = GPConfig(const_min=5, const_max=9, const_leaf_prob=0.9)
    rng = np.random.default_rng(4)
    seen = set()
    for _ in range(100):
        t = random_tree(rng, cfg, 4, complete=False)
        seen |= {n.value for n in t.nodes if n.op == CONST}
        assert 0 < len(t.inputs_used) < 4
    assert seen == set(range(5, 10))


def test_pickled_tree_rehashes_in_the_new_process() -> None:
    """A tree pickled in a process with another hash seed (as a process pool does) is equal and
    hashes equal to the same tree built here, so fitness caches keyed by trees keep working."""
    code = (
        "import pickle, sys; from mkalpha_mj.controllers.gp import parse; "
        "sys.stdout.buffer.write(pickle.dumps(parse('(([0] + 1) * ~[2])')))"
    )
    blob = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        check=True,
        env={**os.environ, "PYTHONHASHSEED": "12345"},
    ).stdout
    here = parse("(([0] + 1) * ~[2])")
    there = pickle.loads(blob)
    assert there == here and hash(there) == hash(here) and {here: 1}[there] == 1


@settings(max_examples=150, deadline=None)
@given(trees, trees, st.integers(0, 2**32 - 1), st.booleans())
def test_operators_on_arbitrary_trees_stay_valid(a: Tree, b: Tree, seed: int, relational: bool) -> None:
    """On any parents (any operators, constants up to 32767) and any seed, every variation
    operator returns a valid tree within the node limit reading only inputs < N, using only the
    active operator set where it draws new operators, and leaves its parents unchanged."""
    cfg = GPConfig(relational=relational, subtree_mutation_prob=1.0, mutation_prob=1.0)
    rng = np.random.default_rng(seed)
    parents, parent_fitness, population_fitness = [a, b], [0.0, 1.0], np.array([0.0, 1.0])
    children = [
        crossover(a, b, rng, cfg),
        point_mutation(a, rng, cfg, 4),
        subtree_mutation(a, rng, cfg, 4),
        breed(parents, parent_fitness, population_fitness, rng, cfg, 4),
    ]
    assert parents == [a, b] and parent_fitness == [0.0, 1.0]
    assert population_fitness.tolist() == [0.0, 1.0]
    for child in children:
        assert child.n_function_nodes <= cfg.max_function_nodes
        assert child.inputs_used <= {0, 1, 2, 3}
        assert parse(to_text(child)) == child
    pm = children[1]
    changed = [(x, y) for x, y in zip(a.nodes, pm.nodes, strict=True) if x != y]
    assert len(changed) <= 1
    for old, new in changed:
        assert OPS[old.op].arity == OPS[new.op].arity
        if OPS[new.op].arity == 2:
            assert new.op in cfg.binary_ops
