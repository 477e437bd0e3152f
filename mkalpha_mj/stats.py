"""Statistics of the studies' comparisons (issue 13, item 5): tests, intervals, effect sizes, verdicts.

Every study that sets two arms against each other (a layout against another,
GP against NN, offline against on-line) states one claim per comparison and
judges it with :func:`compare`:

* **Pairing.** Seeds pair when seed *s* of both arms trains on the same
  episodes with the same random streams (the studies' arms share seeds). Then
  the tests are the paired t-test (:func:`scipy.stats.ttest_rel`) and the
  Wilcoxon signed-rank test (:func:`scipy.stats.wilcoxon`), the interval is a
  paired bootstrap (seeds resampled with their pair) and the effect size is
  Cohen's dz. Only unpaired data get Welch's t-test
  (:func:`scipy.stats.ttest_ind`, ``equal_var=False``), the Mann-Whitney U test,
  an independent bootstrap of each arm and Cohen's d (pooled sd).
* **Interval.** A percentile bootstrap 95% interval of the mean difference
  ``mean(a) - mean(b)``, from a seeded :class:`numpy.random.Generator`
  (``SeedSequence([seed, 0xB007])``) and :data:`RESAMPLES` resamples unless told.
* **Verdict** (:func:`verdict`), symmetric and computed: given the claimed
  direction (``"greater"``: the claim is that ``a`` beats ``b``; ``"less"``:
  that ``a`` is below ``b``), ``agrees`` when the interval excludes 0 in the
  claimed direction, ``disagrees`` when it excludes 0 in the other, and
  ``inconclusive`` otherwise. With ``require_p=True`` a verdict other than
  ``inconclusive`` also needs the (Holm-adjusted, where a family was given)
  p-value of the primary test below ``alpha``; the studies state which they use.
* **Family.** :func:`holm` adjusts the primary tests' p-values of a family of
  claims (Holm 1979, step-down); :func:`holm_family` applies it to comparisons.
* **A12** (Vargha and Delaney 2000): P(a > b) + 0.5 P(a = b) over all pairs of
  one value of each arm (for paired data too: it describes the two samples).

Degenerate inputs never crash and never print ``nan``: NaN values are dropped
(a pair is dropped when either of its values is NaN) and counted in ``note``;
a figure that is undefined is ``None`` with the reason in ``note``, and
:func:`fmt` prints it as ``n/a (reason)``. Defined answers:

* fewer than 2 values (or pairs) in an arm: no test, no interval, no effect
  size; the verdict is ``inconclusive`` (``"n/a (1 seed)"``);
* all paired differences exactly 0 (or two identical constant arms): the
  t-test's and Wilcoxon's p are 1.0, dz (or d) is 0, the interval is [0, 0]:
  ``inconclusive``;
* differences constant but not 0 (or both arms constant, unequal): the t-test
  is undefined (p ``None``), dz / d is ``None``; the interval is the one
  difference, so the verdict follows it unless ``require_p``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, replace
from typing import Any, Literal

import numpy as np

from mkalpha_mj.seeding import tagged_rng

__all__ = [
    "ALPHA",
    "LEVEL",
    "RESAMPLES",
    "Comparison",
    "Interval",
    "TestResult",
    "a12",
    "bootstrap_ci",
    "censored_median",
    "cohen_d",
    "cohen_dz",
    "compare",
    "fmt",
    "fmt_p",
    "holm",
    "holm_family",
    "mann_whitney",
    "paired_t",
    "verdict",
    "welch",
    "wilcoxon",
]

BOOTSTRAP_TAG = 0xB007
"""The bootstrap's stream tag (:func:`mkalpha_mj.seeding.tagged_rng`)."""
RESAMPLES = 10_000
"""Bootstrap resamples of every interval unless a caller says otherwise."""
LEVEL = 0.95
"""Confidence level of the intervals."""
ALPHA = 0.05
"""Significance level of the tests (after Holm's correction across a family)."""

Values = Sequence[float] | np.ndarray
"""One arm's values: a sequence or an array of numbers."""
Direction = Literal["greater", "less"]
Verdict = Literal["agrees", "disagrees", "inconclusive"]


@dataclass(frozen=True)
class TestResult:
    """One hypothesis test (two-sided).

    Attributes:
        name: Which test (``paired t``, ``Wilcoxon signed-rank``, ``Welch t``, ``Mann-Whitney U``).
        statistic: Its statistic, or ``None`` when undefined.
        pvalue: Its two-sided p-value, or ``None`` when undefined.
        n: Values (pairs, for a paired test) it used; for unpaired tests the smaller arm.
        note: Why a figure is undefined or how a degenerate case was answered; empty otherwise.
    """

    name: str
    statistic: float | None
    pvalue: float | None
    n: int
    note: str = ""

    def to_json(self) -> dict[str, Any]:
        """A plain dict (JSON-ready; undefined figures are ``null``)."""
        return asdict(self)


@dataclass(frozen=True)
class Interval:
    """A bootstrap interval of a mean difference.

    Attributes:
        low: Lower end, or ``None`` when undefined.
        high: Upper end, or ``None`` when undefined.
        level: Confidence level (0.95).
        resamples: Bootstrap resamples drawn.
        method: ``paired percentile bootstrap`` or ``independent percentile bootstrap``.
        seed: Root seed of the resampling generator.
        note: Why it is undefined, when it is.
    """

    low: float | None
    high: float | None
    level: float
    resamples: int
    method: str
    seed: int
    note: str = ""

    @property
    def defined(self) -> bool:
        """Whether both ends are numbers."""
        return self.low is not None and self.high is not None

    def to_json(self) -> dict[str, Any]:
        """A plain dict (JSON-ready)."""
        return asdict(self)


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
        verdict: ``agrees``, ``disagrees`` or ``inconclusive`` (see :func:`verdict`).
        note: Dropped values and degenerate cases, in words.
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
        return out

    def ci_text(self, digits: int = 1) -> str:
        """``+12.3 [4.5, 20.1]``: the difference and its interval, or ``n/a (...)``."""
        if self.difference is None or not self.ci.defined:
            return fmt(None, digits, self.ci.note or self.note or "undefined")
        return f"{self.difference:+.{digits}f} [{self.ci.low:+.{digits}f}, {self.ci.high:+.{digits}f}]"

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


def fmt(value: float | None, digits: int = 1, reason: str = "undefined") -> str:
    """A number as text, or ``n/a (reason)`` when it is ``None`` or not finite (never ``nan``)."""
    if value is None or not math.isfinite(value):
        return f"n/a ({reason})" if reason else "n/a"
    return f"{value:.{digits}f}"


def fmt_p(value: float | None, reason: str = "undefined") -> str:
    """A p-value as text: three decimals, ``< 0.001`` below that, ``n/a (reason)`` when undefined."""
    if value is None or not math.isfinite(value):
        return f"n/a ({reason})" if reason else "n/a"
    return "< 0.001" if value < 0.001 else f"{value:.3f}"


# --------------------------------------------------------------------- inputs
def _clean(a: Values, b: Values, paired: bool) -> tuple[np.ndarray, np.ndarray, str]:
    x = np.asarray(a, dtype=float).ravel()
    y = np.asarray(b, dtype=float).ravel()
    if paired:
        if x.size != y.size:
            raise ValueError(f"paired data need equal lengths, got {x.size} and {y.size}")
        keep = np.isfinite(x) & np.isfinite(y)
        dropped = int(x.size - keep.sum())
        note = f"{dropped} pair(s) with a NaN dropped" if dropped else ""
        return x[keep], y[keep], note
    kx, ky = np.isfinite(x), np.isfinite(y)
    dropped = int((~kx).sum() + (~ky).sum())
    return x[kx], y[ky], f"{dropped} NaN value(s) dropped" if dropped else ""


def _few(n: int) -> str:
    return "no data" if n == 0 else "1 seed"


# ---------------------------------------------------------------------- tests
def paired_t(a: Values, b: Values) -> TestResult:
    """Paired t-test of ``a - b`` (two-sided; :func:`scipy.stats.ttest_rel`)."""
    from scipy import stats

    x, y, note = _clean(a, b, paired=True)
    d = x - y
    if d.size < 2:
        return TestResult("paired t", None, None, int(d.size), _few(d.size))
    if np.all(d == d[0]):
        if d[0] == 0:
            return TestResult("paired t", 0.0, 1.0, int(d.size), "all differences 0: p = 1")
        return TestResult("paired t", None, None, int(d.size), "constant difference: zero variance")
    r = stats.ttest_rel(x, y)
    return TestResult("paired t", float(r.statistic), float(r.pvalue), int(d.size), note)


def wilcoxon(a: Values, b: Values) -> TestResult:
    """Wilcoxon signed-rank test of ``a - b`` (two-sided, zero differences dropped; exact when small)."""
    from scipy import stats

    x, y, note = _clean(a, b, paired=True)
    d = x - y
    if d.size < 2:
        return TestResult("Wilcoxon signed-rank", None, None, int(d.size), _few(d.size))
    if np.all(d == 0):
        return TestResult("Wilcoxon signed-rank", 0.0, 1.0, int(d.size), "all differences 0: p = 1")
    r = stats.wilcoxon(x, y)
    return TestResult("Wilcoxon signed-rank", float(r.statistic), float(r.pvalue), int(d.size), note)


def welch(a: Values, b: Values) -> TestResult:
    """Welch's unequal-variance t-test (two-sided), for arms whose values do not pair."""
    from scipy import stats

    x, y, note = _clean(a, b, paired=False)
    n = int(min(x.size, y.size))
    if n < 2:
        return TestResult("Welch t", None, None, n, _few(n))
    if np.ptp(x) == 0 and np.ptp(y) == 0:
        if x[0] == y[0]:
            return TestResult("Welch t", 0.0, 1.0, n, "both arms the same constant: p = 1")
        return TestResult("Welch t", None, None, n, "both arms constant: zero variance")
    r = stats.ttest_ind(x, y, equal_var=False)
    return TestResult("Welch t", float(r.statistic), float(r.pvalue), n, note)


def mann_whitney(a: Values, b: Values) -> TestResult:
    """Mann-Whitney U test (two-sided), for arms whose values do not pair."""
    from scipy import stats

    x, y, note = _clean(a, b, paired=False)
    n = int(min(x.size, y.size))
    if n < 1 or x.size + y.size < 3:
        return TestResult("Mann-Whitney U", None, None, n, _few(n))
    if np.ptp(np.concatenate([x, y])) == 0:
        return TestResult("Mann-Whitney U", float(x.size * y.size / 2), 1.0, n, "all values equal: p = 1")
    r = stats.mannwhitneyu(x, y, alternative="two-sided")
    return TestResult("Mann-Whitney U", float(r.statistic), float(r.pvalue), n, note)


# ------------------------------------------------------------- effect sizes
def cohen_dz(a: Values, b: Values) -> float | None:
    """Cohen's dz: mean of the paired differences over their sd (ddof 1).

    ``None`` with fewer than 2 pairs or a constant non-zero difference; 0 when every difference is 0.
    """
    x, y, _ = _clean(a, b, paired=True)
    d = x - y
    if d.size < 2:
        return None
    sd = float(np.std(d, ddof=1))
    if sd == 0:
        return 0.0 if float(np.mean(d)) == 0 else None
    return float(np.mean(d)) / sd


def cohen_d(a: Values, b: Values) -> float | None:
    """Cohen's d: difference of means over the pooled sd (each arm ddof 1).

    ``None`` with fewer than 2 values in an arm or zero pooled sd with unequal means; 0 when equal.
    """
    x, y, _ = _clean(a, b, paired=False)
    if x.size < 2 or y.size < 2:
        return None
    pooled = ((x.size - 1) * np.var(x, ddof=1) + (y.size - 1) * np.var(y, ddof=1)) / (x.size + y.size - 2)
    diff = float(np.mean(x) - np.mean(y))
    if pooled == 0:
        return 0.0 if diff == 0 else None
    return diff / math.sqrt(float(pooled))


def a12(a: Values, b: Values) -> float | None:
    """Vargha-Delaney A12: P(a > b) + 0.5 P(a = b) over all pairs (one value of each arm).

    0.5 means no tendency; 1 means every ``a`` beats every ``b``. ``None`` when an arm is empty.
    """
    x, y, _ = _clean(a, b, paired=False)
    if x.size == 0 or y.size == 0:
        return None
    gt = (x[:, None] > y[None, :]).sum()
    eq = (x[:, None] == y[None, :]).sum()
    return float((gt + 0.5 * eq) / (x.size * y.size))


def censored_median(values: Values) -> float | None:
    """Median of times-to-event where NaN means "not reached within the budget" (counted as infinity).

    Runs that never reached a level are not dropped (that would average only
    the fast ones): they count as later than every run that did. Returns
    ``math.inf`` when the median falls among them (for an even count, when the
    upper of the two middle values is not reached), ``None`` for no values.
    """
    x = np.asarray(values, dtype=float).ravel()
    if x.size == 0:
        return None
    x = np.sort(np.where(np.isnan(x), np.inf, x))
    lo, hi = x[(x.size - 1) // 2], x[x.size // 2]
    if math.isinf(hi):
        return math.inf
    return float((lo + hi) / 2)


# ------------------------------------------------------------------ interval
def bootstrap_ci(
    a: Values,
    b: Values,
    *,
    paired: bool,
    resamples: int = RESAMPLES,
    level: float = LEVEL,
    seed: int = 0,
) -> Interval:
    """Percentile bootstrap interval of ``mean(a) - mean(b)``.

    Paired: the pairs are resampled together (the mean of resampled
    differences). Unpaired: each arm is resampled on its own. The generator is
    ``numpy.random.default_rng(SeedSequence([seed, 0xB007]))``, so the same
    inputs and seed give the same interval.

    Raises:
        ValueError: On fewer than 1 resample or a level outside (0, 1).
    """
    if resamples < 1:
        raise ValueError(f"resamples must be at least 1, got {resamples}")
    if not 0 < level < 1:
        raise ValueError(f"level must be in (0, 1), got {level}")
    method = "paired percentile bootstrap" if paired else "independent percentile bootstrap"
    x, y, note = _clean(a, b, paired)
    n = min(x.size, y.size)
    if n < 2:
        return Interval(None, None, level, resamples, method, seed, _few(n))
    rng = tagged_rng(seed, BOOTSTRAP_TAG)
    if paired:
        d = x - y
        means = d[rng.integers(0, d.size, size=(resamples, d.size))].mean(axis=1)
    else:
        ma = x[rng.integers(0, x.size, size=(resamples, x.size))].mean(axis=1)
        mb = y[rng.integers(0, y.size, size=(resamples, y.size))].mean(axis=1)
        means = ma - mb
    tail = (1 - level) / 2
    low, high = np.quantile(means, [tail, 1 - tail])
    return Interval(float(low), float(high), level, resamples, method, seed, note)


# ------------------------------------------------------------------- verdict
def verdict(
    ci: Interval,
    direction: Direction,
    *,
    p_value: float | None = None,
    alpha: float = ALPHA,
    require_p: bool = False,
) -> Verdict:
    """The symmetric verdict on a claim about ``mean(a) - mean(b)``.

    ``agrees`` when the interval excludes 0 on the claimed side (``greater``:
    low > 0; ``less``: high < 0), ``disagrees`` when it excludes 0 on the other
    side, ``inconclusive`` otherwise (interval touching or holding 0, or
    undefined). With ``require_p``, a p-value that is missing or not below
    ``alpha`` also makes it ``inconclusive``.

    Raises:
        ValueError: On an unknown direction.
    """
    if direction not in ("greater", "less"):
        raise ValueError(f"direction must be 'greater' or 'less', got {direction!r}")
    if not ci.defined:
        return "inconclusive"
    assert ci.low is not None and ci.high is not None
    if require_p and (p_value is None or not p_value < alpha):
        return "inconclusive"
    above, below = ci.low > 0, ci.high < 0
    if not (above or below):
        return "inconclusive"
    return "agrees" if above == (direction == "greater") else "disagrees"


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
    x, y, note = _clean(a, b, paired)
    ci = bootstrap_ci(x, y, paired=paired, resamples=resamples, level=level, seed=seed)
    if paired:
        test, rank, effect, ename = paired_t(x, y), wilcoxon(x, y), cohen_dz(x, y), "dz"
    else:
        test, rank, effect, ename = welch(x, y), mann_whitney(x, y), cohen_d(x, y), "d"
    mean_a = float(np.mean(x)) if x.size else None
    mean_b = float(np.mean(y)) if y.size else None
    diff = mean_a - mean_b if mean_a is not None and mean_b is not None else None
    v = verdict(ci, direction, p_value=test.pvalue, alpha=alpha, require_p=require_p)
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
        v = verdict(c.ci, c.direction, p_value=p, alpha=c.alpha, require_p=c.require_p)
        out.append(replace(c, p_holm=p, verdict=v))
    return out
