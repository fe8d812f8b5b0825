"""LaelapsEnv's bookkeeping on a small kinematic robot whose motion is known in closed form.

`KinematicRobot` is a real cosim component with the robot's variable names: the body moves
forward at `speed`, sideways at `lateral_speed`, and yaws at a rate set by the difference of
the left and right ellipse centres. It exercises reward, termination, truncation, failure
handling and resets exactly; the Exudyn robot is checked in tests/laelaps (slow, real plant).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from agent.env import EnvConfig, LaelapsEnv
from cosim import Component, Master, StepFailed, real

LEGS = ("LF", "RF", "LH", "RH")


class KinematicRobot(Component):
    def __init__(self, speed=0.5, lateral_speed=0.02, yaw_gain=1.0, fail_at=math.inf):
        inputs = [real(f"{leg}.toe.{c}", "input", -0.525 if c == "yc" else 0.0, "m")
                  for leg in LEGS for c in ("xc", "yc")]
        outputs = [real(f"body.{n}", "output", 0.0, u) for n, u in (
            ("x", "m"), ("y", "m"), ("z", "m"), ("roll", "rad"), ("pitch", "rad"),
            ("yaw", "rad"), ("wx", "rad/s"), ("wy", "rad/s"), ("wz", "rad/s"))]
        params = [real("speed", "parameter", speed, "m/s", variability="tunable")]
        super().__init__(inputs + outputs + params)
        self.lateral, self.gain, self.fail_at = lateral_speed, yaw_gain, fail_at

    def _on_do_step(self, t, h):
        if t >= self.fail_at:
            raise StepFailed(self.instance_name, t, "Newton did not converge")
        g = self.get
        wz = self.gain * ((g("LF.toe.xc") + g("LH.toe.xc")) - (g("RF.toe.xc") + g("RH.toe.xc")))
        v = self._values
        i = {n: self.value_reference(f"body.{n}") for n in ("x", "y", "yaw", "wz", "z")}
        v[i["x"]] += self.get("speed") * h
        v[i["y"]] += self.lateral * h
        v[i["yaw"]] += wz * h
        v[i["wz"]] = wz
        v[i["z"]] = 0.5


def make_env(**kw) -> LaelapsEnv:
    robot_kw = {k: kw.pop(k) for k in ("speed", "lateral_speed", "yaw_gain", "fail_at")
                if k in kw}
    cfg = EnvConfig(plant="robot", controller="robot", agent_period=0.1, time_limit=1.0,
                    ramp_angle_deg=10.0)
    return LaelapsEnv(master_factory=lambda: Master({"robot": KinematicRobot(**robot_kw)},
                                                    [], step_size=0.01),
                      config=cfg, **kw)


def test_action_maps_linearly_to_paper_ranges():
    env = make_env()
    c = env.centres(np.array([-1, 0, 1, 0.5, -1, 0, 1, 0.5]))
    assert np.allclose(c, [-0.1, 0.0, 0.1, 0.05, -0.55, -0.525, -0.50, -0.5125])


def test_reward_is_progress_along_slope_minus_twice_drift():
    env = make_env(speed=0.5, lateral_speed=0.02)
    env.reset(seed=0)
    _, r, term, trunc, info = env.step(np.zeros(8))
    dx, dy = 0.5 * 0.1, 0.02 * 0.1
    assert r == pytest.approx(dx / math.cos(math.radians(10)) - 2 * dy, rel=1e-9)
    assert not term and not trunc
    assert info["distance"] == pytest.approx(dx / math.cos(math.radians(10)))


def test_time_limit_truncates_and_does_not_terminate():
    env = make_env(lateral_speed=0.0)
    env.reset(seed=0)
    flags = [env.step(np.zeros(8))[2:4] for _ in range(10)]
    assert flags[-1] == (False, True) and all(f == (False, False) for f in flags[:-1])
    with pytest.raises(RuntimeError, match="before reset"):
        env.step(np.zeros(8))


def test_yaw_beyond_limit_terminates():
    env = make_env(yaw_gain=5.0, lateral_speed=0.0)
    env.reset(seed=0)
    turn_left = np.array([0, 0, 1, 1, 0, 0, 0, 0], dtype=np.float32)  # RH, RF, LF, LH order
    for _ in range(10):
        obs, _, term, trunc, info = env.step(turn_left)
        if term:
            break
    assert term and not trunc and info["reason"] == "yaw" and abs(obs[2]) > 0.19


def test_goal_terminates_with_success():
    env = make_env(speed=40.0, lateral_speed=0.0)
    env.reset(seed=0)
    *_, term, trunc, info = env.step(np.zeros(8))
    assert term and info["reason"] == "goal" and info["success"]


def test_plant_failure_ends_episode_and_reset_recovers():
    env = make_env(fail_at=0.25, lateral_speed=0.0)
    env.reset(seed=1)
    outs = [env.step(np.zeros(8)) for _ in range(3)]
    _, _, term, trunc, info = outs[-1]
    assert term and not trunc and info["reason"] == "plant failure"
    assert "Newton" in info["failure"]
    obs, info = env.reset(seed=1)
    assert info["time"] == 0.0 and np.all(obs == 0.0)
    assert not env.step(np.zeros(8))[2]


def test_reset_restores_snapshot_and_is_reproducible():
    env = make_env(yaw_gain=0.3)
    rng = np.random.default_rng(3)
    actions = rng.uniform(-1, 1, size=(5, 8))
    runs = []
    for _ in range(2):
        env.reset(seed=7)
        runs.append([env.step(a)[0] for a in actions])
    assert all(np.array_equal(a, b) for a, b in zip(*runs, strict=True))


def test_passes_gymnasium_env_checker():
    check_env(make_env(), skip_render_check=True)


def test_bad_action_and_missing_components_are_refused():
    env = make_env()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="8 finite values"):
        env.step(np.full(8, np.nan))
    with pytest.raises(Exception, match="needs a component 'plant'"):
        LaelapsEnv(master_factory=lambda: Master({"robot": KinematicRobot()}, [], 0.01))


def test_stable_baselines3_check_passes():
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    sb3_checker.check_env(make_env(), warn=True)


def test_real_robot_env_passes_both_checkers():
    """The default task (reduced Exudyn plant + controller), with a short agent period."""
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    env = LaelapsEnv(agent_period=0.02, time_limit=0.2)
    check_env(env, skip_render_check=True)
    sb3_checker.check_env(env, warn=True)
    obs, info = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
    assert np.all(np.isfinite(obs)) and info["body.z"] > 0.3
    env.close()


def test_start_jitter_gives_seeded_distinct_starts():
    env = make_env(start_jitter=0.2, lateral_speed=0.0)
    starts = [env.reset(seed=s)[1]["x"] for s in (1, 2, 3, 1)]
    assert starts[0] == starts[3] and len(set(starts[:3])) > 1
    env.reset(seed=1)
    *_, info = env.step(np.zeros(8))
    assert info["time"] == pytest.approx(0.1)  # episode time counts from the jittered start


def test_a_chosen_start_replays_the_seeded_draw_of_that_start():
    env = make_env(start_jitter=0.2, lateral_speed=0.0)
    assert env.start_count == 21                  # 0 .. 20 steps of 0.01 s
    _, drawn = env.reset(seed=5)
    _, chosen = env.reset(seed=9, options={"start_steps": drawn["start_steps"]})
    assert chosen["start_steps"] == drawn["start_steps"] and chosen["x"] == drawn["x"]
    _, first = env.reset(seed=5, options={"start_steps": 0})
    assert first["x"] == 0.0 and first["start_steps"] == 0
    assert env.reset(seed=5)[1] == drawn          # choosing left the seeded draw as it was
    for bad in (21, -1, 2.0, True, "3"):
        with pytest.raises(ValueError, match=r"start_steps must be an integer in 0\.\.20"):
            env.reset(seed=5, options={"start_steps": bad})
    assert make_env().start_count == 1            # no jitter: one start


def test_observing_the_lateral_offset_counts_from_the_episode_start():
    env = make_env(observe=("yaw", "y"), start_jitter=0.2, lateral_speed=0.02)
    assert env.observation_names == ("yaw", "y") and env.observation_space.shape == (2,)
    assert env.observation_space.high[0] == pytest.approx(math.pi)  # angles bounded by pi
    obs, info = env.reset(seed=2)
    assert info["y"] > 0 and obs[1] == 0.0  # the jitter moved the robot; y counts from here
    obs, *_ = env.step(np.zeros(8))
    assert obs[1] == pytest.approx(0.02 * 0.1, rel=1e-5)  # 0.1 s at 0.02 m/s
    check_env(env, skip_render_check=True)


def test_unknown_or_repeated_observations_are_refused():
    for observe in ((), ("yaw", "x"), ("yaw", "yaw")):
        with pytest.raises(Exception, match="EnvConfig.observe must be distinct names from"):
            EnvConfig(observe=observe)


@pytest.mark.parametrize("task, fragments", [
    ({"agent_period": 0.5, "observe": ["roll", "y"], "xc_range": [-0.05, 0.05]}, None),
    ({"agent_perod": 0.5}, ["task.agent_perod", "unknown key", "agent_period"]),
    ({"agent_period": "fast"}, ["task.agent_period", "got 'fast', expected a number"]),
    ({"time_limit": True}, ["task.time_limit", "expected a number"]),
    ({"observe": "y"}, ["task.observe", "expected an array of names from", "vy"]),
    ({"observe": ["y", "z"]}, ["task", "EnvConfig.observe must be distinct names"]),
    ({"xc_range": [0.1]}, ["task.xc_range", "an array [low, high] of two numbers"]),
    ({"agent_period": -1.0}, ["task", "EnvConfig.agent_period must be a number > 0"]),
    ({"ramp_angle_deg": 5.0}, ["task.ramp_angle_deg", "unknown key"]),
    ({"randomize_parameters": [1, 2]},
     ["task.randomize_parameters", 'a table of "component.parameter" = [low, high]']),
    ({"randomize_parameters": {"plant.knee_torque_limit": [50, 42]}},
     ["task.randomize_parameters.plant.knee_torque_limit", "low <= high"]),
    ({"randomize_parameters": {"plant.knee_torque_limit": 45}},
     ["task.randomize_parameters", "expected [low, high]"]),
])
def test_task_table_sets_the_config_or_names_its_mistake(task, fragments):
    if fragments is None:
        cfg = EnvConfig.from_task(task, "s.toml", EnvConfig(time_limit=7.0))
        assert (cfg.agent_period, cfg.observe, cfg.xc_range, cfg.time_limit) == (
            0.5, ("roll", "y"), (-0.05, 0.05), 7.0)
        return
    with pytest.raises(Exception) as info:
        EnvConfig.from_task(task, "s.toml")
    msg = str(info.value)
    assert "\n" not in msg and msg.startswith("s.toml")
    for fragment in fragments:
        assert fragment in msg, msg


def test_heading_term_charges_each_change_of_abs_yaw_and_sums_to_its_net_change():
    turn_left = np.array([0, 0, 1, 1, 0, 0, 0, 0], dtype=np.float32)  # wz = +2 * gain * 0.1
    turn_right = -turn_left
    plain, shaped = make_env(lateral_speed=0.0), make_env(lateral_speed=0.0, w_heading=3.0)
    for env in (plain, shaped):
        env.reset(seed=0)
    total = 0.0
    yaw_before = 0.0
    for action in (turn_left, turn_left, turn_right, turn_right, turn_right):
        r0 = plain.step(action)[1]
        obs, r1, term, _, _ = shaped.step(action)
        yaw = float(obs[2])
        assert not term
        assert r1 - r0 == pytest.approx(-3.0 * (abs(yaw) - abs(yaw_before)), abs=1e-6)
        total += r1 - r0
        yaw_before = yaw
    # left 0.04 rad, back to 0, then 0.02 rad the other way: net |yaw| change 0.02 rad
    assert yaw_before == pytest.approx(-0.02, abs=1e-6)
    assert total == pytest.approx(-3.0 * 0.02, abs=1e-6)
    with pytest.raises(Exception, match="w_heading must be a number >= 0"):
        EnvConfig(w_heading=-0.5)


def test_fall_penalty_is_charged_on_a_fall_or_failure_and_never_at_the_goal():
    def last_reward(env, action):
        env.reset(seed=0)
        while True:
            _, reward, term, trunc, info = env.step(action)
            if term or trunc:
                return reward, info["reason"]

    turn = np.array([0, 0, 1, 1, 0, 0, 0, 0], dtype=np.float32)
    for kw, action, reason in [(dict(yaw_gain=5.0), turn, "yaw"),
                               (dict(fail_at=0.25), np.zeros(8), "plant failure"),
                               (dict(speed=40.0), np.zeros(8), "goal"),
                               (dict(), np.zeros(8), "time limit")]:
        plain, why = last_reward(make_env(lateral_speed=0.0, **kw), action)
        charged, _ = last_reward(make_env(lateral_speed=0.0, fall_penalty=0.7, **kw), action)
        assert why == reason
        assert charged == pytest.approx(plain - (0.7 if reason in ("yaw", "plant failure")
                                                 else 0.0))
    with pytest.raises(Exception, match="fall_penalty must be a number >= 0"):
        EnvConfig(fall_penalty=-1.0)


def test_randomize_draws_each_tunable_parameter_per_episode_from_the_seed():
    env = make_env(randomize_parameters=(("robot.speed", 0.3, 0.6),), lateral_speed=0.0)
    speeds, distances = [], []
    for seed in (1, 2, 3, 1):
        _, info = env.reset(seed=seed)
        speeds.append(info["randomized"]["robot.speed"])
        *_, info = env.step(np.zeros(8))
        distances.append(info["distance"])
    assert speeds[0] == speeds[3] and len(set(speeds[:3])) == 3
    assert all(0.3 <= v <= 0.6 for v in speeds)
    # the drawn speed drives the step: 0.1 s along a 10 deg slope
    assert distances == pytest.approx([v * 0.1 / math.cos(math.radians(10)) for v in speeds])
    assert "randomized" not in make_env().reset(seed=1)[1]


def test_randomizing_what_is_not_a_tunable_parameter_is_refused():
    with pytest.raises(Exception, match="robot.body.x is a continuous output; expected a "
                                        "tunable parameter"):
        make_env(randomize_parameters=(("robot.body.x", 0.0, 1.0),))
    with pytest.raises(Exception, match="no variable"):
        make_env(randomize_parameters=(("robot.nope", 0.0, 1.0),))
    with pytest.raises(Exception, match="EnvConfig.randomize_parameters entries must be"):
        EnvConfig(randomize_parameters=(("robot.speed", 1.0, 0.0),))


def test_the_task_table_s_randomize_table_reads_as_entries():
    cfg = EnvConfig.from_task({"randomize_parameters": {"plant.knee_torque_limit": [42, 50]}},
                              "s.toml")
    assert cfg.randomize_parameters == (("plant.knee_torque_limit", 42.0, 50.0),)


# ---------------------------------------------------------------------- the scenario's task
SHORT = {"agent_period": 0.05, "time_limit": 0.5, "start_jitter": 0.0}


def test_a_scenario_s_env_reads_its_plant_s_ramp_angle_and_its_reward_uses_it():
    """The 15 deg task's env against the 10 deg task's settings on the same plant and step:
    the same motion, progress measured along each slope (and the pitch limit widened by
    each angle)."""
    from agent.env import ScenarioEnvFactory
    from agent.resources import scenario_path
    from cosim.scenario import read_scenario

    up_15 = scenario_path("ramp_up_15")
    env15 = LaelapsEnv(up_15, **SHORT)
    task_10 = EnvConfig.from_scenario(read_scenario(scenario_path("ramp_up_10")))
    env10 = LaelapsEnv(up_15, config=task_10, **SHORT)
    assert env15.config.ramp_angle_deg == 15.0 and env10.config.ramp_angle_deg == 10.0
    assert env15.config.time_limit == 0.5 and env15.config.observe[-2:] == ("y", "vy")
    assert ScenarioEnvFactory(str(up_15))().config.ramp_angle_deg == 15.0
    rewards = {}
    for angle, env in ((15, env15), (10, env10)):
        _, start = env.reset(seed=0)
        _, reward, *_, info = env.step(np.zeros(8))
        dx, dy = abs(info["x"] - start["x"]), abs(info["y"] - start["y"])
        assert dx > 1e-4
        cos = math.cos(math.radians(angle))
        assert info["distance"] == pytest.approx(dx / cos, rel=1e-12)
        assert reward == pytest.approx(dx / cos - 2.0 * dy, rel=1e-9, abs=1e-12)
        assert env._pitch_limit == pytest.approx(env.config.max_pitch + math.radians(angle))
        rewards[angle] = (reward, dx)
        env.close()
    (r15, dx), (r10, dx10) = rewards[15], rewards[10]
    assert dx10 == dx   # the same plant, start and step
    assert r15 - r10 == pytest.approx(
        dx * (1 / math.cos(math.radians(15)) - 1 / math.cos(math.radians(10))), rel=1e-9)


@pytest.mark.parametrize("name, angle", [("ramp_up_10", 10.0), ("ramp_down_10", -10.0),
                                         ("ramp_up_15", 15.0), ("ramp_down_15", -15.0),
                                         ("flat_trot", 0.0)])
def test_each_shipped_task_s_config_has_its_plant_s_signed_ramp_angle(name, angle):
    from agent.resources import scenario_path
    from cosim.scenario import read_scenario

    for overlays in ((), (scenario_path("plants/minimal"),)):
        scenario = read_scenario(scenario_path(name), overlays)
        assert EnvConfig.from_scenario(scenario).ramp_angle_deg == angle


def test_a_down_ramp_env_built_without_a_config_has_a_negative_angle():
    from agent.env import ScenarioEnvFactory
    from agent.resources import scenario_path

    env = LaelapsEnv(scenario_path("ramp_down_15"), **SHORT)
    assert env.config.ramp_angle_deg == -15.0
    assert env._pitch_limit == pytest.approx(env.config.max_pitch + math.radians(15.0))
    env.close()
    made = ScenarioEnvFactory(str(scenario_path("ramp_down_10")),
                              overlays=(str(scenario_path("plants/minimal")),))()
    assert made.config.ramp_angle_deg == -10.0 and made.config.time_limit == 60.0
    made.close()


@pytest.mark.parametrize("options, angle", [
    ({"terrain": "flat", "ramp_angle_deg": 10.0}, 0.0),
    ({"terrain": "ramp", "ramp_angle_deg": -12.5}, -12.5),
    ({"terrain": "ramp"}, 10.0),                                # the class's default
    ({"terrain": "ramps", "ramp_angles_deg": [5.0, -10.0]}, 5.0),  # the first slope
    ({"terrain": "ramps", "ramp_angle_deg": 7.0}, 7.0),         # four ramps of it
    ({}, 0.0),                                                  # the class's default: flat
])
def test_the_plant_s_ramp_angle_follows_its_terrain_options(options, angle):
    from dataclasses import replace

    from agent.env import plant_ramp_angle_deg
    from agent.resources import scenario_path
    from cosim.scenario import read_scenario

    scenario = read_scenario(scenario_path("ramp_up_10"), (scenario_path("plants/minimal"),))
    plant = replace(scenario.components["plant"], options=options)
    changed = replace(scenario, components={**scenario.components, "plant": plant})
    assert plant_ramp_angle_deg(changed, "plant") == angle
    assert plant_ramp_angle_deg(changed, "nothing") == 0.0
