"""Numerical faults: a diverging plant raises StepFailed, never hands out NaN.

The controller's PID gets an absurd gain (``p = 1e9``) with its torque saturation and
the plant's motor limits lifted, so the commanded torques reach 1e8 N.m and more. Each
plant (the minimal-coordinate one, the reduced Exudyn one, and the minimal one exported
as an FMU) must then fail its step with :class:`cosim.StepFailed` naming the component
and the time, and every output read before the failure (and after it) must be finite.
With the saturation in place (the defaults) the same gain only saturates the torques.
A failure inside a :class:`agent.env.LaelapsEnv` episode ends that episode with reason
``"plant failure"``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from controller import LaelapsController
from cosim import Component, FmuComponent, Master, StepFailed
from cosim.errors import StopRequested
from cosim.master import matching_connections
from plant import LaelapsPlant, MinimalPlant

ROOT = Path(__file__).resolve().parents[2]
TASK = ROOT / "scenarios" / "ramp_up_10.toml"
MINIMAL_PRESET = ROOT / "scenarios" / "plants" / "minimal.toml"
RAMP = {"terrain": "ramp", "ramp_angle_deg": 10.0}
PLANT_OPTIONS = {
    "minimal": {**RAMP, "rolling_toes": True, "internal_step": 0.00025},
    "exudyn-reduced": {**RAMP, "reduced": True},
}
UNLIMITED = {"motor_limits": False}
"""Plant options that lift the motor torque limits."""
ABSURD = {"p": 1.0e9, "torque_limit": 1.0e12}
"""Controller settings whose torques diverge: a huge gain, no effective saturation."""


def plant_of(name: str, **extra: Any) -> Component:
    """A native plant of :data:`PLANT_OPTIONS` with ``extra`` options."""
    cls = MinimalPlant if name == "minimal" else LaelapsPlant
    return cls(**PLANT_OPTIONS[name], **extra)


def run_until_failure(plant: Component, controller: Component, seconds: float = 0.2
                      ) -> tuple[StepFailed | StopRequested | None, int, Master]:
    """Step the closed loop, checking every output after every step.

    Parameters
    ----------
    plant, controller : Component
        The two components (named ``plant`` and ``controller`` in the master).
    seconds : float
        Simulated time to run at most, s.

    Returns
    -------
    tuple of (StepFailed or StopRequested or None, int, Master)
        The failure (None if the loop ran through), the steps completed, the master.
        A :class:`cosim.errors.StopRequested` is returned too: that is how an exported
        FMU's failed step reaches the master (see the FMU tests below).
    """
    components = {"plant": plant, "controller": controller}
    links = (matching_connections(components, "controller", "plant")
             + matching_connections(components, "plant", "controller"))
    master = Master(components, links, step_size=1e-3)
    master.initialize(0.0, seconds)
    outputs = master.variables("plant.*") + master.variables("controller.*.torque")
    steps = int(round(seconds / master.step_size))
    for k in range(steps):
        try:
            master.step()
        except (StepFailed, StopRequested) as exc:
            return exc, k, master
        values = [master.get(name) for name in outputs]
        assert all(math.isfinite(v) for v in values), f"a non-finite output at step {k}"
    return None, steps, master


def assert_names_plant_and_time(exc: StepFailed | StopRequested, steps_done: int) -> None:
    """The error names the plant and the communication point of the failing step."""
    assert exc.component == "plant"
    assert exc.time == pytest.approx(steps_done * 1e-3, abs=1e-12)
    text = str(exc)
    assert text.startswith("plant") and "\n" not in text
    assert f"t = {exc.time:.6g} s" in text


@pytest.mark.parametrize("name", sorted(PLANT_OPTIONS))
def test_diverging_plant_raises_step_failed(name):
    exc, done, master = run_until_failure(plant_of(name, **UNLIMITED),
                                          LaelapsController(**ABSURD))
    assert isinstance(exc, StepFailed), exc
    assert_names_plant_and_time(exc, done)
    assert master.time == pytest.approx(done * 1e-3, abs=1e-12)   # time did not advance


@pytest.mark.parametrize("name", sorted(PLANT_OPTIONS))
def test_saturation_keeps_the_absurd_gain_finite(name):
    exc, done, _ = run_until_failure(plant_of(name), LaelapsController(p=1.0e9), 0.1)
    assert exc is None and done == 100


def test_huge_torque_on_the_plant_alone_raises_step_failed():
    plant = MinimalPlant(**PLANT_OPTIONS["minimal"], **UNLIMITED)
    plant.setup_experiment(0.0)
    plant.enter_initialization_mode()
    plant.exit_initialization_mode()
    with pytest.raises(StepFailed) as info:
        for k in range(50):
            plant.set("LF.hip.torque", 1.0e30)
            plant.do_step(k * 1e-3, 1e-3)
    assert info.value.component == plant.instance_name


@pytest.fixture(scope="module")
def unlimited_fmu(tmp_path_factory) -> Path:
    """The minimal plant without motor limits, exported as an FMU (pythonfmu)."""
    pytest.importorskip("pythonfmu")
    from laelaps.fmu_export import export_fmu

    return export_fmu("plant:MinimalPlant", {**PLANT_OPTIONS["minimal"], **UNLIMITED},
                      tmp_path_factory.mktemp("fmu") / "minimal.fmu")


def test_exported_plant_fmu_stops_at_the_failing_step(unlimited_fmu):
    exc, done, master = run_until_failure(FmuComponent(unlimited_fmu),
                                          LaelapsController(**ABSURD))
    try:
        assert exc is not None, "the absurd gain did not make the FMU fail"
        assert_names_plant_and_time(exc, done)
        assert "minimal.fmu" in str(exc)                 # the FMU file is named
        assert master.time == pytest.approx(done * 1e-3, abs=1e-12)
    finally:
        master.terminate()


def test_exported_plant_fmu_raises_step_failed(unlimited_fmu):
    exc, _, master = run_until_failure(FmuComponent(unlimited_fmu),
                                       LaelapsController(**ABSURD))
    master.terminate()
    assert isinstance(exc, StepFailed), exc


def test_step_failed_ends_the_env_episode_as_plant_failure():
    from agent.env import LaelapsEnv

    settings = {f"controller.{k}": v for k, v in ABSURD.items()}
    settings["plant.motor_limits"] = False
    env = LaelapsEnv(scenario=TASK, overlays=(str(MINIMAL_PRESET),), settings=settings,
                     agent_period=0.05, time_limit=0.5, start_jitter=0.0)
    try:
        obs, _ = env.reset(seed=0)
        assert np.all(np.isfinite(obs))
        obs, reward, terminated, truncated, info = env.step(np.zeros(8, dtype=np.float32))
        assert terminated and not truncated
        assert info["reason"] == "plant failure"
        assert info["failure"].startswith("plant: step at t = ")
        assert np.all(np.isfinite(obs)) and math.isfinite(reward)
    finally:
        env.close()
