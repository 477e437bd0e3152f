"""Settings of the GP controller search (paper §4, Table 3).

Table 3's values are the defaults. Where §4 names a mechanism without a
number (depth-proportional crossover, fitness-dependent mutation, the initial
depths, "a short random subtree"), the field below is this project's choice
and says so.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from mkalpha_mj.controllers.gp_tree import BINARY_OPS, CONST_MAX, RELATIONAL_OPS, UNARY_OPS
from mkalpha_mj.world.checks import check_counts, check_non_negative, check_probabilities, check_range

__all__ = ["GPConfig"]

MAX_POPULATION = 100_000
"""Largest GP population (as the GA's ``--population``)."""
MAX_DEPTH = 30
"""Deepest tree setting accepted (an initial depth of 30 already allows 2^30 nodes)."""
MAX_FUNCTION_NODES = 100_000
"""Most function nodes a tree may hold."""


@dataclass(frozen=True)
class GPConfig:
    """GP settings; frozen and validated, saved whole with every run.

    Attributes:
        population_size: Individuals (Table 3: 50).
        crossover_prob: Subtree-crossover probability for a tree of depth
            ``depth_reference`` or more (Table 3: 0.95); shallower trees cross
            over proportionally less (§4: "proportional to the depth of the tree").
        mutation_prob: Point-mutation probability of the fittest individual
            (Table 3: 0.05); less fit ones mutate more, see ``mutation_fitness_gain``.
        subtree_mutation_prob: Subtree-mutation probability at full depth
            (§4: "extremely low"; our choice 0.005), scaled like point mutation
            by fitness and like crossover by depth.
        mutation_fitness_gain: g in ``p = mutation_prob * (1 + g * (1 - q))``,
            q the parent's fitness quantile in the population (1 best, 0 worst):
            with g = 1 the worst individual mutates twice as often as the best
            (§4: "an inverse relation to the fitness"; our choice).
        depth_reference: Depth at which the depth-proportional probabilities
            reach their full value (our choice: 4, the depth of a 4-input tree).
        max_function_nodes: Most operators per tree (Table 3: 200).
        const_min: Smallest random constant (Table 3: terminal set 0..3).
        const_max: Largest random constant.
        relational: Whether LT, GT, EQ, LTE, GTE and NEQ are in the function
            set (Table 3's relational set; §4 added them later "to test the
            performance", so a run can leave them out).
        init_min_depth: Smallest depth of an initial tree (ramped; our choice 2).
        init_max_depth: Largest depth of an initial tree (our choice 5; the
            paper's examples have depth 3).
        init_full_fraction: Share of initial trees built by the "full" method
            (every leaf at the chosen depth); the rest "grow" (Koza's ramped
            half-and-half).
        grow_leaf_prob: Chance that a non-root slot above the depth limit
            becomes a leaf in the "grow" method.
        const_leaf_prob: Chance that a leaf not needed to cover an input is a
            constant rather than an input.
        complete_fraction: Share of complete trees, which use every input, in
            the initial population (§4: 80%; the rest are partial).
        tournament_fraction: Tournament size as a share of the population
            (Table 3: 5%-10%; 10% of 50 = 5).
        crossover_leaf_prob: Chance that a crossover point is a leaf rather
            than an operator (Koza's 90/10 rule).
        subtree_max_depth: Largest depth of the "short sub-tree" of subtree
            mutation (our choice 2).
    """

    population_size: int = 50
    crossover_prob: float = 0.95
    mutation_prob: float = 0.05
    subtree_mutation_prob: float = 0.005
    mutation_fitness_gain: float = 1.0
    depth_reference: int = 4
    max_function_nodes: int = 200
    const_min: int = 0
    const_max: int = 3
    relational: bool = True
    init_min_depth: int = 2
    init_max_depth: int = 5
    init_full_fraction: float = 0.5
    grow_leaf_prob: float = 0.3
    const_leaf_prob: float = 0.25
    complete_fraction: float = 0.8
    tournament_fraction: float = 0.1
    crossover_leaf_prob: float = 0.1
    subtree_max_depth: int = 2

    def __post_init__(self) -> None:
        for name, value in dataclasses.asdict(self).items():
            expected = bool if name == "relational" else type(getattr(GPConfig, name))
            ok = isinstance(value, expected) and not (expected is int and isinstance(value, bool))
            if expected is float:
                ok = isinstance(value, (int, float)) and not isinstance(value, bool)
            if not ok:
                raise ValueError(f"GPConfig.{name} must be {expected.__name__}, got {value!r}")
        check_probabilities(
            self,
            "crossover_prob",
            "mutation_prob",
            "subtree_mutation_prob",
            "init_full_fraction",
            "grow_leaf_prob",
            "const_leaf_prob",
            "complete_fraction",
            "crossover_leaf_prob",
        )
        check_counts(self, 2, "population_size", high=MAX_POPULATION)
        if not 0.0 < self.tournament_fraction <= 1.0:
            raise ValueError(
                f"GPConfig.tournament_fraction must be in (0, 1], got {self.tournament_fraction}"
            )
        check_non_negative(self, "mutation_fitness_gain")
        check_counts(self, 1, "depth_reference", high=MAX_DEPTH)
        check_counts(self, 1, "init_min_depth", "init_max_depth", high=MAX_DEPTH)
        check_counts(self, 1, "max_function_nodes", high=MAX_FUNCTION_NODES)
        check_range(self, 0.0, 1000.0, "mutation_fitness_gain")
        if not 0 <= self.const_min <= self.const_max <= CONST_MAX:
            raise ValueError(
                f"GPConfig constants need 0 <= const_min <= const_max <= {CONST_MAX}, "
                f"got {self.const_min}..{self.const_max}"
            )
        if not 1 <= self.init_min_depth <= self.init_max_depth:
            raise ValueError(
                f"GPConfig needs 1 <= init_min_depth <= init_max_depth, "
                f"got {self.init_min_depth}..{self.init_max_depth}"
            )
        if 2**self.init_max_depth - 1 > self.max_function_nodes:
            raise ValueError(
                f"GPConfig.init_max_depth={self.init_max_depth} allows "
                f"{2**self.init_max_depth - 1} function nodes, more than "
                f"max_function_nodes={self.max_function_nodes}"
            )
        check_counts(self, 0, "subtree_max_depth", high=MAX_DEPTH)

    @property
    def function_set(self) -> tuple[str, ...]:
        """The operator names initial trees and mutations draw from (Table 3)."""
        return UNARY_OPS + self.binary_ops

    @property
    def binary_ops(self) -> tuple[str, ...]:
        """Binary operators in use: bitwise and arithmetic, plus relational when switched on."""
        return tuple(op for op in BINARY_OPS if self.relational or op not in RELATIONAL_OPS)

    @property
    def tournament_size(self) -> int:
        """Contestants per tournament: ``round(tournament_fraction * population_size)``, >= 2."""
        size = round(self.tournament_fraction * self.population_size)
        return min(self.population_size, max(2, size))

    @property
    def n_complete(self) -> int:
        """Complete trees in the initial population (§4: 80% of 50 = 40)."""
        return round(self.complete_fraction * self.population_size)

    def to_dict(self) -> dict[str, Any]:
        """All fields, JSON-ready."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> GPConfig:
        """A config from :meth:`to_dict` output; unknown keys are an error, missing ones default."""
        if not isinstance(data, Mapping):
            raise ValueError(f"GPConfig must be read from a mapping, got {type(data).__name__}")
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise ValueError(f"unknown GPConfig field(s): {', '.join(map(str, unknown))}")
        return cls(**dict(data))
