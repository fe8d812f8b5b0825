"""LaelapsController: toe planner + leg IK + discrete PID per motor, one cosim Component.

Each ``do_step(t, h)`` (``h`` = the control period) takes the inputs at ``t``, plans
every toe on its semi-ellipse at ``t`` (:mod:`controller.trajectory`), solves the leg's
inverse kinematics (:mod:`controller.kinematics`) and runs one PID sample per motor
(:mod:`controller.pid`). Torques and logged targets are held over ``[t, t + h]``
(sampled data, zero-order hold), and each is declared to depend directly on the inputs
it is computed from.

The law runs on plain Python floats: for 8 motors that is faster than numpy (see
``benchmarks/bench_controller.py``).
"""

from __future__ import annotations

import copy
import math
from dataclasses import fields, replace
from typing import Any, ClassVar

from cosim import Component, ConfigurationError, StepFailed, real

from .kinematics import LegIK
from .parameters import (
    LEGS,
    PARAMETER_VARIABLES,
    TUNABLE_PARAMETERS,
    ControllerParameters,
    checked_overrides,
)
from .pid import pid_step

INPUTS_PER_LEG = ("toe.xc", "toe.yc", "hip.angle", "hip.velocity", "knee.angle",
                  "knee.velocity")
OUTPUTS_PER_LEG = ("hip.torque", "knee.torque", "toe.x_ref", "toe.y_ref", "hip.angle_ref",
                   "knee.angle_ref", "ik.saturated")


class LaelapsController(Component):
    """The robot's low-level controller for all four legs (8 motors), at 1 kHz.

    Parameters
    ----------
    parameters : ControllerParameters, optional
        All constants; defaults reproduce the paper's results (the reference
        implementation's ellipse and PID derivative on the error, gains p 700, i 1, d 10).
    convention : {"paper", "reference"}
        Semi-axes of the ellipse: the reference implementation's (a 0.03 horizontal,
        b 0.06 vertical; the default, with which the learned trot works) or the paper's
        printed ones (0.06, 0.03). Explicit ``a``/``b`` overrides win.
    **overrides
        Any field of :class:`ControllerParameters` (``p=800``, ``omega=20``, ...).

    Notes
    -----
    Variables, per leg ``L`` in LF RF LH RH:

    * inputs ``L.toe.xc``, ``L.toe.yc`` (m, from the agent), ``L.hip.angle``,
      ``L.knee.angle`` (rad), ``L.hip.velocity``, ``L.knee.velocity`` (rad/s);
    * outputs ``L.hip.torque``, ``L.knee.torque`` (N.m), ``L.toe.x_ref``, ``L.toe.y_ref``
      (m, the toe position the command aims at), ``L.hip.angle_ref``,
      ``L.knee.angle_ref`` (rad), ``L.ik.saturated`` (1.0 when the IK clamped the
      target or held the last valid command, else 0.0);
    * parameters: see :data:`controller.parameters.PARAMETER_VARIABLES`.

    A NaN or infinite measured angle or velocity cannot give a torque: the step raises
    :class:`cosim.StepFailed` naming the input. A NaN target holds the last command.
    """

    keyword_options: ClassVar[frozenset[str]] = frozenset(
        f.name for f in fields(ControllerParameters))
    """The keywords ``**overrides`` takes, for tools that set options by name
    (``laelaps ... --set controller.derivative=error``)."""

    def __init__(self, parameters: ControllerParameters | None = None, *,
                 convention: str = "reference", **overrides: Any) -> None:
        if parameters is None:
            parameters = ControllerParameters.with_convention(convention, **overrides)
        elif not isinstance(parameters, ControllerParameters):
            raise ConfigurationError(
                f"parameters must be a ControllerParameters, got {type(parameters).__name__}"
            )
        elif convention != "reference":
            raise ConfigurationError(
                "give either parameters or convention, not both (the parameters already "
                "hold the semi-axes a, b)"
            )
        else:
            parameters = replace(parameters, **checked_overrides(overrides))
        self.parameters = parameters
        q = parameters
        variables = []
        feedthrough: dict[str, list[str]] = {}
        starts = {"toe.xc": (q.xc_start, "m", "ellipse centre x, leg-plane frame"),
                  "toe.yc": (q.yc_start, "m", "ellipse centre y, leg-plane frame"),
                  "hip.angle": (q.hip_start, "rad", "measured hip motor angle"),
                  "hip.velocity": (0.0, "rad/s", "measured hip motor velocity"),
                  "knee.angle": (q.knee_start, "rad", "measured knee motor angle"),
                  "knee.velocity": (0.0, "rad/s", "measured knee motor velocity")}
        outputs = {"hip.torque": ("N.m", "hip motor torque"),
                   "knee.torque": ("N.m", "knee motor torque"),
                   "toe.x_ref": ("m", "toe x the command aims at"),
                   "toe.y_ref": ("m", "toe y the command aims at"),
                   "hip.angle_ref": ("rad", "hip motor angle command"),
                   "knee.angle_ref": ("rad", "knee motor angle command"),
                   "ik.saturated": ("", "1 when the IK clamped or held the command")}
        for leg in LEGS:
            for name in INPUTS_PER_LEG:
                start, unit, text = starts[name]
                variables.append(real(f"{leg}.{name}", "input", start, unit, text))
        for leg in LEGS:
            target = [f"{leg}.toe.xc", f"{leg}.toe.yc"]
            for name in OUTPUTS_PER_LEG:
                unit, text = outputs[name]
                variables.append(real(f"{leg}.{name}", "output", 0.0, unit, text,
                                      variability="discrete"))
                joint = name.split(".")[0]
                deps = target + ([f"{leg}.{joint}.angle", f"{leg}.{joint}.velocity"]
                                 if name.endswith("torque") else [])
                feedthrough[f"{leg}.{name}"] = deps
        for var, (field_name, unit, text) in PARAMETER_VARIABLES.items():
            variables.append(real(var, "parameter", getattr(q, field_name), unit, text,
                                  variability="tunable" if var in TUNABLE_PARAMETERS
                                  else "fixed"))
        super().__init__(variables, feedthrough,
                         description="Laelaps II toe planner, leg IK and joint PIDs")
        ref = self._ref
        self._in_idx = _as_slice([ref[f"{leg}.{n}"] for leg in LEGS for n in INPUTS_PER_LEG])
        self._out_idx = _as_slice([ref[f"{leg}.{n}"] for leg in LEGS
                                   for n in OUTPUTS_PER_LEG])
        self._configure(parameters)
        self._clear_state()

    # ------------------------------------------------------------------ set-up
    def _configure(self, q: ControllerParameters) -> None:
        """Cache the constants the hot path reads as plain attributes."""
        self.parameters = q
        self._ik = LegIK(q.l1, q.l2, q.workspace_margin, q.hip_angle_min, q.hip_angle_max,
                         q.knee_angle_min, q.knee_angle_max)
        self._phases = [q.phase(leg) for leg in LEGS]
        self._sense_a = q.sense * q.a
        self._difference = q.derivative in ("difference", "error")
        self._on_error = q.derivative == "error"

    def _clear_state(self) -> None:
        q = self.parameters
        self._integral = [0.0] * 8
        self._previous = [0.0] * 8
        self._held = [q.hip_start, q.knee_start] * 4
        self._centres: list[float] | None = None  # (xc, yc) per leg the planner uses
        self._started = False

    def _read_parameters(self) -> ControllerParameters:
        values = {field_name: float(self._values[self._ref[var]])
                  for var, (field_name, _, _) in PARAMETER_VARIABLES.items()}
        return replace(self.parameters, **values)

    def _on_enter_initialization(self) -> None:
        self._clear_state()

    def _on_exit_initialization(self) -> None:
        self._configure(self._read_parameters())
        self._clear_state()
        self._values[self._out_idx] = self._law(self.time, self._values[self._in_idx].tolist(),
                                                commit=False)

    def _on_tune(self) -> None:
        """A tunable parameter (:data:`TUNABLE_PARAMETERS`) changed: the law takes the new
        gains from the next step (a value the parameters refuse is a ConfigurationError)."""
        self._configure(self._read_parameters())

    def _on_reset(self) -> None:
        self._configure(self.parameters_at_start())
        self._clear_state()

    def parameters_at_start(self) -> ControllerParameters:
        """The parameters this controller was constructed with (before any set)."""
        return replace(self.parameters, **{
            field_name: float(self._start[self._ref[var]])
            for var, (field_name, _, _) in PARAMETER_VARIABLES.items()
        })

    # ------------------------------------------------------------------ stepping
    def _on_do_step(self, current_time: float, step_size: float) -> None:
        period = self.parameters.period
        if abs(step_size - period) > 1e-9 * period:
            raise ConfigurationError(
                f"{self.instance_name}: do_step with step_size {step_size:g} s, but the "
                f"control period control.period is {period:g} s; set control.period or "
                "the component's rate"
            )
        self._values[self._out_idx] = self._law(current_time,
                                                self._values[self._in_idx].tolist(), True)

    def _law(self, t: float, u: list[float], commit: bool) -> list[float]:
        """Outputs at ``t`` from the inputs ``u`` (INPUTS_PER_LEG order per leg)."""
        q = self.parameters
        ik = self._ik
        solve = ik.solve
        omega, b, sense_a = q.omega, q.b, self._sense_a
        p, i, d, period = q.p, q.i, q.d, q.period
        tau, i_max = q.torque_limit, q.integral_limit
        w_hip, w_knee = q.hip_speed_limit, q.knee_speed_limit
        held = self._held
        integral = self._integral
        previous = self._previous if self._started else [u[6 * k + 2 + 2 * (m % 2)]
                                                         for k in range(4) for m in range(2)]
        difference = self._difference
        ref_rate = self._on_error and self._started   # subtract the set-point's own rate
        centres = self._limited_centres(u) if q.centre_rate_limit > 0.0 else None
        out: list[float] = []
        new_held: list[float] = []
        new_integral: list[float] = []
        for leg in range(4):
            j = 6 * leg
            xc, yc, hip_q, hip_w, knee_q, knee_w = u[j:j + 6]
            if centres is not None:
                xc, yc = centres[2 * leg], centres[2 * leg + 1]
            if not (math.isfinite(hip_q) and math.isfinite(hip_w) and math.isfinite(knee_q)
                    and math.isfinite(knee_w)):
                self._fail_on_measurement(t, u, leg)
            psi = omega * t + self._phases[leg]
            s = math.sin(psi)
            x = xc - sense_a * math.cos(psi)
            y = yc + b * s if s > 0.0 else yc
            m = 2 * leg
            hip, knee, saturated = solve(x, y, held[m], held[m + 1])
            if saturated:
                x = ik.l1 * math.sin(hip) + ik.l2 * math.sin(knee)
                y = -ik.l1 * math.cos(hip) - ik.l2 * math.cos(knee)
            if difference:
                hip_rate = (hip_q - previous[m]) / period
                knee_rate = (knee_q - previous[m + 1]) / period
                if ref_rate:
                    hip_rate -= (hip - held[m]) / period
                    knee_rate -= (knee - held[m + 1]) / period
            else:
                hip_rate = hip_w
                knee_rate = knee_w
            hip_tau, hip_i = pid_step(hip - hip_q, hip_rate, hip_w, integral[m], p, i, d,
                                      period, tau, i_max, w_hip)
            knee_tau, knee_i = pid_step(knee - knee_q, knee_rate, knee_w, integral[m + 1],
                                        p, i, d, period, tau, i_max, w_knee)
            out += (hip_tau, knee_tau, x, y, hip, knee, 1.0 if saturated else 0.0)
            new_held += (hip, knee)
            new_integral += (hip_i, knee_i)
        if commit:
            if centres is not None:
                self._centres = centres
            self._held = new_held
            self._integral = new_integral
            self._previous = [u[2], u[4], u[8], u[10], u[14], u[16], u[20], u[22]]
            self._started = True
        return out

    def _limited_centres(self, u: list[float]) -> list[float]:
        """The centres moved from the last ones toward the inputs by at most one step.

        The first call starts from the inputs themselves; a non-finite input leaves its
        centre where it is (unlimited, it would make the IK hold its last command).
        """
        wanted = [u[6 * leg + k] for leg in range(4) for k in (0, 1)]
        if self._centres is None:
            return wanted
        step = self.parameters.centre_rate_limit * self.parameters.period
        return [c + max(-step, min(step, w - c)) if math.isfinite(w) else c
                for c, w in zip(self._centres, wanted, strict=True)]

    def _fail_on_measurement(self, t: float, u: list[float], leg: int) -> None:
        for k, name in enumerate(INPUTS_PER_LEG[2:], start=2):
            value = u[6 * leg + k]
            if not math.isfinite(value):
                raise StepFailed(self.instance_name, t,
                                 f"input {LEGS[leg]}.{name} is {value}; a measured motor "
                                 "angle/velocity must be finite")

    # ------------------------------------------------------------------ state
    def _get_internal_state(self) -> Any:
        return copy.deepcopy({"integral": self._integral, "previous": self._previous,
                              "held": self._held, "started": self._started,
                              "centres": self._centres, "parameters": self.parameters})

    def _set_internal_state(self, internal: Any) -> None:
        state = copy.deepcopy(internal)
        self._configure(state["parameters"])
        self._integral = state["integral"]
        self._previous = state["previous"]
        self._held = state["held"]
        self._centres = state.get("centres")
        self._started = state["started"]


def _as_slice(refs: list[int]) -> slice:
    """The value references as a slice (they are declared consecutively)."""
    if refs != list(range(refs[0], refs[0] + len(refs))):
        raise AssertionError("controller variables must be declared consecutively")
    return slice(refs[0], refs[0] + len(refs))
