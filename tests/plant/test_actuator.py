"""The motor model: saturation and the torque-speed limit."""

from __future__ import annotations

import numpy as np

from plant.actuator import applied_torque

LIM = np.array([50.0, 50.0])
SPEED = np.array([5.76, 7.85])


def test_torque_is_saturated():
    out = applied_torque(np.array([80.0, -90.0]), np.zeros(2), LIM, SPEED, 0.1)
    assert np.allclose(out, [50.0, -50.0])


def test_driving_torque_falls_to_zero_at_the_speed_limit():
    cmd = np.array([30.0, 30.0])
    assert np.allclose(applied_torque(cmd, 0.5 * SPEED, LIM, SPEED, 0.1), cmd)
    assert np.allclose(applied_torque(cmd, SPEED, LIM, SPEED, 0.1), 0.0)
    assert np.allclose(applied_torque(cmd, 1.2 * SPEED, LIM, SPEED, 0.1), 0.0)
    # half way through the band: half the limit is available
    half = applied_torque(np.array([50.0, 50.0]), 0.95 * SPEED, LIM, SPEED, 0.1)
    assert np.allclose(half, 25.0)


def test_braking_is_only_saturated():
    out = applied_torque(np.array([-40.0, 60.0]), np.array([1.2 * SPEED[0], -2 * SPEED[1]]),
                         LIM, SPEED, 0.1)
    assert np.allclose(out, [-40.0, 50.0])
