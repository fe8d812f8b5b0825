"""Every constant of the Laelaps II low-level controller, defined once.

Defaults are the paper's (Table I, eq. 4-8) and, where the paper gives none, the
reference implementation's (https://github.com/mastns/Laelaps2_DDPG). Each field is also a
cosim parameter variable of :class:`controller.LaelapsController`; the mapping from
field to variable name is :data:`PARAMETER_VARIABLES`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Any

from cosim import ConfigurationError

LEGS: tuple[str, ...] = ("LF", "RF", "LH", "RH")
"""Leg names, in the order the controller's variables are declared."""

JOINTS: tuple[str, ...] = ("hip", "knee")
"""The two motors of a leg."""

PAPER_TOE_NUMBER: dict[str, int] = {"RH": 1, "RF": 2, "LF": 3, "LH": 4}
"""The paper numbers the toes 1..4 = RH, RF, LF, LH (diagonal pairs 1+3 and 2+4)."""

SEMI_AXES: dict[str, tuple[float, float]] = {
    "paper": (0.06, 0.03),
    "reference": (0.03, 0.06),
}
"""Ellipse semi-axes (horizontal a, vertical b), m: the paper's and the reference code's."""

DERIVATIVE_SOURCES: tuple[str, ...] = ("velocity", "difference", "error")
"""Where the PID's derivative term takes its rate from: the measured velocity, the
measured angle's backward difference, or the error's backward difference (ros_control's
``effort_controllers/JointPositionController`` given position commands only, as the
reference implementation drives its joints)."""


@dataclass(frozen=True)
class ControllerParameters:
    """Constants of the toe planner, the leg kinematics and the joint PIDs.

    Parameters
    ----------
    a, b : float
        Horizontal and vertical semi-axes of the toe ellipse, m. Default: the reference
        implementation's 0.03, 0.06 (the trot the shipped policies learned on); the
        paper's printed values are 0.06, 0.03 (``convention="paper"``).
    omega : float
        Angular rate of the toe along the ellipse, rad/s (paper: 30).
    sense : float
        +1 sweeps the stance toe backward (the robot walks forward, +x); -1 is eq. 4 as
        printed, which walks the robot backward.
    phase_LF, phase_RF, phase_LH, phase_RH : float
        Phase of each leg's ellipse, rad. Paper: toes 1 and 3 (RH, LF) 0, toes 2 and 4
        (RF, LH) pi.
    l1, l2 : float
        Virtual femur (hip -> knee) and virtual tibia (knee -> toe) lengths, m.
    workspace_margin : float
        The reachable annulus is ``|l1 - l2| + margin <= r <= l1 + l2 - margin``, m; the
        margin keeps the commanded leg off its straight and folded singularities.
    hip_angle_min, hip_angle_max, knee_angle_min, knee_angle_max : float
        Motor-angle range a command is clamped to, rad (reference joint range +-1.25).
    p : float
        Proportional gain, N.m/rad (reference 700).
    i : float
        Integral gain, N.m/(rad.s) (reference 1).
    d : float
        Derivative gain, N.m.s/rad (reference 10).
    torque_limit : float
        Output saturation, N.m (Table I: 50).
    integral_limit : float
        Clamp of the integral term, N.m. The reference's ros_control PID had no clamp
        set, which keeps its integral at 0; 0 here reproduces that.
    hip_speed_limit, knee_speed_limit : float
        Motor speed above which no torque accelerating the motor further is given,
        rad/s (Table I: 55 rpm = 5.76, 75 rpm = 7.85).
    period : float
        Control period, s (1 kHz); ``do_step`` must be called with this step size.
    derivative : {"velocity", "difference", "error"}
        Derivative term from the measured velocity input (the printed equations), from
        the backward difference of the measured angle, or from the backward difference
        of the error (set-point minus angle, as the reference's ros_control position
        controllers: the set-point's own rate then acts as a velocity feed-forward; the
        default). Constructor option only (not a variable).
    hip_start, knee_start : float
        Motor angles held as the last valid command before the first valid IK
        solution, and start values of the measured-angle inputs, rad (the reference's
        reset pose; toe at about (0, -0.58)).
    xc_start, yc_start : float
        Start values of the ellipse-centre inputs, m: the centre a zero action of the
        agent gives (middle of xc in [-0.1, 0.1], yc in [-0.55, -0.50]).
    centre_rate_limit : float
        Fastest the ellipse centre the planner uses may move toward its input, m/s per
        coordinate. 0 (default, the paper's planner): a new centre takes effect at once,
        so an agent action steps every toe target by up to 0.2 m. At 0.5 m/s a full
        change of xc takes 0.4 s, two gait cycles.
    """

    a: float = SEMI_AXES["reference"][0]
    b: float = SEMI_AXES["reference"][1]
    omega: float = 30.0
    sense: float = 1.0
    phase_LF: float = 0.0
    phase_RF: float = math.pi
    phase_LH: float = math.pi
    phase_RH: float = 0.0
    l1: float = 0.25
    l2: float = 0.35
    workspace_margin: float = 0.005
    hip_angle_min: float = -1.25
    hip_angle_max: float = 1.25
    knee_angle_min: float = -1.25
    knee_angle_max: float = 1.25
    p: float = 700.0
    i: float = 1.0
    d: float = 10.0
    torque_limit: float = 50.0
    integral_limit: float = 50.0
    hip_speed_limit: float = 55.0 * 2.0 * math.pi / 60.0
    knee_speed_limit: float = 75.0 * 2.0 * math.pi / 60.0
    period: float = 1e-3
    derivative: str = "error"
    hip_start: float = -0.30604
    knee_start: float = 0.21644
    xc_start: float = 0.0
    yc_start: float = -0.525
    centre_rate_limit: float = 0.0

    def __post_init__(self) -> None:
        for f in fields(self):
            if f.name == "derivative":
                continue
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ConfigurationError(
                    f"controller parameter {f.name!r} must be a number, got {value!r}"
                )
            if not math.isfinite(value):
                raise ConfigurationError(
                    f"controller parameter {f.name!r} must be finite, got {value!r}"
                )
        _require(self.a >= 0.0 and self.b >= 0.0, "semi-axes a, b must be >= 0 m",
                 f"a = {self.a}, b = {self.b}")
        _require(self.sense in (1.0, -1.0), "sense must be +1 (walk forward) or -1",
                 f"sense = {self.sense}")
        _require(self.centre_rate_limit >= 0.0, "centre_rate_limit must be >= 0 m/s",
                 f"centre_rate_limit = {self.centre_rate_limit}")
        _require(self.l1 > 0.0 and self.l2 > 0.0, "link lengths l1, l2 must be > 0 m",
                 f"l1 = {self.l1}, l2 = {self.l2}")
        _require(0.0 <= self.workspace_margin < 0.5 * min(self.l1, self.l2),
                 "workspace_margin must be >= 0 m and < min(l1, l2) / 2",
                 f"workspace_margin = {self.workspace_margin}")
        _require(self.hip_angle_min < self.hip_angle_max,
                 "hip_angle_min must be < hip_angle_max",
                 f"{self.hip_angle_min} >= {self.hip_angle_max}")
        _require(self.knee_angle_min < self.knee_angle_max,
                 "knee_angle_min must be < knee_angle_max",
                 f"{self.knee_angle_min} >= {self.knee_angle_max}")
        _require(self.p >= 0.0 and self.i >= 0.0 and self.d >= 0.0,
                 "PID gains p, i, d must be >= 0", f"p = {self.p}, i = {self.i}, d = {self.d}")
        _require(self.torque_limit > 0.0, "torque_limit must be > 0 N.m",
                 f"torque_limit = {self.torque_limit}")
        _require(self.integral_limit >= 0.0, "integral_limit must be >= 0 N.m",
                 f"integral_limit = {self.integral_limit}")
        _require(self.hip_speed_limit > 0.0 and self.knee_speed_limit > 0.0,
                 "speed limits must be > 0 rad/s",
                 f"hip {self.hip_speed_limit}, knee {self.knee_speed_limit}")
        _require(self.period > 0.0, "period must be > 0 s", f"period = {self.period}")
        _require(self.derivative in DERIVATIVE_SOURCES,
                 f"derivative must be one of {', '.join(DERIVATIVE_SOURCES)}",
                 f"derivative = {self.derivative!r}")

    @classmethod
    def with_convention(cls, convention: str = "reference",
                        **overrides: Any) -> ControllerParameters:
        """Parameters with the semi-axes of ``convention`` ("paper" or "reference").

        ``overrides`` (field names) win over the convention's semi-axes.
        """
        if convention not in SEMI_AXES:
            raise ConfigurationError(
                f"ellipse convention {convention!r} is unknown, expected one of "
                f"{', '.join(SEMI_AXES)}"
            )
        a, b = SEMI_AXES[convention]
        return cls.from_overrides(**({"a": a, "b": b} | overrides))

    @classmethod
    def from_overrides(cls, **overrides: Any) -> ControllerParameters:
        """Defaults with ``overrides`` applied; an unknown name raises ConfigurationError."""
        return replace(cls(), **checked_overrides(overrides))

    def phase(self, leg: str) -> float:
        """Ellipse phase of ``leg``, rad."""
        return float(getattr(self, f"phase_{leg}"))


def checked_overrides(overrides: dict[str, Any]) -> dict[str, Any]:
    """Return ``overrides`` if every key is a field of ControllerParameters, else raise."""
    known = {f.name for f in fields(ControllerParameters)}
    unknown = sorted(set(overrides) - known)
    if unknown:
        raise ConfigurationError(
            f"unknown controller parameter(s) {', '.join(unknown)}; expected any of "
            f"{', '.join(sorted(known))}"
        )
    return overrides


def _require(ok: bool, what: str, got: str) -> None:
    if not ok:
        raise ConfigurationError(f"controller parameters: {what}, got {got}")


PARAMETER_VARIABLES: dict[str, tuple[str, str, str]] = {
    "trajectory.a": ("a", "m", "horizontal semi-axis of the toe ellipse"),
    "trajectory.b": ("b", "m", "vertical semi-axis of the toe ellipse"),
    "trajectory.omega": ("omega", "rad/s", "angular rate of the toe along the ellipse"),
    "trajectory.centre_rate_limit": ("centre_rate_limit", "m/s",
                                     "fastest move of the ellipse centre toward its input "
                                     "(0: at once)"),
    "trajectory.sense": ("sense", "", "+1 walks forward (+x), -1 is eq. 4 as printed"),
    **{f"{leg}.trajectory.phase": (f"phase_{leg}", "rad", f"ellipse phase of {leg}")
       for leg in LEGS},
    "kinematics.l1": ("l1", "m", "virtual femur length, hip to knee"),
    "kinematics.l2": ("l2", "m", "virtual tibia length, knee to toe"),
    "kinematics.margin": ("workspace_margin", "m", "margin inside the reachable annulus"),
    "hip.angle_min": ("hip_angle_min", "rad", "lowest commanded hip motor angle"),
    "hip.angle_max": ("hip_angle_max", "rad", "highest commanded hip motor angle"),
    "knee.angle_min": ("knee_angle_min", "rad", "lowest commanded knee motor angle"),
    "knee.angle_max": ("knee_angle_max", "rad", "highest commanded knee motor angle"),
    "pid.p": ("p", "N.m/rad", "proportional gain"),
    "pid.i": ("i", "N.m/(rad.s)", "integral gain"),
    "pid.d": ("d", "N.m.s/rad", "derivative gain"),
    "pid.torque_limit": ("torque_limit", "N.m", "output saturation"),
    "pid.integral_limit": ("integral_limit", "N.m", "clamp of the integral term"),
    "hip.speed_limit": ("hip_speed_limit", "rad/s", "hip speed guard"),
    "knee.speed_limit": ("knee_speed_limit", "rad/s", "knee speed guard"),
    "control.period": ("period", "s", "control period; do_step's step size"),
    "hip.angle_start": ("hip_start", "rad", "hip command held before the first valid IK"),
    "knee.angle_start": ("knee_start", "rad", "knee command held before the first valid IK"),
}
"""cosim parameter variable name -> (field of ControllerParameters, unit, description)."""

TUNABLE_PARAMETERS: tuple[str, ...] = ("pid.p", "pid.i", "pid.d", "pid.torque_limit")
"""The parameters that may change between steps (FMI ``tunable``): the PID's gains and
its saturation, so that a task can draw them per episode and a restore undoes them. The
others shape the trajectory, the kinematics and the timing, and are ``fixed``."""
