"""Seeds for every random quantity, derived from one root seed (DESIGN.md, "Randomness").

Each purpose gets its own child stream of :class:`numpy.random.SeedSequence`,
and every episode's seed derives from (root, purpose, keys...), never from the
worker that runs it, so serial, process-pool and Ray backends give identical
results. The global ``random`` and ``np.random`` states are never used.
"""

from __future__ import annotations

import numpy as np

__all__ = ["PURPOSES", "episode_seed", "episode_seeds"]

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
}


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
