"""Stepping the plant from outside: names, incremental solving, snapshots, failures."""

from __future__ import annotations

import numpy as np
import pytest

from cosim import ConfigurationError, StepFailed
from cosim.component import State
from plant import LaelapsPlant
from plant.laelaps import LEGS

from .helpers import STEP, pd_step, run_pd, started, swing

CONTRACT_OUTPUTS = [f"{leg}.{v}" for leg in LEGS for v in (
    "hip.angle", "knee.angle", "hip.velocity", "knee.velocity", "toe.x", "toe.y",
    "toe.contact_force", "spring.extension")] + [f"body.{v}" for v in (
        "x", "y", "z", "roll", "pitch", "yaw", "wx", "wy", "wz", "vx", "vy", "vz")]


@pytest.fixture(scope="module")
def reduced():
    return LaelapsPlant(reduced=True)


def test_contract_names_and_units(reduced):
    md = reduced.model_description
    assert sorted(md.names("input")) == sorted(f"{leg}.{j}.torque" for leg in LEGS
                                               for j in ("hip", "knee"))
    assert set(CONTRACT_OUTPUTS) <= set(md.names("output"))
    units = {"angle": "rad", "velocity": "rad/s", "torque": "N.m", "contact_force": "N",
             "extension": "m", "x": "m", "roll": "rad", "wx": "rad/s", "vx": "m/s"}
    for name in md.names("input") + CONTRACT_OUTPUTS:
        key = name.split(".")[-1]
        if key in units:
            assert md.variable(name).unit == units[key], name
    assert not md.has_feedthrough  # outputs depend on the state only


def test_outputs_are_set_at_initialisation():
    plant = started(LaelapsPlant(reduced=True))
    assert plant.get("LF.hip.angle") == pytest.approx(-0.30604)
    assert plant.get("LF.knee.angle") == pytest.approx(0.21644)
    assert plant.get("body.z") == pytest.approx(0.58 + 0.018, abs=1e-3)
    assert plant.get("body.x") == pytest.approx(-0.01, abs=1e-3)  # the CoM is behind


def test_solver_is_initialised_once_and_advanced_by_internal_steps():
    plant = started(LaelapsPlant(reduced=True, internal_step=2.5e-4))
    solver = plant._solver.solver
    for k in range(5):
        pd_step(plant, k)
        assert solver.it.currentTime == pytest.approx((k + 1) * STEP, abs=1e-12)
    # 4 internal steps per 1 ms; the step counter restarts with each communication step
    # (currentStepIndex names the next step)
    assert solver.it.numberOfSteps == 4
    assert solver.it.currentStepIndex == 5
    assert solver.it.maxStepSize == pytest.approx(2.5e-4)


def test_snapshot_restore_is_exact():
    plant = started(LaelapsPlant(reduced=True))
    targets = swing()
    run_pd(plant, 0.05, targets)
    snap = plant.get_state()
    first = np.array(run_pd(plant, 0.03, targets, start_step=50,
                            record=lambda p: p._values.copy()))
    plant.set_state(snap)
    again = np.array(run_pd(plant, 0.03, targets, start_step=50,
                            record=lambda p: p._values.copy()))
    assert np.array_equal(first, again)


def test_reset_returns_to_the_start_pose():
    plant = started(LaelapsPlant(reduced=True))
    run_pd(plant, 0.02, swing())
    plant.reset()
    started(plant)
    assert plant.get("LF.hip.angle") == pytest.approx(-0.30604)
    assert plant.get("body.vz") == pytest.approx(0.0, abs=1e-12)


def test_nan_torque_raises_step_failed():
    plant = started(LaelapsPlant(reduced=True))
    plant.set("RF.knee.torque", float("nan"))
    with pytest.raises(StepFailed, match="RF.knee.torque is not finite"):
        plant.do_step(0.0, STEP)
    assert plant.lifecycle is State.ERROR


def test_a_collapse_raises_step_failed_with_time_and_cause():
    """Unlimited, absurd torques fold the legs: the step fails, it does not hang."""
    plant = started(LaelapsPlant(reduced=True, motor_limits=False))
    with pytest.raises(StepFailed) as info:
        for k in range(2000):
            for leg in LEGS:
                plant.set(f"{leg}.hip.torque", 400.0)
                plant.set(f"{leg}.knee.torque", -400.0)
            plant.do_step(k * STEP, STEP)
    assert info.value.time < 2.0
    assert info.value.cause


@pytest.mark.parametrize("kwargs, match", [
    (dict(friction=-1.0), "friction"),
    (dict(contact_stiffness=0.0), "contact_stiffness"),
    (dict(internal_step=0.1), "internal_step"),
    (dict(terrain="moon"), "unknown kind"),
    (dict(contact_model="soft"), "contact_model"),
])
def test_bad_options_are_refused(kwargs, match):
    with pytest.raises(ConfigurationError, match=match):
        LaelapsPlant(**kwargs)


def test_frames_from_coordinates_match_exudyn_outputs():
    """The plant reads poses from the coordinate vectors; they equal Exudyn's own outputs."""
    plant = started(LaelapsPlant())
    run_pd(plant, 0.03, swing())
    frames = plant._frames()
    for b in plant.body_list():
        x, R, v, w = frames[b]
        assert np.allclose(x, plant._pos(b), atol=1e-12)
        assert np.allclose(R, plant._rot(b), atol=1e-12)
        assert np.allclose(v, plant._vel(b), atol=1e-12)
        assert np.allclose(w, plant._omega(b), atol=1e-10)
