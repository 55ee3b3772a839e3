"""benchmarks.report.stats against textbook values and analytic answers."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import norm

from benchmarks.report.stats import (
    best_so_far_at,
    bootstrap_interval,
    censored_median,
    censored_median_interval,
    rank_sum,
    wilson_interval,
)


@pytest.mark.parametrize(
    ("k", "n", "low", "high"),
    # Newcombe (1998), Stat. Med. 17:857, Table I, method 3 (Wilson score, no continuity correction)
    [(81, 263, 0.2553, 0.3662), (15, 148, 0.0624, 0.1605), (0, 20, 0.0, 0.1611), (1, 29, 0.0061, 0.1718)],
)
def test_wilson_interval_matches_newcombe_1998(k, n, low, high):
    lo, hi = wilson_interval(k, n)
    assert lo == pytest.approx(low, abs=5e-5) and hi == pytest.approx(high, abs=5e-5)


def test_wilson_interval_is_symmetric_and_narrows_with_n():
    lo, hi = wilson_interval(5, 10)
    assert lo == pytest.approx(1 - hi)
    lo2, hi2 = wilson_interval(50, 100)
    assert hi2 - lo2 < hi - lo
    assert wilson_interval(10, 10)[1] == 1.0


@pytest.mark.parametrize(("k", "n", "exc"), [(3, 2, ValueError), (-1, 2, ValueError), (0, 0, ValueError),
                                              ("1", 2, TypeError), (1, 2.0, TypeError), (True, 2, TypeError)])
def test_wilson_interval_rejects_bad_counts(k, n, exc):
    with pytest.raises(exc, match="wilson_interval"):
        wilson_interval(k, n)


def test_censored_median_counts_unreached_runs_above_the_budget():
    assert censored_median([3, None, 5]) == 5.0  # sorted 3, 5, >budget
    assert censored_median([3, 7, None, 5]) == 6.0  # 3, 5 | 7, >budget
    assert censored_median([3, None, None]) == math.inf  # the median run did not reach it
    assert censored_median([3, None]) == math.inf  # the upper middle is censored
    assert math.isnan(censored_median([]))


def test_censored_median_interval():
    assert censored_median_interval([4, 4, 4, 4]) == (4.0, 4.0)
    assert censored_median_interval([None, None, None]) == (math.inf, math.inf)
    lo, hi = censored_median_interval([1, 2, 3, 4, 5, 6, 7, 8, None, None])
    # a resample's median is censored when 5 or more of its 10 draws are: P = 0.033 (binomial, p = 0.2),
    # above the 2.5 % of the upper end, which is then censored; the lower end lies below the sample median 5.5
    assert hi == math.inf
    assert 1 <= lo < 5.5
    assert censored_median_interval([1, 2, 3, None]) == censored_median_interval([1, 2, 3, None])  # seeded


def test_bootstrap_interval_of_a_mean_matches_the_normal_theory_interval():
    x = np.random.default_rng(1).normal(10.0, 2.0, 400)
    lo, hi = bootstrap_interval(x, lambda s: s.mean(axis=1))
    half = 1.96 * x.std(ddof=1) / math.sqrt(x.size)
    assert lo == pytest.approx(x.mean() - half, abs=0.1 * half)
    assert hi == pytest.approx(x.mean() + half, abs=0.1 * half)


def test_rank_sum_complete_separation_exact_p():
    t = rank_sum([1.0, 2.0, 3.0], [4.0, 5.0, 6.0])
    # exact: 2 of the C(6, 3) = 20 arrangements are as extreme, two-sided p = 0.1
    assert t.p_value == pytest.approx(0.1)
    assert t.u == 0 and t.a_better == 1.0 and t.a_better_ci == (1.0, 1.0)
    assert t.shift == -3.0 and t.shift_ci[1] < 0
    r = rank_sum([4.0, 5.0, 6.0], [1.0, 2.0, 3.0])
    assert r.u == 9 and r.a_better == 0.0 and r.p_value == pytest.approx(0.1)


def test_rank_sum_same_samples_show_no_difference():
    t = rank_sum([1.0, 2.0, 3.0, 4.0], [1.0, 2.0, 3.0, 4.0])
    assert t.a_better == 0.5 and t.shift == 0.0 and t.p_value == pytest.approx(1.0)
    assert t.a_better_ci[0] < 0.5 < t.a_better_ci[1]


def test_rank_sum_effect_size_of_a_unit_shift():
    """a ~ N(0, 1), b ~ N(1, 1): P(a < b) = Phi(1 / sqrt(2)) = 0.760."""
    rng = np.random.default_rng(3)
    t = rank_sum(rng.normal(0, 1, 300), rng.normal(1, 1, 300))
    truth = norm.cdf(1 / math.sqrt(2))
    assert t.a_better == pytest.approx(truth, abs=0.04)
    assert t.a_better_ci[0] < truth < t.a_better_ci[1]
    assert t.p_value < 1e-10
    assert t.shift_ci[0] < -1 + 0.0 + 0.3 and t.shift_ci[1] > -1 - 0.3


def test_rank_sum_needs_both_samples():
    with pytest.raises(ValueError, match="at least one value"):
        rank_sum([], [1.0])


def test_best_so_far_at_holds_the_last_value_and_respects_the_budget():
    curve = np.array([5.0, 3.0, 3.0, 2.0])
    assert best_so_far_at(curve, 1, 10) == 5.0
    assert best_so_far_at(curve, 4, 10) == 2.0
    assert best_so_far_at(curve, 8, 10) == 2.0  # stopped at 4 (threshold): held
    assert math.isnan(best_so_far_at(curve, 11, 10))  # beyond the budget: no value


def test_the_permutation_p_of_untied_samples_is_scipys_exact_one():
    from scipy.stats import mannwhitneyu

    from benchmarks.report.stats import rank_sum

    rng = np.random.default_rng(3)
    for n_a, n_b in ((4, 6), (7, 7), (10, 10)):
        a, b = rng.normal(size=n_a), rng.normal(0.8, size=n_b)
        exact = mannwhitneyu(a, b, alternative="two-sided", method="exact").pvalue
        assert rank_sum(a, b, method="permutation").p_value == pytest.approx(exact, rel=1e-9)
    with pytest.raises(ValueError, match="'method' parameter of rank_sum must be 'auto' or 'permutation'"):
        rank_sum([1.0], [2.0], method="exact")
