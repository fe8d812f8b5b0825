"""Semi-elliptic toe planner (paper eq. 4): shape, timing, sense of travel, conventions."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from controller import LaelapsController
from controller.parameters import LEGS, PAPER_TOE_NUMBER, ControllerParameters
from controller.trajectory import in_swing, toe_target, toe_targets

P = ControllerParameters()
T_CYCLE = 2.0 * math.pi / P.omega


def cycle(sense: float = 1.0, phase: float = 0.0, n: int = 4001):
    t = np.linspace(0.0, T_CYCLE, n)
    x, y = toe_targets(t, 0.01, -0.52, phase, P.a, P.b, P.omega, sense)
    return t, x, y


def test_defaults_are_the_reference_implementations() -> None:
    assert (P.a, P.b, P.omega) == (0.03, 0.06, 30.0)
    assert P.sense == 1.0


def test_shape_spans_the_semi_axes_and_never_rises_above_the_ellipse() -> None:
    _, x, y = cycle()
    assert x.max() - x.min() == pytest.approx(2 * P.a, abs=1e-9)
    assert x.max() == pytest.approx(0.01 + P.a, abs=1e-9)
    assert y.min() == pytest.approx(-0.52, abs=1e-15)
    assert y.max() == pytest.approx(-0.52 + P.b, abs=1e-9)
    # every point lies on the upper half of the ellipse or on its chord y = yc
    on_ellipse = ((x - 0.01) / P.a) ** 2 + ((y + 0.52) / P.b) ** 2
    swing = y > -0.52
    np.testing.assert_allclose(on_ellipse[swing], 1.0, atol=1e-12)


def test_default_sense_sweeps_the_stance_toe_backward() -> None:
    t, x, y = cycle(sense=1.0)
    stance = (y == -0.52)[1:] & (y == -0.52)[:-1]
    dx = np.diff(x)[stance]
    assert np.all(dx < 0.0)  # toe moves toward -x relative to the hip: body goes +x
    swing = (y > -0.52)[1:]
    assert np.all(np.diff(x)[swing] > 0.0)  # swing brings the toe forward
    # mean stance speed 2 a / (pi / omega) = 1.146 m/s, the stride speed of the trot
    mean_speed = (x[stance.nonzero()[0][0]] - x[stance.nonzero()[0][-1] + 1]) / (T_CYCLE / 2)
    assert mean_speed == pytest.approx(2 * P.a * P.omega / math.pi, rel=2e-3)


def test_sense_minus_one_is_eq_4_as_printed() -> None:
    t, x, y = cycle(sense=-1.0)
    psi = P.omega * t
    np.testing.assert_allclose(x, 0.01 + P.a * np.cos(psi), atol=1e-15)
    expected_y = np.where(-0.52 + P.b * np.sin(psi) > -0.52, -0.52 + P.b * np.sin(psi), -0.52)
    np.testing.assert_allclose(y, expected_y, atol=1e-15)
    stance = (y == -0.52)[1:] & (y == -0.52)[:-1]
    assert np.all(np.diff(x)[stance] > 0.0)  # printed eq. 4 walks backward


def test_swing_half_and_period() -> None:
    t, _, y = cycle()
    frac = np.mean(y[:-1] > -0.52)
    assert frac == pytest.approx(0.5, abs=1e-3)
    x0, y0 = toe_target(0.123, 0.0, -0.5, 0.4, P.a, P.b, P.omega, 1.0)
    x1, y1 = toe_target(0.123 + T_CYCLE, 0.0, -0.5, 0.4, P.a, P.b, P.omega, 1.0)
    assert (x1, y1) == pytest.approx((x0, y0), abs=1e-12)


def test_trot_phases_follow_the_paper_numbering() -> None:
    phases = {leg: P.phase(leg) for leg in LEGS}
    assert PAPER_TOE_NUMBER == {"RH": 1, "RF": 2, "LF": 3, "LH": 4}
    assert phases["RH"] == phases["LF"] == 0.0  # toes 1 and 3
    assert phases["RF"] == phases["LH"] == math.pi  # toes 2 and 4
    t = np.linspace(0.001, 1.0, 997)
    pair_a = in_swing(t, phases["RH"], P.omega)
    pair_b = in_swing(t, phases["RF"], P.omega)
    not_boundary = np.abs(np.sin(P.omega * t)) > 1e-9
    assert np.all((pair_a ^ pair_b)[not_boundary])  # exactly one diagonal pair swings


@settings(derandomize=True, max_examples=200, deadline=None)
@given(t=st.floats(0.0, 100.0), xc=st.floats(-0.1, 0.1), yc=st.floats(-0.55, -0.5),
       phase=st.floats(-7.0, 7.0), sense=st.sampled_from([1.0, -1.0]))
def test_scalar_and_vectorised_planners_agree(t, xc, yc, phase, sense) -> None:
    x, y = toe_target(t, xc, yc, phase, P.a, P.b, P.omega, sense)
    xv, yv = toe_targets(t, xc, yc, phase, P.a, P.b, P.omega, sense)
    assert x == pytest.approx(float(xv), abs=1e-15)
    assert y == pytest.approx(float(yv), abs=1e-15)
    assert y >= yc


def test_both_semi_axis_conventions_are_available() -> None:
    paper = LaelapsController(convention="paper")
    ref = LaelapsController()
    assert (paper.get("trajectory.a"), paper.get("trajectory.b")) == (0.06, 0.03)
    assert (ref.get("trajectory.a"), ref.get("trajectory.b")) == (0.03, 0.06)
    assert LaelapsController(convention="reference", a=0.04).get("trajectory.a") == 0.04
    with pytest.raises(ValueError, match="convention 'gazebo' is unknown"):
        LaelapsController(convention="gazebo")
