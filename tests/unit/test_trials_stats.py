"""Edge cases of the study statistics (the main numbers are checked against SciPy in test_report)."""

from __future__ import annotations

import math

import pytest
from scipy import stats

from console.errors import UserError
from console.trials.stats import cohens_dz, paired_comparison, wilson


def test_wilson_bounds_and_bad_counts():
    r = wilson(0, 10)
    assert r.rate == 0 and r.ci_low == 0 and 0 < r.ci_high < 0.35
    assert wilson(10, 10).ci_high == pytest.approx(1.0)
    for k, n in [(3, 2), (-1, 5)]:
        with pytest.raises(UserError, match="cannot rate"):
            wilson(k, n)


def test_dz_interval_is_symmetric_at_zero_and_widens_with_confidence():
    e = cohens_dz([1, -1, 2, -2, 0.5, -0.5])
    assert e.dz == pytest.approx(0.0, abs=1e-12)
    assert e.ci_low == pytest.approx(-e.ci_high, abs=1e-9)
    assert cohens_dz([1, 2, 3, 1, 2], 0.99).ci_high > cohens_dz([1, 2, 3, 1, 2], 0.95).ci_high
    # The bound solves the noncentral t equation it claims to.
    d = [3, 1, 2, 4, 0, 2, 3]
    e = cohens_dz(d)
    n = len(d)
    assert stats.nct.cdf(e.t, n - 1, e.ci_low * math.sqrt(n)) == pytest.approx(0.975, abs=1e-9)
    with pytest.raises(UserError, match="at least 2"):
        cohens_dz([1])


def test_dz_interval_of_a_large_negative_effect_mirrors_the_positive_one():
    # scipy's nct.cdf is NaN far in a tail for a negative t: a cohort's known-minus-unknown differences like
    # these stopped `evaluate --cohort` after all its episodes had run.
    d = [-3, -1, -2, -4, 0, -1, -2, -3, -1, -2]
    neg, pos = cohens_dz(d), cohens_dz([-x for x in d])
    assert neg.dz == pytest.approx(-pos.dz)
    assert neg.ci_low == pytest.approx(-pos.ci_high, abs=1e-6) and neg.ci_high == pytest.approx(-pos.ci_low, abs=1e-6)
    assert neg.ci_low < neg.dz < neg.ci_high < 0


def test_paired_comparison_options_and_degenerate_inputs():
    a, b = [5, 4, 6, 5, 3, 5, 4], [3, 4, 2, 4, 3, 1, 2]
    for zero_method in ("wilcox", "pratt", "zsplit"):
        c = paired_comparison("ours", "ACT", list("ABCDEFG"), a, b, zero_method=zero_method, method="approx")
        ref = stats.wilcoxon(a, b, zero_method=zero_method, method="approx")
        assert (c.wilcoxon_statistic, c.wilcoxon_pvalue) == (float(ref.statistic), float(ref.pvalue))
        assert c.zero_method == zero_method and c.nonzero_pairs == 5
    same = paired_comparison("ours", "ACT", ["A", "B", "C"], [2, 3, 4], [2, 3, 4])
    assert same.wilcoxon_pvalue is None and same.shapiro_pvalue is None and same.effect.dz is None
    with pytest.raises(UserError, match="one count per participant"):
        paired_comparison("ours", "ACT", ["A", "B"], [1, 2], [1])
    with pytest.raises(UserError, match="needs at least 2 participants"):
        paired_comparison("ours", "ACT", ["A"], [1], [0])
    with pytest.raises(UserError, match="Wilcoxon test of ours vs ACT"):
        paired_comparison("ours", "ACT", ["A", "B"], [1, 2], [0, 0], zero_method="bogus")
