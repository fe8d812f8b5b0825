"""Static stance: contact forces, body height and tendon extension against hand calculations."""

from __future__ import annotations

import math

import numpy as np
import pytest

from plant import LaelapsPlant
from plant.laelaps import GRAVITY, LEGS, leg_forward_kinematics

from .helpers import run_pd, started


@pytest.fixture(scope="module")
def stance():
    """The full robot held in its start pose on frictionless flat ground, settled."""
    plant = started(LaelapsPlant(friction=0.0))
    run_pd(plant, 0.4)
    return plant


def test_contact_forces_carry_the_weight(stance):
    total = sum(stance.get(f"{leg}.toe.contact_force") for leg in LEGS)
    weight = stance.params.total_mass * GRAVITY
    assert total == pytest.approx(weight, rel=5e-3)


def test_contact_forces_balance_the_moments_about_the_centre_of_mass(stance):
    """Sum of N_i (p_i - c) is zero in x and y (frictionless: no horizontal forces)."""
    com = stance.centre_of_mass()
    mass = sum(m for _, m, _, _ in stance.mass_properties())
    assert mass == pytest.approx(stance.params.total_mass)
    moment = np.zeros(2)
    for leg, h in stance.legs.items():
        p = stance._pos(h.toe_body, h.toe_local)
        moment += stance.get(f"{leg}.toe.contact_force") * (p[:2] - com[:2])
    weight = mass * GRAVITY
    assert np.all(np.abs(moment) < 2e-3 * weight * 0.3)  # within 0.6 mm of lever arm


def test_body_height_matches_penetration_and_leg_kinematics(stance):
    """Hip height = ground + toe radius - N/k + |y_toe(FK of the measured motor angles)|."""
    lp = stance.params.leg
    for leg, h in stance.legs.items():
        hip = stance._pos(stance.trunk, h.hip_local)
        n = stance.get(f"{leg}.toe.contact_force")
        _, y = leg_forward_kinematics(stance.get(f"{leg}.hip.angle"),
                                      stance.get(f"{leg}.knee.angle"), lp)
        expected = lp.toe_radius - n / stance.contact_stiffness - y
        assert hip[2] == pytest.approx(expected, abs=1e-4)


def test_tendon_extension_matches_the_ankle_moment(stance):
    """e = (x_toe - x_D) N / (k * lever): the toe force's moment about the ankle D."""
    lp = stance.params.leg
    for leg, h in stance.legs.items():
        n = stance.get(f"{leg}.toe.contact_force")
        toe = stance._pos(h.toe_body, h.toe_local)
        ankle = stance._pos(h.tibia, [lp.ankle[0], lp.ankle[1], 0.0])
        part_b = stance._pos(h.foot, [*lp.spring_foot_point_in_foot(), 0.0])
        moment = (toe[0] - ankle[0]) * n - lp.spring_part_mass * GRAVITY * (part_b[0] - ankle[0])
        expected = moment / (lp.spring_stiffness * lp.spring_lever_arm)
        e = stance.get(f"{leg}.spring.extension")
        assert e > 0.0
        assert e == pytest.approx(expected, rel=0.03)


def test_pose_stays_level(stance):
    assert abs(stance.get("body.roll")) < 2e-3
    assert abs(stance.get("body.pitch")) < 2e-3
    assert math.isfinite(stance.get("body.yaw"))
