"""Discrete PID: difference equations, no derivative kick, clamping anti-windup, limits."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from controller.parameters import ControllerParameters
from controller.pid import pid_step, pid_step_array

Q = ControllerParameters()
GAINS = dict(p=Q.p, i=Q.i, d=Q.d, period=Q.period, torque_limit=Q.torque_limit,
             integral_limit=Q.integral_limit)


def step(error, rate=0.0, velocity=0.0, integral=0.0, speed_limit=Q.hip_speed_limit, **kw):
    return pid_step(error, rate, velocity, integral, **(GAINS | kw), speed_limit=speed_limit)


def test_paper_gains_and_limits() -> None:
    assert (Q.p, Q.i, Q.d, Q.torque_limit, Q.period) == (700.0, 1.0, 10.0, 50.0, 1e-3)
    assert Q.hip_speed_limit == pytest.approx(5.76, abs=5e-3)
    assert Q.knee_speed_limit == pytest.approx(7.85, abs=5e-3)


def test_linear_range_is_the_difference_equation() -> None:
    u, integral = step(0.01, rate=0.3, integral=0.002)
    assert integral == pytest.approx(0.002 + Q.i * Q.period * 0.01, abs=1e-18)
    assert u == pytest.approx(Q.p * 0.01 + integral - Q.d * 0.3, abs=1e-15)


def test_integrator_accumulates_i_T_e_per_sample() -> None:
    integral = 0.0
    for _ in range(1000):
        _, integral = step(0.02, integral=integral)
    assert integral == pytest.approx(1000 * Q.i * Q.period * 0.02, rel=1e-12)


def test_no_derivative_kick_on_a_set_point_jump() -> None:
    # the derivative term sees the measurement's rate only: a jump of the reference
    # changes the torque by the proportional and integral parts and nothing else
    before, _ = step(0.0, rate=0.1)
    after, _ = step(0.02, rate=0.1)
    assert after - before == pytest.approx((Q.p + Q.i * Q.period) * 0.02, abs=1e-12)


def test_output_saturates_and_the_integrator_does_not_wind_up() -> None:
    integral = 0.0
    for _ in range(5000):  # a large error held for 5 s: the output stays at the limit
        u, integral = step(1.0, integral=integral)
        assert u == Q.torque_limit
    assert integral == 0.0  # conditional integration: nothing accumulated
    u, _ = step(-0.01, integral=integral)  # the error reverses: leaves saturation at once
    assert u == pytest.approx(-Q.p * 0.01 - Q.i * Q.period * 0.01)


def test_integral_term_is_clamped() -> None:
    u, integral = step(0.01, integral=Q.integral_limit - 1e-9, p=0.0, i=1e6)
    assert integral == Q.integral_limit
    u, integral = step(0.01, integral=0.0, integral_limit=0.0)  # the reference's i_clamp 0
    assert integral == 0.0 and u == pytest.approx(Q.p * 0.01)


def test_speed_guard_never_accelerates_a_motor_beyond_its_limit() -> None:
    w = Q.hip_speed_limit + 0.1
    assert step(0.05, velocity=w)[0] == 0.0          # would accelerate: no torque
    assert step(-0.05, velocity=w)[0] < 0.0          # braking is allowed
    assert step(-0.05, velocity=-w)[0] == 0.0
    assert step(0.05, velocity=-w)[0] > 0.0
    assert step(0.05, velocity=Q.hip_speed_limit - 0.1)[0] > 0.0  # below the limit: as usual


finite = st.floats(-1e3, 1e3)


@settings(derandomize=True, max_examples=200, deadline=None)
@given(e=finite, r=finite, w=finite, integral=st.floats(-50.0, 50.0))
def test_torque_is_always_within_the_limit(e, r, w, integral) -> None:
    u, new_integral = step(e, rate=r, velocity=w, integral=integral)
    assert abs(u) <= Q.torque_limit
    assert abs(new_integral) <= Q.integral_limit
    if abs(w) > Q.hip_speed_limit:
        assert u * w <= 0.0


@settings(derandomize=True, max_examples=200, deadline=None)
@given(st.lists(st.tuples(finite, finite, finite, st.floats(-50.0, 50.0)), min_size=1,
                max_size=8))
def test_vectorised_pid_equals_the_scalar_pid(rows) -> None:
    e, r, w, integral = (np.array(c) for c in zip(*rows, strict=True))
    limits = np.full(len(rows), Q.knee_speed_limit)
    u, new_i = pid_step_array(e, r, w, integral, **GAINS, speed_limit=limits)
    for k, row in enumerate(rows):
        us, i_s = pid_step(*row, **GAINS, speed_limit=Q.knee_speed_limit)
        assert u[k] == pytest.approx(us, abs=1e-12)
        assert new_i[k] == pytest.approx(i_s, abs=1e-12)
