"""Checks of the plants' physical options, shared by the Exudyn and the minimal plants."""

from __future__ import annotations

import math
from dataclasses import replace

from cosim.errors import ConfigurationError

from .laelaps import ContactParameters, LaelapsParameters


def contact_options(contact: ContactParameters, friction: float | None,
                    stiffness: float | None, damping: float | None, zone: float | None
                    ) -> tuple[float, float, float, float]:
    """Friction, contact stiffness (N/m), damping (N.s/m) and friction zone (m/s): the
    given values, else the defaults of ``contact``."""
    return (contact.friction if friction is None else float(friction),
            contact.stiffness if stiffness is None else float(stiffness),
            contact.damping if damping is None else float(damping),
            contact.friction_zone if zone is None else float(zone))


def check_options(nonnegative: dict[str, float], positive: dict[str, float]) -> None:
    """Refuse, with a one-line ConfigurationError, a value that is not finite, or negative
    (``nonnegative``) or not above zero (``positive``)."""
    for label, value in nonnegative.items():
        if not (math.isfinite(value) and value >= 0.0):
            raise ConfigurationError(f"{label} must be a finite number >= 0, got {value}")
    for label, value in positive.items():
        if not (math.isfinite(value) and value > 0.0):
            raise ConfigurationError(f"{label} must be a finite number > 0, got {value}")


def robot_options(contact: ContactParameters, friction: float | None, stiffness: float | None,
                  damping: float | None, zone: float | None, *, spring_damping: float,
                  spring_preload: float, stop_stiffness: float, start_height: float,
                  gravity: float, **positive: float) -> tuple[float, float, float, float]:
    """The contact options of a whole-robot plant (:func:`contact_options`), after checking
    them and the options every such plant shares; ``positive`` adds plant-specific values
    that must be above zero (for example ``internal_step``, s).

    Spring damping (N.s/m), preload (N) and start height (m) must be >= 0; the stop
    stiffness (N.m/rad) and gravity (m/s^2) > 0. Raises a one-line ConfigurationError.
    """
    values = contact_options(contact, friction, stiffness, damping, zone)
    friction, stiffness, damping, zone = values
    check_options({"friction": friction, "contact_damping": damping,
                   "spring_damping": spring_damping, "spring_preload": spring_preload,
                   "start_height": start_height},
                  {"contact_stiffness": stiffness, "friction_zone": zone,
                   "stop_stiffness": stop_stiffness, "gravity": gravity, **positive})
    return values


def with_torque_limits(params: LaelapsParameters, hip: float | None, knee: float | None
                       ) -> LaelapsParameters:
    """``params`` with the hip and knee motors' torque saturation (N.m) replaced where given.

    Raises a one-line ConfigurationError for a limit that is not a finite number > 0.
    """
    if hip is None and knee is None:
        return params
    limits = {"hip_torque_limit": params.actuator.hip_torque_limit if hip is None
              else float(hip),
              "knee_torque_limit": params.actuator.knee_torque_limit if knee is None
              else float(knee)}
    check_options({}, limits)
    return replace(params, actuator=replace(params.actuator, **limits))
