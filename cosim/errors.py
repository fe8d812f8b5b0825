"""Exceptions of the co-simulation layer.

Every error a user can cause carries a one-line message naming what was wrong and
what was expected, so the CLI can print it without a traceback.
"""

from __future__ import annotations


class CosimError(Exception):
    """Base of every error raised by :mod:`cosim`."""


class LifecycleError(CosimError):
    """A component call made in a state of the FMI life cycle that does not allow it."""


class ConfigurationError(CosimError, ValueError):
    """A wrong name, causality, unit, value or setting given to a component or master."""


class AlgebraicLoopError(ConfigurationError):
    """Connections whose direct feedthrough forms a loop that Gauss-Seidel cannot order."""


class StepFailed(CosimError):
    """A component could not complete a step (diverging solver, NaN, ...).

    Parameters
    ----------
    component : str
        Name of the component that failed.
    time : float
        Communication point at which the failing step started, s.
    cause : str
        What went wrong, in words.
    """

    def __init__(self, component: str, time: float, cause: str) -> None:
        self.component = component
        self.time = float(time)
        self.cause = cause
        super().__init__(f"{component}: step at t = {self.time:.6g} s failed: {cause}")

    def __reduce__(self):  # keep picklable across processes
        return (type(self), (self.component, self.time, self.cause))
