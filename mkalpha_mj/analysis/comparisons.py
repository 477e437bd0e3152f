"""One claim's comparison of two arms, and families of claims (docs/decisions.md D12.5).

A study states one claim per comparison of two arms and judges it with
:func:`compare`: the tests, the bootstrap and t intervals, the effect sizes and
the verdict rule of :mod:`mkalpha_mj.analysis.stats` (whose docstring gives the rules;
below :data:`~mkalpha_mj.analysis.stats.SMALL_N` values the verdict uses the wider of the
two intervals, docs/collision-rule.md "Small-n verdicts"), paired or unpaired,
in one :class:`Comparison`.

**Family.** :func:`holm` adjusts the primary tests' p-values of a family of
claims (Holm 1979, step-down); :func:`holm_family` applies it to comparisons.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np

from mkalpha_mj.analysis.stats import (
    ALPHA,
    LEVEL,
    RESAMPLES,
    Direction,
    Interval,
    TestResult,
    Values,
    Verdict,
    a12,
    bootstrap_ci,
    clean_values,
    cohen_d,
    cohen_dz,
    fmt,
    fmt_p,
    mann_whitney,
    paired_t,
    t_interval,
    verdict,
    verdict_interval,
    welch,
    wilcoxon,
)

__all__ = ["Comparison", "compare", "holm", "holm_family"]


@dataclass(frozen=True)
class Comparison:
    """Arm ``a`` against arm ``b`` on one metric, and the verdict on a claim about them.

    Attributes:
        a: Name of arm ``a``.
        b: Name of arm ``b``.
        metric: The metric compared (the claim's primary metric).
        direction: The claim: ``greater`` (``a`` above ``b``) or ``less``.
        paired: Whether values pair (seed by seed).
        n_a: Values of ``a`` used (after dropping NaN).
        n_b: Values of ``b`` used.
        mean_a: Mean of ``a`` (``None`` when it has no value).
        mean_b: Mean of ``b``.
        difference: ``mean_a - mean_b`` (for paired data the mean of the differences, the same number).
        ci: Bootstrap interval of the difference.
        test: The primary test (paired t, or Welch t when unpaired); its p-value is the one Holm adjusts.
        rank_test: The rank test beside it (Wilcoxon signed-rank, or Mann-Whitney U).
        effect: Cohen's dz (paired) or d (unpaired), ``None`` when undefined.
        effect_name: ``dz`` or ``d``.
        a12: Vargha-Delaney A12 of ``a`` over ``b`` (``None`` when an arm is empty).
        p_holm: The primary test's Holm-adjusted p-value in its family, when one was applied.
        alpha: Significance level used when ``require_p``.
        require_p: Whether the verdict also needs the (adjusted) p-value below ``alpha``.
        verdict: ``agrees``, ``disagrees`` or ``inconclusive`` (see :func:`verdict`), from
            :attr:`verdict_ci`.
        note: Dropped values and degenerate cases, in words.
        t_ci: The t interval of the difference (paired t, or Welch), beside ``ci``.
        verdict_from: Which interval the verdict used: ``bootstrap``, or ``t`` when fewer than
            :data:`~mkalpha_mj.analysis.stats.SMALL_N` values and the t interval is the wider.
    """

    a: str
    b: str
    metric: str
    direction: Direction
    paired: bool
    n_a: int
    n_b: int
    mean_a: float | None
    mean_b: float | None
    difference: float | None
    ci: Interval
    test: TestResult
    rank_test: TestResult
    effect: float | None
    effect_name: str
    a12: float | None
    p_holm: float | None
    alpha: float
    require_p: bool
    verdict: Verdict
    note: str = ""
    t_ci: Interval | None = None
    verdict_from: str = "bootstrap"

    @property
    def verdict_ci(self) -> Interval:
        """The interval the verdict was taken from (``ci`` or ``t_ci``)."""
        return self.t_ci if self.verdict_from == "t" and self.t_ci is not None else self.ci

    @property
    def p_value(self) -> float | None:
        """The p-value the verdict may require: Holm-adjusted when a family was applied, else raw."""
        return self.p_holm if self.p_holm is not None else self.test.pvalue

    def to_json(self) -> dict[str, Any]:
        """A plain dict (JSON-ready; undefined figures are ``null``)."""
        out = asdict(self)
        out["ci"] = self.ci.to_json()
        out["test"] = self.test.to_json()
        out["rank_test"] = self.rank_test.to_json()
        out["t_ci"] = self.t_ci.to_json() if self.t_ci is not None else None
        return out

    def ci_text(self, digits: int = 1) -> str:
        """``+12.3 [4.5, 20.1]``: the difference and its interval, or ``n/a (...)``."""
        if self.difference is None or not self.ci.defined:
            return fmt(None, digits, self.ci.note or self.note or "undefined")
        return f"{self.difference:+.{digits}f} [{self.ci.low:+.{digits}f}, {self.ci.high:+.{digits}f}]"

    def t_text(self, digits: int = 1) -> str:
        """``t [4.1, 20.5]``: the t interval, and ``(verdict)`` when the verdict was taken from it."""
        t = self.t_ci
        if t is None or not t.defined:
            return fmt(None, digits, t.note if t is not None and t.note else "undefined")
        used = " (verdict)" if self.verdict_from == "t" else ""
        return f"t [{t.low:+.{digits}f}, {t.high:+.{digits}f}]{used}"

    def test_text(self) -> str:
        """The primary and rank tests' p-values (and Holm's), in words."""
        parts = [f"{self.test.name} p {_eq(fmt_p(self.test.pvalue, self.test.note))}"]
        if self.p_holm is not None:
            parts.append(f"Holm p {_eq(fmt_p(self.p_holm))}")
        parts.append(f"{self.rank_test.name} p {_eq(fmt_p(self.rank_test.pvalue, self.rank_test.note))}")
        return "; ".join(parts)

    def effect_text(self) -> str:
        """Cohen's dz / d and A12, in words."""
        return (
            f"{self.effect_name} = {fmt(self.effect, 2, 'zero variance' if self.n_a > 1 else '1 seed')}, "
            f"A12 = {fmt(self.a12, 2, 'no data')}"
        )


def _eq(text: str) -> str:
    return text if text.startswith("<") else f"= {text}"


def compare(
    a: Values,
    b: Values,
    *,
    paired: bool,
    direction: Direction = "greater",
    names: tuple[str, str] = ("a", "b"),
    metric: str = "",
    resamples: int = RESAMPLES,
    level: float = LEVEL,
    seed: int = 0,
    alpha: float = ALPHA,
    require_p: bool = False,
) -> Comparison:
    """Everything about ``a`` against ``b`` on one metric, and the verdict on the claim ``direction``.

    Args:
        a: Arm ``a``'s values (one per seed).
        b: Arm ``b``'s values; with ``paired``, ``b[i]`` pairs with ``a[i]``.
        paired: Whether the values pair (same seed, same episodes, same random streams).
        direction: The claim: ``greater`` (``a`` above ``b``) or ``less``.
        names: The arms' names, for the text.
        metric: The metric's name, for the text.
        resamples: Bootstrap resamples.
        level: Confidence level.
        seed: Root seed of the bootstrap.
        alpha: Significance level for ``require_p``.
        require_p: Whether the verdict also needs the primary test's p-value below ``alpha``.
    """
    x, y, note = clean_values(a, b, paired)
    ci = bootstrap_ci(x, y, paired=paired, resamples=resamples, level=level, seed=seed)
    t_ci = t_interval(x, y, paired=paired, level=level)
    used = verdict_interval(ci, t_ci, int(min(x.size, y.size)))
    verdict_from = "t" if used is t_ci else "bootstrap"
    if paired:
        test, rank, effect, ename = paired_t(x, y), wilcoxon(x, y), cohen_dz(x, y), "dz"
    else:
        test, rank, effect, ename = welch(x, y), mann_whitney(x, y), cohen_d(x, y), "d"
    mean_a = float(np.mean(x)) if x.size else None
    mean_b = float(np.mean(y)) if y.size else None
    diff = mean_a - mean_b if mean_a is not None and mean_b is not None else None
    v = verdict(used, direction, p_value=test.pvalue, alpha=alpha, require_p=require_p)
    return Comparison(
        names[0],
        names[1],
        metric,
        direction,
        paired,
        int(x.size),
        int(y.size),
        mean_a,
        mean_b,
        diff,
        ci,
        test,
        rank,
        effect,
        ename,
        a12(x, y),
        None,
        alpha,
        require_p,
        v,
        note,
        t_ci,
        verdict_from,
    )


# -------------------------------------------------------------------- family
def holm(pvalues: Sequence[float | None]) -> list[float | None]:
    """Holm's step-down adjusted p-values (Holm 1979), in the input order.

    The i-th smallest of the m defined p-values becomes
    ``max_{j <= i} min(1, (m - j + 1) p_(j))``. ``None`` (an undefined test)
    stays ``None`` and does not count in m.
    """
    idx = [i for i, p in enumerate(pvalues) if p is not None and math.isfinite(p)]
    m = len(idx)
    out: list[float | None] = [None] * len(pvalues)
    running = 0.0
    for rank, i in enumerate(sorted(idx, key=lambda k: float(pvalues[k]))):  # type: ignore[arg-type]
        p = float(pvalues[i])  # type: ignore[arg-type]
        running = max(running, min(1.0, (m - rank) * p))
        out[i] = running
    return out


def holm_family(comparisons: Sequence[Comparison]) -> list[Comparison]:
    """The comparisons with their primary tests' Holm-adjusted p-values set and verdicts recomputed.

    A verdict changes only for comparisons made with ``require_p`` (the others
    judge by the interval alone, and keep the adjusted p-value for the record).
    """
    adjusted = holm([c.test.pvalue for c in comparisons])
    out = []
    for c, p in zip(comparisons, adjusted, strict=True):
        v = verdict(c.verdict_ci, c.direction, p_value=p, alpha=c.alpha, require_p=c.require_p)
        out.append(replace(c, p_holm=p, verdict=v))
    return out
