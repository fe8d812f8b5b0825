"""The one-leg rig: a drop onto the ground, then the leg carries the slider."""

from __future__ import annotations

import pytest

from cosim import ConfigurationError
from plant import LegRig
from plant.laelaps import GRAVITY, LaelapsParameters, leg_forward_kinematics

from .helpers import run_pd, started


@pytest.fixture(scope="module")
def landed():
    rig = started(LegRig(leg="RH", carried_mass=10.0, start_height=0.05))
    rows = run_pd(rig, 0.5, record=lambda r: (r.get("slider.z"), r.momentum()[2],
                                              r.get("RH.toe.contact_force")))
    return rig, [row[0] for row in rows], rows


def test_rig_names_follow_the_leg(landed):
    rig = landed[0]
    md = rig.model_description
    assert md.names("input") == ["RH.hip.torque", "RH.knee.torque"]
    assert "RH.toe.contact_force" in md.names("output")
    assert "slider.z" in md.names("output")


def test_the_slider_falls_then_lands(landed):
    _, heights, _ = landed
    assert min(heights) < heights[0] - 0.05


def test_contact_impulse_balances_weight_and_momentum(landed):
    """From the landing on: sum (N - W) dt = change of the vertical momentum.

    The rig hops once after the 5 cm drop and settles within about 0.4 s.
    """
    rig, _, rows = landed
    leg_mass = LaelapsParameters().leg_mass
    weight = (10.0 + leg_mass) * GRAVITY
    window = rows[-400:]
    impulse = sum(n - weight for _, _, n in window) * 1e-3
    momentum = window[-1][1] - rows[-401][1]
    assert abs(impulse) > 1.0  # the landing really happened in the window
    assert impulse == pytest.approx(momentum, abs=0.03 * abs(impulse))
    mean = sum(n for _, _, n in rows[-50:]) / 50
    assert mean == pytest.approx(weight, rel=0.01)


def test_slider_height_matches_the_leg_kinematics(landed):
    rig = landed[0]
    lp = rig.params.leg
    _, y = leg_forward_kinematics(rig.get("RH.hip.angle"), rig.get("RH.knee.angle"), lp)
    expected = lp.toe_radius - rig.get("RH.toe.contact_force") / rig.contact_stiffness - y
    assert rig.get("slider.z") == pytest.approx(expected, abs=5e-4)


def test_bad_rig_options_are_refused():
    with pytest.raises(ConfigurationError, match="leg"):
        LegRig(leg="XX")
    with pytest.raises(ConfigurationError, match="carried_mass"):
        LegRig(carried_mass=0.0)
