"""Seeds for every random quantity, derived from one root seed (docs/design.md, "Randomness").

Each purpose gets its own child stream of :class:`numpy.random.SeedSequence`,
and every episode's seed derives from (root, purpose, keys...), never from the
worker that runs it, so serial, process-pool and Ray backends give identical
results. The global ``random`` and ``np.random`` states are never used.

Generators are split from a root seed the one way this module gives:
:func:`split_streams` (the ``n`` children of ``SeedSequence(seed)``, e.g. the
init, breed and select streams of an evolution), :func:`child_rng` and
:func:`child_seed` (one child ``SeedSequence(seed, spawn_key=key)``, as a
generator or an integer) and :func:`tagged_rng` (``SeedSequence([seed, tag])``,
a stream of its own for one job, such as the benchmark's).
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = [
    "PURPOSES",
    "UNSEEN_PURPOSE",
    "check_seed",
    "child_rng",
    "child_seed",
    "episode_seed",
    "episode_seeds",
    "held_out_arena_seeds",
    "split_streams",
    "tagged_rng",
]

PURPOSES = {
    "task": 1,  # episodes of a dm-control Explore task
    "fitness": 2,  # the fitness episodes of an evolution run
    "evaluate": 3,  # `mkalpha evaluate` and robustness tests
    "record": 4,  # recorded episodes
    "online": 5,  # the on-line evolution's single long life
    "bench": 6,  # benchmark episodes
    "resampled": 7,  # training episodes of the `resampled` protocol, one set per generation equivalent
    "validation": 8,  # the held-out validation episodes of the `resampled` protocol
    "fidelity": 9,  # the planar-against-wheeled validation (studies/fidelity.py)
    "held_out_maze": 10,  # arena seeds of the held-out test mazes (docs/collision-rule.md)
}

UNSEEN_PURPOSE = "evaluate"
"""The seed purpose of unseen test episodes (:mod:`mkalpha_mj.evaluate.unseen`)."""

HELD_OUT_FLOOR = 2**20
"""Every held-out maze's arena seed is at least this (docs/collision-rule.md, "Held-out mazes");
the arena seeds the studies train in are small integers (0, the paper's maze), below it."""
ARENA_SEED_END = 2**31
"""One past the largest arena seed (labmaze's range, :func:`mkalpha_mj.world.arenas.build_arena`)."""


def episode_seed(root: int, purpose: str, *keys: int) -> int:
    """One 63-bit episode seed for (root, purpose, keys).

    Raises:
        ValueError: On an unknown purpose or a negative root or key.
    """
    if purpose not in PURPOSES:
        raise ValueError(f"unknown seed purpose {purpose!r}; choose one of {', '.join(PURPOSES)}")
    values = [int(root), PURPOSES[purpose], *(int(k) for k in keys)]
    if any(v < 0 for v in values):
        raise ValueError(f"seeds and keys must be non-negative, got {values}")
    state = np.random.SeedSequence(values).generate_state(1, np.uint64)[0]
    return int(state >> np.uint64(1))


def episode_seeds(root: int, purpose: str, epoch: int, runs: int) -> tuple[int, ...]:
    """The seeds of ``runs`` episodes of one epoch: ``episode_seed(root, purpose, epoch, r)``."""
    return tuple(episode_seed(root, purpose, epoch, r) for r in range(runs))


def held_out_arena_seeds(root: int, n: int) -> tuple[int, ...]:
    """The arena seeds of ``n`` held-out test mazes (docs/collision-rule.md, "Held-out mazes").

    Seed ``i`` is ``HELD_OUT_FLOOR + episode_seed(root, "held_out_maze", i) % (ARENA_SEED_END -
    HELD_OUT_FLOOR)``, skipping repeats, so every one is in ``[HELD_OUT_FLOOR, ARENA_SEED_END)``:
    never a training arena seed (those are below ``HELD_OUT_FLOOR``), and a prefix of the
    longer lists of the same root.

    Raises:
        ValueError: On a negative root or ``n``.
    """
    if isinstance(n, bool) or not isinstance(n, int) or n < 0:
        raise ValueError(f"the number of held-out mazes must be a non-negative integer, got {n!r}")
    out: list[int] = []
    i = 0
    while len(out) < n:
        s = HELD_OUT_FLOOR + episode_seed(root, "held_out_maze", i) % (ARENA_SEED_END - HELD_OUT_FLOOR)
        if s not in out:
            out.append(s)
        i += 1
    return tuple(out)


def check_seed(seed: Any, what: str = "seed") -> int:
    """``seed`` as an int, or ``ValueError`` unless it is a non-negative integer (not a bool)."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"{what} must be a non-negative integer, got {seed!r}")
    return int(seed)


def split_streams(seed: int, n: int) -> tuple[np.random.Generator, ...]:
    """``n`` independent generators, the children ``SeedSequence(seed).spawn(n)`` in order.

    Raises:
        ValueError: Unless ``seed`` is a non-negative integer.
    """
    return tuple(np.random.default_rng(s) for s in np.random.SeedSequence(check_seed(seed)).spawn(n))


def child_rng(seed: int, *key: int) -> np.random.Generator:
    """The generator of child ``key`` of ``seed``: ``SeedSequence(seed, spawn_key=key)``."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=key))


def child_seed(seed: int, *key: int) -> int:
    """A 64-bit integer seed from child ``key`` of ``seed`` (``SeedSequence(seed, spawn_key=key)``)."""
    lo, hi = np.random.SeedSequence(seed, spawn_key=key).generate_state(2, np.uint32)
    return int(lo) | int(hi) << 32


def tagged_rng(seed: int, tag: int) -> np.random.Generator:
    """A generator of its own for one job: ``SeedSequence([seed, tag])``."""
    return np.random.default_rng(np.random.SeedSequence([int(seed), tag]))
