"""The re-run's claims, generated from the conclusive study's (docs/rerun.md, "Claims"; docs/decisions.md
D12.10, D24).

:mod:`studies.claims` defines each claim once; the re-run (``studies/rerun_blocked.py``) tests again each
conclusive claim whose two arms it runs. :func:`rerun_claims` derives those claims and
:func:`with_rerun` places them in the registry, right after the conclusive study's, so the report
lists them beside the claims they repeat.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from studies.claims import Claim

__all__ = ["rerun_claims", "with_rerun"]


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


def with_rerun(claims: tuple[Claim, ...]) -> tuple[Claim, ...]:
    """``claims`` with the re-run's (:func:`rerun_claims`) inserted right after the last conclusive one."""
    last = max(i for i, c in enumerate(claims) if c.study == "conclusive")
    return (*claims[: last + 1], *rerun_claims(claims), *claims[last + 1 :])
