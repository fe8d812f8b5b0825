"""How sure a success count out of N seeded episodes is: intervals and a homogeneity test.

A count of episodes that reached the ramp's end is a binomial sample of the policy's
success rate; ten episodes measure it roughly (at a rate of 0.7 the count spreads over
about 5 to 9). ``laelaps evaluate`` reports the interval, ``laelaps select`` the test.
Both are scipy.stats': the Wilson score interval of ``binomtest``, and
``chi2_contingency`` on the actors' success/failure table, with a permutation p-value
where the expected counts are small (under 5), as they are for ten-episode counts.
"""

from __future__ import annotations

from typing import Any

import numpy as np

#: Resamples of the permutation test (seeded: the same counts give the same p-value).
PERMUTATIONS = 9999


def wilson_interval(successes: int, episodes: int, confidence: float = 0.95
                    ) -> tuple[float, float]:
    """Wilson score interval of a success rate (scipy.stats.binomtest).

    Parameters
    ----------
    successes, episodes : int
        Episodes that reached the end, and episodes run (> 0).
    confidence : float
        Confidence level of the interval.

    Returns
    -------
    (low, high) : tuple of float
        Bounds of the rate, within [0, 1].
    """
    from scipy.stats import binomtest

    if episodes <= 0 or not 0 <= successes <= episodes:
        raise ValueError(f"need 0 <= successes <= episodes and episodes > 0, got "
                         f"{successes} of {episodes}")
    ci = binomtest(int(successes), int(episodes)).proportion_ci(confidence, method="wilson")
    return float(ci.low), float(ci.high)


def homogeneity(rows: list[dict[str, Any]]) -> dict[str, Any] | None:
    """Test that all actors share one success rate (chi-square on their 2 x k table).

    Parameters
    ----------
    rows : list of dict
        Ranking rows (``successes``, ``episodes``).

    Returns
    -------
    dict or None
        ``pooled_rate``, ``chi2``, ``dof``, ``p_value`` (the chance of counts at least
        this spread if every actor had the pooled rate) and ``method`` (``"chi-square"``,
        or ``"permutation"`` where an expected count is under 5 and the asymptotic
        p-value would not hold); None for fewer than two actors or a pooled rate of 0 or
        1, where the test says nothing.
    """
    from scipy.stats import PermutationMethod, chi2_contingency

    if len(rows) < 2:
        return None
    table = np.array([[r["successes"], r["episodes"] - r["successes"]] for r in rows])
    rate = table[:, 0].sum() / table.sum()
    if rate in (0.0, 1.0):
        return None
    result = chi2_contingency(table, correction=False)
    method = "chi-square"
    p_value = float(result.pvalue)
    if np.min(result.expected_freq) < 5:
        method = "permutation"
        exact = chi2_contingency(table, correction=False, method=PermutationMethod(
            n_resamples=PERMUTATIONS, rng=np.random.default_rng(0)))
        p_value = float(exact.pvalue)
    return {"pooled_rate": float(rate), "chi2": float(result.statistic),
            "dof": int(result.dof), "p_value": p_value, "method": method}
