"""The seed helpers of :mod:`mkalpha_mj.world.seeding` (docs/design.md, "Randomness").

Each helper is a name for one fixed ``SeedSequence`` input, so that a run's streams are
the ones its committed results were made with: the values here are numpy's own.
"""

from __future__ import annotations

import numpy as np
import pytest

from mkalpha_mj.world import seeding


def test_split_streams_are_the_children_of_the_root_seed_in_order() -> None:
    """``split_streams(seed, n)`` draws exactly what ``SeedSequence(seed).spawn(n)`` generators draw."""
    got = [g.integers(0, 2**62, size=4).tolist() for g in seeding.split_streams(7, 3)]
    want = [
        np.random.default_rng(s).integers(0, 2**62, size=4).tolist()
        for s in np.random.SeedSequence(7).spawn(3)
    ]
    assert got == want
    assert len(set(map(tuple, got))) == 3


def test_child_rng_and_child_seed_use_the_spawn_key() -> None:
    """``child_rng(seed, *key)`` is child ``key``; child ``(i,)`` is the ``i``-th split stream."""
    assert seeding.child_rng(3, 0).random() == seeding.split_streams(3, 2)[0].random()
    lo, hi = np.random.SeedSequence(3, spawn_key=(1, 2)).generate_state(2, np.uint32)
    assert seeding.child_seed(3, 1, 2) == int(lo) | int(hi) << 32
    assert seeding.child_seed(3, 1, 2) != seeding.child_seed(3, 2, 1)


def test_tagged_rng_is_seed_and_tag() -> None:
    """``tagged_rng(seed, tag)`` is ``default_rng([seed, tag])``."""
    assert seeding.tagged_rng(5, 12).random() == np.random.default_rng([5, 12]).random()


@pytest.mark.parametrize("bad", [-1, True, 1.5, "3", None])
def test_check_seed_rejects_all_but_non_negative_integers(bad: object) -> None:
    """A bad seed is a ValueError that names it; ``split_streams`` checks the same way."""
    with pytest.raises(ValueError, match="seed must be a non-negative integer"):
        seeding.check_seed(bad)
    with pytest.raises(ValueError, match="seed must be a non-negative integer"):
        seeding.split_streams(bad, 3)  # type: ignore[arg-type]
    assert seeding.check_seed(np.int64(4)) == 4
