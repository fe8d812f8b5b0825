"""One Laelaps II leg on a drop / hopping rig: its hip rides a vertical slider.

The slider carries part of the body mass and moves only vertically (a generic joint to
the ground locks the horizontal translations and every rotation); the leg is the same
mechanism as on the robot (:mod:`plant.leg`), over the same ground. It validates the
controller on the real mechanism, alone.
"""

from __future__ import annotations

import math
from typing import Any

import exudyn.utilities as eu
import numpy as np

from cosim.component import real
from cosim.errors import ConfigurationError

from .laelaps import LEGS
from .quadruped import ExudynLegged, leg_variables, local_variables, tunable_variables


class LegRig(ExudynLegged):
    """One leg whose hip is on a vertical slider.

    Parameters
    ----------
    leg : str
        Which leg's variable names to use (``"LF"`` ...; the mechanism is the same).
    carried_mass : float
        Mass of the slider (the share of the body the leg carries), kg. Default 10
        (a quarter of the 40 kg body).
    **kwargs
        The options of :class:`plant.LaelapsPlant` (terrain, contact, spring, solver,
        ``start_height`` for a drop, ...).

    Notes
    -----
    Outputs: the leg's contract variables (``LF.hip.angle`` ...), plus ``slider.z``
    (height of the hip axis, m) and ``slider.vz`` (m/s).
    """

    def __init__(self, *, leg: str = "LF", carried_mass: float = 10.0, **kwargs: Any) -> None:
        if leg not in LEGS:
            raise ConfigurationError(f"LegRig: leg must be one of {', '.join(LEGS)}, got {leg!r}")
        if not (math.isfinite(carried_mass) and carried_mass > 0.0):
            raise ConfigurationError(f"LegRig: carried_mass must be > 0 kg, got {carried_mass}")
        self._legs = (leg,)
        self.carried_mass = float(carried_mass)
        kwargs.setdefault("name", "LegRig")
        super().__init__(**kwargs)

    def _variables(self) -> list:
        return (leg_variables(self._legs)
                + [real("slider.z", "output", 0.0, "m", "height of the hip axis, world"),
                   real("slider.vz", "output", 0.0, "m/s", "vertical speed of the slider")]
                + local_variables(self._legs)
                + tunable_variables(self.params.actuator.hip_torque_limit,
                                    self.params.actuator.knee_torque_limit, self.friction))

    def _base_body(self) -> int:
        return self.slider

    def _build(self) -> None:
        x0 = self.start_x
        z0 = self.terrain.height(x0) + self._start_height()
        base_pos = np.array([x0, 0.0, z0])
        base_rot = np.eye(3)
        m = self.carried_mass
        inertia = eu.InertiaCuboid(density=m / (0.1 * 0.1 * 0.1), sideLengths=[0.1, 0.1, 0.1])
        self.slider = self.mbs.CreateRigidBody(inertia=inertia, referencePosition=base_pos,
                                               referenceRotationMatrix=base_rot,
                                               gravity=[0.0, 0.0, -self.gravity], show=False)
        self._bodies.append(self.slider)
        self.mbs.CreateGenericJoint(itemNumbers=[self.ground, self.slider],
                                    position=base_pos.tolist(), constrainedAxes=[1, 1, 0, 1, 1, 1],
                                    useGlobalFrame=True, show=False)
        leg = self._legs[0]
        arm = np.array([0.0, -0.016, 0.0])  # the knee motor sits beside the hip
        h = self._add_leg(leg, self.slider, base_pos, base_rot, np.zeros(3), arm)
        self._bodies += [b for b in (h.femur, h.arm, h.rod, h.tibia, h.foot) if b is not None]
        mb = self.mbs.AddMarker(eu.MarkerBodyRigid(bodyNumber=self.slider,
                                                   localPosition=[0.0, 0.0, 0.0]))
        self._base_load = self.mbs.AddLoad(eu.LoadTorqueVector(markerNumber=mb,
                                                               loadVector=[0.0, 0.0, 0.0],
                                                               bodyFixed=True))

    def _base_outputs(self, R: np.ndarray, w: np.ndarray) -> None:
        x, _, v, _ = self._body_frames.frame(self.slider)
        self._values[self._ref["slider.z"]] = x[2]
        self._values[self._ref["slider.vz"]] = v[2]
