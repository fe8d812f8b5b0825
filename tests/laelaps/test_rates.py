"""laelaps.rates: the Wilson interval of a success count, and the homogeneity test."""

from __future__ import annotations

import pytest

from laelaps.rates import homogeneity, wilson_interval


def test_wilson_interval_matches_the_closed_form_and_stays_in_0_1():
    # 9 of 10: p = 0.9, z = 1.96 -> centre 0.8447, half-width 0.1931 (tabulated 0.596-0.982)
    low, high = wilson_interval(9, 10)
    assert (low, high) == pytest.approx((0.5958, 0.9821), abs=1e-4)
    assert wilson_interval(0, 10)[0] == 0.0 and wilson_interval(10, 10)[1] == 1.0
    assert wilson_interval(0, 10)[1] == pytest.approx(0.2775, abs=1e-4)
    with pytest.raises(ValueError, match="0 <= successes <= episodes"):
        wilson_interval(11, 10)


def test_homogeneity_tells_chance_spread_from_real_differences():
    rows = [{"successes": k, "episodes": 10} for k in (7, 7, 7)]
    same = homogeneity(rows)
    assert same["chi2"] == pytest.approx(0.0) and same["p_value"] == pytest.approx(1.0)
    apart = homogeneity([{"successes": 0, "episodes": 10}, {"successes": 10, "episodes": 10}])
    # pooled 0.5: each count is 5 off with variance 2.5 -> chi2 = 2 * 25 / 2.5 = 20, 1 dof
    assert apart["chi2"] == pytest.approx(20.0) and apart["dof"] == 1
    assert apart["p_value"] == pytest.approx(7.74e-6, rel=1e-2)
    assert homogeneity(rows[:1]) is None
    assert homogeneity([{"successes": 10, "episodes": 10}] * 2) is None


def test_small_counts_get_a_permutation_p_value_close_to_fishers_exact_test():
    from scipy.stats import fisher_exact

    rows = [{"successes": 10, "episodes": 10}, {"successes": 5, "episodes": 10}]
    test = homogeneity(rows)
    assert test["method"] == "permutation"       # expected failures 2.5 < 5
    exact = fisher_exact([[10, 0], [5, 5]]).pvalue   # 0.0325
    assert test["p_value"] == pytest.approx(exact, abs=0.01)
    assert test["p_value"] > 0.0099                   # the chi-square p, 0.0098, is too small
    assert homogeneity(rows) == test                  # seeded: the same every time
