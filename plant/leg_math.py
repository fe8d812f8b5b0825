"""Leg conventions and laws that need no Exudyn, shared by both kinds of plant.

The link frame's orientation in the base frame, a rotation about z, and the tendon's
potential energy: used by the Exudyn leg (:mod:`plant.leg`, :mod:`plant.quadruped`) and
by the minimal-coordinate plant (:mod:`plant.minimal`), which must import without Exudyn.
"""

from __future__ import annotations

import math

import numpy as np

from .laelaps import LegParameters

#: Link frame at zero angle, in the base frame: link x -> base x, link y -> base z,
#: link z -> base -y (the lateral axis, pointing right).
LINK_TO_BASE = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


def rot_z(angle: float) -> np.ndarray:
    """Rotation matrix about z by ``angle`` (rad)."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def tendon_energy(extension: float, params: LegParameters, preload: float,
                  stop_stiffness: float) -> float:
    """Potential energy of the tendon law at an extension, preload and stops included.

    The law is that of :func:`plant.leg.tendon_force`: the stop (``stop_stiffness``)
    below zero extension, the spring with its preload up to the stroke, the stop again
    beyond it.

    Parameters
    ----------
    extension : float
        Length minus free length, m.
    params : LegParameters
        The leg's spring stiffness (N/m) and stroke (m).
    preload : float
        Spring preload, N.
    stop_stiffness : float
        Stiffness of the stops, N/m.

    Returns
    -------
    float
        Energy, J (zero at zero extension).
    """
    e = extension
    if e < 0.0:
        return preload * e + 0.5 * stop_stiffness * e * e
    energy = preload * e + 0.5 * params.spring_stiffness * e * e
    if e > params.spring_stroke:
        energy += 0.5 * stop_stiffness * (e - params.spring_stroke) ** 2
    return energy
