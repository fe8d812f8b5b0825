"""JointServo: the linear joint-servo plant against analytic responses and energy balance."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cosim import Causality, ConfigurationError, StepFailed
from plant.laelaps import ActuatorParameters, LegParameters
from plant.servo import (
    MOTORS,
    JointServo,
    ServoParameters,
    hip_link_inertia,
    knee_link_inertia,
)


def started(servo: JointServo, **params: float) -> JointServo:
    for name, value in params.items():
        servo.set(name, value)
    servo.setup_experiment(0.0)
    servo.enter_initialization_mode()
    servo.exit_initialization_mode()
    return servo


def test_variables_are_the_robot_motor_names() -> None:
    md = JointServo().model_description
    assert len(MOTORS) == 8
    for m in MOTORS:
        assert md.variable(f"{m}.torque").causality is Causality.INPUT
        assert md.variable(f"{m}.torque").unit == "N.m"
        assert md.variable(f"{m}.angle").unit == "rad"
        assert md.variable(f"{m}.velocity").unit == "rad/s"
    assert not md.has_feedthrough


def test_constant_torque_from_rest_matches_the_analytic_solution() -> None:
    s = started(JointServo(["LF.hip"]))
    j, b, q0 = s.get("LF.hip.inertia"), s.get("LF.hip.damping"), s.get("LF.hip.angle")
    tau = 2.0
    s.set("LF.hip.torque", tau)
    for k in range(500):
        s.do_step(k * 1e-3, 1e-3)
    t = 0.5
    w = tau / b * (1.0 - math.exp(-b * t / j))
    q = q0 + tau / b * (t - j / b * (1.0 - math.exp(-b * t / j)))
    assert s.get("LF.hip.velocity") == pytest.approx(w, rel=1e-10)
    assert s.get("LF.hip.angle") == pytest.approx(q, rel=1e-10)


def test_free_coasting_decays_with_the_time_constant_j_over_b() -> None:
    s = started(JointServo(["RH.knee"]), **{"RH.knee.velocity_start": 3.0,
                                            "RH.knee.angle_start": 0.0})
    j, b = s.get("RH.knee.inertia"), s.get("RH.knee.damping")
    for k in range(2000):
        s.do_step(k * 1e-3, 1e-3)
    assert s.get("RH.knee.velocity") == pytest.approx(3.0 * math.exp(-b * 2.0 / j), rel=1e-10)
    assert s.get("RH.knee.angle") == pytest.approx(3.0 * j / b * (1 - math.exp(-b * 2.0 / j)),
                                                   rel=1e-10)


def test_work_done_equals_kinetic_energy_without_friction() -> None:
    s = started(JointServo(["LH.hip"]), **{"LH.hip.damping": 0.0})
    j = s.get("LH.hip.inertia")
    rng = np.random.default_rng(3)
    work = 0.0
    for k in range(300):
        tau = float(rng.uniform(-5.0, 5.0))
        s.set("LH.hip.torque", tau)
        before = s.get("LH.hip.angle")
        s.do_step(k * 1e-3, 1e-3)
        work += tau * (s.get("LH.hip.angle") - before)  # torque is constant over the step
    energy = 0.5 * j * s.get("LH.hip.velocity") ** 2
    assert energy == pytest.approx(work, rel=1e-9)


def test_the_step_is_exact_for_a_held_torque() -> None:
    fine = started(JointServo(["LF.knee"]))
    coarse = started(JointServo(["LF.knee"]))
    for s in (fine, coarse):
        s.set("LF.knee.torque", -1.5)
    for k in range(10):
        fine.do_step(k * 1e-3, 1e-3)
    coarse.do_step(0.0, 1e-2)
    assert fine.get("LF.knee.angle") == pytest.approx(coarse.get("LF.knee.angle"), abs=1e-14)


def test_link_inertias_from_the_leg_data() -> None:
    g = LegParameters()
    carried = (g.tibia.mass + g.foot.mass + 2 * g.spring_part_mass) * g.femur_length ** 2
    assert hip_link_inertia() > carried  # plus the femur and rod turning
    assert hip_link_inertia() == pytest.approx(0.06275, abs=1e-5)
    assert knee_link_inertia() == pytest.approx(0.04005, abs=1e-5)
    with_rotor = ServoParameters.with_rotors()
    a = ActuatorParameters()
    assert with_rotor.inertia("hip") == pytest.approx(
        hip_link_inertia() + a.hip_gear_ratio ** 2 * a.hip_rotor_inertia)
    assert JointServo(reflected_rotor=True).get("RF.knee.inertia") == \
        pytest.approx(with_rotor.inertia("knee"))


def test_bad_configuration_is_reported() -> None:
    with pytest.raises(ConfigurationError, match="'LF.ankle' must be"):
        JointServo(["LF.ankle"])
    with pytest.raises(ConfigurationError, match="unique"):
        JointServo(["LF.hip", "LF.hip"])
    s = JointServo(["LF.hip"])
    s.set("LF.hip.inertia", 0.0)
    s.setup_experiment(0.0)
    s.enter_initialization_mode()
    with pytest.raises(ConfigurationError, match="LF.hip.inertia must be a finite number > 0"):
        s.exit_initialization_mode()


def test_non_finite_torque_fails_the_step() -> None:
    s = started(JointServo())
    s.set("RF.knee.torque", math.inf)
    with pytest.raises(StepFailed, match="RF.knee.torque is not finite"):
        s.do_step(0.0, 1e-3)


def test_snapshot_and_restore() -> None:
    s = started(JointServo())
    s.set("LF.hip.torque", 1.0)
    s.do_step(0.0, 1e-3)
    snap = s.get_state()
    s.do_step(1e-3, 1e-3)
    after = s.get("LF.hip.angle")
    s.set_state(snap)
    s.do_step(1e-3, 1e-3)
    assert s.get("LF.hip.angle") == after
