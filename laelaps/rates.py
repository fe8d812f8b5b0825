"""How sure a success count out of N seeded episodes is: intervals and a homogeneity test.

A count of episodes that reached the ramp's end is a binomial sample of the policy's
success rate; ten episodes measure it roughly (at a rate of 0.7 the count spreads over
about 5 to 9). ``laelaps evaluate`` reports the interval, ``laelaps select`` the test.
"""

from __future__ import annotations

import math
from typing import Any


def wilson_interval(successes: int, episodes: int, z: float = 1.96) -> tuple[float, float]:
    """Wilson score interval of a success rate (95 % for the default ``z``).

    Parameters
    ----------
    successes, episodes : int
        Episodes that reached the end, and episodes run (> 0).
    z : float
        Standard-normal quantile of the interval.

    Returns
    -------
    (low, high) : tuple of float
        Bounds of the rate, within [0, 1].
    """
    if episodes <= 0 or not 0 <= successes <= episodes:
        raise ValueError(f"need 0 <= successes <= episodes and episodes > 0, got "
                         f"{successes} of {episodes}")
    p, n = successes / episodes, episodes
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def homogeneity(rows: list[dict[str, Any]]) -> dict[str, float] | None:
    """Chi-square test that all actors share one success rate.

    Parameters
    ----------
    rows : list of dict
        Ranking rows (``successes``, ``episodes``).

    Returns
    -------
    dict or None
        ``pooled_rate``, ``chi2``, ``dof`` and ``p_value`` (the chance of counts at
        least this spread if every actor had the pooled rate); None for fewer than two
        actors or a pooled rate of 0 or 1, where the test says nothing.
    """
    from scipy.stats import chi2

    if len(rows) < 2:
        return None
    wins = sum(r["successes"] for r in rows)
    total = sum(r["episodes"] for r in rows)
    rate = wins / total
    if rate in (0.0, 1.0):
        return None
    stat = sum((r["successes"] - r["episodes"] * rate) ** 2 / (r["episodes"] * rate * (1 - rate))
               for r in rows)
    dof = len(rows) - 1
    return {"pooled_rate": rate, "chi2": stat, "dof": dof, "p_value": float(chi2.sf(stat, dof))}
