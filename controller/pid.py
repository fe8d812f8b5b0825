"""Discrete PID of one motor: derivative on the measurement, clamped integrator, limits.

Difference equations at sample ``k`` (period ``T``), reference ``r_k``, measured angle
``y_k``, measured velocity ``w_k``::

    e_k   = r_k - y_k
    q_k   = w_k                           (derivative from the velocity input), or
    q_k   = (y_k - y_{k-1}) / T           (backward difference; y_{-1} = y_0), or
    q_k   = -(e_k - e_{k-1}) / T          (the error's backward difference; e_{-1} = e_0)
    I'    = clip(I_{k-1} + i T e_k, -I_max, I_max)
    v_k   = p e_k + I' - d q_k
    u_k   = G(clip(v_k, -tau_max, tau_max), w_k)

With the first two the derivative acts on the measurement, so a jump of ``r`` gives no
derivative kick; on the error (the reference's ros_control PID), a moving ``r`` adds
``d dr/dt``: a velocity feed-forward, and a kick of ``d (r_k - r_{k-1}) / T`` on a jump.
The speed guard ``G`` drops a torque that would accelerate a motor already beyond its
speed limit: ``G(u, w) = 0`` if ``|w| > w_max`` and ``u w > 0``, else ``u``.
Anti-windup by clamping (conditional integration): when the limits cut the output in
the direction the error pushes, ``(v_k - u_k) e_k > 0``, the integration of this sample
is discarded, ``I_k = I_{k-1}``, and ``u_k`` is recomputed with ``I_{k-1}``; otherwise
``I_k = I'``.

In the linear range (no limit active) this is ``U = (p + i T z / (z - 1)) E - d Q``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike


def pid_step(error: float, rate: float, velocity: float, integral: float, p: float, i: float,
             d: float, period: float, torque_limit: float, integral_limit: float,
             speed_limit: float) -> tuple[float, float]:
    """One sample of the PID on plain floats.

    Parameters
    ----------
    error : float
        Reference minus measured angle, rad.
    rate : float
        Rate of the measured angle the derivative term acts on, rad/s.
    velocity : float
        Measured motor velocity for the speed guard, rad/s.
    integral : float
        Integral term ``I_{k-1}``, N.m.
    p, i, d : float
        Gains, N.m/rad, N.m/(rad.s), N.m.s/rad.
    period : float
        Sample period ``T``, s.
    torque_limit, integral_limit : float
        Output and integral clamps, N.m.
    speed_limit : float
        Speed guard threshold, rad/s.

    Returns
    -------
    torque : float
        Motor torque ``u_k``, N.m.
    integral : float
        Integral term ``I_k``, N.m.
    """
    trial = integral + i * period * error
    if trial > integral_limit:
        trial = integral_limit
    elif trial < -integral_limit:
        trial = -integral_limit
    pd = p * error - d * rate
    v = pd + trial
    u = _limit(v, velocity, torque_limit, speed_limit)
    if (v - u) * error > 0.0:
        return _limit(pd + integral, velocity, torque_limit, speed_limit), integral
    return u, trial


def _limit(v: float, velocity: float, torque_limit: float, speed_limit: float) -> float:
    u = torque_limit if v > torque_limit else (-torque_limit if v < -torque_limit else v)
    if (velocity > speed_limit and u > 0.0) or (velocity < -speed_limit and u < 0.0):
        return 0.0
    return u


def pid_step_array(error: ArrayLike, rate: ArrayLike, velocity: ArrayLike,
                   integral: ArrayLike, p: float, i: float, d: float, period: float,
                   torque_limit: float, integral_limit: float, speed_limit: ArrayLike
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Vectorised :func:`pid_step` over many motors (same equations, numpy arrays)."""
    error = np.asarray(error, dtype=float)
    rate = np.asarray(rate, dtype=float)
    velocity = np.asarray(velocity, dtype=float)
    integral = np.asarray(integral, dtype=float)
    speed_limit = np.asarray(speed_limit, dtype=float)
    trial = np.clip(integral + i * period * error, -integral_limit, integral_limit)
    pd = p * error - d * rate
    v = pd + trial
    u = _limit_array(v, velocity, torque_limit, speed_limit)
    cut = (v - u) * error > 0.0
    u_held = _limit_array(pd + integral, velocity, torque_limit, speed_limit)
    return np.where(cut, u_held, u), np.where(cut, integral, trial)


def _limit_array(v: np.ndarray, velocity: np.ndarray, torque_limit: float,
                 speed_limit: np.ndarray) -> np.ndarray:
    u = np.clip(v, -torque_limit, torque_limit)
    guard = ((velocity > speed_limit) & (u > 0.0)) | ((velocity < -speed_limit) & (u < 0.0))
    return np.where(guard, 0.0, u)
