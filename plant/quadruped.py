"""The whole Laelaps II on its terrain, as a co-simulation component (``LaelapsPlant``)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import exudyn as exu
import exudyn.utilities as eu
import numpy as np

from cosim.component import Component
from cosim.errors import ConfigurationError, StepFailed

from .actuator import applied_torque
from .contact import add_sphere_terrain_pairs
from .engine import IncrementalSolver, SolverOptions, StepError
from .laelaps import GRAVITY, LEGS, LaelapsParameters, leg_forward_kinematics
from .leg import LegHandles, LegOptions, build_leg, rot_link
from .leg_math import check_pose_offset, tendon_energy, touchdown_shift, turned_attitude
from .options import robot_options, with_torque_limits
from .readout import BodyFrames
from .terrain import RAMP_WIDTH, Terrain, make_terrain
from .variables import (
    body_variables,
    checked_payload,
    checked_tunables,
    leg_variables,
    local_variables,
    payload_variables,
    tunable_variables,
)

OVT = exu.OutputVariableType


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product of two 3-vectors (numpy's general version costs ~40 us a call)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


def euler_zyx(R: np.ndarray) -> tuple[float, float, float]:
    """Roll, pitch, yaw (rad), intrinsic z-y-x, of a body-to-world rotation matrix."""
    yaw = math.atan2(R[1, 0], R[0, 0])
    pitch = math.asin(max(-1.0, min(1.0, -R[2, 0])))
    roll = math.atan2(R[2, 1], R[2, 2])
    return roll, pitch, yaw


class ExudynLegged(Component):
    """Shared machinery of the robot and the rig: options, solver, stepping, outputs.

    Subclasses build the model in ``_build`` and read the base body in ``_base_outputs``.
    """

    _legs: tuple[str, ...] = LEGS

    def __init__(self, *, terrain: str | Terrain = "flat", ramp_angle_deg: float = 10.0,
                 ramp_angles_deg: Sequence[float] | None = None, ramp_start: float = 0.6,
                 platform_length: float = 1.0, ramp_yaw_deg: float = 0.0,
                 ramp_width: float = RAMP_WIDTH, step_height: float = 0.03,
                 step_length: float = 0.3, step_count: int = 5,
                 reduced: bool = False, friction: float | None = None,
                 contact_stiffness: float | None = None, contact_damping: float | None = None,
                 friction_zone: float | None = None, spring_damping: float = 100.0,
                 spring_preload: float = 0.0, stop_stiffness: float = 2.0e5,
                 rotor_inertia: bool = False, motor_limits: bool = True,
                 hip_torque_limit: float | None = None,
                 knee_torque_limit: float | None = None,
                 symbolic_tendon: bool = True,
                 internal_step: float = 5.0e-4, spectral_radius: float = 0.8,
                 modified_newton: bool = True, sparse: bool = True, threads: int = 1,
                 newton_contractivity: float = 0.5, newton_modified_iterations: int = 8,
                 newton_tolerance: float = 1.0e-8, loads_jacobian: bool = True,
                 gravity: float = GRAVITY, start_hip: float | None = None,
                 start_knee: float | None = None, start_height: float = 0.0,
                 contact_model: str = "pairs", start_x: float = 0.0,
                 params: LaelapsParameters | None = None, name: str | None = None) -> None:
        self.start_x = float(start_x)
        self.terrain_kind = terrain if isinstance(terrain, str) else "custom"
        self.ramp_angle_deg = float(ramp_angle_deg)
        self.ramp_angles_deg = list(ramp_angles_deg) if ramp_angles_deg else None
        self.params = with_torque_limits(params or LaelapsParameters(), hip_torque_limit,
                                         knee_torque_limit)
        if contact_model not in ("pairs", "general"):
            raise ConfigurationError(
                f"contact_model must be 'pairs' or 'general', got {contact_model!r}")
        self.contact_model = contact_model
        (self.friction, self.contact_stiffness, self.contact_damping,
         self.friction_zone) = robot_options(
            self.params.contact, friction, contact_stiffness, contact_damping, friction_zone,
            spring_damping=spring_damping, spring_preload=spring_preload,
            stop_stiffness=stop_stiffness, start_height=start_height, gravity=gravity)
        self.terrain = terrain if isinstance(terrain, Terrain) else make_terrain(
            str(terrain), float(ramp_angle_deg), ramp_angles_deg, float(ramp_start),
            platform_length=platform_length, ramp_yaw_deg=ramp_yaw_deg, ramp_width=ramp_width,
            step_height=step_height, step_length=step_length, step_count=step_count)
        self.leg_options = LegOptions(reduced=bool(reduced), spring_damping=float(spring_damping),
                                      spring_preload=float(spring_preload),
                                      stop_stiffness=float(stop_stiffness),
                                      rotor_inertia=bool(rotor_inertia),
                                      symbolic=bool(symbolic_tendon))
        self.reduced = bool(reduced)
        self.motor_limits = bool(motor_limits)
        self.solver_options = SolverOptions(internal_step=float(internal_step),
                                            spectral_radius=float(spectral_radius),
                                            modified_newton=bool(modified_newton),
                                            sparse=bool(sparse), threads=int(threads),
                                            modified_newton_contractivity=float(
                                                newton_contractivity),
                                            max_modified_newton_iterations=int(
                                                newton_modified_iterations),
                                            newton_tolerance=float(newton_tolerance),
                                            loads_jacobian=bool(loads_jacobian))
        self.solver_options.check()
        self.gravity = float(gravity)
        self.start_hip = self.params.start.hip if start_hip is None else float(start_hip)
        self.start_knee = self.params.start.knee if start_knee is None else float(start_knee)
        self.start_height = float(start_height)
        super().__init__(self._variables(), model_name=name or type(self).__name__,
                         description="Laelaps II multibody model (Exudyn)")
        a = self.params.actuator
        n = len(self._legs)
        self._torque_limit = np.tile([a.hip_torque_limit, a.knee_torque_limit], n)
        self._contact_friction = self.friction     # what the contact objects hold
        self._speed_limit = np.tile([a.hip_speed_limit, a.knee_speed_limit], n)
        self._in_refs = np.array([self._ref[f"{leg}.{j}.torque"] for leg in self._legs
                                  for j in ("hip", "knee")])
        self._vel_refs = np.array([self._ref[f"{leg}.{j}.velocity"] for leg in self._legs
                                   for j in ("hip", "knee")])
        self._applied_refs = np.array([self._ref[f"{leg}.{j}.torque_applied"]
                                       for leg in self._legs for j in ("hip", "knee")])
        self._build_system()

    # ------------------------------------------------------------------ model
    def _build_system(self) -> None:
        self.SC = exu.SystemContainer()
        self.mbs = self.SC.AddSystem()
        self.ground = self.mbs.CreateGround(show=False)
        self.legs: dict[str, LegHandles] = {}
        self._bodies: list[int] = []
        self._build()
        self._add_contact()
        self.mbs.Assemble()
        sd = self.mbs.systemData
        self._ltg = {b: np.asarray(sd.GetNodeLTGODE2(self.mbs.GetObject(b)["nodeNumber"]))
                     for b in self._bodies}
        self._q_ref = np.asarray(sd.GetODE2Coordinates(
            configuration=exu.ConfigurationType.Reference))
        self._body_frames = BodyFrames(self._ltg, self._q_ref)
        self._readout_plan()
        self._solver = IncrementalSolver(self.mbs, self.solver_options)
        self._initial_state = [np.array(v, copy=True)
                               for v in self.mbs.systemData.GetSystemState()]
        self._fk_check()

    def _build(self) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def _variables(self) -> list:
        a = self.params.actuator
        return (leg_variables(self._legs) + body_variables() + local_variables(self._legs)
                + tunable_variables(a.hip_torque_limit, a.knee_torque_limit, self.friction))

    def _add_leg(self, leg: str, base: int, base_position: np.ndarray, base_rotation: np.ndarray,
                 hip_local: np.ndarray, arm_local: np.ndarray) -> LegHandles:
        handles = build_leg(self.mbs, leg, base, base_position, base_rotation, hip_local,
                            arm_local, self.start_hip, self.start_knee, self.params.leg,
                            self.params.actuator, self.leg_options,
                            np.array([0.0, 0.0, -self.gravity]))
        self.legs[leg] = handles
        return handles

    def _start_height(self) -> float:
        """Hip-axis height above the ground for the start pose (toe spheres touching), m."""
        _, y = leg_forward_kinematics(self.start_hip, self.start_knee, self.params.leg)
        return -y + self.params.leg.toe_radius + self.start_height

    def _add_contact(self) -> None:
        if self.contact_model == "pairs":
            self._add_contact_pairs()
            return
        gc = self.mbs.AddGeneralContact()
        gc.verboseMode = 0
        gc.frictionProportionalZone = self.friction_zone
        gc.excludeDuplicatedTrigSphereContactPoints = True
        gc.keepContactWhilePenetrating = True
        gc.SetFrictionPairings(np.array([[self.friction]]))
        points, triangles = self.terrain.mesh()
        pts = np.array(points)
        lo = pts.min(axis=0) - np.array([0.5, 0.5, 1.0])
        hi = pts.max(axis=0) + np.array([0.5, 0.5, 2.0])
        gc.SetSearchTreeCellSize(numberOfCells=[max(2, len(self.terrain.x)), 2, 1])
        gc.SetSearchTreeBox(lo.tolist(), hi.tolist())
        mg = self.mbs.AddMarker(eu.MarkerBodyRigid(bodyNumber=self.ground,
                                                   localPosition=[0.0, 0.0, 0.0]))
        # Exudyn puts the two stiffnesses in series and the two dampers in parallel:
        # give each side twice the stiffness and half the damping of the contact
        k_side, d_side = 2.0 * self.contact_stiffness, 0.5 * self.contact_damping
        gc.AddTrianglesRigidBodyBased(rigidBodyMarkerIndex=mg,
                                      contactStiffness=k_side, contactDamping=d_side,
                                      frictionMaterialIndex=0, pointList=points,
                                      triangleList=triangles, staticTriangles=True)
        r = self.params.leg.toe_radius
        for h in self.legs.values():
            gc.AddSphereWithMarker(h.toe_marker, radius=r, contactStiffness=k_side,
                                   contactDamping=d_side, frictionMaterialIndex=0)
        self.contact = gc

    def _add_contact_pairs(self) -> None:
        """One ObjectContactSphereTriangle per toe and ground triangle (faces, chosen edges)."""
        mg = self.mbs.AddMarker(eu.MarkerBodyRigid(bodyNumber=self.ground,
                                                   localPosition=[0.0, 0.0, 0.0]))
        self.contact = []
        for h in self.legs.values():
            self.contact += add_sphere_terrain_pairs(
                self.mbs, h.toe_marker, mg, self.terrain, self.params.leg.toe_radius,
                self.friction, self.friction_zone, self.contact_stiffness, self.contact_damping)

    def _fk_check(self) -> None:
        """The built leg must put the toe where the closed-form kinematics says."""
        for leg in self.legs:
            x, y = self.toe_in_leg_plane(leg)
            xe, ye = leg_forward_kinematics(self.start_hip, self.start_knee, self.params.leg)
            if abs(x - xe) > 1e-9 or abs(y - ye) > 1e-9:  # pragma: no cover - a model bug
                raise RuntimeError(f"{leg}: built toe ({x}, {y}) differs from FK ({xe}, {ye})")

    # ------------------------------------------------------------------ reading
    def _rot(self, body: int) -> np.ndarray:
        return np.asarray(self.mbs.GetObjectOutputBody(body, OVT.RotationMatrix,
                                                       localPosition=[0.0, 0.0, 0.0])).reshape(3, 3)

    def _omega(self, body: int) -> np.ndarray:
        return np.asarray(self.mbs.GetObjectOutputBody(body, OVT.AngularVelocity,
                                                       localPosition=[0.0, 0.0, 0.0]))

    def _pos(self, body: int, local: Sequence[float] = (0.0, 0.0, 0.0)) -> np.ndarray:
        return np.asarray(self.mbs.GetObjectOutputBody(body, OVT.Position,
                                                       localPosition=list(local)))

    def _vel(self, body: int, local: Sequence[float] = (0.0, 0.0, 0.0)) -> np.ndarray:
        return np.asarray(self.mbs.GetObjectOutputBody(body, OVT.Velocity,
                                                       localPosition=list(local)))

    def _frames(self) -> dict[int, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
        """Position, rotation, velocity and angular velocity (world) of every body's frame."""
        self._update_frames()
        return {b: self._body_frames.frame(b) for b in self._body_frames.bodies}

    def _update_frames(self) -> None:
        sd = self.mbs.systemData
        self._body_frames.update(np.asarray(sd.GetODE2Coordinates()),
                                 np.asarray(sd.GetODE2Coordinates_t()))

    def _readout_plan(self) -> None:
        """Body rows, local vectors and value references of the per-leg outputs."""
        row = self._body_frames.row
        legs = list(self.legs.values())
        names = list(self.legs)
        ref = self._ref
        self._rows_base = row[self._base_body()]
        self._rows_femur = np.array([row[h.femur] for h in legs])
        self._rows_knee = np.array([row[h.knee_body] for h in legs])
        self._rows_toe = np.array([row[h.toe_body] for h in legs])
        self._toe_local = np.array([h.toe_local for h in legs], dtype=float)
        self._hip_local = np.array([h.hip_local for h in legs], dtype=float)
        self._knee_offset = np.array([h.knee_offset for h in legs], dtype=float)
        self._link_to_base_t = rot_link(0.0).T

        def refs(q: str, which=names) -> np.ndarray:
            return np.array([ref[f"{leg}.{q}"] for leg in which], dtype=int)

        self._refs_hip_angle, self._refs_knee_angle = refs("hip.angle"), refs("knee.angle")
        self._refs_hip_vel, self._refs_knee_vel = refs("hip.velocity"), refs("knee.velocity")
        self._refs_toe_x, self._refs_toe_y = refs("toe.x"), refs("toe.y")
        self._refs_contact = refs("toe.contact_force")
        sprung = [leg for leg, h in self.legs.items() if h.spring is not None]
        self._rows_tibia = np.array([row[self.legs[leg].tibia] for leg in sprung], dtype=int)
        self._rows_foot = np.array([row[self.legs[leg].foot] for leg in sprung], dtype=int)
        self._spring_tibia = np.array([self.legs[leg].spring_tibia_local for leg in sprung],
                                      dtype=float).reshape(-1, 3)
        self._spring_foot = np.array([self.legs[leg].spring_foot_local for leg in sprung],
                                     dtype=float).reshape(-1, 3)
        self._refs_spring = refs("spring.extension", sprung)
        self._refs_ankle = refs("ankle.angle", sprung)

    def _link_angles(self, R_base: np.ndarray, rows: np.ndarray) -> np.ndarray:
        """Angles (rad) of the links ``rows`` in the base frame (vectorised _link_angle)."""
        m0 = np.einsum("i,nij->nj", R_base[:, 0], self._body_frames.rotation[rows])
        m0 = m0 @ self._link_to_base_t
        return np.arctan2(-m0[:, 2], m0[:, 0])

    @staticmethod
    def _link_angle(R_base: np.ndarray, R_link: np.ndarray) -> float:
        m = R_base.T @ R_link @ rot_link(0.0).T
        return math.atan2(-m[0, 2], m[0, 0])

    def toe_in_leg_plane(self, leg: str) -> tuple[float, float]:
        """Toe of ``leg`` in its leg-plane frame (hip axis origin, x forward, y up), m."""
        h = self.legs[leg]
        base = self._base_body()
        R = self._rot(base)
        hip_world = self._pos(base, h.hip_local)
        d = R.T @ (self._pos(h.toe_body, h.toe_local) - hip_world)
        return float(d[0]), float(d[2])

    def _base_body(self) -> int:  # pragma: no cover - abstract
        raise NotImplementedError

    def _write_outputs(self) -> None:
        """All outputs from one read of the coordinate vectors, vectorised over the legs."""
        v = self._values
        self._update_frames()
        fr = self._body_frames
        P, Rs, V, W = fr.position, fr.rotation, fr.velocity, fr.omega
        b = self._rows_base
        p_b, R, w_base = P[b], Rs[b], W[b]
        lateral = R[:, 1]
        v[self._refs_hip_angle] = self._link_angles(R, self._rows_femur)
        v[self._refs_knee_angle] = self._link_angles(R, self._rows_knee) + self._knee_offset
        v[self._refs_hip_vel] = (w_base - W[self._rows_femur]) @ lateral
        v[self._refs_knee_vel] = (w_base - W[self._rows_knee]) @ lateral
        t = self._rows_toe
        arm = np.einsum("nij,nj->ni", Rs[t], self._toe_local)
        toe = P[t] + arm
        d = (toe - p_b - self._hip_local @ R.T) @ R   # R.T @ (toe - hip), per leg
        v[self._refs_toe_x] = d[:, 0]
        v[self._refs_toe_y] = d[:, 2]
        terrain, radius = self.terrain, self.params.leg.toe_radius
        k, c = self.contact_stiffness, self.contact_damping
        self._toe_gaps = gaps = [terrain.signed_distance(p) - radius for p in toe]
        for i, ref in enumerate(self._refs_contact):
            gap = gaps[i]
            if gap < 0.0:
                w_t, a = W[t[i]], arm[i]
                vel = V[t[i]] + cross(w_t, a)
                rate = float(vel @ terrain.contact_normal(toe[i]))
                v[ref] = max(0.0, -k * gap - c * rate)
            else:
                v[ref] = 0.0
        if len(self._rows_tibia):
            ta, fo = self._rows_tibia, self._rows_foot
            span = (P[fo] + np.einsum("nij,nj->ni", Rs[fo], self._spring_foot)
                    - P[ta] - np.einsum("nij,nj->ni", Rs[ta], self._spring_tibia))
            lp = self.params.leg
            v[self._refs_spring] = np.sqrt(np.einsum("ni,ni->n", span, span)) \
                - lp.spring_free_length
            v[self._refs_ankle] = (self._link_angles(R, fo) - self._link_angles(R, ta)
                                   - lp.foot_angle)
        self._base_outputs(R, w_base)

    def _base_outputs(self, R: np.ndarray, w: np.ndarray) -> None:  # pragma: no cover
        raise NotImplementedError

    # ------------------------------------------------------------------ stepping
    def _on_tune(self) -> None:
        limits, mu = checked_tunables(self._values, self._ref)
        self._torque_limit[:] = np.tile(limits, len(self._legs))
        if mu != self._contact_friction:
            contact = getattr(self, "contact", None)
            if isinstance(contact, list):           # sphere-triangle pairs
                for obj in contact:
                    self.mbs.SetObjectParameter(obj, "dynamicFriction", mu)
            elif contact is not None:               # general contact
                contact.SetFrictionPairings(np.array([[mu]]))
            self._contact_friction = mu

    def _on_exit_initialization(self) -> None:
        self._on_tune()     # parameters set before initialisation
        self._apply_torques(np.zeros(len(self._in_refs)))
        try:
            self._solver.initialize(self.start_time)
        except StepError as exc:
            raise StepFailed(self.instance_name, self.start_time, str(exc)) from exc
        self._write_outputs()

    def _command(self, command: np.ndarray) -> None:
        """Motor model (saturation, speed limit) on the commanded torques, then apply them."""
        if self.motor_limits:
            a = self.params.actuator
            tau = applied_torque(command, self._values[self._vel_refs], self._torque_limit,
                                 self._speed_limit, a.speed_band)
        else:
            tau = np.asarray(command, dtype=float)
        self._values[self._applied_refs] = tau
        self._apply_torques(tau)

    def _apply_torques(self, tau: np.ndarray) -> None:
        """Set the motor loads: the torque on each driven link and its reaction on the base."""
        mbs = self.mbs
        reaction = 0.0
        for i, h in enumerate(self.legs.values()):
            th, tk = float(tau[2 * i]), float(tau[2 * i + 1])
            mbs.SetLoadParameter(h.hip_load, "loadVector", [0.0, 0.0, th])
            mbs.SetLoadParameter(h.knee_load, "loadVector", [0.0, 0.0, tk])
            reaction += th + tk
        mbs.SetLoadParameter(self._base_load, "loadVector", [0.0, reaction, 0.0])

    def _on_do_step(self, current_time: float, step_size: float) -> None:
        command = self._values[self._in_refs]
        if not np.all(np.isfinite(command)):
            bad = self.model_description.by_reference(
                int(self._in_refs[~np.isfinite(command)][0])).name
            raise StepFailed(self.instance_name, current_time, f"input {bad} is not finite")
        self._command(command)
        try:
            self._solver.advance(current_time + step_size)
        except StepError as exc:
            raise StepFailed(self.instance_name, current_time, str(exc)) from exc
        q = self.mbs.systemData.GetODE2Coordinates()
        if not np.all(np.isfinite(q)):
            raise StepFailed(self.instance_name, current_time, "the state became NaN or inf")
        self._write_outputs()
        self._check_ground(current_time)

    def _check_ground(self, t: float) -> None:
        p = self._body_frames.position[self._rows_base]
        if self.terrain.signed_distance(p) < 0.0:
            raise StepFailed(self.instance_name, t,
                             f"the body went below the ground (z = {p[2]:.3f} m at x = "
                             f"{p[0]:.3f} m)")
        r = self.params.leg.toe_radius
        for leg, gap in zip(self.legs, self._toe_gaps, strict=True):  # from _write_outputs
            if gap < -0.5 * r:
                raise StepFailed(self.instance_name, t,
                                 f"{leg} toe sank {-gap * 1000:.1f} mm into the ground")

    # ------------------------------------------------------------------ state
    def _get_internal_state(self) -> Any:
        return self._solver.snapshot()

    def _set_internal_state(self, internal: Any) -> None:
        if internal is not None:
            self._solver.restore(internal)

    def _on_reset(self) -> None:
        state = [np.array(v, copy=True) for v in self._initial_state]
        self.mbs.systemData.SetSystemState(state, configuration=exu.ConfigurationType.Initial)
        self.mbs.systemData.SetSystemState(state, configuration=exu.ConfigurationType.Current)

    def _on_terminate(self) -> None:
        self._solver.finalize()

    @property
    def solver_retries(self) -> int:
        """Failed Exudyn step attempts that a retry with a smaller step made good, since
        the plant was built (:meth:`plant.engine.IncrementalSolver.advance`)."""
        return self._solver.retries

    # ------------------------------------------------------------------ physics
    def body_list(self) -> list[int]:
        """Object indices of every rigid body of the model."""
        return list(self._bodies)

    def mass_properties(self) -> list[tuple[int, float, np.ndarray, np.ndarray]]:
        """(body, mass kg, CoM in the body frame m, inertia about the frame origin kg.m^2)."""
        out = []
        for b in self._bodies:
            obj = self.mbs.GetObject(b)
            xx, yy, zz, yz, xz, xy = np.asarray(obj["inertia"], dtype=float)
            J = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
            out.append((b, float(obj["mass"]), np.asarray(obj["centerOfMass"], dtype=float), J))
        return out

    def centre_of_mass(self) -> np.ndarray:
        """Centre of mass of the whole model (world), m."""
        total, acc = 0.0, np.zeros(3)
        for b, m, com, _ in self.mass_properties():
            acc += m * self._pos(b, com)
            total += m
        return acc / total

    def momentum(self) -> np.ndarray:
        """Linear momentum of the whole model (world), kg.m/s."""
        out = np.zeros(3)
        for b, m, com, _ in self.mass_properties():
            out += m * self._vel(b, com)
        return out

    def energy(self) -> dict[str, float]:
        """Mechanical energy, J: kinetic, gravity, contact penalty, tendon (and stops).

        The contact energy counts the normal penalty spring only (friction and damping
        dissipate).
        """
        mbs = self.mbs
        kinetic = 0.0
        gravity = 0.0
        for b, m, com, J in self.mass_properties():
            R = self._rot(b)
            v0 = self._vel(b)
            w = self._omega(b)
            w_local = R.T @ w
            # T = 1/2 m v0^2 + m v0.(w x R r_com) + 1/2 w.J_origin w  (v0: frame origin)
            kinetic += (0.5 * m * float(v0 @ v0) + m * float(v0 @ np.cross(w, R @ com))
                        + 0.5 * float(w_local @ J @ w_local))
            gravity += m * self.gravity * float(self._pos(b, com)[2])
        contact = 0.0
        r = self.params.leg.toe_radius
        for h in self.legs.values():
            gap = self.terrain.signed_distance(self._pos(h.toe_body, h.toe_local)) - r
            if gap < 0.0:
                contact += 0.5 * self.contact_stiffness * gap * gap
        tendon = 0.0
        lp, lo = self.params.leg, self.leg_options
        for h in self.legs.values():
            if h.spring is None:
                continue
            e = float(mbs.GetObjectOutput(h.spring, OVT.Distance)) - lp.spring_free_length
            tendon += tendon_energy(e, lp, lo.spring_preload, lo.stop_stiffness)
        total = kinetic + gravity + contact + tendon
        return {"kinetic": kinetic, "gravity": gravity, "contact": contact, "tendon": tendon,
                "total": total}

    def skeleton(self) -> dict[str, np.ndarray]:
        """World points for drawing: per leg hip, knee C, ankle/tibia end, toe; and the body box."""
        lp = self.params.leg
        out: dict[str, np.ndarray] = {}
        base = self._base_body()
        for leg, h in self.legs.items():
            hip = self._pos(base, h.hip_local)
            knee = self._pos(h.femur, [0.0, -lp.femur_length, 0.0])
            ankle = self._pos(h.tibia, [lp.ankle[0], lp.ankle[1], 0.0])
            toe = self._pos(h.toe_body, h.toe_local)
            out[leg] = np.array([hip, knee, ankle, toe])
        return out


class LaelapsPlant(ExudynLegged):
    """Laelaps II: body, four legs (parallelogram knee drive, tendon-sprung feet), terrain.

    A co-simulation component: inputs are the eight motor torques, outputs the motor
    angles and speeds, toe positions and forces, spring extensions and the body's pose
    and velocities (names and units in docs/plant.md).

    Parameters
    ----------
    terrain : {"flat", "ramp", "ramps", "steps"} or Terrain
        Flat ground; a start platform, one ramp and a top platform; a ramp sequence; or
        a start platform, a flight of stairs and a top platform (:mod:`plant.terrain`).
    ramp_angle_deg : float
        Slope of the ramp, deg (+ climbs, - descends). Default 10.
    ramp_angles_deg : sequence of float, optional
        Slopes of a ramp sequence (terrain "ramps"), deg.
    ramp_start : float
        World x at which the (first) ramp or stair begins, m. Default 0.6 (the robot's
        body starts at x = 0, its front toes at x = 0.3).
    platform_length : float
        Flat stretch between the ramps of a sequence, m, >= 0 (0: the slope changes
        from one ramp's to the next's). Default 1.
    ramp_yaw_deg : float
        Turn of the ramp, ramps or stairs about the vertical through (ramp_start, 0),
        deg, within +-60: walking along +x the robot meets a slope whose fall line is at
        this angle to its path (a side slope). Default 0.
    ramp_width : float
        Width of the ramp, ramps or stairs course, m. Default 1.524.
    step_height : float
        Rise of each stair (terrain "steps"), m, nonzero, within +-0.1 (negative: down).
        Default 0.03.
    step_length : float
        Tread of each stair along x, m, >= 0.05. Default 0.3.
    step_count : int
        Number of stairs, 1 .. 50. Default 5.
    reduced : bool
        False: the full mechanism (21 bodies). True: the reduced plant (9 bodies:
        massless parallelogram, foot fused to the tibia).
    friction : float
        Coulomb friction coefficient of toe and ground. Default 1.2. Also the start of
        the tunable parameter ``friction``, which may change between steps.
    contact_stiffness : float
        Normal penalty stiffness, N/m. Default 3e5.
    contact_damping : float
        Normal contact damping, N.s/m. Default 100 (see ContactParameters).
    friction_zone : float
        Regularisation velocity of the friction law, m/s. Default 1e-2.
    spring_damping : float
        Damping of the tendon spring, N.s/m. Default 100: the foot's rotation about the
        ankle is then nearly critically damped (0.1 in the reference model makes Newton
        fail with the light foot; 50 failed a foot landing at 1.8 m/s on the ramp).
    spring_preload : float
        Tendon preload, N. Default 0 (reference model); 123.6 is the real robot's.
    stop_stiffness : float
        Stiffness of the tendon's stops (zero extension and end of stroke), N/m.
    rotor_inertia : bool
        Add the reflected rotor inertia (gear ratio squared times rotor inertia). Default off.
    motor_limits : bool
        Saturate the torque and enforce the speed limits (Table I). Default on.
    hip_torque_limit, knee_torque_limit : float, optional
        Torque saturation of the hip and knee motors, N.m. Default: the parameters'
        (50 each, Table I; the real robot's drives give 83.1 and 51.7). The
        controller clips its command separately (``pid.torque_limit``). They are also
        the start values of the tunable parameters ``hip_torque_limit`` and
        ``knee_torque_limit``, which may change between steps (a task's per-episode
        randomisation, ``[task.randomize_parameters]``).
    symbolic_tendon : bool
        Evaluate the tendon's force law as an Exudyn symbolic (C++) user function instead
        of a Python callback (the same law; faster). Default on.
    internal_step : float
        Exudyn's fixed internal step, s. Default 5e-4.
    spectral_radius : float
        Generalized-alpha spectral radius. Default 0.8.
    modified_newton, sparse, threads :
        Newton variant, linear solver, Exudyn threads (defaults: True, True, 1).
    newton_contractivity, newton_modified_iterations : float, int
        Modified Newton renews its Jacobian on a contraction worse than this or after this
        many iterations (defaults 0.5 and 8, Exudyn's).
    newton_tolerance : float
        Relative Newton tolerance. Default 1e-8.
    loads_jacobian : bool
        Include the motor torque loads (they turn with the links) in the Newton Jacobian
        (numerically). Default True.
    gravity : float
        m/s^2. Default 9.81.
    start_hip, start_knee : float, optional
        Start motor angles, rad (default: the reference start pose).
    start_height : float
        Extra height of the start pose above touching the ground, m (for drop tests).
    start_x : float
        World x of the body reference point at the start, m.
    params : LaelapsParameters, optional
        Robot data (defaults from the reference model); its ``payload`` gives the start
        values of the tunable parameters ``payload_mass`` (kg) and ``payload_x``,
        ``payload_y``, ``payload_z`` (m, trunk frame, from the trunk's centre of mass):
        a point mass fixed to the trunk, 0 kg by default, which may change between steps
        (the trunk body's mass, centre of mass and inertia are changed in place).
    name : str, optional
        Instance name.
    """

    def _base_body(self) -> int:
        return self.trunk

    def _variables(self) -> list:
        pp = self.params.payload
        return super()._variables() + payload_variables(pp.mass, pp.position)

    def _build(self) -> None:
        bp = self.params.body
        lumped = self.params.leg.arm.mass if self.reduced else 0.0
        inertia = eu.RigidBodyInertia(bp.mass, np.diag(bp.inertia), np.array([bp.com_x, 0, 0]),
                                      inertiaTensorAtCOM=True)
        if lumped > 0.0:
            for leg in self._legs:
                inertia = inertia + eu.RigidBodyInertia(lumped, np.zeros((3, 3)),
                                                        bp.arm_position(leg),
                                                        inertiaTensorAtCOM=True)
        # stand parallel to the ground under the start point (level on the platforms)
        x0 = self.start_x
        ground = np.array([x0, 0.0, self.terrain.height(x0)])
        base_pos = ground + self.terrain.normal(x0) * self._start_height()
        base_rot = self.terrain.surface_rotation(x0)
        self._com_local = inertia.COM()
        self.trunk = self.mbs.CreateRigidBody(inertia=inertia, referencePosition=base_pos,
                                              referenceRotationMatrix=base_rot,
                                              gravity=[0.0, 0.0, -self.gravity], show=False)
        self._bodies.append(self.trunk)
        trunk = self.mbs.GetObject(self.trunk)
        self._bare_trunk = {k: np.array(trunk[k], dtype=float, copy=True)
                            for k in ("mass", "inertia", "centerOfMass")}
        self._payload = (0.0, np.zeros(3))          # what the trunk body holds now
        for leg in self._legs:
            h = self._add_leg(leg, self.trunk, base_pos, base_rot, bp.hip_position(leg),
                              bp.arm_position(leg))
            self._bodies += [b for b in (h.femur, h.arm, h.rod, h.tibia, h.foot) if b is not None]
        mb = self.mbs.AddMarker(eu.MarkerBodyRigid(bodyNumber=self.trunk,
                                                   localPosition=[0.0, 0.0, 0.0]))
        self._base_load = self.mbs.AddLoad(eu.LoadTorqueVector(markerNumber=mb,
                                                               loadVector=[0.0, 0.0, 0.0],
                                                               bodyFixed=True))

    # ------------------------------------------------------------------ payload
    def _on_tune(self) -> None:
        super()._on_tune()
        self._set_payload(*checked_payload(self._values, self._ref))

    def _set_payload(self, mass: float, position: np.ndarray) -> None:
        """Give the trunk body the payload ``mass`` (kg) at ``position`` (m, trunk frame,
        from the trunk's centre of mass); the bare trunk's own data when ``mass`` is 0."""
        held_mass, held_position = self._payload
        if mass == held_mass and (mass == 0.0 or np.array_equal(position, held_position)):
            return
        data = dict(self._bare_trunk)
        if mass > 0.0:
            bare = data
            xx, yy, zz, yz, xz, xy = bare["inertia"]
            J = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
            total = (eu.RigidBodyInertia(float(bare["mass"]), J, bare["centerOfMass"],
                                         inertiaTensorAtCOM=False)
                     + eu.RigidBodyInertia(mass, np.zeros((3, 3)), self._com_local + position,
                                           inertiaTensorAtCOM=True))
            data = {"mass": total.mass, "inertia": np.asarray(total.GetInertia6D()),
                    "centerOfMass": np.asarray(total.COM())}
        for key, value in data.items():
            self.mbs.SetObjectParameter(self.trunk, key, value if key != "mass"
                                        else float(value))
        self._payload = (mass, np.array(position, dtype=float))
        self._solver.restart()

    @property
    def total_mass(self) -> float:
        """Mass of the whole model, payload included, kg."""
        return float(sum(m for _, m, _, _ in self.mass_properties()))

    # ------------------------------------------------------------------ start pose
    def offset_pose(self, height: float = 0.0, roll: float = 0.0, pitch: float = 0.0,
                    yaw: float = 0.0) -> None:
        """Move the robot, at rest, to another start pose: turned and lifted as a whole.

        The robot turns rigidly about its trunk's centre of mass to the trunk rotation
        ``Rz(yaw) R Ry(pitch) Rx(roll)`` (roll and pitch about the trunk's axes, yaw
        about the world's z; from a level start its roll, pitch and yaw become these
        angles), then moves vertically until its lowest toe sphere is ``height`` above
        the terrain. The joint angles stay. The solver restarts there (accelerations
        solved for anew).

        Parameters
        ----------
        height : float
            Clearance of the lowest toe, m, >= 0 (0: touching).
        roll, pitch, yaw : float
            Attitude offsets, rad, each within +-pi/2.

        Raises
        ------
        ConfigurationError
            A value out of range, or a robot that is moving.
        """
        sd = self.mbs.systemData
        q = np.array(sd.GetODE2Coordinates(), dtype=float)
        q_t = np.asarray(sd.GetODE2Coordinates_t(), dtype=float)
        check_pose_offset(height, roll, pitch, yaw, float(np.max(np.abs(q_t), initial=0.0)))
        self._update_frames()
        fr = self._body_frames
        b = self._rows_base
        centre = fr.position[b] + fr.rotation[b] @ self._com_local
        turn = turned_attitude(fr.rotation[b], roll, pitch, yaw) @ fr.rotation[b].T
        toes = np.array([centre + turn @ (self._pos(h.toe_body, h.toe_local) - centre)
                         for h in self.legs.values()])
        lift = np.array([0.0, 0.0, touchdown_shift(toes, self.terrain,
                                                   self.params.leg.toe_radius, height)])
        for body in self._bodies:
            idx = np.asarray(self._ltg[body], dtype=int)[:7]
            i = fr.row[body]
            position = centre + turn @ (fr.position[i] - centre) + lift
            ep = np.asarray(eu.RotationMatrix2EulerParameters(turn @ fr.rotation[i]))
            old = self._q_ref[idx[3:]] + q[idx[3:]]
            if float(ep @ old) < 0.0:
                ep = -ep                             # the same rotation, nearer the old
            q[idx[:3]] = position - self._q_ref[idx[:3]]
            q[idx[3:]] = ep - self._q_ref[idx[3:]]
        sd.SetODE2Coordinates(q, configuration=exu.ConfigurationType.Current)
        self._solver.restart(solve_accelerations=True)
        self._write_outputs()

    def _base_outputs(self, R: np.ndarray, w: np.ndarray) -> None:
        v, ref = self._values, self._ref
        x, _, v0, _ = self._body_frames.frame(self.trunk)
        arm = R @ self._com_local
        p = x + arm
        vel = v0 + cross(w, arm)
        roll, pitch, yaw = euler_zyx(R)
        wl = R.T @ w
        for name, val in (("x", p[0]), ("y", p[1]), ("z", p[2]), ("roll", roll),
                          ("pitch", pitch), ("yaw", yaw), ("wx", wl[0]), ("wy", wl[1]),
                          ("wz", wl[2]), ("vx", vel[0]), ("vy", vel[1]), ("vz", vel[2])):
            v[ref[f"body.{name}"]] = val
