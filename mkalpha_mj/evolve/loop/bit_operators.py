"""Variation operators of the sensor-placement GA (paper §3, Table 1).

A genome is a tuple of 0/1 genes, one per slot (immutable, so no operator can
change its input). Every operator is a small pure function taking an explicit
:class:`numpy.random.Generator`. Uniform integers are drawn as
``int(rng.random() * n)``: one cheap generator call each, which matters when
the GA breeds 200,000 children (the bias is below 1e-15).

* :func:`one_point_crossover`: a cut in ``1..n-1``; head of one parent, tail
  of the other.
* Mutations (Table 1: "Insert, Inversion, Scramble or Swap", one drawn at
  random): :func:`insert_mutation`, :func:`inversion_mutation`,
  :func:`scramble_mutation`, :func:`swap_mutation`. Each rearranges genes, so
  none changes the number of sensors.
* :func:`breed`: crossover, mutation and repair for one child with every
  uniform number drawn in a single generator call (the GA's hot path; it uses
  the same cores as the single operators).
* :func:`breed_mask`: :func:`breed` on genomes held as bit masks (bit ``i`` is
  gene ``i``), given the child's uniforms: the sensor GA's inner loop
  (:func:`~mkalpha_mj.evolve.sensors.ga.run_masks`). The same child for the
  same uniforms, by construction and by test.
* :func:`repair`: crossover can give a child more sensors than the robot has
  (or none). The GA **repairs** rather than penalises: excess sensors are
  removed at random, and a child short of the minimum (no sensor, or fewer than
  ``max_sensors`` in a fixed-count variant) gets sensors added in random empty
  slots. Every individual is then feasible, and the GA searches exactly the
  genomes the enumeration scores.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

__all__ = [
    "MUTATIONS",
    "MUTATION_CODES",
    "Genome",
    "breed",
    "breed_mask",
    "genome_mask",
    "insert_mutation",
    "inversion_mutation",
    "mask_genome",
    "mutate",
    "one_point_crossover",
    "random_genome",
    "repair",
    "scramble_mutation",
    "swap_mutation",
]

Genome = tuple[int, ...]
"""One 0/1 gene per slot; ``1`` is a sensor (paper §3)."""


def _index(rng: np.random.Generator, n: int) -> int:
    """A uniform integer in ``0..n-1``."""
    return int(rng.random() * n)


def _pair(u: float, v: float, n: int) -> tuple[int, int]:
    """Two distinct positions ``i < j`` from two uniforms, uniform over the pairs."""
    if n < 2:
        raise ValueError(f"a mutation needs a genome of at least 2 genes, got {n}")
    i = int(u * n)
    j = int(v * (n - 1))
    if j >= i:
        j += 1
    return (i, j) if i < j else (j, i)


def _two_points(rng: np.random.Generator, n: int) -> tuple[int, int]:
    return _pair(rng.random(), rng.random(), n)


# ----------------------------------------------------------------- the cores
def _insert_at(g: Genome, i: int, j: int, u: Sequence[float]) -> Genome:
    return (*g[: i + 1], g[j], *g[i + 1 : j], *g[j + 1 :])


def _invert_at(g: Genome, i: int, j: int, u: Sequence[float]) -> Genome:
    return g[:i] + g[i : j + 1][::-1] + g[j + 1 :]


def _scramble_at(g: Genome, i: int, j: int, u: Sequence[float]) -> Genome:
    seg = list(g[i : j + 1])
    for t in range(len(seg) - 1, 0, -1):  # Fisher-Yates, one uniform per step
        s = int(u[t - 1] * (t + 1))
        seg[t], seg[s] = seg[s], seg[t]
    return g[:i] + tuple(seg) + g[j + 1 :]


def _swap_at(g: Genome, i: int, j: int, u: Sequence[float]) -> Genome:
    out = list(g)
    out[i], out[j] = out[j], out[i]
    return tuple(out)


_Core = Callable[[Genome, int, int, Sequence[float]], Genome]
_CORES: dict[str, _Core] = {
    "insert": _insert_at,
    "inversion": _invert_at,
    "scramble": _scramble_at,
    "swap": _swap_at,
}


def _repair_with(g: Genome, min_ones: int, max_ones: int, u: Sequence[float]) -> Genome:
    k = sum(g)
    if min_ones <= k <= max_ones:
        return g
    ones = [i for i, bit in enumerate(g) if bit]
    out = list(g)
    if k > max_ones:
        pool, flip_to, count = ones, 0, k - max_ones
    else:
        pool, flip_to, count = [i for i, bit in enumerate(g) if not bit], 1, min_ones - k
    for t in range(count):  # partial Fisher-Yates: `count` distinct slots from the pool
        out[pool.pop(int(u[t] * len(pool)))] = flip_to
    return tuple(out)


# ----------------------------------------------------------- the operators
def one_point_crossover(a: Genome, b: Genome, rng: np.random.Generator) -> Genome:
    """One child: ``a[:cut] + b[cut:]`` with ``cut`` uniform in ``1..n-1`` (Table 1)."""
    n = len(a)
    if len(b) != n:
        raise ValueError(f"parents differ in length ({n} and {len(b)} genes)")
    if n < 2:
        raise ValueError(f"crossover needs genomes of at least 2 genes, got {n}")
    cut = 1 + int(rng.random() * (n - 1))
    return a[:cut] + b[cut:]


def insert_mutation(g: Genome, rng: np.random.Generator) -> Genome:
    """Move the gene at ``j`` to just after position ``i`` (``i < j``), shifting the rest."""
    i, j = _two_points(rng, len(g))
    return _insert_at(g, i, j, ())


def inversion_mutation(g: Genome, rng: np.random.Generator) -> Genome:
    """Reverse the segment ``g[i..j]``."""
    i, j = _two_points(rng, len(g))
    return _invert_at(g, i, j, ())


def scramble_mutation(g: Genome, rng: np.random.Generator) -> Genome:
    """Shuffle the segment ``g[i..j]`` (a uniform permutation, Fisher-Yates)."""
    i, j = _two_points(rng, len(g))
    return _scramble_at(g, i, j, rng.random(j - i).tolist())


def swap_mutation(g: Genome, rng: np.random.Generator) -> Genome:
    """Exchange the genes at ``i`` and ``j``."""
    i, j = _two_points(rng, len(g))
    return _swap_at(g, i, j, ())


MUTATIONS: dict[str, Callable[[Genome, np.random.Generator], Genome]] = {
    "insert": insert_mutation,
    "inversion": inversion_mutation,
    "scramble": scramble_mutation,
    "swap": swap_mutation,
}
"""The paper's four mutations by name (Table 1)."""


def mutate(
    g: Genome,
    rng: np.random.Generator,
    ops: Sequence[Callable[[Genome, np.random.Generator], Genome]] = tuple(MUTATIONS.values()),
) -> Genome:
    """Apply one of ``ops``, drawn uniformly ("chosen randomly", §3)."""
    return ops[_index(rng, len(ops))](g, rng)


def repair(g: Genome, min_ones: int, max_ones: int, rng: np.random.Generator) -> Genome:
    """``g`` itself if it has ``min_ones..max_ones`` sensors, else a copy with random
    sensors removed (too many) or added in random empty slots (too few)."""
    if not 0 <= min_ones <= max_ones <= len(g):
        raise ValueError(f"sensor limits {min_ones}..{max_ones} do not fit {len(g)} slots")
    return _repair_with(g, min_ones, max_ones, rng.random(len(g)).tolist())


def breed(
    a: Genome,
    b: Genome,
    rng: np.random.Generator,
    *,
    crossover_prob: float,
    mutation_prob: float,
    mutations: Sequence[str],
    min_ones: int,
    max_ones: int,
) -> Genome:
    """One child of parents ``a`` and ``b`` (paper §3, Table 1).

    With ``crossover_prob`` a 1-point crossover of ``a`` and ``b`` (else a copy
    of ``a``); then with ``mutation_prob`` one of ``mutations`` drawn uniformly;
    then :func:`repair` to ``min_ones..max_ones`` sensors. The same operators as
    the single functions above, but all ``6 + 2 n`` uniforms come from one
    generator call (a fixed number per child, so runs stay reproducible).
    """
    n = len(a)
    if len(b) != n or n < 2:
        raise ValueError(f"parents must have the same length of at least 2, got {n} and {len(b)}")
    if not 1 <= min_ones <= max_ones <= n:
        raise ValueError(f"sensor limits {min_ones}..{max_ones} do not fit {n} slots")
    u = rng.random(6 + 2 * n).tolist()
    child = a
    if u[0] < crossover_prob:
        cut = 1 + int(u[1] * (n - 1))
        child = a[:cut] + b[cut:]
    if u[2] < mutation_prob:
        i, j = _pair(u[4], u[5], n)
        child = _CORES[mutations[int(u[3] * len(mutations))]](child, i, j, u[6 : 6 + n])
    return _repair_with(child, min_ones, max_ones, u[6 + n :])


def random_genome(n_slots: int, min_ones: int, max_ones: int, rng: np.random.Generator) -> Genome:
    """A random feasible genome: a sensor count uniform in ``min_ones..max_ones``, then
    that many distinct slots uniformly."""
    if not 1 <= min_ones <= max_ones <= n_slots:
        raise ValueError(f"sensor limits {min_ones}..{max_ones} do not fit {n_slots} slots")
    k = min_ones + _index(rng, max_ones - min_ones + 1)
    chosen = set(int(i) for i in rng.choice(n_slots, size=k, replace=False))
    return tuple(1 if i in chosen else 0 for i in range(n_slots))


# ----------------------------------------------------------- bit-mask twins
MUTATION_CODES: dict[str, int] = {"insert": 0, "inversion": 1, "scramble": 2, "swap": 3}
"""Small-integer codes of the mutations for :func:`breed_mask`."""


def genome_mask(g: Genome) -> int:
    """A genome as an integer, gene ``i`` in bit ``i``."""
    return sum(bit << i for i, bit in enumerate(g) if bit)


def mask_genome(mask: int, n: int) -> Genome:
    """The inverse of :func:`genome_mask` for ``n`` genes."""
    return tuple((mask >> i) & 1 for i in range(n))


def breed_mask(
    a: int,
    b: int,
    u: Sequence[float],
    n: int,
    crossover_prob: float,
    mutation_prob: float,
    codes: Sequence[int],
    min_ones: int,
    max_ones: int,
) -> int:
    """:func:`breed` on bit masks, with the child's ``6 + 2 n`` uniforms ``u`` given.

    ``breed(a, b, rng, ...)`` equals ``mask_genome(breed_mask(genome_mask(a),
    genome_mask(b), rng.random(6 + 2 n).tolist(), ...), n)`` for the same
    generator state: the same draws are used for the same decisions. Each
    mutation only rearranges genes inside ``i..j``, so a segment of equal genes
    is left as it is. ``codes`` are :data:`MUTATION_CODES` of the allowed
    mutations; the caller checks the limits (as :func:`breed` does).
    """
    child = a
    if u[0] < crossover_prob:
        low = (1 << (1 + int(u[1] * (n - 1)))) - 1
        child = (a & low) | (b & ~low)
    if u[2] < mutation_prob:
        i = int(u[4] * n)
        j = int(u[5] * (n - 1))
        if j >= i:
            j += 1
        if j < i:
            i, j = j, i
        width = j - i + 1
        ones = (1 << width) - 1
        seg = (child >> i) & ones
        if seg and seg != ones:  # a segment of equal genes is unchanged by every mutation
            code = codes[int(u[3] * len(codes))]
            if code == 3:  # swap: genes i and j differ unless both ends are equal
                if (seg ^ (seg >> (width - 1))) & 1:
                    child ^= (1 << i) | (1 << j)
            elif code == 1:  # inversion
                rev = int(format(seg, f"0{width}b")[::-1], 2)
                child = (child & ~(ones << i)) | (rev << i)
            elif code == 0:  # insert: gene j goes to i + 1, genes i+1..j-1 move up one
                mid = (seg >> 1) & ((1 << (width - 2)) - 1) if width > 2 else 0
                moved = (seg & 1) | ((seg >> (width - 1)) << 1) | (mid << 2)
                child = (child & ~(ones << i)) | (moved << i)
            else:  # scramble: Fisher-Yates on the segment, one uniform per step
                bits = [(seg >> t) & 1 for t in range(width)]
                for t in range(width - 1, 0, -1):
                    s = int(u[5 + t] * (t + 1))
                    bits[t], bits[s] = bits[s], bits[t]
                seg = 0
                for t in range(width - 1, -1, -1):
                    seg = (seg << 1) | bits[t]
                child = (child & ~(ones << i)) | (seg << i)
    k = child.bit_count()
    if min_ones <= k <= max_ones:
        return child
    if k > max_ones:
        pool, count = [t for t in range(n) if (child >> t) & 1], k - max_ones
    else:
        pool, count = [t for t in range(n) if not (child >> t) & 1], min_ones - k
    r = 6 + n
    for t in range(count):  # as _repair_with: `count` distinct slots from the pool
        child ^= 1 << pool.pop(int(u[r + t] * len(pool)))
    return child
