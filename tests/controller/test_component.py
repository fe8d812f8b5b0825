"""LaelapsController as a cosim Component: variables, feedthrough, parameters, state, errors."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controller import LaelapsController
from controller.kinematics import LegIK, forward
from controller.parameters import LEGS, PARAMETER_VARIABLES, ControllerParameters
from controller.pid import pid_step
from controller.trajectory import toe_target
from cosim import Causality, ConfigurationError, LifecycleError, StepFailed

H = 1e-3


def started(c: LaelapsController | None = None, t0: float = 0.0) -> LaelapsController:
    c = c or LaelapsController()
    c.setup_experiment(t0)
    c.enter_initialization_mode()
    c.exit_initialization_mode()
    return c


def run(c: LaelapsController, n: int) -> np.ndarray:
    outs = []
    for _ in range(n):
        c.do_step(c.time, H)
        outs.append(c.get_real(np.arange(len(c.model_description.variables))).copy())
    return np.array(outs)


def test_contract_variables_and_units() -> None:
    md = LaelapsController().model_description
    for leg in LEGS:
        for name, unit in (("toe.xc", "m"), ("toe.yc", "m"), ("hip.angle", "rad"),
                           ("knee.angle", "rad"), ("hip.velocity", "rad/s"),
                           ("knee.velocity", "rad/s")):
            v = md.variable(f"{leg}.{name}")
            assert (v.causality, v.unit) == (Causality.INPUT, unit)
        for name, unit in (("hip.torque", "N.m"), ("knee.torque", "N.m"), ("toe.x_ref", "m"),
                           ("toe.y_ref", "m"), ("hip.angle_ref", "rad"),
                           ("knee.angle_ref", "rad"), ("ik.saturated", "")):
            v = md.variable(f"{leg}.{name}")
            assert (v.causality, v.unit) == (Causality.OUTPUT, unit)


def test_every_parameter_has_the_default_that_reproduces_the_paper() -> None:
    c = LaelapsController()
    expected = {"pid.p": 700.0, "pid.i": 1.0, "pid.d": 10.0, "pid.torque_limit": 50.0,
                "trajectory.a": 0.03, "trajectory.b": 0.06, "trajectory.omega": 30.0,
                "trajectory.sense": 1.0, "kinematics.l1": 0.25, "kinematics.l2": 0.35,
                "control.period": 1e-3, "RH.trajectory.phase": 0.0,
                "LF.trajectory.phase": 0.0, "RF.trajectory.phase": math.pi,
                "LH.trajectory.phase": math.pi}
    for name, value in expected.items():
        assert c.get(name) == pytest.approx(value)
        assert c.model_description.variable(name).causality is Causality.PARAMETER
    assert set(c.model_description.names(Causality.PARAMETER)) == set(PARAMETER_VARIABLES)


def test_direct_feedthrough_is_per_motor_and_per_leg() -> None:
    md = LaelapsController().model_description
    assert md.depends_directly("LF.hip.torque", "LF.hip.angle")
    assert md.depends_directly("LF.hip.torque", "LF.hip.velocity")
    assert md.depends_directly("LF.hip.torque", "LF.toe.xc")
    assert md.depends_directly("LF.knee.torque", "LF.toe.yc")
    assert md.depends_directly("LF.knee.torque", "LF.knee.angle")
    assert not md.depends_directly("LF.hip.torque", "LF.knee.angle")
    assert not md.depends_directly("LF.hip.torque", "RF.toe.xc")
    assert md.depends_directly("RH.toe.x_ref", "RH.toe.xc")
    assert not md.depends_directly("RH.toe.x_ref", "RH.hip.angle")


def test_one_step_is_planner_then_ik_then_pid() -> None:
    c = LaelapsController()
    c.set("RF.toe.xc", 0.03)
    c.set("RF.hip.angle", -0.2)
    c.set("RF.hip.velocity", 0.4)
    c.set("RF.knee.angle", 0.1)
    started(c, t0=0.25)
    q = c.parameters
    c.do_step(0.25, H)
    x, y = toe_target(0.25, 0.03, q.yc_start, q.phase_RF, q.a, q.b, q.omega, q.sense)
    hip, knee, sat = LegIK().solve(x, y, 0.0, 0.0)
    assert not sat
    assert (c.get("RF.toe.x_ref"), c.get("RF.toe.y_ref")) == pytest.approx((x, y), abs=1e-15)
    assert c.get("RF.hip.angle_ref") == pytest.approx(hip, abs=1e-15)
    tau, _ = pid_step(hip + 0.2, 0.4, 0.4, 0.0, q.p, q.i, q.d, q.period, q.torque_limit,
                      q.integral_limit, q.hip_speed_limit)
    assert c.get("RF.hip.torque") == pytest.approx(tau, abs=1e-12)
    assert c.get("RF.ik.saturated") == 0.0


def test_outputs_are_valid_after_initialization_and_do_not_change_the_state() -> None:
    a = started()
    assert a.get("LF.toe.y_ref") == pytest.approx(a.parameters.yc_start)
    assert a.get("LF.hip.torque") != 0.0
    b = started()
    np.testing.assert_array_equal(run(a, 5), run(b, 5))


def test_keyword_overrides_and_errors() -> None:
    c = LaelapsController(p=800.0, omega=20.0, sense=-1.0)
    assert (c.get("pid.p"), c.get("trajectory.omega"), c.get("trajectory.sense")) == \
        (800.0, 20.0, -1.0)
    with pytest.raises(ConfigurationError, match="unknown controller parameter.*gain"):
        LaelapsController(gain=3.0)
    with pytest.raises(ConfigurationError, match="sense must be"):
        LaelapsController(sense=0.5)
    with pytest.raises(ConfigurationError, match="derivative must be one of"):
        LaelapsController(derivative="filtered")
    with pytest.raises(ConfigurationError, match="'omega' must be finite"):
        LaelapsController(omega=math.nan)
    with pytest.raises(ConfigurationError, match="either parameters or convention"):
        LaelapsController(ControllerParameters(), convention="paper")


def test_parameters_set_as_variables_take_effect_and_are_checked() -> None:
    c = LaelapsController()
    c.set("pid.p", 0.0)
    c.set("pid.d", 0.0)
    c.set("pid.i", 0.0)
    started(c)
    c.do_step(0.0, H)
    assert c.get("LF.hip.torque") == 0.0
    with pytest.raises(LifecycleError, match="trajectory.a"):
        c.set("trajectory.a", 0.02)            # fixed: only before initialisation
    bad = LaelapsController()
    bad.set("pid.torque_limit", -1.0)
    bad.setup_experiment(0.0)
    bad.enter_initialization_mode()
    with pytest.raises(ConfigurationError, match="torque_limit must be > 0"):
        bad.exit_initialization_mode()


def test_the_pid_gains_are_tunable_between_steps_and_a_restore_undoes_them() -> None:
    """pid.p, pid.i, pid.d and pid.torque_limit change from the next step; a refused value
    leaves the old one; a snapshot taken before the change brings the old gains back."""
    c = started()
    snap = c.get_state()
    c.do_step(0.0, H)
    before = c.get("LF.hip.torque")
    c.set_state(snap)
    c.set("pid.torque_limit", 1e-3)
    c.do_step(0.0, H)
    assert abs(c.get("LF.hip.torque")) <= 1e-3 < abs(before)
    with pytest.raises(ConfigurationError, match="torque_limit must be > 0"):
        c.set("pid.torque_limit", -1.0)
    assert c.get("pid.torque_limit") == 1e-3
    c.set_state(snap)
    assert c.get("pid.torque_limit") == 50.0
    c.do_step(0.0, H)
    assert c.get("LF.hip.torque") == before


def test_step_size_must_be_the_control_period() -> None:
    c = started()
    with pytest.raises(ConfigurationError, match="control.period is 0.001 s"):
        c.do_step(0.0, 2e-3)
    c2 = LaelapsController(period=2e-3)
    started(c2)
    c2.do_step(0.0, 2e-3)
    assert c2.time == pytest.approx(2e-3)


def test_nan_or_unreachable_target_holds_a_valid_command() -> None:
    c = started()
    c.do_step(0.0, H)
    held = (c.get("LF.hip.angle_ref"), c.get("LF.knee.angle_ref"))
    c.set("LF.toe.xc", math.nan)
    c.do_step(c.time, H)
    assert (c.get("LF.hip.angle_ref"), c.get("LF.knee.angle_ref")) == held
    assert c.get("LF.ik.saturated") == 1.0
    assert c.get("RF.ik.saturated") == 0.0
    outputs = [c.value_reference(n) for n in c.model_description.names(Causality.OUTPUT)]
    assert np.all(np.isfinite(c.get_real(outputs)))
    x, y = forward(*held, 0.25, 0.35)
    assert (c.get("LF.toe.x_ref"), c.get("LF.toe.y_ref")) == pytest.approx((x, y))
    c.set("LF.toe.xc", 0.0)
    c.set("LF.toe.yc", -2.0)  # far below reach: clamped onto the outer boundary
    c.do_step(c.time, H)
    assert c.get("LF.ik.saturated") == 1.0
    r = math.hypot(c.get("LF.toe.x_ref"), c.get("LF.toe.y_ref"))
    assert r == pytest.approx(0.595)


def test_nan_measurement_fails_the_step_naming_the_input() -> None:
    c = started()
    c.set("LH.knee.velocity", math.nan)
    with pytest.raises(StepFailed, match="LH.knee.velocity is nan"):
        c.do_step(0.0, H)


@pytest.mark.parametrize("derivative", ["velocity", "difference", "error"])
def test_state_snapshots_restore_everything(derivative) -> None:
    c = LaelapsController(derivative=derivative, i=500.0)  # a visible integrator
    started(c)
    rng = np.random.default_rng(0)

    def drive(n: int) -> np.ndarray:
        out = []
        for k in range(n):
            c.set("LF.hip.angle", -0.3 + 0.01 * math.sin(k))
            c.set("LF.hip.velocity", 0.2 * math.cos(k))
            c.set("LF.toe.xc", math.nan if k == 3 else 0.01 * k)
            out.append(run(c, 1)[0])
        return np.array(out)

    drive(7)
    snap = c.get_state()
    first = drive(10)
    c.set_state(snap)
    second = drive(10)
    np.testing.assert_array_equal(first, second)
    # the snapshot is a deep copy both ways
    kept = list(snap.internal["integral"])
    c.set_state(snap)
    snap.internal["integral"][0] = rng.normal()
    assert c.get_state().internal["integral"] == kept
    drive(3)
    assert snap.internal["held"] != c.get_state().internal["held"]
    assert c.time == pytest.approx(10e-3)  # 7 steps, restored, 3 more


def test_reset_returns_to_the_start() -> None:
    c = LaelapsController()
    c.set("pid.p", 10.0)
    started(c)
    first = run(c, 3)
    c.reset()
    assert c.get("pid.p") == 700.0
    c.set("pid.p", 10.0)
    started(c)
    np.testing.assert_array_equal(run(c, 3), first)


def test_trajectory_time_is_the_cosimulation_time() -> None:
    c = started(t0=0.5)
    c.do_step(0.5, H)
    q = c.parameters
    x, y = toe_target(0.5, q.xc_start, q.yc_start, q.phase_LH, q.a, q.b, q.omega, q.sense)
    assert (c.get("LH.toe.x_ref"), c.get("LH.toe.y_ref")) == pytest.approx((x, y), abs=1e-15)


def test_centre_rate_limit_moves_the_centre_at_that_rate() -> None:
    limited = started(LaelapsController(centre_rate_limit=0.5))
    free = started(LaelapsController())
    run(limited, 5), run(free, 5)
    for c in (limited, free):
        c.set("LF.toe.xc", 0.08)   # a step of 0.08 m
        c.set("RH.toe.yc", -0.50)  # and of 0.025 m
    lag_x, lag_y = [], []
    for _ in range(200):
        run(limited, 1), run(free, 1)
        # the target is the centre plus the same ellipse point: the difference is the lag
        lag_x.append(free.get("LF.toe.x_ref") - limited.get("LF.toe.x_ref"))
        lag_y.append(limited.get("RH.toe.y_ref") - free.get("RH.toe.y_ref"))
    k = np.arange(1, 201)
    np.testing.assert_allclose(lag_x, np.maximum(0.08 - 0.5e-3 * k, 0.0), atol=1e-12)
    np.testing.assert_allclose(lag_y, -np.maximum(0.025 - 0.5e-3 * k, 0.0), atol=1e-12)
    # a non-finite centre leaves the planner's centre where it was
    limited.set("LF.toe.xc", math.nan)
    before = limited.get_state().internal["centres"]
    run(limited, 3)
    assert limited.get_state().internal["centres"] == before


def test_centre_rate_limit_is_state_and_a_parameter() -> None:
    c = started(LaelapsController(centre_rate_limit=0.2))
    assert c.get("trajectory.centre_rate_limit") == 0.2
    run(c, 3)
    c.set("LF.toe.xc", 0.1)
    run(c, 10)
    snap = c.get_state()
    first = run(c, 20)
    c.set_state(snap)
    np.testing.assert_array_equal(run(c, 20), first)
    with pytest.raises(ConfigurationError, match="centre_rate_limit must be >= 0"):
        LaelapsController(centre_rate_limit=-1.0)


@pytest.mark.parametrize("derivative", ["velocity", "difference", "error"])
def test_derivative_sources_give_their_difference_equations(derivative) -> None:
    # a trotting set-point, a measured angle moving on its own: the torque of each
    # sample is p e + i-part - d q with q from the chosen source (linear range)
    c = started(LaelapsController(derivative=derivative, p=50.0, i=0.0, d=0.02))
    q = c.parameters
    angles, refs, torques = [], [], []
    for k in range(40):
        angle, rate = -0.3 + 0.002 * k, 0.4 + 0.01 * k   # measured knee angle, velocity
        c.set("LF.knee.angle", angle)
        c.set("LF.knee.velocity", rate)
        c.do_step(c.time, H)
        angles.append(angle)
        refs.append(c.get("LF.knee.angle_ref"))
        torques.append(c.get("LF.knee.torque"))
        assert abs(torques[-1]) < q.torque_limit
    for k in range(1, 40):
        e = refs[k] - angles[k]
        rate = {"velocity": 0.4 + 0.01 * k,
                "difference": (angles[k] - angles[k - 1]) / H,
                "error": -(e - (refs[k - 1] - angles[k - 1])) / H}[derivative]
        assert torques[k] == pytest.approx(q.p * e - q.d * rate, abs=1e-9)
    # the first sample has no previous one: the difference sources start at rate 0
    if derivative != "velocity":
        assert torques[0] == pytest.approx(q.p * (refs[0] - angles[0]), abs=1e-9)


def test_constructor_only_fields_are_options_a_setting_can_name() -> None:
    # --set controller.derivative=velocity: a ControllerParameters field that **overrides
    # takes, not a variable
    from pathlib import Path

    from cosim.scenario import read_scenario

    path = Path(__file__).parents[2] / "scenarios" / "ramp_up_10.toml"
    scenario = read_scenario(path).with_settings({"controller.derivative": "velocity",
                                                  "controller.pid.d": 20.0})
    spec = scenario.components["controller"]
    assert spec.options["derivative"] == "velocity" and spec.parameters["pid.d"] == 20.0
    master = scenario.build(record=False)
    master.initialize()
    controller = master.components["controller"]
    assert controller.parameters.derivative == "velocity" and controller.parameters.d == 20.0
    with pytest.raises(ConfigurationError, match="derivative must be one of"):
        read_scenario(path).with_settings({"controller.derivative": "bogus"}).build()
