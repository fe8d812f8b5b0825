"""Laelaps II robot parameters, once, as frozen dataclasses.

Every number comes from the paper's Table I or the authors' Gazebo model in the public
reference implementation (https://github.com/mastns/Laelaps2_DDPG); where the plant uses
a different default for numerical reasons (spring damping, contact damping, friction
regularisation), the dataclass says so and the value is a constructor option of the
plant.

Frames
------
World: x forward (up the ramp), y left, z up. Body frame: the same axes on the body,
origin at the body's reference point (the hips' longitudinal positions are measured
from it, the centre of mass is 0.01 m behind it). Leg plane (paper eq. 4-8): origin at
the hip axis, x forward, y up. Link frames: x forward and y up along the link at zero
angle (the toe lies at negative y), z = x cross y, which is the body's -y (right) axis;
a positive (counter-clockwise in the leg plane) rotation swings the toe forward.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

GRAVITY = 9.81
"""Gravitational acceleration, m/s^2."""

LEGS: tuple[str, ...] = ("LF", "RF", "LH", "RH")
"""Leg names (contract): left/right, front/hind."""

PAPER_TOE_ORDER: tuple[str, ...] = ("RH", "RF", "LF", "LH")
"""The paper numbers the toes 1..4 = RH, RF, LF, LH."""


@dataclass(frozen=True)
class LinkParameters:
    """Mass properties of one rigid link, in its link frame.

    Parameters
    ----------
    mass : float
        Mass, kg.
    com : tuple of 3 float
        Centre of mass in the link frame, m.
    inertia : tuple of 6 float
        Inertia about the centre of mass (xx, xy, xz, yy, yz, zz), kg.m^2.
    """

    mass: float
    com: tuple[float, float, float]
    inertia: tuple[float, float, float, float, float, float]

    def tensor(self) -> np.ndarray:
        """The 3x3 inertia tensor about the centre of mass, kg.m^2."""
        xx, xy, xz, yy, yz, zz = self.inertia
        return np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])

    def planar(self) -> LinkParameters:
        """This link without its lateral CoM offset and lateral products of inertia.

        A planar link is its own mirror image in its plane (link frame z is lateral).
        """
        xx, xy, _, yy, _, zz = self.inertia
        return LinkParameters(self.mass, (self.com[0], self.com[1], 0.0),
                              (xx, xy, 0.0, yy, 0.0, zz))


@dataclass(frozen=True)
class BodyParameters:
    """The robot's trunk.

    Attributes
    ----------
    mass : float
        40 kg (Table I).
    inertia : tuple of 3 float
        Principal inertia about the CoM (Ixx, Iyy, Izz), kg.m^2 (Table I).
    com_x : float
        CoM offset along the body's x axis from the body reference point, m (0.01 to the rear).
    size : tuple of 3 float
        Collision/drawing box, length x width x depth, m.
    hip_x_front, hip_x_hind : float
        Longitudinal position of the front / hind hip axes, m.
    hip_y_left, hip_y_right : float
        Lateral position of the left / right hip joints, m (asymmetric, as in the model).
    knee_motor_y : float
        Lateral distance of the knee motor (transmission arm) from the body's mid-plane, m.
    """

    mass: float = 40.0
    inertia: tuple[float, float, float] = (0.87, 1.23, 2.03)
    com_x: float = -0.01
    size: tuple[float, float, float] = (0.6, 0.5, 0.1)
    hip_x_front: float = 0.30
    hip_x_hind: float = -0.28
    hip_y_left: float = 0.216
    hip_y_right: float = -0.184
    knee_motor_y: float = 0.200

    def hip_position(self, leg: str) -> np.ndarray:
        """Hip axis point of ``leg`` in the body frame, m."""
        x = self.hip_x_front if leg[1] == "F" else self.hip_x_hind
        y = self.hip_y_left if leg[0] == "L" else self.hip_y_right
        return np.array([x, y, 0.0])

    def arm_position(self, leg: str) -> np.ndarray:
        """Knee-motor axis point (coaxial with the hip) of ``leg`` in the body frame, m."""
        p = self.hip_position(leg)
        p[1] = self.knee_motor_y if leg[0] == "L" else -self.knee_motor_y
        return p


@dataclass(frozen=True)
class LegParameters:
    """One leg (the same for all four), in link frames (see the module docstring).

    Attributes
    ----------
    femur, tibia, foot, arm, rod : LinkParameters
        Mass properties of the links.
    femur_length : float
        Hip to knee pivot C, m (l1 of the IK).
    virtual_tibia_length : float
        Knee pivot C to the toe, m (l2 of the IK). The toe (centre of the rounded tip)
        is placed on the line from C through the ankle D, at this distance from C.
    crank : tuple of 2 float
        Rod attachment on the arm, from the hip axis, and on the tibia, from C, m.
    ankle : tuple of 2 float
        Ankle D in the tibia frame, m.
    foot_angle : float
        Rotation of the foot frame relative to the tibia frame at rest, rad.
    spring_tibia_point : tuple of 2 float
        Tendon attachment F on the tibia, m.
    spring_free_length : float
        Tendon length at zero extension, m.
    spring_lever_arm : float
        Perpendicular distance from D to the tendon line, m: the tendon stretches this
        much per radian of ankle rotation (0.0974 m/rad in the reference model).
    spring_stiffness : float
        26 480 N/m (Table I).
    spring_stroke : float
        Maximum extension, m.
    spring_preload : float
        Preload of the real robot's spring, N (the plant's default is 0, as in the
        reference model; a plant option switches it on).
    knee_range : tuple of 2 float
        Range of the passive femur-tibia angle (theta1), rad.
    toe_radius : float
        Radius of the rounded toe, m.
    """

    femur: LinkParameters = LinkParameters(
        0.321675, (0.0, -0.1089928, 0.0013804),
        (0.0030216, 0.0, 0.0, 0.0000606, 0.0000508, 0.0030174))
    tibia: LinkParameters = LinkParameters(
        0.583068, (0.0343235, -0.1131727, -0.0003377),
        (0.0069971, -0.0025079, -0.0000413, 0.0011300, 0.0001357, 0.0080248))
    foot: LinkParameters = LinkParameters(
        0.185259, (0.0, 0.0, 0.0),
        (0.000039, 0.000114, 0.000014, 0.000946, 0.000003, 0.000974))
    arm: LinkParameters = LinkParameters(
        0.243583, (0.001841, 0.001845, 0.000604),
        (0.000238, -0.000143, 0.0, 0.000238, 0.0, 0.000326))
    rod: LinkParameters = LinkParameters(
        0.1, (0.0, -0.125, 0.0), (0.00008, 0.0, 0.0, 0.000002, 0.0, 0.00008))
    spring_part_mass: float = 0.05
    femur_length: float = 0.25
    virtual_tibia_length: float = 0.35
    crank: tuple[float, float] = (0.03536, -0.03536)
    ankle: tuple[float, float] = (0.09958, -0.30)
    foot_angle: float = 0.317475
    spring_tibia_point: tuple[float, float] = (0.0514, -0.06)
    spring_free_length: float = 0.225
    spring_lever_arm: float = 0.0974
    spring_stiffness: float = 26480.0
    spring_stroke: float = 0.05
    spring_preload: float = 123.6
    knee_range: tuple[float, float] = (0.0, 1.57)
    toe_radius: float = 0.018

    @property
    def line_offset(self) -> float:
        """Angle of the C->D line from the tibia frame's -y axis toward +x, rad.

        The knee motor angle (contract) is the tibia frame's angle plus this offset.
        """
        return math.atan2(self.ankle[0], -self.ankle[1])

    def toe_in_tibia(self) -> np.ndarray:
        """Toe (centre of the rounded tip) in the tibia frame at rest, m (2D)."""
        d = np.asarray(self.ankle, dtype=float)
        return d / np.linalg.norm(d) * self.virtual_tibia_length

    def toe_in_foot(self) -> np.ndarray:
        """Toe in the foot frame (origin at D, turned by foot_angle), m (2D)."""
        return _rotate(self.toe_in_tibia() - np.asarray(self.ankle), -self.foot_angle)

    def spring_foot_point(self) -> np.ndarray:
        """Tendon attachment on the foot, in the tibia frame at rest, m (2D).

        The point P with |P - F| = free length whose line F-P passes at ``spring_lever_arm``
        from D, on the side where a counter-clockwise ankle rotation (toe forward relative
        to the tibia, which the stance load and the propulsive friction cause) stretches
        the tendon.
        """
        f = np.asarray(self.spring_tibia_point, dtype=float)
        d = np.asarray(self.ankle, dtype=float)
        fd = d - f
        dist = float(np.linalg.norm(fd))
        r, length = self.spring_lever_arm, self.spring_free_length
        if not r < dist:
            raise ValueError("spring lever arm must be shorter than the distance F-D")
        gamma = math.asin(r / dist)
        # two tangent directions from F; take the one for which ccw rotation stretches
        for sign in (1.0, -1.0):
            u = _rotate(fd / dist, sign * gamma)
            p = f + length * u
            lever = p - d
            velocity = np.array([-lever[1], lever[0]])  # ccw rotation about D
            if float(np.dot(velocity, u)) > 0.0:
                return p
        raise ValueError("no tendon attachment found")  # pragma: no cover

    def spring_foot_point_in_foot(self) -> np.ndarray:
        """Tendon attachment in the foot frame, m (2D)."""
        return _rotate(self.spring_foot_point() - np.asarray(self.ankle), -self.foot_angle)


@dataclass(frozen=True)
class ActuatorParameters:
    """The eight motors (Table I and the reference model).

    Attributes
    ----------
    hip_torque_limit, knee_torque_limit : float
        Saturation of the applied torque, N.m (50, Table I).
    hip_speed_limit, knee_speed_limit : float
        Motor speed at which the driving torque has fallen to zero, rad/s
        (55 rpm and 75 rpm, Table I).
    speed_band : float
        Fraction of the speed limit over which the available driving torque falls
        linearly from the limit to zero (below it the full torque is available).
    hip_gear_ratio, knee_gear_ratio : float
        Reduction ratios (Table I), used for the optional reflected rotor inertia.
    hip_rotor_inertia, knee_rotor_inertia : float
        Rotor inertia on the motor side, kg.m^2 (RE50: 542 g.cm^2, EC45: 181 g.cm^2,
        manufacturer data); reflected inertia is ratio^2 times this (off by default).
    """

    hip_torque_limit: float = 50.0
    knee_torque_limit: float = 50.0
    hip_speed_limit: float = 55.0 * 2.0 * math.pi / 60.0
    knee_speed_limit: float = 75.0 * 2.0 * math.pi / 60.0
    speed_band: float = 0.1
    hip_gear_ratio: float = 97.8462
    knee_gear_ratio: float = 79.3846
    hip_rotor_inertia: float = 542e-7
    knee_rotor_inertia: float = 181e-7


@dataclass(frozen=True)
class ContactParameters:
    """Toe-ground contact defaults.

    Attributes
    ----------
    friction : float
        Coulomb coefficient mu (1.2 in the reference model).
    stiffness : float
        Normal penalty stiffness, N/m (3e5, the reference model's ODE kp).
    damping : float
        Normal damping, N.s/m. 100: the damping force jumps in at touchdown (damping times
        the impact speed, 540 N at 300 N.s/m and 1.8 m/s), which stalled Newton on foot
        landings; the reference model's 1e3 fails outright with the light foot.
    friction_zone : float
        Slip velocity up to which friction grows linearly (regularisation), m/s.
    """

    friction: float = 1.2
    stiffness: float = 3.0e5
    damping: float = 100.0
    friction_zone: float = 1.0e-2


@dataclass(frozen=True)
class StartPose:
    """The reference start pose (every leg), rad: puts the toe at (0, -0.58) in the leg plane."""

    hip: float = -0.30604
    knee: float = 0.21644


@dataclass(frozen=True)
class PayloadParameters:
    """A point mass fixed to the trunk: the start values of the plants' tunable
    ``payload_mass``, ``payload_x``, ``payload_y``, ``payload_z`` parameters.

    Attributes
    ----------
    mass : float
        kg, >= 0. 0 (default): no payload, the robot as modelled.
    position : tuple of 3 float
        Where it sits, m, in the trunk frame (x forward, y left, z up) from the trunk's
        centre of mass (in the reduced plants, that of the trunk with the four arms).
    """

    mass: float = 0.0
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class LaelapsParameters:
    """Everything about the robot, grouped."""

    body: BodyParameters = field(default_factory=BodyParameters)
    leg: LegParameters = field(default_factory=LegParameters)
    actuator: ActuatorParameters = field(default_factory=ActuatorParameters)
    contact: ContactParameters = field(default_factory=ContactParameters)
    start: StartPose = field(default_factory=StartPose)
    payload: PayloadParameters = field(default_factory=PayloadParameters)

    @property
    def leg_mass(self) -> float:
        """Mass of one leg's links (femur, tibia, foot, arm, rod, spring parts), kg."""
        g = self.leg
        return (g.femur.mass + g.tibia.mass + g.foot.mass + g.arm.mass + g.rod.mass
                + 2.0 * g.spring_part_mass)

    @property
    def total_mass(self) -> float:
        """Body plus four legs, kg (the payload, :attr:`payload`, not included)."""
        return self.body.mass + 4.0 * self.leg_mass

    def mirror_symmetric(self, hip_y: float = 0.2) -> LaelapsParameters:
        """The robot with left-right symmetric data: hips at +-``hip_y`` (m), planar links.

        The reference model is not symmetric (its hips, and one leg's link data on all four
        legs); this variant is, so a plant and its mirror image must move alike
        (tests/plant/test_symmetry.py).
        """
        g = self.leg
        leg = replace(g, femur=g.femur.planar(), tibia=g.tibia.planar(), foot=g.foot.planar(),
                      arm=g.arm.planar(), rod=g.rod.planar())
        return replace(self, leg=leg,
                       body=replace(self.body, hip_y_left=hip_y, hip_y_right=-hip_y))


def _rotate(v: np.ndarray, angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])


def leg_forward_kinematics(hip: float, knee: float, params: LegParameters | None = None
                           ) -> tuple[float, float]:
    """Toe of the rigid (unloaded) leg in the leg plane for motor angles (rad), m.

    The plant's own closed form, used to place the bodies; the plant never imports the
    controller's kinematics.
    """
    p = params or LegParameters()
    l1, l2 = p.femur_length, p.virtual_tibia_length
    return (l1 * math.sin(hip) + l2 * math.sin(knee),
            -l1 * math.cos(hip) - l2 * math.cos(knee))
