"""Terrains: heights, slopes, meshes and their checks."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cosim import ConfigurationError
from plant.terrain import RAMP_LENGTH, Terrain, make_terrain, ramps


def test_flat_is_level():
    t = make_terrain("flat")
    assert t.height(3.0) == 0.0
    assert np.allclose(t.normal(1.0), [0.0, 0.0, 1.0])


@pytest.mark.parametrize("angle", [10.0, -10.0, 15.0])
def test_single_ramp_geometry(angle):
    t = make_terrain("ramp", ramp_angle_deg=angle, ramp_start=0.6)
    rad = math.radians(angle)
    assert t.height(0.0) == 0.0  # the robot starts on the flat platform
    top = 0.6 + RAMP_LENGTH * math.cos(rad)
    assert t.height(top + 1.0) == pytest.approx(RAMP_LENGTH * math.sin(rad))
    assert t.slope(0.6 + 1.0) == pytest.approx(rad)
    assert t.height(0.6 + 1.0) == pytest.approx(math.tan(rad) * 1.0)
    assert t.width == pytest.approx(1.524)


def test_ramp_sequence_climbs_each_ramp():
    t = ramps([10.0, -10.0, 15.0], ramp_start=0.6)
    assert len(t.x) == 2 + 2 * 3
    assert t.z[-1] == pytest.approx(RAMP_LENGTH * math.sin(math.radians(15.0)))


def test_mesh_normals_point_up():
    points, triangles = make_terrain("ramp", ramp_angle_deg=10.0).mesh()
    p = np.asarray(points)
    for a, b, c in triangles:
        n = np.cross(p[b] - p[a], p[c] - p[a])
        assert n[2] > 0.0


def test_signed_distance_on_a_slope():
    t = make_terrain("ramp", ramp_angle_deg=15.0)
    x = 2.0
    n = t.normal(x)
    p = np.array([x, 0.0, t.height(x)]) + 0.1 * n
    assert t.signed_distance(p) == pytest.approx(0.1, abs=1e-3)


@pytest.mark.parametrize("kwargs, match", [
    (dict(kind="hills"), "unknown kind"),
    (dict(kind="ramp", ramp_angle_deg=60.0), "within"),
    (dict(kind="ramp", ramp_start=0.1), "ramp_start"),
])
def test_bad_terrain_options_are_refused(kwargs, match):
    with pytest.raises(ConfigurationError, match=match):
        make_terrain(**kwargs)


def test_bad_profile_is_refused():
    with pytest.raises(ConfigurationError, match="increase"):
        Terrain((0.0, 0.0), (0.0, 1.0), 1.0)
