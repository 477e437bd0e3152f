"""Random GP trees and the initial population (paper §4, Table 3).

§4: "The individual was initialized by generating two types of random equation
trees. They were either complete trees, where the equations used all of the
available variables from the input, or partial trees, where the equations
used only a subset of the input variables. Twenty percent of the population
was populated with partial trees and the remaining eighty percent with
complete trees."

How a tree is made (the paper gives no method, so this is Koza's ramped
half-and-half with a coverage guarantee):

1. Choose the inputs the tree must use: all of them (complete) or a random
   non-empty proper subset (partial; with one sensor, that one).
2. Choose a depth d uniformly in ``init_min_depth..init_max_depth`` (raised to
   ``ceil(log2(inputs))`` when fewer levels could not hold every input), and
   the "full" or the "grow" method.
3. Lay out the operator skeleton in prefix order with a stack of open slots.
   A slot becomes a leaf only while the slots left can still hold enough
   leaves for every required input, so no retry is ever needed.
4. Put each required input on its own randomly chosen leaf; the other
   leaves are constants (``const_min..const_max``) or required inputs.

A tree of depth d has at most ``2**d - 1`` operators, and GPConfig checks
that this is within ``max_function_nodes`` (Table 3: 200).
"""

from __future__ import annotations

import math

import numpy as np

from mkalpha_mj.controllers.gp_config import GPConfig
from mkalpha_mj.controllers.gp_tree import CONST, INPUT, MAX_TABLE_INPUTS, OPS, Node, Tree

__all__ = ["initial_population", "random_individual", "random_subtree", "random_tree"]


def _check_sensors(n_sensors: int) -> None:
    if isinstance(n_sensors, bool) or not isinstance(n_sensors, (int, np.integer)):
        raise ValueError(f"n_sensors must be an integer, got {n_sensors!r}")
    if not 1 <= n_sensors <= MAX_TABLE_INPUTS:
        raise ValueError(f"n_sensors must be in 1..{MAX_TABLE_INPUTS}, got {n_sensors}")


def _skeleton(
    rng: np.random.Generator,
    config: GPConfig,
    depth: int,
    *,
    full: bool,
    min_leaves: int,
    root_may_be_leaf: bool,
) -> list[str | None]:
    """Operator names in prefix order, ``None`` for a leaf; at least ``min_leaves`` leaves."""
    functions = config.function_set
    binary = config.binary_ops
    ops: list[str | None] = []
    slots = [depth]  # remaining depth of each open slot, last = next in prefix order
    capacity = 1 << depth  # most leaves the open slots could still hold
    placed = 0
    while slots:
        r = slots.pop()
        capacity -= 1 << r
        # leaves this slot must supply so that every required input still fits
        need = min_leaves - placed - capacity
        leaf = r == 0
        if not leaf and need <= 1 and (root_may_be_leaf or ops) and not full:
            leaf = bool(rng.random() < config.grow_leaf_prob)
        if leaf:
            ops.append(None)
            placed += 1
            continue
        op = functions[int(rng.integers(len(functions)))]
        if OPS[op].arity == 1 and need > 1 << (r - 1):
            op = binary[int(rng.integers(len(binary)))]
        ops.append(op)
        for _ in range(OPS[op].arity):
            slots.append(r - 1)
            capacity += 1 << (r - 1)
    return ops


def _label(
    rng: np.random.Generator,
    config: GPConfig,
    ops: list[str | None],
    required: list[int],
    pool: list[int],
) -> Tree:
    """Fill the skeleton's leaves: each required input once, others constants or from ``pool``."""
    leaves = [i for i, op in enumerate(ops) if op is None]
    labels: dict[int, Node] = {}
    if required:
        spots = rng.choice(len(leaves), size=len(required), replace=False)
        for spot, k in zip(spots, rng.permutation(required), strict=True):
            labels[leaves[int(spot)]] = Node(INPUT, int(k))
    for i in leaves:
        if i in labels:
            continue
        if not pool or rng.random() < config.const_leaf_prob:
            labels[i] = Node(CONST, int(rng.integers(config.const_min, config.const_max + 1)))
        else:
            labels[i] = Node(INPUT, int(pool[int(rng.integers(len(pool)))]))
    return Tree(labels[i] if op is None else Node(op) for i, op in enumerate(ops))


def random_tree(rng: np.random.Generator, config: GPConfig, n_sensors: int, complete: bool) -> Tree:
    """A random initial tree (§4): complete (uses every input) or partial (a proper subset).

    Args:
        rng: The only source of randomness.
        config: Depth range, function set, constants, limits.
        n_sensors: Number of inputs N (the layout's sensor count).
        complete: Use all N inputs; otherwise a random non-empty subset of
            size 1..N-1 (with N = 1, the single input).

    Returns:
        A tree with ``inputs_used`` equal to the chosen set and at most
        ``config.max_function_nodes`` operators.
    """
    _check_sensors(n_sensors)
    if complete or n_sensors == 1:
        required = list(range(n_sensors))
    else:
        size = int(rng.integers(1, n_sensors))
        required = sorted(int(k) for k in rng.choice(n_sensors, size=size, replace=False))
    needed_depth = math.ceil(math.log2(len(required)))
    lo = max(config.init_min_depth, needed_depth)
    hi = max(config.init_max_depth, needed_depth)
    if 2**needed_depth - 1 > config.max_function_nodes:
        raise ValueError(
            f"{len(required)} inputs need {2**needed_depth - 1} function nodes, more than "
            f"max_function_nodes={config.max_function_nodes}"
        )
    depth = int(rng.integers(lo, hi + 1))
    full = bool(rng.random() < config.init_full_fraction)
    ops = _skeleton(rng, config, depth, full=full, min_leaves=len(required), root_may_be_leaf=False)
    return _label(rng, config, ops, required, required)


def random_subtree(rng: np.random.Generator, config: GPConfig, n_sensors: int, max_depth: int) -> Tree:
    """A short random tree for subtree mutation (§4): "grow" to a depth of 0..``max_depth``.

    Leaves are constants or any of the N inputs; the root may be a leaf.
    """
    _check_sensors(n_sensors)
    if max_depth < 0:
        raise ValueError(f"max_depth must be >= 0, got {max_depth}")
    depth = int(rng.integers(0, max_depth + 1))
    ops = _skeleton(rng, config, depth, full=False, min_leaves=1, root_may_be_leaf=True)
    return _label(rng, config, ops, [], list(range(n_sensors)))


def random_individual(rng: np.random.Generator, config: GPConfig, n_sensors: int, index: int) -> Tree:
    """The random tree for place ``index`` of a population (initial or reseeded).

    Places ``0 .. n_complete - 1`` (modulo the population size) get complete
    trees and the others partial ones, so an initial population is exactly
    80% complete and 20% partial (§4).
    """
    if isinstance(index, bool) or not isinstance(index, (int, np.integer)) or index < 0:
        raise ValueError(f"index must be a non-negative integer, got {index!r}")
    complete = int(index) % config.population_size < config.n_complete
    return random_tree(rng, config, n_sensors, complete)


def initial_population(rng: np.random.Generator, config: GPConfig, n_sensors: int) -> list[Tree]:
    """``config.population_size`` random trees: the first 80% complete, the rest partial (§4)."""
    return [random_individual(rng, config, n_sensors, i) for i in range(config.population_size)]
