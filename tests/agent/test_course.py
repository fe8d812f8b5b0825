"""The task on a course: progress along the path, the goal at the course's end.

On the kinematic robot of tests/agent/test_env.py, given a terrain, the progress and
the reward are the terrain's path length exactly; the scenario files of the courses set
the course task; the ramp tasks keep the slope's distance and 3.2 m goal.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from agent.env import EnvConfig, LaelapsEnv, plant_ramp_angle_deg, plant_walks_course
from agent.resources import scenario_path
from agent.task import path_distance, slope_distance
from cosim import ConfigurationError, Master
from cosim.scenario import ScenarioError, read_scenario
from plant.terrain import make_terrain

from .test_env import KinematicRobot

COURSE = make_terrain("ramps", ramp_angles_deg=[10.0, 15.0], platform_length=0.0)
MINIMAL = (scenario_path("plants/minimal"),)


def robot_env(terrain=COURSE, **config) -> LaelapsEnv:
    """The kinematic robot (0.5 m/s along x, 0.02 m/s along y) on ``terrain``."""
    def master() -> Master:
        robot = KinematicRobot()
        if terrain is not None:
            robot.terrain = terrain
        return Master({"robot": robot}, [], step_size=0.01)

    cfg = EnvConfig(plant="robot", controller="robot", agent_period=0.1, time_limit=20.0,
                    ramp_angle_deg=10.0, **config)
    return LaelapsEnv(master_factory=master, config=cfg)


def test_course_progress_is_the_path_length_and_the_goal_its_end():
    env = robot_env(progress="path", goal="end", max_lateral=1.0)
    env.reset(seed=0)
    total, info, terminated = 0.0, {}, False
    while not terminated:
        _, reward, terminated, truncated, info = env.step(np.zeros(8))
        total += reward
        assert not truncated
        assert info["distance"] == COURSE.path_length(0.0, info["x"], 0.0)
    assert info["reason"] == "goal" and info["success"]
    end = COURSE.course_end()
    assert end <= info["x"] < end + 0.5 * 0.1 + 1e-9        # the first step past the end
    assert total == pytest.approx(info["distance"] - 2.0 * abs(info["drift"]), abs=1e-12)
    assert info["distance"] > 0.6 + 2 * 3.048 - 0.01       # along both ramps' slopes


def test_a_given_goal_distance_ends_a_course_there():
    env = robot_env(progress="path", goal_distance=2.0)
    env.reset(seed=0)
    info = {}
    for _ in range(100):
        *_, terminated, _, info = env.step(np.zeros(8))
        if terminated:
            break
    assert info["reason"] == "goal" and 2.0 <= info["distance"] < 2.0 + 0.06


def test_the_ramp_task_keeps_the_slope_distance():
    env = robot_env(terrain=None)                  # the defaults: no terrain needed
    env.reset(seed=0)
    _, reward, *_, info = env.step(np.zeros(8))
    assert info["distance"] == abs(slope_distance(info["x"], math.radians(10.0)))
    assert reward == info["distance"] - 2.0 * abs(info["drift"])


def test_path_distance_is_the_slope_distance_on_one_ramp():
    ramp = make_terrain("ramp", ramp_angle_deg=10.0)
    assert path_distance(ramp, 0.6, 2.6, 0.0) == pytest.approx(
        slope_distance(2.0, math.radians(10.0)), rel=1e-12)
    assert path_distance(ramp, 2.6, 0.6, 0.3) == pytest.approx(-path_distance(ramp, 0.6, 2.6, 0))


def test_a_plant_without_a_terrain_is_refused_on_a_course():
    with pytest.raises(ConfigurationError, match="task.progress: .* no terrain"):
        robot_env(terrain=None, progress="path")


@pytest.mark.parametrize("name", ["course_up_flat_down", "course_10_to_15",
                                  "course_side_slope", "course_steps", "course_steps_down"])
def test_course_scenarios_set_the_course_task(name):
    cfg = EnvConfig.from_scenario(read_scenario(scenario_path(name), MINIMAL))
    assert (cfg.progress, cfg.goal) == ("path", "end")
    ramp = EnvConfig.from_scenario(read_scenario(scenario_path("ramp_up_10"), MINIMAL))
    assert (ramp.progress, ramp.goal, ramp.goal_distance) == ("slope", "distance", 3.2)


@pytest.mark.parametrize("task, progress, goal", [
    ({"goal_distance": 2.0}, "path", "distance"),
    ({"progress": "slope"}, "slope", "end"),
    ({"goal": "distance"}, "path", "distance"),
])
def test_a_course_task_table_wins(task, progress, goal):
    scenario = read_scenario(scenario_path("course_steps"), (*MINIMAL, {"task": task}))
    cfg = EnvConfig.from_scenario(scenario)
    assert (cfg.progress, cfg.goal) == (progress, goal)


@pytest.mark.parametrize("task, match", [
    ({"progress": "along"}, "task.progress.*'slope', 'path'"),
    ({"goal": 3.0}, "task.goal.*expected a string"),
])
def test_bad_course_task_keys_are_refused(task, match):
    scenario = read_scenario(scenario_path("course_steps"), (*MINIMAL, {"task": task}))
    with pytest.raises(ScenarioError, match=match):
        EnvConfig.from_scenario(scenario)


@pytest.mark.parametrize("options, course, angle", [
    ({"terrain": "steps"}, True, 0.0),
    ({"terrain": "ramps", "ramp_angles_deg": [10.0, 15.0]}, True, 10.0),
    ({"terrain": "ramp", "ramp_yaw_deg": 30.0}, True, 10.0),
    ({"terrain": "ramp", "ramp_yaw_deg": 0.0}, False, 10.0),
    ({"terrain": "ramp"}, False, 10.0),
    ({"terrain": "flat"}, False, 0.0),
])
def test_which_plants_walk_a_course(options, course, angle):
    from dataclasses import replace

    scenario = read_scenario(scenario_path("ramp_up_10"), MINIMAL)
    plant = replace(scenario.components["plant"], options=options)
    changed = replace(scenario, components={**scenario.components, "plant": plant})
    assert plant_walks_course(changed) is course and plant_ramp_angle_deg(changed) == angle


def test_the_minimal_plant_reaches_the_end_of_one_stair():
    """The real plant trotting neutrally over one 30 mm stair at x = 0.41 m: the progress
    is its terrain's path length, and crossing the riser's top is the goal."""
    env = LaelapsEnv(scenario_path("course_steps"), overlays=MINIMAL,
                     settings={"plant.ramp_start": 0.41, "plant.step_count": 1})
    _, info = env.reset(seed=0)
    terrain = env.master.components["plant"].terrain
    x0, y0 = info["x"], info["y"]
    for _ in range(8):
        *_, terminated, truncated, info = env.step(np.zeros(8))
        assert info["distance"] == terrain.path_length(x0, info["x"], y0)
        if terminated or truncated:
            break
    assert info["reason"] == "goal" and info["x"] >= terrain.course_end(y0) == 0.412
    env.close()
