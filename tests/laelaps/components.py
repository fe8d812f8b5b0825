"""Small real components for the CLI tests: a body moving at constant velocity, a torque source.

Their trajectories are exact functions of time, so a result folder's summary can be
checked against numbers computed by hand.
"""

from __future__ import annotations

import math

from cosim import Component, StepFailed, real

BODY = ("body.x", "body.y", "body.z", "body.roll", "body.pitch", "body.yaw")


class Walker(Component):
    """A body moving at constant velocity (vx, vy, vz) m/s, rolling as roll_amp sin(2 pi t).

    Parameters
    ----------
    ramp_angle_deg : float, optional
        Kept as an attribute, as a robot plant on a ramp would.
    fail_at : float, optional
        A step starting at or after this time (s) raises StepFailed.
    """

    def __init__(self, ramp_angle_deg: float | None = None, fail_at: float | None = None
                 ) -> None:
        super().__init__(
            [real("vx", "parameter", 0.0, "m/s"), real("vy", "parameter", 0.0, "m/s"),
             real("vz", "parameter", 0.0, "m/s"), real("roll_amp", "parameter", 0.0, "rad"),
             real("LF.hip.torque", "input", 0.0, "N.m")]
            + [real(n, "output", 0.0, "rad" if n[5:] in ("roll", "pitch", "yaw") else "m")
               for n in BODY]
        )
        if ramp_angle_deg is not None:
            self.ramp_angle_deg = float(ramp_angle_deg)
        self.fail_at = fail_at

    def _on_do_step(self, t: float, h: float) -> None:
        if self.fail_at is not None and t >= self.fail_at - 1e-12:
            raise StepFailed(self.instance_name, t, "the body fell over")
        v = self._values
        s = t + h
        v[5], v[6], v[7] = v[0] * s, v[1] * s, v[2] * s
        v[8] = v[3] * math.sin(2.0 * math.pi * s)


class Driver(Component):
    """``LF.hip.torque`` = amplitude sin(2 pi t) N.m, an output without feedthrough."""

    def __init__(self) -> None:
        super().__init__([real("amplitude", "parameter", 1.0, "N.m"),
                          real("LF.hip.torque", "output", 0.0, "N.m")])

    def _on_do_step(self, t: float, h: float) -> None:
        self._values[1] = self._values[0] * math.sin(2.0 * math.pi * (t + h))


class RampWalker(Walker):
    """A Walker taking terrain options the way the robot's plant does (flat by default)."""

    def __init__(self, terrain: str = "flat", ramp_angle_deg: float = 10.0,
                 ramp_angles_deg: list[float] | None = None) -> None:
        super().__init__()
        self.terrain = terrain

