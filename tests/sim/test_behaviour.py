"""Behaviour descriptors and labels (docs/collision-rule.md, "Behaviour descriptors")."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from mkalpha_mj.evaluate.rollout import evaluate
from mkalpha_mj.sim.behaviour import controller_descriptors, episode_descriptors, label, label_frame
from mkalpha_mj.sim.episode import DESCRIPTOR_COLUMNS, motion_metrics
from mkalpha_mj.sim.simulator import Simulator
from mkalpha_mj.world.config import Scene, TaskConfig


def test_descriptors_of_hand_counts() -> None:
    """Invariant: shares are counts over decisions, the turn share the rest; unrecorded
    counts are NaN and label ``unknown``; counts that do not fit are refused."""
    d = episode_descriptors((30, 12, 50, 20, 17), 100)
    assert d == {
        "contact_share": 0.30,
        "blocked_share": 0.12,
        "forward_share": 0.50,
        "turn_share": 0.30,
        "backward_share": 0.20,
        "forward_area_cells": 17,
    }
    assert all(math.isnan(v) for v in episode_descriptors((), 100).values())
    assert label(episode_descriptors((), 100)) == "unknown"
    with pytest.raises(ValueError, match="do not fit 10 decisions"):
        episode_descriptors((0, 0, 8, 5, 1), 10)
    with pytest.raises(ValueError, match="must be 5 values"):
        episode_descriptors((1, 2), 10)


@pytest.mark.parametrize(
    ("shares", "want"),
    [
        ((0.9, 0.8, 0.0, 0.1, 0.9), "backward"),  # backward first, even against a wall
        ((0.1, 0.0, 0.1, 0.85, 0.05), "spinner"),
        ((0.6, 0.1, 0.7, 0.3, 0.0), "wall-pusher"),  # contact at a majority
        ((0.3, 0.25, 0.7, 0.3, 0.0), "wall-pusher"),  # a quarter blocked
        ((0.15, 0.02, 0.6, 0.35, 0.05), "avoider"),
        ((0.3, 0.1, 0.6, 0.35, 0.05), "mixed"),
        ((0.19, 0.05, 0.6, 0.35, 0.05), "mixed"),  # the avoider's blocked bound is strict
    ],
)
def test_labels_follow_the_stated_thresholds(shares: tuple[float, ...], want: str) -> None:
    """Invariant: the first label whose condition holds, in the doc's order."""
    names = ("contact_share", "blocked_share", "forward_share", "turn_share", "backward_share")
    assert label(dict(zip(names, shares, strict=True))) == want


def test_known_tables_get_their_labels_and_the_engine_counts_match_the_recorded_episode() -> None:
    """Invariant: backing up whatever it sees is ``backward``, turning right whatever it sees
    is ``spinner``, driving forward whatever it sees in the maze is ``wall-pusher``; each
    episode's descriptors equal those computed by hand from its recorded arrays (contact
    flags, commands, the forward-area rule of ``motion_metrics``)."""
    scene = Scene(task=TaskConfig(decisions=150))
    tables = {"backward": (3,) * 16, "spinner": (1,) * 16, "wall-pusher": (0,) * 16}
    frame = evaluate(list(tables.values()), scene, 2, "serial", seed=1)
    assert list(label_frame(frame)) == list(tables)
    sim = Simulator(scene)
    for i, table in enumerate(tables.values()):
        rows = frame[frame["controller"] == i]
        for seed, row in zip(rows["seed"], rows.to_dict(orient="records"), strict=True):
            m = sim.run(table, int(seed), full=True)
            c = m.commands
            hand = {
                "contact_share": float(np.mean(m.in_contact)),
                "forward_share": float(np.mean(c == 0)),
                "turn_share": float(np.mean((c == 1) | (c == 2))),
                "backward_share": float(np.mean(c == 3)),
                "forward_area_cells": motion_metrics(m, scene.task)["forward_area_cells"],
            }
            for k, v in hand.items():
                assert row[k] == pytest.approx(v, abs=1e-12), (k, i)
            assert row["blocked_share"] <= row["contact_share"]
    mean = controller_descriptors(frame[frame["controller"] == 2])
    assert set(mean) == set(DESCRIPTOR_COLUMNS) and mean["blocked_share"] > 0.25


def test_label_frame_groups_by_any_key() -> None:
    """Invariant: one label per group, from the group's mean descriptors."""
    rows = [
        {"arm": a, **episode_descriptors(counts, 100)}
        for a, counts in (("x", (10, 0, 60, 10, 30)), ("x", (12, 1, 62, 8, 31)), ("y", (80, 60, 90, 0, 3)))
    ]
    assert label_frame(pd.DataFrame(rows), "arm").to_dict() == {"x": "avoider", "y": "wall-pusher"}
