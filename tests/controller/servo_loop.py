"""Helpers: the controller + JointServo loop in the master, and the same loop in python-control.

Not a test module; imported by the closed-loop and tracking tests.
"""

from __future__ import annotations

import math

import control
import numpy as np

from controller import LaelapsController
from controller.kinematics import inverse
from controller.parameters import LEGS, ControllerParameters
from controller.trajectory import toe_targets
from cosim.master import Master, matching_connections
from plant.servo import JointServo

MOTORS = [f"{leg}.{joint}" for leg in LEGS for joint in ("hip", "knee")]


def build_loop(controller: LaelapsController | None = None, servo: JointServo | None = None,
               algorithm: str = "gauss-seidel") -> Master:
    """Controller and servo connected both ways by matching names, 1 ms base step."""
    comps = {"controller": controller or LaelapsController(), "plant": servo or JointServo()}
    conns = (matching_connections(comps, "controller", "plant")
             + matching_connections(comps, "plant", "controller"))
    return Master(comps, conns, step_size=comps["controller"].parameters.period,
                  algorithm=algorithm)


def joint_references(q: ControllerParameters, t: np.ndarray, xc: dict[str, np.ndarray],
                     yc: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Motor-angle set-points r_k of every motor at the times ``t`` (planner + plain IK)."""
    out = {}
    for leg in LEGS:
        x, y = toe_targets(t, xc[leg], yc[leg], q.phase(leg), q.a, q.b, q.omega, q.sense)
        out[f"{leg}.hip"], out[f"{leg}.knee"] = inverse(x, y, q.l1, q.l2)
    return out


def linear_loop(inertia: float, damping: float, q: ControllerParameters) -> control.StateSpace:
    """One motor's closed loop in python-control alone: input r; outputs q, u, w.

    Outputs: angle q (rad), torque u (N.m), velocity w (rad/s).

    Plant ``1 / (J s^2 + b s)`` discretised with ``control.c2d`` (zero-order hold); PID
    as discrete transfer functions: ``(p + i T z / (z - 1))`` on the error, and ``-d``
    on the measured velocity or ``-d (1 - z^-1) / T`` on the measured angle.
    """
    T = q.period
    plant = control.c2d(
        control.ss([[0.0, 1.0], [0.0, -damping / inertia]], [[0.0], [1.0 / inertia]],
                   np.eye(2), np.zeros((2, 1)), inputs="u", outputs=["q", "w"]), T, "zoh")
    pi = control.tf([q.p + q.i * T, -q.p], [1.0, -1.0], T, inputs="e", outputs="u_pi")
    if q.derivative == "velocity":
        dterm = control.tf([-q.d], [1.0], T, inputs="w", outputs="u_d")
    else:
        dterm = control.tf([-q.d / T, q.d / T], [1.0, 0.0], T, inputs="q", outputs="u_d")
    error = control.summing_junction(inputs=["r", "-q"], output="e", dt=T)
    torque = control.summing_junction(inputs=["u_pi", "u_d"], output="u", dt=T)
    return control.interconnect([plant, pi, dterm, error, torque], inplist=["r"],
                                outlist=["q", "u", "w"], dt=T)


def loop_transfer(inertia: float, damping: float, q: ControllerParameters) -> control.StateSpace:
    """Loop transfer at the plant input (the return ratio), discrete, for control.margin."""
    T = q.period
    plant = control.c2d(control.ss([[0.0, 1.0], [0.0, -damping / inertia]],
                                   [[0.0], [1.0 / inertia]], np.eye(2), np.zeros((2, 1))),
                        T, "zoh")
    pi = control.ss(control.tf([q.p + q.i * T, -q.p], [1.0, -1.0], T))
    if q.derivative == "velocity":
        return pi * plant[0, 0] + q.d * plant[1, 0]
    dterm = control.ss(control.tf([q.d / T, -q.d / T], [1.0, 0.0], T))
    return (pi + dterm) * plant[0, 0]


def margins(inertia: float, damping: float, q: ControllerParameters) -> dict[str, float]:
    """Gain margin (factor), phase margin (deg) and their frequencies (rad/s).

    Evaluated on a dense frequency grid below Nyquist (the polynomial route of
    ``control.margin`` is ill-conditioned with three poles near z = 1). With the
    derivative on the velocity input the phase reaches -180 deg only at the Nyquist
    frequency itself; ``nyquist_gain_margin`` is the gain factor that puts a closed-loop
    pole on z = -1.
    """
    loop = loop_transfer(inertia, damping, q)
    w = np.logspace(-1.0, np.log10(np.pi / q.period) - 1e-6, 3000)
    gm, pm, wpc, wgc = control.margin(control.frd(loop, w))
    at_nyquist = complex(loop(-1.0 + 0.0j))  # z = -1: the phase is -180 deg or 0 there
    return {"gain_margin": float(gm), "phase_margin_deg": float(pm),
            "phase_crossover": float(wpc), "gain_crossover": float(wgc),
            "nyquist_gain_margin": 1.0 / abs(at_nyquist) if at_nyquist.real < 0 else math.inf}
