"""Checks of the plants' physical options, shared by the Exudyn and the minimal plants."""

from __future__ import annotations

import math

from cosim.errors import ConfigurationError

from .laelaps import ContactParameters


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
