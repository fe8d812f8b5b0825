"""The task's quantities, defined once: distance along the slope or a course, lateral offset.

Light on purpose (math only): the env's reward and termination (:mod:`agent.env`) and a
run's ``summary.json`` (:mod:`laelaps.results`) both measure with these.
"""

from __future__ import annotations

import math
from typing import Protocol


class Course(Protocol):
    """A ground with a path length along world x (:class:`plant.terrain.Terrain`)."""

    def path_length(self, x0: float, x1: float, y: float = 0.0) -> float:
        """Length of the ground's path along world x at world y from x0 to x1, m."""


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


def path_distance(course: Course, x0: float, x: float, y0: float) -> float:
    """Distance travelled along a course, m: the length of the ground's path along world x
    at the start's world y ``y0`` (m) from the start ``x0`` to ``x`` (m), signed like
    ``x - x0`` (``course.path_length``; on a single ramp from its foot on, ``dx / cos``
    of its angle)."""
    return course.path_length(x0, x, y0)
