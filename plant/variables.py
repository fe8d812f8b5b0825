"""The variable tables of the Laelaps II plants: names, causality, units, descriptions.

One definition of the plants' contract (docs/plant.md), shared by the Exudyn plants
(:mod:`plant.quadruped`, :mod:`plant.rig`) and the minimal-coordinate plant
(:mod:`plant.minimal`). Imports :mod:`cosim` and numpy only, never Exudyn.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from cosim.component import real
from cosim.errors import ConfigurationError
from cosim.variables import Variable


def leg_variables(legs: Sequence[str]) -> list[Variable]:
    """Per-leg variables (contract names and units), in declaration order.

    Parameters
    ----------
    legs : sequence of str
        Leg names, e.g. ``plant.laelaps.LEGS``.

    Returns
    -------
    list of Variable
        The motor torque inputs (N.m) of every leg, then per leg the motor angles (rad)
        and speeds (rad/s), the toe position in the leg plane (m), the toe's normal
        contact force (N) and the tendon spring's extension (m).
    """
    v = []
    for leg in legs:
        for joint in ("hip", "knee"):
            v.append(real(f"{leg}.{joint}.torque", "input", 0.0, "N.m",
                          f"{leg} {joint} motor torque command (positive drives the angle +)"))
    for leg in legs:
        for joint in ("hip", "knee"):
            v.append(real(f"{leg}.{joint}.angle", "output", 0.0, "rad",
                          f"{leg} {joint} motor angle (controller IK convention)"))
            v.append(real(f"{leg}.{joint}.velocity", "output", 0.0, "rad/s",
                          f"{leg} {joint} motor speed"))
        v.append(real(f"{leg}.toe.x", "output", 0.0, "m", f"{leg} toe x in the leg plane"))
        v.append(real(f"{leg}.toe.y", "output", 0.0, "m", f"{leg} toe y in the leg plane"))
        v.append(real(f"{leg}.toe.contact_force", "output", 0.0, "N",
                      f"{leg} normal contact force on the toe"))
        v.append(real(f"{leg}.spring.extension", "output", 0.0, "m",
                      f"{leg} tendon spring extension"))
    return v


def local_variables(legs: Sequence[str]) -> list[Variable]:
    """Per-leg diagnostics (local causality): applied torques (N.m) and ankle angle (rad).

    Parameters
    ----------
    legs : sequence of str
        Leg names.
    """
    v = []
    for leg in legs:
        for joint in ("hip", "knee"):
            v.append(real(f"{leg}.{joint}.torque_applied", "local", 0.0, "N.m",
                          f"{leg} {joint} torque after saturation and the speed limit"))
        v.append(real(f"{leg}.ankle.angle", "local", 0.0, "rad",
                      f"{leg} foot rotation from rest about the ankle (toe forward +)"))
    return v


def tunable_variables(hip: float, knee: float, friction: float) -> list[Variable]:
    """The plants' tunable parameters, starting at the given values.

    Set in step mode (a per-episode randomisation), they act from the next step.

    Parameters
    ----------
    hip, knee : float
        Start values of the hip and knee motors' torque saturation, N.m.
    friction : float
        Start value of the toes' Coulomb friction coefficient (dimensionless).
    """
    return [real("hip_torque_limit", "parameter", hip, "N.m",
                 "hip motors' torque saturation", variability="tunable"),
            real("knee_torque_limit", "parameter", knee, "N.m",
                 "knee motors' torque saturation", variability="tunable"),
            real("friction", "parameter", friction, "",
                 "toes' Coulomb friction coefficient", variability="tunable")]


def ramp_variable(angle_deg: float) -> Variable:
    """The single ramp's slope as a tunable parameter, starting at ``angle_deg`` (deg,
    positive up; the plant option ``ramp_angle_deg``).

    A change rebuilds the ground from the same start platform: meant between episodes
    (a per-episode draw, undone by a restore), when the robot stands on the platform.
    """
    return real("ramp_angle_deg", "parameter", angle_deg, "deg",
                "slope of the ramp, positive up (a change rebuilds the ground)",
                variability="tunable")


def checked_tunables(values: np.ndarray, ref: dict[str, int]) -> tuple[np.ndarray, float]:
    """The tunable parameters held in ``values``, checked.

    Parameters
    ----------
    values : ndarray
        A component's variable values.
    ref : dict of str to int
        Its value references by name.

    Returns
    -------
    limits : ndarray
        The (hip, knee) torque limits, N.m.
    friction : float
        The friction coefficient.

    Raises
    ------
    ConfigurationError
        A limit that is not finite > 0, or a friction that is not finite >= 0.
    """
    limits = values[[ref["hip_torque_limit"], ref["knee_torque_limit"]]]
    for name, value in zip(("hip_torque_limit", "knee_torque_limit"), limits, strict=True):
        if not (math.isfinite(value) and value > 0):
            raise ConfigurationError(f"{name} must be a finite number > 0 N.m, got {value!r}")
    mu = float(values[ref["friction"]])
    if not (math.isfinite(mu) and mu >= 0):
        raise ConfigurationError(f"friction must be a finite number >= 0, got {mu!r}")
    return limits, mu


PAYLOAD_NAMES = ("payload_mass", "payload_x", "payload_y", "payload_z")
"""The payload's tunable parameters: mass (kg) and position (m, trunk frame, from the
trunk's centre of mass)."""


def payload_variables(mass: float, position: Sequence[float]) -> list[Variable]:
    """The tunable parameters of a point mass fixed to the trunk, starting at the given
    values.

    Parameters
    ----------
    mass : float
        Start value of ``payload_mass``, kg.
    position : sequence of 3 float
        Start values of ``payload_x``, ``payload_y``, ``payload_z``, m: the point in the
        trunk frame (x forward, y left, z up) from the trunk's centre of mass.
    """
    out = [real("payload_mass", "parameter", float(mass), "kg",
                "point mass fixed to the trunk", variability="tunable")]
    for axis, value in zip("xyz", position, strict=True):
        out.append(real(f"payload_{axis}", "parameter", float(value), "m",
                        f"payload position {axis}, trunk frame, from the trunk's centre of mass",
                        variability="tunable"))
    return out


def checked_payload(values: np.ndarray, ref: dict[str, int]) -> tuple[float, np.ndarray]:
    """The payload parameters held in ``values``, checked.

    Parameters
    ----------
    values : ndarray
        A component's variable values.
    ref : dict of str to int
        Its value references by name.

    Returns
    -------
    mass : float
        kg.
    position : ndarray
        m, trunk frame, from the trunk's centre of mass.

    Raises
    ------
    ConfigurationError
        A mass that is not finite >= 0, or a coordinate that is not finite.
    """
    mass, *position = (float(values[ref[n]]) for n in PAYLOAD_NAMES)
    if not (math.isfinite(mass) and mass >= 0):
        raise ConfigurationError(f"payload_mass must be a finite number >= 0 kg, got {mass!r}")
    for axis, value in zip("xyz", position, strict=True):
        if not math.isfinite(value):
            raise ConfigurationError(f"payload_{axis} must be a finite number (m), got {value!r}")
    return mass, np.array(position)


def body_variables() -> list[Variable]:
    """The trunk's outputs (contract names and units): CoM position (m), attitude (rad,
    z-y-x), angular velocity in the body frame (rad/s) and CoM velocity (m/s)."""
    v = []
    for name, unit, what in (("x", "m", "CoM x, world"), ("y", "m", "CoM y, world"),
                             ("z", "m", "CoM z, world"), ("roll", "rad", "roll (z-y-x)"),
                             ("pitch", "rad", "pitch (z-y-x)"), ("yaw", "rad", "yaw (z-y-x)"),
                             ("wx", "rad/s", "angular velocity x, body frame"),
                             ("wy", "rad/s", "angular velocity y, body frame"),
                             ("wz", "rad/s", "angular velocity z, body frame"),
                             ("vx", "m/s", "CoM velocity x, world"),
                             ("vy", "m/s", "CoM velocity y, world"),
                             ("vz", "m/s", "CoM velocity z, world")):
        v.append(real(f"body.{name}", "output", 0.0, unit, f"body {what}"))
    return v
