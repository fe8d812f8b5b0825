"""The task's per-episode randomisation beyond the start jitter: sensor latency and noise
(on the kinematic robot of test_env, whose motion is known in closed form), the start
pose, the payload, the motors' torque limits (on the minimal-coordinate plant with the
controller), and the task keys' checks."""

from __future__ import annotations

import math
import re
from dataclasses import replace

import numpy as np
import pytest

from agent.env import EnvConfig, LaelapsEnv
from agent.evaluation import run_episode
from agent.resources import scenario_path
from cosim.errors import ConfigurationError
from cosim.scenario import ScenarioError, read_scenario

from .test_env import make_env

LATERAL = 0.02
"""m/s, the kinematic robot's lateral speed: its observed ``y`` is this times the time."""


def observed_y(env: LaelapsEnv, steps: int) -> list[float]:
    env.reset(seed=0)
    return [float(env.step(np.zeros(8))[0][1]) for _ in range(steps)]


# ---------------------------------------------------------------------- latency
@pytest.mark.parametrize("latency, expected", [
    (0.0, [0.1, 0.2, 0.3]),           # agent steps of 0.1 s: the present state
    (0.03, [0.07, 0.17, 0.27]),       # 30 ms old
    (0.15, [0.0, 0.05, 0.15]),        # older than the agent step: the start until 0.15 s
])
def test_latency_shows_the_state_of_that_long_before_the_boundary(latency, expected):
    env = make_env(observe=("yaw", "y"), obs_latency=latency, lateral_speed=LATERAL)
    assert observed_y(env, 3) == pytest.approx([LATERAL * t for t in expected], abs=1e-9)


def test_a_latency_range_is_drawn_per_episode_in_whole_steps_and_recorded():
    env = make_env(observe=("yaw", "y"), obs_latency=(0.0, 0.05), lateral_speed=LATERAL)
    drawn = {}
    for seed in range(12):
        _, info = env.reset(seed=seed)
        latency = info["randomized"]["obs_latency"]
        obs = env.step(np.zeros(8))[0]
        assert obs[1] == pytest.approx(LATERAL * (0.1 - latency), abs=1e-9)
        drawn[seed] = latency
    assert set(np.round(list(drawn.values()), 9)) <= {0.0, 0.01, 0.02, 0.03, 0.04, 0.05}
    assert len(set(drawn.values())) >= 4
    assert env.reset(seed=3)[1]["randomized"]["obs_latency"] == drawn[3]


# ---------------------------------------------------------------------- noise
def test_noise_has_the_given_spread_on_its_names_only_and_follows_the_seed():
    env = make_env(observe=("yaw", "y"), obs_noise=(("yaw", 0.05),), lateral_speed=LATERAL,
                   speed=0.0, time_limit=100.0, max_lateral=100.0)
    env.reset(seed=4)
    errors, clean_y = [], []
    for _ in range(400):
        obs = env.step(np.zeros(8))[0]
        errors.append(float(obs[0]) - float(env.observe()[0]))
        clean_y.append(float(obs[1]) - float(env.observe()[1]))
    errors = np.array(errors)
    # 400 draws: the sample std is within 4 standard errors (std / sqrt(800)) of 0.05
    assert np.std(errors) == pytest.approx(0.05, abs=4 * 0.05 / math.sqrt(800))
    assert abs(np.mean(errors)) < 4 * 0.05 / math.sqrt(400)
    assert clean_y == [0.0] * 400                        # y has no noise
    first = [env.reset(seed=s)[0][0] for s in (1, 2, 1)]
    assert first[0] == first[2] != first[1]


def test_without_noise_or_latency_the_observation_is_the_present_state():
    env = make_env(observe=("yaw", "y"), lateral_speed=LATERAL)
    env.reset(seed=0)
    for _ in range(3):
        obs = env.step(np.zeros(8))[0]
        assert np.array_equal(obs, env.observe())


# ---------------------------------------------------------------------- task keys
@pytest.mark.parametrize("task, fragments", [
    ({"obs_noise": 0.1}, ["task.obs_noise", "expected an array of 6 numbers >= 0"]),
    ({"obs_noise": [0.1, 0.1]}, ["task.obs_noise", "(roll, pitch, yaw, wx, wy, wz)"]),
    ({"obs_noise": [0.1, -0.1, 0, 0, 0, 0]}, ["task.obs_noise", "numbers >= 0"]),
    ({"obs_noise": ["a", 0, 0, 0, 0, 0]}, ["task.obs_noise", "got ['a'"]),
    ({"obs_latency": "late"}, ["task.obs_latency", "a number >= 0 (s) or an array"]),
    ({"obs_latency": -0.01}, ["task.obs_latency", "must be a number >= 0 s"]),
    ({"obs_latency": [0.02, 0.01]}, ["task.obs_latency", "0 <= low <= high"]),
    ({"start_height": [-0.01, 0.0]}, ["task.start_height", "low <= high, >= 0 m"]),
    ({"start_yaw": [0.0, 2.0]}, ["task.start_yaw", "within +-pi/2 rad"]),
    ({"start_roll": 0.1}, ["task.start_roll", "an array [low, high] of two numbers"]),
])
def test_the_new_task_keys_name_their_mistake_in_one_line(task, fragments):
    with pytest.raises(ScenarioError) as info:
        EnvConfig.from_task(task, "s.toml")
    msg = str(info.value)
    assert "\n" not in msg and msg.startswith("s.toml")
    for fragment in fragments:
        assert fragment in msg, msg


def test_the_new_task_keys_read_as_the_config():
    cfg = EnvConfig.from_task({"observe": ["yaw", "y"], "obs_noise": [0.01, 0.002],
                               "obs_latency": [0.0, 0.02], "start_yaw": [-0.1, 0.1]},
                              "s.toml")
    assert cfg.obs_noise == (("yaw", 0.01), ("y", 0.002))
    assert list(cfg.noise_std) == [0.01, 0.002]
    assert cfg.latency_range == (0.0, 0.02) and cfg.latency_steps(0.001) == (0, 20)
    assert cfg.start_offsets == (("yaw", -0.1, 0.1),)
    assert EnvConfig().start_offsets == () and EnvConfig().latency_range == (0.0, 0.0)


def test_noise_on_an_unobserved_name_and_a_latency_off_the_step_are_refused():
    with pytest.raises(ConfigurationError, match="EnvConfig.obs_noise: 'x' is not observed; "
                                                 "expected names from the observation"):
        EnvConfig(obs_noise=(("x", 0.1),))
    with pytest.raises(ConfigurationError, match="std >= 0"):
        EnvConfig(obs_noise=(("yaw", -0.1),))
    with pytest.raises(ConfigurationError, match=re.escape(
            "task.obs_latency: 0.015 s is not a whole multiple of the step 0.01 s")):
        make_env(obs_latency=0.015)
    read = read_scenario(scenario_path("ramp_up_10"))
    with pytest.raises(ScenarioError) as info:
        EnvConfig.from_scenario(replace(read, task={**read.task, "obs_latency": 0.0005}))
    msg = str(info.value)
    assert "task.obs_latency" in msg and "not a whole multiple of the step 0.001 s" in msg
    assert "\n" not in msg


def test_a_start_pose_draw_needs_a_plant_that_can_move_its_start():
    with pytest.raises(ConfigurationError, match=re.escape(
            "task.start_yaw: the plant component 'robot' (KinematicRobot) cannot move its "
            "start pose")):
        make_env(start_yaw=(-0.1, 0.1))


# ---------------------------------------------------------------------- the real robot
MINIMAL = (scenario_path("plants/minimal"),)
TASK = {"agent_period": 0.05, "time_limit": 0.15, "start_jitter": 0.0}


def minimal_env(**task) -> LaelapsEnv:
    """The 10 deg task on the minimal-coordinate plant with the controller."""
    read = read_scenario(scenario_path("ramp_up_10"), MINIMAL)
    cfg = replace(EnvConfig.from_scenario(read), **TASK, **task)
    return LaelapsEnv(scenario_path("ramp_up_10"), config=cfg, overlays=MINIMAL)


def test_start_pose_and_payload_are_drawn_applied_recorded_and_follow_the_seed():
    env = minimal_env(
        start_height=(0.0, 0.01), start_yaw=(-0.1, 0.1), start_pitch=(-0.02, 0.02),
        randomize_parameters=(("plant.payload_mass", 2.0, 8.0),
                              ("plant.payload_x", -0.1, 0.1)))
    plant = env.master.components["plant"]
    bare = plant.params.total_mass

    def episode(seed: int) -> tuple[dict, list]:
        _, info = env.reset(seed=seed)
        drawn = info["randomized"]
        assert env.master.get("plant.body.yaw") == pytest.approx(drawn["start.yaw"], abs=1e-9)
        assert plant.total_mass == pytest.approx(bare + drawn["plant.payload_mass"])
        return drawn, [env.step(np.full(8, 0.3))[0] for _ in range(3)]

    first, obs_first = episode(5)
    assert set(first) == {"plant.payload_mass", "plant.payload_x", "start.height",
                          "start.pitch", "start.yaw"}
    assert 0.0 <= first["start.height"] <= 0.01 and 2.0 <= first["plant.payload_mass"] <= 8.0
    other, _ = episode(6)
    assert other != first
    again, obs_again = episode(5)                        # after another episode: the same
    assert again == first
    assert all(np.array_equal(a, b) for a, b in zip(obs_first, obs_again, strict=True))
    record = run_episode(env, lambda obs: np.zeros(8), seed=5)
    assert record["randomized"] == first                 # the evaluation's record has them
    env.close()


def test_the_motors_torque_limits_are_drawn_per_episode_and_act_from_the_first_step():
    """The plant's torque limits are tunable and act from the first step."""
    env = minimal_env(randomize_parameters=(("plant.hip_torque_limit", 5.0, 6.0),
                                            ("plant.knee_torque_limit", 40.0, 45.0)))
    _, info = env.reset(seed=1)
    limits = info["randomized"]
    assert 5.0 <= limits["plant.hip_torque_limit"] <= 6.0
    env.step(np.zeros(8))
    applied = [abs(env.master.get(f"plant.{leg}.hip.torque_applied"))
               for leg in ("LF", "RF", "LH", "RH")]
    assert max(applied) == pytest.approx(limits["plant.hip_torque_limit"], rel=1e-12)
    env.close()


def test_the_pid_gains_are_drawn_per_episode_and_a_fixed_parameter_is_refused():
    """The controller's PID gains and saturation are tunable: drawn per episode, they
    change the torques, and the same seed gives the same episode again."""
    def first_torques(env, seed):
        _, info = env.reset(seed=seed)
        env.step(np.zeros(8))
        return info.get("randomized"), [env.master.get(f"controller.{leg}.hip.torque")
                                    for leg in ("LF", "RF", "LH", "RH")]

    drawn = minimal_env(randomize_parameters=(("controller.pid.p", 300.0, 400.0),
                                              ("controller.pid.torque_limit", 20.0, 30.0)))
    plain = minimal_env()
    gains, torques = first_torques(drawn, 2)
    assert 300.0 <= gains["controller.pid.p"] <= 400.0
    assert drawn.master.get("controller.pid.p") == gains["controller.pid.p"]
    assert max(abs(t) for t in torques) <= gains["controller.pid.torque_limit"] + 1e-12
    assert torques != first_torques(plain, 2)[1]          # the gains act
    assert first_torques(drawn, 2) == (gains, torques)    # the seed fixes them again
    drawn.close()
    plain.close()
    with pytest.raises(ConfigurationError, match=re.escape(
            "task.randomize_parameters: controller.trajectory.a is a fixed parameter; "
            "expected a tunable parameter")):
        minimal_env(randomize_parameters=(("controller.trajectory.a", 0.02, 0.04),))


def test_the_slope_is_drawn_per_episode_and_the_task_measures_along_it():
    """``plant.ramp_angle_deg`` drawn on the minimal plant: the ground is rebuilt at the
    drawn slope, the progress is measured along it and the pitch limit follows it."""
    from plant.terrain import make_terrain

    env = minimal_env(randomize_parameters=(("plant.ramp_angle_deg", -15.0, 20.0),))
    plant = env.master.components["plant"]
    slopes = []
    for seed in (1, 2):
        _, info = env.reset(seed=seed)
        slope = info["randomized"]["plant.ramp_angle_deg"]
        assert -15.0 <= slope <= 20.0 and plant.terrain == make_terrain("ramp", slope)
        assert env._pitch_limit == pytest.approx(env.config.max_pitch
                                                 + abs(math.radians(slope)), rel=1e-15)
        _, _, _, _, after = env.step(np.zeros(8))
        assert after["distance"] == pytest.approx(
            abs(after["x"] - info["x"]) / math.cos(math.radians(slope)), rel=1e-12)
        slopes.append(slope)
    assert slopes[0] != slopes[1]
    env.close()


def test_a_plant_whose_ground_is_built_once_refuses_a_slope_draw_in_one_line():
    """The Exudyn plant builds its ground with the model: no tunable slope."""
    read = read_scenario(scenario_path("ramp_up_10"))
    cfg = replace(EnvConfig.from_scenario(read), **TASK,
                  randomize_parameters=(("plant.ramp_angle_deg", 5.0, 15.0),))
    with pytest.raises(ConfigurationError) as info:
        LaelapsEnv(scenario_path("ramp_up_10"), config=cfg)
    message = str(info.value)
    assert message.startswith("task.randomize_parameters: variable 'plant.ramp_angle_deg'")
    assert "expected a tunable parameter" in message and "\n" not in message
