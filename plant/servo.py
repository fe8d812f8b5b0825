"""Linear joint-servo plant: each motor a rigid inertia with viscous friction.

For every motor ``m`` (by default the robot's eight, ``LF.hip`` ... ``RH.knee``)::

    J_m dw/dt = tau - b_m w,     dq/dt = w,     J_m = J_link + N^2 J_rotor

with ``q`` the motor angle (rad), ``w`` its velocity (rad/s), ``tau`` the joint-side
torque (N.m), ``J_link`` the link inertia the motor moves, ``N`` the gear ratio and
``J_rotor`` the motor-side rotor inertia (reflected through the gear; off by default, as
in the reference Gazebo model, whose torques act at the joint). The model is built with
python-control; since the torque is held over each step (zero-order hold), the step is
its exact ``control.c2d(..., method="zoh")`` discretisation.

Link inertias follow from the leg's mass data (:mod:`plant.laelaps`). The knee motor
sets the tibia's absolute angle through a parallelogram, so

* the hip motor turns the femur about the hip and the rod about its arm end, and
  carries tibia, foot and tendon parts in translation at the knee (mass times l1^2);
* the knee motor turns the arm about the hip, the tibia and (with a stiff tendon) the
  foot about the knee, and carries the rod in translation on the crank circle.

Gravity, contact and the coupling between the two motors through the tibia's offset
centre of mass are left out: this plant is for validating the controller in isolation.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import control
import numpy as np

from cosim import Component, ConfigurationError, StepFailed, real

from .laelaps import ActuatorParameters, LegParameters, StartPose

LEGS: tuple[str, ...] = ("LF", "RF", "LH", "RH")
MOTORS: tuple[str, ...] = tuple(f"{leg}.{joint}" for leg in LEGS for joint in ("hip", "knee"))
"""The robot's motors, ``<leg>.<joint>``, in the order the servo declares them."""


def _planar_r2(com: Sequence[float], origin: Sequence[float] = (0.0, 0.0)) -> float:
    return (com[0] - origin[0]) ** 2 + (com[1] - origin[1]) ** 2


def hip_link_inertia(leg: LegParameters | None = None) -> float:
    """Inertia the hip motor moves, about the hip axis, kg.m^2 (see the module notes)."""
    g = leg or LegParameters()
    femur = g.femur.inertia[5] + g.femur.mass * _planar_r2(g.femur.com)
    rod = g.rod.inertia[5] + g.rod.mass * _planar_r2(g.rod.com)  # turns about its arm end
    carried = g.tibia.mass + g.foot.mass + 2.0 * g.spring_part_mass
    return femur + rod + carried * g.femur_length ** 2


def knee_link_inertia(leg: LegParameters | None = None) -> float:
    """Inertia the knee motor moves, about the knee axis, kg.m^2 (see the module notes).

    The tendon parts are lumped half way between the tendon's tibia point F and the
    ankle D; the foot's centre of mass is at D.
    """
    g = leg or LegParameters()
    arm = g.arm.inertia[5] + g.arm.mass * _planar_r2(g.arm.com)
    rod = g.rod.mass * _planar_r2(g.crank)
    tibia = g.tibia.inertia[5] + g.tibia.mass * _planar_r2(g.tibia.com)
    foot = g.foot.inertia[5] + g.foot.mass * _planar_r2(g.ankle)
    mid = tuple(0.5 * (f + d) for f, d in zip(g.spring_tibia_point, g.ankle, strict=True))
    springs = 2.0 * g.spring_part_mass * _planar_r2(mid)
    return arm + rod + tibia + foot + springs


@dataclass(frozen=True)
class ServoParameters:
    """Defaults of the servo's per-motor parameters.

    Parameters
    ----------
    hip_link_inertia, knee_link_inertia : float
        Link inertia moved by each motor, kg.m^2 (from the leg's mass data).
    hip_rotor_inertia, knee_rotor_inertia : float
        Motor-side rotor inertia, kg.m^2; 0 by default (torque at the joint, as in
        the reference model). :meth:`with_rotors` takes the manufacturer's values.
    hip_gear_ratio, knee_gear_ratio : float
        Reduction ratios (Table I), reflecting the rotor inertia as ``N^2 J_rotor``.
    hip_damping, knee_damping : float
        Viscous friction at the joint, N.m.s/rad. Not given by the paper or the
        reference model (its joints have none); 0.05 is an assumption, small next to
        the controller's d = 10.
    hip_start, knee_start : float
        Start angles, rad (the reference start pose).
    """

    hip_link_inertia: float = hip_link_inertia()
    knee_link_inertia: float = knee_link_inertia()
    hip_rotor_inertia: float = 0.0
    knee_rotor_inertia: float = 0.0
    hip_gear_ratio: float = ActuatorParameters().hip_gear_ratio
    knee_gear_ratio: float = ActuatorParameters().knee_gear_ratio
    hip_damping: float = 0.05
    knee_damping: float = 0.05
    hip_start: float = StartPose().hip
    knee_start: float = StartPose().knee

    @classmethod
    def with_rotors(cls, actuator: ActuatorParameters | None = None, **overrides: Any
                    ) -> ServoParameters:
        """Parameters including the reflected rotor inertias of ``actuator``."""
        a = actuator or ActuatorParameters()
        return replace(cls(hip_rotor_inertia=a.hip_rotor_inertia,
                           knee_rotor_inertia=a.knee_rotor_inertia,
                           hip_gear_ratio=a.hip_gear_ratio,
                           knee_gear_ratio=a.knee_gear_ratio), **overrides)

    def inertia(self, joint: str) -> float:
        """Effective inertia ``J_link + N^2 J_rotor`` of a ``"hip"`` or ``"knee"``, kg.m^2."""
        link, rotor, ratio = (getattr(self, f"{joint}_{n}") for n in
                              ("link_inertia", "rotor_inertia", "gear_ratio"))
        return link + ratio * ratio * rotor


class JointServo(Component):
    """Linear servo plant of any set of motors, with the robot's variable names.

    Parameters
    ----------
    motors : sequence of str, optional
        Motor names ``<leg>.<joint>`` (default: all eight of the robot). The joint
        (the part after the dot) picks the defaults: ``hip`` or ``knee``.
    parameters : ServoParameters, optional
        Defaults of the per-motor parameters.
    reflected_rotor : bool
        Include the gear-reflected rotor inertia (manufacturer's values).

    Notes
    -----
    Per motor ``m``: input ``m.torque`` (N.m); outputs ``m.angle`` (rad),
    ``m.velocity`` (rad/s); parameters ``m.inertia`` (effective J, kg.m^2),
    ``m.damping`` (N.m.s/rad), ``m.angle_start`` (rad), ``m.velocity_start`` (rad/s).
    No output depends directly on an input.
    """

    def __init__(self, motors: Sequence[str] | None = None,
                 parameters: ServoParameters | None = None, reflected_rotor: bool = False
                 ) -> None:
        if parameters is None:
            parameters = ServoParameters.with_rotors() if reflected_rotor else ServoParameters()
        elif reflected_rotor:
            raise ConfigurationError(
                "give either parameters or reflected_rotor=True, not both"
            )
        motors = list(MOTORS if motors is None else motors)
        if not motors:
            raise ConfigurationError("JointServo needs at least one motor, e.g. 'LF.hip'")
        joints = []
        for m in motors:
            if not isinstance(m, str) or m.count(".") != 1 or m.split(".")[1] not in ("hip",
                                                                                  "knee"):
                raise ConfigurationError(
                    f"motor name {m!r} must be '<leg>.hip' or '<leg>.knee'"
                )
            joints.append(m.split(".")[1])
        if len(set(motors)) != len(motors):
            raise ConfigurationError(f"motor names must be unique, got {motors}")
        self.motors = motors
        self.parameters = parameters
        variables = [real(f"{m}.torque", "input", 0.0, "N.m", "joint torque") for m in motors]
        for m, j in zip(motors, joints, strict=True):
            variables.append(real(f"{m}.angle", "output", getattr(parameters, f"{j}_start"),
                                  "rad", "motor angle"))
            variables.append(real(f"{m}.velocity", "output", 0.0, "rad/s", "motor velocity"))
        for m, j in zip(motors, joints, strict=True):
            variables += [
                real(f"{m}.inertia", "parameter", parameters.inertia(j), "kg.m2",
                     "effective inertia J_link + N^2 J_rotor"),
                real(f"{m}.damping", "parameter", getattr(parameters, f"{j}_damping"),
                     "N.m.s/rad", "viscous friction"),
                real(f"{m}.angle_start", "parameter", getattr(parameters, f"{j}_start"),
                     "rad", "angle at the start time"),
                real(f"{m}.velocity_start", "parameter", 0.0, "rad/s",
                     "velocity at the start time"),
            ]
        super().__init__(variables, description="linear joint servos (python-control)")
        n = len(motors)
        ref = self._ref
        self._u_idx = np.array([ref[f"{m}.torque"] for m in motors], dtype=np.intp)
        self._y_idx = np.array([ref[f"{m}.{k}"] for m in motors for k in ("angle", "velocity")],
                               dtype=np.intp)
        self._x = np.zeros(2 * n)
        self._discrete: dict[float, tuple[np.ndarray, np.ndarray]] = {}
        self._system: control.StateSpace | None = None

    # ------------------------------------------------------------------ model
    def _motor_values(self, name: str) -> np.ndarray:
        return np.array([self._values[self._ref[f"{m}.{name}"]] for m in self.motors])

    def linear_system(self) -> control.StateSpace:
        """The continuous plant: inputs ``m_torque``, outputs ``m_angle``, ``m_velocity``.

        python-control signal names cannot hold dots, so ``LF.hip`` becomes ``LF_hip``.
        State ``[q_1, w_1, q_2, w_2, ...]``; uses the current parameter values.
        """
        inertia = self._motor_values("inertia")
        damping = self._motor_values("damping")
        for m, j_eff, b in zip(self.motors, inertia, damping, strict=True):
            if not (math.isfinite(j_eff) and j_eff > 0.0):
                raise ConfigurationError(
                    f"{self.instance_name}: {m}.inertia must be a finite number > 0 kg.m2, "
                    f"got {j_eff}"
                )
            if not (math.isfinite(b) and b >= 0.0):
                raise ConfigurationError(
                    f"{self.instance_name}: {m}.damping must be a finite number >= 0 "
                    f"N.m.s/rad, got {b}"
                )
        n = len(self.motors)
        a = np.zeros((2 * n, 2 * n))
        b_mat = np.zeros((2 * n, n))
        for k in range(n):
            a[2 * k, 2 * k + 1] = 1.0
            a[2 * k + 1, 2 * k + 1] = -damping[k] / inertia[k]
            b_mat[2 * k + 1, k] = 1.0 / inertia[k]
        names = [m.replace(".", "_") for m in self.motors]
        return control.ss(a, b_mat, np.eye(2 * n), np.zeros((2 * n, n)),
                          inputs=[f"{m}_torque" for m in names],
                          outputs=[f"{m}_{k}" for m in names for k in ("angle", "velocity")],
                          states=[f"{m}_{k}" for m in names for k in ("q", "w")])

    def _discretised(self, step_size: float) -> tuple[np.ndarray, np.ndarray]:
        found = self._discrete.get(step_size)
        if found is None:
            sysd = control.c2d(self._system, step_size, method="zoh")
            found = (np.asarray(sysd.A, dtype=float), np.asarray(sysd.B, dtype=float))
            self._discrete[step_size] = found
        return found

    # ------------------------------------------------------------------ life cycle
    def _start_state(self) -> None:
        x = np.empty(2 * len(self.motors))
        x[0::2] = self._motor_values("angle_start")
        x[1::2] = self._motor_values("velocity_start")
        if not np.all(np.isfinite(x)):
            raise ConfigurationError(
                f"{self.instance_name}: start angles and velocities must be finite"
            )
        self._x = x
        self._values[self._y_idx] = x

    def _on_enter_initialization(self) -> None:
        self._start_state()

    def _on_exit_initialization(self) -> None:
        self._system = self.linear_system()
        self._discrete = {}
        self._start_state()

    def _on_do_step(self, current_time: float, step_size: float) -> None:
        tau = self._values[self._u_idx]
        if not np.all(np.isfinite(tau)):
            bad = self.motors[int(np.flatnonzero(~np.isfinite(tau))[0])]
            raise StepFailed(self.instance_name, current_time,
                             f"input {bad}.torque is not finite")
        ad, bd = self._discretised(step_size)
        self._x = ad @ self._x + bd @ tau
        self._values[self._y_idx] = self._x

    def _on_reset(self) -> None:
        self._x = np.zeros(2 * len(self.motors))
        self._discrete = {}
        self._system = None

    def _get_internal_state(self) -> Any:
        return {"x": self._x.copy(), "system": self._system}

    def _set_internal_state(self, internal: Any) -> None:
        self._x = internal["x"].copy()
        if internal["system"] is not self._system:
            self._system = internal["system"]
            self._discrete = {}
