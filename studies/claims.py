"""The paper's claims as computed comparisons: one definition per claim (docs/studies.md).

Study code, beside the study specs (:mod:`studies.registry`): each claim names a study folder
and the CSV columns it reads. The statistics are the library's (:mod:`mkalpha_mj.analysis.comparisons`,
:mod:`mkalpha_mj.analysis.stats`).

Each :class:`Claim` names the study that tests it, the paper's figure, its one
primary metric, the two arms, the claimed direction and how the values pair;
:func:`evaluate_claim` reads the study's own CSV (never re-simulating) and
returns a :class:`mkalpha_mj.analysis.comparisons.Comparison`. The studies' summaries and
``studies/report.py`` use the same definitions, so a claim's verdict is the
same number wherever it is printed; the report adds Holm's correction across
all of them (:func:`mkalpha_mj.analysis.comparisons.holm_family`).

**Verdict rule** (:func:`mkalpha_mj.analysis.stats.verdict`): ``agrees`` when the
bootstrap 95% interval of the mean difference (``a - b``, 10,000 resamples,
seed 0; paired when the values pair) excludes 0 in the claimed direction,
``disagrees`` when it excludes 0 in the other, ``inconclusive`` otherwise. The
p-values (the paired t-test's, Holm-adjusted across the report's claims) are
given beside it, but the verdict does not require them (``require_p=False``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from mkalpha_mj.analysis import comparisons, stats

__all__ = [
    "CLAIMS",
    "MIN_VALUES",
    "Claim",
    "behaviour_text",
    "claim_lines",
    "claims_of",
    "evaluate_claim",
    "paired_by",
]


@dataclass(frozen=True)
class Claim:
    """One claim of the paper, as a comparison of two arms on one primary metric.

    Attributes:
        key: Short name.
        study: The study folder under ``logs/`` that tests it.
        text: The claim in the paper's words (shortened).
        paper: The paper's figure for it (its number, or what it shows).
        metric: The primary metric, in words (named in the study's ``config.json``).
        source: The study's CSV the values come from.
        a: Arm ``a``'s name.
        b: Arm ``b``'s name.
        direction: ``greater`` (claim: ``a`` above ``b``) or ``less``.
        pairing: How values pair (``seed``, ``episode``), or ``""`` when they do not.
        values: Reads ``(a, b)`` from the source frame; paired values aligned.
        budget: The run budget the claim is judged at, when the study runs several (the
            conclusive study's ``scale`` and ``paper``); ``""``: the study's own budget.
        superseded_by: The key of a claim that tests the same statement at a larger budget and
            more seeds (the report says so beside the verdict), or ``""``.
        figure: The study's committed figure that shows the claim (relative to the study folder);
            ``""``: the first of the study's figures (:attr:`studies.registry.Study.figures`).
    """

    key: str
    study: str
    text: str
    paper: str
    metric: str
    source: str
    a: str
    b: str
    direction: stats.Direction
    pairing: str
    values: Callable[[pd.DataFrame], tuple[np.ndarray, np.ndarray]]
    budget: str = ""
    superseded_by: str = ""
    figure: str = ""

    def to_json(self) -> dict[str, Any]:
        """The claim's definition (without the reader), for a study's ``config.json``."""
        return {
            "key": self.key,
            "text": self.text,
            "paper": self.paper,
            "primary_metric": self.metric,
            "source": self.source,
            "a": self.a,
            "b": self.b,
            "direction": self.direction,
            "paired_by": self.pairing or "unpaired",
            **({"budget": self.budget} if self.budget else {}),
        }


def paired_by(
    frame: pd.DataFrame, value: str, arm_col: str, a: str, b: str, on: str = "seed"
) -> tuple[np.ndarray, np.ndarray]:
    """``value`` of arms ``a`` and ``b`` matched on ``on`` (seed or episode), as two aligned arrays.

    Rows of arm ``a`` are those with ``frame[arm_col] == a``; several rows of one
    arm and ``on`` value (the pooled bests of one episode) are averaged; a value
    missing on one side is NaN (and :func:`mkalpha_mj.analysis.comparisons.compare` drops the pair).
    """
    sub = frame[frame[arm_col].isin([a, b])]
    table = sub.groupby([on, arm_col])[value].mean().unstack(arm_col)
    for arm in (a, b):
        if arm not in table.columns:
            table[arm] = np.nan
    return table[a].to_numpy(dtype=float), table[b].to_numpy(dtype=float)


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


def _layout(df: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
    return paired_by(df, "unseen_fitness", "arm", "paper_ga", "uniform")


def _gp_nn(df: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
    return paired_by(df, "maze_fitness", "arm", "gp", "nn")


def _first_last(col: str) -> Callable[[pd.DataFrame], tuple[np.ndarray, np.ndarray]]:
    def read(df: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
        d = df.sort_values("seed")
        return d[f"{col}_last"].to_numpy(dtype=float), d[f"{col}_first"].to_numpy(dtype=float)

    return read


def _robust(df: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
    sub = df[(df["scenario"] == "complex") & (df["arm"] == "paper_ga")]
    return paired_by(sub, "fitness", "group", "gp_paper_ga", "hand_reactive", on="run")


def _lives(col: str, a: str, b: str) -> Callable[[pd.DataFrame], tuple[np.ndarray, np.ndarray]]:
    def read(df: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
        d = df.copy()
        if col == "collisions_per_100_cells":
            d[col] = 100 * d["collisions"] / d["area_cells"].where(d["area_cells"] > 0)
        return paired_by(d, col, "method", a, b)

    return read


def _at(budget: str, a: str, b: str) -> Callable[[pd.DataFrame], tuple[np.ndarray, np.ndarray]]:
    def read(df: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
        return paired_by(df[df["budget"].astype(str) == budget], "test_fitness", "arm", a, b)

    return read


def _scale(a: str, b: str) -> Callable[[pd.DataFrame], tuple[np.ndarray, np.ndarray]]:
    return _at("scale", a, b)


def _paper(a: str, b: str) -> Callable[[pd.DataFrame], tuple[np.ndarray, np.ndarray]]:
    return _at("paper", a, b)


_SCALE_METRIC = (
    "fitness of each seed's best on 100 unseen maze episodes, planar fidelity (`final.csv` "
    "test_fitness, budget scale: 200 GE)"
)
_PAPER_METRIC = (
    "fitness of each seed's best on 100 unseen maze episodes, planar fidelity (`final.csv` "
    "test_fitness, budget paper: the paper's 1000 GE)"
)

CLAIMS: tuple[Claim, ...] = (
    Claim(
        "layout_scale",
        "conclusive",
        "the GA-evolved sensor layout gives a better average fitness than the uniform one (§6), at 200 GE",
        "better, shown over 1000 GE (no number)",
        _SCALE_METRIC,
        "final.csv",
        "gp_paper_ga",
        "gp_uniform",
        "greater",
        "seed",
        _scale("gp_paper_ga", "gp_uniform"),
        "scale",
    ),
    Claim(
        "our_layout_scale",
        "conclusive",
        "our sensor GA's layout gives a better average fitness than the uniform one (ours, §3 with "
        "our fitness variant), at 200 GE",
        "(not in the paper)",
        _SCALE_METRIC,
        "final.csv",
        "gp_our_ga",
        "gp_uniform",
        "greater",
        "seed",
        _scale("gp_our_ga", "gp_uniform"),
        "scale",
    ),
    Claim(
        "gp_vs_nn_scale",
        "conclusive",
        "GP gives a better control strategy than the evolved neural controller (§7, Fig. 3b), at 200 GE",
        "GP above NN over 1000 GE (curves, no number)",
        _SCALE_METRIC,
        "final.csv",
        "gp_paper_ga",
        "nn_paper_ga",
        "greater",
        "seed",
        _scale("gp_paper_ga", "nn_paper_ga"),
        "scale",
    ),
    Claim(
        "layout_strong_scale",
        "conclusive",
        "the GA-evolved sensor layout gives a better average fitness than the uniform one (§6), "
        "under our stronger GP search (population 100, reseeding after 200 evaluations without a new "
        "best, no repeated tables), at 200 GE",
        "better, shown over 1000 GE (no number)",
        _SCALE_METRIC,
        "final.csv",
        "gp_paper_ga_strong",
        "gp_uniform_strong",
        "greater",
        "seed",
        _scale("gp_paper_ga_strong", "gp_uniform_strong"),
        "scale",
    ),
    Claim(
        "protocol_scale",
        "conclusive",
        "training on fresh episodes every generation equivalent, the best chosen on held-out "
        "validation episodes (our `resampled` protocol), gives bests that do better on unseen episodes "
        "than the paper's 10 fixed training episodes (ours, docs/decisions.md D12.2: overfitting), "
        "paper layout, "
        "at 200 GE",
        "(not in the paper)",
        _SCALE_METRIC,
        "final.csv",
        "gp_paper_ga_resampled",
        "gp_paper_ga",
        "greater",
        "seed",
        _scale("gp_paper_ga_resampled", "gp_paper_ga"),
        "scale",
    ),
    Claim(
        "layout_paper",
        "conclusive",
        "the GA-evolved sensor layout gives a better average fitness than the uniform one (§6), "
        "at the paper's 1000 GE",
        "better, shown over 1000 GE (no number)",
        _PAPER_METRIC,
        "final.csv",
        "gp_paper_ga",
        "gp_uniform",
        "greater",
        "seed",
        _paper("gp_paper_ga", "gp_uniform"),
        "paper",
    ),
    Claim(
        "our_layout_paper",
        "conclusive",
        "our sensor GA's layout gives a better average fitness than the uniform one (ours, §3 with "
        "our fitness variant), at the paper's 1000 GE",
        "(not in the paper)",
        _PAPER_METRIC,
        "final.csv",
        "gp_our_ga",
        "gp_uniform",
        "greater",
        "seed",
        _paper("gp_our_ga", "gp_uniform"),
        "paper",
    ),
    Claim(
        "gp_vs_nn_paper",
        "conclusive",
        "GP gives a better control strategy than the evolved neural controller (§7, Fig. 3b), "
        "at the paper's 1000 GE",
        "GP above NN over 1000 GE (curves, no number)",
        _PAPER_METRIC,
        "final.csv",
        "gp_paper_ga",
        "nn_paper_ga",
        "greater",
        "seed",
        _paper("gp_paper_ga", "nn_paper_ga"),
        "paper",
    ),
    Claim(
        "layout",
        "gp_layout_vs_uniform",
        "the GA-evolved sensor layout gives a better average fitness than the uniform one (§6)",
        "better, shown over 1000 GE (no number)",
        "fitness of each seed's best on unseen maze episodes (`final.csv` unseen_fitness; 20 at quick)",
        "final.csv",
        "paper_ga",
        "uniform",
        "greater",
        "seed",
        _layout,
        superseded_by="layout_scale",
        figure="unseen.png",
    ),
    Claim(
        "gp_vs_nn",
        "gp_vs_nn",
        "GP gives a better control strategy than the evolved neural controller (§7, Fig. 3b)",
        "GP above NN over 1000 GE (curves, no number)",
        "fitness of each seed's best on unseen maze episodes (`test.csv` maze_fitness)",
        "test.csv",
        "gp",
        "nn",
        "greater",
        "seed",
        _gp_nn,
        superseded_by="gp_vs_nn_scale",
        figure="fitness.png",
    ),
    Claim(
        "collisions_fall",
        "gp_exploration",
        "collisions become more and more infrequent over the generations (§7, Fig. 3a)",
        "falling curve (no number)",
        "the best's collisions per training episode, last GE minus first GE, per seed",
        "trend.csv",
        "last GE",
        "first GE",
        "less",
        "seed",
        _first_last("collisions"),
        figure="exploration.png",
    ),
    Claim(
        "area_rises",
        "gp_exploration",
        "a greater area is explored over the generations; best area 254 in 600 steps (§7, Fig. 3a)",
        "254 (unit not given)",
        "the best's area (2 cm cells) per training episode, last GE minus first GE, per seed",
        "trend.csv",
        "last GE",
        "first GE",
        "greater",
        "seed",
        _first_last("area"),
        figure="exploration.png",
    ),
    Claim(
        "robust_complex",
        "gp_robustness",
        "the evolved controller is robust in a completely different environment (§8)",
        "robust (no number)",
        "fitness in the complex arena: mean of the paper layout's GP bests against the hand-written "
        "reactive rule, per episode",
        "episodes.csv",
        "gp_paper_ga",
        "hand_reactive",
        "greater",
        "episode",
        _robust,
    ),
    Claim(
        "offline_faster",
        "offline_vs_online",
        "the offline GP converges much faster than on-line evolution (§7)",
        "on-line good only after 40-60 min",
        "collisions per minute over a life's first 10 minutes",
        "lives.csv",
        "offline",
        "online",
        "less",
        "seed",
        _lives("first10_rate", "offline", "online"),
    ),
    Claim(
        "online_small_advantage",
        "offline_vs_online",
        "the converged on-line controller keeps a (small) advantage over the offline one (§7)",
        "small advantage (no number)",
        "collisions per minute over a life's last 10 minutes",
        "lives.csv",
        "online",
        "offline",
        "less",
        "seed",
        _lives("converged_rate", "online", "offline"),
    ),
    Claim(
        "online_advantage_per_cell",
        "offline_vs_online",
        "the same advantage, per area explored (docs/decisions.md D12.3: the rate per minute "
        "rewards standing still)",
        "(not in the paper)",
        "collisions per 100 cells explored over the whole life",
        "lives.csv",
        "online",
        "offline",
        "less",
        "seed",
        _lives("collisions_per_100_cells", "online", "offline"),
    ),
)
"""Every claim the studies judge, in report order (the re-run's, :func:`rerun_claims`, right after the
conclusive study's)."""


def rerun_claims(claims: Sequence[Claim]) -> tuple[Claim, ...]:
    """The re-run's claims (``studies/rerun.py``, docs/rerun.md): each conclusive claim whose two arms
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


def _with_rerun(claims: tuple[Claim, ...]) -> tuple[Claim, ...]:
    last = max(i for i, c in enumerate(claims) if c.study == "conclusive")
    return (*claims[: last + 1], *rerun_claims(claims), *claims[last + 1 :])


CLAIMS = _with_rerun(CLAIMS)


MIN_VALUES = 2
"""Values per arm (pairs, when they pair) a claim needs before the report gives it a verdict: a
claim whose arms have not run is not computed, never called inconclusive."""


def claims_of(study: str) -> list[Claim]:
    """The claims a study tests."""
    return [c for c in CLAIMS if c.study == study]


def evaluate_claim(
    claim: Claim, study_dir: Path, frame: pd.DataFrame | None = None
) -> comparisons.Comparison | None:
    """The claim's comparison from the study's CSV (``frame`` if given), or ``None`` when it is missing."""
    if frame is None:
        path = Path(study_dir) / claim.source
        if not path.is_file():
            return None
        frame = pd.read_csv(path)
    try:
        a, b = claim.values(frame)
    except KeyError:
        return None
    return comparisons.compare(
        a,
        b,
        paired=bool(claim.pairing),
        direction=claim.direction,
        names=(claim.a, claim.b),
        metric=claim.metric,
    )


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
