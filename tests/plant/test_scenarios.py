"""The plant's scenario files load, build the plant they describe and step."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from cosim import load_scenario
from plant import LaelapsPlant

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


@pytest.mark.parametrize("name, angle", [("flat_trot", None), ("ramp_up_10_open_loop", 10.0),
                                         ("ramp_down_10_open_loop", -10.0)])
def test_scenario_builds_and_steps(name, angle):
    master = load_scenario(SCENARIOS / f"{name}.toml")
    plant = master.components["plant"]
    assert isinstance(plant, LaelapsPlant) and not plant.reduced
    if angle is None:
        assert plant.terrain.name == "flat"
    else:
        assert max(abs(a) for a in plant.terrain._angles) == pytest.approx(math.radians(abs(angle)))
        assert plant.terrain.height(0.0) == 0.0  # the robot starts on the platform
    assert master.scenario.stop_time == 5.0
    master.initialize(0.0)
    master.run(0.02)
    assert master.get("controller.LF.toe.yc") == -0.525
    assert master.get("plant.body.z") > 0.55
    rec = master.recorder.arrays()
    assert "plant.body.yaw" in rec and "controller.RH.knee.torque" in rec
    master.terminate()
