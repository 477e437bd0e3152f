"""Fitness (1) of a sensor-layout genome, its variants, and its exact optimum (paper §3).

The paper divides the rim into 8 *regions of interest* of 45 degrees, each with
a desirability weight (only the forward one, 0.7, is given in the text). It
draws ``n = 100`` random 8-bit *desirability strings*, bit ``r`` being 1 with
probability ``weight[r]``, and scores a genome gene by gene against the region
its slot lies in:

============  ==============  ==============
gene \\ bit    region bit 1    region bit 0
============  ==============  ==============
sensor (1)    +2              -0.5
no sensor (0) -0.5            +1
============  ==============  ==============

Formula (1): ``F = (sum over strings of total points / n) / number of ones``.

**Precomputation.** With the strings fixed for a run, each slot's points
depend only on its own gene and on the share ``q[r]`` of strings whose bit for
the slot's region is 1. So the mean total points of a genome ``g`` are
``base + g . gain`` with ``gain[s] = 4 q[r(s)] - 1.5`` and
``base = sum_s (1 - 1.5 q[r(s)])`` (for the paper's points table): a sum of
per-slot terms, computed once per run. :func:`mean_points_literal` computes
the same number the long way (every gene against every string) and the tests
check that both agree.

**Regions.** Region 0 is the forward one; a config value ``region_start_deg``
(default -22.5) says where it starts, so by default region ``r`` spans
``[45 r - 22.5, 45 r + 22.5)`` degrees: centred on forward, on the left (90),
behind (180) and on the right (270). With 15 slots of 24 degrees, region 0
holds slot 0 alone and every other region two slots. The paper does not say
where region 0 starts; centring it on forward is our assumption.

**Variants** (a config value each; ``k`` is the number of sensors, ``P`` the
mean total points):

===============  ============  ======================================
variant          sensors       fitness
===============  ============  ======================================
``literal``      1..max        ``P / k``: formula (1) as printed
``fixed_count``  exactly max   ``P / k``
``sensor_cost``  1..max        ``P - cost * k``: a price per sensor
                               instead of the division (the paper's
                               "economic issues", §1 and §3)
``redundancy``   exactly max   ``(P - penalty * pairs) / k``, ``pairs``
                               = sensor pairs closer than
                               ``redundancy_within_deg`` ("sensors placed
                               very close to each other" give redundant
                               information, §1)
===============  ============  ======================================

A genome outside its variant's sensor count gets ``-inf`` (the GA never makes
one: its operators repair, see :mod:`mkalpha_mj.evolve.loop.bit_operators`).

Taken literally, formula (1) divides by ``k`` while adding ``gain[s]`` per
sensor; ``base`` is positive for any plausible weights, so a single sensor in
the most desirable region beats every 4-sensor genome (``literal`` finds
this). With the count fixed, the best genome is simply the ``max`` slots with
the largest ``gain``, that is in the regions with the largest ``q``; slots of
one region can never be told apart. Which weights would make a given genome
optimal (the paper's own layout) is :mod:`mkalpha_mj.evolve.sensors.weights`.
"""

from __future__ import annotations

import functools
import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from mkalpha_mj.world.layout import slot_angle_deg

__all__ = [
    "FIXED_COUNT_VARIANTS",
    "N_REGIONS",
    "PAPER_POINTS",
    "REGION_WIDTH_DEG",
    "VARIANTS",
    "FitnessModel",
    "Optimum",
    "draw_strings",
    "enumerate_genomes",
    "exact_optimum",
    "genome_array",
    "genome_text",
    "mean_points_literal",
    "neighbour_matrix",
    "slot_regions",
]

N_REGIONS = 8
"""Regions of interest around the robot (paper §3, Fig. 2)."""

REGION_WIDTH_DEG = 360.0 / N_REGIONS
"""Each region spans 45 degrees (paper §3)."""

PAPER_POINTS = (2.0, -0.5, -0.5, 1.0)
"""Points for (sensor & desired, sensor & not desired, no sensor & desired, no
sensor & not desired), the paper's rubric (§3)."""

VARIANTS = ("literal", "fixed_count", "sensor_cost", "redundancy")
"""Fitness variants, in the order they are run and reported."""

FIXED_COUNT_VARIANTS = frozenset({"fixed_count", "redundancy"})
"""Variants whose genomes have exactly ``max_sensors`` sensors."""

OPTIMUM_TOL = 1e-9
"""Fitness values this close count as equal (the GA and the enumeration sum
the same terms in different orders)."""


def slot_regions(n_slots: int, region_start_deg: float = -22.5) -> np.ndarray:
    """The region of interest each slot's midpoint lies in (paper §3).

    Args:
        n_slots: Slots on the rim (15 for the paper's robot).
        region_start_deg: Where region 0 (forward) starts, in degrees CCW from
            forward; region ``r`` spans ``[start + 45 r, start + 45 (r + 1))``.

    Returns:
        Integer array of shape ``(n_slots,)`` with values in ``0..7``.
    """
    angles = np.array([slot_angle_deg(i, n_slots) for i in range(n_slots)])
    offset = np.mod(angles - region_start_deg, 360.0)
    regions = np.floor(offset / REGION_WIDTH_DEG + 1e-12).astype(np.int64)
    return np.minimum(regions, N_REGIONS - 1)


def draw_strings(weights: Sequence[float], n: int, rng: np.random.Generator) -> np.ndarray:
    """The ``n`` random desirability strings: bit ``r`` is 1 with probability ``weights[r]``.

    Returns:
        Boolean array of shape ``(n, 8)``.
    """
    w = np.asarray(weights, dtype=float)
    if w.shape != (N_REGIONS,):
        raise ValueError(f"need {N_REGIONS} region weights, got {w.size}")
    return rng.random((n, N_REGIONS)) < w


def neighbour_matrix(n_slots: int, within_deg: float) -> np.ndarray:
    """``M[a, b] = 1`` for slots ``a < b`` whose midpoints are closer than ``within_deg``."""
    step = 360.0 / n_slots
    m = np.zeros((n_slots, n_slots))
    for a, b in itertools.combinations(range(n_slots), 2):
        gap = (b - a) * step
        if min(gap, 360.0 - gap) < within_deg - 1e-9:
            m[a, b] = 1.0
    return m


def genome_array(genomes: Sequence[Sequence[int] | str] | np.ndarray | str) -> np.ndarray:
    """Genomes as a 2-D 0/1 float array (one row each); a string is one genome."""
    items: Sequence[Sequence[int] | str] | np.ndarray = [genomes] if isinstance(genomes, str) else genomes
    rows = [[int(c) for c in g] if isinstance(g, str) else list(g) for g in items]
    arr = np.asarray(rows, dtype=float)
    if arr.ndim == 1:
        arr = arr.reshape(1, -1)
    if arr.ndim != 2 or not np.isin(arr, (0.0, 1.0)).all():
        raise ValueError("genomes must be rows of 0/1 genes")
    return arr


def genome_text(genome: Sequence[int] | np.ndarray) -> str:
    """A genome as its bit string, ``"101000010000010"``."""
    return "".join("1" if int(g) else "0" for g in genome)


def mean_points_literal(
    genomes: np.ndarray,
    strings: np.ndarray,
    regions: np.ndarray,
    points: Sequence[float] = PAPER_POINTS,
) -> np.ndarray:
    """The numerator of formula (1), the long way: every gene against every string.

    Args:
        genomes: ``(m, n_slots)`` 0/1 array.
        strings: ``(n, 8)`` desirability strings.
        regions: Region of each slot, from :func:`slot_regions`.
        points: The rubric (see :data:`PAPER_POINTS`).

    Returns:
        ``(m,)`` average over the strings of each genome's total points.
    """
    g = np.asarray(genomes, dtype=bool)[:, None, :]  # (m, 1, S)
    d = np.asarray(strings, dtype=bool)[:, regions][None]  # (1, n, S)
    hit, false_alarm, missed, quiet = (float(p) for p in points)
    table = np.where(g, np.where(d, hit, false_alarm), np.where(d, missed, quiet))
    return table.sum(axis=2).mean(axis=1)


@dataclass(frozen=True, eq=False)
class FitnessModel:
    """Fitness (1) or a variant of it, precomputed for one run's strings (paper §3).

    Build it with :meth:`from_strings` (the run's random strings) or
    :meth:`from_rates` (any per-region shares, e.g. the weights themselves for
    the expected fitness).

    Attributes:
        variant: One of :data:`VARIANTS`.
        rates: Per-region share of desirability bits that are 1, shape ``(8,)``.
        regions: Region of each slot, shape ``(n_slots,)``.
        max_sensors: The most sensors (the exact count for fixed-count variants).
        points: The rubric.
        sensor_cost: Points per sensor (``sensor_cost`` variant).
        redundancy_penalty: Points per neighbouring pair (``redundancy`` variant).
        redundancy_within_deg: Pairs closer than this are neighbouring.
    """

    variant: str
    rates: np.ndarray
    regions: np.ndarray
    max_sensors: int
    points: tuple[float, float, float, float] = PAPER_POINTS
    sensor_cost: float = 0.5
    redundancy_penalty: float = 1.0
    redundancy_within_deg: float = 45.0
    base: float = field(init=False)
    gain: np.ndarray = field(init=False)
    neighbours: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        if self.variant not in VARIANTS:
            raise ValueError(f"unknown variant {self.variant!r}; choose from {', '.join(VARIANTS)}")
        rates = np.asarray(self.rates, dtype=float)
        regions = np.asarray(self.regions, dtype=np.int64)
        if rates.shape != (N_REGIONS,):
            raise ValueError(f"need {N_REGIONS} region rates, got {rates.size}")
        if not 1 <= self.max_sensors <= regions.size:
            raise ValueError(f"max_sensors={self.max_sensors} is outside 1..{regions.size}")
        hit, false_alarm, missed, quiet = (float(p) for p in self.points)
        q = rates[regions]  # per slot
        empty = quiet + (missed - quiet) * q  # points of a slot without sensor
        full = false_alarm + (hit - false_alarm) * q  # points of a slot with a sensor
        object.__setattr__(self, "rates", rates)
        object.__setattr__(self, "regions", regions)
        object.__setattr__(self, "base", float(empty.sum()))
        object.__setattr__(self, "gain", full - empty)
        object.__setattr__(self, "neighbours", neighbour_matrix(regions.size, self.redundancy_within_deg))
        object.__setattr__(self, "_gain_list", [float(x) for x in full - empty])
        pairs = [(a, b) for a, b in zip(*np.nonzero(self.neighbours), strict=True)]
        object.__setattr__(self, "_pairs", frozenset((int(a), int(b)) for a, b in pairs))

    # ------------------------------------------------------------ constructors
    @classmethod
    def from_strings(
        cls,
        variant: str,
        strings: np.ndarray,
        regions: np.ndarray,
        max_sensors: int,
        **kwargs: float | tuple[float, float, float, float],
    ) -> FitnessModel:
        """The model of one run: ``rates`` are the shares of 1-bits in ``strings``."""
        s = np.asarray(strings, dtype=bool)
        if s.ndim != 2 or s.shape[1] != N_REGIONS or s.shape[0] < 1:
            raise ValueError(f"strings must have shape (n, {N_REGIONS}), got {s.shape}")
        return cls(variant, s.mean(axis=0), regions, max_sensors, **kwargs)  # type: ignore[arg-type]

    @classmethod
    def from_rates(
        cls,
        variant: str,
        rates: Sequence[float] | np.ndarray,
        regions: np.ndarray,
        max_sensors: int,
        **kwargs: float | tuple[float, float, float, float],
    ) -> FitnessModel:
        """A model from per-region shares (the weights give the expected fitness)."""
        return cls(variant, np.asarray(rates, dtype=float), regions, max_sensors, **kwargs)  # type: ignore[arg-type]

    # ------------------------------------------------------------ properties
    @property
    def n_slots(self) -> int:
        """Genes per genome."""
        return int(self.regions.size)

    @property
    def min_sensors(self) -> int:
        """The fewest sensors a genome of this variant may have."""
        return self.max_sensors if self.variant in FIXED_COUNT_VARIANTS else 1

    # ------------------------------------------------------------ evaluation
    def mean_points(self, genomes: np.ndarray) -> np.ndarray:
        """Numerator of formula (1) for each row of a 0/1 ``(m, n_slots)`` array."""
        g = np.asarray(genomes, dtype=float)
        return self.base + g @ self.gain

    def fitness(self, genomes: np.ndarray) -> np.ndarray:
        """The variant's fitness of each genome (vectorised); ``-inf`` when infeasible."""
        g = np.asarray(genomes, dtype=float)
        if g.ndim != 2 or g.shape[1] != self.n_slots:
            raise ValueError(f"genomes must have shape (m, {self.n_slots}), got {g.shape}")
        k = g.sum(axis=1)
        p = self.mean_points(g)
        safe_k = np.maximum(k, 1.0)
        if self.variant in ("literal", "fixed_count"):
            f = p / safe_k
        elif self.variant == "sensor_cost":
            f = p - self.sensor_cost * k
        else:  # redundancy
            pairs = ((g @ self.neighbours) * g).sum(axis=1)
            f = (p - self.redundancy_penalty * pairs) / safe_k
        feasible = (k >= self.min_sensors) & (k <= self.max_sensors)
        return np.where(feasible, f, -math.inf)

    def fitness_one(self, genome: Sequence[int]) -> float:
        """:meth:`fitness` of one genome in plain Python (the GA's per-child path).

        Equal to the vectorised value up to summation order (``OPTIMUM_TOL``).
        """
        k = sum(genome)
        if k < self.min_sensors or k > self.max_sensors or len(genome) != self.n_slots:
            return -math.inf
        gain: list[float] = self._gain_list  # type: ignore[attr-defined]
        p = self.base + sum(itertools.compress(gain, genome))
        variant = self.variant
        if variant == "literal" or variant == "fixed_count":
            return p / k
        if variant == "sensor_cost":
            return p - self.sensor_cost * k
        close: frozenset[tuple[int, int]] = self._pairs  # type: ignore[attr-defined]
        ones = list(itertools.compress(range(len(genome)), genome))
        pairs = sum(1 for a, b in itertools.combinations(ones, 2) if (a, b) in close)
        return (p - self.redundancy_penalty * pairs) / k


# --------------------------------------------------------------------- the optimum
@functools.lru_cache(maxsize=16)
def enumerate_genomes(n_slots: int, max_sensors: int, min_sensors: int = 1) -> np.ndarray:
    """Every genome with ``min_sensors..max_sensors`` ones, as a ``(m, n_slots)`` 0/1 array.

    For 15 slots and 1..4 sensors, ``m = 15 + 105 + 455 + 1365 = 1940``. The
    array is cached and read-only.
    """
    if not 1 <= min_sensors <= max_sensors <= n_slots:
        raise ValueError(f"sensor counts {min_sensors}..{max_sensors} do not fit {n_slots} slots")
    rows = []
    for k in range(min_sensors, max_sensors + 1):
        for chosen in itertools.combinations(range(n_slots), k):
            row = np.zeros(n_slots)
            row[list(chosen)] = 1.0
            rows.append(row)
    out = np.array(rows)
    out.setflags(write=False)
    return out


@dataclass(frozen=True)
class Optimum:
    """The exact optimum of a fitness model over all 1..max-sensor genomes.

    Attributes:
        fitness: The best fitness.
        genomes: Every genome reaching it (within ``OPTIMUM_TOL``), as bit strings.
        n_enumerated: How many genomes were scored.
    """

    fitness: float
    genomes: tuple[str, ...]
    n_enumerated: int

    def __contains__(self, genome: object) -> bool:
        return genome in self.genomes


def exact_optimum(model: FitnessModel) -> Optimum:
    """Score every genome with 1..max sensors and return the best (with all ties)."""
    genomes = enumerate_genomes(model.n_slots, model.max_sensors)
    fit = model.fitness(genomes)
    best = float(fit.max())
    tied = genomes[fit >= best - OPTIMUM_TOL]
    return Optimum(best, tuple(sorted(genome_text(g) for g in tied)), int(genomes.shape[0]))
