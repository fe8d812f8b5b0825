"""A drop with damping and friction off conserves energy: E(t) - E(0) = work of the motors.

The motors hold the start pose with the PD; their torque is held over each 1 ms step, so
the work of each motor over a step is exactly torque times its angle change. Everything
else (gravity, the penalty contact, the tendon and its stops) is conservative, and the
integrator runs with spectral radius 1 (no numerical damping).

Measured: the balance closes to 1e-13 J in flight; the landing adds an error that is
first order in the internal step (0.31 J at 0.5 ms, 0.16 J at 0.25 ms, 0.06 J at 0.1 ms,
out of 13.6 J exchanged): Exudyn's penalty contact switches on at the step's end.
"""

from __future__ import annotations

import numpy as np
import pytest

from plant import LaelapsPlant

from .helpers import energy_balance, started

DROP = 0.03  # m above touching
SECONDS = 0.2


def drop(reduced: bool, internal_step: float = 5e-4):
    plant = started(LaelapsPlant(reduced=reduced, friction=0.0, contact_damping=0.0,
                                 spring_damping=0.0, spectral_radius=1.0, start_height=DROP,
                                 internal_step=internal_step))
    balance, contact = energy_balance(plant, SECONDS)
    return plant, balance, contact


@pytest.fixture(scope="module")
def full():
    return drop(False)


def test_the_robot_landed_and_carries_its_weight(full):
    plant, _, contact = full
    weight = plant.params.total_mass * plant.gravity
    assert contact[:50].max() == 0.0          # falling first
    assert contact.max() > weight              # the landing
    assert plant.energy()["tendon"] > 1e-3     # the tendon is loaded


def test_energy_is_conserved_in_flight(full):
    _, balance, contact = full
    flight = balance[: int(np.argmax(contact > 0.0))]
    assert np.max(np.abs(flight)) < 1e-9


def test_energy_balance_after_landing_within_three_percent(full):
    plant, balance, _ = full
    exchanged = plant.params.total_mass * plant.gravity * DROP  # about 13.6 J
    assert np.max(np.abs(balance)) < 0.03 * exchanged


def test_landing_error_is_first_order_in_the_internal_step():
    coarse = np.max(np.abs(drop(True, 5e-4)[1]))
    fine = np.max(np.abs(drop(True, 2.5e-4)[1]))
    assert 0.35 < fine / coarse < 0.65
