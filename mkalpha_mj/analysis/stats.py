"""Statistics of the studies' comparisons (docs/decisions.md D12.5): tests, intervals, effect sizes, verdicts.

Every study that sets two arms against each other (a layout against another,
GP against NN, offline against on-line) states one claim per comparison and
judges it with :func:`mkalpha_mj.analysis.comparisons.compare`, which puts together
what this module computes:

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
* **t interval** (:func:`t_interval`), reported beside the bootstrap one: the
  Student t interval of the mean paired difference, or Welch's interval of
  the difference of means (Welch-Satterthwaite degrees of freedom).
* **Small n** (docs/collision-rule.md, "Small-n verdicts"): with fewer than
  :data:`SMALL_N` (6) values (pairs; for unpaired data the smaller arm) the
  percentile bootstrap is too narrow (at n = 3 it excludes 0 whenever the
  three differences share a sign), so the verdict is taken from the *wider* of
  the bootstrap and t intervals (:func:`verdict_interval`); from 6 on, from the
  bootstrap interval.
* **Verdict** (:func:`verdict`), symmetric and computed: given the claimed
  direction (``"greater"``: the claim is that ``a`` beats ``b``; ``"less"``:
  that ``a`` is below ``b``), ``agrees`` when the interval excludes 0 in the
  claimed direction, ``disagrees`` when it excludes 0 in the other, and
  ``inconclusive`` otherwise. With ``require_p=True`` a verdict other than
  ``inconclusive`` also needs the (Holm-adjusted, where a family was given)
  p-value of the primary test below ``alpha``; the studies state which they use.
* **Family.** Holm's correction of a family of claims is
  :mod:`mkalpha_mj.analysis.comparisons`' (:func:`~mkalpha_mj.analysis.comparisons.holm`).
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
from dataclasses import asdict, dataclass
from typing import Any, Literal

import numpy as np

from mkalpha_mj.world.seeding import tagged_rng

__all__ = [
    "ALPHA",
    "LEVEL",
    "RESAMPLES",
    "SMALL_N",
    "Interval",
    "TestResult",
    "a12",
    "bootstrap_ci",
    "censored_median",
    "clean_values",
    "cohen_d",
    "cohen_dz",
    "fmt",
    "fmt_p",
    "mann_whitney",
    "paired_t",
    "t_interval",
    "verdict",
    "verdict_interval",
    "welch",
    "wilcoxon",
]

BOOTSTRAP_TAG = 0xB007
"""The bootstrap's stream tag (:func:`mkalpha_mj.world.seeding.tagged_rng`)."""
RESAMPLES = 10_000
"""Bootstrap resamples of every interval unless a caller says otherwise."""
LEVEL = 0.95
"""Confidence level of the intervals."""
ALPHA = 0.05
"""Significance level of the tests (after Holm's correction across a family)."""
SMALL_N = 6
"""Below this many values (pairs) the verdict uses the wider of the bootstrap and t intervals
(docs/collision-rule.md, "Small-n verdicts")."""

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
    """An interval of a mean difference (bootstrap, or t).

    Attributes:
        low: Lower end, or ``None`` when undefined.
        high: Upper end, or ``None`` when undefined.
        level: Confidence level (0.95).
        resamples: Bootstrap resamples drawn (0 for a t interval).
        method: ``paired percentile bootstrap``, ``independent percentile bootstrap``,
            ``paired t`` or ``Welch t``.
        seed: Root seed of the resampling generator (0 for a t interval).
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

    @property
    def width(self) -> float:
        """``high - low``; infinite when undefined."""
        if self.low is None or self.high is None:
            return math.inf
        return self.high - self.low

    def to_json(self) -> dict[str, Any]:
        """A plain dict (JSON-ready)."""
        return asdict(self)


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
def clean_values(a: Values, b: Values, paired: bool) -> tuple[np.ndarray, np.ndarray, str]:
    """The finite values of both arms (a pair is dropped when either value is NaN), and a note."""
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

    x, y, note = clean_values(a, b, paired=True)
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

    x, y, note = clean_values(a, b, paired=True)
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

    x, y, note = clean_values(a, b, paired=False)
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

    x, y, note = clean_values(a, b, paired=False)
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
    x, y, _ = clean_values(a, b, paired=True)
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
    x, y, _ = clean_values(a, b, paired=False)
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
    x, y, _ = clean_values(a, b, paired=False)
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
    x, y, note = clean_values(a, b, paired)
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


def t_interval(a: Values, b: Values, *, paired: bool, level: float = LEVEL) -> Interval:
    """Student t interval of ``mean(a) - mean(b)``: paired, ``mean(d) +- t * sd(d) / sqrt(n)``
    with ``n - 1`` degrees of freedom; unpaired, Welch's interval with Welch-Satterthwaite
    degrees of freedom. Undefined (``None`` ends) with fewer than 2 values (pairs) in an arm;
    zero variance gives the zero-width interval at the difference.

    Raises:
        ValueError: On a level outside (0, 1).
    """
    from scipy import stats

    if not 0 < level < 1:
        raise ValueError(f"level must be in (0, 1), got {level}")
    method = "paired t" if paired else "Welch t"
    x, y, note = clean_values(a, b, paired)
    n = min(x.size, y.size)
    if n < 2:
        return Interval(None, None, level, 0, method, 0, _few(n))
    q = 1 - (1 - level) / 2
    if paired:
        d = x - y
        centre = float(np.mean(d))
        se = float(np.std(d, ddof=1)) / math.sqrt(d.size)
        df = float(d.size - 1)
    else:
        va, vb = float(np.var(x, ddof=1)) / x.size, float(np.var(y, ddof=1)) / y.size
        centre = float(np.mean(x) - np.mean(y))
        se = math.sqrt(va + vb)
        df = (va + vb) ** 2 / (va**2 / (x.size - 1) + vb**2 / (y.size - 1)) if se > 0 else 1.0
    half = float(stats.t.ppf(q, df)) * se
    return Interval(centre - half, centre + half, level, 0, method, 0, note)


def verdict_interval(ci: Interval, t_ci: Interval, n: int) -> Interval:
    """The interval a verdict is taken from (docs/collision-rule.md, "Small-n verdicts"):
    the bootstrap interval ``ci`` from :data:`SMALL_N` values (pairs) on; below that the
    wider of ``ci`` and the t interval ``t_ci`` (an undefined one counts as infinitely wide,
    so the verdict is then ``inconclusive``)."""
    if n >= SMALL_N:
        return ci
    return t_ci if t_ci.width > ci.width else ci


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
