"""The re-run's claims, generated from the conclusive study's (docs/rerun.md, "Claims"; docs/decisions.md
D12.10, D24).

:mod:`studies.claims` defines each claim once; the re-run (``studies/rerun_blocked.py``) tests again each
conclusive claim whose two arms it runs. :func:`rerun_claims` derives those claims and
:func:`with_rerun` places them in the registry, right after the conclusive study's, so the report
lists them beside the claims they repeat.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

if TYPE_CHECKING:
    from studies.claims import Claim

__all__ = ["OTHER_PARTS", "ceiling_claims", "rerun_claims", "rerun_other_claims", "with_rerun"]

OTHER_PARTS = {
    "collisions_fall": "exploration",
    "area_rises": "exploration",
    "robust_complex": "robustness",
    "offline_faster": "offline_vs_online",
    "online_small_advantage": "offline_vs_online",
    "online_advantage_per_cell": "offline_vs_online",
}
"""The paper's other claims the re-run tests again (``studies/rerun_other_claims.py``), each with the
folder of its part under the re-run's output."""
OTHER_BUDGETS = ("scale", "paper")
"""The budgets each of them is judged at: the re-run's 10 seeds at 200 GE and its 3 seeds of their own
at the paper's 1000 GE."""


def rerun_claims(claims: Sequence[Claim]) -> tuple[Claim, ...]:
    """The re-run's claims (``studies/rerun_blocked.py``, docs/rerun.md): each conclusive claim whose two arms
    the re-run runs (:data:`studies.rerun_plan.ARMS`), as ``rerun_<key>`` of study ``rerun``, its
    statement and primary metric naming the re-run's collision rule and evolution fidelity, read from
    the same ``final.csv`` columns."""
    from studies.rerun_plan import ARMS, EVOLVE_FIDELITY, RULE

    counted = f"collisions counted by the `{RULE}` rule"
    return tuple(
        replace(
            c,
            key=f"rerun_{c.key}",
            study="rerun",
            text=f"{c.text}; re-run with {counted} (docs/collision-rule.md)",
            metric=c.metric.replace("planar fidelity", f"{EVOLVE_FIDELITY} fidelity, {counted}"),
            superseded_by="",
        )
        for c in claims
        if c.study == "conclusive" and c.a in ARMS and c.b in ARMS
    )


def rerun_other_claims(claims: Sequence[Claim], budgets: Sequence[str] = OTHER_BUDGETS) -> tuple[Claim, ...]:
    """The re-run's other claims (docs/rerun.md, "The other claims"): each claim of :data:`OTHER_PARTS`
    as ``rerun_<key>_<budget>`` of study ``rerun`` at each of ``budgets`` (:data:`OTHER_BUDGETS`; the
    smoke study passes its own), read from the same
    CSV in ``<part>/<budget>/``, made from the re-run's bests at that budget under its rule and
    fidelity."""
    from studies.rerun_plan import EVOLVE_FIDELITY, RULE

    counted = f"collisions counted by the `{RULE}` rule"
    ge = {"scale": "200 GE, 10 seeds", "paper": "the paper's 1000 GE, 3 seeds of their own"}
    originals = [c for c in claims if c.key in OTHER_PARTS]
    return tuple(
        replace(
            c,
            key=f"rerun_{c.key}_{budget}",
            study="rerun",
            text=f"{c.text}; re-run with {counted} (docs/collision-rule.md), the bests at "
            f"{ge.get(budget, f'budget {budget}')}",
            metric=f"{c.metric}; the re-run's bests, {EVOLVE_FIDELITY} fidelity, {counted}",
            source=f"{OTHER_PARTS[c.key]}/{budget}/{c.source}",
            budget=budget,
            superseded_by="",
            figure=f"{OTHER_PARTS[c.key]}/{budget}/{c.figure or _FIGURES[OTHER_PARTS[c.key]]}",
        )
        for budget in budgets
        for c in originals
    )


def ceiling_claims() -> tuple[Claim, ...]:
    """The layout claims judged at each layout's ceiling (docs/rerun.md, "The layouts at their
    ceiling"): the ceiling tables' fitness per test episode (the mean of the independent ceiling
    searches of ``ceiling/scale/episodes.csv``), paired by episode, so a layout effect is told apart
    from the GP's search."""
    from studies.claims import Claim, paired_by
    from studies.rerun_plan import EVOLVE_FIDELITY, RULE

    def read(a: str, b: str) -> Callable[[pd.DataFrame], tuple[np.ndarray, np.ndarray]]:
        def values(df: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
            return paired_by(df[df["who"] == "ceiling"], "fitness", "layout_arm", a, b, on="run")

        return values

    metric = (
        "fitness of the layout's ceiling tables (the mean of its independent ceiling searches) on each of "
        f"the re-run's 100 unseen test episodes, {EVOLVE_FIDELITY} fidelity, collisions counted by the "
        f"`{RULE}` rule (`ceiling/scale/episodes.csv`)"
    )
    made = []
    for key, text, a in (
        (
            "rerun_layout_ceiling",
            "the GA-evolved sensor layout gives a better average fitness than the uniform one (§6)",
            "paper_ga",
        ),
        (
            "rerun_our_layout_ceiling",
            "our sensor GA's layout gives a better average fitness than the uniform one (ours)",
            "our_ga",
        ),
    ):
        made.append(
            Claim(
                key,
                "rerun",
                f"{text}, each layout judged by the best table a ceiling search of its own finds, not "
                f"through the GP (whether that search dominates the GP's bests is reported beside it, "
                f"docs/rerun.md); collisions counted by the `{RULE}` rule",
                "better, shown over 1000 GE (no number)" if a == "paper_ga" else "(not in the paper)",
                metric,
                "ceiling/scale/episodes.csv",
                a,
                "uniform",
                "greater",
                "episode",
                read(a, "uniform"),
                "scale",
                figure="ceiling/scale/ceiling.png",
            )
        )
    return tuple(made)


_FIGURES = {
    "exploration": "exploration.png",
    "robustness": "robustness.png",
    "offline_vs_online": "collisions_per_minute.png",
}


def with_rerun(claims: tuple[Claim, ...]) -> tuple[Claim, ...]:
    """``claims`` with the re-run's (:func:`rerun_claims`, :func:`ceiling_claims`, then
    :func:`rerun_other_claims`) inserted right after the last conclusive one."""
    last = max(i for i, c in enumerate(claims) if c.study == "conclusive")
    mine = (*rerun_claims(claims), *ceiling_claims(), *rerun_other_claims(claims))
    return (*claims[: last + 1], *mine, *claims[last + 1 :])
