"""The reduced Laelaps II in minimal coordinates, written out by hand (numpy, no Exudyn).

The same robot as ``LaelapsPlant(reduced=True)``: trunk (with the four transmission
arms lumped into it), and per leg a femur (with the rod lumped into it) and a tibia
(with the foot fused at its rest angle and the spring parts lumped into it); the
parallelogram is massless, so the knee motor drives the tibia's angle relative to the
trunk. The mass properties are the same numbers, combined the same way.

Coordinates (14): the trunk's centre of mass ``p`` (world, m) and rotation ``R``
(body to world), and per leg (LF, RF, LH, RH) the femur's and the tibia's link angles
relative to the trunk (rad, toe forward positive; the hip motor angle is the femur's,
the knee motor angle the tibia's plus ``LegParameters.line_offset``). Velocities (14):
the CoM velocity (world), the trunk's angular velocity (body frame) and the 8 angle
rates. The equations of motion are Kane's, ``M(q) du/dt = Q(q, u)``, assembled from
each body's velocity Jacobian (body-frame components). The joints are built into the
coordinates, so there are no constraints to solve.

Contact: a sphere at each toe against the terrain profile (exact sphere-polyline
distance), penalty stiffness and damping in the normal direction and regularised
Coulomb friction (linear below the friction zone), the same laws as the Exudyn plants.

Integration: linearly implicit Euler. The contact's stiffness, damping and friction
(the stiff terms: the friction law in its linear zone is a damper of mu N / zone,
about 3e4 N.s/m) are taken implicitly through their Jacobians; gravity, the motor
torques and the gyroscopic terms explicitly. One linear solve of size 14 per step.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from cosim.component import Component
from cosim.errors import ConfigurationError, StepFailed

from . import kane
from .laelaps import GRAVITY, LEGS, LaelapsParameters, LinkParameters, leg_forward_kinematics
from .leg import LINK_TO_BASE
from .quadruped import body_variables, leg_variables, local_variables
from .terrain import Terrain, make_terrain


class MassPart:
    """Mass, centre of mass and inertia about the centre of mass of a rigid part.

    Parameters
    ----------
    mass : float
        kg.
    com : array_like
        Centre of mass in the part's frame, m.
    inertia : array_like
        3x3 inertia about the centre of mass, kg.m^2.
    """

    def __init__(self, mass: float, com: Sequence[float], inertia: np.ndarray | None = None
                 ) -> None:
        self.mass = float(mass)
        self.com = np.asarray(com, dtype=float)
        self.inertia = np.zeros((3, 3)) if inertia is None else np.asarray(inertia, dtype=float)

    @classmethod
    def link(cls, link: LinkParameters) -> MassPart:
        """A link of the reference model."""
        return cls(link.mass, link.com, link.tensor())

    def moved(self, rotation: np.ndarray, offset: Sequence[float]) -> MassPart:
        """The same part with its frame turned by ``rotation`` and shifted by ``offset``."""
        return MassPart(self.mass, rotation @ self.com + np.asarray(offset, dtype=float),
                        rotation @ self.inertia @ rotation.T)

    def __add__(self, other: MassPart) -> MassPart:
        m = self.mass + other.mass
        c = (self.mass * self.com + other.mass * other.com) / m
        inertia = np.zeros((3, 3))
        for part in (self, other):
            d = part.com - c
            inertia += part.inertia + part.mass * (float(d @ d) * np.eye(3) - np.outer(d, d))
        return MassPart(m, c, inertia)


def _rot_z(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def reduced_masses(params: LaelapsParameters, rotor_inertia: bool = False
                   ) -> tuple[MassPart, MassPart, MassPart]:
    """Trunk (body frame), femur and tibia (link frames) of the reduced robot.

    The lumping is that of ``plant.leg`` for ``reduced=True``: arms into the trunk at the
    knee-motor axes, the rod into the femur at its mid-length, the spring parts and the
    foot (turned by the foot angle, at the ankle) into the tibia.
    """
    bp, lp, ap = params.body, params.leg, params.actuator
    trunk = MassPart(bp.mass, (bp.com_x, 0.0, 0.0), np.diag(bp.inertia))
    for leg in LEGS:
        trunk = trunk + MassPart(lp.arm.mass, bp.arm_position(leg))
    femur = MassPart.link(lp.femur) + MassPart(lp.rod.mass, (0.0, -0.125, 0.0))
    foot = MassPart.link(lp.foot) + MassPart(lp.spring_part_mass,
                                             (*lp.spring_foot_point_in_foot(), 0.0))
    tibia = (MassPart.link(lp.tibia)
             + MassPart(lp.spring_part_mass, (*lp.spring_tibia_point, 0.0))
             + foot.moved(_rot_z(lp.foot_angle), (*lp.ankle, 0.0)))
    if rotor_inertia:
        z = np.diag([0.0, 0.0, 1.0])
        femur.inertia = femur.inertia + ap.hip_gear_ratio ** 2 * ap.hip_rotor_inertia * z
        tibia.inertia = tibia.inertia + ap.knee_gear_ratio ** 2 * ap.knee_rotor_inertia * z
    return trunk, femur, tibia


class MinimalPlant(Component):
    """Laelaps II, reduced (rigid legs, massless parallelogram), in minimal coordinates.

    The same inputs and outputs as :class:`plant.LaelapsPlant` (names and units in
    ``shared/DESIGN.md``), so that a scenario swaps one for the other by its ``type``.
    ``<leg>.spring.extension`` and ``<leg>.ankle.angle`` stay 0: the foot is fused.

    Parameters
    ----------
    terrain : {"flat", "ramp", "ramps"} or Terrain
        As :class:`plant.LaelapsPlant`.
    ramp_angle_deg, ramp_angles_deg, ramp_start :
        As :class:`plant.LaelapsPlant`.
    reduced : bool
        Must be True (accepted so that a scenario of the reduced Exudyn plant swaps in
        by changing its type only).
    friction : float
        Coulomb coefficient mu. Default 1.2.
    contact_stiffness : float
        Normal penalty stiffness, N/m. Default 3e5.
    contact_damping : float
        Normal damping, N.s/m. Default 100.
    friction_zone : float
        Slip speed up to which friction grows linearly, m/s. Default 1e-2.
    rotor_inertia : bool
        Add the reflected rotor inertia to the femur and the tibia. Default off.
    motor_limits : bool
        Saturation and speed limits (Table I). Default on.
    internal_step : float
        Integration step, s; the communication step must be a whole multiple of it.
        Default 5e-4 (two steps per 1 ms control period; at 1 ms the open-loop trot
        drifts visibly more than the Exudyn plants do, docs/plant.md).
    gravity : float
        m/s^2. Default 9.81.
    start_hip, start_knee : float, optional
        Start motor angles, rad (default: the reference start pose).
    start_height : float
        Extra height of the start pose above touching the ground, m.
    start_x : float
        World x of the body reference point at the start, m.
    params : LaelapsParameters, optional
        Robot data.
    name : str, optional
        Instance name.
    """

    _legs: tuple[str, ...] = LEGS

    def __init__(self, *, terrain: str | Terrain = "flat", ramp_angle_deg: float = 10.0,
                 ramp_angles_deg: Sequence[float] | None = None, ramp_start: float = 0.6,
                 reduced: bool = True, friction: float | None = None,
                 contact_stiffness: float | None = None, contact_damping: float | None = None,
                 friction_zone: float | None = None, rotor_inertia: bool = False,
                 motor_limits: bool = True, internal_step: float = 5.0e-4,
                 gravity: float = GRAVITY, start_hip: float | None = None,
                 start_knee: float | None = None, start_height: float = 0.0,
                 start_x: float = 0.0, params: LaelapsParameters | None = None,
                 name: str | None = None) -> None:
        if not reduced:
            raise ConfigurationError("MinimalPlant is the reduced robot only: reduced must be "
                                     "true (use plant:LaelapsPlant for the full mechanism)")
        self.params = params or LaelapsParameters()
        c = self.params.contact
        self.friction = c.friction if friction is None else float(friction)
        self.contact_stiffness = c.stiffness if contact_stiffness is None else float(
            contact_stiffness)
        self.contact_damping = c.damping if contact_damping is None else float(contact_damping)
        self.friction_zone = c.friction_zone if friction_zone is None else float(friction_zone)
        for label, value in (("friction", self.friction), ("contact_damping",
                                                           self.contact_damping),
                             ("start_height", start_height)):
            if not (math.isfinite(value) and value >= 0.0):
                raise ConfigurationError(f"{label} must be a finite number >= 0, got {value}")
        for label, value in (("contact_stiffness", self.contact_stiffness),
                             ("friction_zone", self.friction_zone), ("gravity", gravity),
                             ("internal_step", internal_step)):
            if not (math.isfinite(value) and value > 0.0):
                raise ConfigurationError(f"{label} must be a finite number > 0, got {value}")
        self.reduced = True
        self.terrain_kind = terrain if isinstance(terrain, str) else "custom"
        self.terrain = terrain if isinstance(terrain, Terrain) else make_terrain(
            str(terrain), float(ramp_angle_deg), ramp_angles_deg, float(ramp_start))
        self.motor_limits = bool(motor_limits)
        self.rotor_inertia = bool(rotor_inertia)
        self.internal_step = float(internal_step)
        self.gravity = float(gravity)
        self.start_hip = self.params.start.hip if start_hip is None else float(start_hip)
        self.start_knee = self.params.start.knee if start_knee is None else float(start_knee)
        self.start_height = float(start_height)
        self.start_x = float(start_x)
        super().__init__(leg_variables(self._legs) + body_variables()
                         + local_variables(self._legs), model_name=name or type(self).__name__,
                         description="Laelaps II, reduced, in minimal coordinates (numba)")
        ref = self._ref
        self._in_refs = np.array([ref[f"{leg}.{j}.torque"] for leg in self._legs
                                  for j in ("hip", "knee")])
        self.legs = {leg: i for i, leg in enumerate(self._legs)}   # name -> index
        self._build()

    # ------------------------------------------------------------------ model
    def _build(self) -> None:
        bp, lp, ap = self.params.body, self.params.leg, self.params.actuator
        trunk, femur, tibia = reduced_masses(self.params, self.rotor_inertia)
        self.masses = (trunk, femur, tibia)
        self._com_local = trunk.com.copy()            # trunk CoM in the body frame, m
        self._offset = lp.line_offset
        self._hips = np.array([bp.hip_position(leg) for leg in self._legs]) - trunk.com
        n = len(self._legs)
        self._mass = np.concatenate([[trunk.mass], np.full(n, femur.mass),
                                     np.full(n, tibia.mass)])
        self._total_mass = float(self._mass.sum())
        model = np.zeros(kane.MODEL_SIZE)
        m = kane.MODEL
        model[m["mass"]] = self._mass
        model[m["trunk_I"]] = trunk.inertia.ravel()
        # link inertias at zero angle, in the body frame (link z = body -y)
        model[m["femur_I0"]] = (LINK_TO_BASE @ femur.inertia @ LINK_TO_BASE.T).ravel()
        model[m["tibia_I0"]] = (LINK_TO_BASE @ tibia.inertia @ LINK_TO_BASE.T).ravel()
        model[m["hips"]] = self._hips.ravel()
        model[m["femur_com"]] = femur.com
        model[m["tibia_com"]] = tibia.com
        model[m["toe2"]] = lp.toe_in_tibia()
        model[m["l1"]] = lp.femur_length
        model[m["gravity"]] = self.gravity
        model[m["half_width"]] = 0.5 * self.terrain.width
        model[m["radius"]] = lp.toe_radius
        model[m["k"]] = self.contact_stiffness
        model[m["c"]] = self.contact_damping
        model[m["mu"]] = self.friction
        model[m["zone"]] = self.friction_zone
        big = 1e300     # no limits: saturation at a value no torque reaches
        model[m["torque_limit"]] = np.tile([ap.hip_torque_limit, ap.knee_torque_limit], n) \
            if self.motor_limits else big
        model[m["speed_limit"]] = np.tile([ap.hip_speed_limit, ap.knee_speed_limit], n)
        model[m["speed_band"]] = ap.speed_band
        model[m["motor_limits"]] = 1.0 if self.motor_limits else 0.0
        model[m["knee_offset"]] = self._offset
        model[m["trunk_com"]] = trunk.com
        self._model = model
        self._terrain_xz = np.array([self.terrain.x, self.terrain.z], dtype=float)
        x0 = self.start_x
        slope = self.terrain.slope(x0)
        _, y = leg_forward_kinematics(self.start_hip, self.start_knee, lp)
        height = -y + lp.toe_radius + self.start_height
        base_pos = (np.array([x0, 0.0, self.terrain.height(x0)])
                    + self.terrain.normal(x0) * height)
        R0 = np.array([[math.cos(slope), 0.0, -math.sin(slope)], [0.0, 1.0, 0.0],
                       [math.sin(slope), 0.0, math.cos(slope)]])
        angles = np.tile([self.start_hip, self.start_knee - self._offset], n)
        initial = np.zeros(kane.STATE_SIZE)
        st = kane.STATE
        initial[st["p"]] = base_pos + R0 @ trunk.com
        initial[st["R"]] = R0.ravel()
        initial[st["ang"]] = angles
        self._initial = initial
        self._state = initial.copy()
        # views into the state, for the Python-side helpers
        self._p = self._state[st["p"]]
        self._R = self._state[st["R"]].reshape(3, 3)
        self._angles = self._state[st["ang"]]
        self._u = self._state[st["u"]]
        self._torque = np.zeros(2 * n)
        self._out = np.zeros(kane.OUT_SIZE)
        ref = self._ref
        self._out_refs = np.array(
            [ref[f"{leg}.{q}"] for leg in self._legs for q in (
                "hip.angle", "hip.velocity", "knee.angle", "knee.velocity", "toe.x", "toe.y",
                "toe.contact_force")]
            + [ref[f"body.{q}"] for q in ("x", "y", "z", "roll", "pitch", "yaw", "wx", "wy",
                                          "wz", "vx", "vy", "vz")]
            + [ref[f"{leg}.{j}.torque_applied"] for leg in self._legs for j in ("hip", "knee")])
        self._gap_slice = slice(len(self._out_refs), len(self._out_refs) + n)

    def _kinematics(self) -> tuple:
        m = kane.MODEL
        return kane.kinematics(self._R, self._angles, self._u,
                               self._model[m["hips"]].reshape(-1, 3), self._model[m["femur_com"]],
                               self._model[m["tibia_com"]], self._model[m["toe2"]],
                               float(self._model[m["l1"]][0]))

    # ------------------------------------------------------------------ outputs
    def _write_outputs(self) -> None:
        self._values[self._out_refs] = self._out[:len(self._out_refs)]

    # ------------------------------------------------------------------ stepping
    def _on_exit_initialization(self) -> None:
        self._torque = np.zeros(len(self._in_refs))
        kane.outputs(self._state, self._model, self._terrain_xz, self._torque, self._out)
        self._write_outputs()

    def _on_do_step(self, current_time: float, step_size: float) -> None:
        command = self._values[self._in_refs]
        if not np.all(np.isfinite(command)):
            bad = self.model_description.by_reference(
                int(self._in_refs[~np.isfinite(command)][0])).name
            raise StepFailed(self.instance_name, current_time, f"input {bad} is not finite")
        substeps = max(1, round(step_size / self.internal_step))
        if abs(substeps * self.internal_step - step_size) > 1e-9 * step_size:
            raise StepFailed(self.instance_name, current_time,
                             f"step {step_size} s is not a whole multiple of the internal "
                             f"step {self.internal_step} s")
        status = kane.step(self._state, command, self._model, self._terrain_xz,
                           step_size / substeps, substeps, self._out)
        if status != 0:
            raise StepFailed(self.instance_name, current_time,
                             "the state became NaN or inf (or the step's matrix singular)")
        self._write_outputs()
        self._torque = self._out[len(self._out_refs) - 8:len(self._out_refs)].copy()
        self._check_ground(current_time)

    def _check_ground(self, t: float) -> None:
        out = self._out
        if out[-1] < 0.0:
            body = self._p - self._R @ self._com_local
            raise StepFailed(self.instance_name, t,
                             f"the body went below the ground (z = {body[2]:.3f} m at x = "
                             f"{body[0]:.3f} m)")
        gaps = out[self._gap_slice]
        r = self.params.leg.toe_radius
        if gaps.min() < -0.5 * r:
            i = int(np.argmin(gaps))
            raise StepFailed(self.instance_name, t,
                             f"{self._legs[i]} toe sank {-gaps[i] * 1000:.1f} mm into the ground")

    # ------------------------------------------------------------------ state
    def _get_internal_state(self) -> Any:
        return (self._state.copy(), self._torque.copy(), self._out.copy())

    def _set_internal_state(self, internal: Any) -> None:
        if internal is not None:
            state, torque, out = internal
            self._state[:] = state
            self._torque = torque.copy()
            self._out[:] = out

    def _on_reset(self) -> None:
        self._state[:] = self._initial
        self._torque = np.zeros(len(self._in_refs))

    # ------------------------------------------------------------------ physics
    def body_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Body reference point (world, m) and rotation matrix (body to world)."""
        return self._p - self._R @ self._com_local, self._R.copy()

    def toe_positions(self) -> dict[str, np.ndarray]:
        """Toe centres (world), m, by leg."""
        toe = self._kinematics()[5]
        return {leg: self._p + self._R @ toe[i] for i, leg in enumerate(self._legs)}

    def centre_of_mass(self) -> np.ndarray:
        """Centre of mass of the whole robot (world), m."""
        S = self._kinematics()[0]
        return self._p + self._R @ (self._mass @ S) / self._total_mass

    def momentum(self) -> np.ndarray:
        """Linear momentum of the whole robot (world), kg.m/s."""
        J = self._kinematics()[1]
        vb = np.einsum("bik,k->bi", J[:, 0:3, :], self._u)
        return self._R @ (self._mass @ vb)

    def energy(self) -> dict[str, float]:
        """Mechanical energy, J: kinetic, gravity, contact penalty (no tendon here)."""
        S, J, *_, toe, _, _ = self._kinematics()
        u = self._u
        m, model = kane.MODEL, self._model
        inertia = kane.inertias(self._angles, model[m["trunk_I"]].reshape(3, 3),
                                model[m["femur_I0"]].reshape(3, 3),
                                model[m["tibia_I0"]].reshape(3, 3))
        vb = np.einsum("bik,k->bi", J[:, 0:3, :], u)
        wb = np.einsum("bik,k->bi", J[:, 3:6, :], u)
        kinetic = 0.5 * float(self._mass @ np.einsum("bi,bi->b", vb, vb)
                              + np.einsum("bi,bij,bj->", wb, inertia, wb))
        z = self._p[2] + S @ self._R[2]
        gravity = float(self.gravity * (self._mass @ z))
        r = self.params.leg.toe_radius
        contact = 0.0
        for pw in self._p + toe @ self._R.T:
            gap = self.terrain.closest(pw)[0] - r
            if gap < 0.0 and abs(pw[1]) <= 0.5 * self.terrain.width:
                contact += 0.5 * self.contact_stiffness * gap * gap
        total = kinetic + gravity + contact
        return {"kinetic": kinetic, "gravity": gravity, "contact": contact, "tendon": 0.0,
                "total": total}

    def skeleton(self) -> dict[str, np.ndarray]:
        """World points for drawing: per leg hip, knee, ankle, toe."""
        *_, toe, _, knee = self._kinematics()
        lp = self.params.leg
        out = {}
        for i, leg in enumerate(self._legs):
            a = self._angles[2 * i + 1]
            c, s = math.cos(a), math.sin(a)
            ankle = knee[i] + np.array([c * lp.ankle[0] - s * lp.ankle[1], 0.0,
                                        s * lp.ankle[0] + c * lp.ankle[1]])
            pts = np.array([self._hips[i], knee[i], ankle, toe[i]])
            out[leg] = self._p + pts @ self._R.T
        return out
