"""FmuComponent: any FMI 2.0 or FMI 3.0 co-simulation FMU behind the Component contract.

The FMU is opened through fmpy (``FMU2Slave`` / ``FMU3Slave``) and every call goes to it:
nothing is mirrored in Python except what FMI forbids reading (values set before
initialization mode, and the final values after :meth:`FmuComponent.terminate`).

Life cycle (snake_case of the standard; the same states as :class:`cosim.Component`)::

    FmuComponent(path)          extract, load, fmi2Instantiate / fmi3InstantiateCoSimulation
    setup_experiment(t0, tf)    fmi2SetupExperiment (FMI 3: kept for the next call)
    enter_initialization_mode   fmi2EnterInitializationMode / fmi3EnterInitializationMode
    exit_initialization_mode    fmi2ExitInitializationMode / fmi3ExitInitializationMode
    do_step(t, h)               fmi2DoStep / fmi3DoStep
    get_state / set_state       get/setFMUstate (where canGetAndSetFMUstate)
    reset                       fmi2Reset / fmi3Reset
    terminate                   fmi2Terminate + fmi2FreeInstance, library unloaded,
                                extracted files removed

Errors are one line naming the component, the FMU file and the FMI call: a step that
returns discard, error or fatal raises :class:`cosim.StepFailed`; any other failed call
raises :class:`FmuError`.
"""

from __future__ import annotations

import ctypes
import itertools
import logging
import math
import os
import shutil
import tempfile
import weakref
import zipfile
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from xml.etree import ElementTree

import numpy as np

from .component import Component, ComponentState, State
from .errors import ConfigurationError, CosimError, LifecycleError, StepFailed
from .variables import Causality, ModelDescription, Variability, Variable

log = logging.getLogger("cosim.fmu")

_STATUS = ("ok", "warning", "discard", "error", "fatal", "pending")
_DISCARD, _ERROR, _FATAL = 2, 3, 4
_MAX_CACHED_BLOCKS = 256

# FMI type names -> the cosim type, and the ctypes value type per FMI version.
_COSIM_TYPE = {
    "Real": "Real", "Float64": "Real", "Float32": "Real",
    "Integer": "Integer", "Enumeration": "Integer",
    "Int8": "Integer", "UInt8": "Integer", "Int16": "Integer", "UInt16": "Integer",
    "Int32": "Integer", "UInt32": "Integer", "Int64": "Integer", "UInt64": "Integer",
    "Boolean": "Boolean", "String": "String",
}
_FMI2_CALL = {"Real": "Real", "Integer": "Integer", "Enumeration": "Integer",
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


class FmuError(CosimError):
    """An FMU that cannot be used, or an FMI call that failed (not during a step)."""


class FmuCopyError(CosimError, TypeError):
    """An FmuComponent (or a saved FMU state) was deep-copied or pickled."""


# ---------------------------------------------------------------------- log messages
class _LogSink:
    """The FMU's log messages: forwarded to :mod:`logging`, the latest kept for errors."""

    def __init__(self, label: str) -> None:
        self.label = label
        self.count = 0
        self.recent: deque[tuple[int, int, str]] = deque(maxlen=16)

    def add(self, status: int, category: bytes | None, message: bytes | None) -> None:
        text = (message or b"").decode("utf-8", "replace").strip()
        self.count += 1
        self.recent.append((self.count, status, text))
        level = logging.WARNING if status == 1 else logging.DEBUG
        log.log(level, "%s [%s] %s", self.label,
                _STATUS[status] if 0 <= status < len(_STATUS) else status, text)

    def since(self, count: int) -> str:
        """Messages of status warning or worse logged after message number ``count``."""
        texts = [t for n, s, t in self.recent if n > count and s >= 1 and t]
        return "; ".join(texts[-3:])


_SINKS: dict[int, _LogSink] = {}          # FMI 2 routing: componentEnvironment -> sink
_TOKENS = itertools.count(1)
_FMI2_CALLBACKS: Any = None               # one set of callbacks (fmpy's proxy is global)


def _fmi2_logger(env, instance_name, status, category, message) -> None:
    sink = _SINKS.get(env or 0)
    if sink is not None:
        sink.add(status, category, message)
    else:  # an FMU opened elsewhere through fmpy's default callbacks
        text = (message or b"").decode("utf-8", "replace")
        log.debug("%s: %s", (instance_name or b"").decode("utf-8", "replace"), text)


def _fmi2_callbacks():
    """FMI 2 callbacks whose logger routes each FMU's messages to its own sink."""
    global _FMI2_CALLBACKS
    if _FMI2_CALLBACKS is None:
        from fmpy import calloc, free
        from fmpy.fmi2 import (
            fmi2CallbackAllocateMemoryTYPE,
            fmi2CallbackFreeMemoryTYPE,
            fmi2CallbackFunctions,
            fmi2CallbackLoggerTYPE,
        )

        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(_fmi2_logger)
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        try:  # formats the printf-style message in C (ctypes cannot take varargs)
            from fmpy.logging import addLoggerProxy

            addLoggerProxy(ctypes.byref(callbacks))
        except Exception as exc:  # noqa: BLE001 - messages arrive unformatted then
            log.debug("fmpy logger proxy unavailable: %s", exc)
        _FMI2_CALLBACKS = callbacks
    return _FMI2_CALLBACKS


# ---------------------------------------------------------------------- resources
class _Resources:
    """Everything that must be freed: FMU states, the instance, the library, the files.

    Kept apart from the component so that a ``weakref.finalize`` can free them without
    keeping the component alive.
    """

    def __init__(self, unzip_dir: str, label: str, fmi3: bool) -> None:
        self.unzip_dir = unzip_dir
        self.label = label
        self.fmi3 = fmi3
        self.slave: Any = None
        self.instantiated = False
        self.fatal = False
        self.released = False
        self.token = 0
        self.callbacks: Any = None                      # keeps ctypes callbacks alive
        self.states: weakref.WeakSet[FmuState] = weakref.WeakSet()

    def free_state(self, pointer: Any) -> None:
        if self.released or self.fatal or not self.instantiated:
            return
        call = "fmi3FreeFMUState" if self.fmi3 else "fmi2FreeFMUstate"
        try:
            self.slave._functions[call](self.slave.component, ctypes.byref(pointer))
        except Exception as exc:  # noqa: BLE001 - freeing is best effort
            log.debug("%s: %s failed: %s", self.label, call, exc)

    def release(self) -> None:
        """Free the FMU states, the instance and the library; remove the extracted files."""
        if self.released:
            return
        try:
            for state in list(self.states):
                state._free()
            if self.slave is not None:
                if self.instantiated and not self.fatal:
                    if self.fmi3:
                        self.slave.fmi3FreeInstance(self.slave.component)
                    else:
                        self.slave.fmi2FreeInstance(self.slave.component)
                self.instantiated = False
                try:
                    self.slave.freeLibrary()
                except Exception as exc:  # noqa: BLE001 - unloading is best effort
                    log.debug("%s: unloading the library failed: %s", self.label, exc)
        finally:
            self.released = True
            _SINKS.pop(self.token, None)
            shutil.rmtree(self.unzip_dir, ignore_errors=True)


class FmuState:
    """An FMU state saved by :meth:`FmuComponent.get_state`.

    It lives in the FMU's memory: it is freed when no longer referenced or when its
    component terminates, cannot be pickled, and copies of a snapshot share it (restoring
    never changes it).
    """

    __slots__ = ("_resources", "_pointer", "__weakref__")

    def __init__(self, resources: _Resources, pointer: Any) -> None:
        self._resources = resources
        self._pointer = pointer
        resources.states.add(self)

    @property
    def alive(self) -> bool:
        """False once freed (its component terminated)."""
        return self._pointer is not None and not self._resources.released

    def _free(self) -> None:
        pointer, self._pointer = self._pointer, None
        if pointer is not None:
            self._resources.free_state(pointer)

    def __del__(self) -> None:
        self._free()

    def __copy__(self) -> FmuState:
        return self

    def __deepcopy__(self, memo: dict) -> FmuState:
        return self

    def __reduce_ex__(self, protocol: Any):
        raise FmuCopyError(
            f"{self._resources.label}: a saved FMU state lives in the FMU's memory and "
            "cannot be pickled"
        )


@dataclass(frozen=True)
class FmuSnapshot:
    """The ``internal`` part of an FmuComponent's :class:`cosim.ComponentState`."""

    state: FmuState
    pending: dict[tuple[str, int], Any] = field(default_factory=dict)


# ---------------------------------------------------------------------- value blocks
class _Block:
    """A fixed set of value references of one FMI type, with its ctypes buffers.

    The FMI functions are called through function objects of their own without
    ``argtypes``, every argument a ctypes object made once: the cheapest ctypes call.
    """

    __slots__ = ("get_fn", "set_fn", "args", "c_refs", "c_values", "n", "values",
                 "get_name", "set_name", "is_string")

    def __init__(self, refs: Sequence[int], fmi_type: str, slave: Any, fmi3: bool,
                 component: Any) -> None:
        prefix = "fmi3" if fmi3 else "fmi2"
        call = {"Enumeration": "Int64"}.get(fmi_type, fmi_type) if fmi3 else _FMI2_CALL[fmi_type]
        ctype = (_FMI3_CTYPE if fmi3 else _FMI2_CTYPE)[call]
        self.get_name = f"{prefix}Get{call}"
        self.set_name = f"{prefix}Set{call}"
        self.get_fn = slave.dll[self.get_name]    # a new function object, not fmpy's
        self.set_fn = slave.dll[self.set_name]
        self.get_fn.restype = self.set_fn.restype = ctypes.c_int
        self.n = len(refs)
        self.c_refs = (ctypes.c_uint * self.n)(*refs)
        self.c_values = (ctype * self.n)()
        count = ctypes.c_size_t(self.n)
        self.args = (ctypes.c_void_p(component), self.c_refs, count, self.c_values) + (
            (count,) if fmi3 else ())
        self.is_string = ctype is ctypes.c_char_p
        real = ctype is ctypes.c_double or ctype is ctypes.c_float
        self.values = np.ctypeslib.as_array(self.c_values) if real else None

    def read(self) -> int:
        return self.get_fn(*self.args)

    def write(self) -> int:
        return self.set_fn(*self.args)


class _RealBlock:
    """Real value references as given to get_real/set_real, split by FMI type."""

    __slots__ = ("parts", "single", "settable_any", "settable_step", "n")

    def __init__(self, parts: list[tuple[np.ndarray, _Block]], n: int,
                 settable_any: int | None, settable_step: int | None) -> None:
        self.parts = parts
        self.n = n
        self.single = parts[0][1] if len(parts) == 1 else None
        self.settable_any = settable_any    # first ref not settable before step mode, or None
        self.settable_step = settable_step  # first ref not settable in step mode, or None


def _to_python(fmi_type: str, raw: Any) -> Any:
    cosim_type = _COSIM_TYPE[fmi_type]
    if cosim_type == "Real":
        return float(raw)
    if cosim_type == "Integer":
        return int(raw)
    if cosim_type == "Boolean":
        return bool(raw)
    return raw.decode("utf-8") if isinstance(raw, bytes) else ("" if raw is None else str(raw))


def _check_range(component: str, name: str, fmi_type: str, ctype: Any, value: int) -> None:
    """Refuse an integer the FMI type cannot hold (ctypes would wrap it silently)."""
    bits = 8 * ctypes.sizeof(ctype)
    signed = ctype(-1).value == -1
    low, high = (-(1 << (bits - 1)), (1 << (bits - 1)) - 1) if signed else (0, (1 << bits) - 1)
    if not low <= value <= high:
        raise ConfigurationError(f"{component}: {name!r} is {fmi_type} and holds "
                                 f"{low}..{high}; got {value}")


def _parse_start(fmi_type: str, text: str | None) -> Any:
    if text is None:
        return None
    cosim_type = _COSIM_TYPE[fmi_type]
    try:
        if cosim_type == "Real":
            return float(text)
        if cosim_type == "Integer":
            return int(text)
        if cosim_type == "Boolean":
            return text.strip().lower() in ("true", "1")
    except ValueError:
        return None
    return text


# ---------------------------------------------------------------------- the component
class FmuComponent(Component):
    """An FMI 2.0 or FMI 3.0 co-simulation FMU as a :class:`cosim.Component`.

    Parameters
    ----------
    path : str or os.PathLike
        The ``.fmu`` file.
    instance_name : str, optional
        Name of the FMU instance and of the component in messages; default the file's
        stem. A :class:`cosim.Master` renames it to its key.
    validate : bool
        Check ``modelDescription.xml`` against the FMI schema (fmpy) first.
    logging_on : bool
        The FMU's ``loggingOn`` flag; its messages go to the ``cosim.fmu`` logger either way.
    check_outputs : bool
        After each step read the Real outputs and raise :class:`cosim.StepFailed` if one
        is NaN or infinite (one extra ``get`` call per step).

    Attributes
    ----------
    model_description : ModelDescription
        Names, value references, causality, variability, type, start, unit, description,
        and direct feedthrough from ``ModelStructure`` (an output listed with no
        ``dependencies`` attribute depends on every input; ``dependencies=""`` on none).
    fmi_model_description : fmpy.model_description.ModelDescription
        What fmpy read.
    fmi_version : str
        ``"2.0"`` or ``"3.0"``.
    aliases : dict of str to str
        FMI alias names and the variable each stands for; ``get``/``set`` accept both.
    skipped_variables : list of str
        Variables this interface cannot carry (arrays, Binary, Clock).

    Raises
    ------
    FmuError
        Missing file, not a zip, no ``modelDescription.xml``, FMI version other than 2.0
        or 3.0, no co-simulation interface, no binary for this platform, a failed
        instantiation.
    """

    def __init__(self, path: str | os.PathLike, instance_name: str | None = None, *,
                 validate: bool = True, logging_on: bool = False,
                 check_outputs: bool = True) -> None:
        if not isinstance(path, (str, os.PathLike)):
            raise ConfigurationError(f"FmuComponent(path={path!r}): expected the path of an "
                                     ".fmu file (str or os.PathLike)")
        self.path = Path(path)
        self._label = f"FMU {self.path.name!r}"
        self.instance_name = instance_name or self.path.stem
        self._lifecycle = State.INSTANTIATED
        self.start_time = 0.0
        self.stop_time: float | None = None
        self.tolerance: float | None = None
        self.time = 0.0
        self.check_outputs = bool(check_outputs)
        self.fmi_version = self._read_fmi_version()
        self.fmi_model_description = self._read_model_description(validate)
        cs = self.fmi_model_description.coSimulation
        if cs is None:
            raise FmuError(
                f"{self._label} offers no co-simulation interface (only model exchange); "
                "FmuComponent needs an FMI co-simulation FMU"
            )
        self.can_get_and_set_state = bool(cs.canGetAndSetFMUstate)
        self._fmi3 = self.fmi_version.startswith("3")
        self._prefix = "fmi3" if self._fmi3 else "fmi2"
        try:
            self._build_description()
        except ConfigurationError as exc:
            raise FmuError(f"{self._label}: {exc}") from None
        self._pending: dict[tuple[str, int], Any] = {}
        self._final: dict[tuple[str, int], Any] = {}
        self._blocks: dict[Any, _RealBlock] = {}
        self._failure: int | None = None
        unzip_dir = tempfile.mkdtemp(prefix="cosim-fmu-")
        self._res = _Resources(unzip_dir, self._label, self._fmi3)
        self._finalizer = weakref.finalize(self, self._res.release)
        try:
            self._open(logging_on)
        except BaseException:
            self._finalizer()
            raise

    # ------------------------------------------------------------------ opening
    def _read_fmi_version(self) -> str:
        path = self.path
        if not path.exists():
            raise FmuError(f"{self._label}: no such file {str(path)!r}; expected an .fmu file")
        if path.is_dir():
            raise FmuError(f"{self._label}: {str(path)!r} is a folder; expected an .fmu file")
        try:
            with zipfile.ZipFile(path) as zf:
                xml = zf.read("modelDescription.xml")
        except zipfile.BadZipFile:
            raise FmuError(f"{self._label} is not a zip archive; an FMU is a zip file "
                           "holding modelDescription.xml") from None
        except KeyError:
            raise FmuError(f"{self._label} holds no modelDescription.xml; "
                           "expected an FMI 2.0 or 3.0 FMU") from None
        except OSError as exc:
            raise FmuError(f"{self._label} cannot be read ({exc.strerror or exc})") from None
        try:
            version = ElementTree.fromstring(xml).get("fmiVersion")
        except ElementTree.ParseError as exc:
            raise FmuError(f"{self._label}: modelDescription.xml is not XML ({exc})") from None
        if version is None or not (version == "2.0" or version.startswith("3.")):
            raise FmuError(f"{self._label} is an FMI {version} FMU; FmuComponent supports "
                           "FMI 2.0 and FMI 3.0 co-simulation")
        return version

    def _read_model_description(self, validate: bool) -> Any:
        from fmpy import read_model_description
        from fmpy.model_description import ValidationError

        try:
            return read_model_description(str(self.path), validate=validate)
        except ValidationError as exc:
            problems = "; ".join(str(p) for p in list(exc.problems)[:3])
            raise FmuError(f"{self._label}: modelDescription.xml is not valid FMI "
                           f"{self.fmi_version}: {problems} (validate=False skips this check)"
                           ) from None
        except Exception as exc:  # noqa: BLE001 - fmpy raises plain Exceptions
            raise FmuError(f"{self._label}: cannot read modelDescription.xml: {exc}") from None

    def _build_description(self) -> None:
        md = self.fmi_model_description
        priority = {"input": 0, "output": 0, "parameter": 1}
        chosen: dict[tuple[str, int], Any] = {}
        self.skipped_variables: list[str] = []
        skipped: set[str] = set()
        for v in sorted(md.modelVariables, key=lambda v: priority.get(v.causality, 2)):
            if v.type not in _COSIM_TYPE or v.dimensions or getattr(v, "shape", None):
                self.skipped_variables.append(v.name)
                skipped.add(v.name)
                continue
            key = (_COSIM_TYPE[v.type], int(v.valueReference))
            chosen.setdefault(key, v)
        keep = {id(v) for v in chosen.values()}
        variables: list[Variable] = []
        self.aliases: dict[str, str] = {}
        self._fmi_type: dict[tuple[str, int], str] = {}
        for v in md.modelVariables:
            if v.name in skipped:
                continue
            key = (_COSIM_TYPE[v.type], int(v.valueReference))
            canonical = chosen[key]
            if id(v) not in keep:
                self.aliases[v.name] = canonical.name
                continue
            for alias in getattr(v, "aliases", None) or ():
                self.aliases[alias.name] = v.name
            unit = v.unit or (v.declaredType.unit if v.declaredType is not None else None)
            causality = {"structuralParameter": "calculatedParameter"}.get(
                v.causality or "local", v.causality or "local")
            variability = v.variability or ("continuous" if key[0] == "Real" else "discrete")
            variables.append(Variable(v.name, key[1], Causality(causality),
                                      Variability(variability), key[0],
                                      _parse_start(v.type, v.start), unit or "",
                                      v.description or ""))
            self._fmi_type[key] = v.type
        inputs = {v.name for v in variables if v.causality is Causality.INPUT}
        outputs = {v.name for v in variables if v.causality is Causality.OUTPUT}
        feedthrough: dict[str, list[str] | None] = {name: None for name in outputs}
        for unknown in md.outputs:
            name = self.aliases.get(unknown.variable.name, unknown.variable.name)
            if name not in outputs:
                continue
            if unknown.dependencies is None:
                continue                   # not declared: depends on all inputs (FMI)
            deps = [self.aliases.get(d.name, d.name) for d in unknown.dependencies]
            feedthrough[name] = [d for d in dict.fromkeys(deps) if d in inputs]
        feedthrough = {k: v for k, v in feedthrough.items() if v is None or v}
        if not inputs:
            feedthrough = {}
        self.model_description = ModelDescription(md.modelName, variables, feedthrough,
                                                  md.description or "")
        self._by_name = {v.name: v for v in variables}
        self._ref = {v.name: v.value_reference for v in variables}
        self._real_outputs = [v.value_reference for v in variables
                              if v.type == "Real" and v.causality is Causality.OUTPUT]

    def _open(self, logging_on: bool) -> None:
        from fmpy import extract

        md, res = self.fmi_model_description, self._res
        try:
            extract(str(self.path), res.unzip_dir)
        except Exception as exc:  # noqa: BLE001 - zip members fmpy refuses
            raise FmuError(f"{self._label} cannot be extracted: {exc}") from None
        common = dict(guid=md.guid, unzipDirectory=res.unzip_dir,
                      modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName=self.instance_name)
        cwd = os.getcwd()  # fmpy changes into the binaries folder while loading
        try:
            if self._fmi3:
                from fmpy.fmi3 import FMU3Slave

                res.slave = FMU3Slave(**common)
            else:
                from fmpy.fmi2 import FMU2Slave

                res.slave = FMU2Slave(**common)
        except AttributeError as exc:
            raise FmuError(f"{self._label}: its library lacks an FMI function ({exc})") from None
        except Exception as exc:  # noqa: BLE001 - fmpy raises plain Exceptions
            raise FmuError(f"{self._label}: cannot load its library for this platform: {exc} "
                           f"(binaries in the FMU: {self._binaries() or 'none'})") from None
        finally:
            os.chdir(cwd)
        self._sink = _LogSink(f"{self.instance_name} ({self.path.name})")
        res.token = next(_TOKENS)
        _SINKS[res.token] = self._sink
        mark = self._sink.count
        try:
            if self._fmi3:
                self._instantiate_fmi3(logging_on)
            else:
                res.slave.instantiate(callbacks=self._fmi2_callbacks_for(res.token),
                                      loggingOn=logging_on)
        except Exception:  # noqa: BLE001 - fmpy raises plain Exceptions on NULL
            call = "fmi3InstantiateCoSimulation" if self._fmi3 else "fmi2Instantiate"
            raise FmuError(self._call_message(call, None, mark)) from None
        res.instantiated = True
        self._component = res.slave.component
        self._fn = res.slave._functions
        self._do_step_fn = self._fn[f"{self._prefix}DoStep"]
        self._step_out = (ctypes.c_bool(), ctypes.c_bool(), ctypes.c_bool(), ctypes.c_double())
        self._step_refs = tuple(ctypes.byref(x) for x in self._step_out)
        self._outputs = self._real_block(self._real_outputs) if self._real_outputs else None
        self._zeros = np.zeros(len(self._real_outputs))

    def _fmi2_callbacks_for(self, token: int) -> Any:
        from fmpy.fmi2 import fmi2CallbackFunctions

        shared = _fmi2_callbacks()
        callbacks = fmi2CallbackFunctions()
        ctypes.memmove(ctypes.byref(callbacks), ctypes.byref(shared),  # same proxied logger
                       ctypes.sizeof(callbacks))
        callbacks.componentEnvironment = token
        self._res.callbacks = callbacks
        return callbacks

    def _instantiate_fmi3(self, logging_on: bool) -> None:
        from fmpy.fmi3 import (
            fmi3Boolean,
            fmi3InstanceEnvironment,
            fmi3IntermediateUpdateCallback,
            fmi3LogMessageCallback,
            fmi3ValueReference,
        )

        sink, slave = self._sink, self._res.slave

        def logger(env, status, category, message) -> None:
            sink.add(status, category, message)

        log_cb = fmi3LogMessageCallback(logger)
        update_cb = fmi3IntermediateUpdateCallback()
        self._res.callbacks = (log_cb, update_cb)
        resources = os.path.join(self._res.unzip_dir, "resources") + os.path.sep
        slave.component = slave.fmi3InstantiateCoSimulation(
            self.instance_name.encode("utf-8"), slave.guid.encode("utf-8"),
            resources.encode("utf-8"), fmi3Boolean(False), fmi3Boolean(logging_on),
            fmi3Boolean(False), fmi3Boolean(False), (fmi3ValueReference * 0)(), 0,
            fmi3InstanceEnvironment(), log_cb, update_cb,
        )
        if not slave.component:
            raise FmuError("fmi3InstantiateCoSimulation returned NULL")

    def _binaries(self) -> str:
        with zipfile.ZipFile(self.path) as zf:
            found = {n.split("/")[1] for n in zf.namelist()
                     if n.startswith("binaries/") and n.count("/") >= 2 and not n.endswith("/")}
        return ", ".join(sorted(found))

    # ------------------------------------------------------------------ errors
    def _what(self, call: str, status: int | None, mark: int) -> str:
        """``"fmi2DoStep returned fmi2Discard: <what the FMU logged>"``."""
        what = "failed" if status is None else (
            f"returned {self._prefix}{_STATUS[status].capitalize()}"
            if 0 <= status < len(_STATUS) else f"returned the illegal status {status}")
        said = self._sink.since(mark)
        return f"{call} {what}" + (f": {said}" if said else "")

    def _call_message(self, call: str, status: int | None, mark: int) -> str:
        return f"{self.instance_name} ({self.path.name}): {self._what(call, status, mark)}"

    def _failed(self, call: str, status: int, mark: int) -> FmuError:
        """The error for a failed call; error and fatal put the FMU in the error state."""
        if status >= _ERROR:
            self._failure = status
            if self._lifecycle is not State.TERMINATED:
                self._lifecycle = State.ERROR
        if status >= _FATAL:
            self._res.fatal = True
        return FmuError(self._call_message(call, status, mark))

    def _check_usable(self, call: str) -> None:
        if self._res.fatal:
            raise FmuError(f"{self.instance_name} ({self.path.name}): {call}() after the FMU "
                           "returned fatal; only terminate() is possible")

    def _call(self, call: str, *args: Any) -> None:
        """Call the FMI function ``call`` on the instance; raise FmuError on failure."""
        self._check_usable(call)
        mark = self._sink.count
        status = self._fn[call](self._component, *args)
        if status > 1:
            raise self._failed(call, status, mark)

    # ------------------------------------------------------------------ life cycle
    def _on_setup(self) -> None:
        if not self._fmi3:
            tol = self.tolerance
            stop = self.stop_time
            self._call("fmi2SetupExperiment", tol is not None, 0.0 if tol is None else tol,
                       self.start_time, stop is not None, 0.0 if stop is None else stop)

    def _on_enter_initialization(self) -> None:
        if self._fmi3:
            tol, stop = self.tolerance, self.stop_time
            self._call("fmi3EnterInitializationMode", tol is not None,
                       0.0 if tol is None else tol, self.start_time, stop is not None,
                       0.0 if stop is None else stop)
        else:
            self._call("fmi2EnterInitializationMode")
        self._pending.clear()

    def enter_initialization_mode(self) -> None:
        """Enter initialization mode (fmi2EnterInitializationMode / fmi3...)."""
        try:
            super().enter_initialization_mode()
        except FmuError:
            self._lifecycle = State.ERROR
            raise

    def _on_exit_initialization(self) -> None:
        self._call(f"{self._prefix}ExitInitializationMode")

    def exit_initialization_mode(self) -> None:
        """Leave initialization mode (fmi2ExitInitializationMode / fmi3...)."""
        try:
            super().exit_initialization_mode()
        except FmuError:
            self._lifecycle = State.ERROR
            raise

    def do_step(self, current_time: float, step_size: float) -> None:
        """Advance from ``current_time`` (s) by ``step_size`` (s): fmi2DoStep / fmi3DoStep.

        Raises
        ------
        LifecycleError
            Outside step mode, or when ``current_time`` is not the component's time.
        StepFailed
            When the FMU returns discard, error or fatal, asks to terminate, or leaves a
            Real output NaN or infinite; the component then enters the error state.
        """
        if self._lifecycle is not State.STEP_MODE:
            self._require("do_step", State.STEP_MODE)
        if not step_size > 0.0:
            raise ConfigurationError(
                f"{self.instance_name}: step_size must be > 0 s, got {step_size}"
            )
        now = self.time
        if abs(current_time - now) > 1e-9 * max(1.0, abs(now)):
            raise LifecycleError(
                f"{self.instance_name}: do_step(current_time={current_time!r}) but the "
                f"component is at t = {now!r} s"
            )
        mark = self._sink.count
        # Rolling back is possible while a saved state exists: then promise nothing.
        final = not (self.can_get_and_set_state and len(self._res.states))
        if self._fmi3:
            status = self._do_step_fn(self._component, current_time, step_size, final,
                                      *self._step_refs)
            out = self._step_out
            if status <= 1 and (out[1].value or out[2].value):
                why = "asked to terminate the simulation" if out[1].value else "returned early"
                raise self._step_failed(current_time, _DISCARD,
                                        f"fmi3DoStep {why} at t = {out[3].value:.6g} s")
        else:
            status = self._do_step_fn(self._component, current_time, step_size, final)
        if status > 1:
            what = self._what(f"{self._prefix}DoStep", status, mark)
            raise self._step_failed(current_time, status, f"{what} (step {step_size:g} s)")
        if self.check_outputs and self._outputs is not None:
            values = self._read_block(self._outputs)
            if values.dot(self._zeros) != 0.0:      # NaN unless every value is finite
                bad = [self.model_description.by_reference(r).name
                       for r, x in zip(self._real_outputs, values, strict=True)
                       if not math.isfinite(x)]
                raise self._step_failed(current_time, _DISCARD,
                                        f"non-finite output(s) {', '.join(bad)} after "
                                        f"{self._prefix}DoStep")
        self.time = current_time + step_size

    def _step_failed(self, current_time: float, status: int, cause: str) -> StepFailed:
        """Enter the error state; the StepFailed naming the FMU file and the call."""
        self._failure = status
        if status >= _FATAL:
            self._res.fatal = True
        self._lifecycle = State.ERROR
        return StepFailed(self.instance_name, current_time, f"{self.path.name}: {cause}")

    def reset(self) -> None:
        """Back to the instantiated state with start values (fmi2Reset / fmi3Reset)."""
        self._require("reset", State.INSTANTIATED, State.INITIALIZATION_MODE, State.STEP_MODE,
                      State.ERROR)
        try:
            self._call(f"{self._prefix}Reset")
        except FmuError:
            self._lifecycle = State.ERROR
            raise
        self._pending.clear()
        self._failure = None
        self.time = self.start_time
        self._lifecycle = State.INSTANTIATED

    def terminate(self) -> None:
        """Terminate, free the instance, unload the library and remove the extracted files.

        The values at termination stay readable through ``get``/``get_real``.
        """
        if self._lifecycle is State.TERMINATED:
            return
        error: FmuError | None = None
        try:
            if not self._res.fatal and self._res.instantiated:
                state = self._lifecycle
                if state is State.STEP_MODE or (state is State.ERROR
                                                and self._failure == _DISCARD):
                    try:
                        self._call(f"{self._prefix}Terminate")
                    except FmuError as exc:
                        error = exc
                if self._failure is None or self._failure < _ERROR:
                    self._final = self._read_everything()
        finally:
            self._finalizer()
            self._blocks.clear()
            self._lifecycle = State.TERMINATED
        if error is not None:
            raise error

    def _read_everything(self) -> dict[tuple[str, int], Any]:
        """All readable values by (type, value reference), for reading after terminate."""
        if self._lifecycle is State.INSTANTIATED:
            return {k: self._start_or_pending(k, None) for k in self._fmi_type
                    if k in self._pending or self._start_value(k) is not None}
        out: dict[tuple[str, int], Any] = {}
        by_type: dict[str, list[int]] = {}
        for (_, ref), fmi_type in self._fmi_type.items():
            by_type.setdefault(fmi_type, []).append(ref)
        for fmi_type, refs in by_type.items():
            block = _Block(refs, fmi_type, self._res.slave, self._fmi3, self._component)
            if block.read() > 1:
                continue          # not readable now; those values stay unknown
            for i, ref in enumerate(refs):
                out[(_COSIM_TYPE[fmi_type], ref)] = _to_python(fmi_type, block.c_values[i])
        return out

    # ------------------------------------------------------------------ Real values
    def _real_block(self, refs: Sequence[int] | np.ndarray) -> _RealBlock:
        if isinstance(refs, np.ndarray):
            key: Any = (refs.dtype.char, refs.tobytes())
        else:
            key = tuple(refs)
        block = self._blocks.get(key)
        if block is None:
            block = self._make_real_block(refs)
            if len(self._blocks) >= _MAX_CACHED_BLOCKS:
                self._blocks.clear()
            self._blocks[key] = block
        return block

    def _make_real_block(self, refs: Sequence[int] | np.ndarray) -> _RealBlock:
        refs = [int(r) for r in np.atleast_1d(np.asarray(refs))]
        groups: dict[str, list[int]] = {}
        settable_any = settable_step = None
        for pos, ref in enumerate(refs):
            if ("Real", ref) not in self._fmi_type:
                raise ConfigurationError(
                    f"{self.instance_name} ({self.path.name}) has no Real variable with "
                    f"value reference {ref}"
                )
            groups.setdefault(self._fmi_type[("Real", ref)], []).append(pos)
            var = self.model_description.by_reference(ref)
            if settable_any is None and not self._settable(var, step_mode=False):
                settable_any = ref
            if settable_step is None and not self._settable(var, step_mode=True):
                settable_step = ref
        parts = [(np.asarray(pos, dtype=np.intp),
                  _Block([refs[p] for p in pos], fmi_type, self._res.slave, self._fmi3,
                         self._component))
                 for fmi_type, pos in groups.items()]
        return _RealBlock(parts, len(refs), settable_any, settable_step)

    @staticmethod
    def _settable(var: Variable, step_mode: bool) -> bool:
        if var.causality is Causality.INPUT:
            return True
        if var.causality is Causality.PARAMETER:
            if var.variability is Variability.CONSTANT:
                return False
            return not step_mode or var.variability is Variability.TUNABLE
        return False

    def _read_real(self, refs: Sequence[int] | np.ndarray) -> np.ndarray:
        return self._read_block(self._real_block(refs)).copy()

    def _read_block(self, block: _RealBlock) -> np.ndarray:
        """Read a block; the array returned is the block's buffer (copy it to keep it)."""
        single = block.single
        mark = self._sink.count
        if single is not None:
            status = single.read()
            if status > 1:
                raise self._failed(single.get_name, status, mark)
            return single.values
        out = np.empty(block.n)
        for pos, part in block.parts:
            status = part.read()
            if status > 1:
                raise self._failed(part.get_name, status, mark)
            out[pos] = part.values
        return out

    def get_real(self, refs: Sequence[int] | np.ndarray) -> np.ndarray:
        """Values of the Real variables with value references ``refs`` (fmi2GetReal...)."""
        state = self._lifecycle
        if state is State.STEP_MODE or state is State.INITIALIZATION_MODE:
            return self._read_real(refs)
        if state is State.ERROR:
            self._check_usable("get_real")
            return self._read_real(refs)
        return np.array([self._stored(("Real", int(r)), "get_real")
                         for r in np.atleast_1d(np.asarray(refs))], dtype=float)

    def set_real(self, refs: Sequence[int] | np.ndarray,
                 values: Sequence[float] | np.ndarray) -> None:
        """Set Real inputs (any time), parameters (before exit_initialization_mode) or
        tunable parameters (any time), through fmi2SetReal / fmi3SetFloat64."""
        state = self._lifecycle
        if state is State.TERMINATED or state is State.ERROR:
            self._require("set_real", State.INSTANTIATED, State.INITIALIZATION_MODE,
                          State.STEP_MODE)
        block = self._real_block(refs)
        bad = block.settable_step if state is State.STEP_MODE else block.settable_any
        if bad is not None:
            self._refuse_set(bad)
        self._write_real(block, values)

    def _set_connected_inputs(self, refs: np.ndarray, values: np.ndarray) -> None:
        """Fast path for the master: ``refs`` are inputs it has already validated."""
        self._write_real(self._real_block(refs), values)

    def _write_real(self, block: _RealBlock, values: Sequence[float] | np.ndarray) -> None:
        try:
            if block.single is not None:
                block.single.values[:] = values
            else:
                arr = np.broadcast_to(np.asarray(values, dtype=float), (block.n,))
                for pos, part in block.parts:
                    part.values[:] = arr[pos]
        except (ValueError, TypeError):
            raise ConfigurationError(
                f"{self.instance_name}: set_real() needs {block.n} number(s), got {values!r}"
            ) from None
        mark = self._sink.count
        for _, part in block.parts:
            status = part.write()
            if status > 1:
                raise self._failed(part.set_name, status, mark)
        if self._lifecycle is State.INSTANTIATED:
            for _, part in block.parts:
                for i in range(part.n):
                    self._pending[("Real", part.c_refs[i])] = float(part.values[i])

    # ------------------------------------------------------------------ by name, any type
    def variable(self, name: str) -> Variable:
        """The variable called ``name`` (an FMI alias name gives the variable it stands for)."""
        var = self._by_name.get(name) or self._by_name.get(self.aliases.get(name, ""))
        if var is None:
            return self.model_description.variable(name)  # raises the clear error
        return var

    def value_reference(self, name: str) -> int:
        """Value reference of the variable ``name``."""
        return self.variable(name).value_reference

    def get(self, name: str) -> float | int | bool | str:
        """Value of the variable ``name``: float, int, bool or str after its FMI type."""
        var = self.variable(name)
        if var.type == "Real":
            return float(self.get_real([var.value_reference])[0])
        key = (var.type, var.value_reference)
        state = self._lifecycle
        if state is State.INSTANTIATED or state is State.TERMINATED:
            return self._stored(key, "get")
        self._check_usable("get")
        fmi_type = self._fmi_type[key]
        block = _Block([var.value_reference], fmi_type, self._res.slave, self._fmi3,
                       self._component)
        mark = self._sink.count
        status = block.read()
        if status > 1:
            raise self._failed(block.get_name, status, mark)
        return _to_python(fmi_type, block.c_values[0])

    def set(self, name: str, value: float | int | bool | str) -> None:
        """Set the input or parameter ``name`` (any FMI type) to ``value``."""
        var = self.variable(name)
        if var.type == "Real":
            try:
                number = float(value)
            except (TypeError, ValueError):
                raise ConfigurationError(
                    f"{self.instance_name}: {name!r} is Real; got {value!r}") from None
            self.set_real([var.value_reference], [number])
            return
        state = self._lifecycle
        if state is State.TERMINATED or state is State.ERROR:
            self._require("set", State.INSTANTIATED, State.INITIALIZATION_MODE,
                          State.STEP_MODE)
        if not self._settable(var, step_mode=state is State.STEP_MODE):
            self._refuse_set_var(var)
        converted = self._convert(var, value)
        key = (var.type, var.value_reference)
        fmi_type = self._fmi_type[key]
        block = _Block([var.value_reference], fmi_type, self._res.slave, self._fmi3,
                       self._component)
        if var.type == "Integer":
            _check_range(self.instance_name, var.name, fmi_type, block.c_values._type_,
                         converted)
        block.c_values[0] = converted.encode("utf-8") if block.is_string else converted
        mark = self._sink.count
        status = block.write()
        if status > 1:
            raise self._failed(block.set_name, status, mark)
        if state is State.INSTANTIATED:
            self._pending[key] = converted

    def _convert(self, var: Variable, value: Any) -> Any:
        ok = True
        if var.type == "Integer":
            ok = isinstance(value, (int, np.integer)) and not isinstance(value, bool)
            if isinstance(value, float) and value.is_integer():
                value, ok = int(value), True
            value = int(value) if ok else value
        elif var.type == "Boolean":
            ok = isinstance(value, (bool, np.bool_)) or value in (0, 1)
            value = bool(value) if ok else value
        elif var.type == "String":
            ok = isinstance(value, str)
        if not ok:
            raise ConfigurationError(
                f"{self.instance_name}: {var.name!r} is {var.type}; got {value!r}"
            )
        return value

    def _refuse_set_var(self, var: Variable) -> None:
        if var.causality is Causality.PARAMETER:
            raise LifecycleError(
                f"{self.instance_name}: parameter {var.name!r} ({var.variability.value}) can "
                f"only be set before exit_initialization_mode (now in {self._lifecycle.value})"
            )
        raise ConfigurationError(
            f"{self.instance_name}: {var.name!r} is {var.causality.value}; only inputs and "
            "parameters can be set"
        )

    def _refuse_set(self, ref: int) -> None:
        self._refuse_set_var(self.model_description.by_reference(int(ref)))

    def _start_value(self, key: tuple[str, int]) -> Any:
        return self.model_description.by_reference(key[1], key[0]).start

    def _start_or_pending(self, key: tuple[str, int], call: str | None) -> Any:
        if key in self._pending:
            return self._pending[key]
        start = self._start_value(key)
        if start is None and call is not None:
            name = self.model_description.by_reference(key[1], key[0]).name
            raise LifecycleError(
                f"{self.instance_name}: {call}({name!r}) before enter_initialization_mode, "
                f"and {name!r} has no start value (FMI allows reading only from "
                "initialization mode on)"
            )
        return start

    def _stored(self, key: tuple[str, int], call: str) -> Any:
        """A value FMI does not let us read now: pending/start (instantiated) or final."""
        if key not in self._fmi_type:
            raise ConfigurationError(f"{self.instance_name} ({self.path.name}) has no "
                                     f"{key[0]} variable with value reference {key[1]}")
        if self._lifecycle is State.INSTANTIATED:
            return self._start_or_pending(key, call)
        if key not in self._final:
            name = self.model_description.by_reference(key[1], key[0]).name
            raise LifecycleError(f"{self.instance_name}: {call}({name!r}) after terminate(), "
                                 "and the FMU did not report it when terminating")
        return self._final[key]

    # ------------------------------------------------------------------ state
    def get_state(self) -> ComponentState:
        """Save the FMU's state (fmi2GetFMUstate / fmi3GetFMUState) with time and life cycle."""
        self._require("get_state", State.INSTANTIATED, State.INITIALIZATION_MODE,
                      State.STEP_MODE)
        if not self.can_get_and_set_state:
            raise FmuError(
                f"{self.instance_name} ({self.path.name}): this FMU cannot save its state "
                "(canGetAndSetFMUstate is not true in its modelDescription.xml), so "
                "get_state()/set_state() and master snapshots are not available"
            )
        self._check_usable("get_state")
        mark = self._sink.count
        call = "fmi3GetFMUState" if self._fmi3 else "fmi2GetFMUstate"
        pointer = ctypes.c_void_p()
        status = self._fn[call](self._component, ctypes.byref(pointer))
        if status > 1:
            raise self._failed(call, status, mark)
        handle = FmuState(self._res, pointer)
        values = (self.get_real(self._real_outputs) if self._real_outputs
                  and self._lifecycle is not State.INSTANTIATED else np.empty(0))
        return ComponentState(values, self.time, self._lifecycle,
                              FmuSnapshot(handle, dict(self._pending)))

    def set_state(self, state: ComponentState) -> None:
        """Restore a state from :meth:`get_state` (fmi2SetFMUstate / fmi3SetFMUState)."""
        self._require("set_state", State.INSTANTIATED, State.INITIALIZATION_MODE,
                      State.STEP_MODE, State.ERROR)
        internal = getattr(state, "internal", None)
        if not isinstance(state, ComponentState) or not isinstance(internal, FmuSnapshot) \
                or internal.state._resources is not self._res:
            raise ConfigurationError(
                f"{self.instance_name}: set_state() needs a state taken from this component"
            )
        if not internal.state.alive:
            raise ConfigurationError(f"{self.instance_name}: this saved FMU state was freed")
        self._check_usable("set_state")
        call = "fmi3SetFMUState" if self._fmi3 else "fmi2SetFMUstate"
        self._call(call, internal.state._pointer)
        self._pending = dict(internal.pending)
        self._failure = None
        self.time = state.time
        self._lifecycle = state.lifecycle

    # ------------------------------------------------------------------ helpers
    def parameter_values(self) -> dict[str, Any]:
        """Current values of all parameters, by name."""
        return {n: self.get(n) for n in self.model_description.names(Causality.PARAMETER)}

    @property
    def unzip_directory(self) -> str:
        """Where the FMU is extracted (removed by terminate())."""
        return self._res.unzip_dir

    def __copy__(self) -> FmuComponent:
        raise FmuCopyError(self._copy_message())

    def __deepcopy__(self, memo: dict) -> FmuComponent:
        raise FmuCopyError(self._copy_message())

    def __reduce_ex__(self, protocol: Any):
        raise FmuCopyError(self._copy_message())

    def _copy_message(self) -> str:
        return (f"{self.instance_name} ({self.path.name}): an FmuComponent holds a loaded FMU "
                "and cannot be copied or pickled; create another FmuComponent(path), or use "
                "get_state()/set_state() to keep its state")

    def __repr__(self) -> str:
        return (f"<FmuComponent {self.instance_name!r} {self.path.name} FMI {self.fmi_version} "
                f"({self._lifecycle.value})>")
