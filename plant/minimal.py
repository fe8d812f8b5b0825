"""Laelaps II in minimal coordinates, its equations written out by hand (numba, no Exudyn).

Two mechanisms, the same bodies and masses as the Exudyn plant's:

- ``reduced=True`` (default), as ``LaelapsPlant(reduced=True)``: trunk (with the four
  transmission arms lumped into it), and per leg a femur (with the rod lumped into it)
  and a tibia (with the foot fused at its rest angle and the spring parts lumped into
  it); the parallelogram is massless. 2 coordinates per leg, 14 in all.
- ``reduced=False``, as ``LaelapsPlant()``: per leg femur, transmission arm, rod, tibia
  and hinged foot with the tendon spring and its stops. The parallelogram needs no
  constraint: the arm turns with the tibia and the rod with the femur (the loop is a
  parallelogram), so the femur angle, the tibia angle and the ankle rotation are the
  coordinates. 3 per leg, 18 in all.

In both, the knee motor drives the tibia's angle relative to the trunk (through the
parallelogram), the hip motor the femur's. The equations, the contact and the integrator
are in :mod:`plant.kane`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from cosim.component import Component
from cosim.errors import ConfigurationError, StepFailed

from . import kane
from .kane import chain_row
from .laelaps import GRAVITY, LEGS, LaelapsParameters, LinkParameters, leg_forward_kinematics
from .leg_math import (
    LINK_TO_BASE,
    check_pose_offset,
    rot_z,
    tendon_energy,
    touchdown_shift,
    turned_attitude,
)
from .options import robot_options, with_torque_limits
from .terrain import RAMP_WIDTH, Terrain, make_terrain
from .variables import (
    body_variables,
    checked_payload,
    checked_tunables,
    leg_variables,
    local_variables,
    payload_variables,
    ramp_variable,
    tunable_variables,
)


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
             + foot.moved(rot_z(lp.foot_angle), (*lp.ankle, 0.0)))
    if rotor_inertia:
        z = np.diag([0.0, 0.0, 1.0])
        femur.inertia = femur.inertia + ap.hip_gear_ratio ** 2 * ap.hip_rotor_inertia * z
        tibia.inertia = tibia.inertia + ap.knee_gear_ratio ** 2 * ap.knee_rotor_inertia * z
    return trunk, femur, tibia


def full_masses(params: LaelapsParameters, rotor_inertia: bool = False) -> dict[str, MassPart]:
    """Trunk (body frame) and the five links of a full leg (link frames), as ``plant.leg``.

    The spring parts go with the tibia (at the tendon's tibia point) and the foot (at its
    foot point); the rotors, when on, with the femur (hip) and the arm (knee).
    """
    bp, lp, ap = params.body, params.leg, params.actuator
    parts = {
        "trunk": MassPart(bp.mass, (bp.com_x, 0.0, 0.0), np.diag(bp.inertia)),
        "femur": MassPart.link(lp.femur),
        "arm": MassPart.link(lp.arm),
        "rod": MassPart.link(lp.rod),
        "tibia": MassPart.link(lp.tibia) + MassPart(lp.spring_part_mass,
                                                    (*lp.spring_tibia_point, 0.0)),
        "foot": MassPart.link(lp.foot) + MassPart(lp.spring_part_mass,
                                                  (*lp.spring_foot_point_in_foot(), 0.0)),
    }
    if rotor_inertia:
        z = np.diag([0.0, 0.0, 1.0])
        parts["femur"].inertia = (parts["femur"].inertia
                                  + ap.hip_gear_ratio ** 2 * ap.hip_rotor_inertia * z)
        parts["arm"].inertia = (parts["arm"].inertia
                                + ap.knee_gear_ratio ** 2 * ap.knee_rotor_inertia * z)
    return parts


def _in_trunk(inertia: np.ndarray) -> np.ndarray:
    """A link-frame inertia in the trunk frame at zero link angle (link z = trunk -y)."""
    return LINK_TO_BASE @ inertia @ LINK_TO_BASE.T


def leg_chain(params: LaelapsParameters, leg: int, name: str, trunk_com: np.ndarray,
              parts: dict[str, MassPart], reduced: bool) -> tuple[list, list]:
    """Chain-table rows (bodies, then the toe point) of one leg; see ``plant.kane``."""
    bp, lp = params.body, params.leg
    hip = bp.hip_position(name) - trunk_com
    arm_base = bp.arm_position(name) - trunk_com
    knee_vec = (0.0, -lp.femur_length, 0.0)
    if reduced:
        femur, tibia = parts["femur"], parts["tibia"]
        bodies = [
            chain_row(femur.mass, _in_trunk(femur.inertia), hip, (0.0, (1, 0)),
                      [(femur.com, 0.0, (1, 0))], leg),
            chain_row(tibia.mass, _in_trunk(tibia.inertia), hip, (0.0, (0, 1)),
                      [(knee_vec, 0.0, (1, 0)), (tibia.com, 0.0, (0, 1))], leg),
        ]
        toe = chain_row(0.0, np.zeros((3, 3)), hip, (0.0, (0, 1)),
                        [(knee_vec, 0.0, (1, 0)), ((*lp.toe_in_tibia(), 0.0), 0.0, (0, 1))],
                        leg)
        return bodies, [toe]
    phi = lp.foot_angle
    ankle = (*lp.ankle, 0.0)
    crank = (*lp.crank, 0.0)
    f, a, r, t, ft = (parts[k] for k in ("femur", "arm", "rod", "tibia", "foot"))
    bodies = [
        chain_row(f.mass, _in_trunk(f.inertia), hip, (0.0, (1, 0, 0)),
                  [(f.com, 0.0, (1, 0, 0))], leg),
        chain_row(a.mass, _in_trunk(a.inertia), arm_base, (0.0, (0, 1, 0)),
                  [(a.com, 0.0, (0, 1, 0))], leg),
        chain_row(r.mass, _in_trunk(r.inertia), arm_base, (0.0, (1, 0, 0)),
                  [(crank, 0.0, (0, 1, 0)), (r.com, 0.0, (1, 0, 0))], leg),
        chain_row(t.mass, _in_trunk(t.inertia), hip, (0.0, (0, 1, 0)),
                  [(knee_vec, 0.0, (1, 0, 0)), (t.com, 0.0, (0, 1, 0))], leg),
        chain_row(ft.mass, _in_trunk(ft.inertia), hip, (phi, (0, 1, 1)),
                  [(knee_vec, 0.0, (1, 0, 0)), (ankle, 0.0, (0, 1, 0)),
                   (ft.com, phi, (0, 1, 1))], leg),
    ]
    toe = chain_row(0.0, np.zeros((3, 3)), hip, (phi, (0, 1, 1)),
                    [(knee_vec, 0.0, (1, 0, 0)), (ankle, 0.0, (0, 1, 0)),
                     ((*lp.toe_in_foot(), 0.0), phi, (0, 1, 1))], leg)
    return bodies, [toe]


class MinimalPlant(Component):
    """Laelaps II in minimal coordinates: the reduced or the full mechanism, no Exudyn.

    The same inputs, outputs, options and parameters as :class:`plant.LaelapsPlant`
    (names and units in docs/plant.md), so that a scenario swaps one for the other by its
    ``type``; on a single ramp also the tunable ``ramp_angle_deg``.
    With ``reduced=True`` ``<leg>.spring.extension`` and ``<leg>.ankle.angle`` stay 0:
    the foot is fused.

    Parameters
    ----------
    terrain : {"flat", "ramp", "ramps", "steps"} or Terrain
        As :class:`plant.LaelapsPlant`.
    ramp_angle_deg, ramp_angles_deg, ramp_start, platform_length, ramp_yaw_deg, \
ramp_width, step_height, step_length, step_count :
        As :class:`plant.LaelapsPlant`. With ``terrain="ramp"`` ``ramp_angle_deg`` is
        also the start of the tunable parameter ``ramp_angle_deg``: a change rebuilds the
        ramp from the same start platform, so a task may draw the slope per episode
        (the Exudyn plants build their ground once).
    reduced : bool
        True (default): femur and tibia per leg, the foot fused (9 bodies, 14
        coordinates). False: the full mechanism, femur, arm, rod, tibia and hinged foot
        with the tendon (21 bodies, 18 coordinates).
    friction : float
        Coulomb coefficient mu. Default 1.2. Also the start of the tunable parameter
        ``friction``, which may change between steps (a per-episode randomisation).
    contact_stiffness : float
        Normal penalty stiffness, N/m. Default 3e5.
    contact_damping : float
        Normal damping, N.s/m. Default 100.
    friction_zone : float
        Slip speed up to which friction grows linearly, m/s. Default 1e-2.
    rolling_toes : bool
        Friction acts on the slip of the toe sphere's contact point, which includes the
        spin of the body that carries the toe, as in the Exudyn plants' sphere-triangle
        contact (a toe that does not slip then rolls). Default False: the slip of the
        toe's centre (a point foot). The plant preset ``scenarios/plants/minimal.toml``
        sets it True, as the shipped policies were trained.
    spring_damping, spring_preload, stop_stiffness : float
        The tendon (full mechanism): damping N.s/m (default 100), preload N (default 0),
        stiffness of its stops N/m (default 2e5); as :class:`plant.LaelapsPlant`.
    rotor_inertia : bool
        Add the reflected rotor inertia (hip: femur; knee: tibia when reduced, arm when
        full). Default off.
    motor_limits : bool
        Saturation and speed limits (Table I). Default on.
    hip_torque_limit, knee_torque_limit : float, optional
        Torque saturation of the hip and knee motors, N.m. Default: the parameters'
        (50 each, Table I; the real robot's drives give 83.1 and 51.7). The
        controller clips its command separately (``pid.torque_limit``). They are also
        the start values of the tunable parameters ``hip_torque_limit`` and
        ``knee_torque_limit``, which may change between steps (a task's per-episode
        randomisation, ``[task.randomize_parameters]``).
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
        Robot data; its ``payload`` gives the start values of the tunable parameters
        ``payload_mass`` (kg) and ``payload_x``, ``payload_y``, ``payload_z`` (m, trunk
        frame, from the trunk's centre of mass): a point mass fixed to the trunk, 0 kg by
        default, which may change between steps (a chain-table row of its own, skipped
        while its mass is 0).
    name : str, optional
        Instance name.
    """

    _legs: tuple[str, ...] = LEGS

    def __init__(self, *, terrain: str | Terrain = "flat", ramp_angle_deg: float = 10.0,
                 ramp_angles_deg: Sequence[float] | None = None, ramp_start: float = 0.6,
                 platform_length: float = 1.0, ramp_yaw_deg: float = 0.0,
                 ramp_width: float = RAMP_WIDTH, step_height: float = 0.03,
                 step_length: float = 0.3, step_count: int = 5,
                 reduced: bool = True, friction: float | None = None,
                 contact_stiffness: float | None = None, contact_damping: float | None = None,
                 friction_zone: float | None = None, rolling_toes: bool = False,
                 spring_damping: float = 100.0,
                 spring_preload: float = 0.0, stop_stiffness: float = 2.0e5,
                 rotor_inertia: bool = False,
                 motor_limits: bool = True, hip_torque_limit: float | None = None,
                 knee_torque_limit: float | None = None, internal_step: float = 5.0e-4,
                 gravity: float = GRAVITY, start_hip: float | None = None,
                 start_knee: float | None = None, start_height: float = 0.0,
                 start_x: float = 0.0, params: LaelapsParameters | None = None,
                 name: str | None = None) -> None:
        self.params = with_torque_limits(params or LaelapsParameters(), hip_torque_limit,
                                         knee_torque_limit)
        (self.friction, self.contact_stiffness, self.contact_damping,
         self.friction_zone) = robot_options(
            self.params.contact, friction, contact_stiffness, contact_damping, friction_zone,
            spring_damping=spring_damping, spring_preload=spring_preload,
            stop_stiffness=stop_stiffness, start_height=start_height, gravity=gravity,
            internal_step=internal_step)
        self.reduced = bool(reduced)
        self.rolling_toes = bool(rolling_toes)
        self.spring_damping = float(spring_damping)
        self.spring_preload = float(spring_preload)
        self.stop_stiffness = float(stop_stiffness)
        self.terrain_kind = terrain if isinstance(terrain, str) else "custom"
        self._terrain_options = {
            "ramp_start": float(ramp_start), "platform_length": platform_length,
            "ramp_yaw_deg": ramp_yaw_deg, "ramp_width": ramp_width}
        self.terrain = terrain if isinstance(terrain, Terrain) else make_terrain(
            str(terrain), float(ramp_angle_deg), ramp_angles_deg,
            step_height=step_height, step_length=step_length, step_count=step_count,
            **self._terrain_options)
        # one ramp: its slope is a tunable parameter too (a per-episode draw)
        self._ramp_angle = float(ramp_angle_deg) if self.terrain_kind == "ramp" else None
        self.motor_limits = bool(motor_limits)
        self.rotor_inertia = bool(rotor_inertia)
        self.internal_step = float(internal_step)
        self.gravity = float(gravity)
        self.start_hip = self.params.start.hip if start_hip is None else float(start_hip)
        self.start_knee = self.params.start.knee if start_knee is None else float(start_knee)
        self.start_height = float(start_height)
        self.start_x = float(start_x)
        ap, pp = self.params.actuator, self.params.payload
        super().__init__(leg_variables(self._legs) + body_variables()
                         + local_variables(self._legs)
                         + tunable_variables(ap.hip_torque_limit, ap.knee_torque_limit,
                                             self.friction)
                         + payload_variables(pp.mass, pp.position)
                         + ([] if self._ramp_angle is None
                            else [ramp_variable(self._ramp_angle)]),
                         model_name=name or type(self).__name__,
                         description="Laelaps II, reduced, in minimal coordinates (numba)")
        ref = self._ref
        self._in_refs = np.array([ref[f"{leg}.{j}.torque"] for leg in self._legs
                                  for j in ("hip", "knee")])
        self.legs = {leg: i for i, leg in enumerate(self._legs)}   # name -> index
        self._build()

    # ------------------------------------------------------------------ model
    def _build(self) -> None:
        bp, lp, ap = self.params.body, self.params.leg, self.params.actuator
        n = len(self._legs)
        if self.reduced:
            trunk, femur, tibia = reduced_masses(self.params, self.rotor_inertia)
            parts = {"trunk": trunk, "femur": femur, "tibia": tibia}
        else:
            parts = full_masses(self.params, self.rotor_inertia)
            trunk = parts["trunk"]
        self._com_local = trunk.com.copy()            # trunk CoM in the body frame, m
        self._offset = lp.line_offset
        self._hips = np.array([bp.hip_position(leg) for leg in self._legs]) - trunk.com
        nc = 2 if self.reduced else 3
        self._nc = nc
        bodies = [kane.chain_row(trunk.mass, trunk.inertia, np.zeros(3), (0.0, ()), [], -1),
                  kane.chain_row(0.0, np.zeros((3, 3)), np.zeros(3), (0.0, ()), [], -1)]
        self._payload_row = 1                          # the payload: a point on the trunk
        toes = []
        for i, leg in enumerate(self._legs):
            b, t = leg_chain(self.params, i, leg, trunk.com, parts, self.reduced)
            bodies += b
            toes += t
        self._chain = np.array(bodies + toes)
        self._mass = self._chain[:len(bodies), 0].copy()
        self._total_mass = float(self._mass.sum())
        model = np.zeros(kane.MODEL_SIZE)
        m = kane.MODEL
        model[m["gravity"]] = self.gravity
        model[m["half_width"]] = 0.5 * self.terrain.width
        model[m["radius"]] = lp.toe_radius
        model[m["k"]] = self.contact_stiffness
        model[m["c"]] = self.contact_damping
        model[m["mu"]] = self.friction
        model[m["zone"]] = self.friction_zone
        model[m["rolling_toes"]] = 1.0 if self.rolling_toes else 0.0
        if self.terrain.turned:
            model[m["terrain_cos"]] = math.cos(self.terrain.heading)
            model[m["terrain_sin"]] = math.sin(self.terrain.heading)
            model[m["terrain_origin"]] = self.terrain.origin
        model[m["knee_offset"]] = self._offset
        model[m["motor_limits"]] = 1.0 if self.motor_limits else 0.0
        model[m["speed_band"]] = ap.speed_band
        big = 1e300     # no limits: saturation at a value no torque reaches
        model[m["torque_limit"]] = np.tile([ap.hip_torque_limit, ap.knee_torque_limit], n) \
            if self.motor_limits else big
        model[m["speed_limit"]] = np.tile([ap.hip_speed_limit, ap.knee_speed_limit], n)
        model[m["trunk_com"]] = trunk.com
        model[m["coordinates_per_leg"]] = nc
        model[m["hips"]] = self._hips.ravel()
        model[m["tendon_tibia_point"]] = lp.spring_tibia_point
        model[m["ankle"]] = lp.ankle
        model[m["tendon_foot_point"]] = lp.spring_foot_point_in_foot()
        model[m["foot_angle"]] = lp.foot_angle
        model[m["tendon_free_length"]] = lp.spring_free_length
        model[m["tendon_k"]] = lp.spring_stiffness
        model[m["tendon_stop_k"]] = self.stop_stiffness
        model[m["tendon_stroke"]] = lp.spring_stroke
        model[m["tendon_preload"]] = self.spring_preload
        model[m["tendon_damping"]] = self.spring_damping
        self._model = model
        self._terrain_xz = np.array([self.terrain.x, self.terrain.z], dtype=float)
        x0 = self.start_x
        _, y = leg_forward_kinematics(self.start_hip, self.start_knee, lp)
        height = -y + lp.toe_radius + self.start_height
        base_pos = (np.array([x0, 0.0, self.terrain.height(x0)])
                    + self.terrain.normal(x0) * height)
        R0 = self.terrain.surface_rotation(x0)
        angles = np.tile([self.start_hip, self.start_knee - self._offset, 0.0][:nc], n)
        nq = n * nc
        initial = np.zeros(kane.state_size(nc))
        initial[0:3] = base_pos + R0 @ trunk.com
        initial[3:12] = R0.ravel()
        initial[12:12 + nq] = angles
        self._initial = initial
        self._state = initial.copy()
        # views into the state, for the Python-side helpers
        self._p = self._state[0:3]
        self._R = self._state[3:12].reshape(3, 3)
        self._angles = self._state[12:12 + nq]
        self._u = self._state[12 + nq:]
        self._out = np.zeros(kane.OUT_SIZE)
        self._substeps: dict[float, int] = {}
        ref = self._ref
        self._out_refs = np.array(
            [ref[f"{leg}.{q}"] for leg in self._legs for q in (
                "hip.angle", "hip.velocity", "knee.angle", "knee.velocity", "toe.x", "toe.y",
                "toe.contact_force", "spring.extension", "ankle.angle")]
            + [ref[f"body.{q}"] for q in ("x", "y", "z", "roll", "pitch", "yaw", "wx", "wy",
                                          "wz", "vx", "vy", "vz")]
            + [ref[f"{leg}.{j}.torque_applied"] for leg in self._legs for j in ("hip", "knee")])
        self._gap_slice = slice(len(self._out_refs), len(self._out_refs) + n)

    def _kinematics(self) -> tuple:
        """Chain-row points, joint Jacobians, ... and frame angles (``kane.kinematics``)."""
        return kane.kinematics(self._R, self._angles, self._u, self._chain, self._nc)

    def _jacobians(self) -> np.ndarray:
        """Full velocity Jacobians of every chain row (``kane.jacobians``)."""
        S, Jq, wq, *_ = self._kinematics()
        return kane.jacobians(self._R, S, Jq, wq, self._chain, self._nc)

    # ------------------------------------------------------------------ outputs
    def _write_outputs(self) -> None:
        self._values[self._out_refs] = self._out[:len(self._out_refs)]

    # ------------------------------------------------------------------ stepping
    def _on_tune(self) -> None:
        limits, mu = checked_tunables(self._values, self._ref)
        mass, position = checked_payload(self._values, self._ref)
        if self.motor_limits:
            self._model[kane.MODEL["torque_limit"]] = np.tile(limits, len(self._legs))
        self._model[kane.MODEL["mu"]] = mu
        self._set_payload(mass, position)
        if self._ramp_angle is not None:
            angle = float(self._values[self._ref["ramp_angle_deg"]])
            if angle != self._ramp_angle:
                self._set_ramp_angle(angle)

    def _set_ramp_angle(self, angle: float) -> None:
        """Rebuild the single ramp at ``angle`` (deg) from the same start platform: the
        robot's start pose and the platform it stands on stay.

        Raises
        ------
        ConfigurationError
            An angle that is not finite or not within +-45 deg (the terrain's check).
        """
        if not math.isfinite(angle):
            raise ConfigurationError(f"ramp_angle_deg must be a finite number, got {angle!r}")
        self.terrain = make_terrain("ramp", angle, **self._terrain_options)
        self._terrain_xz = np.array([self.terrain.x, self.terrain.z], dtype=float)
        self._ramp_angle = angle

    def _set_payload(self, mass: float, position: np.ndarray) -> None:
        """Put the payload ``mass`` (kg) at ``position`` (m, trunk frame, from the trunk's
        centre of mass) into its chain-table row."""
        row = self._chain[self._payload_row]
        row[0] = mass
        row[10:13] = position
        self._mass[self._payload_row] = mass
        self._total_mass = float(self._mass.sum())

    @property
    def total_mass(self) -> float:
        """Mass of the whole robot, payload included, kg."""
        return self._total_mass

    def offset_pose(self, height: float = 0.0, roll: float = 0.0, pitch: float = 0.0,
                    yaw: float = 0.0) -> None:
        """Move the robot, at rest, to another start pose: turned and lifted as a whole.

        As :meth:`plant.LaelapsPlant.offset_pose`: the trunk rotation becomes
        ``Rz(yaw) R Ry(pitch) Rx(roll)`` about the trunk's centre of mass, then the robot
        moves vertically until its lowest toe sphere is ``height`` (m, >= 0) above the
        terrain; the joint angles stay.

        Raises
        ------
        ConfigurationError
            A value out of range, or a robot that is moving.
        """
        check_pose_offset(height, roll, pitch, yaw,
                          float(np.max(np.abs(self._u), initial=0.0)))
        turned = turned_attitude(self._R, roll, pitch, yaw)
        toes = self._p + self._toe_points() @ turned.T
        lift = touchdown_shift(toes, self.terrain, self.params.leg.toe_radius, height)
        self._R[:, :] = turned
        self._p[2] += lift
        b = kane.OUT_PER_LEG * len(self._legs)
        torque = self._out[b + 12:b + 20].copy()
        kane.outputs(self._state, self._model, self._chain, self._terrain_xz, torque,
                     self._out)
        self._write_outputs()

    def _on_exit_initialization(self) -> None:
        self._on_tune()     # parameters set before initialisation
        kane.outputs(self._state, self._model, self._chain, self._terrain_xz,
                     np.zeros(len(self._in_refs)), self._out)     # no torque applied yet
        self._write_outputs()

    def _on_do_step(self, current_time: float, step_size: float) -> None:
        substeps = self._substeps.get(step_size)
        if substeps is None:
            substeps = max(1, round(step_size / self.internal_step))
            if abs(substeps * self.internal_step - step_size) > 1e-9 * step_size:
                raise StepFailed(self.instance_name, current_time,
                                 f"step {step_size} s is not a whole multiple of the internal "
                                 f"step {self.internal_step} s")
            self._substeps[step_size] = substeps
        command = self._values[self._in_refs]
        status = kane.step(self._state, command, self._model, self._chain, self._terrain_xz,
                           step_size / substeps, substeps, self._out)
        if status == 2:
            bad = self.model_description.by_reference(
                int(self._in_refs[~np.isfinite(command)][0])).name
            raise StepFailed(self.instance_name, current_time, f"input {bad} is not finite")
        if status == 1:
            raise StepFailed(self.instance_name, current_time, kane.STATUS[1])
        self._write_outputs()
        if status:
            self._ground_failure(current_time)

    def _ground_failure(self, t: float) -> None:
        """Raise StepFailed for a body below the ground or a toe sunk into it."""
        out = self._out
        if out[-1] < 0.0:
            body = self._p - self._R @ self._com_local
            raise StepFailed(self.instance_name, t,
                             f"the body went below the ground (z = {body[2]:.3f} m at x = "
                             f"{body[0]:.3f} m)")
        gaps = out[self._gap_slice]
        i = int(np.argmin(gaps))
        raise StepFailed(self.instance_name, t,
                         f"{self._legs[i]} toe sank {-gaps[i] * 1000:.1f} mm into the ground")

    # ------------------------------------------------------------------ state
    def _get_internal_state(self) -> Any:
        return (self._state.copy(), self._out.copy())

    def _set_internal_state(self, internal: Any) -> None:
        if internal is not None:
            state, out = internal
            self._state[:] = state
            self._out[:] = out

    def _on_reset(self) -> None:
        self._state[:] = self._initial

    # ------------------------------------------------------------------ physics
    def body_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Body reference point (world, m) and rotation matrix (body to world)."""
        return self._p - self._R @ self._com_local, self._R.copy()

    def _toe_points(self) -> np.ndarray:
        """Toe centres relative to the trunk CoM, trunk frame (4 x 3), m."""
        return self._kinematics()[0][-len(self._legs):]

    def toe_positions(self) -> dict[str, np.ndarray]:
        """Toe centres (world), m, by leg."""
        toe = self._toe_points()
        return {leg: self._p + self._R @ toe[i] for i, leg in enumerate(self._legs)}

    def centre_of_mass(self) -> np.ndarray:
        """Centre of mass of the whole robot (world), m."""
        S = self._kinematics()[0][:len(self._mass)]
        return self._p + self._R @ (self._mass @ S) / self._total_mass

    def momentum(self) -> np.ndarray:
        """Linear momentum of the whole robot (world), kg.m/s."""
        J = self._jacobians()[:len(self._mass)]
        vb = np.einsum("bik,k->bi", J[:, 0:3, :], self._u)
        return self._R @ (self._mass @ vb)

    def energy(self) -> dict[str, float]:
        """Mechanical energy, J: kinetic, gravity, contact penalty, tendon (and stops)."""
        S, Jq, wq, *_, angle = self._kinematics()
        J = kane.jacobians(self._R, S, Jq, wq, self._chain, self._nc)
        nb = len(self._mass)
        S, J = S[:nb], J[:nb]
        u = self._u
        inertia = kane.inertias(self._chain[:nb], angle[:nb])
        vb = np.einsum("bik,k->bi", J[:, 0:3, :], u)
        wb = np.einsum("bik,k->bi", J[:, 3:6, :], u)
        kinetic = 0.5 * float(self._mass @ np.einsum("bi,bi->b", vb, vb)
                              + np.einsum("bi,bij,bj->", wb, inertia, wb))
        z = self._p[2] + S @ self._R[2]
        gravity = float(self.gravity * (self._mass @ z))
        r = self.params.leg.toe_radius
        contact = 0.0
        for pw in self.toe_positions().values():
            gap = self.terrain.closest(pw)[0] - r
            if gap < 0.0 and self.terrain.within(pw):
                contact += 0.5 * self.contact_stiffness * gap * gap
        tendon = 0.0
        if not self.reduced:
            for i in range(len(self._legs)):
                e = kane.tendon(float(self._angles[3 * i + 2]), 0.0, self._model)[3]
                tendon += tendon_energy(e, self.params.leg, self.spring_preload,
                                        self.stop_stiffness)
        total = kinetic + gravity + contact + tendon
        return {"kinetic": kinetic, "gravity": gravity, "contact": contact, "tendon": tendon,
                "total": total}

    def skeleton(self) -> dict[str, np.ndarray]:
        """World points for drawing: per leg hip, knee, ankle, toe."""
        lp = self.params.leg
        toe = self._toe_points()
        out = {}
        for i, leg in enumerate(self._legs):
            ah, at = self._angles[self._nc * i], self._angles[self._nc * i + 1]
            knee = self._hips[i] + lp.femur_length * np.array([math.sin(ah), 0.0,
                                                               -math.cos(ah)])
            c, s = math.cos(at), math.sin(at)
            ankle = knee + np.array([c * lp.ankle[0] - s * lp.ankle[1], 0.0,
                                     s * lp.ankle[0] + c * lp.ankle[1]])
            pts = np.array([self._hips[i], knee, ankle, toe[i]])
            out[leg] = self._p + pts @ self._R.T
        return out
