"""The mechanism's kinematics: the parallelogram holds; the toe agrees with the controller's FK."""

from __future__ import annotations

import numpy as np
import pytest

from controller import kinematics
from plant import LaelapsPlant

from .helpers import run_pd, started, swing


@pytest.fixture(scope="module")
def airborne():
    """The full robot in free fall, well above the ground, swinging its legs (0.2 s)."""
    plant = started(LaelapsPlant(start_height=1.0))
    lp = plant.params.leg
    rows = []

    def record(p):
        row = []
        for leg, h in p.legs.items():
            R = p._rot(p.trunk)
            tibia = p._link_angle(R, p._rot(h.tibia))
            toe_x, toe_y = p.get(f"{leg}.toe.x"), p.get(f"{leg}.toe.y")
            row.append((p.get(f"{leg}.hip.angle"), p.get(f"{leg}.knee.angle"), tibia, toe_x,
                        toe_y, p.get(f"{leg}.spring.extension")))
        return row

    rows = run_pd(plant, 0.2, targets=swing(0.25, 25.0), record=record)
    return plant, lp, np.array(rows)  # (steps, legs, 6)


def test_the_legs_really_moved(airborne):
    _, _, rows = airborne
    assert np.ptp(rows[:, :, 0]) > 0.2 and np.ptp(rows[:, :, 1]) > 0.2


def test_parallelogram_keeps_the_tibia_at_the_knee_motor_angle(airborne):
    _, lp, rows = airborne
    knee, tibia = rows[:, :, 1], rows[:, :, 2]
    assert np.max(np.abs(tibia + lp.line_offset - knee)) < 1e-6


def test_toe_matches_the_controller_forward_kinematics(airborne):
    _, lp, rows = airborne
    x, y = kinematics.forward(rows[:, :, 0], rows[:, :, 1], 0.25, 0.35)
    err = np.hypot(rows[:, :, 3] - x, rows[:, :, 4] - y)
    assert np.max(err) < 1e-3


def test_unloaded_tendon_stays_at_its_stop(airborne):
    _, _, rows = airborne
    assert np.max(np.abs(rows[:, :, 5])) < 1e-3
