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


class StopRequested(CosimError):
    """A component asked to end the simulation at a communication point (not a failure).

    An FMU does so with ``fmi2Discard`` from ``fmi2DoStep`` and
    ``fmi2GetBooleanStatus(fmi2Terminated)`` true (FMI 2), or with ``terminateSimulation``
    true from ``fmi3DoStep`` (FMI 3). Whether the step that asked is taken depends on the
    FMU's last successful time (``fmi2GetRealStatus(fmi2LastSuccessfulTime)`` /
    ``lastSuccessfulTime``): where it is the end of the step, the step is complete
    (``step_taken`` true, ``time`` is the step's end); otherwise the step is not taken and
    the component stays at ``time``, where the step started. Either way the component can
    only be read, reset, restored or terminated afterwards. :meth:`cosim.Master.run` ends
    there and returns normally, with the reason in :attr:`cosim.Master.stopped_by`. Not a
    :class:`StepFailed`.

    Parameters
    ----------
    component : str
        Name of the component that asked to stop.
    time : float
        Communication point at which the simulation stops, s: the end of the step when
        ``step_taken``, else the point at which the step that asked started.
    message : str
        Why, in words (what the component or FMU said).
    step_taken : bool
        Whether the component completed the step that asked.
    last_successful_time : float or None
        The FMU's last successful time, s (None: not reported).
    """

    def __init__(self, component: str, time: float, message: str, step_taken: bool = False,
                 last_successful_time: float | None = None) -> None:
        self.component = component
        self.time = float(time)
        self.message = message
        self.step_taken = bool(step_taken)
        self.last_successful_time = (None if last_successful_time is None
                                     else float(last_successful_time))
        super().__init__(f"{component} asked to stop the simulation at t = {self.time:.6g} s: "
                         f"{message}")

    def __reduce__(self):  # keep picklable across processes
        return (type(self), (self.component, self.time, self.message, self.step_taken,
                             self.last_successful_time))
