"""FmuComponent: an FMI 2.0 or 3.0 co-simulation FMU behind the Component contract.

Every call goes to the FMU through its version's call table (:mod:`cosim.fmu.calls`);
nothing is mirrored in Python except what FMI forbids reading (values set before
initialization mode, and the final values after :meth:`FmuComponent.terminate`).
"""

from __future__ import annotations

import ctypes
import math
import os
import tempfile
import weakref
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..component import Component, ComponentState, State
from ..errors import ConfigurationError, LifecycleError, StepFailed, StopRequested
from ..variables import Causality, Variable
from .callbacks import STATUS, LogSink, register
from .calls import DISCARD, ERROR, FATAL, Call, calls_for
from .errors import FmuCopyError, FmuError
from .model import (
    COSIM_TYPE,
    ArrayVariable,
    describe,
    read_fmi_version,
    read_model_description,
)
from .resources import Resources
from .state import FmuSnapshot, FmuState
from .values import (
    ArrayStore,
    Block,
    RealBlock,
    TypedBlock,
    check_range,
    convert,
    real_block,
    settable,
    to_python,
    typed_block,
)

_MAX_CACHED_BLOCKS = 256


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
    model_description : FmuModelDescription
        Names, value references, causality, variability, type, start, unit, description,
        and direct feedthrough from ``ModelStructure`` (an output listed with no
        ``dependencies`` attribute depends on every input; ``dependencies=""`` on none);
        its ``aliases`` map each alias name to an :class:`~cosim.fmu.model.Alias` (the
        variable and the alias's display unit), and ``variable``/``has`` accept alias
        names, so the master connects, sets and records them too.
    fmi_model_description : fmpy.model_description.ModelDescription
        What fmpy read.
    fmi_version : str
        ``"2.0"`` or ``"3.0"``.
    aliases : dict of str to str
        FMI alias names and the variable each stands for; ``get``/``set`` accept both.
    arrays : dict of str to ArrayVariable
        FMI 3 Float64/Float32 arrays by name. Each element is a Real variable of its own,
        ``y[1]``, ``y[2]``, ... or ``A[1,1]``, ``A[1,2]``, ... (1-based, row-major, as the
        FMI documentation writes them), that can be read, set, recorded and connected
        alone. Sizes are fixed at instantiation, from the start values of the structural
        parameters (fixed or tunable) that size them: configuration and reconfiguration
        mode are not offered, so a structural parameter cannot be set.
    structural_parameters : dict of str to tuple of str
        FMI 3 structural parameters by name, each with the arrays it sizes; setting one
        is refused (ConfigurationError).
    skipped_variables : list of str
        Variables this interface cannot carry (arrays of other types, Binary, Clock).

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
        self.fmi_version = read_fmi_version(self.path, self._label)
        self.fmi_model_description = read_model_description(self.path, self.fmi_version,
                                                            validate, self._label)
        fmd = self.fmi_model_description
        cs = fmd.coSimulation
        if cs is None:
            offers = [what for what, there in
                      (("model exchange", fmd.modelExchange),
                       ("scheduled execution", getattr(fmd, "scheduledExecution", None)))
                      if there is not None]
            raise FmuError(
                f"{self._label} offers no co-simulation interface (only "
                f"{' and '.join(offers) or 'none'}); FmuComponent needs an FMI "
                "co-simulation FMU"
            )
        self.can_get_and_set_state = bool(cs.canGetAndSetFMUstate)
        self._calls_type = calls_for(self.fmi_version)
        try:
            found = describe(self.fmi_model_description)
        except ConfigurationError as exc:
            raise FmuError(f"{self._label}: {exc}") from None
        self.model_description = found.model_description
        self.skipped_variables: list[str] = found.skipped
        self.aliases: dict[str, str] = found.aliases
        self.arrays: dict[str, ArrayVariable] = found.arrays
        self.structural_parameters: dict[str, tuple[str, ...]] = found.structural
        self._arrays = ArrayStore(found.arrays)
        self._fmi_type = found.fmi_types
        variables = self.model_description.variables
        self._by_name = {v.name: v for v in variables}
        self._ref = {v.name: v.value_reference for v in variables}
        self._real_outputs = [v.value_reference for v in variables
                              if v.type == "Real" and v.causality is Causality.OUTPUT]
        self._pending: dict[tuple[str, int], Any] = {}
        self._final: dict[tuple[str, int], Any] = {}
        self._blocks: dict[Any, RealBlock | TypedBlock] = {}
        self._failure: int | None = None
        self._res = Resources(tempfile.mkdtemp(prefix="cosim-fmu-"), self._label)
        self._finalizer = weakref.finalize(self, self._res.release)
        try:
            self._open(logging_on)
        except BaseException:
            self._finalizer()
            raise

    def _open(self, logging_on: bool) -> None:
        """Extract, load and instantiate the FMU."""
        res = self._res
        res.extract(self.path)
        calls = res.load(self._calls_type, self.fmi_model_description, self.instance_name,
                         self.path)
        self._sink = LogSink(f"{self.instance_name} ({self.path.name})")
        res.token = register(self._sink)
        mark = self._sink.count
        try:
            calls.instantiate(self.instance_name, res.unzip_dir, logging_on, self._sink,
                              res.token)
        except Exception:  # noqa: BLE001 - fmpy raises plain Exceptions on NULL
            raise FmuError(self._call_message(calls.instantiate_name, None, mark)) from None
        res.instantiated = True
        self._calls = calls
        self._component = calls.component
        self._fn = calls.functions
        self._step = calls.stepper()
        self._outputs = self._real_block(self._real_outputs) if self._real_outputs else None
        self._ones = np.ones(len(self._real_outputs))

    # ------------------------------------------------------------------ errors
    def _what(self, call: str, status: int | None, mark: int) -> str:
        """``"fmi2DoStep returned fmi2Discard: <what the FMU logged>"``."""
        what = "failed" if status is None else (
            f"returned {self._calls_type.status_name(status)}"
            if 0 <= status < len(STATUS) else f"returned the illegal status {status}")
        said = self._sink.since(mark)
        return f"{call} {what}" + (f": {said}" if said else "")

    def _call_message(self, call: str, status: int | None, mark: int) -> str:
        return f"{self.instance_name} ({self.path.name}): {self._what(call, status, mark)}"

    def _failed(self, call: str, status: int, mark: int) -> FmuError:
        """The error for a failed call; error and fatal put the FMU in the error state."""
        if status >= ERROR:
            self._failure = status
            if self._lifecycle is not State.TERMINATED:
                self._lifecycle = State.ERROR
        if status >= FATAL:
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

    def _make(self, call: Call | None) -> None:
        """Make a call of the call table (None: nothing to call)."""
        if call is not None:
            self._call(call[0], *call[1])

    # ------------------------------------------------------------------ life cycle
    def _on_setup(self) -> None:
        self._make(self._calls.setup_experiment(self.tolerance, self.start_time,
                                                self.stop_time))

    def _on_enter_initialization(self) -> None:
        self._make(self._calls.enter_initialization(self.tolerance, self.start_time,
                                                    self.stop_time))
        self._pending.clear()

    def enter_initialization_mode(self) -> None:
        """Enter initialization mode (fmi2EnterInitializationMode / fmi3...)."""
        try:
            super().enter_initialization_mode()
        except FmuError:
            self._lifecycle = State.ERROR
            raise

    def _on_exit_initialization(self) -> None:
        self._make(self._calls.exit_initialization())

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
        StopRequested
            When the FMU asks to end the simulation (FMI 2: ``fmi2Discard`` with
            ``fmi2GetBooleanStatus(fmi2Terminated)`` true; FMI 3: ``terminateSimulation``
            true). Where the FMU's last successful time (FMI 2:
            ``fmi2GetRealStatus(fmi2LastSuccessfulTime)``; FMI 3: ``lastSuccessfulTime``)
            is ``current_time + step_size`` (to within ``1e-12 * max(1, |t|)``), the step
            is taken: the component goes on to that time and the StopRequested has
            ``step_taken`` true and that time. Otherwise the step is not taken: the
            component stays at ``current_time``. Either way it is then in the error
            state, readable, and ``terminate()`` calls fmi2Terminate / fmi3Terminate.
        StepFailed
            When the FMU returns discard (without asking to stop), error or fatal,
            returns early, or leaves a Real output NaN or infinite; the component then
            enters the error state.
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
        status = self._step(current_time, step_size, final)
        if status <= DISCARD:
            asked = self._calls.stop_request(status)
            if asked is not None:
                raise self._stop_requested(current_time, step_size, *asked, mark)
        if status > 1:
            what = self._what(self._calls.do_step_name, status, mark)
            raise self._step_failed(current_time, status, f"{what} (step {step_size:g} s)")
        why = self._calls.interrupted()
        if why is not None:
            raise self._step_failed(current_time, DISCARD, why)
        if self.check_outputs and self._outputs is not None:
            try:
                values = self._read_block(self._outputs)
            except FmuError as exc:     # the outputs of the step cannot be read: it failed
                raise self._step_failed(current_time, ERROR, f"after "
                                        f"{self._calls.do_step_name}: {exc}") from None
            # the sum is finite when every value is (or it overflowed: the values decide);
            # unlike a product with zeros it makes numpy print no warning for an infinity
            if not math.isfinite(values.dot(self._ones)):
                bad = [self.model_description.by_reference(r).name
                       for r, x in zip(self._real_outputs, values, strict=True)
                       if not math.isfinite(x)]
                if bad:
                    raise self._step_failed(current_time, DISCARD,
                                            f"non-finite output(s) {', '.join(bad)} after "
                                            f"{self._calls.do_step_name}")
        self.time = current_time + step_size

    def _stop_requested(self, current_time: float, step_size: float, why: str,
                        last: float | None, mark: int) -> StopRequested:
        """Enter the error state (terminate() still ends the FMU); the StopRequested,
        with the step taken where the FMU's last successful time is the step's end."""
        self._failure = DISCARD
        self._lifecycle = State.ERROR
        end = current_time + step_size
        taken = last is not None and abs(last - end) <= 1e-12 * max(1.0, abs(end))
        if taken:
            self.time = end
        said = self._sink.since(mark, least=0)      # the reason may be logged as ok
        return StopRequested(self.instance_name, end if taken else current_time,
                             f"{self.path.name}: {why}" + (f": {said}" if said else ""),
                             taken, last)

    def _step_failed(self, current_time: float, status: int, cause: str) -> StepFailed:
        """Enter the error state; the StepFailed naming the FMU file and the call."""
        self._failure = status
        if status >= FATAL:
            self._res.fatal = True
        self._lifecycle = State.ERROR
        return StepFailed(self.instance_name, current_time, f"{self.path.name}: {cause}")

    def reset(self) -> None:
        """Back to the instantiated state with start values (fmi2Reset / fmi3Reset)."""
        self._require("reset", State.INSTANTIATED, State.INITIALIZATION_MODE, State.STEP_MODE,
                      State.ERROR)
        try:
            self._make(self._calls.reset())
        except FmuError:
            self._lifecycle = State.ERROR
            raise
        self._pending.clear()
        self._arrays.reset()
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
                                                and self._failure == DISCARD):
                    try:
                        self._make(self._calls.terminate())
                    except FmuError as exc:
                        error = exc
                if self._failure is None or self._failure < ERROR:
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
        elements = self._arrays.elements
        for (_, ref), fmi_type in self._fmi_type.items():
            if ref not in elements:
                by_type.setdefault(fmi_type, []).append(ref)
        for fmi_type, refs in by_type.items():
            block = Block(refs, fmi_type, self._calls, self._component)
            if block.read() > 1:
                continue          # not readable now; those values stay unknown
            for i, ref in enumerate(refs):
                out[(COSIM_TYPE[fmi_type], ref)] = to_python(fmi_type, block.c_values[i])
        if elements:
            for _, part in self._real_block(list(elements)).parts:
                if part.read() <= 1:
                    for ref, value in zip(part.c_refs, part.values, strict=True):
                        out[("Real", int(ref))] = float(value)
        return out

    # ------------------------------------------------------------------ Real values
    def _real_block(self, refs: Sequence[int] | np.ndarray) -> RealBlock:
        if isinstance(refs, np.ndarray):
            key: Any = (refs.dtype.char, refs.tobytes())
        else:
            key = tuple(refs)
        block = self._blocks.get(key)
        if block is None:
            block = real_block(refs, self._fmi_type, self.model_description, self._calls,
                               self._component, f"{self.instance_name} ({self.path.name})",
                               self._arrays)
            if len(self._blocks) >= _MAX_CACHED_BLOCKS:
                self._blocks.clear()
            self._blocks[key] = block
        return block

    def _read_real(self, refs: Sequence[int] | np.ndarray) -> np.ndarray:
        return self._read_block(self._real_block(refs)).copy()

    def _read_block(self, block: RealBlock) -> np.ndarray:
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

    def _write_real(self, block: RealBlock, values: Sequence[float] | np.ndarray) -> None:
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

    # ------------------------------------------------------------------ Integer, Boolean
    def get_integer(self, refs: Sequence[int] | np.ndarray) -> np.ndarray:
        """Values of the Integer variables ``refs`` as int64 (fmi2GetInteger, fmi3GetInt8
        ... fmi3GetUInt64; a UInt64 above 2**63 - 1 does not fit and wraps)."""
        return self._get_typed(refs, "Integer", "get_integer")

    def set_integer(self, refs: Sequence[int] | np.ndarray,
                    values: Sequence[int] | np.ndarray) -> None:
        """Set Integer inputs or parameters ``refs`` (fmi2SetInteger, fmi3SetInt8 ...);
        a value that is not integral or that the FMI type cannot hold is refused."""
        self._set_typed(refs, values, "Integer", "set_integer")

    def get_boolean(self, refs: Sequence[int] | np.ndarray) -> np.ndarray:
        """Values of the Boolean variables ``refs`` as bool (fmi2GetBoolean, fmi3GetBoolean)."""
        return self._get_typed(refs, "Boolean", "get_boolean")

    def set_boolean(self, refs: Sequence[int] | np.ndarray,
                    values: Sequence[bool] | np.ndarray) -> None:
        """Set Boolean inputs or parameters ``refs`` (fmi2SetBoolean, fmi3SetBoolean);
        values must be bool or 0/1."""
        self._set_typed(refs, values, "Boolean", "set_boolean")

    def _typed_block(self, refs: Sequence[int] | np.ndarray, cosim_type: str) -> TypedBlock:
        if isinstance(refs, np.ndarray):
            key: Any = (cosim_type, refs.dtype.char, refs.tobytes())
        else:
            key = (cosim_type, tuple(refs))
        block = self._blocks.get(key)
        if block is None:
            block = typed_block(refs, cosim_type, self._fmi_type, self.model_description,
                                self._calls, self._component,
                                f"{self.instance_name} ({self.path.name})")
            if len(self._blocks) >= _MAX_CACHED_BLOCKS:
                self._blocks.clear()
            self._blocks[key] = block
        return block  # type: ignore[return-value]

    def _get_typed(self, refs: Sequence[int] | np.ndarray, cosim_type: str,
                   call: str) -> np.ndarray:
        dtype = np.int64 if cosim_type == "Integer" else np.bool_
        state = self._lifecycle
        if state is State.INSTANTIATED or state is State.TERMINATED:
            return np.array([self._stored((cosim_type, int(r)), call)
                             for r in np.atleast_1d(np.asarray(refs))], dtype=dtype)
        if state is State.ERROR:
            self._check_usable(call)
        block = self._typed_block(refs, cosim_type)
        out = np.empty(block.n, dtype=dtype)
        mark = self._sink.count
        for pos, part, view, _, _ in block.parts:
            status = part.read()
            if status > 1:
                raise self._failed(part.get_name, status, mark)
            out[pos] = view
        return out

    def _set_typed(self, refs: Sequence[int] | np.ndarray,
                   values: Sequence[Any] | np.ndarray, cosim_type: str, call: str) -> None:
        state = self._lifecycle
        if state is State.TERMINATED or state is State.ERROR:
            self._require(call, State.INSTANTIATED, State.INITIALIZATION_MODE,
                          State.STEP_MODE)
        block = self._typed_block(refs, cosim_type)
        bad = block.settable_step if state is State.STEP_MODE else block.settable_any
        if bad is not None:
            self._refuse_set_var(self.model_description.by_reference(bad, cosim_type))
        given = np.asarray(values)
        try:
            arr = np.broadcast_to(given, (block.n,))
        except ValueError:
            raise ConfigurationError(f"{self.instance_name}: {call}() needs {block.n} "
                                     f"value(s), got {values!r}") from None
        if arr.dtype.kind not in "biuf" or (arr.dtype.kind == "f" and not (
                np.isfinite(arr).all() and (arr == np.round(arr)).all())):
            raise ConfigurationError(f"{self.instance_name}: {call}() needs "
                                     f"{'integers' if cosim_type == 'Integer' else 'bools'}, "
                                     f"got {values!r}")
        for pos, part, view, low, high in block.parts:
            these = [int(x) for x in arr[pos]]
            for ref, x in zip(part.c_refs, these, strict=True):
                if not low <= x <= high:
                    var = self.model_description.by_reference(ref, cosim_type)
                    fmi_type = self._fmi_type[(cosim_type, ref)]
                    raise ConfigurationError(
                        f"{self.instance_name}: {var.name!r} is {fmi_type} and holds "
                        f"{low}..{high}; got {x}")
            view[:] = these
        mark = self._sink.count
        for _, part, _, _, _ in block.parts:
            status = part.write()
            if status > 1:
                raise self._failed(part.set_name, status, mark)
        if state is State.INSTANTIATED:
            for _, part, view, _, _ in block.parts:
                for i in range(part.n):
                    value = int(view[i])
                    self._pending[(cosim_type, part.c_refs[i])] = (
                        value if cosim_type == "Integer" else bool(value))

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
        block = Block([var.value_reference], fmi_type, self._calls, self._component)
        mark = self._sink.count
        status = block.read()
        if status > 1:
            raise self._failed(block.get_name, status, mark)
        return to_python(fmi_type, block.c_values[0])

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
        if not settable(var, step_mode=state is State.STEP_MODE):
            self._refuse_set_var(var)
        converted = convert(self.instance_name, var, value)
        key = (var.type, var.value_reference)
        fmi_type = self._fmi_type[key]
        block = Block([var.value_reference], fmi_type, self._calls, self._component)
        if var.type == "Integer":
            check_range(self.instance_name, var.name, fmi_type, block.c_values._type_,
                        converted)
        block.c_values[0] = converted.encode("utf-8") if block.is_string else converted
        mark = self._sink.count
        status = block.write()
        if status > 1:
            raise self._failed(block.set_name, status, mark)
        if state is State.INSTANTIATED:
            self._pending[key] = converted

    def _refuse_set_var(self, var: Variable) -> None:
        sized = self.structural_parameters.get(var.name)
        if sized is not None:
            what = (f"it sizes {', '.join(repr(a) for a in sized)}, and array sizes are "
                    f"fixed at instantiation (from its start value {var.start!r})"
                    if sized else "FMI sets those in configuration mode only, which "
                    "FmuComponent does not offer")
            raise ConfigurationError(
                f"{self.instance_name}: {var.name!r} is a structural parameter "
                f"({var.variability.value}) and cannot be set: {what}")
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
        pointer = ctypes.c_void_p()
        self._make(self._calls.get_state(pointer))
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
        self._make(self._calls.set_state(internal.state._pointer))
        self._pending = dict(internal.pending)
        self._failure = None
        self.time = state.time
        self._lifecycle = state.lifecycle
        self._refresh_arrays()

    def _refresh_arrays(self) -> None:
        """After a restore: what the FMU's settable arrays hold now."""
        store = self._arrays
        store.reset()
        if not store.arrays:
            return
        if self._lifecycle is State.INSTANTIATED:
            for (_, ref), value in self._pending.items():
                if ref in store.elements:
                    array, i = store.elements[ref]
                    store.current[array.value_reference][i] = value
            return
        for vr, array in store.arrays.items():
            store.current[vr] = self._read_real(list(array.refs))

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
