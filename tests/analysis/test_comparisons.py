"""The comparisons module (docs/decisions.md D12.5): paired or unpaired tests chosen by the data, Holm by
hand and over a family, and the degenerate inputs."""

from __future__ import annotations

import json

import numpy as np
import pytest

from mkalpha_mj.analysis import comparisons, stats

A = [12.0, 15.5, 9.0, 20.0, 14.0, 11.5, 17.0]
B = [10.0, 13.0, 9.5, 16.0, 12.5, 8.0, 15.0]


def test_compare_uses_paired_tests_for_paired_data_and_unpaired_ones_otherwise() -> None:
    """Paired data get paired t + Wilcoxon + dz; unpaired get Welch + Mann-Whitney + d."""
    p = comparisons.compare(A, B, paired=True)
    u = comparisons.compare(A, B, paired=False)
    assert (p.test.name, p.rank_test.name, p.effect_name) == ("paired t", "Wilcoxon signed-rank", "dz")
    assert (u.test.name, u.rank_test.name, u.effect_name) == ("Welch t", "Mann-Whitney U", "d")
    assert p.difference == pytest.approx(np.mean(A) - np.mean(B))
    assert p.ci.method.startswith("paired") and u.ci.method.startswith("independent")


def test_holm_by_hand() -> None:
    """p = 0.01, 0.04, 0.03: sorted times 3, 2, 1 = 0.03, 0.06, 0.04, made monotone: 0.03, 0.06, 0.06.
    An undefined p stays undefined and does not count in m."""
    assert comparisons.holm([0.01, 0.04, 0.03]) == pytest.approx([0.03, 0.06, 0.06])
    out = comparisons.holm([0.02, None, 0.5])
    assert out[1] is None and out[0] == pytest.approx(0.04) and out[2] == pytest.approx(0.5)
    assert comparisons.holm([0.6, 0.7]) == pytest.approx([1.0, 1.0])  # capped at 1


def test_holm_family_changes_only_verdicts_that_require_p() -> None:
    """With require_p, a comparison whose adjusted p reaches alpha becomes inconclusive; without, the
    interval alone decides and the adjusted p is only recorded."""
    rng = np.random.default_rng(1)
    a = rng.normal(1.0, 1.0, 12)
    b = np.zeros(12)
    raw = comparisons.compare(a, b, paired=True, require_p=True, resamples=2000)
    assert raw.verdict == "agrees" and raw.test.pvalue is not None
    fam = comparisons.holm_family([raw] * 40)
    assert all(c.p_holm == pytest.approx(min(1.0, 40 * raw.test.pvalue)) for c in fam)
    if 40 * raw.test.pvalue >= stats.ALPHA:
        assert all(c.verdict == "inconclusive" for c in fam)
    loose = comparisons.compare(a, b, paired=True, resamples=2000)
    assert all(c.verdict == "agrees" for c in comparisons.holm_family([loose] * 40))


def _no_nan_text(c: comparisons.Comparison) -> None:
    text = " ".join([c.ci_text(), c.test_text(), c.effect_text()])
    assert "nan" not in text.lower().replace("n/a", "")
    json.dumps(c.to_json(), allow_nan=False)  # no NaN or infinity in the JSON either


def test_one_seed_is_inconclusive_and_says_so() -> None:
    """n = 1: no test, no interval, no effect size; the text says 'n/a (1 seed)', never nan."""
    for paired in (True, False):
        c = comparisons.compare([5.0], [3.0], paired=paired)
        assert c.verdict == "inconclusive" and c.test.pvalue is None and c.effect is None
        assert "n/a (1 seed)" in c.ci_text() and "n/a (1 seed)" in c.test_text()
        assert c.a12 == 1.0
        _no_nan_text(c)
    assert stats.fmt(float("nan")) == "n/a (undefined)"


def test_zero_variance_cases_have_documented_answers() -> None:
    """All differences 0: p = 1, dz = 0, interval [0, 0], inconclusive. A constant non-zero
    difference: the t-test is undefined (p None), the interval is that difference, so the verdict
    follows it unless require_p."""
    same = comparisons.compare([1, 2, 3], [1, 2, 3], paired=True)
    assert (same.test.pvalue, same.rank_test.pvalue, same.effect) == (1.0, 1.0, 0.0)
    assert (same.ci.low, same.ci.high, same.verdict) == (0.0, 0.0, "inconclusive")
    shift = comparisons.compare([2, 3, 4], [1, 2, 3], paired=True)
    assert shift.test.pvalue is None and shift.effect is None and "zero variance" in shift.test.note
    assert (shift.ci.low, shift.ci.high, shift.verdict) == (1.0, 1.0, "agrees")
    assert comparisons.compare([2, 3, 4], [1, 2, 3], paired=True, require_p=True).verdict == "inconclusive"
    flat = comparisons.compare([2, 2, 2], [1, 1, 1], paired=False)
    assert flat.test.pvalue is None and flat.effect is None and flat.rank_test.pvalue is not None
    for c in (same, shift, flat):
        _no_nan_text(c)


def test_nan_values_are_dropped_and_counted() -> None:
    """A NaN drops its pair (paired) or itself (unpaired), and the note says how many."""
    c = comparisons.compare([1.0, float("nan"), 3.0, 4.0], [0.0, 1.0, 1.0, float("nan")], paired=True)
    assert c.n_a == c.n_b == 2 and "2 pair(s)" in c.note
    u = comparisons.compare([1.0, float("nan"), 3.0], [0.0, 1.0], paired=False)
    assert (u.n_a, u.n_b) == (2, 2) and "1 NaN" in u.note
    _no_nan_text(c)
    with pytest.raises(ValueError):
        comparisons.compare([1.0, 2.0], [1.0], paired=True)
