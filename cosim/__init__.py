"""Co-simulation layer: FMI 2.0 co-simulation style components, a master, FMU import.

Knows nothing of robots: it imports none of the project's other packages.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from .component import Component, ComponentState, State, real
from .errors import (
    AlgebraicLoopError,
    ConfigurationError,
    CosimError,
    LifecycleError,
    StepFailed,
    StopRequested,
)
from .variables import Causality, ModelDescription, Variability, Variable

if TYPE_CHECKING:  # pragma: no cover
    from .fmu import FmuComponent, FmuError
    from .master import Master
    from .recorder import Recorder
    from .scenario import ScenarioError, load_scenario

__all__ = [
    "AlgebraicLoopError", "Causality", "Component", "ComponentState", "ConfigurationError",
    "CosimError", "FmuComponent", "FmuError", "LifecycleError", "Master", "ModelDescription",
    "Recorder",
    "ScenarioError", "State", "StepFailed", "StopRequested", "Variability", "Variable",
    "load_scenario", "real",
]

_LAZY = {
    "Master": ".master",
    "Recorder": ".recorder",
    "FmuComponent": ".fmu",  # imports fmpy only when an FMU is used
    "FmuError": ".fmu",
    "load_scenario": ".scenario",
    "ScenarioError": ".scenario",
}


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'cosim' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(module, __name__), name)
    globals()[name] = value
    return value
