"""Leg IK / FK (paper eq. 5-8): round trips over the workspace, motor-angle mapping, clamping."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from controller.kinematics import (
    LegIK,
    forward,
    in_workspace,
    inverse,
    knee_position,
    workspace_radii,
)
from controller.parameters import ControllerParameters

L1, L2 = 0.25, 0.35
IK = LegIK()


def test_reference_start_pose_puts_the_toe_under_the_hip() -> None:
    q = ControllerParameters()
    x, y = forward(q.hip_start, q.knee_start, L1, L2)
    assert float(x) == pytest.approx(0.0, abs=1e-3)
    assert float(y) == pytest.approx(-0.58, abs=1e-3)


def test_motor_angle_convention() -> None:
    # both motors at 0: femur and tibia straight down, toe at -(l1 + l2)
    x, y = forward(0.0, 0.0, L1, L2)
    assert (float(x), float(y)) == pytest.approx((0.0, -0.6), abs=1e-15)
    # a positive hip angle swings the toe forward, a positive knee angle too
    assert float(forward(0.1, 0.0, L1, L2)[0]) > 0.0
    assert float(forward(0.0, 0.1, L1, L2)[0]) > 0.0
    # knee motor = absolute tibia direction + pi/2, independent of the hip (parallelogram)
    hip, knee = 0.3, -0.2
    kx, ky = knee_position(hip, L1)
    tx, ty = forward(hip, knee, L1, L2)
    assert math.atan2(ty - ky, tx - kx) + math.pi / 2 == pytest.approx(knee, abs=1e-12)


radius = st.floats(abs(L1 - L2) + 1e-3, L1 + L2 - 1e-3)
angle = st.floats(-math.pi, math.pi)


@settings(derandomize=True, max_examples=200, deadline=None)
@given(r=radius, a=angle)
def test_fk_of_ik_is_identity_over_the_workspace(r, a) -> None:
    x, y = r * math.cos(a), r * math.sin(a)
    hip, knee = inverse(x, y, L1, L2)
    fx, fy = forward(hip, knee, L1, L2)
    assert float(fx) == pytest.approx(x, abs=1e-9)
    assert float(fy) == pytest.approx(y, abs=1e-9)
    kx, ky = knee_position(hip, L1)
    assert math.hypot(x - float(kx), y - float(ky)) == pytest.approx(L2, abs=1e-9)
    theta1 = float(knee - hip)
    assert 0.0 <= theta1 <= math.pi  # the knee bends one way only (s = +sqrt)


@settings(derandomize=True, max_examples=200, deadline=None)
@given(hip=st.floats(-math.pi + 1e-3, math.pi - 1e-3), theta1=st.floats(0.02, math.pi - 0.02))
def test_ik_of_fk_is_identity(hip, theta1) -> None:
    knee = hip + theta1
    x, y = forward(hip, knee, L1, L2)
    h, k = inverse(x, y, L1, L2)
    # near the workspace's edges the angles are ill-conditioned: compare to 1e-6 rad
    assert float(h) == pytest.approx(hip, abs=1e-6)
    assert float(k) == pytest.approx(knee, abs=1e-6)


@settings(derandomize=True, max_examples=200, deadline=None)
@given(r=radius, a=st.floats(-math.pi / 2 - 1.0, -math.pi / 2 + 1.0))
def test_safe_ik_equals_plain_ik_inside_the_limits(r, a) -> None:
    x, y = r * math.cos(a), r * math.sin(a)
    hip, knee = (float(v) for v in inverse(x, y, L1, L2))
    assume(IK.r_min <= r <= IK.r_max)
    assume(IK.hip_min <= hip <= IK.hip_max and IK.knee_min <= knee <= IK.knee_max)
    h, k, sat = IK.solve(x, y, 9.0, 9.0)
    assert not sat
    assert (h, k) == pytest.approx((hip, knee), abs=1e-12)


def test_target_beyond_reach_is_clamped_to_the_boundary() -> None:
    h, k, sat = IK.solve(0.0, -0.9, 0.0, 0.0)
    assert sat
    x, y = (float(v) for v in forward(h, k, L1, L2))
    assert (x, y) == pytest.approx((0.0, -IK.r_max), abs=1e-12)
    free = LegIK(hip_min=-4.0, hip_max=4.0, knee_min=-4.0, knee_max=4.0)  # no motor limits
    h, k, sat = free.solve(0.01, -0.05, 0.0, 0.0)  # inside the inner hole
    assert sat
    x, y = (float(v) for v in forward(h, k, L1, L2))
    assert math.hypot(x, y) == pytest.approx(free.r_min, abs=1e-12)
    assert math.atan2(y, x) == pytest.approx(math.atan2(-0.05, 0.01), abs=1e-9)  # radial


def test_motor_angle_limits_clamp_the_command() -> None:
    x, y = (float(v) for v in forward(0.5, 1.5, L1, L2))  # reachable, knee beyond 1.25 rad
    h, k, sat = IK.solve(x, y, 0.0, 0.0)
    assert sat
    assert (h, k) == pytest.approx((0.5, IK.knee_max), abs=1e-12)
    # hip beyond its limit: clamping both motors would straighten the leg past the
    # margin, so the last valid command is held
    x, y = (float(v) for v in forward(1.4, 1.6, L1, L2))
    assert IK.solve(x, y, -0.3, 0.2) == (-0.3, 0.2, True)


@pytest.mark.parametrize("x, y", [(math.nan, -0.5), (0.0, math.inf), (-math.inf, math.nan),
                                  (0.0, 0.0)])
def test_undefined_target_holds_the_last_command(x, y) -> None:
    assert IK.solve(x, y, 0.12, 0.34) == (0.12, 0.34, True)


@settings(derandomize=True, max_examples=200, deadline=None)
@given(x=st.floats(allow_nan=True, allow_infinity=True),
       y=st.floats(allow_nan=True, allow_infinity=True))
def test_safe_ik_never_returns_nan_and_stays_reachable(x, y) -> None:
    h, k, _ = IK.solve(x, y, -0.3, 0.2)
    assert math.isfinite(h) and math.isfinite(k)
    assert IK.hip_min <= h <= IK.hip_max and IK.knee_min <= k <= IK.knee_max
    fx, fy = (float(v) for v in forward(h, k, L1, L2))
    r = math.hypot(fx, fy)
    assert IK.r_min - 1e-9 <= r <= IK.r_max + 1e-9


def test_workspace() -> None:
    assert workspace_radii(L1, L2) == pytest.approx((0.1, 0.6))
    assert workspace_radii(L1, L2, 0.005) == pytest.approx((0.105, 0.595))
    inside = in_workspace([0.0, 0.0, 0.0, np.nan], [-0.58, -0.61, -0.05, -0.5], L1, L2)
    assert inside.tolist() == [True, False, False, False]
