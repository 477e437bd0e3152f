"""Behaviour descriptors and labels of scored controllers (docs/collision-rule.md,
"Behaviour descriptors").

A fitness alone does not say whether a controller avoids obstacles or drives into
walls (an ``onset`` collision rule charges a robot pushing along a wall once). Every
engine records, per episode, the integer counts of
:data:`mkalpha_mj.sim.episode.BEHAVIOUR_COUNTS`; this module turns them into shares
(:func:`episode_descriptors`), averages a controller's episodes
(:func:`controller_descriptors`) and names the behaviour by the thresholds stated in
the doc (:func:`label`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import pandas as pd

from mkalpha_mj.sim.collisions import BEHAVIOUR_COUNTS

DESCRIPTOR_COLUMNS = (
    "contact_share",
    "blocked_share",
    "forward_share",
    "turn_share",
    "backward_share",
    "forward_area_cells",
)
"""The behaviour descriptors of an episode (docs/collision-rule.md, "Behaviour descriptors")."""


__all__ = [
    "LABELS",
    "SHARE_COLUMNS",
    "controller_descriptors",
    "episode_descriptors",
    "label",
    "label_frame",
]

SHARE_COLUMNS = ("contact_share", "blocked_share", "forward_share", "turn_share", "backward_share")
"""The descriptors that are shares of an episode's decisions."""

LABELS = ("backward", "spinner", "wall-pusher", "avoider", "mixed")
"""The labels, in the order :func:`label` tries them."""

BACKWARD_SHARE = 0.5
"""``backward`` at a backward share of at least this (a majority of decisions)."""
SPINNER_TURN_SHARE = 0.8
"""``spinner`` at a turn share of at least this (four decisions in five)."""
PUSHER_CONTACT_SHARE = 0.5
"""``wall-pusher`` at a contact share of at least this (a majority of decisions) ..."""
PUSHER_BLOCKED_SHARE = 0.25
"""... or a blocked share of at least this (a quarter of all decisions)."""
AVOIDER_CONTACT_SHARE = 0.2
"""``avoider`` below this contact share ..."""
AVOIDER_BLOCKED_SHARE = 0.05
"""... and below this blocked share."""


def episode_descriptors(counts: Sequence[int], decisions: int) -> dict[str, float | int]:
    """One episode's descriptors (:data:`~mkalpha_mj.sim.episode.DESCRIPTOR_COLUMNS`) from its counts.

    Args:
        counts: The episode's :data:`~mkalpha_mj.sim.episode.BEHAVIOUR_COUNTS`, or empty when not
            recorded (every descriptor is then NaN).
        decisions: Decisions the episode made.

    Raises:
        ValueError: When ``counts`` has the wrong length or exceeds ``decisions``.
    """
    if not counts:
        return dict.fromkeys(DESCRIPTOR_COLUMNS, math.nan)
    if len(counts) != len(BEHAVIOUR_COUNTS):
        raise ValueError(f"behaviour counts must be {len(BEHAVIOUR_COUNTS)} values, got {list(counts)!r}")
    contact, blocked, forward, backward, cells = (int(c) for c in counts)
    if min(contact, blocked, forward, backward, cells) < 0 or max(contact, forward + backward) > decisions:
        raise ValueError(f"behaviour counts {list(counts)!r} do not fit {decisions} decisions")
    d = max(1, int(decisions))
    return {
        "contact_share": contact / d,
        "blocked_share": blocked / d,
        "forward_share": forward / d,
        "turn_share": (decisions - forward - backward) / d,
        "backward_share": backward / d,
        "forward_area_cells": cells,
    }


def controller_descriptors(rows: pd.DataFrame) -> dict[str, float]:
    """A controller's descriptors: the means over its episodes' rows (columns
    :data:`~mkalpha_mj.sim.episode.DESCRIPTOR_COLUMNS`)."""
    return {c: float(rows[c].mean()) for c in DESCRIPTOR_COLUMNS}


def label(descriptors: Mapping[str, Any]) -> str:
    """The behaviour label of a controller's mean descriptors (docs/collision-rule.md): the first
    of ``backward``, ``spinner``, ``wall-pusher``, ``avoider`` whose condition holds, else
    ``mixed`` (``unknown`` when the descriptors were not recorded)."""
    values = [float(descriptors[c]) for c in SHARE_COLUMNS]
    if any(math.isnan(v) for v in values):
        return "unknown"
    contact, blocked, _forward, turn, backward = values
    if backward >= BACKWARD_SHARE:
        return "backward"
    if turn >= SPINNER_TURN_SHARE:
        return "spinner"
    if contact >= PUSHER_CONTACT_SHARE or blocked >= PUSHER_BLOCKED_SHARE:
        return "wall-pusher"
    if contact < AVOIDER_CONTACT_SHARE and blocked < AVOIDER_BLOCKED_SHARE:
        return "avoider"
    return "mixed"


def label_frame(frame: pd.DataFrame, by: str | Sequence[str] = "controller") -> pd.Series:
    """Each controller's label in a per-episode frame (one row per episode, grouped by ``by``)."""
    return frame.groupby(by).apply(lambda g: label(controller_descriptors(g)))
