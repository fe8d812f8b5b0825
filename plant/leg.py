"""One Laelaps II leg as an Exudyn mechanism, shared by the robot and the one-leg rig.

Full leg (five bodies): femur (hip motor between base and femur), transmission arm
(knee motor between base and arm, coaxial with the hip), rod closing the
parallelogram arm-rod-tibia-femur (its lower end constrains only the two in-plane
translations, so the loop's constraints are not redundant), knee pivot C femur-tibia,
foot hinged at the ankle D, and the tendon spring between tibia point F and the foot:
extension-only, with a stop at zero extension and at the end of its stroke.

Reduced leg (two bodies): the parallelogram is massless and eliminated (the knee
torque acts between the base and the tibia, i.e. on the tibia's absolute angle) and
the foot is fused to the tibia at its rest angle; the arm's, the rod's and the spring
parts' masses are lumped (arm into the base, rod into the femur, spring parts and
foot into the tibia).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import exudyn as exu
import exudyn.utilities as eu
import numpy as np

from .laelaps import ActuatorParameters, LegParameters, LinkParameters
from .leg_math import LINK_TO_BASE, rot_z


@dataclass(frozen=True)
class LegOptions:
    """Model options of one leg (the plant's constructor keywords, documented there)."""

    reduced: bool = False
    spring_damping: float = 100.0
    spring_preload: float = 0.0
    stop_stiffness: float = 2.0e5
    rotor_inertia: bool = False
    symbolic: bool = True


@dataclass
class LegHandles:
    """Exudyn indices of one leg and what the plant needs to read it."""

    name: str
    femur: int
    tibia: int
    knee_body: int          # the body the knee motor drives: arm (full) or tibia (reduced)
    toe_body: int           # foot (full) or tibia (reduced)
    toe_local: np.ndarray   # toe in the toe body's frame, m
    toe_marker: int
    hip_load: int
    knee_load: int
    hip_local: np.ndarray   # hip axis point in the base frame, m
    knee_offset: float      # knee motor angle minus the knee body's angle, rad
    arm: int | None = None
    rod: int | None = None
    foot: int | None = None
    spring: int | None = None
    spring_law: object = None  # keeps Exudyn's symbolic user function alive
    spring_tibia_local: np.ndarray | None = None  # tendon ends in tibia / foot frame, m
    spring_foot_local: np.ndarray | None = None


def rot_link(angle: float) -> np.ndarray:
    """Rotation of a link frame turned by ``angle`` (rad, toe forward) in the base frame."""
    c, s = math.cos(angle), math.sin(angle)
    rot_y = np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])  # about base y by -angle
    return rot_y @ LINK_TO_BASE


def link_inertia(link: LinkParameters) -> eu.RigidBodyInertia:
    """Exudyn inertia of a link about its frame origin."""
    return eu.RigidBodyInertia(link.mass, link.tensor(), np.array(link.com, dtype=float),
                               inertiaTensorAtCOM=True)


def point_mass(mass: float, position: np.ndarray) -> eu.RigidBodyInertia:
    """A point mass at ``position`` (link frame, m)."""
    return eu.RigidBodyInertia(mass, np.zeros((3, 3)), np.asarray(position, dtype=float),
                               inertiaTensorAtCOM=True)


def _p3(v2: np.ndarray | tuple[float, float]) -> np.ndarray:
    return np.array([float(v2[0]), float(v2[1]), 0.0])


def tendon_force(params: LegParameters, options: LegOptions, symbolic: bool = False):
    """Force law of the tendon, as an Exudyn SpringDamper user function.

    Tension (N) as a function of the extension e = length - free length (m) and its rate
    (m/s): zero-force stop below e = 0 (stiffness ``stop_stiffness``), the spring (with
    ``spring_preload``) between 0 and the stroke, and the stop again beyond the stroke;
    the damping acts throughout (the potential energy: :func:`plant.leg_math.tendon_energy`)::

        f = preload + k e + (k_stop - k) min(e, 0) + k_stop max(e - stroke, 0) + d de/dt

    With ``symbolic`` the same law is written with Exudyn's symbolic functions, which
    Exudyn records once and then evaluates in C++ (no Python call per evaluation).
    """
    k = params.spring_stiffness
    k_stop = options.stop_stiffness
    stroke = params.spring_stroke
    preload = options.spring_preload
    if symbolic:
        esym = exu.symbolic
        lo, hi = esym.min, esym.max
    else:
        lo, hi = min, max

    def force(mbs, t, itemNumber, deltaL, deltaL_t, stiffness, damping, force):
        return (preload + k * deltaL + (k_stop - k) * lo(deltaL, 0.0)
                + k_stop * hi(deltaL - stroke, 0.0) + damping * deltaL_t)

    return force


def symbolic_law(mbs: exu.MainSystem, law) -> object:
    """The tendon law as an Exudyn symbolic user function (recorded once, evaluated in C++).

    The returned object must be kept alive as long as the system uses it.
    """
    from exudyn.advancedUtilities import CreateSymbolicUserFunction

    return CreateSymbolicUserFunction(mbs, law, "springForceUserFunction",
                                      itemTypeName="ObjectConnectorSpringDamper")


def build_leg(mbs: exu.MainSystem, name: str, base: int, base_position: np.ndarray,
              base_rotation: np.ndarray, hip_local: np.ndarray, arm_local: np.ndarray,
              hip_angle: float, knee_angle: float, params: LegParameters,
              actuator: ActuatorParameters, options: LegOptions, gravity: np.ndarray,
              ) -> LegHandles:
    """Add one leg to ``mbs`` at the given motor angles (rad).

    Parameters
    ----------
    mbs : exudyn.MainSystem
        Where the bodies and joints go.
    name : str
        Leg name, used for item names.
    base : int
        Object index of the body carrying the motors (trunk or rig slider).
    base_position, base_rotation : ndarray
        Reference position (m) and rotation matrix of the base.
    hip_local, arm_local : ndarray
        Hip axis point and knee-motor (arm) point in the base frame, m.
    hip_angle, knee_angle : float
        Initial motor angles, rad (contract convention).
    params, actuator : LegParameters, ActuatorParameters
        Robot data.
    options : LegOptions
        Model options.
    gravity : ndarray
        Gravity vector, m/s^2.
    """
    R0 = np.asarray(base_rotation, dtype=float)
    p0 = np.asarray(base_position, dtype=float)
    lateral = R0 @ np.array([0.0, 1.0, 0.0])
    hip_w, arm_w = float(hip_local[1]), float(arm_local[1])
    hx, hz = float(hip_local[0]), float(hip_local[2])

    def world(pt2: np.ndarray, w: float) -> np.ndarray:
        return p0 + R0 @ np.array([hx + pt2[0], w, hz + pt2[1]])

    def rot2(v: np.ndarray, a: float) -> np.ndarray:
        c, s = math.cos(a), math.sin(a)
        return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])

    offset = params.line_offset
    tibia_angle = knee_angle - offset
    femur_angle = hip_angle
    origin = np.zeros(2)
    knee_c = rot2(np.array([0.0, -params.femur_length]), femur_angle)
    crank = np.asarray(params.crank, dtype=float)
    ankle = np.asarray(params.ankle, dtype=float)

    def body(inertia: eu.RigidBodyInertia, pt2: np.ndarray, w: float, angle: float) -> int:
        return mbs.CreateRigidBody(inertia=inertia, referencePosition=world(pt2, w),
                                   referenceRotationMatrix=R0 @ rot_link(angle),
                                   gravity=gravity, show=False)

    def revolute(b0: int, b1: int, pt2: np.ndarray, w: float) -> None:
        mbs.CreateRevoluteJoint(itemNumbers=[b0, b1], position=world(pt2, w), axis=lateral,
                                useGlobalFrame=True, show=False)

    ratio2_hip = actuator.hip_gear_ratio ** 2 * actuator.hip_rotor_inertia
    ratio2_knee = actuator.knee_gear_ratio ** 2 * actuator.knee_rotor_inertia
    rotor = np.diag([0.0, 0.0, 1.0])

    femur_in = link_inertia(params.femur)
    if options.rotor_inertia:
        femur_in = femur_in + eu.RigidBodyInertia(0.0, ratio2_hip * rotor, np.zeros(3))
    tibia_in = link_inertia(params.tibia) + point_mass(params.spring_part_mass,
                                                       _p3(params.spring_tibia_point))
    foot_in = link_inertia(params.foot) + point_mass(
        params.spring_part_mass, _p3(params.spring_foot_point_in_foot()))

    if options.reduced:
        femur_in = femur_in + point_mass(params.rod.mass, np.array([0.0, -0.125, 0.0]))
        fused = foot_in.Transformed(eu.HomogeneousTransformation(rot_z(params.foot_angle),
                                                                  _p3(ankle)))
        tibia_in = tibia_in + fused
        if options.rotor_inertia:
            tibia_in = tibia_in + eu.RigidBodyInertia(0.0, ratio2_knee * rotor, np.zeros(3))

    femur = body(femur_in, origin, hip_w, femur_angle)
    tibia = body(tibia_in, knee_c, hip_w, tibia_angle)
    revolute(base, femur, origin, hip_w)
    revolute(femur, tibia, knee_c, hip_w)

    arm = rod = foot = spring = spring_law = None
    if options.reduced:
        knee_body, toe_body = tibia, tibia
        toe_local = _p3(params.toe_in_tibia())
    else:
        arm_in = link_inertia(params.arm)
        if options.rotor_inertia:
            arm_in = arm_in + eu.RigidBodyInertia(0.0, ratio2_knee * rotor, np.zeros(3))
        arm = body(arm_in, origin, arm_w, tibia_angle)
        crank_top = rot2(crank, tibia_angle)
        rod = body(link_inertia(params.rod), crank_top, arm_w, femur_angle)
        foot_abs = tibia_angle + params.foot_angle
        ankle_pt = knee_c + rot2(ankle, tibia_angle)
        foot = body(foot_in, ankle_pt, hip_w, foot_abs)
        revolute(base, arm, origin, arm_w)
        revolute(arm, rod, crank_top, arm_w)
        # loop closure: only the two in-plane translations (a 3D revolute would be redundant)
        mbs.CreateGenericJoint(itemNumbers=[rod, tibia], position=world(knee_c + crank_top, arm_w),
                               rotationMatrixAxes=R0 @ LINK_TO_BASE,
                               constrainedAxes=[1, 1, 0, 0, 0, 0], useGlobalFrame=True,
                               show=False)
        revolute(tibia, foot, ankle_pt, hip_w)
        spring_law = (symbolic_law(mbs, tendon_force(params, options, symbolic=True))
                      if options.symbolic else tendon_force(params, options))
        spring = mbs.CreateSpringDamper(
            itemNumbers=[tibia, foot], localPosition0=_p3(params.spring_tibia_point),
            localPosition1=_p3(params.spring_foot_point_in_foot()),
            referenceLength=params.spring_free_length, stiffness=params.spring_stiffness,
            damping=options.spring_damping, springForceUserFunction=spring_law, show=False)
        knee_body, toe_body = arm, foot
        toe_local = _p3(params.toe_in_foot())

    toe_marker = mbs.AddMarker(eu.MarkerBodyRigid(bodyNumber=toe_body, localPosition=toe_local))
    m_femur = mbs.AddMarker(eu.MarkerBodyRigid(bodyNumber=femur, localPosition=[0.0, 0.0, 0.0]))
    m_knee = mbs.AddMarker(eu.MarkerBodyRigid(bodyNumber=knee_body, localPosition=[0.0, 0.0, 0.0]))
    hip_load = mbs.AddLoad(eu.LoadTorqueVector(markerNumber=m_femur, loadVector=[0.0, 0.0, 0.0],
                                               bodyFixed=True))
    knee_load = mbs.AddLoad(eu.LoadTorqueVector(markerNumber=m_knee, loadVector=[0.0, 0.0, 0.0],
                                                bodyFixed=True))
    knee_offset = offset if options.reduced else offset  # arm and tibia turn together
    return LegHandles(name=name, femur=femur, tibia=tibia, knee_body=knee_body,
                      toe_body=toe_body, toe_local=toe_local, toe_marker=toe_marker,
                      hip_load=hip_load, knee_load=knee_load,
                      hip_local=np.asarray(hip_local, dtype=float), knee_offset=knee_offset,
                      arm=arm, rod=rod, foot=foot, spring=spring, spring_law=spring_law,
                      spring_tibia_local=_p3(params.spring_tibia_point),
                      spring_foot_local=_p3(params.spring_foot_point_in_foot()))


def lumped_base_mass(params: LegParameters, options: LegOptions) -> float:
    """Mass (kg) the reduced leg moves into its base (the arm); zero for the full leg."""
    return params.arm.mass if options.reduced else 0.0
