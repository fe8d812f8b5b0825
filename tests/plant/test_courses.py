"""Courses: ramp sequences without platforms, stairs and side slopes, on both plants.

Geometry of each terrain (heights, normals, path length), the contact of one toe sphere
against a stair's riser under Exudyn's sphere-triangle pairs and the minimal plant's
law, the whole robot standing on a side slope on both plants, and the defaults left as
they were.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from cosim import ConfigurationError
from plant import LaelapsPlant, kane
from plant.laelaps import GRAVITY, LEGS, ContactParameters, LegParameters
from plant.minimal import MinimalPlant
from plant.terrain import RAMP_LENGTH, RISER_RUN, make_terrain, ramps

from .helpers import run_pd, started
from .test_terrain import brute_distance

CONTACT = ContactParameters()
RADIUS = LegParameters().toe_radius
STAIRS = make_terrain("steps", step_height=0.03, step_length=0.3, step_count=3)
RISER = STAIRS.x[1]              # the first riser runs from x = 0.6 m to 0.602 m
SIDE = make_terrain("ramp", ramp_angle_deg=10.0, ramp_yaw_deg=30.0, ramp_width=6.0)
TEN, YAW = math.radians(10.0), math.radians(30.0)


# ---------------------------------------------------------------------- geometry
def test_a_change_of_slope_has_no_platform_between():
    t = make_terrain("ramps", ramp_angles_deg=[10.0, 15.0], platform_length=0.0)
    assert len(t.x) == 5                       # start, foot, change of slope, top, end
    change = 0.6 + RAMP_LENGTH * math.cos(TEN)
    assert t.x[2] == pytest.approx(change)
    assert t.slope(change - 0.1) == pytest.approx(TEN)
    assert t.slope(change + 0.1) == pytest.approx(math.radians(15.0))
    assert t.course_end() == pytest.approx(change + RAMP_LENGTH * math.cos(math.radians(15.0)))
    assert t.path_length(0.0, t.course_end()) == pytest.approx(0.6 + 2 * RAMP_LENGTH)


def test_up_flat_down_is_the_ramp_sequence_with_its_platform():
    t = make_terrain("ramps", ramp_angles_deg=[10.0, -10.0])
    top = RAMP_LENGTH * math.sin(TEN)
    assert t.z == pytest.approx((0.0, 0.0, top, top, 0.0, 0.0))
    assert t.x[3] - t.x[2] == pytest.approx(1.0)
    assert t.path_length(0.0, t.course_end()) == pytest.approx(0.6 + 2 * RAMP_LENGTH + 1.0)
    assert t.path_length(t.course_end(), 0.0) == -t.path_length(0.0, t.course_end())


@pytest.mark.parametrize("height", [0.03, -0.03])
def test_stairs_heights_risers_and_path(height):
    t = make_terrain("steps", step_height=height, step_length=0.3, step_count=3)
    for k in range(3):
        tread = 0.6 + (k + 1) * RISER_RUN + k * 0.3 + 0.15
        assert t.height(tread) == pytest.approx((k + 1) * height)
        assert np.allclose(t.normal(tread), [0.0, 0.0, 1.0])
    assert t.steep and not make_terrain("ramp").steep
    riser = math.atan2(abs(height), RISER_RUN)
    assert abs(t.slope(0.601)) == pytest.approx(riser)     # 86.2 deg: steep, not vertical
    end = t.course_end()
    assert end == pytest.approx(0.6 + 3 * RISER_RUN + 2 * 0.3)
    extra = 3 * (math.hypot(height, RISER_RUN) - RISER_RUN)
    assert t.path_length(0.0, end) == pytest.approx(end + extra)


@pytest.mark.parametrize("point", [(0.58, 0.0, 0.015), (0.5995, 0.0, 0.02), (0.601, 0.0, 0.05),
                                   (0.603, 0.0, 0.045), (0.62, 0.0, 0.031), (0.59, 0.0, 0.04)])
def test_closest_on_stairs_is_the_distance_to_the_profile(point):
    p = np.array(point)
    d, nx, nz = STAIRS.closest(p)
    assert abs(d) == pytest.approx(brute_distance(STAIRS, p), abs=1e-9)
    assert STAIRS.signed_distance(p) == d             # the exact distance beside risers
    got = kane.terrain_closest(p[0], p[2], np.array(STAIRS.x), np.array(STAIRS.z))
    assert got == pytest.approx((d, nx, nz), abs=1e-12)


def test_side_slope_heights_normals_and_path():
    """Rise tan(10) cos(30) along x and tan(10) sin(30) along y; the normal across both."""
    x, y = 2.0, 0.3
    h = SIDE.height(x, y)
    assert SIDE.height(x + 0.01, y) - h == pytest.approx(0.01 * math.tan(TEN) * math.cos(YAW))
    assert SIDE.height(x, y + 0.01) - h == pytest.approx(0.01 * math.tan(TEN) * math.sin(YAW))
    n = SIDE.normal(x, y)
    grad = np.array([-math.tan(TEN) * math.cos(YAW), -math.tan(TEN) * math.sin(YAW), 1.0])
    assert n == pytest.approx(grad / np.linalg.norm(grad))
    # the path along x at y = 0 crosses the ramp's foot at x = 0.6 and leaves its top at
    end = 0.6 + RAMP_LENGTH * math.cos(TEN) / math.cos(YAW)
    assert SIDE.course_end() == pytest.approx(end)
    grade = math.tan(TEN) * math.cos(YAW)
    assert SIDE.path_length(0.0, end) == pytest.approx(0.6 + (end - 0.6) * math.hypot(1, grade))
    R = SIDE.surface_rotation(x, y)
    assert R.T @ R == pytest.approx(np.eye(3), abs=1e-12)
    assert R[:, 2] == pytest.approx(n) and R[1, 0] == pytest.approx(0.0, abs=1e-15)


def test_side_slope_mesh_lies_on_the_surface():
    points, triangles = SIDE.mesh()
    p = np.asarray(points)
    for q in p:
        assert SIDE.height(q[0], q[1]) == pytest.approx(q[2], abs=1e-9)
        assert abs(SIDE.across(q[0], q[1])) == pytest.approx(3.0)
    for a, b, c in triangles:
        assert np.cross(p[b] - p[a], p[c] - p[a])[2] > 0.0
    inside = np.array([2.0, 0.3, SIDE.height(2.0, 0.3) + 0.05])
    assert SIDE.signed_distance(inside) == pytest.approx(0.05 * math.cos(TEN), rel=1e-9)


def test_default_options_build_the_same_terrains():
    """Yaw 0, a 1 m platform and the reference width are today's ramps, mesh included."""
    for kind in ("ramp", "ramps"):
        explicit = make_terrain(kind, ramp_yaw_deg=0.0, platform_length=1.0, ramp_width=1.524)
        assert explicit == make_terrain(kind) == (ramps([10.0]) if kind == "ramp"
                                                  else ramps([10.0] * 4))
        assert explicit.mesh_with_edges() == make_terrain(kind).mesh_with_edges()
        assert not explicit.turned and explicit.heading == 0.0


@pytest.mark.parametrize("kwargs, match", [
    (dict(kind="steps", step_length=0.01), "step_length"),
    (dict(kind="steps", step_height=0.0), "step_height"),
    (dict(kind="steps", step_height=0.3), "step_height"),
    (dict(kind="steps", step_count=0), "step_count"),
    (dict(kind="steps", step_count=2.5), "step_count"),
    (dict(kind="ramp", ramp_yaw_deg=75.0), "ramp_yaw_deg"),
    (dict(kind="ramp", ramp_yaw_deg="left"), "ramp_yaw_deg"),
    (dict(kind="ramps", platform_length=-1.0), "platform_length"),
    (dict(kind="ramp", ramp_width=0.0), "ramp_width"),
])
def test_bad_course_options_are_refused(kwargs, match):
    with pytest.raises(ConfigurationError, match=match):
        make_terrain(**kwargs)


def test_the_turned_contact_is_the_contact_without_a_turn():
    """kane.terrain_contact: bit for bit kane.contact on an unturned model; on a turned
    one the same forces turned, for toes turned with the terrain."""
    model = np.zeros(kane.MODEL_SIZE)
    for name, value in (("half_width", 0.76), ("radius", RADIUS), ("k", CONTACT.stiffness),
                        ("c", CONTACT.damping), ("mu", CONTACT.friction),
                        ("zone", CONTACT.friction_zone)):
        model[kane.MODEL[name]] = value
    ramp = ramps([10.0])
    terrain = np.array([ramp.x, ramp.z])
    rng = np.random.default_rng(1)
    toes = np.column_stack([rng.uniform(0.5, 2.0, 4), rng.uniform(-0.3, 0.3, 4), np.zeros(4)])
    toes[:, 2] = [ramp.height(x) + RADIUS - 1e-3 for x in toes[:, 0]]
    vel, spin = rng.normal(0.0, 0.1, (4, 3)), rng.normal(0.0, 1.0, (4, 3))
    plain = kane.contact(toes, vel, spin, terrain[0], terrain[1], 0.76, RADIUS,
                         CONTACT.stiffness, CONTACT.damping, CONTACT.friction,
                         CONTACT.friction_zone, 1.0)
    model[kane.MODEL["rolling_toes"]] = 1.0
    same = kane.terrain_contact(toes, vel, spin, terrain, model)
    for a, b in zip(plain, same, strict=True):
        assert np.array_equal(a, b)
    c, s, o = math.cos(0.4), math.sin(0.4), 0.6
    turn = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    model[kane.MODEL["terrain_cos"]], model[kane.MODEL["terrain_sin"]] = c, s
    model[kane.MODEL["terrain_origin"]] = o
    shift = np.array([o, 0.0, 0.0])
    F, Fn, gaps, normals, C, K = kane.terrain_contact((toes - shift) @ turn.T + shift,
                                                      vel @ turn.T, spin @ turn.T, terrain, model)
    assert np.allclose(F, plain[0] @ turn.T, atol=1e-9) and np.allclose(Fn, plain[1])
    assert np.allclose(gaps, plain[2]) and np.allclose(normals, plain[3] @ turn.T)
    assert np.allclose(C, turn @ plain[4] @ turn.T) and np.allclose(K, turn @ plain[5] @ turn.T)


# ---------------------------------------------------------------------- a toe at a riser
PUSH = 20.0                      # N, along +x, into the riser
Z_TOE = 0.02                     # m, the toe centre: its sphere clears the lower tread


def riser_equilibrium() -> float:
    """Centre x (m) at which the riser's normal force balances the push, by the profile:
    the sphere pressed fn / k into the riser's face, fn = PUSH / |n_x|."""
    dx, dz = RISER_RUN, 0.03
    nx, nz = -dz / math.hypot(dx, dz), dx / math.hypot(dx, dz)   # the face's normal
    gap = RADIUS - PUSH / abs(nx) / CONTACT.stiffness      # centre to face, along it
    return RISER + (gap - Z_TOE * nz) / nx                 # the face runs through (RISER, 0)


def toe_system(x: float, z: float, free: list[int], vx: float = 0.0,
               damping: float = CONTACT.damping):
    """One toe sphere (10 kg) on the stairs, free only along ``free``, moving at ``vx``
    (m/s) along x, frictionless, with the contact ``damping`` (N.s/m)."""
    import exudyn as exu
    import exudyn.utilities as eu

    from plant.contact import add_sphere_terrain_pairs

    from .test_contact_laws import MASS

    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    ground = mbs.CreateGround()
    body = mbs.CreateRigidBody(inertia=eu.InertiaSphere(MASS, RADIUS), referencePosition=[x, 0, z],
                               gravity=[0.0, 0.0, -GRAVITY], initialVelocity=[vx, 0.0, 0.0])
    axes = [0 if i in free else 1 for i in range(6)]
    mbs.CreateGenericJoint(itemNumbers=[ground, body], position=[x, 0.0, z],
                           constrainedAxes=axes, useGlobalFrame=True)
    toe = mbs.AddMarker(eu.MarkerBodyRigid(bodyNumber=body, localPosition=[0.0, 0.0, 0.0]))
    origin = mbs.AddMarker(eu.MarkerBodyRigid(bodyNumber=ground, localPosition=[0.0, 0.0, 0.0]))
    add_sphere_terrain_pairs(mbs, toe, origin, STAIRS, RADIUS, 0.0, CONTACT.friction_zone,
                             CONTACT.stiffness, damping)
    return sc, mbs, body


def test_a_toe_pushed_against_a_riser_is_held_by_both_laws():
    """A toe on a horizontal slider at 20 mm, pushed 20 N into the 30 mm riser: both
    laws hold it where the riser's face is pressed by fn / k, and push back."""
    import exudyn as exu
    import exudyn.utilities as eu

    from .test_contact_laws import solve

    x_eq = riser_equilibrium()
    tx, tz = np.array(STAIRS.x), np.array(STAIRS.z)
    lo, hi = x_eq - 1e-3, x_eq + 1e-3           # the minimal law: bisect x for F_x = -PUSH
    for _ in range(80):
        x = 0.5 * (lo + hi)
        F = kane.contact(np.array([[x, 0.0, Z_TOE]] * kane.NL), np.zeros((kane.NL, 3)),
                         np.zeros((kane.NL, 3)), tx, tz, STAIRS.width / 2, RADIUS,
                         CONTACT.stiffness, CONTACT.damping, 0.0, CONTACT.friction_zone,
                         0.0)[0]
        lo, hi = (x, hi) if -F[0, 0] < PUSH else (lo, x)
    assert x == pytest.approx(x_eq, abs=1e-7)
    assert F[0, 0] < 0.0 and F[0, 2] > 0.0      # back, and a little up the steep face

    # 20 times the contact damping, so that it is at rest after 0.5 s (as test_contact_laws)
    _, mbs, body = toe_system(x_eq - 2e-3, Z_TOE, free=[0], damping=20.0 * CONTACT.damping)
    marker = mbs.AddMarker(eu.MarkerBodyPosition(bodyNumber=body, localPosition=[0, 0, 0]))
    mbs.AddLoad(eu.LoadForceVector(markerNumber=marker, loadVector=[PUSH, 0.0, 0.0]))
    solve(mbs, 0.5, 1000)
    xe = mbs.GetObjectOutputBody(body, exu.OutputVariableType.Position,
                                 localPosition=[0.0, 0.0, 0.0])[0]
    assert xe == pytest.approx(x_eq, abs=2e-6)


def test_a_toe_running_into_a_riser_stops_on_both_plants():
    """Sliding along the lower tread at 0.5 m/s under gravity: the riser stops it; the toe
    neither passes through it nor jumps onto the step."""
    import exudyn as exu

    from .test_contact_laws import MASS, solve

    start, z0 = RISER - 0.05, STAIRS.height(0.0) + RADIUS - MASS * GRAVITY / CONTACT.stiffness
    sc, mbs, body = toe_system(start, z0, free=[0, 2], vx=0.5)
    path = []
    out = exu.OutputVariableType.Position

    def record(mbs_, t):
        path.append(mbs_.GetObjectOutputBody(body, out, localPosition=[0, 0, 0]))
        return True

    solve(mbs, 0.4, 4000, pre_step=record)
    exudyn_path = np.array(path[1:])
    # the minimal law, one point mass, semi-implicit Euler at 0.1 ms
    tx, tz = np.array(STAIRS.x), np.array(STAIRS.z)
    p, v, h = np.array([start, 0.0, z0]), np.array([0.5, 0.0, 0.0]), 1e-4
    minimal_path = []
    for _ in range(4000):
        F = kane.contact(np.array([p] * kane.NL), np.array([v] * kane.NL),
                         np.zeros((kane.NL, 3)), tx, tz, STAIRS.width / 2, RADIUS,
                         CONTACT.stiffness, CONTACT.damping, 0.0, CONTACT.friction_zone,
                         0.0)[0][0]
        v = v + h * (F / MASS + np.array([0.0, 0.0, -GRAVITY]))
        p = p + h * v
        minimal_path.append(p.copy())
    # touching the riser's face at the toe's height; then pressed about v sqrt(m / k) in
    nx = 0.03 / math.hypot(0.03, RISER_RUN)
    touch = RISER + z0 * RISER_RUN / 0.03 - RADIUS / nx
    press = 0.5 * math.sqrt(MASS / CONTACT.stiffness) / nx
    for trace in (exudyn_path, np.array(minimal_path)):
        assert trace[:, 0].max() - touch == pytest.approx(press, rel=0.15)   # 2.9 mm
        assert trace[:, 2].max() < z0 + 0.002                 # not onto the step
        assert trace[-1, 0] < touch - 0.05                    # pushed back, 0.45 m/s


# ---------------------------------------------------------------------- the robot on a side slope
SIDE_OPTIONS = dict(terrain="ramp", ramp_angle_deg=10.0, ramp_yaw_deg=30.0, ramp_width=6.0,
                    start_x=2.0, reduced=True)


@pytest.fixture(scope="module", params=["minimal", "exudyn"])
def side_stance(request):
    """The reduced robot held in its start pose on the 10 deg ramp turned 30 deg, 2 s."""
    kind = MinimalPlant if request.param == "minimal" else LaelapsPlant
    plant = started(kind(**SIDE_OPTIONS))
    path = run_pd(plant, 2.0, record=lambda p: (p.get("body.x"), p.get("body.y"),
                                                p.get("body.z")))
    return plant, np.array(path)


def test_on_a_side_slope_the_normal_forces_carry_the_weight(side_stance):
    """Friction takes the downhill part of the weight: the normal forces sum to
    m g cos(10 deg), the weight's part along the slope's normal, within 1 %."""
    plant, _ = side_stance
    total = sum(plant.get(f"{leg}.toe.contact_force") for leg in LEGS)
    weight = plant.total_mass * GRAVITY
    assert total == pytest.approx(weight * math.cos(TEN), rel=1e-2)


def test_on_a_side_slope_friction_holds_the_robot(side_stance):
    """Standing across the slope: in the last 0.5 s the body moves at most at the creep
    of the regularised friction (below its 1e-2 m/s zone a loaded toe slips at about
    zone x tan(10 deg) / mu = 1.5 mm/s; 3 mm/s allowed), not a slide, and stays parallel
    to the ground (its roll and pitch those of the surface)."""
    plant, path = side_stance
    creep = np.linalg.norm(path[-1] - path[-500]) / 0.5
    assert creep < 3e-3
    R = SIDE.surface_rotation(2.0)
    roll, pitch = math.atan2(R[2, 1], R[2, 2]), math.asin(-R[2, 0])
    assert plant.get("body.roll") == pytest.approx(roll, abs=0.01)
    assert plant.get("body.pitch") == pytest.approx(pitch, abs=0.01)
    assert roll == pytest.approx(math.asin(math.sin(TEN) * math.sin(YAW)))  # 4.98 deg, left up


@pytest.mark.parametrize("kind", [MinimalPlant, LaelapsPlant], ids=["minimal", "exudyn"])
def test_the_robot_stands_across_a_stair_on_both_plants(kind):
    """Dropped 40 mm with its front toes over the first 30 mm tread and its hind toes
    on the platform: it settles with the front toes on the step, pitched nose up by the
    step over the toes' spacing, the (vertical) normal forces carrying the weight."""
    plant = started(kind(terrain="steps", step_height=0.03, step_length=0.3, step_count=3,
                         start_x=0.45, start_height=0.04, reduced=True))
    run_pd(plant, 1.5)
    toes = (plant.toe_positions() if kind is MinimalPlant else
            {leg: plant._pos(h.toe_body, h.toe_local) for leg, h in plant.legs.items()})
    for leg in LEGS:
        front = leg.endswith("F")
        assert (toes[leg][0] > RISER + RISER_RUN + RADIUS) == front
        assert toes[leg][2] == pytest.approx((0.03 if front else 0.0) + RADIUS, abs=1e-3)
    total = sum(plant.get(f"{leg}.toe.contact_force") for leg in LEGS)
    assert total == pytest.approx(plant.total_mass * GRAVITY, rel=1e-2)
    spacing = toes["LF"][0] - toes["LH"][0]
    assert -plant.get("body.pitch") == pytest.approx(math.asin(0.03 / spacing), abs=0.01)
