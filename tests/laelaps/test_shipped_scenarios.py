"""Every scenario shipped in scenarios/ loads, initialises and takes a step."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest

from agent.env import EnvConfig
from controller import LaelapsController
from cosim import load_scenario
from cosim.scenario import read_scenario

SCENARIOS = sorted((Path(__file__).resolve().parents[2] / "scenarios").glob("*.toml"))


def read_variant_and_base(path, suffix, base_suffix):
    """A variant scenario file and its base: the file whose name ends in ``base_suffix``
    where the variant's ends in ``suffix``."""
    base = path.with_name(path.stem.removesuffix(suffix) + base_suffix + ".toml")
    return read_scenario(path), read_scenario(base)


def test_there_are_shipped_scenarios():
    assert len(SCENARIOS) >= 10


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_shipped_scenario_initialises_and_steps(path):
    master = load_scenario(path)
    master.initialize(0.0)
    master.step()
    assert master.time == pytest.approx(master.step_size)


DAMPED = sorted(p for p in SCENARIOS if p.stem.endswith("_d20"))


def test_there_are_damped_variants():
    assert len(DAMPED) >= 10


@pytest.mark.parametrize("path", DAMPED, ids=[p.stem for p in DAMPED])
def test_damped_variant_differs_from_its_base_in_the_pid_d_gain_only(path):
    variant, base = read_variant_and_base(path, "_d20", "")
    assert variant.components["controller"].parameters == {"pid.d": 20.0}
    same = replace(variant, path=base.path, description=base.description,
                   components=base.components)
    assert same == base
    for name, spec in variant.components.items():
        if name != "controller":
            assert spec == base.components[name]
    # the variable sets the gain the PID uses
    master = variant.build(record=False)
    controller = master.components["controller"]
    assert isinstance(controller, LaelapsController)
    master.initialize(0.0)
    assert controller.parameters.d == 20.0


LATERAL_REFERENCE = sorted(p for p in SCENARIOS if p.stem.endswith("_lateral_reference"))
LATERAL_TASK = {"observe": ["roll", "pitch", "yaw", "wx", "wy", "wz", "y", "vy"],
                "agent_period": 1.0, "time_limit": 60.0, "start_jitter": 0.21}


def test_there_are_lateral_reference_variants():
    assert len(LATERAL_REFERENCE) == 6


@pytest.mark.parametrize("path", LATERAL_REFERENCE, ids=[p.stem for p in LATERAL_REFERENCE])
def test_lateral_reference_variant_differs_from_its_base_in_the_task_only(path):
    # scenarios/*_lateral_reference.toml: the *_reference.toml task observing y and vy
    variant, base = read_variant_and_base(path, "_lateral_reference", "_reference")
    assert variant.task == LATERAL_TASK
    assert base.task == {}
    assert_differs_only_in(variant, base, "task")


def assert_differs_only_in(variant, base, *fields):
    """The variant equals its base once its ``fields`` (names of the scenario record's
    fields), path and description are set to the base's."""
    restored = {name: getattr(base, name) for name in fields}
    assert replace(variant, path=base.path, description=base.description, **restored) == base


DRIFT5 = sorted(p for p in SCENARIOS if p.stem.endswith("_lateral_drift5_reference"))


def test_there_are_drift_weight_variants():
    assert len(DRIFT5) == 2


@pytest.mark.parametrize("path", DRIFT5, ids=[p.stem for p in DRIFT5])
def test_drift_weight_variant_differs_from_its_base_in_the_drift_weight_only(path):
    # scenarios/*_lateral_drift5_reference.toml: the lateral reference task, w_d 5
    variant, base = read_variant_and_base(path, "_lateral_drift5_reference",
                                          "_lateral_reference")
    assert variant.task == {**base.task, "w_drift": 5.0}
    assert_differs_only_in(variant, base, "task")
    # the task the environment builds takes the weight
    assert EnvConfig.from_task(variant.task, path).w_drift == 5.0
    assert EnvConfig.from_task(base.task, path).w_drift == 2.0


KNEE42 = sorted(p for p in SCENARIOS if p.stem.endswith("_knee42_reference"))


def test_there_are_derated_knee_variants():
    assert len(KNEE42) == 2


@pytest.mark.parametrize("path", KNEE42, ids=[p.stem for p in KNEE42])
def test_derated_knee_variant_differs_from_its_base_in_the_knee_limit_only(path):
    # scenarios/*_knee42_reference.toml: the reference task on knees derated to 42 N.m
    variant, base = read_variant_and_base(path, "_knee42_reference", "_reference")
    plant, base_plant = variant.components["plant"], base.components["plant"]
    assert plant.options == {**base_plant.options, "knee_torque_limit": 42.0}
    assert replace(plant, options=base_plant.options) == base_plant
    assert_differs_only_in(variant, base, "components")
    # the plant saturates its knees there, its hips at Table I's 50 N.m
    model = variant.build(record=False).components["plant"]
    assert model.params.actuator.knee_torque_limit == 42.0
    assert model.params.actuator.hip_torque_limit == 50.0


PERIOD05 = sorted(p for p in SCENARIOS if p.stem.endswith("_period05"))


def test_there_are_half_second_variants():
    assert len(PERIOD05) >= 3


@pytest.mark.parametrize("path", PERIOD05, ids=[p.stem for p in PERIOD05])
def test_half_second_variant_differs_from_its_base_in_the_agent_period_only(path):
    variant, base = read_variant_and_base(path, "_period05", "")
    assert variant.task["agent_period"] == 0.5 and base.task["agent_period"] == 1.0
    same = replace(variant, path=base.path, description=base.description,
                   task={**variant.task, "agent_period": 1.0})
    assert same == base
    config = EnvConfig.from_task(variant.task, path)
    assert config.agent_period == 0.5
