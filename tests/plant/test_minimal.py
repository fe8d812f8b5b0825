"""The reduced robot in minimal coordinates (plant.MinimalPlant) against physics and Exudyn."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cosim import StepFailed, load_scenario
from cosim.errors import ConfigurationError
from plant import LaelapsPlant, MinimalPlant
from plant.laelaps import GRAVITY, LEGS, leg_forward_kinematics
from plant.terrain import Terrain

from .helpers import STEP, pd_step, run_pd, started

TORQUES = {"LF.hip.torque": 2.0, "LF.knee.torque": -1.5, "RH.hip.torque": -1.0,
           "RH.knee.torque": 3.0, "LH.knee.torque": 0.5}
"""Constant motor torques for a flight in which every kind of coupling shows, N.m."""

WATCHED = ["LF.hip.angle", "LF.knee.angle", "RH.hip.angle", "RH.knee.angle", "LH.knee.angle",
           "body.roll", "body.pitch", "body.yaw", "body.x", "body.z", "body.wy"]


def flight(plant, seconds: float) -> np.ndarray:
    """Fly high above flat ground under constant torques; the watched outputs per step."""
    started(plant)
    for name, value in TORQUES.items():
        plant.set(name, value)
    out = []
    for k in range(int(round(seconds / STEP))):
        plant.do_step(k * STEP, STEP)
        out.append([plant.get(n) for n in WATCHED])
    return np.array(out)


def unwrap(a: np.ndarray) -> np.ndarray:
    return np.unwrap(a, axis=0)


def test_same_inputs_outputs_and_start_as_the_exudyn_plant():
    fast = started(MinimalPlant(terrain="ramp", start_x=1.5))      # standing on the slope
    ref = started(LaelapsPlant(terrain="ramp", start_x=1.5, reduced=True))
    names = [v.name for v in ref.model_description.variables]
    assert [v.name for v in fast.model_description.variables] == names
    assert [v.unit for v in fast.model_description.variables] == [
        v.unit for v in ref.model_description.variables]
    for n in names:
        assert fast.get(n) == pytest.approx(ref.get(n), abs=1e-9), n
    assert fast.centre_of_mass() == pytest.approx(ref.centre_of_mass(), abs=1e-12)
    assert fast._total_mass == pytest.approx(ref.params.total_mass, rel=1e-12)


def test_flight_under_motor_torques_follows_the_exudyn_reduced_plant():
    """Kane's equations and Exudyn's redundant-coordinate model give the same motion.

    0.2 s of flight in which the torques swing the legs by up to 1.5 rad and the body
    turns in reaction; both at a 0.25 ms internal step (both first/second order, so the
    difference is the integration error).
    """
    fast = unwrap(flight(MinimalPlant(start_height=0.5, motor_limits=False,
                                      internal_step=2.5e-4), 0.2))
    ref = unwrap(flight(LaelapsPlant(start_height=0.5, motor_limits=False, reduced=True,
                                     internal_step=2.5e-4), 0.2))
    swing = np.abs(ref[-1, :5] - ref[0, :5])
    assert swing.max() > 1.0                                  # a real motion
    assert np.max(np.abs(fast[:, :5] - ref[:, :5])) < 0.01 * swing.max()
    assert np.max(np.abs(fast[:, 5:8] - ref[:, 5:8])) < 5e-4  # roll, pitch, yaw, rad
    assert np.max(np.abs(fast[:, 8:10] - ref[:, 8:10])) < 5e-4  # CoM x, z, m


def test_flight_converges_to_the_exudyn_plant_at_first_order():
    errors = []
    ref = unwrap(flight(LaelapsPlant(start_height=0.5, motor_limits=False, reduced=True,
                                     internal_step=1e-4), 0.1))
    for h in (1e-3, 5e-4):
        fast = unwrap(flight(MinimalPlant(start_height=0.5, motor_limits=False,
                                          internal_step=h), 0.1))
        errors.append(np.max(np.abs(fast[:, :5] - ref[:, :5])))
    assert 1.6 < errors[0] / errors[1] < 2.6


def momentum_error(internal_step: float) -> float:
    """Largest total linear momentum in a weightless flight from rest, kg.m/s (exact: 0)."""
    plant = MinimalPlant(start_height=1.0, gravity=1e-12, motor_limits=False,
                         internal_step=internal_step)
    started(plant)
    for name, value in TORQUES.items():
        plant.set(name, value)
    worst = 0.0
    for k in range(150):
        plant.do_step(k * STEP, STEP)
        worst = max(worst, float(np.linalg.norm(plant.momentum())))
    return worst


def test_weightless_flight_keeps_zero_momentum_to_first_order():
    """Internal torques cannot move the centre of mass; the scheme's error is O(h).

    Measured: 0.052, 0.026, 0.013 kg.m/s at 1, 0.5, 0.25 ms, while a swinging leg alone
    carries about 1 kg.m/s.
    """
    coarse, fine = momentum_error(1e-3), momentum_error(5e-4)
    assert coarse < 0.1
    assert 1.9 < coarse / fine < 2.1


@pytest.fixture(scope="module")
def stance():
    plant = started(MinimalPlant(friction=0.0))
    run_pd(plant, 0.4)
    return plant


def test_stance_contact_forces_carry_the_weight(stance):
    total = sum(stance.get(f"{leg}.toe.contact_force") for leg in LEGS)
    assert total == pytest.approx(stance.params.total_mass * GRAVITY, rel=2e-3)


def test_stance_contact_forces_balance_the_moments_about_the_centre_of_mass(stance):
    com = stance.centre_of_mass()
    moment = np.zeros(2)
    for leg, toe in stance.toe_positions().items():
        moment += stance.get(f"{leg}.toe.contact_force") * (toe[:2] - com[:2])
    assert np.all(np.abs(moment) < 2e-3 * stance.params.total_mass * GRAVITY * 0.3)


def test_stance_body_height_matches_penetration_and_leg_kinematics(stance):
    lp = stance.params.leg
    p, R = stance.body_pose()
    for leg in LEGS:
        hip = p + R @ stance.params.body.hip_position(leg)
        n = stance.get(f"{leg}.toe.contact_force")
        _, y = leg_forward_kinematics(stance.get(f"{leg}.hip.angle"),
                                      stance.get(f"{leg}.knee.angle"), lp)
        assert hip[2] == pytest.approx(lp.toe_radius - n / stance.contact_stiffness - y,
                                       abs=1e-4)


def test_stance_matches_the_exudyn_reduced_plant(stance):
    ref = started(LaelapsPlant(friction=0.0, reduced=True))
    run_pd(ref, 0.4)
    for leg in LEGS:
        assert stance.get(f"{leg}.toe.contact_force") == pytest.approx(
            ref.get(f"{leg}.toe.contact_force"), rel=5e-3)
    assert stance.get("body.z") == pytest.approx(ref.get("body.z"), abs=1e-5)


def drop(internal_step: float, seconds: float = 0.2, height: float = 0.03):
    """Energy balance E(t) - E(0) - motor work of a PD-held drop, damping and friction off."""
    plant = started(MinimalPlant(friction=0.0, contact_damping=0.0, start_height=height,
                                 internal_step=internal_step))
    names = [f"{leg}.{j}" for leg in LEGS for j in ("hip", "knee")]
    e0 = plant.energy()["total"]
    work, balance, contact = 0.0, [], []
    for k in range(int(round(seconds / STEP))):
        before = np.array([plant.get(f"{n}.angle") for n in names])
        pd_step(plant, k)
        after = np.array([plant.get(f"{n}.angle") for n in names])
        tau = np.array([plant.get(f"{n}.torque_applied") for n in names])
        work += float(tau @ (after - before))
        balance.append(plant.energy()["total"] - e0 - work)
        contact.append(sum(plant.get(f"{leg}.toe.contact_force") for leg in LEGS))
    return plant, np.array(balance), np.array(contact)


def test_drop_energy_balance_is_first_order_in_the_step():
    """Linearly implicit Euler loses energy at first order (the contact's stiffness is
    taken implicitly). Measured: 1.9 J at 1 ms, 1.0 J at 0.5 ms out of 13.6 J exchanged."""
    plant, coarse, contact = drop(1e-3)
    weight = plant.params.total_mass * GRAVITY
    assert contact[:50].max() == 0.0 and contact.max() > weight      # fell, then landed
    _, fine, _ = drop(5e-4)
    exchanged = plant.params.total_mass * GRAVITY * 0.03
    assert np.max(np.abs(coarse)) < 0.2 * exchanged
    assert 1.6 < np.max(np.abs(coarse)) / np.max(np.abs(fine)) < 2.5


SLOPE = math.radians(15.0)


def plane(angle: float) -> Terrain:
    t = math.tan(angle)
    return Terrain((-5.0, 5.0), (-5.0 * t, 5.0 * t), 4.0, "plane")


def rest_on_slope(mu: float, seconds: float) -> tuple[np.ndarray, np.ndarray]:
    plant = started(MinimalPlant(terrain=plane(SLOPE), friction=mu))
    d = np.array([math.cos(SLOPE), 0.0, math.sin(SLOPE)])

    def along(p):
        toes = [float(t @ d) for t in p.toe_positions().values()]
        body = np.array([p.get("body.x"), p.get("body.y"), p.get("body.z")])
        vel = np.array([p.get("body.vx"), p.get("body.vy"), p.get("body.vz")])
        return [float(body @ d), float(vel @ d), *toes]

    s0 = np.array(along(plant))
    return s0, np.array(run_pd(plant, seconds, record=along))


def test_mu_1_2_holds_the_robot_on_15_degrees():
    s0, track = rest_on_slope(1.2, 0.4)
    hind = track[:, 4:] - s0[4:]          # LH, RH carry the weight
    assert np.max(np.abs(hind)) < 3e-3
    assert abs(track[-1, 0] - s0[0]) < 0.04


def test_mu_0_1_slides_down_at_the_coulomb_rate():
    s0, track = rest_on_slope(0.1, 0.3)
    assert np.all(track[-1, 2:] - s0[2:] < -0.03)
    t = np.arange(1, len(track) + 1) * STEP
    late = t > 0.1
    accel = np.polyfit(t[late], track[late, 1], 1)[0]
    assert accel == pytest.approx(-GRAVITY * (math.sin(SLOPE) - 0.1 * math.cos(SLOPE)),
                                  rel=0.15)


def test_snapshot_restore_is_exact():
    plant = started(MinimalPlant(terrain="ramp", start_x=0.3))
    run_pd(plant, 0.05)
    snap = plant.get_state()
    first = run_pd(plant, 0.05, start_step=50, record=lambda p: p.get("body.x"))
    plant.set_state(snap)
    again = run_pd(plant, 0.05, start_step=50, record=lambda p: p.get("body.x"))
    assert first == again
    plant.reset()
    started(plant)
    assert plant.get("body.x") == pytest.approx(started(MinimalPlant(
        terrain="ramp", start_x=0.3)).get("body.x"), abs=0.0)


def test_nan_torque_and_collapse_raise_step_failed():
    plant = started(MinimalPlant())
    plant.set("LF.hip.torque", float("nan"))
    with pytest.raises(StepFailed, match="LF.hip.torque"):
        plant.do_step(0.0, STEP)
    plant = started(MinimalPlant())
    with pytest.raises(StepFailed, match=r"t = \d"):
        for k in range(2000):                 # no torques: the legs fold, the body falls
            plant.do_step(k * STEP, STEP)


@pytest.mark.parametrize("kwargs, match", [
    ({"spring_damping": -1.0}, "spring_damping"),
    ({"friction": -1.0}, "friction"),
    ({"internal_step": 0.0}, "internal_step"),
])
def test_bad_options_are_refused(kwargs, match):
    with pytest.raises(ConfigurationError, match=match):
        MinimalPlant(**kwargs)


def test_a_step_that_is_not_a_multiple_of_the_internal_step_is_refused():
    plant = started(MinimalPlant(internal_step=3e-4))
    with pytest.raises(StepFailed, match="whole multiple"):
        plant.do_step(0.0, STEP)


def test_scenario_runs_the_minimal_plant_with_the_controller():
    """The open-loop trot up the ramp: 0.115 m in 2 s on the Exudyn reduced plant."""
    master = load_scenario("scenarios/ramp_up_10_minimal.toml")
    assert type(master.components["plant"]) is MinimalPlant
    master.initialize(0.0)
    master.run(2.0)
    assert 0.05 < master.get("plant.body.x") < 0.2
    assert abs(master.get("plant.body.roll")) < 0.3


def test_the_jitted_motor_model_is_plant_actuator_applied_torque():
    from plant.actuator import applied_torque
    from plant.kane import MODEL, _motor

    plant = MinimalPlant()
    model = plant._model
    rng = np.random.default_rng(1)
    for _ in range(200):
        command = rng.uniform(-80.0, 80.0, 8)
        speed = rng.uniform(-10.0, 10.0, 8)
        expected = applied_torque(command, speed, model[MODEL["torque_limit"]],
                                  model[MODEL["speed_limit"]], float(model[MODEL["speed_band"]][0]))
        assert _motor(command, speed, model) == pytest.approx(expected, abs=1e-12)
