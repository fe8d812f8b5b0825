"""Inverse and forward kinematics of the virtual two-link leg (paper eq. 5-8).

Leg-plane frame: origin at the hip axis, x forward, y up. ``l1`` is the femur (hip ->
knee), ``l2`` the virtual tibia (knee -> toe). With ``r^2 = x^2 + y^2``::

    c      = (r^2 - l1^2 - l2^2) / (2 l1 l2)                          (eq. 5)
    theta1 = atan2(+sqrt(1 - c^2), c)      femur -> tibia, counter-clockwise
    theta2 = atan2(y, x) - atan2(l2 sin theta1, l1 + l2 c)            (eq. 6)
    hip    = theta2 + pi/2                 0 = femur straight down     (eq. 8)
    knee   = theta1 + hip                  absolute tibia angle + pi/2 (eq. 7)

The knee motor angle is the tibia's absolute direction (plus pi/2) because the knee
drive is a parallelogram. Forward kinematics, in motor angles::

    x = l1 sin(hip) + l2 sin(knee)
    y = -l1 cos(hip) - l2 cos(knee)

The reachable set is the annulus ``|l1 - l2| <= r <= l1 + l2``; :class:`LegIK` keeps a
margin inside it and clamps the motor angles to their range.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

HALF_PI = 0.5 * math.pi
TWO_PI = 2.0 * math.pi


def inverse(x: ArrayLike, y: ArrayLike, l1: float, l2: float) -> tuple[np.ndarray, np.ndarray]:
    """Motor angles (hip, knee), rad, that put the toe at (x, y), m.

    No clamping: outside the annulus the result is NaN. ``hip`` is wrapped to
    [-pi, pi). See :class:`LegIK` for the safe version.
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    c = (x * x + y * y - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    with np.errstate(invalid="ignore"):
        s = np.sqrt(1.0 - c * c)
    theta1 = np.arctan2(s, c)
    theta2 = np.arctan2(y, x) - np.arctan2(l2 * s, l1 + l2 * c)
    hip = np.mod(theta2 + HALF_PI + math.pi, TWO_PI) - math.pi
    return hip, hip + theta1


def forward(hip: ArrayLike, knee: ArrayLike, l1: float, l2: float
            ) -> tuple[np.ndarray, np.ndarray]:
    """Toe position (x, y), m, for motor angles (hip, knee), rad."""
    hip = np.asarray(hip, dtype=float)
    knee = np.asarray(knee, dtype=float)
    return l1 * np.sin(hip) + l2 * np.sin(knee), -l1 * np.cos(hip) - l2 * np.cos(knee)


def knee_position(hip: ArrayLike, l1: float) -> tuple[np.ndarray, np.ndarray]:
    """Position of the knee (end of the femur), m, for the hip motor angle, rad."""
    hip = np.asarray(hip, dtype=float)
    return l1 * np.sin(hip), -l1 * np.cos(hip)


def workspace_radii(l1: float, l2: float, margin: float = 0.0) -> tuple[float, float]:
    """Inner and outer radius of the reachable annulus, shrunk by ``margin``, m."""
    return abs(l1 - l2) + margin, l1 + l2 - margin


def in_workspace(x: ArrayLike, y: ArrayLike, l1: float, l2: float, margin: float = 0.0
                 ) -> np.ndarray:
    """True where (x, y), m, lies in the annulus shrunk by ``margin`` (NaN: False)."""
    r_min, r_max = workspace_radii(l1, l2, margin)
    r = np.hypot(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
    return (r >= r_min) & (r <= r_max)


@dataclass(frozen=True)
class LegIK:
    """Safe inverse kinematics of one leg, on plain floats (the controller's fast path).

    Parameters
    ----------
    l1, l2 : float
        Femur and virtual tibia lengths, m.
    margin : float
        Distance kept inside the reachable annulus, m.
    hip_min, hip_max, knee_min, knee_max : float
        Motor-angle range, rad.
    """

    l1: float = 0.25
    l2: float = 0.35
    margin: float = 0.005
    hip_min: float = -1.25
    hip_max: float = 1.25
    knee_min: float = -1.25
    knee_max: float = 1.25
    r_min: float = field(init=False, repr=False)
    r_max: float = field(init=False, repr=False)
    theta1_min: float = field(init=False, repr=False)
    theta1_max: float = field(init=False, repr=False)

    def __post_init__(self) -> None:
        r_min, r_max = workspace_radii(self.l1, self.l2, self.margin)
        object.__setattr__(self, "r_min", r_min)
        object.__setattr__(self, "r_max", r_max)
        # the relative knee angle theta1 = knee - hip at r_max (smallest) and r_min (largest)
        object.__setattr__(self, "theta1_min", _theta1(r_max, self.l1, self.l2))
        object.__setattr__(self, "theta1_max", _theta1(r_min, self.l1, self.l2))

    def solve(self, x: float, y: float, hold_hip: float, hold_knee: float
              ) -> tuple[float, float, bool]:
        """Motor angles for the toe target (x, y), m, never NaN.

        A target outside the annulus is moved radially onto its nearer boundary; motor
        angles outside their range are clamped to it. A non-finite target, the hip
        axis itself, or a clamped pose whose knee would fold past the annulus keep the
        held command ``(hold_hip, hold_knee)``.

        Returns
        -------
        hip, knee : float
            Motor angles, rad.
        saturated : bool
            True when the target was moved, clamped or replaced by the held command.
        """
        if not (math.isfinite(x) and math.isfinite(y)):
            return hold_hip, hold_knee, True
        l1 = self.l1
        l2 = self.l2
        r = math.hypot(x, y)
        saturated = False
        if r > self.r_max or r < self.r_min:
            if x == 0.0 and y == 0.0:
                return hold_hip, hold_knee, True
            direction = math.atan2(y, x)  # robust for subnormal and huge targets
            r = self.r_max if r > self.r_max else self.r_min
            x = r * math.cos(direction)
            y = r * math.sin(direction)
            saturated = True
        c = (r * r - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
        c = 1.0 if c > 1.0 else (-1.0 if c < -1.0 else c)
        s = math.sqrt(1.0 - c * c)
        theta1 = math.atan2(s, c)
        hip = math.atan2(y, x) - math.atan2(l2 * s, l1 + l2 * c) + HALF_PI
        if hip >= math.pi:
            hip -= TWO_PI
        elif hip < -math.pi:
            hip += TWO_PI
        knee = hip + theta1
        if hip < self.hip_min or hip > self.hip_max or knee < self.knee_min \
                or knee > self.knee_max:
            hip = min(max(hip, self.hip_min), self.hip_max)
            knee = min(max(knee, self.knee_min), self.knee_max)
            relative = knee - hip
            if relative < self.theta1_min or relative > self.theta1_max:
                return hold_hip, hold_knee, True
            saturated = True
        return hip, knee, saturated


def _theta1(r: float, l1: float, l2: float) -> float:
    c = (r * r - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    c = min(max(c, -1.0), 1.0)
    return math.atan2(math.sqrt(1.0 - c * c), c)
