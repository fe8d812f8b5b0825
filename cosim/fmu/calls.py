"""The FMI calls of one loaded FMU: one class per FMI version, the same operations.

:class:`Fmi2Calls` and :class:`Fmi3Calls` map what :class:`~cosim.fmu.FmuComponent`
does (load and instantiate, set up the experiment, enter and leave initialization
mode, step, get and set values, save, restore and free a state, reset, terminate,
free) onto fmpy's ``FMU2Slave`` / ``FMU3Slave`` and the C functions they loaded, so
the component needs no per-version branches. Calls whose status the component checks
are returned as :data:`Call` pairs ``(name, args)`` for it to make; the instance
pointer goes first and is not part of ``args``.
"""

from __future__ import annotations

import ctypes
import os
from collections.abc import Callable
from typing import Any, ClassVar

from .callbacks import STATUS, LogSink, fmi2_callbacks, fmi3_callbacks

#: FMI status codes the component acts on.
DISCARD, ERROR, FATAL = 2, 3, 4

#: ``fmi2StatusKind`` ``fmi2LastSuccessfulTime`` and ``fmi2Terminated``.
_FMI2_LAST_SUCCESSFUL_TIME, _FMI2_TERMINATED = 2, 3

Call = tuple[str, tuple[Any, ...]]
"""An FMI function's name and its arguments after the instance pointer."""

_FMI2_VALUE = {"Real": "Real", "Integer": "Integer", "Enumeration": "Integer",
               "Boolean": "Boolean", "String": "String"}
_FMI2_CTYPE = {"Real": ctypes.c_double, "Integer": ctypes.c_int, "Boolean": ctypes.c_int,
               "String": ctypes.c_char_p}
_FMI3_CTYPE = {
    "Float64": ctypes.c_double, "Float32": ctypes.c_float,
    "Int8": ctypes.c_int8, "UInt8": ctypes.c_uint8, "Int16": ctypes.c_int16,
    "UInt16": ctypes.c_uint16, "Int32": ctypes.c_int32, "UInt32": ctypes.c_uint32,
    "Int64": ctypes.c_int64, "UInt64": ctypes.c_uint64, "Boolean": ctypes.c_bool,
    "String": ctypes.c_char_p,
}


def _limits(tolerance: float | None, start: float, stop: float | None) -> tuple[Any, ...]:
    """FMI's (toleranceDefined, tolerance, startTime, stopTimeDefined, stopTime)."""
    return (tolerance is not None, 0.0 if tolerance is None else tolerance, start,
            stop is not None, 0.0 if stop is None else stop)


class FmiCalls:
    """Our operations on one loaded FMU; see :class:`Fmi2Calls` and :class:`Fmi3Calls`.

    Parameters
    ----------
    slave : fmpy.fmi2.FMU2Slave or fmpy.fmi3.FMU3Slave
        The loaded library (made by :meth:`load`).

    Attributes
    ----------
    functions : dict of str to ctypes function
        fmpy's C functions by name, called without its status checks.
    callbacks : object
        The ctypes callbacks given at instantiation, kept alive with the instance.
    """

    prefix: ClassVar[str]
    instantiate_name: ClassVar[str]
    get_state_name: ClassVar[str]
    set_state_name: ClassVar[str]
    free_state_name: ClassVar[str]

    def __init__(self, slave: Any) -> None:
        self.slave = slave
        self.functions: dict[str, Any] = slave._functions
        self.callbacks: Any = None

    @classmethod
    def load(cls, **kwargs: Any) -> FmiCalls:
        """Load the FMU's library (fmpy's slave constructor takes ``kwargs``)."""
        raise NotImplementedError

    @classmethod
    def status_name(cls, status: int) -> str:
        """``"fmi2Discard"``: the standard's name of a status code."""
        return f"{cls.prefix}{STATUS[status].capitalize()}"

    @property
    def do_step_name(self) -> str:
        """The step function's name, for messages."""
        return f"{self.prefix}DoStep"

    @property
    def component(self) -> Any:
        """The instance pointer (after :meth:`instantiate`)."""
        return self.slave.component

    # -------------------------------------------------------------- life cycle
    def instantiate(self, instance_name: str, unzip_dir: str, logging_on: bool,
                    sink: LogSink, token: int) -> None:
        """Instantiate the co-simulation slave; raise on a NULL instance."""
        raise NotImplementedError

    def setup_experiment(self, tolerance: float | None, start: float,
                         stop: float | None) -> Call | None:
        """The call that sets up the experiment, or None where initialization does it."""
        return None

    def enter_initialization(self, tolerance: float | None, start: float,
                             stop: float | None) -> Call:
        """The call that enters initialization mode."""
        raise NotImplementedError

    def exit_initialization(self) -> Call:
        """The call that leaves initialization mode."""
        return (f"{self.prefix}ExitInitializationMode", ())

    def reset(self) -> Call:
        """The call that resets the instance."""
        return (f"{self.prefix}Reset", ())

    def terminate(self) -> Call:
        """The call that terminates the simulation."""
        return (f"{self.prefix}Terminate", ())

    def stepper(self) -> Callable[[float, float, bool], int]:
        """``step(current_time, step_size, no_set_fmu_state_prior) -> status``."""
        raise NotImplementedError

    def interrupted(self) -> str | None:
        """Why the last step that returned ok did not complete, or None."""
        return None

    def stop_request(self, status: int) -> tuple[str, float | None] | None:
        """What the FMU said in asking to stop after a step that returned ``status``
        (ok, warning or discard) and its last successful time in s (None where it does
        not report one), or None when it did not ask."""
        return None

    def free_instance(self) -> None:
        """Free the instance (fmpy's wrapper)."""
        raise NotImplementedError

    def free_library(self) -> None:
        """Unload the library."""
        self.slave.freeLibrary()

    # -------------------------------------------------------------- FMU states
    def get_state(self, pointer: ctypes.c_void_p) -> Call:
        """The call that saves the state into ``pointer``."""
        return (self.get_state_name, (ctypes.byref(pointer),))

    def set_state(self, pointer: ctypes.c_void_p) -> Call:
        """The call that restores the state ``pointer``."""
        return (self.set_state_name, (pointer,))

    def free_state(self, pointer: ctypes.c_void_p) -> None:
        """Free the saved state ``pointer`` (its status is not checked)."""
        self.functions[self.free_state_name](self.slave.component, ctypes.byref(pointer))

    # -------------------------------------------------------------- values
    def value_functions(self, fmi_type: str) -> tuple[str, str, Any]:
        """The get and set functions' names for variables of ``fmi_type``, and the
        ctypes type of one value."""
        raise NotImplementedError

    def value_function(self, name: str) -> Any:
        """A ctypes function object of its own for ``name`` (no ``argtypes``)."""
        function = self.slave.dll[name]     # a new function object, not fmpy's
        function.restype = ctypes.c_int
        return function

    def value_args(self, component: ctypes.c_void_p, refs: Any, count: ctypes.c_size_t,
                   values: Any) -> tuple[Any, ...]:
        """The arguments of a get or set call on the ``count`` values ``refs``."""
        return (component, refs, count, values)


class Fmi2Calls(FmiCalls):
    """FMI 2.0 co-simulation through ``fmpy.fmi2.FMU2Slave``."""

    prefix = "fmi2"
    instantiate_name = "fmi2Instantiate"
    get_state_name = "fmi2GetFMUstate"
    set_state_name = "fmi2SetFMUstate"
    free_state_name = "fmi2FreeFMUstate"

    @classmethod
    def load(cls, **kwargs: Any) -> Fmi2Calls:
        from fmpy.fmi2 import FMU2Slave

        return cls(FMU2Slave(**kwargs))

    def instantiate(self, instance_name: str, unzip_dir: str, logging_on: bool,
                    sink: LogSink, token: int) -> None:
        self.callbacks = fmi2_callbacks(token)
        self.slave.instantiate(callbacks=self.callbacks, loggingOn=logging_on)

    def setup_experiment(self, tolerance: float | None, start: float,
                         stop: float | None) -> Call:
        return ("fmi2SetupExperiment", _limits(tolerance, start, stop))

    def enter_initialization(self, tolerance: float | None, start: float,
                             stop: float | None) -> Call:
        return ("fmi2EnterInitializationMode", ())

    def stepper(self) -> Callable[[float, float, bool], int]:
        do_step, component = self.functions["fmi2DoStep"], self.slave.component

        def step(current_time: float, step_size: float, final: bool) -> int:
            return do_step(component, current_time, step_size, final)

        return step

    def stop_request(self, status: int) -> tuple[str, float | None] | None:
        """FMI 2: a discard with ``fmi2GetBooleanStatus(fmi2Terminated)`` true; the last
        successful time from ``fmi2GetRealStatus(fmi2LastSuccessfulTime)``."""
        if status != DISCARD:
            return None
        flag = ctypes.c_int(0)
        try:
            get = self.slave.dll["fmi2GetBooleanStatus"]     # our own function object
        except AttributeError:
            return None
        get.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.POINTER(ctypes.c_int)]
        get.restype = ctypes.c_int
        if get(self.slave.component, _FMI2_TERMINATED, ctypes.byref(flag)) != 0 \
                or not flag.value:
            return None
        why = "fmi2DoStep returned fmi2Discard with fmi2Terminated true"
        last = ctypes.c_double(0.0)
        try:
            get_real = self.slave.dll["fmi2GetRealStatus"]
        except AttributeError:
            return why, None
        get_real.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.POINTER(ctypes.c_double)]
        get_real.restype = ctypes.c_int
        if get_real(self.slave.component, _FMI2_LAST_SUCCESSFUL_TIME,
                    ctypes.byref(last)) > 1:         # ok or warning
            return why, None
        return f"{why} (last successful time {last.value:.6g} s)", last.value

    def free_instance(self) -> None:
        self.slave.fmi2FreeInstance(self.slave.component)

    def value_functions(self, fmi_type: str) -> tuple[str, str, Any]:
        name = _FMI2_VALUE[fmi_type]
        return f"fmi2Get{name}", f"fmi2Set{name}", _FMI2_CTYPE[name]


class Fmi3Calls(FmiCalls):
    """FMI 3.0 co-simulation through ``fmpy.fmi3.FMU3Slave``."""

    prefix = "fmi3"
    instantiate_name = "fmi3InstantiateCoSimulation"
    get_state_name = "fmi3GetFMUState"
    set_state_name = "fmi3SetFMUState"
    free_state_name = "fmi3FreeFMUState"

    def __init__(self, slave: Any) -> None:
        super().__init__(slave)
        # fmi3DoStep's outputs: eventHandlingNeeded, terminateSimulation, earlyReturn,
        # lastSuccessfulTime
        self._step_out = (ctypes.c_bool(), ctypes.c_bool(), ctypes.c_bool(), ctypes.c_double())
        self._step_refs = tuple(ctypes.byref(x) for x in self._step_out)

    @classmethod
    def load(cls, **kwargs: Any) -> Fmi3Calls:
        from fmpy.fmi3 import FMU3Slave

        return cls(FMU3Slave(**kwargs))

    def instantiate(self, instance_name: str, unzip_dir: str, logging_on: bool,
                    sink: LogSink, token: int) -> None:
        from fmpy.fmi3 import fmi3Boolean, fmi3InstanceEnvironment, fmi3ValueReference

        slave = self.slave
        log_cb, update_cb = self.callbacks = fmi3_callbacks(sink)
        resources = os.path.join(unzip_dir, "resources") + os.path.sep
        slave.component = slave.fmi3InstantiateCoSimulation(
            instance_name.encode("utf-8"), slave.guid.encode("utf-8"),
            resources.encode("utf-8"), fmi3Boolean(False), fmi3Boolean(logging_on),
            fmi3Boolean(False), fmi3Boolean(False), (fmi3ValueReference * 0)(), 0,
            fmi3InstanceEnvironment(), log_cb, update_cb,
        )
        if not slave.component:
            raise RuntimeError("fmi3InstantiateCoSimulation returned NULL")

    def enter_initialization(self, tolerance: float | None, start: float,
                             stop: float | None) -> Call:
        return ("fmi3EnterInitializationMode", _limits(tolerance, start, stop))

    def stepper(self) -> Callable[[float, float, bool], int]:
        do_step, component = self.functions["fmi3DoStep"], self.slave.component
        refs = self._step_refs

        def step(current_time: float, step_size: float, final: bool) -> int:
            return do_step(component, current_time, step_size, final, *refs)

        return step

    def interrupted(self) -> str | None:
        _, _, early, last = self._step_out
        if not early.value:
            return None
        return f"fmi3DoStep returned early at t = {last.value:.6g} s"

    def stop_request(self, status: int) -> tuple[str, float | None] | None:
        """FMI 3: ``terminateSimulation`` true from ``fmi3DoStep`` (ok, warning, discard),
        with its ``lastSuccessfulTime``."""
        _, terminate, _, last = self._step_out
        if status > DISCARD or not terminate.value:
            return None
        return (f"fmi3DoStep set terminateSimulation (last successful time "
                f"{last.value:.6g} s)", last.value)

    def free_instance(self) -> None:
        self.slave.fmi3FreeInstance(self.slave.component)

    def value_functions(self, fmi_type: str) -> tuple[str, str, Any]:
        name = {"Enumeration": "Int64"}.get(fmi_type, fmi_type)
        return f"fmi3Get{name}", f"fmi3Set{name}", _FMI3_CTYPE[name]

    def value_args(self, component: ctypes.c_void_p, refs: Any, count: ctypes.c_size_t,
                   values: Any) -> tuple[Any, ...]:
        return (component, refs, count, values, count)


def calls_for(fmi_version: str) -> type[FmiCalls]:
    """The call table of an FMU whose ``fmiVersion`` is ``fmi_version`` (2.0 or 3.x)."""
    return Fmi3Calls if fmi_version.startswith("3") else Fmi2Calls
