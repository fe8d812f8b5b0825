"""Plants of the Laelaps II co-simulation, each a :class:`cosim.Component`.

- :class:`LaelapsPlant`: the robot in Exudyn (full mechanism, or ``reduced=True``).
- :class:`MinimalPlant`: the reduced robot in minimal coordinates, no Exudyn (fast).
- :class:`LegRig`: one leg of the Exudyn model on a vertical slider, for validating
  the controller.
- :class:`JointServo`: linear joint-servo models (python-control) for controller tests.

Imports :mod:`cosim` only, never the controller. The plant classes are imported on
first use: the Exudyn plants (``LaelapsPlant``, ``LegRig``) so that :class:`MinimalPlant`
works without Exudyn installed, and all of them so that the parameters and terrains
(:mod:`plant.laelaps`, :mod:`plant.terrain`) load without numba, Exudyn or
python-control.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from .laelaps import LEGS, LaelapsParameters
from .terrain import Terrain, flat, make_terrain, ramps

if TYPE_CHECKING:  # pragma: no cover
    from .minimal import MinimalPlant
    from .quadruped import LaelapsPlant
    from .rig import LegRig
    from .servo import JointServo

__all__ = ["LEGS", "JointServo", "LaelapsParameters", "LaelapsPlant", "LegRig", "MinimalPlant",
           "Terrain", "flat", "make_terrain", "ramps"]

#: The names imported on first use, and their modules.
_LAZY_CLASSES = {"LaelapsPlant": ".quadruped", "LegRig": ".rig", "MinimalPlant": ".minimal",
                 "JointServo": ".servo"}


def __getattr__(name: str) -> Any:
    if name in _LAZY_CLASSES:
        import importlib

        value = getattr(importlib.import_module(_LAZY_CLASSES[name], __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'plant' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
