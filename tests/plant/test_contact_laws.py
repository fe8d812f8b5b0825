"""The two plants' toe contact laws against each other and against statics.

``LaelapsPlant`` touches the ground through Exudyn sphere-triangle pairs
(:func:`plant.contact.add_sphere_terrain_pairs`), ``MinimalPlant`` through its own law
(:func:`plant.kane.contact`, closest point of the profile). Here one loaded toe sphere
meets both on the 15 deg ramp's creases, slides under a tangential load, and spins.
"""

from __future__ import annotations

import math

import exudyn as exu
import exudyn.utilities as eu
import numpy as np
import pytest

from plant import kane
from plant.contact import add_sphere_terrain_pairs
from plant.laelaps import ContactParameters, LegParameters
from plant.terrain import Terrain, flat, ramps

OVT = exu.OutputVariableType
CONTACT = ContactParameters()
RADIUS = LegParameters().toe_radius
G = 9.81
MASS = 10.0                      # kg: a quarter of the robot on one toe
RAMP = ramps([15.0])             # concave crease at x = 0.6 m, convex at the top
FOOT, TOP = RAMP.x[1], RAMP.x[2]


def sphere_on(terrain: Terrain, x: float, z: float, free: list[int], mass: float = MASS,
              spin: float = 0.0, friction: float = CONTACT.friction,
              damping: float = CONTACT.damping):
    """A toe sphere at (x, 0, z) on ``terrain``, free only along the generic-joint axes ``free``.

    Returns the system, the sphere body and the joint; the joint's ``ForceLocal`` is the
    force that holds the sphere (world axes).
    """
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    ground = mbs.CreateGround()
    body = mbs.CreateRigidBody(inertia=eu.InertiaSphere(mass, RADIUS), referencePosition=[x, 0, z],
                               gravity=[0.0, 0.0, -G], initialAngularVelocity=[0.0, spin, 0.0])
    axes = [0 if i in free else 1 for i in range(6)]
    joint = mbs.CreateGenericJoint(itemNumbers=[ground, body], position=[x, 0.0, z],
                                   constrainedAxes=axes, useGlobalFrame=True)
    toe = mbs.AddMarker(eu.MarkerBodyRigid(bodyNumber=body, localPosition=[0.0, 0.0, 0.0]))
    origin = mbs.AddMarker(eu.MarkerBodyRigid(bodyNumber=ground, localPosition=[0.0, 0.0, 0.0]))
    add_sphere_terrain_pairs(mbs, toe, origin, terrain, RADIUS, friction,
                             CONTACT.friction_zone, CONTACT.stiffness, damping)
    return sc, mbs, body, joint


def solve(mbs, seconds: float, steps: int, pre_step=None) -> None:
    mbs.Assemble()
    s = exu.SimulationSettings()
    s.timeIntegration.endTime = seconds
    s.timeIntegration.numberOfSteps = steps
    s.timeIntegration.verboseMode = 0
    s.timeIntegration.generalizedAlpha.spectralRadius = 0.6
    s.solution.file.write = False
    if pre_step is not None:
        mbs.SetPreStepUserFunction(pre_step)
    mbs.SolveDynamic(s)


def exudyn_settled(x: float, z0: float) -> tuple[float, float]:
    """Height (m) and horizontal contact force (N) of the sphere settled on a vertical slider.

    Dropped from ``z0`` without friction (on a tilted face the slider's motion slips
    along it, and friction would hold the sphere above its equilibrium) and with 20 times
    the contact damping (damping ratio 0.6 instead of 0.03 with 10 kg, so that it is at
    rest after 1 s; the equilibrium does not depend on it).
    """
    _, mbs, body, joint = sphere_on(RAMP, x, z0, free=[2], friction=0.0,
                                   damping=20.0 * CONTACT.damping)
    solve(mbs, 1.0, 2000)
    z = mbs.GetObjectOutputBody(body, OVT.Position, localPosition=[0.0, 0.0, 0.0])[2]
    hold = mbs.GetObjectOutput(joint, OVT.ForceLocal)
    return float(z), float(hold[0])


def minimal_settled(x: float) -> tuple[float, float]:
    """The same equilibrium under the minimal plant's law: bisect z for F_z = m g."""
    tx, tz = np.array(RAMP.x), np.array(RAMP.z)
    lo, hi = RAMP.height(x) - 0.05, RAMP.height(x) + 0.1
    for _ in range(80):
        z = 0.5 * (lo + hi)
        F, *_ = kane.contact(np.array([[x, 0.0, z]] * kane.NL), np.zeros((kane.NL, 3)),
                             np.zeros((kane.NL, 3)), tx, tz, RAMP.width / 2, RADIUS,
                             CONTACT.stiffness, CONTACT.damping, CONTACT.friction,
                             CONTACT.friction_zone, 0.0)
        lo, hi = (z, hi) if F[0, 2] > MASS * G else (lo, z)
    return z, float(F[0, 0])


def test_on_the_ramp_face_both_hold_the_static_load():
    """Vertical slider on the 15 deg face: F_x = -m g tan(15 deg), height r / cos + sink."""
    x = FOOT + 0.5
    load = MASS * G
    zm, fxm = minimal_settled(x)
    for z, fx in (exudyn_settled(x, zm + 1e-3), (zm, fxm)):
        assert fx == pytest.approx(-load * math.tan(math.radians(15.0)), rel=1e-3)
        sink = load / math.cos(math.radians(15.0)) / CONTACT.stiffness  # along the normal
        assert z == pytest.approx(RAMP.height(x) + (RADIUS - sink) / math.cos(math.radians(15.0)),
                                  abs=2e-6)


@pytest.mark.parametrize("x", [FOOT - 0.01, FOOT - 0.004, FOOT, FOOT + 0.002, FOOT + 0.01,
                               TOP - 0.006, TOP - 0.002, TOP + 0.004, TOP + 0.01])
def test_the_laws_agree_on_the_faces_and_beside_the_creases(x):
    """Same settled height and horizontal force, also on the ramp side of its foot and on
    the ramp side of its top: one contact in both laws."""
    zm, fxm = minimal_settled(x)
    ze, fxe = exudyn_settled(x, zm + 1e-3)
    assert ze == pytest.approx(zm, abs=2e-6)
    assert fxe == pytest.approx(fxm, abs=0.05)


@pytest.mark.parametrize("x", [FOOT - 0.003, FOOT - 0.0025, FOOT - 0.002, TOP, TOP + 0.001,
                               TOP + 0.002])
def test_within_3_5_mm_of_a_crease_exudyn_counts_two_contacts(x):
    """The one place the normal laws differ (measured: 1-3.5 mm before the foot, 0-3.5 mm
    after the top; at most 0.16 mm of height and 11 N of horizontal force on 98 N).

    Before the foot the sphere on the platform also touches the ramp's first face: Exudyn
    counts both (a sphere in a concave corner does touch both), the minimal law the closer
    one only. After the top the sphere on the platform is within a radius of the crease
    line, which is the ramp triangle's kept edge: Exudyn counts that edge besides the
    platform's face (one penetration counted twice), the minimal law the face only. So
    here the Exudyn sphere rests higher; a toe crosses such a strip within a stride.
    """
    zm, fxm = minimal_settled(x)
    ze, fxe = exudyn_settled(x, zm + 1e-3)
    assert 3e-5 < ze - zm < 2e-4
    assert abs(fxe - fxm) < 12.0


def test_sliding_friction_is_the_regularised_coulomb_law():
    """150 N on the toe, a tangential load of 0.8 mu N sin(2 pi 2 t): the toe creeps at
    zone * Ft / (mu N), so it slips 0.8 zone (2 / pi) = 5.09 mm over 1 s, in both laws."""
    load, q, f = 150.0, 0.8, 2.0
    mass = load / G
    _, mbs, body, _ = sphere_on(flat(), 0.0, RADIUS - load / CONTACT.stiffness, free=[0, 2],
                                mass=mass)
    toe = mbs.AddMarker(eu.MarkerBodyRigid(bodyNumber=body, localPosition=[0.0, 0.0, 0.0]))
    mbs.AddLoad(eu.LoadForceVector(
        markerNumber=toe, loadVector=[0.0, 0.0, 0.0],
        loadVectorUserFunction=lambda mbs, t, v: [q * CONTACT.friction * load
                                                  * math.sin(2 * math.pi * f * t), 0.0, 0.0]))
    xs = []

    def record(mbs, t):
        xs.append(mbs.GetObjectOutputBody(body, OVT.Position, localPosition=[0.0, 0.0, 0.0])[0])
        return True

    solve(mbs, 1.0, 2000, record)
    expected = CONTACT.friction_zone * q * 2.0 / math.pi
    assert np.abs(np.diff(xs)).sum() == pytest.approx(expected, rel=0.02)
    # the minimal law's friction at a slip speed inside the zone: mu f_n v / zone
    tx, tz = np.array([-1.0, 1.0]), np.zeros(2)
    v = np.zeros((kane.NL, 3))
    v[0, 0] = 0.5 * CONTACT.friction_zone
    F, Fn, *_ = kane.contact(np.array([[0.0, 0.0, RADIUS - 5e-4]] * kane.NL), v,
                             np.zeros((kane.NL, 3)), tx, tz, 1.0, RADIUS, CONTACT.stiffness,
                             CONTACT.damping, CONTACT.friction, CONTACT.friction_zone, 0.0)
    assert F[0, 0] == pytest.approx(-0.5 * CONTACT.friction * Fn[0])


def test_exudyn_friction_sees_the_spin_of_the_toe():
    """A spinning toe whose centre is held still is braked in Exudyn (the contact point
    slips at r omega). The minimal law sees that slip only with ``rolling`` (the plant's
    ``rolling_toes``); by default it takes the centre's velocity: zero slip, no friction.
    On the robot the toe spins with its leg in stance, so in Exudyn a toe that does not
    slip rolls, by r times the leg's rotation (18 mm per rad)."""
    load = 150.0
    _, mbs, body, joint = sphere_on(flat(), 0.0, RADIUS - load / CONTACT.stiffness,
                                    free=[2, 4], mass=load / G, spin=2.0)
    solve(mbs, 0.002, 4)
    w = mbs.GetObjectOutputBody(body, OVT.AngularVelocity, localPosition=[0.0, 0.0, 0.0])
    assert abs(w[1]) < 0.1     # braked from 2 rad/s within 2 ms (the sphere's inertia is tiny)
    hold = mbs.GetObjectOutput(joint, OVT.ForceLocal)
    assert hold[0] > 1.0       # friction pushed the held centre along +x (as below)
    # the minimal law at the start of that spin: centre at rest, omega_y 2 rad/s
    tx, tz = np.array([-1.0, 1.0]), np.zeros(2)
    toe = np.array([[0.0, 0.0, RADIUS - load / CONTACT.stiffness]] * kane.NL)
    spin = np.zeros((kane.NL, 3))
    spin[:, 1] = 2.0
    args = (tx, tz, 1.0, RADIUS, CONTACT.stiffness, CONTACT.damping, CONTACT.friction,
            CONTACT.friction_zone)
    point, fn = kane.contact(toe, np.zeros((kane.NL, 3)), spin, *args, 0.0)[:2]
    rolling = kane.contact(toe, np.zeros((kane.NL, 3)), spin, *args, 1.0)[0]
    assert fn[0] == pytest.approx(load)
    assert point[0, 0] == 0.0
    # the contact point moves at omega x (-r n) = -r omega e_x: friction pushes +x, mu f_n
    assert rolling[0, 0] == pytest.approx(CONTACT.friction * load)
