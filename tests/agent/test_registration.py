"""The shipped tasks as gymnasium ids, on the minimal plant with short episodes."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import agent  # noqa: F401 - registers the ids
from agent.registration import PLANTS, TASKS
from agent.resources import policy_path, scenario_path

ROOT = Path(__file__).resolve().parents[2]
SHORT = {"agent_period": 0.05, "time_limit": 0.2}
ANGLES = {"laelaps/RampUp10-v0": 10.0, "laelaps/RampDown10-v0": -10.0,
          "laelaps/RampUp15-v0": 15.0, "laelaps/RampDown15-v0": -15.0}


@pytest.mark.parametrize("env_id", sorted(ANGLES))
def test_each_id_makes_its_task_on_the_plant_preset(env_id):
    env = gymnasium.make(env_id, plant="minimal", **SHORT)
    raw = env.unwrapped
    assert type(raw).__name__ == "LaelapsEnv" and env.spec.id == env_id
    assert type(raw.master.components["plant"]).__name__ == "MinimalPlant"
    assert raw.config.ramp_angle_deg == ANGLES[env_id]
    assert raw.config.time_limit == 0.2 and raw.config.agent_period == 0.05
    assert env.action_space == gymnasium.spaces.Box(-1.0, 1.0, (8,), np.float32)
    space = env.observation_space
    assert space.shape == (8,) and space.dtype == np.float32
    assert raw.observation_names == ("roll", "pitch", "yaw", "wx", "wy", "wz", "y", "vy")
    assert np.all(space.high[:3] == np.float32(math.pi))
    obs, info = env.reset(seed=0)
    assert obs in space and info["time"] == 0.0
    obs, reward, terminated, truncated, info = env.step(np.zeros(8, dtype=np.float32))
    assert obs in space and math.isfinite(reward)
    assert not terminated and not truncated and info["time"] == pytest.approx(0.05)
    env.close()


def test_one_id_passes_gymnasium_s_env_checker():
    env = gymnasium.make("laelaps/RampUp10-v0", plant="minimal", **SHORT)
    check_env(env.unwrapped, skip_render_check=True)
    env.close()


def test_an_unknown_plant_preset_is_refused_with_the_known_ones():
    with pytest.raises(ValueError, match="plant must be one of minimal, exudyn, exudyn-full"):
        gymnasium.make("laelaps/RampUp10-v0", plant="mujoco")


def test_the_ids_tasks_presets_and_policies_are_shipped_files():
    assert set(TASKS) == set(ANGLES)
    for stem in TASKS.values():
        assert scenario_path(stem) == ROOT / "scenarios" / f"{stem}.toml"
    for plant in PLANTS:
        assert scenario_path(f"plants/{plant}").is_file()
    assert policy_path("ramp_up_10") == ROOT / "policies" / "ramp_up_10.pt"
    for bad in ("nope", "../pyproject"):
        with pytest.raises((FileNotFoundError, ValueError)):
            scenario_path(bad)


def test_gymnasium_imports_agent_from_the_id_s_module_prefix():
    code = ("import sys, gymnasium; "
            "spec_env = gymnasium.make('agent:laelaps/RampDown15-v0', plant='minimal', "
            "agent_period=0.05, time_limit=0.1); "
            "assert 'agent' in sys.modules; "
            "print(spec_env.unwrapped.config.ramp_angle_deg)")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split()[-1] == "-15.0"
