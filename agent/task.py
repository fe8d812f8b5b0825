"""The task's quantities, defined once: distance along the slope and lateral offset.

Light on purpose (math only): the env's reward and termination (:mod:`agent.env`) and a
run's ``summary.json`` (:mod:`laelaps.results`) both measure with these.
"""

from __future__ import annotations

import math


def slope_distance(dx: float, ramp_angle: float) -> float:
    """Distance travelled along a slope, m, from the world-x displacement ``dx`` (m).

    ``ramp_angle`` is the slope, rad (0 on flat ground): the body climbs or descends at
    that angle, so ``dx / cos(angle)`` is the path length along the ramp (signed like
    ``dx``).
    """
    return dx / math.cos(ramp_angle)


def lateral_offset(y: float, y0: float) -> float:
    """Signed lateral offset from the start line, m (world y, positive left)."""
    return y - y0
