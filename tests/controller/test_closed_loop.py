"""Controller + JointServo in the master vs the same loop in python-control alone.

The master runs Gauss-Seidel at 1 ms: the controller computes each torque from the
servo's outputs at t_k, the servo integrates [t_k, t_k+1] with it held. python-control
computes the loop from c2d(plant) and the PID's discrete transfer functions. While no
limit is active the two must agree to 1e-6 rad.
"""

from __future__ import annotations

import math
from dataclasses import replace

import control
import numpy as np
import pytest

from controller import LaelapsController
from controller.parameters import LEGS, ControllerParameters
from plant.servo import ServoParameters

from .servo_loop import MOTORS, build_loop, joint_references, linear_loop, margins


def run_and_compare(controller: LaelapsController, events, stop: float, start_at_reference=True):
    """Run the master with set-point ``events`` [(time, name, value)], compare with python-control.

    Returns the largest angle difference (rad) and the recorded arrays.
    """
    q = controller.parameters
    master = build_loop(controller)
    rec = master.add_recorder(["plant.*", "controller.*"])
    xc0 = {leg: q.xc_start for leg in LEGS}
    yc0 = {leg: q.yc_start for leg in LEGS}
    if start_at_reference:  # servo starts on the first set-point: no initial transient
        r0 = joint_references(q, np.array([0.0]), xc0, yc0)
        for m in MOTORS:
            master.set(f"plant.{m}.angle_start", float(r0[m][0]))
    master.initialize()
    for when, name, value in sorted(events):
        master.run(when)
        master.set(f"controller.{name}", value)
    master.run(stop)
    data = rec.arrays()
    t = data["time"]
    xc = {leg: np.full(t.shape, xc0[leg]) for leg in LEGS}
    yc = {leg: np.full(t.shape, yc0[leg]) for leg in LEGS}
    for when, name, value in events:
        leg, _, coord = name.split(".")
        (xc if coord == "xc" else yc)[leg][t >= when - 1e-12] = value
    refs = joint_references(q, t, xc, yc)
    servo = master.components["plant"]
    worst = 0.0
    for m in MOTORS:
        loop = linear_loop(servo.get(f"{m}.inertia"), servo.get(f"{m}.damping"), q)
        q0 = data[f"plant.{m}.angle"][0]
        resp = control.forced_response(loop, T=t, U=refs[m] - q0, X0=0.0)
        angle = resp.outputs[0] + q0
        worst = max(worst, float(np.max(np.abs(angle - data[f"plant.{m}.angle"]))))
        # the torque the controller computed at t_k is recorded (held) at t_k+1
        np.testing.assert_allclose(resp.outputs[1][:-1], data[f"controller.{m}.torque"][1:],
                                   atol=1e-6)
        np.testing.assert_allclose(refs[m][:-1], data[f"controller.{m}.angle_ref"][1:],
                                   atol=1e-12)
    return worst, data


def assert_no_limit_active(data, q: ControllerParameters) -> None:
    for leg in LEGS:
        assert np.all(data[f"controller.{leg}.ik.saturated"] == 0.0)
        for joint, limit in (("hip", q.hip_speed_limit), ("knee", q.knee_speed_limit)):
            assert np.max(np.abs(data[f"controller.{leg}.{joint}.torque"])) < q.torque_limit
            assert np.max(np.abs(data[f"plant.{leg}.{joint}.velocity"])) < limit


def test_gauss_seidel_steps_the_controller_first() -> None:
    assert build_loop().order == ["controller", "plant"]


@pytest.mark.parametrize("derivative", ["velocity", "difference"])
def test_set_point_steps_agree_with_python_control(derivative) -> None:
    c = LaelapsController(a=0.0, b=0.0, derivative=derivative)  # toe held at the centre
    events = [(0.05, "LF.toe.xc", 0.015), (0.1, "RH.toe.yc", -0.51),
              (0.2, "RF.toe.xc", -0.01), (0.2, "LH.toe.yc", -0.535)]
    worst, data = run_and_compare(c, events, stop=0.4)
    assert_no_limit_active(data, c.parameters)
    moved = np.ptp(data["plant.LF.hip.angle"])
    assert moved > 0.02  # the step really moved the joint
    assert worst < 1e-6


@pytest.mark.parametrize("derivative", ["velocity", "difference"])
def test_sinusoidal_set_point_agrees_with_python_control(derivative) -> None:
    # b = 0: the toe moves on the line y = yc, x = xc - a cos(omega t + phi)
    c = LaelapsController(a=0.02, b=0.0, omega=2 * math.pi * 2.0, derivative=derivative)
    worst, data = run_and_compare(c, [], stop=0.5)
    assert_no_limit_active(data, c.parameters)
    assert np.ptp(data["plant.RF.hip.angle"]) > 0.05
    assert worst < 1e-6


def test_limits_make_the_loop_nonlinear_and_keep_torque_and_speed_bounded() -> None:
    c = LaelapsController(a=0.0, b=0.0)
    q = c.parameters
    master = build_loop(c)
    rec = master.add_recorder(["plant.LF.*", "controller.LF.*"])
    master.initialize()  # servo at the reference pose, far from the first set-point
    master.run(0.3)
    data = rec.arrays()
    servo = master.components["plant"]
    for joint, limit in (("hip", q.hip_speed_limit), ("knee", q.knee_speed_limit)):
        torque = data[f"controller.LF.{joint}.torque"]
        assert np.max(np.abs(torque)) == q.torque_limit  # saturated
        # once past the limit a motor only coasts or brakes: it can overshoot the
        # speed limit by at most one step of full torque
        overshoot = q.torque_limit * q.period / servo.get(f"LF.{joint}.inertia")
        assert np.max(np.abs(data[f"plant.LF.{joint}.velocity"])) <= limit + overshoot
    speed = np.abs(data["plant.LF.hip.velocity"])
    assert speed.max() > q.hip_speed_limit  # the guard was needed
    # and the linear python-control loop no longer describes it
    t = data["time"]
    r = data["controller.LF.hip.angle_ref"][1:]
    loop = linear_loop(servo.get("LF.hip.inertia"), servo.get("LF.hip.damping"), q)
    q0 = data["plant.LF.hip.angle"][0]
    linear = control.forced_response(loop, T=t[:-1], U=r - q0, X0=0.0).outputs[0] + q0
    assert np.max(np.abs(linear - data["plant.LF.hip.angle"][:-1])) > 1e-2


@pytest.mark.parametrize("joint", ["hip", "knee"])
def test_margins_with_the_derivative_on_the_velocity(joint) -> None:
    sp = ServoParameters()
    q = ControllerParameters(derivative="velocity")  # the printed equations' PID
    m = margins(sp.inertia(joint), getattr(sp, f"{joint}_damping"), q)
    expected_pm = {"hip": 63.3, "knee": 67.8}[joint]  # docs/controller.md
    assert m["phase_margin_deg"] == pytest.approx(expected_pm, abs=0.2)
    assert math.isinf(m["gain_margin"])
    loop = linear_loop(sp.inertia(joint), getattr(sp, f"{joint}_damping"), q)
    assert np.max(np.abs(np.linalg.eigvals(loop.A))) < 1.0  # closed loop stable
    # the Nyquist-frequency gain margin is where scaling all gains destabilises the loop
    factor = m["nyquist_gain_margin"]
    assert factor == pytest.approx({"hip": 12.55, "knee": 8.01}[joint], abs=0.01)
    for scale, stable in ((0.98 * factor, True), (1.02 * factor, False)):
        scaled = replace(q, p=q.p * scale, i=q.i * scale, d=q.d * scale)
        poles = np.linalg.eigvals(linear_loop(sp.inertia(joint), 0.05, scaled).A)
        assert bool(np.max(np.abs(poles)) < 1.0) is stable


@pytest.mark.parametrize("joint", ["hip", "knee"])
def test_margins_at_the_default_gains(joint) -> None:
    """The default PID (derivative on the error) has a finite gain margin, at ~1.5 kHz."""
    sp = ServoParameters()
    q = ControllerParameters()
    assert q.derivative == "error"
    m = margins(sp.inertia(joint), getattr(sp, f"{joint}_damping"), q)
    expected = {"hip": (59.2, 11.71), "knee": (60.8, 7.48)}[joint]  # docs/controller.md
    assert m["phase_margin_deg"] == pytest.approx(expected[0], abs=0.2)
    assert m["gain_margin"] == pytest.approx(expected[1], abs=0.01)
    for scale, stable in ((0.98 * m["gain_margin"], True), (1.02 * m["gain_margin"], False)):
        scaled = replace(q, p=q.p * scale, i=q.i * scale, d=q.d * scale)
        damping = getattr(sp, f"{joint}_damping")
        poles = np.linalg.eigvals(linear_loop(sp.inertia(joint), damping, scaled).A)
        assert bool(np.max(np.abs(poles)) < 1.0) is stable
