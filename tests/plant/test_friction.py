"""A robot resting on a 15 deg slope: mu = 1.2 holds it; mu = 0.1 slides at g (sin - mu cos)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from plant import LaelapsPlant
from plant.terrain import Terrain

from .helpers import run_pd, started

SLOPE = math.radians(15.0)


def plane(angle: float) -> Terrain:
    t = math.tan(angle)
    return Terrain((-5.0, 5.0), (-5.0 * t, 5.0 * t), 4.0, "plane")


def along_slope(plant) -> list[float]:
    """Body position and velocity, then each toe's position, along the slope (uphill +), m."""
    d = np.array([math.cos(SLOPE), 0.0, math.sin(SLOPE)])
    p = np.array([plant.get("body.x"), plant.get("body.y"), plant.get("body.z")])
    v = np.array([plant.get("body.vx"), plant.get("body.vy"), plant.get("body.vz")])
    toes = [float(plant._pos(h.toe_body, h.toe_local) @ d) for h in plant.legs.values()]
    return [float(p @ d), float(v @ d), *toes]


def rest_on_slope(mu: float, seconds: float):
    plant = started(LaelapsPlant(terrain=plane(SLOPE), friction=mu))
    s0 = np.array(along_slope(plant))
    track = run_pd(plant, seconds, record=along_slope)
    return plant, s0, np.array(track)


def test_the_robot_starts_parallel_to_the_slope():
    plant = started(LaelapsPlant(terrain=plane(SLOPE)))
    assert plant.get("body.pitch") == pytest.approx(-SLOPE, abs=1e-9)  # nose up
    for leg in plant.legs:
        assert plant.get(f"{leg}.toe.y") == pytest.approx(-0.5802, abs=1e-3)


def test_mu_1_2_holds_the_robot_on_15_degrees():
    """The loaded (downhill) toes stay put and the body stops within a few centimetres.

    The legs' PD compliance lets the body settle downhill, which unloads the uphill
    (front) toes to a few newtons; they slide until the legs relax (about 2.5 cm, measured),
    as lightly loaded toes do. With mu = 0.1 the same robot slides 13 cm in 0.4 s.
    """
    _, s0, track = rest_on_slope(1.2, 0.4)
    hind = track[:, 4:] - s0[4:]  # LH, RH: the toes that carry the weight
    # regularised friction creeps at about zone * tan(15 deg) / mu = 2.2 mm/s at most
    assert np.max(np.abs(hind)) < 3e-3
    assert abs(track[-1, 0] - s0[0]) < 0.04


def test_mu_0_1_slides_down_at_the_coulomb_rate():
    _, s0, track = rest_on_slope(0.1, 0.3)
    assert np.all(track[-1, 2:] - s0[2:] < -0.03)
    t = np.arange(1, len(track) + 1) * 1e-3
    late = t > 0.1
    accel = np.polyfit(t[late], track[late, 1], 1)[0]
    expected = -9.81 * (math.sin(SLOPE) - 0.1 * math.cos(SLOPE))  # -1.59 m/s^2
    assert accel == pytest.approx(expected, rel=0.15)
    assert track[-1, 0] - s0[0] < -0.03
