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


def brute_distance(t: Terrain, p: np.ndarray) -> float:
    """Distance from p to the profile polyline: every segment, clamped projection, m."""
    best = math.inf
    for i in range(len(t.x) - 1):
        a = np.array([t.x[i], t.z[i]])
        b = np.array([t.x[i + 1], t.z[i + 1]])
        q = np.array([p[0], p[2]])
        s = float(np.clip((q - a) @ (b - a) / ((b - a) @ (b - a)), 0.0, 1.0))
        best = min(best, float(np.linalg.norm(q - a - s * (b - a))))
    return best


@pytest.mark.parametrize("point", [(0.0, 0.0, 0.1), (0.59, 0.0, 0.01), (0.61, 0.0, 0.02),
                                   (1.5, 0.0, 0.3), (3.598, 0.0, 0.55), (3.62, 0.0, 0.56),
                                   (0.62, 0.0, -0.002), (-1.0, 0.0, -0.001)])
def test_closest_is_the_distance_to_the_profile(point):
    """Exact polyline distance: both faces at a ramp's foot, the crease at its top."""
    t = ramps([10.0])
    p = np.array(point)
    d, nx, nz = t.closest(p)
    assert abs(d) == pytest.approx(brute_distance(t, p), abs=1e-6)
    assert math.copysign(1.0, d) == math.copysign(1.0, t.signed_distance(p))
    assert nx * nx + nz * nz == pytest.approx(1.0)
    if d > 0.0:   # the normal points from the closest ground point to p
        foot = np.array([p[0] - d * nx, p[2] - d * nz])
        assert brute_distance(t, np.array([foot[0], 0.0, foot[1]])) < 1e-6


def test_closest_matches_the_jitted_version():
    from plant.kane import terrain_closest

    t = ramps([10.0, -15.0])
    tx, tz = np.array(t.x), np.array(t.z)
    rng = np.random.default_rng(0)
    for x in rng.uniform(-2.0, 12.0, 200):
        p = np.array([x, 0.0, t.height(x) + rng.uniform(-0.01, 0.05)])
        assert terrain_closest(p[0], p[2], tx, tz) == pytest.approx(t.closest(p), abs=1e-12)
