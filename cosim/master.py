"""The co-simulation master: connections, ordering, multirate stepping, snapshots.

Algorithms
----------
A macro step goes from ``t_k = t0 + k h`` to ``t_{k+1}``. A component with rate ``m``
steps only when ``k % m == 0``, by ``m h``; its outputs hold in between.

* ``"gauss-seidel"`` (default): components step one after the other; each reads, just
  before its own step, the *latest* outputs of its sources. The order puts a component
  whose connected outputs have direct feedthrough before the components reading them
  (so a sampled-data controller's torque, computed from the plant's outputs at ``t_k``,
  drives the plant over ``[t_k, t_{k+1}]``); among the rest, a component is stepped
  after the sources it reads wherever a cycle does not forbid it.
* ``"jacobi"``: every component reads the outputs as they stood at ``t_k``, then all step.

A loop of connections through direct-feedthrough variables (an algebraic loop) has no
Gauss-Seidel order and is reported at construction, naming the variables in it.

Stop requests
-------------
A component may ask to end the simulation (:class:`cosim.StopRequested`; an FMU does so
through ``fmi2Terminated`` / ``terminateSimulation``). Where the component completed the
step that asked (an FMU's last successful time is the end of its step,
``StopRequested.step_taken``), that macro step is finished as a normal one: the
components after it in the order step too, :attr:`Master.time` becomes ``t_{k+1}``, the
recorders record the row at ``t_{k+1}``, and the run ends there. Otherwise (the step
stopped before its end) the run ends at the communication point ``t_k`` at which that
component's step started: :attr:`Master.time` stays ``t_k``, the recorders keep their
rows up to ``t_k`` and record nothing of the unfinished macro step, and components
stepped earlier in that macro step (Gauss-Seidel order, or Jacobi) have gone on to
``t_{k+1}`` internally; their values read afterwards are theirs at ``t_{k+1}``. Either
way :attr:`Master.stopped_by` holds ``(component, time, message)`` with the time the run
ended at. :meth:`Master.run` returns normally; :meth:`Master.step` raises the
StopRequested. Further steps are refused until :meth:`Master.reset` or
:meth:`Master.restore`.
"""

from __future__ import annotations

import fnmatch
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .component import Component, ComponentState, State
from .errors import AlgebraicLoopError, ConfigurationError, LifecycleError, StopRequested
from .recorder import Recorder
from .variables import Causality

ALGORITHMS = ("gauss-seidel", "jacobi")


@dataclass(frozen=True)
class Connection:
    """One connection ``source.output -> target.input`` (component and variable names)."""

    source: str
    output: str
    target: str
    input: str

    def __str__(self) -> str:
        return f"{self.source}.{self.output} -> {self.target}.{self.input}"


@dataclass(frozen=True)
class Snapshot:
    """The whole system at one communication point, from :meth:`Master.snapshot`."""

    step_index: int
    start_time: float
    states: dict[str, ComponentState]
    jacobi_buffers: tuple[np.ndarray, ...]
    recorder_lengths: tuple[int, ...]


class _Link:
    """All connections of one type pair from one source component into one target, as
    arrays of refs (``kind`` is ``(output type, input type)``)."""

    __slots__ = ("source", "target", "kind", "src_refs", "dst_refs", "get", "put", "buffer")

    def __init__(self, source: str, target: str, src_refs: list[int], dst_refs: list[int],
                 components: Mapping[str, Component],
                 kind: tuple[str, str] = ("Real", "Real")) -> None:
        self.source = source
        self.target = target
        self.kind = kind
        self.src_refs = np.asarray(src_refs, dtype=np.intp)
        self.dst_refs = np.asarray(dst_refs, dtype=np.intp)
        src, dst = components[source], components[target]
        self.get = {"Real": src.get_real, "Integer": src.get_integer,
                    "Boolean": src.get_boolean}[kind[0]]
        self.put = {"Real": dst._set_connected_inputs, "Integer": dst.set_integer,
                    "Boolean": dst.set_boolean}[kind[1]]
        self.buffer = np.zeros(len(src_refs), dtype=_DTYPE[kind[0]])


#: Connections the master makes: (output type, input type). Integer into Real is exact
#: for |n| < 2**53; a Real output into an Integer input is refused (no rounding rule).
CONNECTABLE = frozenset({("Real", "Real"), ("Integer", "Integer"), ("Boolean", "Boolean"),
                         ("Integer", "Real")})
_DTYPE = {"Real": np.float64, "Integer": np.int64, "Boolean": np.bool_}


def split_name(full_name: str) -> tuple[str, str]:
    """Split ``"component.variable"`` at its first dot."""
    comp, dot, var = str(full_name).partition(".")
    if not dot or not comp or not var:
        raise ConfigurationError(
            f"{full_name!r} is not a variable name of the form 'component.variable'"
        )
    return comp, var


def matching_connections(
    components: Mapping[str, Component], source: str, target: str
) -> list[tuple[str, str]]:
    """Connect every output of ``source`` to the input of the same name of ``target``.

    Returns
    -------
    list of (str, str)
        ``("source.name", "target.name")`` pairs, in the source's declaration order.
    """
    for name in (source, target):
        if name not in components:
            raise ConfigurationError(
                f"no component {name!r} (components: {', '.join(components)})"
            )
    dst = components[target].model_description
    inputs = set(dst.names(Causality.INPUT))
    pairs = [
        (f"{source}.{n}", f"{target}.{n}")
        for n in components[source].model_description.names(Causality.OUTPUT)
        if n in inputs
    ]
    if not pairs:
        raise ConfigurationError(
            f"no output of {source!r} has the name of an input of {target!r}"
        )
    return pairs


class Master:
    """Steps FMI-style components together and moves values along their connections.

    Parameters
    ----------
    components : mapping of str to Component
        The components by name; names must not contain dots.
    connections : iterable of (str, str)
        ``("source.output", "target.input")`` pairs. Values keep their type: Real to
        Real, Integer to Integer, Boolean to Boolean, and Integer to Real (exact for
        ``|n| < 2**53``); any other pair (a Real output into an Integer input among them)
        is a :class:`ConfigurationError` here.
    step_size : float
        Base communication step ``h``, s.
    algorithm : {"gauss-seidel", "jacobi"}
        How the components exchange values within a macro step.
    rates : mapping of str to int, optional
        Each component steps every ``rates[name]`` base steps (default 1).

    Attributes
    ----------
    stopped_by : tuple of (str, float, str) or None
        ``(component, time, message)`` once a component has asked to stop the simulation
        (:class:`cosim.StopRequested`), else None; cleared by ``reset()`` and ``restore()``.
    """

    def __init__(
        self,
        components: Mapping[str, Component],
        connections: Iterable[tuple[str, str]] = (),
        step_size: float = 1e-3,
        algorithm: str = "gauss-seidel",
        rates: Mapping[str, int] | None = None,
    ) -> None:
        if not components:
            raise ConfigurationError("a Master needs at least one component")
        for name, comp in components.items():
            if not isinstance(name, str) or not name or "." in name:
                raise ConfigurationError(
                    f"component name {name!r} must be a non-empty string without dots"
                )
            if not isinstance(comp, Component):
                raise ConfigurationError(
                    f"component {name!r} is a {type(comp).__name__}, expected a cosim.Component"
                )
        if len({id(c) for c in components.values()}) != len(components):
            raise ConfigurationError("the same component object is given under two names")
        try:
            h = float(step_size)
        except (TypeError, ValueError):
            raise ConfigurationError(f"step_size must be a number of seconds, got {step_size!r}")\
                from None
        if not (math.isfinite(h) and h > 0.0):
            raise ConfigurationError(f"step_size must be a finite number > 0 s, got {step_size!r}")
        if algorithm not in ALGORITHMS:
            raise ConfigurationError(
                f"algorithm {algorithm!r} is unknown, expected one of {', '.join(ALGORITHMS)}"
            )
        self.components: dict[str, Component] = dict(components)
        for name, comp in self.components.items():
            comp.instance_name = name
        self.step_size = h
        self.algorithm = algorithm
        self.rates = self._check_rates(rates or {})
        self.connections = self._check_connections(connections)
        self.order = self._order() if algorithm == "gauss-seidel" else list(self.components)
        self._links_into = {name: [] for name in self.components}
        grouped: dict[tuple[str, str, str, str], tuple[list[int], list[int]]] = {}
        for c in self.connections:
            src = self.components[c.source].model_description.variable(c.output)
            dst = self.components[c.target].model_description.variable(c.input)
            refs = grouped.setdefault((c.source, c.target, src.type, dst.type), ([], []))
            refs[0].append(src.value_reference)
            refs[1].append(dst.value_reference)
        self._links = [
            _Link(s, t, sr, dr, self.components, (ts, td))
            for (s, t, ts, td), (sr, dr) in grouped.items()
        ]
        for link in self._links:
            self._links_into[link.target].append(link)
        self._connected_inputs = {(c.target, c.input): c for c in self.connections}
        self._schedule = [
            (self.components[n], self.rates[n], tuple(self._links_into[n])) for n in self.order
        ]
        self._recorders: list[Recorder] = []
        self._k = 0
        self.start_time = 0.0
        self.stop_time: float | None = None
        self.stopped_by: tuple[str, float, str] | None = None
        self._initialized = False

    # ------------------------------------------------------------------ checks
    def _check_rates(self, rates: Mapping[str, int]) -> dict[str, int]:
        out = {name: 1 for name in self.components}
        for name, rate in rates.items():
            if name not in self.components:
                raise ConfigurationError(
                    f"rate given for unknown component {name!r} "
                    f"(components: {', '.join(self.components)})"
                )
            if isinstance(rate, bool) or int(rate) != rate or rate < 1:
                raise ConfigurationError(
                    f"rate of {name!r} must be an integer >= 1 (a multiple of the base step), "
                    f"got {rate!r}"
                )
            out[name] = int(rate)
        return out

    def _variable(self, full_name: str, role: str):
        comp, var = split_name(full_name)
        if comp not in self.components:
            raise ConfigurationError(
                f"{role} {full_name!r}: no component {comp!r} "
                f"(components: {', '.join(self.components)})"
            )
        md = self.components[comp].model_description
        if not md.has(var):
            raise ConfigurationError(f"{role} {full_name!r}: component {comp!r} has no "
                                     f"variable {var!r}")
        return comp, md.variable(var)

    def _check_connections(self, connections: Iterable[tuple[str, str]]) -> list[Connection]:
        out: list[Connection] = []
        seen: dict[tuple[str, str], Connection] = {}
        for pair in connections:
            if isinstance(pair, Connection):
                pair = (f"{pair.source}.{pair.output}", f"{pair.target}.{pair.input}")
            try:
                a, b = pair
            except (TypeError, ValueError):
                raise ConfigurationError(
                    f"connection {pair!r} must be a pair ('source.output', 'target.input')"
                ) from None
            src_comp, src = self._variable(a, "connection source")
            dst_comp, dst = self._variable(b, "connection target")
            where = f"connection {a} -> {b}"
            if src.causality is not Causality.OUTPUT:
                raise ConfigurationError(
                    f"{where}: {a} is a {src.causality.value}, expected an output"
                )
            if dst.causality is not Causality.INPUT:
                raise ConfigurationError(
                    f"{where}: {b} is a {dst.causality.value}, expected an input"
                )
            if (src.type, dst.type) not in CONNECTABLE:
                why = ("a Real output is not rounded into an Integer input"
                       if (src.type, dst.type) == ("Real", "Integer") else
                       "the master connects Real, Integer and Boolean to the same type, "
                       "and Integer to Real, only")
                raise ConfigurationError(
                    f"{where}: {a} is {src.type} but {b} is {dst.type}; {why}")
            if src.unit and dst.unit and src.unit != dst.unit:
                raise ConfigurationError(
                    f"{where}: unit mismatch, {a} is in {src.unit!r} but {b} expects {dst.unit!r}"
                )
            if src_comp == dst_comp:
                raise ConfigurationError(f"{where}: connects a component to itself")
            conn = Connection(src_comp, src.name, dst_comp, dst.name)
            if (dst_comp, dst.name) in seen:
                raise ConfigurationError(
                    f"{where}: input {b} is already driven by "
                    f"{seen[(dst_comp, dst.name)].source}.{seen[(dst_comp, dst.name)].output}"
                )
            seen[(dst_comp, dst.name)] = conn
            out.append(conn)
        return out

    def _order(self) -> list[str]:
        """Gauss-Seidel order; raises AlgebraicLoopError on a feedthrough loop."""
        self._check_algebraic_loops()
        names = list(self.components)
        hard: dict[str, set[str]] = {n: set() for n in names}  # target -> sources that must precede
        soft: dict[str, set[str]] = {n: set() for n in names}
        for c in self.connections:
            md = self.components[c.source].model_description
            (hard if md.feedthrough.get(c.output) else soft)[c.target].add(c.source)
        order: list[str] = []
        remaining = names[:]
        while remaining:
            ready = [n for n in remaining if not (hard[n] & set(remaining) - {n})]
            if not ready:  # a cycle of feedthrough components without a variable-level loop
                ready = remaining
            best = min(ready, key=lambda n: (len(soft[n] & set(remaining) - {n}), names.index(n)))
            order.append(best)
            remaining.remove(best)
        return order

    def _check_algebraic_loops(self) -> None:
        edges: dict[str, list[str]] = {}
        for c in self.connections:
            edges.setdefault(f"{c.source}.{c.output}", []).append(f"{c.target}.{c.input}")
        for name, comp in self.components.items():
            for out, deps in comp.model_description.feedthrough.items():
                for inp in deps:
                    edges.setdefault(f"{name}.{inp}", []).append(f"{name}.{out}")
        color: dict[str, int] = {}
        stack: list[str] = []

        def visit(node: str) -> None:
            color[node] = 1
            stack.append(node)
            for nxt in edges.get(node, ()):
                if color.get(nxt, 0) == 1:
                    loop = stack[stack.index(nxt):] + [nxt]
                    raise AlgebraicLoopError(
                        "algebraic loop of direct-feedthrough connections: " + " -> ".join(loop)
                    )
                if color.get(nxt, 0) == 0:
                    visit(nxt)
            stack.pop()
            color[node] = 2

        for node in list(edges):
            if color.get(node, 0) == 0:
                visit(node)

    # ------------------------------------------------------------------ values
    @property
    def time(self) -> float:
        """Current communication point ``t0 + k h``, s."""
        return self.start_time + self._k * self.step_size

    @property
    def step_index(self) -> int:
        """Number of base steps taken since initialize()."""
        return self._k

    def variable(self, full_name: str):
        """The :class:`cosim.Variable` called ``"component.variable"`` (clear error if none)."""
        return self._variable(full_name, "variable")[1]

    def get(self, full_name: str) -> float:
        """Value of ``"component.variable"``."""
        comp, var = self._variable(full_name, "variable")
        if var.type != "Real":  # FMI value references overlap between types
            return self.components[comp].get(var.name)
        return float(self.components[comp].get_real([var.value_reference])[0])

    def set(self, full_name: str, value: float) -> None:
        """Set a free input (any time) or a parameter (before initialize)."""
        comp, var = self._variable(full_name, "variable")
        if (comp, var.name) in self._connected_inputs:
            raise ConfigurationError(
                f"{full_name} is driven by the connection "
                f"{self._connected_inputs[(comp, var.name)]}; set its source instead"
            )
        self.components[comp].set(var.name, value)

    def variables(self, pattern: str = "*") -> list[str]:
        """Every ``"component.variable"`` name matching an fnmatch ``pattern``."""
        names = [f"{c}.{v}" for c, comp in self.components.items()
                 for v in comp.model_description.names()]
        return [n for n in names if fnmatch.fnmatchcase(n, pattern)]

    # ------------------------------------------------------------------ running
    def initialize(self, start_time: float = 0.0, stop_time: float | None = None) -> None:
        """Set up, initialise and connect every component at ``start_time`` (s)."""
        if self._initialized:
            raise LifecycleError("master is already initialised; use restore() or reset()")
        if not math.isfinite(start_time):
            raise ConfigurationError(f"start_time must be finite, got {start_time!r}")
        self.start_time = float(start_time)
        self.stop_time = stop_time
        self._k = 0
        self.stopped_by = None
        for comp in self.components.values():
            comp.setup_experiment(self.start_time, stop_time)
            comp.enter_initialization_mode()
        self._propagate()
        for name in self.order:
            self.components[name].exit_initialization_mode()
        self._propagate()
        self._initialized = True
        for rec in self._recorders:
            rec.clear()
            rec.sample(self.time)

    def _propagate(self) -> None:
        for name in self.order:
            for link in self._links_into[name]:
                link.put(link.dst_refs, link.get(link.src_refs))

    def step(self) -> None:
        """Advance every component by one base step (those with rate m every m-th step).

        Raises
        ------
        StopRequested
            When a component asks to end the simulation; the master stays at the current
            communication point (or, where that component completed its step, ends this
            step at the next one) and :attr:`stopped_by` says who, when and why.
        LifecycleError
            Before :meth:`initialize`, or after a stop request (until reset/restore).
        """
        if not self._initialized:
            raise LifecycleError("master.step() before master.initialize()")
        if self.stopped_by is not None:
            raise self._stopped_error("step()")
        try:
            self._macro_step()
        except StopRequested as stop:
            self.stopped_by = (stop.component, stop.time, stop.message)
            raise

    def _stopped_error(self, call: str) -> LifecycleError:
        name, t, message = self.stopped_by or ("", 0.0, "")
        return LifecycleError(f"master.{call} after {name} asked to stop the simulation at "
                              f"t = {t:.6g} s ({message}); reset() or restore() first")

    def _macro_step(self) -> None:
        k = self._k
        h = self.step_size
        t = self.start_time + k * h
        try:
            if self.algorithm == "jacobi":
                for link in self._links:
                    link.buffer = link.get(link.src_refs)
                for comp, rate, links in self._schedule:
                    if k % rate == 0:
                        for link in links:
                            link.put(link.dst_refs, link.buffer)
                        comp.do_step(t, rate * h)
            else:
                for comp, rate, links in self._schedule:
                    if k % rate == 0:
                        for link in links:
                            link.put(link.dst_refs, link.get(link.src_refs))
                        comp.do_step(t, rate * h)
        except StopRequested as stop:
            if not stop.step_taken or stop.component not in self.order:
                raise
            self._finish_after_stop(stop, k, t)
        self._k = k + 1
        for rec in self._recorders:
            if self._k % rec.decimation == 0:
                rec.sample(self.start_time + self._k * h)

    def _finish_after_stop(self, stop: StopRequested, k: int, t: float) -> None:
        """A component asked to stop in a step it completed: step the components after it
        in the schedule as a normal macro step would, record the point ``t + h``, then
        raise the StopRequested with the time ``t + h``."""
        h = self.step_size
        jacobi = self.algorithm == "jacobi"
        for comp, rate, links in self._schedule[self.order.index(stop.component) + 1:]:
            if k % rate == 0:
                for link in links:
                    link.put(link.dst_refs, link.buffer if jacobi else link.get(link.src_refs))
                try:
                    comp.do_step(t, rate * h)
                except StopRequested as other:
                    if not other.step_taken:
                        raise            # this one did not reach t + h: the run ends at t
        self._k = k + 1
        end = self.start_time + self._k * h
        for rec in self._recorders:
            if self._k % rec.decimation == 0:
                rec.sample(end)
        raise StopRequested(stop.component, end, stop.message, True,
                            stop.last_successful_time)

    def steps_until(self, until: float) -> int:
        """Number of base steps from now to the first communication point >= ``until``."""
        n = math.ceil((until - self.start_time) / self.step_size - 1e-9) - self._k
        return max(0, n)

    def run(self, until: float, callback: Callable[[Master], None] | None = None,
            callback_every: int = 1000) -> None:
        """Step until the first communication point at or after ``until`` (s).

        ``callback(master)`` is called every ``callback_every`` base steps (progress bars).
        When a component asks to stop the simulation (:class:`cosim.StopRequested`), the
        run ends at that communication point and returns normally; :attr:`stopped_by`
        then says who, when and why.
        """
        if not math.isfinite(until):
            raise ConfigurationError(f"run(until={until!r}): until must be a finite time in s")
        if self.stopped_by is not None:
            raise self._stopped_error("run()")
        n = self.steps_until(until)
        step = self.step
        try:
            if callback is None:
                for _ in range(n):
                    step()
                return
            for i in range(n):
                step()
                if (i + 1) % callback_every == 0:
                    callback(self)
        except StopRequested:
            return

    def snapshot(self) -> Snapshot:
        """Capture every component's state, the connection buffers and the time."""
        if not self._initialized:
            raise LifecycleError("master.snapshot() before master.initialize()")
        return Snapshot(
            self._k, self.start_time,
            {n: c.get_state() for n, c in self.components.items()},
            tuple(link.buffer.copy() for link in self._links),
            tuple(len(r) for r in self._recorders),
        )

    def restore(self, snapshot: Snapshot) -> None:
        """Return the whole system to a snapshot taken from this master.

        Recorders forget the rows recorded after the snapshot.
        """
        if not isinstance(snapshot, Snapshot) or set(snapshot.states) != set(self.components):
            raise ConfigurationError("restore() needs a snapshot taken from this master")
        for name, state in snapshot.states.items():
            self.components[name].set_state(state)
        for link, buf in zip(self._links, snapshot.jacobi_buffers, strict=True):
            link.buffer = buf.copy()
        for rec, n in zip(self._recorders, snapshot.recorder_lengths, strict=False):
            rec.truncate(n)
        self._k = snapshot.step_index
        self.start_time = snapshot.start_time
        self.stopped_by = None
        self._initialized = True

    def reset(self) -> None:
        """Reset every component to its instantiated state; initialize() may follow."""
        for comp in self.components.values():
            comp.reset()
        self._initialized = False
        self.stopped_by = None
        self._k = 0

    def terminate(self) -> None:
        """Terminate every component (frees FMU instances and solver memory)."""
        for comp in self.components.values():
            if comp.lifecycle is not State.TERMINATED:
                comp.terminate()
        self._initialized = False

    def _is_variable(self, full: str) -> bool:
        """Whether ``full`` ("component.variable") names one variable exactly."""
        comp, _, var = full.partition(".")
        component = self.components.get(comp)
        return component is not None and component.model_description.has(var)

    # ------------------------------------------------------------------ recording
    def add_recorder(self, variables: Sequence[str], decimation: int = 1) -> Recorder:
        """Record ``variables`` (names or fnmatch globs) every ``decimation`` base steps.

        Real, Integer and Boolean variables are recorded (float64, int64 and bool
        columns); a glob leaves out variables of other types (String). A name that is a
        variable's exact name is that variable, even where it holds a glob character (an
        FMU array element ``plant.y[1]``)."""
        names: list[str] = []
        for pattern in variables:
            if any(ch in pattern for ch in "*?[") and not self._is_variable(pattern):
                found = [n for n in self.variables(pattern)
                         if self._variable(n, "recorded variable")[1].type in _DTYPE]
                if not found:
                    raise ConfigurationError(f"record pattern {pattern!r} matches no variable "
                                             "(of type Real, Integer or Boolean)")
                names.extend(n for n in found if n not in names)
            else:
                self._variable(pattern, "recorded variable")
                if pattern not in names:
                    names.append(pattern)
        by_comp: dict[tuple[str, str], tuple[list[int], list[int]]] = {}
        types: list[str] = []
        for col, full in enumerate(names, start=1):
            comp, var = self._variable(full, "recorded variable")
            if var.type not in _DTYPE:
                raise ConfigurationError(f"recorded variable {full!r} is {var.type}; "
                                         "only Real, Integer and Boolean variables are "
                                         "recorded")
            types.append(var.type)
            cols, refs = by_comp.setdefault((comp, var.type), ([], []))
            cols.append(col)
            refs.append(var.value_reference)
        getters = {"Real": "get_real", "Integer": "get_integer", "Boolean": "get_boolean"}
        readers = [(getattr(self.components[c], getters[t]), np.asarray(cols, dtype=np.intp))
                   for (c, t), (cols, _) in by_comp.items()]
        refs = [np.asarray(r, dtype=np.intp) for _, r in by_comp.values()]
        rec = Recorder(names, readers, refs, decimation, types)
        self._recorders.append(rec)
        if self._initialized:
            rec.sample(self.time)
        return rec

    @property
    def recorders(self) -> list[Recorder]:
        """Recorders added so far."""
        return list(self._recorders)

    def __repr__(self) -> str:
        return (f"<Master {self.algorithm} h={self.step_size:g} s, t={self.time:g} s, "
                f"order={self.order}>")

    def __getstate__(self) -> Any:  # pragma: no cover - explicit refusal
        raise TypeError("a Master is not picklable; use snapshot()/restore() to keep its state")
