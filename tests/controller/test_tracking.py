"""Toe tracking: the controller driving an ideal kinematic leg (JointServo + the virtual leg's FK).

The servo motors are the leg's ideal joints; the toe is the forward kinematics of their
angles. Bounds measured with the paper's printed ellipse and PID (``PRINTED``) are in
docs/controller.md.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from controller import LaelapsController
from controller.kinematics import forward
from controller.parameters import LEGS
from controller.trajectory import toe_targets

from .servo_loop import MOTORS, build_loop, joint_references

PRINTED = {"convention": "paper", "derivative": "velocity"}
"""The printed equations' ellipse (0.06 m x 0.03 m) and PID (derivative on the velocity)."""


def trot(stop: float = 1.0, **options) -> tuple[dict[str, np.ndarray], LaelapsController]:
    c = LaelapsController(**options)
    q = c.parameters
    master = build_loop(c)
    r0 = joint_references(q, np.array([0.0]), {leg: q.xc_start for leg in LEGS},
                          {leg: q.yc_start for leg in LEGS})
    for m in MOTORS:
        master.set(f"plant.{m}.angle_start", float(r0[m][0]))
    rec = master.add_recorder(["plant.*", "controller.*"])
    master.initialize()
    master.run(stop)
    return rec.arrays(), c


def toe_errors(data: dict[str, np.ndarray], c: LaelapsController) -> np.ndarray:
    """Distance between the planned toe and the leg's toe, after the first gait cycle, m."""
    q = c.parameters
    t = data["time"]
    after = t > 2 * math.pi / q.omega
    errors = []
    for leg in LEGS:
        x, y = toe_targets(t, q.xc_start, q.yc_start, q.phase(leg), q.a, q.b, q.omega, q.sense)
        fx, fy = forward(data[f"plant.{leg}.hip.angle"], data[f"plant.{leg}.knee.angle"],
                         q.l1, q.l2)
        errors.append(np.hypot(fx - x, fy - y)[after])
    return np.array(errors)


def test_commanded_angles_put_an_ideal_leg_exactly_on_the_semi_ellipse() -> None:
    data, c = trot(stop=0.25)
    q = c.parameters
    for leg in LEGS:
        fx, fy = forward(data[f"controller.{leg}.hip.angle_ref"],
                         data[f"controller.{leg}.knee.angle_ref"], q.l1, q.l2)
        np.testing.assert_allclose(fx, data[f"controller.{leg}.toe.x_ref"], atol=1e-12)
        np.testing.assert_allclose(fy, data[f"controller.{leg}.toe.y_ref"], atol=1e-12)
        assert np.ptp(data[f"controller.{leg}.toe.x_ref"]) == pytest.approx(2 * q.a, abs=2e-3)


def velocity_lag_bound(c: LaelapsController, damping: float) -> float:
    """Largest toe error from the loop's velocity lag, m.

    With the derivative on the measured velocity a set-point moving at speed w leaves
    the error e = (d + b) w / p (a lag of (d + b) / p), and the toe's peak speed on the
    ellipse is a * omega.
    """
    q = c.parameters
    return q.a * q.omega * (q.d + damping) / q.p


def test_toe_tracking_error_at_the_paper_gains_is_the_velocity_lag() -> None:
    data, c = trot(**PRINTED)
    e = toe_errors(data, c)
    # measured: 25.8 mm max, 19.0 mm rms (docs/controller.md)
    assert e.max() == pytest.approx(velocity_lag_bound(c, 0.05), rel=0.05)
    assert e.max() < 0.028
    assert np.sqrt(np.mean(e ** 2)) < 0.020
    for leg in LEGS:
        assert np.max(np.abs(data[f"controller.{leg}.hip.torque"])) < c.parameters.torque_limit


@pytest.mark.parametrize("omega", [15.0, 20.0])
def test_tracking_error_scales_with_the_gait_rate(omega) -> None:
    data, c = trot(omega=omega, **PRINTED)
    assert toe_errors(data, c).max() == pytest.approx(velocity_lag_bound(c, 0.05), rel=0.05)


def test_derivative_on_the_error_removes_the_velocity_lag() -> None:
    # the reference's ros_control PID differentiates the error: the set-point's rate
    # enters as d dr/dt and cancels the d w / p part of the lag, leaving b w / p plus
    # the inertia's and the sampling's share (measured: 6.0 mm max, 3.3 mm rms)
    lagging, c = trot(convention="paper", derivative="difference")
    on_error, _ = trot(convention="paper", derivative="error")
    e_lag, e_err = toe_errors(lagging, c), toe_errors(on_error, c)
    assert e_lag.max() == pytest.approx(velocity_lag_bound(c, 0.05), rel=0.05)
    assert e_err.max() < 0.3 * e_lag.max()
    assert np.sqrt(np.mean(e_err ** 2)) < 0.25 * np.sqrt(np.mean(e_lag ** 2))
