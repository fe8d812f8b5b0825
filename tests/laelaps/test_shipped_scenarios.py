"""The shipped scenarios: few, each a base or a short overlay, each loads and steps."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from controller import LaelapsController
from cosim import load_scenario
from cosim.scenario import read_scenario
from plant import LaelapsPlant
from plant.minimal import MinimalPlant

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = sorted((ROOT / "scenarios").glob("*.toml"))
PRESETS = sorted((ROOT / "scenarios").glob("*/*.toml"))
TASKS = {"ramp_up_10": 10.0, "ramp_down_10": -10.0, "ramp_up_15": 15.0, "ramp_down_15": -15.0}


def test_the_scenarios_folder_is_small():
    assert 8 <= len(SCENARIOS) + len(PRESETS) <= 20


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_shipped_scenario_initialises_and_steps(path):
    master = load_scenario(path)
    master.initialize(0.0)
    master.step()
    assert master.time == pytest.approx(master.step_size)


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_every_scenario_is_used_by_the_docs_or_a_policy_card(path):
    text = "".join(p.read_text() for p in [ROOT / "README.md", *(ROOT / "docs").glob("*.md"),
                                           *(ROOT / "policies").glob("*.toml")])
    assert path.name in text or f'task = "{path.stem}"' in text


@pytest.mark.parametrize("task, angle", TASKS.items())
def test_the_slope_tasks_differ_from_the_up_ramp_task_in_the_angle_only(task, angle):
    base = read_scenario(ROOT / "scenarios" / "ramp_up_10.toml").resolved()
    other = read_scenario(ROOT / "scenarios" / f"{task}.toml").resolved()
    assert other["components"]["plant"]["options"]["ramp_angle_deg"] == angle
    for data in (base, other):
        data.pop("description")
        data["components"]["plant"]["options"].pop("ramp_angle_deg")
    assert other == base


@pytest.mark.parametrize("preset, kind, reduced", [("minimal", MinimalPlant, True),
                                                   ("exudyn", LaelapsPlant, True),
                                                   ("exudyn-full", LaelapsPlant, False)])
@pytest.mark.parametrize("task", ["ramp_up_15", "ramp_down_10"])
def test_a_plant_preset_swaps_the_plant_and_keeps_the_task(task, preset, kind, reduced):
    scenario = read_scenario(ROOT / "scenarios" / f"{task}.toml",
                             [ROOT / "scenarios" / "plants" / f"{preset}.toml"])
    master = scenario.build(record=False)
    plant = master.components["plant"]
    assert type(plant) is kind and plant.reduced is reduced
    assert max(abs(a) for a in plant.terrain._angles) == pytest.approx(
        math.radians(abs(TASKS[task])))
    assert scenario.task == read_scenario(ROOT / "scenarios" / f"{task}.toml").task


def test_the_printed_controller_preset_is_the_papers_equations():
    scenario = read_scenario(ROOT / "scenarios" / "ramp_up_10.toml",
                             [ROOT / "scenarios" / "controllers" / "printed.toml"])
    controller = scenario.build(record=False).components["controller"]
    assert isinstance(controller, LaelapsController)
    q = controller.parameters
    assert (q.a, q.b, q.derivative) == (0.06, 0.03, "velocity")
    default = LaelapsController().parameters
    assert (default.a, default.b, default.derivative) == (0.03, 0.06, "error")
