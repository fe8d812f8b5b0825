"""The minimal plant's ramp slope as a tunable parameter (a per-episode draw).

A plant built on one slope and tuned to another stands on that other slope as one built
there does (the same trajectory bit for bit, normal forces that carry m g cos(slope));
a restore undoes the change; a bad angle is refused in one line and leaves the old one.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from cosim.errors import ConfigurationError
from plant import MinimalPlant
from plant.laelaps import GRAVITY, LEGS
from plant.terrain import make_terrain

from .helpers import run_pd, started

ON_THE_RAMP = 2.0
"""m, world x of the start pose: on the ramp, 1.4 m past its foot (the ramp begins at
0.6 m)."""


def outputs(plant) -> list[np.ndarray]:
    return run_pd(plant, 0.3, record=lambda p: p.get_real(np.arange(len(p._values))).copy())


def test_a_tuned_slope_is_the_slope_a_plant_is_built_on():
    built = started(MinimalPlant(terrain="ramp", ramp_angle_deg=15.0, start_x=ON_THE_RAMP))
    tuned = started(MinimalPlant(terrain="ramp", ramp_angle_deg=10.0, start_x=ON_THE_RAMP))
    tuned.set("ramp_angle_deg", 15.0)
    assert tuned.terrain == make_terrain("ramp", 15.0)
    tuned.set_state(built.get_state())        # the robot as placed on the 15 deg ramp
    assert tuned.get("ramp_angle_deg") == 15.0
    assert all(np.array_equal(a, b) for a, b in zip(outputs(tuned), outputs(built),
                                                     strict=True))
    run_pd(tuned, 0.7, start_step=300)        # settled, held by friction on the slope
    normal = sum(tuned.get(f"{leg}.toe.contact_force") for leg in LEGS)
    weight = tuned.total_mass * GRAVITY
    assert normal == pytest.approx(weight * math.cos(math.radians(15.0)), rel=2e-3)
    assert abs(normal - weight * math.cos(math.radians(10.0))) > 0.01 * weight


def test_a_restore_undoes_a_tuned_slope():
    plant = started(MinimalPlant(terrain="ramp", ramp_angle_deg=10.0))
    state = plant.get_state()
    first = outputs(plant)
    plant.set_state(state)
    plant.set("ramp_angle_deg", -12.0)
    assert plant.terrain == make_terrain("ramp", -12.0)
    plant.set_state(state)
    assert plant.get("ramp_angle_deg") == 10.0 and plant.terrain == make_terrain("ramp", 10.0)
    assert all(np.array_equal(a, b) for a, b in zip(outputs(plant), first, strict=True))


@pytest.mark.parametrize("value, message", [
    (50.0, "terrain: ramp angle must be within +-45 deg, got 50.0"),
    (math.nan, "ramp_angle_deg must be a finite number, got nan"),
])
def test_a_bad_slope_is_refused_in_one_line_and_leaves_the_old(value, message):
    plant = started(MinimalPlant(terrain="ramp", ramp_angle_deg=10.0))
    with pytest.raises(ConfigurationError, match=re.escape(message)) as info:
        plant.set("ramp_angle_deg", value)
    assert "\n" not in str(info.value)
    assert plant.get("ramp_angle_deg") == 10.0 and plant.terrain == make_terrain("ramp", 10.0)


def test_only_a_single_ramp_has_a_tunable_slope():
    """A course's ramps, stairs or flat ground have no ``ramp_angle_deg`` to tune."""
    for terrain in ("flat", "ramps", "steps"):
        names = {v.name for v in MinimalPlant(terrain=terrain).model_description.variables}
        assert "ramp_angle_deg" not in names
