"""Semi-elliptic toe trajectory (paper eq. 4), in the leg-plane frame.

With the phase ``psi = omega * t + phi`` and the sense of travel ``sigma`` (+1 or -1)::

    x_toe = x_c - sigma * a * cos(psi)
    y_toe = y_c + b * max(sin(psi), 0)

The toe is in swing while ``sin(psi) > 0`` (``psi`` in (0, pi) modulo 2 pi) and on the
line ``y = y_c`` otherwise. ``sigma = -1`` is eq. 4 exactly as printed: with x forward
its stance toe moves forward relative to the hip, which walks the robot backward.
``sigma = +1`` (the default) mirrors x: the stance toe sweeps backward at up to
``a * omega`` and the robot walks forward, up the ramp. It is the reference code's
reversed phase ``-omega t - phi`` up to a shift of pi in phase (which, for a trot, only
swaps the diagonal pairs).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike


def toe_target(t: float, xc: float, yc: float, phase: float, a: float, b: float,
               omega: float, sense: float) -> tuple[float, float]:
    """Toe target of one leg at time ``t`` (plain floats, the controller's fast path).

    Parameters
    ----------
    t : float
        Co-simulation time, s.
    xc, yc : float
        Ellipse centre in the leg-plane frame, m.
    phase : float
        The leg's phase ``phi``, rad.
    a, b : float
        Horizontal and vertical semi-axes, m.
    omega : float
        Angular rate along the ellipse, rad/s.
    sense : float
        +1 walks forward (stance toe sweeps toward -x), -1 is eq. 4 as printed.

    Returns
    -------
    x, y : float
        Toe target, m.
    """
    psi = omega * t + phase
    s = math.sin(psi)
    return xc - sense * a * math.cos(psi), (yc + b * s) if s > 0.0 else yc


def toe_targets(t: ArrayLike, xc: ArrayLike, yc: ArrayLike, phase: ArrayLike, a: float,
                b: float, omega: float, sense: float) -> tuple[np.ndarray, np.ndarray]:
    """Vectorised :func:`toe_target`: arrays broadcast against each other.

    Parameters and returns are as for :func:`toe_target`, as numpy arrays (m, s, rad).
    """
    psi = omega * np.asarray(t, dtype=float) + np.asarray(phase, dtype=float)
    x = np.asarray(xc, dtype=float) - sense * a * np.cos(psi)
    y = np.asarray(yc, dtype=float) + b * np.maximum(np.sin(psi), 0.0)
    return x, y


def in_swing(t: ArrayLike, phase: ArrayLike, omega: float) -> np.ndarray:
    """True where the toe is in its swing (above ``y_c``), i.e. ``sin(psi) > 0``."""
    psi = omega * np.asarray(t, dtype=float) + np.asarray(phase, dtype=float)
    return np.sin(psi) > 0.0
