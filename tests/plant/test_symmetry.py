"""Left-right symmetry: a mirror-symmetric robot on its mirrored gait moves as the mirror image.

Mirroring in the body's x-z plane swaps the left and right legs; for a trot it swaps the
diagonal pairs' phases. A model whose data are mirror-symmetric (hips at +-0.2 m, every
link planar: no lateral CoM offset, no lateral products of inertia) must then give the
mirrored motion: x, z and pitch the same, y, roll and yaw of opposite sign. Any one-sided
error in how a plant places or connects the legs breaks it. The reference model's own data
are not symmetric (its hips, and one leg's link data on all four legs), which the last test
shows the comparison sees.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from controller import LaelapsController
from cosim import Master
from cosim.master import matching_connections
from plant import LaelapsPlant, MinimalPlant
from plant.laelaps import LaelapsParameters

TROT = {"LF": 0.0, "RF": math.pi, "LH": math.pi, "RH": 0.0}
MIRRORED_TROT = {"LF": math.pi, "RF": 0.0, "LH": 0.0, "RH": math.pi}
POSE = ("x", "y", "z", "roll", "pitch", "yaw")
MIRROR_SIGN = np.array([1, -1, 1, -1, 1, -1])


def mirrored(p: LaelapsParameters) -> LaelapsParameters:
    """``p`` with its hips mirrored (left and right offsets swapped and negated)."""
    b = p.body
    return replace(p, body=replace(b, hip_y_left=-b.hip_y_right, hip_y_right=-b.hip_y_left))


def trot_pose(plant_type, params: LaelapsParameters, phases: dict[str, float],
              seconds: float) -> np.ndarray:
    """Body pose at each 1 ms step of the fixed-centre trot up the 10 deg ramp."""
    # the derivative on the velocity input: the default's backward difference of the error
    # divides the Exudyn solver's 1e-8 Newton tolerance by the 1 ms period, and that noise
    # alone grows the mirror difference to 5e-5 in 0.3 s (7.6e-10 with this derivative)
    comps = {"plant": plant_type(terrain="ramp", ramp_angle_deg=10.0, params=params,
                                 reduced=True),
             "controller": LaelapsController(derivative="velocity")}
    master = Master(comps, matching_connections(comps, "controller", "plant")
                    + matching_connections(comps, "plant", "controller"), step_size=1e-3)
    for leg, phase in phases.items():
        master.set(f"controller.{leg}.trajectory.phase", phase)
    master.initialize()
    rows = []
    for _ in range(int(round(seconds / 1e-3))):
        master.step()
        rows.append([master.get(f"plant.body.{n}") for n in POSE])
    master.terminate()
    return np.array(rows)


def mirror_difference(plant_type, params: LaelapsParameters, seconds: float) -> np.ndarray:
    """Largest |pose - mirrored pose| over the trot, per pose value (m, rad)."""
    pose = trot_pose(plant_type, params, TROT, seconds)
    image = trot_pose(plant_type, mirrored(params), MIRRORED_TROT, seconds)
    return np.abs(pose - MIRROR_SIGN * image).max(axis=0)


def test_the_exudyn_plant_moves_as_its_mirror_image():
    # 0.3 s: several toe touch-downs of both pairs; the Newton tolerance is 1e-8
    diff = mirror_difference(LaelapsPlant, LaelapsParameters().mirror_symmetric(), 0.3)
    assert diff.max() < 1e-6, dict(zip(POSE, diff, strict=True))


def test_the_minimal_plant_moves_as_its_mirror_image():
    # its contact events amplify round-off after about 0.15 s (a 1e-9 m change does the
    # same), so only the first 0.1 s can tell; there the image agrees to round-off
    diff = mirror_difference(MinimalPlant, LaelapsParameters().mirror_symmetric(), 0.1)
    assert diff.max() < 1e-12, dict(zip(POSE, diff, strict=True))


@pytest.mark.parametrize("plant_type", [LaelapsPlant, MinimalPlant])
def test_the_reference_models_one_sided_link_data_break_the_mirror(plant_type):
    # symmetric hips, but the reference's link data (the same leg on both sides): the
    # comparison must see that asymmetry, else the two tests above prove nothing
    p = LaelapsParameters()
    p = replace(p, body=replace(p.body, hip_y_left=0.2, hip_y_right=-0.2))
    diff = mirror_difference(plant_type, p, 0.05)
    assert diff[3] > 1e-6 and diff[5] > 1e-6, dict(zip(POSE, diff, strict=True))
