"""Plants of the Laelaps II co-simulation, each a :class:`cosim.Component`.

- :class:`LaelapsPlant`: the robot in Exudyn (full mechanism, or ``reduced=True``).
- :class:`MinimalPlant`: the reduced robot in minimal coordinates, no Exudyn (fast).
- :class:`LegRig`: one leg on a vertical slider, for validating the controller.
- :class:`JointServo`: linear joint-servo models (python-control) for controller tests.

Imports :mod:`cosim` only, never the controller.
"""

from __future__ import annotations

from .laelaps import LEGS, LaelapsParameters
from .minimal import MinimalPlant
from .quadruped import LaelapsPlant
from .rig import LegRig
from .servo import JointServo
from .terrain import Terrain, flat, make_terrain, ramps

__all__ = ["LEGS", "JointServo", "LaelapsParameters", "LaelapsPlant", "LegRig", "MinimalPlant",
           "Terrain", "flat", "make_terrain", "ramps"]
