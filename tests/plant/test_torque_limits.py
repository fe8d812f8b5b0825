"""The plants' hip_torque_limit / knee_torque_limit options reach the dynamics."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.errors import ConfigurationError
from plant import LaelapsPlant, MinimalPlant

from .helpers import STEP, StartPose, run_pd, started

PLANTS = {"minimal": MinimalPlant, "exudyn": lambda **kw: LaelapsPlant(reduced=True, **kw)}


def kick(make, **limits) -> tuple[np.ndarray, np.ndarray]:
    """Command far beyond any limit for one step in free flight from rest.

    Returns the applied torques (hip, knee per leg, N.m) and the joint rates reached
    (rad/s): in weightless flight from rest the rates after one short step grow with the
    applied torque, linearly.
    """
    plant = started(make(start_height=0.5, gravity=1e-9, **limits))
    names = [f"{leg}.{j}" for leg in plant.legs for j in ("hip", "knee")]
    for n in names:
        plant.set(f"{n}.torque", 1000.0 if n.endswith("hip") else -1000.0)
    plant.do_step(0.0, STEP)
    applied = np.array([plant.get(f"{n}.torque_applied") for n in names])
    rates = np.array([plant.get(f"{n}.velocity") for n in names])
    return applied, rates


@pytest.mark.parametrize("kind", PLANTS)
def test_limits_saturate_the_applied_torque_and_scale_the_motion(kind):
    make = PLANTS[kind]
    applied, rates = kick(make, hip_torque_limit=30.0, knee_torque_limit=20.0)
    assert np.allclose(applied, np.tile([30.0, -20.0], 4))
    default_applied, default_rates = kick(make)
    assert np.allclose(default_applied, np.tile([50.0, -50.0], 4))
    # half the torques, half the rates after one step (linear from rest, no gravity)
    half_applied, half_rates = kick(make, hip_torque_limit=25.0, knee_torque_limit=25.0)
    assert np.allclose(half_applied, 0.5 * default_applied)
    assert np.allclose(half_rates, 0.5 * default_rates, rtol=2e-3, atol=1e-6)
    assert np.abs(default_rates).min() > 1e-3


@pytest.mark.parametrize("kind", PLANTS)
@pytest.mark.parametrize("bad", [0.0, -5.0, float("nan")])
def test_a_torque_limit_that_is_not_positive_is_refused(kind, bad):
    with pytest.raises(ConfigurationError, match="knee_torque_limit must be a finite number > 0"):
        PLANTS[kind](knee_torque_limit=bad)


@pytest.mark.parametrize("kind", PLANTS)
def test_a_tuned_knee_limit_acts_from_the_next_step_and_a_restore_undoes_it(kind):
    plant = started(PLANTS[kind](start_height=0.5, gravity=1e-9))
    assert plant.get("knee_torque_limit") == 50.0
    assert plant.model_description.variable("knee_torque_limit").variability.value == "tunable"
    snap = plant.get_state()
    names = [f"{leg}.{j}" for leg in plant.legs for j in ("hip", "knee")]

    def applied_after_a_kick(t: float) -> np.ndarray:
        for n in names:
            plant.set(f"{n}.torque", 1000.0 if n.endswith("hip") else -1000.0)
        plant.do_step(t, STEP)
        return np.array([plant.get(f"{n}.torque_applied") for n in names])

    plant.set("knee_torque_limit", 42.0)
    assert np.allclose(applied_after_a_kick(0.0), np.tile([50.0, -42.0], 4))
    plant.set_state(snap)
    assert plant.get("knee_torque_limit") == 50.0
    assert np.allclose(applied_after_a_kick(0.0), np.tile([50.0, -50.0], 4))


@pytest.mark.parametrize("kind", PLANTS)
def test_a_tuned_limit_that_is_not_positive_is_refused_and_the_old_one_kept(kind):
    plant = started(PLANTS[kind](start_height=0.5, gravity=1e-9))
    with pytest.raises(ConfigurationError, match="knee_torque_limit must be a finite number > 0"):
        plant.set("knee_torque_limit", float("nan"))
    assert plant.get("knee_torque_limit") == 50.0


def test_the_option_sets_the_tunable_parameter_s_start():
    plant = MinimalPlant(knee_torque_limit=42.0, hip_torque_limit=45.0)
    assert plant.get("knee_torque_limit") == 42.0 and plant.get("hip_torque_limit") == 45.0


CONTACTS = {**PLANTS, "exudyn-general-contact":
            lambda **kw: LaelapsPlant(reduced=True, contact_model="general", **kw)}


@pytest.mark.parametrize("kind", CONTACTS)
def test_a_tuned_friction_gives_the_option_s_motion(kind):
    """Friction set between steps moves the robot as the same value given as the option
    does (tests/plant/test_friction.py checks that option against physics), and a
    restore brings the old value back. On Exudyn both contact formulations."""
    make = CONTACTS[kind]

    def scissor(leg: str, t: float) -> tuple[float, float]:   # front hips forward, hind back
        start = StartPose()
        return start.hip + (0.3 if leg.endswith("F") else -0.3) * min(1.0, t / 0.2), start.knee

    def body_x(plant, tune: float | None = None) -> list[float]:
        plant = started(plant)
        if tune is not None:
            plant.set("friction", tune)
        return run_pd(plant, 0.4, scissor, record=lambda p: p.get("body.x"))

    icy_option = body_x(make(friction=0.05))
    icy_tuned = body_x(make(), tune=0.05)
    grippy = body_x(make())
    assert icy_tuned == pytest.approx(icy_option, abs=1e-9)
    assert max(abs(a - b) for a, b in zip(icy_option, grippy, strict=True)) > 0.05
    plant = started(make())
    snap = plant.get_state()
    plant.set("friction", 0.05)
    plant.set_state(snap)
    assert plant.get("friction") == 1.2
    restored = run_pd(plant, 0.4, scissor, record=lambda p: p.get("body.x"))
    assert restored == pytest.approx(grippy, abs=1e-9)
    with pytest.raises(ConfigurationError, match="friction must be a finite number >= 0"):
        plant.set("friction", -0.1)
    assert plant.get("friction") == 1.2
