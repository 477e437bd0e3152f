"""The co-design landscape's layouts from the journal (docs/decisions.md D13.1, D24): which layouts are
refined, and ``layouts.csv``.

:func:`refine_sets` picks the layouts :mod:`studies.codesign_landscape` refines after screening (the
screened top by training fitness and a seeded random sample of the rest); :func:`landscape_frame` turns
the journal (:class:`~studies.codesign.work.Journal`) into one row per layout: its genome and angles,
formula (1) per sensor-GA variant, the screened, refined and wheeled scores and the ranks. Runs nothing.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import pandas as pd

from studies.codesign.summary import angles_text
from studies.codesign.work import Journal, formula_scores

__all__ = ["landscape_frame", "refine_sets"]


def refine_sets(
    args: argparse.Namespace, size: dict[str, Any], genomes: Sequence[str], journal: Journal
) -> tuple[list[str], list[str]]:
    """The screened top ``top_k`` by training fitness, and a seeded random sample of the rest."""
    screen = {g: journal.done[("screen", g)] for g in genomes}
    order = sorted(genomes, key=lambda g: (-screen[g]["train"], g))
    top = order[: size["top_k"]]
    rng = np.random.default_rng(np.random.SeedSequence(args.seed, spawn_key=(14, 1)))
    rest = [g for g in order if g not in top]
    picked = rng.choice(len(rest), size=min(size["sample"], len(rest)), replace=False)
    return top, sorted(rest[int(i)] for i in picked)


def landscape_frame(
    genomes: Sequence[str], journal: Journal, top: Sequence[str], sample: Sequence[str]
) -> pd.DataFrame:
    """``layouts.csv``: one row per layout; ``rank`` on the screened held-out fitness (every layout at
    the same budget), ``refined_rank`` among the refined ones."""
    rows = []
    formula = formula_scores(genomes)
    nan = math.nan
    for g in genomes:
        s = journal.done[("screen", g)]
        r = journal.get("refine", g)
        w = journal.get("wheeled", g)
        rows.append(
            {
                "genome": g,
                "angles": angles_text(g),
                **formula.loc[g].to_dict(),
                "screened_train": s["train"],
                "screened_heldout": s["heldout"],
                "screened_table": s["table"],
                "area": s["area"],
                "collisions": s["collisions"],
                "selected": g in top,
                "sampled": g in sample,
                "refined_train": r["train"] if r else nan,
                "refined_heldout": r["heldout"] if r else nan,
                "refined_table": r["table"] if r else "",
                "refined_area": r["area"] if r else nan,
                "refined_collisions": r["collisions"] if r else nan,
                "wheeled_heldout": w["heldout"] if w else nan,
                "screen_wall_s": s["wall_s"],
            }
        )
    frame = pd.DataFrame(rows)
    frame["rank"] = frame["screened_heldout"].rank(ascending=False, method="min").astype(int)
    frame["refined_rank"] = frame["refined_heldout"].rank(ascending=False, method="min").astype("Int64")
    return frame
