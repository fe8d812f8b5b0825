"""The component contract: FMI 2.0 co-simulation, in snake_case.

A :class:`Component` holds every Real variable in one float array indexed by value
reference, enforces the FMI life cycle and offers get/set by value reference and by
name, snapshots of its whole state, reset and terminate. A concrete component declares
its variables and overrides the ``_on_*`` hooks; :class:`cosim.FmuComponent` puts any
FMU behind the same interface.

Life cycle (FMI 2.0 co-simulation, section 4.2.4)::

    instantiated --setup_experiment--> instantiated
    instantiated --enter_initialization_mode--> initialization_mode
    initialization_mode --exit_initialization_mode--> step_mode
    step_mode --do_step--> step_mode
    any --reset--> instantiated ;  any --terminate--> terminated
    a failed do_step --> error (only reset or terminate leave it)
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from enum import StrEnum
from typing import Any

import numpy as np

from .errors import ConfigurationError, LifecycleError, StepFailed
from .variables import Causality, ModelDescription, Variability, Variable


class State(StrEnum):
    """Where a component stands in the FMI life cycle."""

    INSTANTIATED = "instantiated"
    INITIALIZATION_MODE = "initialization mode"
    STEP_MODE = "step mode"
    ERROR = "error"
    TERMINATED = "terminated"


@dataclass(frozen=True)
class ComponentState:
    """A snapshot of one component, as returned by :meth:`Component.get_state`."""

    values: np.ndarray
    time: float
    lifecycle: State
    internal: Any


def real(
    name: str,
    causality: Causality | str,
    start: float = 0.0,
    unit: str = "",
    description: str = "",
    variability: Variability | str | None = None,
) -> Variable:
    """Declare a Real variable; its value reference is assigned by :class:`Component`.

    Parameters default to ``fixed`` variability, everything else to ``continuous``.
    """
    causality = Causality(causality)
    if variability is None:
        variability = (
            Variability.FIXED if causality is Causality.PARAMETER else Variability.CONTINUOUS
        )
    return Variable(name, -1, causality, Variability(variability), "Real", float(start), unit,
                    description)


class Component:
    """Base of every co-simulation component (FMI 2.0 co-simulation slave).

    Parameters
    ----------
    variables : sequence of Variable
        The component's Real variables, typically made with :func:`real`. Value
        references are assigned in order (0, 1, 2, ...).
    feedthrough : mapping, optional
        Direct feedthrough of outputs on inputs, see :class:`ModelDescription`.
    model_name : str, optional
        Defaults to the class name.
    description : str
        One line for people.

    Notes
    -----
    Subclasses override any of ``_on_setup``, ``_on_enter_initialization``,
    ``_on_exit_initialization``, ``_on_do_step``, ``_get_internal_state``,
    ``_set_internal_state``, ``_on_tune``, ``_on_reset`` and ``_on_terminate``. They read
    inputs and parameters from ``self._values[ref]`` and write outputs there. A parameter
    declared ``tunable`` may also be set in step mode (FMI 2.0); ``_on_tune`` is then
    where the model picks up its new value.
    Outputs after ``do_step(t, h)`` are the outputs at ``t + h``; an output declared
    with direct feedthrough is computed in ``do_step`` from the inputs at ``t`` and
    held over the step (a sampled-data, zero-order-hold output).
    """

    def __init__(
        self,
        variables: Sequence[Variable],
        feedthrough: dict[str, Iterable[str] | None] | None = None,
        model_name: str | None = None,
        description: str = "",
    ) -> None:
        declared = [
            Variable(v.name, i, v.causality, v.variability, v.type, v.start, v.unit,
                     v.description)
            for i, v in enumerate(variables)
        ]
        self.model_description = ModelDescription(
            model_name or type(self).__name__, declared, feedthrough or {}, description
        )
        self.instance_name = self.model_description.model_name
        self._start = np.array(
            [float(v.start) if v.start is not None else 0.0 for v in declared], dtype=float
        )
        causal = [v.causality for v in declared]
        self._is_parameter = np.array([c is Causality.PARAMETER for c in causal], dtype=bool)
        self._is_input = np.array([c is Causality.INPUT for c in causal], dtype=bool)
        self._is_tunable = self._is_parameter & np.array(
            [v.variability is Variability.TUNABLE for v in declared], dtype=bool)
        self._ref = {v.name: v.value_reference for v in declared}
        self._values = self._start.copy()
        self._lifecycle = State.INSTANTIATED
        self.start_time = 0.0
        self.stop_time: float | None = None
        self.tolerance: float | None = None
        self.time = 0.0

    # ------------------------------------------------------------------ life cycle
    @property
    def lifecycle(self) -> State:
        """The component's current life-cycle state."""
        return self._lifecycle

    def _require(self, call: str, *allowed: State) -> None:
        if self._lifecycle not in allowed:
            expected = " or ".join(s.value for s in allowed)
            raise LifecycleError(
                f"{self.instance_name}: {call}() is not allowed in {self._lifecycle.value} "
                f"(expected {expected})"
            )

    def setup_experiment(
        self, start_time: float = 0.0, stop_time: float | None = None,
        tolerance: float | None = None,
    ) -> None:
        """Set the start time (s), an optional stop time (s) and solver tolerance."""
        self._require("setup_experiment", State.INSTANTIATED)
        if not math.isfinite(start_time):
            raise ConfigurationError(f"{self.instance_name}: start_time must be finite")
        if stop_time is not None and stop_time < start_time:
            raise ConfigurationError(
                f"{self.instance_name}: stop_time {stop_time} is before start_time {start_time}"
            )
        self.start_time = float(start_time)
        self.stop_time = None if stop_time is None else float(stop_time)
        self.tolerance = tolerance
        self.time = self.start_time
        self._on_setup()

    def enter_initialization_mode(self) -> None:
        """Enter initialization mode: parameters and start values may still be set."""
        self._require("enter_initialization_mode", State.INSTANTIATED)
        self.time = self.start_time
        self._on_enter_initialization()
        self._lifecycle = State.INITIALIZATION_MODE

    def exit_initialization_mode(self) -> None:
        """Leave initialization mode; parameters are frozen and stepping may begin."""
        self._require("exit_initialization_mode", State.INITIALIZATION_MODE)
        try:
            self._on_exit_initialization()
        except StepFailed:
            self._lifecycle = State.ERROR
            raise
        self._lifecycle = State.STEP_MODE

    def do_step(self, current_time: float, step_size: float) -> None:
        """Advance from ``current_time`` (s) by ``step_size`` (s).

        Raises
        ------
        LifecycleError
            Outside step mode, or when ``current_time`` is not the component's time.
        StepFailed
            When the step cannot be completed; the component then enters the error state.
        """
        if self._lifecycle is not State.STEP_MODE:
            self._require("do_step", State.STEP_MODE)
        if not step_size > 0.0:
            raise ConfigurationError(
                f"{self.instance_name}: step_size must be > 0 s, got {step_size}"
            )
        if abs(current_time - self.time) > 1e-9 * max(1.0, abs(self.time)):
            raise LifecycleError(
                f"{self.instance_name}: do_step(current_time={current_time!r}) but the "
                f"component is at t = {self.time!r} s"
            )
        try:
            self._on_do_step(current_time, step_size)
        except StepFailed:
            self._lifecycle = State.ERROR
            raise
        except (FloatingPointError, ArithmeticError) as exc:
            self._lifecycle = State.ERROR
            raise StepFailed(self.instance_name, current_time, str(exc)) from exc
        self.time = current_time + step_size

    def reset(self) -> None:
        """Return to the instantiated state with every variable at its start value."""
        self._require("reset", State.INSTANTIATED, State.INITIALIZATION_MODE, State.STEP_MODE,
                      State.ERROR)
        self._values = self._start.copy()
        self.time = self.start_time
        self._on_reset()
        self._lifecycle = State.INSTANTIATED

    def terminate(self) -> None:
        """End the simulation and free resources; only ``get`` calls remain allowed."""
        if self._lifecycle is State.TERMINATED:
            return
        self._on_terminate()
        self._lifecycle = State.TERMINATED

    # ------------------------------------------------------------------ values
    def get_real(self, refs: Sequence[int] | np.ndarray) -> np.ndarray:
        """Values of the Real variables with value references ``refs``."""
        return self._values[refs]

    def set_real(self, refs: Sequence[int] | np.ndarray, values: Sequence[float] | np.ndarray
                 ) -> None:
        """Set Real inputs (any time), parameters (before exit_initialization_mode) and
        tunable parameters (any time; in step mode they take effect from the next step)."""
        state = self._lifecycle
        if state is State.TERMINATED or state is State.ERROR:
            self._require("set_real", State.INSTANTIATED, State.INITIALIZATION_MODE,
                          State.STEP_MODE)
        idx = np.asarray(refs, dtype=np.intp)
        if state is State.STEP_MODE:
            tuned = self._is_tunable[idx]
            ok = self._is_input[idx] | tuned
        else:
            tuned = None
            ok = self._is_input[idx] | self._is_parameter[idx]
        if not ok.all():
            self._refuse_set(idx[~ok][0])
        if tuned is not None and tuned.any():
            before = self._values[idx].copy()
            self._values[idx] = values
            try:
                self._on_tune()
            except ConfigurationError:
                self._values[idx] = before      # a refused value leaves the old ones
                raise
            return
        self._values[idx] = values

    def _set_connected_inputs(self, refs: np.ndarray, values: np.ndarray) -> None:
        """Fast path for the master: ``refs`` are inputs it has already validated."""
        self._values[refs] = values

    def get_integer(self, refs: Sequence[int] | np.ndarray) -> np.ndarray:
        """Values of the Integer variables ``refs`` as int64 (``fmi2GetInteger``).

        Raises
        ------
        ConfigurationError
            Always here: this component holds Real variables only. Components with
            Integer variables (:class:`cosim.FmuComponent`) override it.
        """
        raise self._no_type("Integer", "get_integer")

    def set_integer(self, refs: Sequence[int] | np.ndarray,
                    values: Sequence[int] | np.ndarray) -> None:
        """Set Integer inputs or parameters ``refs`` (``fmi2SetInteger``); refused here."""
        raise self._no_type("Integer", "set_integer")

    def get_boolean(self, refs: Sequence[int] | np.ndarray) -> np.ndarray:
        """Values of the Boolean variables ``refs`` as bool (``fmi2GetBoolean``); refused
        here, see :meth:`get_integer`."""
        raise self._no_type("Boolean", "get_boolean")

    def set_boolean(self, refs: Sequence[int] | np.ndarray,
                    values: Sequence[bool] | np.ndarray) -> None:
        """Set Boolean inputs or parameters ``refs`` (``fmi2SetBoolean``); refused here."""
        raise self._no_type("Boolean", "set_boolean")

    def _no_type(self, type_name: str, call: str) -> ConfigurationError:
        return ConfigurationError(
            f"{self.instance_name}: {call}() is not supported: {type(self).__name__} holds "
            f"Real variables only, no {type_name} variables"
        )

    def __init_subclass__(cls, **kwargs) -> None:
        super().__init_subclass__(**kwargs)
        # A subclass that routes set_real elsewhere (an FMU) must get connected inputs there too.
        if "set_real" in cls.__dict__ and "_set_connected_inputs" not in cls.__dict__:
            cls._set_connected_inputs = cls.__dict__["set_real"]

    def _refuse_set(self, ref: int) -> None:
        var = self.model_description.by_reference(int(ref))
        if var.causality is Causality.PARAMETER:
            raise LifecycleError(
                f"{self.instance_name}: parameter {var.name!r} is {var.variability.value}: it "
                f"can only be set before exit_initialization_mode (now in "
                f"{self._lifecycle.value}); only tunable parameters change in step mode"
            )
        raise ConfigurationError(
            f"{self.instance_name}: {var.name!r} is an {var.causality.value}; only inputs and "
            "parameters can be set"
        )

    def value_reference(self, name: str) -> int:
        """Value reference of the variable ``name``."""
        ref = self._ref.get(name)
        if ref is None:
            return self.model_description.variable(name).value_reference
        return ref

    def get(self, name: str) -> float:
        """Value of the variable ``name``."""
        return float(self.get_real([self.value_reference(name)])[0])

    def set(self, name: str, value: float) -> None:
        """Set the input or parameter ``name``."""
        value = float(value)
        self.set_real([self.value_reference(name)], [value])

    # ------------------------------------------------------------------ state
    def get_state(self) -> ComponentState:
        """A snapshot of everything: variables, time, life-cycle state, internal state."""
        self._require("get_state", State.INSTANTIATED, State.INITIALIZATION_MODE,
                      State.STEP_MODE)
        return ComponentState(self._values.copy(), self.time, self._lifecycle,
                              self._get_internal_state())

    def set_state(self, state: ComponentState) -> None:
        """Restore a snapshot taken by :meth:`get_state` on this component."""
        self._require("set_state", State.INSTANTIATED, State.INITIALIZATION_MODE,
                      State.STEP_MODE, State.ERROR)
        if not isinstance(state, ComponentState) or state.values.shape != self._values.shape:
            raise ConfigurationError(
                f"{self.instance_name}: set_state() needs a state taken from this component"
            )
        self._set_internal_state(state.internal)
        self._values = state.values.copy()
        self.time = state.time
        self._lifecycle = state.lifecycle
        if state.lifecycle is State.STEP_MODE and self._is_tunable.any():
            self._on_tune()     # the restored values of tunable parameters hold again

    # ------------------------------------------------------------------ hooks
    def _on_setup(self) -> None:
        """Called at the end of setup_experiment."""

    def _on_enter_initialization(self) -> None:
        """Called by enter_initialization_mode."""

    def _on_exit_initialization(self) -> None:
        """Called by exit_initialization_mode: read parameters, build solvers, set outputs."""

    def _on_do_step(self, current_time: float, step_size: float) -> None:
        """Advance the model over [current_time, current_time + step_size]."""

    def _get_internal_state(self) -> Any:
        """State not held in ``self._values`` (default: none)."""
        return None

    def _set_internal_state(self, internal: Any) -> None:
        """Restore what :meth:`_get_internal_state` returned."""

    def _on_tune(self) -> None:
        """Called in step mode after tunable parameters were set (by ``set_real`` or
        ``set_state``): bring what the model derived from them up to date. Raising
        :class:`ConfigurationError` refuses the values; ``set_real`` then restores the old."""

    def _on_reset(self) -> None:
        """Called by reset after values were set back to their start values."""

    def _on_terminate(self) -> None:
        """Free resources."""

    # ------------------------------------------------------------------ helpers
    def parameter_values(self) -> dict[str, float]:
        """Current values of all parameters, by name."""
        md = self.model_description
        return {n: float(self._values[self._ref[n]]) for n in md.names(Causality.PARAMETER)}

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.instance_name!r} ({self._lifecycle.value})>"
