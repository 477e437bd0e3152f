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
all of them (:func:`mkalpha_mj.analysis.comparisons.holm_family`). A claim's lines in a summary
(:func:`studies.claims_text.claim_lines`) and the re-run's claims generated from the conclusive
study's (:mod:`studies.claims_rerun`) are in the modules beside this one (docs/decisions.md D24).

**Verdict rule** (:func:`mkalpha_mj.analysis.stats.verdict`): ``agrees`` when the
bootstrap 95% interval of the mean difference (``a - b``, 10,000 resamples,
seed 0; paired when the values pair) excludes 0 in the claimed direction,
``disagrees`` when it excludes 0 in the other, ``inconclusive`` otherwise. The
p-values (the paired t-test's, Holm-adjusted across the report's claims) are
given beside it, but the verdict does not require them (``require_p=False``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from mkalpha_mj.analysis import comparisons, stats
from studies.claims_rerun import with_rerun

__all__ = [
    "CLAIMS",
    "MIN_VALUES",
    "Claim",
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
"""Every claim the studies judge, in report order (the re-run's, :func:`studies.claims_rerun.rerun_claims`,
right after the conclusive study's)."""


CLAIMS = with_rerun(CLAIMS)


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
