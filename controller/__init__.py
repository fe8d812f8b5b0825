"""The Laelaps II low-level controller: toe planner, leg IK and joint PIDs at 1 kHz.

Imports only :mod:`cosim` (and numpy); it meets any plant through the master's
connections.
"""

from __future__ import annotations

from .component import LaelapsController
from .kinematics import LegIK, forward, inverse
from .parameters import LEGS, PAPER_TOE_NUMBER, ControllerParameters
from .pid import pid_step
from .trajectory import toe_target, toe_targets

__all__ = [
    "LEGS", "PAPER_TOE_NUMBER", "ControllerParameters", "LaelapsController", "LegIK",
    "forward", "inverse", "pid_step", "toe_target", "toe_targets",
]
