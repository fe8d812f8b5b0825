"""Leg conventions and laws that need no Exudyn, shared by both kinds of plant.

The link frame's orientation in the base frame, a rotation about z, the tendon's
potential energy and the geometry of a start-pose offset: used by the Exudyn leg
(:mod:`plant.leg`, :mod:`plant.quadruped`) and by the minimal-coordinate plant
(:mod:`plant.minimal`), which must import without Exudyn.
"""

from __future__ import annotations

import math

import numpy as np

from cosim.errors import ConfigurationError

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


def turned_attitude(rotation: np.ndarray, roll: float, pitch: float, yaw: float) -> np.ndarray:
    """A body-to-world rotation with roll, pitch (body axes) and yaw (world z) added, rad.

    ``Rz(yaw) R Ry(pitch) Rx(roll)``: for a start rotation without roll and yaw (level, or
    parallel to a slope), its z-y-x angles are exactly those of ``R`` plus the three.

    Parameters
    ----------
    rotation : ndarray
        3x3 body-to-world rotation ``R``.
    roll, pitch, yaw : float
        The offsets, rad.
    """
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    return rot_z(yaw) @ rotation @ ry @ rx


def check_pose_offset(height: float, roll: float, pitch: float, yaw: float,
                      speed: float) -> None:
    """Refuse, with a one-line ConfigurationError, a start-pose offset a plant cannot take.

    Parameters
    ----------
    height : float
        Height of the lowest toe above the terrain, m; finite >= 0.
    roll, pitch, yaw : float
        Attitude offsets, rad; finite, each within +-pi/2.
    speed : float
        The largest coordinate rate of the plant's state; the robot must be at rest.
    """
    if not (math.isfinite(height) and height >= 0.0):
        raise ConfigurationError(f"offset_pose: height must be a finite number >= 0 m, "
                                 f"got {height!r}")
    for name, value in (("roll", roll), ("pitch", pitch), ("yaw", yaw)):
        if not (math.isfinite(value) and abs(value) <= 0.5 * math.pi):
            raise ConfigurationError(f"offset_pose: {name} must be a finite angle within "
                                     f"+-pi/2 rad, got {value!r}")
    if speed > 1e-9:
        raise ConfigurationError("offset_pose: the robot must be at rest (at its start or "
                                 f"right after a restore of it); its state moves at {speed:g}")


def touchdown_shift(toes: np.ndarray, terrain, radius: float, height: float) -> float:
    """Vertical shift, m, that leaves the lowest toe sphere ``height`` above the terrain.

    Parameters
    ----------
    toes : ndarray
        (n, 3) toe sphere centres, world, m.
    terrain : plant.terrain.Terrain
        The ground (its ``signed_distance`` and ``normal``).
    radius : float
        Toe sphere radius, m.
    height : float
        Clearance of the lowest toe, m (0: touching).
    """
    shifts = [(radius - terrain.signed_distance(p)) / terrain.normal(float(p[0]))[2]
              for p in toes]
    return max(shifts) + height
