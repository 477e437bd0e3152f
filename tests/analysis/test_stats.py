"""The statistics module (docs/decisions.md D12.5): tests against scipy, hand-computed effect sizes, the
bootstrap interval's coverage, the verdict's symmetry and the censored median."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats as sp

from mkalpha_mj.analysis import comparisons, stats

A = [12.0, 15.5, 9.0, 20.0, 14.0, 11.5, 17.0]
B = [10.0, 13.0, 9.5, 16.0, 12.5, 8.0, 15.0]


def test_tests_match_scipy() -> None:
    """Each test gives scipy's statistic and two-sided p-value on the same data."""
    r = stats.paired_t(A, B)
    ref = sp.ttest_rel(A, B)
    assert (r.statistic, r.pvalue, r.n) == pytest.approx((ref.statistic, ref.pvalue, 7))
    r = stats.wilcoxon(A, B)
    ref = sp.wilcoxon(A, B)
    assert (r.statistic, r.pvalue) == pytest.approx((ref.statistic, ref.pvalue))
    r = stats.welch(A, B[:5])
    ref = sp.ttest_ind(A, B[:5], equal_var=False)
    assert (r.statistic, r.pvalue) == pytest.approx((ref.statistic, ref.pvalue))
    r = stats.mann_whitney(A, B[:5])
    ref = sp.mannwhitneyu(A, B[:5], alternative="two-sided")
    assert (r.statistic, r.pvalue) == pytest.approx((ref.statistic, ref.pvalue))


def test_effect_sizes_by_hand() -> None:
    """dz: differences 2, 3, 4 have mean 3 and sd 1, so dz = 3; d: means 2 and 4, both sd 1, d = -2;
    A12 counts wins plus half the ties over all 6 or 4 pairs."""
    assert stats.cohen_dz([3, 5, 7], [1, 2, 3]) == pytest.approx(3.0)
    assert stats.cohen_d([1, 2, 3], [3, 4, 5]) == pytest.approx(-2.0)
    assert stats.a12([1, 2, 3], [2, 2]) == pytest.approx(0.5)  # 2 wins, 2 ties, 2 losses
    assert stats.a12([3, 4], [1, 2]) == pytest.approx(1.0)
    assert stats.a12([1, 2], [3, 4]) == pytest.approx(0.0)
    assert stats.a12([2, 5], [1, 2]) == pytest.approx((3 + 0.5) / 4)


def test_bootstrap_ci_covers_the_true_difference_about_95_percent() -> None:
    """Over 300 samples of 20 paired differences from N(1, 2), the 95% paired bootstrap interval holds
    the true mean 1 in about 95% of them (percentile bootstrap: slightly under at n = 20)."""
    rng = np.random.default_rng(2024)
    hits = 0
    for i in range(300):
        d = rng.normal(1.0, 2.0, 20)
        ci = stats.bootstrap_ci(d, np.zeros(20), paired=True, resamples=2000, seed=i)
        assert ci.low is not None and ci.high is not None
        hits += ci.low <= 1.0 <= ci.high
    assert 0.89 <= hits / 300 <= 0.99


def test_bootstrap_is_seeded_and_states_its_resamples() -> None:
    """The same inputs and seed give the same interval; the resample count is recorded."""
    c1 = stats.bootstrap_ci(A, B, paired=True, resamples=500, seed=3)
    c2 = stats.bootstrap_ci(A, B, paired=True, resamples=500, seed=3)
    assert c1 == c2 and c1.resamples == 500
    assert c1 != stats.bootstrap_ci(A, B, paired=True, resamples=500, seed=4)


def test_verdict_is_symmetric() -> None:
    """Swapping the arms flips agrees and disagrees; an interval holding 0 is inconclusive both ways;
    claiming 'less' is the same as claiming 'greater' with the arms swapped."""
    ab = comparisons.compare(A, B, paired=True, direction="greater")
    ba = comparisons.compare(B, A, paired=True, direction="greater")
    assert (ab.verdict, ba.verdict) == ("agrees", "disagrees")
    assert comparisons.compare(B, A, paired=True, direction="less").verdict == "agrees"
    noisy = [1.0, -1.0, 2.0, -2.0, 0.5]
    zero = [0.0] * 5
    assert comparisons.compare(noisy, zero, paired=True).verdict == "inconclusive"
    assert comparisons.compare(zero, noisy, paired=True).verdict == "inconclusive"
    for low, high, want in ((1, 2, "agrees"), (-2, -1, "disagrees"), (-1, 1, "inconclusive")):
        ci = stats.Interval(low, high, 0.95, 10, "x", 0)
        assert stats.verdict(ci, "greater") == want
        flipped = {"agrees": "disagrees", "disagrees": "agrees"}.get(want, want)
        assert stats.verdict(ci, "less") == flipped
    with pytest.raises(ValueError):
        stats.verdict(ci, "bigger")  # type: ignore[arg-type]


def test_require_p_makes_a_clear_interval_inconclusive_without_significance() -> None:
    """With require_p, an interval excluding 0 still needs p < alpha."""
    ci = stats.Interval(0.5, 2.0, 0.95, 10, "x", 0)
    assert stats.verdict(ci, "greater", p_value=0.2, require_p=True) == "inconclusive"
    assert stats.verdict(ci, "greater", p_value=0.01, require_p=True) == "agrees"
    assert stats.verdict(ci, "greater", p_value=None, require_p=True) == "inconclusive"


def test_censored_median_counts_not_reached_as_infinity() -> None:
    """Not-reached runs (NaN) are later than every reached one, never dropped: the median of
    3, 5, not, not is infinite (half did not reach it); of 3, 5, 7, not it is (5 + 7) / 2."""
    nan = float("nan")
    assert stats.censored_median([3, 5, nan, nan]) == float("inf")
    assert stats.censored_median([3, 5, 7, nan]) == 6.0
    assert stats.censored_median([nan, 2, 4]) == 4.0
    assert stats.censored_median([]) is None


def test_t_interval_matches_scipy() -> None:
    """Invariant: the paired t interval is scipy's ttest_rel interval, the unpaired one Welch's."""
    paired = stats.t_interval(A, B, paired=True)
    want = sp.ttest_rel(A, B).confidence_interval(0.95)
    assert (paired.low, paired.high) == pytest.approx((want.low, want.high), rel=1e-12)
    welch = stats.t_interval(A, B[:5], paired=False)
    want = sp.ttest_ind(A, B[:5], equal_var=False).confidence_interval(0.95)
    assert (welch.low, welch.high) == pytest.approx((want.low, want.high), rel=1e-12)
    assert paired.method == "paired t" and welch.method == "Welch t" and paired.resamples == 0
    assert not stats.t_interval([1.0], [0.0], paired=True).defined


def test_small_n_takes_the_wider_interval() -> None:
    """Invariant (docs/collision-rule.md, "Small-n verdicts"): at n = 3 with three differences
    of one sign the bootstrap excludes 0 but the t interval does not: the verdict is
    ``inconclusive``, taken from the t interval; the same differences twice over (n = 6) are
    judged by the bootstrap again; one pair is inconclusive."""
    diffs = np.array([1.0, 2.0, 30.0])
    a, b = 50.0 + diffs, np.full(3, 50.0)
    c = comparisons.compare(a, b, paired=True)
    assert c.ci.low is not None and c.ci.low > 0  # the bootstrap alone would agree
    assert c.t_ci is not None and c.t_ci.low is not None and c.t_ci.low < 0 < c.t_ci.high
    assert c.verdict == "inconclusive" and c.verdict_from == "t" and c.verdict_ci is c.t_ci
    assert "(verdict)" in c.t_text()
    six = comparisons.compare(np.tile(a, 2), np.tile(b, 2), paired=True)
    assert six.t_ci is not None and six.t_ci.low is not None and six.t_ci.low < 0
    assert six.verdict == "agrees" and six.verdict_from == "bootstrap"
    # a clear small-n difference still agrees (both intervals exclude 0) and disagrees when reversed
    clear = comparisons.compare([11.0, 12.0, 13.0], [1.0, 1.5, 2.5], paired=True)
    assert clear.verdict == "agrees"
    assert comparisons.compare([1.0, 1.5, 2.5], [11.0, 12.0, 13.0], paired=True).verdict == "disagrees"
    unpaired = comparisons.compare(a, [49.0, 50.0, 51.0], paired=False)
    assert unpaired.verdict == "inconclusive" and unpaired.verdict_from == "t"
    assert comparisons.compare([3.0], [1.0], paired=True).verdict == "inconclusive"
    assert stats.verdict_interval(c.ci, c.t_ci, stats.SMALL_N) is c.ci
    # Holm keeps the small-n interval
    (held,) = comparisons.holm_family([c])
    assert held.verdict == "inconclusive"
