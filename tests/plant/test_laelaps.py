"""Robot data and the geometry derived from it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from plant.laelaps import LaelapsParameters, LegParameters, leg_forward_kinematics


def test_total_mass_matches_the_reference_model():
    assert LaelapsParameters().total_mass == pytest.approx(46.134, abs=1e-3)


def test_start_pose_puts_the_toe_under_the_hip():
    x, y = leg_forward_kinematics(-0.30604, 0.21644)
    assert x == pytest.approx(0.0, abs=2e-4)
    assert y == pytest.approx(-0.58, abs=5e-4)


def test_toe_lies_on_the_line_through_the_ankle_at_l2():
    g = LegParameters()
    toe = g.toe_in_tibia()
    assert np.linalg.norm(toe) == pytest.approx(g.virtual_tibia_length)
    d = np.asarray(g.ankle)
    assert abs(toe[0] * d[1] - toe[1] * d[0]) < 1e-12  # collinear with C-D
    assert g.line_offset == pytest.approx(math.atan2(0.09958, 0.30))


def test_tendon_attachment_has_the_reference_lever_arm_and_free_length():
    g = LegParameters()
    f = np.asarray(g.spring_tibia_point)
    p = g.spring_foot_point()
    d = np.asarray(g.ankle)
    assert np.linalg.norm(p - f) == pytest.approx(g.spring_free_length, abs=1e-12)
    u = (p - f) / np.linalg.norm(p - f)
    lever = abs((d - f)[0] * u[1] - (d - f)[1] * u[0])
    assert lever == pytest.approx(0.0974, abs=1e-9)
    # a small counter-clockwise ankle rotation (toe forward) stretches the tendon
    a = 1e-4
    r = p - d
    p_rot = d + np.array([math.cos(a) * r[0] - math.sin(a) * r[1],
                          math.sin(a) * r[0] + math.cos(a) * r[1]])
    stretch = (np.linalg.norm(p_rot - f) - g.spring_free_length) / a
    assert stretch == pytest.approx(0.0974, rel=1e-3)
    # ankle stiffness k * lever^2, about 251 N.m/rad
    assert g.spring_stiffness * lever ** 2 == pytest.approx(251.2, abs=0.5)


def test_foot_frame_round_trip():
    g = LegParameters()
    toe_f = g.toe_in_foot()
    c, s = math.cos(g.foot_angle), math.sin(g.foot_angle)
    back = np.array([c * toe_f[0] - s * toe_f[1], s * toe_f[0] + c * toe_f[1]]) + g.ankle
    assert np.allclose(back, g.toe_in_tibia())
