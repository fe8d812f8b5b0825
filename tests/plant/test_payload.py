"""The payload (a point mass on the trunk) and the start-pose offset, on both plants.

Static checks on frictionless flat ground with the joint PD holding the start pose: the
contact forces carry the robot and its payload, a payload ahead of the trunk's centre of
mass loads the front legs by the lever rule, a payload of 0 kg changes nothing, and
the payload follows the tunable-parameter contract (set between steps, undone by a
restore, bad values refused).
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from cosim.errors import ConfigurationError
from plant import LaelapsPlant, MinimalPlant
from plant.laelaps import GRAVITY, LEGS

from .helpers import run_pd, started

PAYLOAD = 10.0
"""kg, the payload of the static checks (a quarter of the trunk)."""

AHEAD = 0.1
"""m, its offset ahead of the trunk's centre of mass."""

PLANTS = {"exudyn": lambda **kw: LaelapsPlant(reduced=True, **kw),
          "exudyn-full": lambda **kw: LaelapsPlant(reduced=False, **kw),
          "minimal": lambda **kw: MinimalPlant(reduced=True, **kw),
          "minimal-full": lambda **kw: MinimalPlant(reduced=False, **kw)}


def toe_world(plant) -> dict[str, np.ndarray]:
    """Toe sphere centres (world), m, by leg, on either plant."""
    if isinstance(plant, MinimalPlant):
        return plant.toe_positions()
    return {leg: plant._pos(h.toe_body, h.toe_local) for leg, h in plant.legs.items()}


def settled(kind: str, mass: float, x: float = 0.0, seconds: float = 1.0):
    """A plant of ``kind`` carrying ``mass`` kg ``x`` m ahead of the trunk's centre of
    mass, held in its start pose on frictionless ground for ``seconds``."""
    plant = started(PLANTS[kind](friction=0.0))
    plant.set("payload_mass", mass)
    plant.set("payload_x", x)
    run_pd(plant, seconds)
    return plant


def normal_forces(plant) -> dict[str, float]:
    return {leg: plant.get(f"{leg}.toe.contact_force") for leg in LEGS}


@pytest.fixture(scope="module", params=list(PLANTS))
def pair(request):
    """The same plant settled without and with the payload ahead of its centre of mass."""
    return (settled(request.param, 0.0), settled(request.param, PAYLOAD, AHEAD))


def test_contact_forces_carry_robot_and_payload(pair):
    bare, loaded = pair
    assert loaded.total_mass == pytest.approx(bare.total_mass + PAYLOAD, abs=1e-9)
    assert bare.total_mass == pytest.approx(bare.params.total_mass, abs=1e-9)
    for plant in pair:
        weight = plant.total_mass * GRAVITY
        assert sum(normal_forces(plant).values()) == pytest.approx(weight, rel=0.01)


def test_a_payload_ahead_loads_the_front_legs_by_the_lever_rule(pair):
    """Frictionless ground: the normal forces alone balance the weight's moment, so the
    added weight m g at x_p splits between the front and hind toe lines (x_f, x_h) as
    (x_p - x_h) / (x_f - x_h) : (x_f - x_p) / (x_f - x_h), x measured after settling.
    What the rule leaves out: left and right toes off their line's mean x (under a
    millimetre) and the trunk's pitch under the load (0.2 mrad: 0.1 mm of CoM shift at
    0.6 m of height); both plants meet it to 0.1 % of m g. 0.5 % (3 mm of lever arm over
    the 0.58 m between the lines) is asserted."""
    bare, loaded = pair
    added = PAYLOAD * GRAVITY
    toes = toe_world(loaded)
    x_f = np.mean([toes[leg][0] for leg in LEGS if leg[1] == "F"])
    x_h = np.mean([toes[leg][0] for leg in LEGS if leg[1] == "H"])
    p, R = body_pose(loaded)
    x_p = (p + R @ (loaded._com_local + np.array([AHEAD, 0.0, 0.0])))[0]
    share = (x_p - x_h) / (x_f - x_h)
    before, after = normal_forces(bare), normal_forces(loaded)
    front = sum(after[leg] - before[leg] for leg in LEGS if leg[1] == "F")
    hind = sum(after[leg] - before[leg] for leg in LEGS if leg[1] == "H")
    assert share > 0.6                                 # ahead of the centre: mostly front
    assert front > hind > 0.0
    assert front == pytest.approx(share * added, abs=0.005 * added)
    assert hind == pytest.approx((1.0 - share) * added, abs=0.005 * added)


def body_pose(plant) -> tuple[np.ndarray, np.ndarray]:
    """The trunk's reference point (world, m) and rotation, on either plant."""
    if isinstance(plant, MinimalPlant):
        return plant.body_pose()
    x, R, _, _ = plant._body_frames.frame(plant.trunk)
    return x, R


@pytest.mark.parametrize("kind", ["exudyn", "minimal"])
def test_a_payload_of_zero_kg_changes_nothing(kind):
    """Placed anywhere, 0 kg leaves every output bit-identical; and a payload taken off
    again (set back to 0 kg) leaves the model as built."""
    def run(plant) -> np.ndarray:
        return np.array(run_pd(plant, 0.2, record=lambda p: p.get_real(
            np.arange(len(p._values)))[:-4].copy()))

    plain = run(started(PLANTS[kind]()))
    placed = started(PLANTS[kind]())
    for name, value in (("payload_x", 0.3), ("payload_y", -0.1), ("payload_z", 0.2)):
        placed.set(name, value)
    assert np.array_equal(run(placed), plain)
    again = started(PLANTS[kind]())
    again.set("payload_mass", 5.0)
    again.set("payload_mass", 0.0)
    assert again.total_mass == PLANTS[kind]().total_mass
    assert np.array_equal(run(again), plain)


@pytest.mark.parametrize("kind", ["exudyn", "minimal"])
def test_the_payload_is_tunable_and_a_restore_undoes_it(kind):
    plant = started(PLANTS[kind]())
    run_pd(plant, 0.05)
    state = plant.get_state()
    first = run_pd(plant, 0.1, start_step=50, record=lambda p: p.get("body.z"))
    plant.set_state(state)
    plant.set("payload_mass", 20.0)
    assert plant.total_mass == pytest.approx(plant.params.total_mass + 20.0)
    loaded = run_pd(plant, 0.1, start_step=50, record=lambda p: p.get("body.z"))
    assert loaded[-1] < first[-1] - 1e-4                # the extra weight sinks the body
    plant.set_state(state)
    assert plant.get("payload_mass") == 0.0
    assert plant.total_mass == pytest.approx(plant.params.total_mass, abs=1e-12)
    assert run_pd(plant, 0.1, start_step=50, record=lambda p: p.get("body.z")) == first


@pytest.mark.parametrize("kind", ["exudyn", "minimal"])
@pytest.mark.parametrize("name, value, message", [
    ("payload_mass", -1.0, "payload_mass must be a finite number >= 0 kg"),
    ("payload_mass", math.nan, "payload_mass must be a finite number >= 0 kg"),
    ("payload_y", math.inf, "payload_y must be a finite number (m)"),
])
def test_a_bad_payload_is_refused_in_one_line(kind, name, value, message):
    plant = started(PLANTS[kind]())
    with pytest.raises(ConfigurationError, match=re.escape(message)) as info:
        plant.set(name, value)
    assert "\n" not in str(info.value)
    assert plant.get(name) == 0.0                       # the old value holds


# ---------------------------------------------------------------------- start pose
@pytest.mark.parametrize("kind", list(PLANTS))
def test_an_offset_start_pose_turns_and_lifts_the_robot(kind):
    """From the level start: roll, pitch and yaw become the offsets, the lowest toe is
    ``height`` above the ground, the joints keep their angles, and the robot lands and
    stands."""
    plant = started(PLANTS[kind]())
    angles = {n: plant.get(f"LF.{n}.angle") for n in ("hip", "knee")}
    plant.offset_pose(height=0.01, roll=0.05, pitch=-0.03, yaw=0.2)
    for name, value in (("roll", 0.05), ("pitch", -0.03), ("yaw", 0.2)):
        assert plant.get(f"body.{name}") == pytest.approx(value, abs=1e-9)
    radius = plant.params.leg.toe_radius
    gaps = [plant.terrain.signed_distance(p) - radius for p in toe_world(plant).values()]
    assert min(gaps) == pytest.approx(0.01, abs=1e-9)
    assert max(gaps) > 0.02                             # the roll and pitch tilt the legs
    assert {n: plant.get(f"LF.{n}.angle") for n in angles} == pytest.approx(angles, abs=1e-9)
    run_pd(plant, 0.4)
    assert sum(normal_forces(plant).values()) > 0.5 * plant.total_mass * GRAVITY
    assert plant.get("body.yaw") == pytest.approx(0.2, abs=0.02)


@pytest.mark.parametrize("kind", ["exudyn", "minimal"])
def test_a_bad_start_pose_offset_is_refused(kind):
    plant = started(PLANTS[kind]())
    for kw, message in ((dict(height=-0.01), "height must be a finite number >= 0 m"),
                        (dict(yaw=2.0), "yaw must be a finite angle within +-pi/2 rad"),
                        (dict(roll=math.nan), "roll must be a finite angle")):
        with pytest.raises(ConfigurationError, match=re.escape(message)):
            plant.offset_pose(**kw)
    run_pd(plant, 0.01)
    with pytest.raises(ConfigurationError, match="the robot must be at rest"):
        plant.offset_pose(height=0.01)
