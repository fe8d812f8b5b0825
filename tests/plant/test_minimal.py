"""The reduced robot in minimal coordinates (plant.MinimalPlant) against physics and Exudyn."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from cosim import StepFailed
from cosim.errors import ConfigurationError
from cosim.scenario import read_scenario
from plant import LaelapsPlant, MinimalPlant
from plant.laelaps import GRAVITY, LEGS, StartPose, leg_forward_kinematics
from plant.terrain import Terrain

from .helpers import STEP, energy_balance, run_pd, started

ROOT_SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"

TORQUES = {"LF.hip.torque": 2.0, "LF.knee.torque": -1.5, "RH.hip.torque": -1.0,
           "RH.knee.torque": 3.0, "LH.knee.torque": 0.5}
"""Constant motor torques for a flight in which every kind of coupling shows, N.m."""

WATCHED = ["LF.hip.angle", "LF.knee.angle", "RH.hip.angle", "RH.knee.angle", "LH.knee.angle",
           "body.roll", "body.pitch", "body.yaw", "body.x", "body.z", "body.wy",
           "LF.ankle.angle", "RH.ankle.angle", "LF.spring.extension"]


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


MECHANISMS = pytest.mark.parametrize("reduced", [True, False], ids=["reduced", "full"])


@MECHANISMS
def test_same_inputs_outputs_and_start_as_the_exudyn_plant(reduced):
    fast = started(MinimalPlant(terrain="ramp", start_x=1.5, reduced=reduced))  # on the slope
    ref = started(LaelapsPlant(terrain="ramp", start_x=1.5, reduced=reduced))
    names = [v.name for v in ref.model_description.variables]
    # and one more: the single ramp's slope is tunable here (the Exudyn ground is built once)
    own = [v for v in fast.model_description.variables if v.name != "ramp_angle_deg"]
    assert [v.name for v in own] == names
    assert [v.unit for v in own] == [v.unit for v in ref.model_description.variables]
    assert fast.get("ramp_angle_deg") == 10.0
    for n in names:
        assert fast.get(n) == pytest.approx(ref.get(n), abs=1e-9), n
    assert fast.centre_of_mass() == pytest.approx(ref.centre_of_mass(), abs=1e-12)
    assert fast._total_mass == pytest.approx(ref.params.total_mass, rel=1e-12)


@MECHANISMS
def test_flight_under_motor_torques_follows_the_exudyn_plant(reduced):
    """Kane's equations and Exudyn's redundant-coordinate model give the same motion.

    0.2 s of flight in which the torques swing the legs by up to 2.3 rad and the body
    turns in reaction; both at a 0.25 ms internal step (the difference is the integration
    error). The full mechanism's parallelogram, foot and tendon follow too: measured
    ankle within 8e-6 rad, tendon extension within 8e-7 m.
    """
    fast = unwrap(flight(MinimalPlant(start_height=0.5, motor_limits=False, reduced=reduced,
                                      internal_step=2.5e-4), 0.2))
    ref = unwrap(flight(LaelapsPlant(start_height=0.5, motor_limits=False, reduced=reduced,
                                     internal_step=2.5e-4), 0.2))
    swing = np.abs(ref[-1, :5] - ref[0, :5])
    assert swing.max() > 1.0                                  # a real motion
    assert np.max(np.abs(fast[:, :5] - ref[:, :5])) < 0.01 * swing.max()
    assert np.max(np.abs(fast[:, 5:8] - ref[:, 5:8])) < 5e-4  # roll, pitch, yaw, rad
    assert np.max(np.abs(fast[:, 8:10] - ref[:, 8:10])) < 5e-4  # CoM x, z, m
    if not reduced:
        assert np.max(np.abs(ref[:, 11:13])) > 1e-4          # the feet swing about the ankle
        assert np.max(np.abs(fast[:, 11:13] - ref[:, 11:13])) < 5e-5
        assert np.max(np.abs(fast[:, 13] - ref[:, 13])) < 5e-6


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


@pytest.fixture(scope="module", params=[True, False], ids=["reduced", "full"])
def stance(request):
    plant = started(MinimalPlant(friction=0.0, reduced=request.param))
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


def test_stance_matches_the_exudyn_plant(stance):
    ref = started(LaelapsPlant(friction=0.0, reduced=stance.reduced))
    run_pd(ref, 0.4)
    for leg in LEGS:
        assert stance.get(f"{leg}.toe.contact_force") == pytest.approx(
            ref.get(f"{leg}.toe.contact_force"), rel=5e-3)
        assert stance.get(f"{leg}.spring.extension") == pytest.approx(
            ref.get(f"{leg}.spring.extension"), abs=2e-5)
    assert stance.get("body.z") == pytest.approx(ref.get("body.z"), abs=2e-5)


def test_stance_tendon_extension_matches_the_ankle_moment(stance):
    """Full leg: e = ((x_toe - x_D) N - m_B g (x_B - x_D)) / (k lever), as for Exudyn's."""
    if stance.reduced:
        pytest.skip("the reduced leg has no tendon")
    lp = stance.params.leg
    for leg, toe in stance.toe_positions().items():
        i = LEGS.index(leg)
        n = stance.get(f"{leg}.toe.contact_force")
        pts = stance.skeleton()[leg]            # hip, knee, ankle, toe (world)
        ankle = pts[2]
        phi = stance.get("body.pitch")
        a = stance._angles[3 * i + 1] + lp.foot_angle + stance._angles[3 * i + 2]
        px, py = lp.spring_foot_point_in_foot()
        part_b_x = ankle[0] + (np.cos(a - phi) * px - np.sin(a - phi) * py)
        moment = (toe[0] - ankle[0]) * n - lp.spring_part_mass * GRAVITY * (part_b_x - ankle[0])
        expected = moment / (lp.spring_stiffness * lp.spring_lever_arm)
        e = stance.get(f"{leg}.spring.extension")
        assert e > 0.0
        assert e == pytest.approx(expected, rel=0.03)


def drop(internal_step: float, seconds: float = 0.2, height: float = 0.03,
         reduced: bool = True):
    """Energy balance E(t) - E(0) - motor work of a PD-held drop, damping and friction off."""
    plant = started(MinimalPlant(friction=0.0, contact_damping=0.0, spring_damping=0.0,
                                 start_height=height, internal_step=internal_step,
                                 reduced=reduced))
    balance, contact = energy_balance(plant, seconds)
    return plant, balance, contact


@MECHANISMS
def test_drop_energy_balance_is_first_order_in_the_step(reduced):
    """Linearly implicit Euler loses energy at first order (the contact's and the
    tendon's stiffness are taken implicitly). Measured at 1, 0.5, 0.25 ms: reduced 1.73,
    1.00, 0.52 J; full 1.83, 1.11, 0.64 J; out of 13.6 J exchanged."""
    plant, coarse, contact = drop(1e-3, reduced=reduced)
    weight = plant.params.total_mass * GRAVITY
    assert contact[:50].max() == 0.0 and contact.max() > weight      # fell, then landed
    if not reduced:
        assert plant.energy()["tendon"] > 1e-3                        # the tendon is loaded
    _, fine, _ = drop(5e-4, reduced=reduced)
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


def rocking_toes(plant, seconds: float = 0.3) -> np.ndarray:
    """Toe x (world) and body x from the start while every leg rocks in its stance, m.

    All hips and knees swing together, 0.15 rad at 2 Hz, so the legs turn over their
    planted toes (and push the robot back and forth, partly sliding the toes).
    """
    start = StartPose()

    def targets(leg, t):
        s = 0.15 * math.sin(2 * math.pi * 2.0 * t)
        return start.hip + s, start.knee + s

    def record(p):
        toes = p.toe_positions() if isinstance(p, MinimalPlant) else \
            {leg: pts[3] for leg, pts in p.skeleton().items()}
        return [toes[leg][0] for leg in LEGS] + [p.get("body.x")]

    started(plant)
    x0 = np.array(record(plant))
    return np.array(run_pd(plant, seconds, targets=targets, record=record)) - x0


def test_rolling_toes_follow_the_exudyn_plants_friction():
    """Exudyn's sphere contact lets friction act on the contact point's slip, which
    includes the leg's rotation (tests/plant/test_contact_laws.py); ``rolling_toes`` does
    the same. Measured over 0.3 s, the largest rms difference of a toe's x: 8.0 mm as a
    point foot, 1.4 mm rolling; of the body's x 0.97 and 0.23 mm."""
    ref = rocking_toes(LaelapsPlant(reduced=True))
    point = rocking_toes(MinimalPlant())
    rolling = rocking_toes(MinimalPlant(rolling_toes=True))
    assert np.abs(ref[:, :4]).max() > 0.05                        # the toes moved

    def rms(a):
        return float(np.sqrt(np.mean((a - ref) ** 2, axis=0)).max())

    assert rms(rolling) < 3e-3
    assert rms(rolling) < 0.4 * rms(point)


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
    """The open-loop trot up the ramp: 0.23 m in 2 s on the Exudyn reduced plant, 0.30 here."""
    master = read_scenario(ROOT_SCENARIOS / "ramp_up_10.toml",
                           [ROOT_SCENARIOS / "plants" / "minimal.toml"]).build()
    assert type(master.components["plant"]) is MinimalPlant
    master.initialize(0.0)
    master.run(2.0)
    assert 0.15 < master.get("plant.body.x") < 0.4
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
