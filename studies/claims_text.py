"""The claims' text: a claim's verdict lines in a study's summary, and an arm's behaviour beside it
(docs/studies.md, "The report's layout"; docs/collision-rule.md, "Behaviour descriptors"; docs/decisions.md
D24).

:mod:`studies.claims` defines the claims and computes their comparisons; this module writes them
out: :func:`claim_lines` is the block every study's ``summary.md`` prints for a claim (the report
reads its verdict back), :func:`behaviour_text` the one-line behaviour of an arm's bests that the
conclusive summary and the report's claims table show beside it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from mkalpha_mj.analysis import stats

if TYPE_CHECKING:
    import pandas as pd

    from mkalpha_mj.analysis import comparisons
    from studies.claims import Claim

__all__ = ["behaviour_text", "claim_lines"]


def behaviour_text(frame: pd.DataFrame, arm: str) -> str:
    """An arm's bests' behaviour labels (docs/collision-rule.md, "Behaviour descriptors") and mean
    bumper-contact share, e.g. ``avoider 8/10, wall-pusher 2/10; contact 0.15`` (``frame``: one row
    per best, columns ``arm``, ``label``, ``contact_share``; ``-`` when the arm has none); the most
    common label first, ties in :data:`mkalpha_mj.sim.behaviour.LABELS` order."""
    from mkalpha_mj.sim.behaviour import LABELS

    g = frame[frame["arm"] == arm]
    if not len(g):
        return "-"
    counts = g["label"].value_counts()
    order = [x for x in (*LABELS, "unknown") if x in counts.index]
    order.sort(key=lambda x: -int(counts[x]))
    labels = ", ".join(f"{x} {int(counts[x])}/{len(g)}" for x in order)
    return f"{labels}; contact {float(g['contact_share'].mean()):.2f}"


def claim_lines(claim: Claim, comp: comparisons.Comparison | None) -> list[str]:
    """Markdown: the claim, its primary metric, ours with the interval, the tests, effect size and verdict."""
    head = f"**Claim `{claim.key}`** ({claim.text}). Primary metric: {claim.metric}."
    if comp is None:
        return [head, "", f"Not computed: `{claim.source}` lacks the values.", ""]
    pairing = f"paired by {claim.pairing}" if claim.pairing else "unpaired"
    means = (
        f"{claim.a} {stats.fmt(comp.mean_a)} vs {claim.b} {stats.fmt(comp.mean_b)} "
        f"(n = {comp.n_a}, {pairing})"
    )
    return [
        head,
        "",
        f"- ours: {means}; difference {claim.a} - {claim.b} = {comp.ci_text()} "
        f"({comp.ci.level:.0%} {comp.ci.method}, {comp.ci.resamples:,} resamples)",
        f"- tests: {comp.test_text()}",
        f"- effect size: {comp.effect_text()}",
        f"- claimed direction: {claim.a} {'>' if claim.direction == 'greater' else '<'} {claim.b}; "
        f"verdict (interval rule, `studies.claims`): **{comp.verdict}**"
        + (f" ({comp.note})" if comp.note else ""),
        "",
    ]
