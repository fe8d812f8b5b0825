"""Scenario files (TOML) -> a :class:`cosim.Master`, with one-line errors.

A scenario names the components (an import path ``"module:Class"`` or an FMU file),
their options and parameters, the connections, the base step, the stop time and what
to record and plot. The format is documented key by key in ``docs/scenarios.md``.

Everything is checked up front: :func:`read_scenario` checks the file's structure,
types and values and imports the component classes; :meth:`Scenario.build` constructs
the components, checks every variable name against their model descriptions and only
then builds the :class:`~cosim.Master`. Any mistake raises :class:`ScenarioError`, one
line naming the file, the key and what was expected::

    scenarios/x.toml: simulation.step_size: got -0.001, expected a number > 0 (s)

A file may start from others (``extends = "base.toml"``, or an array of such paths) and
:func:`read_scenario` may lay overlay files over it; both merge key by key
(:func:`compose_scenario`). A mistake in a key that one base or overlay alone wrote is
reported with that file's name.

Example
-------
>>> master = load_scenario("scenarios/controller_servo.toml")   # doctest: +SKIP
>>> master.initialize(master.scenario.start_time, master.scenario.stop_time)  # doctest: +SKIP
>>> master.run(master.scenario.stop_time)                       # doctest: +SKIP
"""

from __future__ import annotations

import copy
import fnmatch
import importlib
import inspect
import math
import os
import re
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, NoReturn

from .component import Component
from .errors import ConfigurationError
from .toml_writer import toml_key
from .variables import Causality

if TYPE_CHECKING:  # pragma: no cover
    from .master import Master

ALGORITHMS = ("gauss-seidel", "jacobi")

TOP_KEYS = ("extends", "description", "connections", "simulation", "components", "connect",
            "inputs", "record", "plots", "task")
SIMULATION_KEYS = ("step_size", "stop_time", "start_time", "algorithm")
COMPONENT_KEYS = ("type", "fmu", "rate", "options", "parameters")
CONNECT_KEYS = ("from", "to")
RECORD_KEYS = ("variables", "decimation")
PLOT_KEYS = ("title", "variables")

_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
_DOTTED = r"[A-Za-z_]\w*(?:\.[A-Za-z_]\w*)*"
_IMPORT_PATH = re.compile(rf"({_DOTTED}):({_DOTTED})\Z")
_TOML_AT = re.compile(r"\s*\(at line (\d+), column (\d+)\)\s*\Z")
_GLOB_CHARS = "*?["
_KEY_PART = re.compile(r'([A-Za-z0-9_-]+|"(?:[^"\\]|\\.)*")((?:\[\d+\])*)(\.|\Z)')

#: Where each key of a composed scenario was written: a key path (a tuple of names) ->
#: the base or overlay file that alone wrote it, or None for the scenario file itself,
#: a table given in Python, or a table merged from several of them.
Sources = dict[tuple[str, ...], "Path | None"]


class ScenarioError(ConfigurationError):
    """A mistake in a scenario file: one line naming the file, the key and what was expected.

    Parameters
    ----------
    path : str or Path
        The scenario file.
    key : str or None
        Where in the file, as a TOML-style key path (``"components.plant.rate"``,
        ``"connections[2]"``, ``"line 7"``); None for the file as a whole.
    reason : str
        What was wrong and what was expected.
    """

    def __init__(self, path: str | Path, key: str | None, reason: str) -> None:
        self.path = str(path)
        self.key = key
        self.reason = _one_line(reason)
        where = self.path if key is None else f"{self.path}: {key}"
        super().__init__(f"{where}: {self.reason}")

    def __reduce__(self):  # keep picklable across processes
        return (type(self), (self.path, self.key, self.reason))


@dataclass(frozen=True)
class ComponentSpec:
    """One ``[components.<name>]`` table, checked and resolved.

    Parameters
    ----------
    name : str
        The component's name in the master (no dots).
    type : str or None
        Import path ``"module:Class"`` of a :class:`cosim.Component` subclass.
    fmu : Path or None
        Absolute path of an FMU file (exactly one of ``type`` and ``fmu`` is set).
    rate : int
        The component steps every ``rate`` base steps.
    options : dict
        Keyword arguments of the constructor.
    parameters : dict of str to float
        Parameter variables set by name before initialisation.
    """

    name: str
    type: str | None
    fmu: Path | None
    rate: int = 1
    options: dict[str, Any] = field(default_factory=dict)
    parameters: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class PlotSpec:
    """One ``[[plots]]`` entry: a title and the variables (names or globs) it shows."""

    title: str
    variables: tuple[str, ...]


@dataclass(frozen=True)
class Scenario:
    """A parsed, checked scenario file; :meth:`build` turns it into a Master.

    Times are in s. ``record`` is None when the file does not list variables (then every
    output of every component is recorded). ``task`` is the file's ``[task]`` table as
    written (numbers, strings, booleans and arrays of them; its ``randomize_parameters``
    key may hold a table of such): settings for whoever runs the scenario as a task, such
    as :class:`agent.LaelapsEnv`, which checks its keys. The master ignores it.
    """

    path: Path
    step_size: float
    stop_time: float
    start_time: float = 0.0
    algorithm: str = "gauss-seidel"
    description: str = ""
    components: dict[str, ComponentSpec] = field(default_factory=dict)
    connect: tuple[tuple[str, str], ...] = ()
    connections: tuple[tuple[str, str], ...] = ()
    inputs: dict[str, float] = field(default_factory=dict)
    record: tuple[str, ...] | None = None
    decimation: int = 1
    plots: tuple[PlotSpec, ...] = ()
    task: dict[str, Any] = field(default_factory=dict)
    sources: Sources = field(default_factory=dict, compare=False, repr=False)

    # ------------------------------------------------------------------ small helpers
    @property
    def name(self) -> str:
        """The scenario's name: the file name without its suffix."""
        return self.path.stem

    @property
    def n_steps(self) -> int:
        """Number of base steps from start_time to stop_time."""
        return round((self.stop_time - self.start_time) / self.step_size)

    def _fail(self, key: str | None, reason: str) -> NoReturn:
        raise ScenarioError(_origin(self.sources, self.path, key), key, reason)

    def with_stop_time(self, stop_time: float, key: str = "simulation.stop_time") -> Scenario:
        """A copy with another stop time (s), checked like the file's own."""
        stop = _check_stop_time(self._fail, stop_time, self.start_time, self.step_size, key)
        return replace(self, stop_time=stop)

    def with_settings(self, settings: Mapping[str, Any], key: str = "--set") -> Scenario:
        """A copy with some components' options or parameters changed.

        Parameters
        ----------
        settings : mapping of str to value
            ``"COMPONENT.NAME": value``. NAME is an option when the component's class
            (``cosim.FmuComponent`` for an FMU) takes a keyword argument of that name
            (named, or listed in the class's ``keyword_options`` for its ``**kwargs``),
            else a parameter variable, which needs a real number and is checked
            against the component's variables when the scenario is built. For example
            ``{"plant.rolling_toes": True, "controller.pid.d": 20.0}``.
        key : str
            Names the source in error messages.

        Raises
        ------
        ScenarioError
            For a name without a component, an unknown component, or a parameter value
            that is not a finite number.
        """
        comps = dict(self.components)
        sources = dict(self.sources)
        for full, value in settings.items():
            where = f"{key} {full}"
            name, dot, var = str(full).partition(".")
            if not dot or not name or not var:
                self._fail(where, "expected COMPONENT.NAME=VALUE (an option or a parameter "
                           "of one component)")
            if name not in comps:
                self._fail(where, f"names no component {name!r}; expected one of: "
                           f"{', '.join(comps)}")
            spec = comps[name]
            if spec.fmu is not None:
                from .fmu import FmuComponent

                factory: Any = FmuComponent
            else:
                factory = _import_class(self._fail, spec.type, where)
            if _takes_keyword(factory, var):
                comps[name] = replace(spec, options={**spec.options, var: value})
                _overwritten(sources, ("components", name, "options", var))
                continue
            if isinstance(value, bool) or not isinstance(value, int | float) \
                    or not math.isfinite(value):
                self._fail(where, f"got {value!r}: {_signature(factory)} takes no option "
                           f"{var!r}, so this sets a parameter, which expects a finite number")
            comps[name] = replace(spec, parameters={**spec.parameters, var: float(value)})
            _overwritten(sources, ("components", name, "parameters", var))
        return replace(self, components=comps, sources=sources)

    # ------------------------------------------------------------------ building
    def build(self, record: bool = True) -> Master:
        """Construct the components, check every name, and build the Master.

        Parameters
        ----------
        record : bool
            Add a recorder of the scenario's ``[record]`` variables (plus those of its
            plots) as ``master.recorder``; otherwise ``master.recorder`` is None.

        Returns
        -------
        Master
            Not yet initialised; ``master.scenario`` is this scenario. Initialise it with
            ``master.initialize(scenario.start_time, scenario.stop_time)``.

        Raises
        ------
        ScenarioError
            For any mistake, including errors raised by a component's constructor or by
            the Master's own checks, naming the file and the key.
        """
        from .master import Master

        built: dict[str, Component] = {}
        try:
            for spec in self.components.values():
                built[spec.name] = self._construct(spec)
            for spec in self.components.values():
                self._set_parameters(spec, built[spec.name])
            pairs = self.resolve_connections(built)
            connected = {dst for (_, dst), _ in pairs}
            self._check_inputs(built, connected)
            names = self.recorded_variables(built)
            try:
                master = Master(built, [p for p, _ in pairs], self.step_size, self.algorithm,
                                {s.name: s.rate for s in self.components.values()})
            except ConfigurationError as exc:
                self._fail(_key_of(str(exc), pairs), str(exc))
            self._set_inputs(master)
            master.recorder = master.add_recorder(names, self.decimation) if record else None
            master.scenario = self
        except BaseException:
            for comp in built.values():
                try:
                    comp.terminate()
                except Exception:  # noqa: BLE001 - already failing; free what we can
                    pass
            raise
        return master

    def apply_settings(self, master: Master) -> None:
        """Set the scenario's parameters and ``[inputs]`` on ``master`` again.

        A ``master.reset()`` returns every variable to its start value; call this after
        it (and before ``master.initialize``) to get the scenario's values back.
        """
        for spec in self.components.values():
            self._set_parameters(spec, master.components[spec.name])
        self._set_inputs(master)

    def _set_inputs(self, master: Master) -> None:
        for full, value in self.inputs.items():
            try:
                master.set(full, value)
            except ConfigurationError as exc:
                self._fail(f"inputs.{_quote(full)}", str(exc))

    def _construct(self, spec: ComponentSpec) -> Component:
        key = f"components.{spec.name}"
        if spec.fmu is not None:
            from .fmu import FmuComponent

            factory: Any = FmuComponent
            args: tuple[Any, ...] = (str(spec.fmu),)
            what = f"FMU {spec.fmu}"
        else:
            factory = _import_class(self._fail, spec.type, f"{key}.type")
            args = ()
            what = spec.type
        self._check_options(spec, factory, what)
        try:
            comp = factory(*args, **spec.options)
        except TypeError as exc:
            self._fail(f"{key}.options", f"{what} rejected the options ({exc}); expected the "
                       f"keyword arguments of {_signature(factory)}")
        except Exception as exc:  # noqa: BLE001 - any constructor error is a config error here
            self._fail(f"{key}.options" if spec.options else f"{key}.{_source_key(spec)}",
                       f"constructing {what} failed: {type(exc).__name__}: {exc}")
        if not isinstance(comp, Component):
            self._fail(f"{key}.{_source_key(spec)}",
                       f"{what} made a {type(comp).__name__}, expected a cosim.Component")
        return comp

    def _check_options(self, spec: ComponentSpec, factory: Any, what: str) -> None:
        """Name the first option ``factory`` does not take, and where it came from."""
        try:
            params = inspect.signature(factory).parameters.values()
        except (TypeError, ValueError):  # pragma: no cover - builtins without signatures
            return
        var_keyword = [p.name for p in params if p.kind is p.VAR_KEYWORD]
        named = getattr(factory, "keyword_options", None)
        if var_keyword and named is None:
            return      # takes any keyword: its constructor decides
        also = f" (its **{var_keyword[0]}: {', '.join(sorted(named))})" if var_keyword else ""
        key = f"components.{spec.name}"
        for opt in spec.options:
            if _takes_keyword(factory, opt):
                continue
            opt_key = f"{key}.options.{_quote(opt)}"
            hint = ""
            came_from = _origin(self.sources, self.path, opt_key)
            type_from = _origin(self.sources, self.path, f"{key}.{_source_key(spec)}")
            if came_from != type_from:
                hint = (f" (the option is written in {came_from}, the {_source_key(spec)} "
                        f"in {type_from}: merging keeps options that suit another type)")
            self._fail(opt_key, f"unexpected keyword argument {opt!r}: {what} takes no such "
                       f"option{hint}; expected the keyword arguments of "
                       f"{_signature(factory)}{also}")

    def _set_parameters(self, spec: ComponentSpec, comp: Component) -> None:
        md = comp.model_description
        for var, value in spec.parameters.items():
            key = f"components.{spec.name}.parameters.{_quote(var)}"
            if not md.has(var):
                self._fail(key, f"{spec.name} has no variable {var!r}; expected one of its "
                           f"parameters: {_preview(md.names(Causality.PARAMETER))}")
            causality = md.variable(var).causality
            if causality is not Causality.PARAMETER:
                hint = " (set inputs under [inputs])" if causality is Causality.INPUT else ""
                self._fail(key, f"{spec.name}.{var} is {_article(causality.value)}, expected a "
                           f"parameter{hint}")
            try:
                comp.set(var, value)
            except ConfigurationError as exc:
                self._fail(key, str(exc))

    def resolve_connections(
        self, components: Mapping[str, Component]
    ) -> list[tuple[tuple[str, str], str]]:
        """Every connection, from ``[[connect]]`` blocks then ``connections``, with its key.

        Returns
        -------
        list of ((str, str), str)
            ``(("src.output", "dst.input"), key)`` in the order they were written.
        """
        from .master import matching_connections

        out: list[tuple[tuple[str, str], str]] = []
        driven: dict[str, str] = {}

        def add(pair: tuple[str, str], key: str) -> None:
            if pair[1] in driven:
                self._fail(key, f"input {pair[1]} is already connected by {driven[pair[1]]}; "
                           "expected each input to be driven by one output")
            driven[pair[1]] = key
            out.append((pair, key))

        for i, (src, dst) in enumerate(self.connect):
            try:
                found = matching_connections(components, src, dst)
            except ConfigurationError as exc:
                self._fail(f"connect[{i}]", f"{exc}; expected at least one output of {src!r} "
                           f"named like an input of {dst!r}")
            for pair in found:
                add(pair, f"connect[{i}]")
        for i, (src, dst) in enumerate(self.connections):
            key = f"connections[{i}]"
            src_var = self._variable(components, src, f"{key}[0]")
            dst_var = self._variable(components, dst, f"{key}[1]")
            if src_var.causality is not Causality.OUTPUT:
                self._fail(f"{key}[0]", f"{src} is {_article(src_var.causality.value)}, "
                           "expected an output")
            if dst_var.causality is not Causality.INPUT:
                self._fail(f"{key}[1]", f"{dst} is {_article(dst_var.causality.value)}, "
                           "expected an input")
            add((src, dst), key)
        return out

    def _variable(self, components: Mapping[str, Component], full: str, key: str):
        comp, _, var = full.partition(".")
        md = components[comp].model_description
        if not md.has(var):
            self._fail(key, f"component {comp!r} has no variable {var!r}; expected one of "
                       f"{_preview(md.names())}")
        return md.variable(var)

    def _check_inputs(self, components: Mapping[str, Component], connected: set[str]) -> None:
        for full in self.inputs:
            key = f"inputs.{_quote(full)}"
            var = self._variable(components, full, key)
            if var.causality not in (Causality.INPUT, Causality.PARAMETER):
                self._fail(key, f"{full} is {_article(var.causality.value)}, expected a free "
                           "input or a parameter")
            if full in connected:
                self._fail(key, f"{full} is driven by a connection, expected a free input")

    def resolve_patterns(self, patterns: tuple[str, ...], components: Mapping[str, Component],
                         key: str) -> list[str]:
        """Full names of the Real variables matching ``patterns`` (names or globs), in order."""
        every = [f"{c}.{v.name}" for c, comp in components.items()
                 for v in comp.model_description.variables if v.type == "Real"]
        names: list[str] = []
        for i, pattern in enumerate(patterns):
            if any(ch in pattern for ch in _GLOB_CHARS):
                found = [n for n in every if fnmatch.fnmatchcase(n, pattern)]
                if not found:
                    self._fail(f"{key}[{i}]", f"pattern {pattern!r} matches no variable; "
                               "expected a glob matching at least one Real 'component.variable'")
            else:
                var = self._variable(components, pattern, f"{key}[{i}]")
                if var.type != "Real":
                    self._fail(f"{key}[{i}]", f"{pattern} is {_article(var.type)}; expected a "
                               "Real variable (only Real variables are recorded)")
                found = [pattern]
            names.extend(n for n in found if n not in names)
        return names

    def recorded_variables(self, components: Mapping[str, Component]) -> list[str]:
        """What is recorded: ``[record] variables`` (default: every Real output), then plotted."""
        if self.record is None:
            names = [f"{c}.{v.name}" for c, comp in components.items()
                     for v in comp.model_description.variables
                     if v.causality is Causality.OUTPUT and v.type == "Real"]
        else:
            names = self.resolve_patterns(self.record, components, "record.variables")
        for _plot, variables in self.plot_variables(components):
            names.extend(n for n in variables if n not in names)
        return names

    def plot_variables(
        self, components: Mapping[str, Component]
    ) -> list[tuple[PlotSpec, list[str]]]:
        """Each plot with the full names of the variables it shows."""
        return [(p, self.resolve_patterns(p.variables, components, f"plots[{i}].variables"))
                for i, p in enumerate(self.plots)]

    # ------------------------------------------------------------------ resolved form
    def resolved(self, master: Master | None = None) -> dict[str, Any]:
        """The scenario as plain TOML-ready data: absolute paths and every default filled in.

        With the ``master`` built from it, connections, record and plot variables are
        expanded to full names and each component's parameters list all its parameter
        values. Reading the result back builds the same system.
        """
        comps: dict[str, Any] = {}
        for spec in self.components.values():
            entry: dict[str, Any] = (
                {"fmu": str(spec.fmu)} if spec.fmu is not None else {"type": spec.type}
            )
            entry["rate"] = spec.rate
            entry["options"] = dict(spec.options)
            params = dict(spec.parameters)
            if master is not None:
                comp = master.components[spec.name]
                for v in comp.model_description.variables:
                    if v.causality is Causality.PARAMETER and v.type == "Real":
                        value = comp.get(v.name)
                        if math.isfinite(value):
                            params[v.name] = value
            entry["parameters"] = params
            comps[spec.name] = entry
        out: dict[str, Any] = {}
        if self.description:
            out["description"] = self.description
        sim = {"step_size": self.step_size, "stop_time": self.stop_time,
               "start_time": self.start_time, "algorithm": self.algorithm}
        if master is None:
            out["connections"] = [list(p) for p in self.connections]
            if self.connect:
                out["connect"] = [{"from": a, "to": b} for a, b in self.connect]
            record = list(self.record) if self.record is not None else None
            plots = [{"title": p.title, "variables": list(p.variables)} for p in self.plots]
        else:
            out["connections"] = [list(p) for p, _ in self.resolve_connections(master.components)]
            record = self.recorded_variables(master.components)
            plots = [{"title": p.title, "variables": v}
                     for p, v in self.plot_variables(master.components)]
        out["simulation"] = sim
        out["components"] = comps
        out["inputs"] = dict(self.inputs)
        out["record"] = {"decimation": self.decimation}
        if record is not None:
            out["record"]["variables"] = record
        if plots:
            out["plots"] = plots
        if self.task:
            out["task"] = dict(self.task)
        return out


# ---------------------------------------------------------------------- public functions
Overlay = str | os.PathLike | Mapping[str, Any]
"""An overlay of :func:`read_scenario`: a TOML file's path, or a table given directly."""


def read_scenario(path: str | Path, overlays: Sequence[Overlay] = ()) -> Scenario:
    """Read and check a scenario file without constructing anything.

    Parameters
    ----------
    path : str or Path
        The TOML file. Relative FMU paths inside it resolve against its folder, those of
        the files it extends against theirs.
    overlays : sequence of path or mapping
        Merged over the scenario in order, key by key (:func:`compose_scenario`): TOML
        files (which may extend others), or tables such as
        ``{"components": {"plant": {"fmu": "/abs/plant.fmu"}}}``.

    Returns
    -------
    Scenario
        The merged result; its ``path`` and ``name`` are those of ``path``.

    Raises
    ------
    ScenarioError
        For a missing or unreadable file, a TOML syntax error (with its line), an
        ``extends`` cycle or missing base, an unknown key, a wrong type or value, or a
        component class that cannot be imported or is not a :class:`cosim.Component`.
    """
    path = Path(path)
    data, sources = _compose(path, overlays)
    try:
        return _Parser(path, sources).scenario(data)
    except RecursionError:
        raise ScenarioError(path, None, _TOO_DEEP) from None


def compose_scenario(path: str | Path, overlays: Sequence[Overlay] = ()) -> dict[str, Any]:
    """The TOML data of a scenario file with its bases and ``overlays`` merged in.

    A file's top-level ``extends`` (a path relative to that file, or an array of such
    paths) names the files it starts from: each is composed first (its own ``extends``
    before it), in order, then the file is merged over them; the overlays are composed
    the same way and merged over the result, in order. Merging goes key by key: a table
    (inline ones such as ``options = {...}`` included) merges into the table it
    meets, any other value (a number, string, array, an array of tables such as
    ``[[connect]]``) replaces what was there. A component table with ``fmu`` meeting
    one with ``type`` (or the reverse) replaces it wholly. The result has no ``extends``;
    relative FMU paths in it are made absolute against the folder of the file that
    wrote them (those of a table given directly start at ``path``'s folder).

    Parameters
    ----------
    path : str or Path
        The scenario file.
    overlays : sequence of path or mapping
        Files, or tables given directly, merged over the scenario in order.

    Raises
    ------
    ScenarioError
        One line: a file that cannot be read or parsed, a non-string ``extends``, a
        missing base (naming the file that asked for it), a cycle (naming the chain), or
        tables nested too deeply.
    """
    return _compose(Path(path), overlays)[0]


def _compose(path: Path, overlays: Sequence[Overlay]) -> tuple[dict[str, Any], Sources]:
    if isinstance(overlays, str | os.PathLike | Mapping):
        overlays = (overlays,)      # one overlay, not a sequence of characters or keys
    try:
        data, sources = _resolve(path, (), top=True)
        for overlay in overlays:
            if isinstance(overlay, Mapping):
                over: dict[str, Any] = copy.deepcopy(dict(overlay))
                if "extends" in over:
                    raise ScenarioError(path, "extends", "is in an overlay table given "
                                        "directly; expected it in an overlay file")
                _merge(data, sources, over, {}, ())
            else:
                over_path = Path(overlay)
                over, over_sources = _resolve(over_path, (), top=False)
                _merge(data, sources, over, over_sources, ())
    except RecursionError:
        raise ScenarioError(path, None, _TOO_DEEP) from None
    return data, sources


_TOO_DEEP = "tables or arrays nested too deeply; expected a scenario of a few levels"


def _resolve(path: Path, chain: tuple[Path, ...], top: bool) -> tuple[dict[str, Any], Sources]:
    """``path``'s data over its bases; ``chain``: the files that led here, for cycles."""
    here = path.resolve()
    data = _load_toml(path)
    bases = _extends_paths(path, data.pop("extends", None))
    out: dict[str, Any] = {}
    sources: Sources = {}
    for key, base in bases:
        if base in chain or base == here:
            names = [_short(p, chain[0] if chain else here) for p in (*chain, here, base)]
            raise ScenarioError(path, key, f"extends form a cycle: {' -> '.join(names)}; "
                                "expected bases that do not extend their own extenders")
        if not base.exists():
            raise ScenarioError(path, key, f"no such file {str(base)!r}; expected a scenario "
                                "TOML file (relative paths start at this file's folder)")
        base_data, base_sources = _resolve(base, (*chain, here), top=False)
        _merge(out, sources, base_data, base_sources, ())
    _absolute_fmus(data, here.parent)
    _merge(out, sources, data, {} if top else _every_node(data, here), ())
    return out, sources


def _extends_paths(path: Path, value: Any) -> list[tuple[str, Path]]:
    """``extends`` as (key, absolute path) pairs; a value of the wrong kind is an error."""
    if value is None:
        return []
    items = [("extends", value)] if isinstance(value, str) else (
        [(f"extends[{i}]", v) for i, v in enumerate(value)] if isinstance(value, list) else None)
    if items is None:
        raise ScenarioError(path, "extends", f"got {_describe(value)}, expected the path of a "
                            "scenario file to start from, or an array of such paths")
    folder = path.resolve().parent
    out = []
    for key, text in items:
        if not isinstance(text, str) or not text.strip():
            raise ScenarioError(path, key, f"got {_describe(text)}, expected the path of a "
                                "scenario file (relative to this file's folder)")
        out.append((key, (folder / Path(text).expanduser()).resolve()))
    return out


def _absolute_fmus(data: dict[str, Any], folder: Path) -> None:
    """Make the relative ``fmu`` paths of ``data``'s components absolute, against ``folder``."""
    comps = data.get("components")
    if not isinstance(comps, dict):
        return
    for spec in comps.values():
        if isinstance(spec, dict) and isinstance(spec.get("fmu"), str) and spec["fmu"].strip():
            spec["fmu"] = str((folder / Path(spec["fmu"]).expanduser()).resolve())


def _every_node(data: dict[str, Any], source: Path, prefix: tuple[str, ...] = ()) -> Sources:
    """Every key path of ``data`` (tables and values) -> ``source``."""
    out: Sources = {}
    for key, value in data.items():
        p = (*prefix, key)
        out[p] = source
        if isinstance(value, dict):
            out.update(_every_node(value, source, p))
    return out


def _merge(base: dict[str, Any], base_sources: Sources, over: dict[str, Any],
           over_sources: Sources, prefix: tuple[str, ...]) -> None:
    """Merge ``over`` into ``base`` in place, key by key, and their sources likewise."""
    for key, value in over.items():
        p = (*prefix, key)
        old = base.get(key)
        if isinstance(old, dict) and isinstance(value, dict) and not _switches_kind(p, old, value):
            _merge(old, base_sources, value, over_sources, p)
            if base_sources.get(p) != over_sources.get(p):
                base_sources[p] = None
            continue
        n = len(p)
        for q in [q for q in base_sources if q[:n] == p]:
            del base_sources[q]
        base_sources.update((q, s) for q, s in over_sources.items() if q[:n] == p)
        base[key] = value


def _switches_kind(path: tuple[str, ...], old: dict[str, Any], new: dict[str, Any]) -> bool:
    """Whether a component table goes from ``type`` to ``fmu`` or back (then it replaces)."""
    return (len(path) == 2 and path[0] == "components"
            and (("fmu" in new and "type" in old) or ("type" in new and "fmu" in old)))


def _overwritten(sources: Sources, path: tuple[str, ...]) -> None:
    """Record that the key ``path`` was set outside the files: it and its tables are mixed."""
    n = len(path)
    for q in [q for q in sources if q[:n] == path]:
        del sources[q]
    for i in range(1, n):
        if path[:i] in sources:
            sources[path[:i]] = None


def _key_path(key: str | None) -> tuple[str, ...]:
    """``'components.plant.options."a b"'`` -> ``("components", "plant", "options", "a b")``;
    stops at an array index (arrays replace as a whole) or at what is not a key."""
    parts: list[str] = []
    pos = 0
    while key and pos < len(key):
        m = _KEY_PART.match(key, pos)
        if m is None:
            break
        part = m.group(1)
        if part.startswith('"'):
            try:
                part = tomllib.loads(f"k = {part}")["k"]
            except tomllib.TOMLDecodeError:
                break
        parts.append(part)
        if m.group(2) or not m.group(3):
            break
        pos = m.end()
    return tuple(parts)


def _origin(sources: Sources, default: Path, key: str | None) -> Path:
    """The file that wrote ``key`` (or its closest table) alone, else ``default``."""
    parts = _key_path(key)
    for i in range(len(parts), 0, -1):
        if parts[:i] in sources:
            return sources[parts[:i]] or default
    return default


def _short(path: Path, start: Path) -> str:
    """``path`` relative to ``start``'s folder, for a chain of files in a message."""
    try:
        return os.path.relpath(path, start.parent)
    except ValueError:  # pragma: no cover - another drive on Windows
        return str(path)


def load_scenario(path: str | Path) -> Master:
    """Read a scenario file and build its Master (not yet initialised).

    The parsed :class:`Scenario` is ``master.scenario``; the recorder of its
    ``[record]`` variables is ``master.recorder``.

    Raises
    ------
    ScenarioError
        For any mistake in the file, see :func:`read_scenario` and :meth:`Scenario.build`.
    """
    return read_scenario(path).build()


# ---------------------------------------------------------------------- parsing
def _load_toml(path: Path) -> dict[str, Any]:
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise ScenarioError(path, None, "no such file; expected a scenario TOML file") from None
    except IsADirectoryError:
        raise ScenarioError(path, None, "is a folder; expected a scenario TOML file") from None
    except OSError as exc:
        raise ScenarioError(path, None, f"cannot be read ({exc.strerror})") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        raise ScenarioError(path, f"line {line}", "is not UTF-8 text; expected a TOML file"
                            ) from None
    try:
        return tomllib.loads(text)
    except RecursionError:
        raise ScenarioError(path, None, _TOO_DEEP) from None
    except tomllib.TOMLDecodeError as exc:
        msg = str(exc)
        m = _TOML_AT.search(msg)
        if m:
            line, msg = m.group(1), msg[: m.start()] + f" (column {m.group(2)})"
        else:
            line = str(text.count("\n") + 1)
            msg = msg.replace("(at end of document)", "(at the end of the file)")
        raise ScenarioError(path, f"line {line}", f"TOML syntax error: {msg}") from None


class _Parser:
    """Checks the parsed TOML document, key by key; every failure is one ScenarioError."""

    def __init__(self, path: Path, sources: Sources | None = None) -> None:
        self.path = path
        self.folder = path.resolve().parent
        self.sources: Sources = sources or {}

    def fail(self, key: str | None, reason: str) -> NoReturn:
        raise ScenarioError(_origin(self.sources, self.path, key), key, reason)

    # -------------------------------------------------------------- typed values
    def table(self, value: Any, key: str, allowed: tuple[str, ...] | None,
              required: tuple[str, ...] = ()) -> dict[str, Any]:
        if not isinstance(value, dict):
            self.fail(key, f"got {_describe(value)}, expected a table")
        if allowed is not None:
            for k in value:
                if k not in allowed:
                    self.fail(_join(key, k), f"unknown key; expected one of: {', '.join(allowed)}")
        for k in required:
            if k not in value:
                self.fail(_join(key, k), "is missing; it is required")
        return value

    def number(self, value: Any, key: str, what: str = "a number") -> float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            self.fail(key, f"got {_describe(value)}, expected {what}")
        x = float(value)
        if not math.isfinite(x):
            self.fail(key, f"got {value!r}, expected a finite number")
        return x

    def integer(self, value: Any, key: str, minimum: int) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            self.fail(key, f"got {_describe(value)}, expected an integer >= {minimum}")
        if value < minimum:
            self.fail(key, f"got {value}, expected an integer >= {minimum}")
        return value

    def string(self, value: Any, key: str, what: str = "a non-empty string") -> str:
        if not isinstance(value, str) or not value.strip():
            self.fail(key, f"got {_describe(value)}, expected {what}")
        return value

    def strings(self, value: Any, key: str, plural: str, singular: str) -> tuple[str, ...]:
        if not isinstance(value, list) or not value:
            self.fail(key, f"got {_describe(value)}, expected a non-empty array of {plural}")
        return tuple(self.string(v, f"{key}[{i}]", singular) for i, v in enumerate(value))

    def numbers_by_name(self, value: Any, key: str) -> dict[str, float]:
        """A table of name -> number; dotted TOML keys are flattened back to dotted names."""
        self.table(value, key, None)
        out: dict[str, float] = {}

        def walk(table: dict[str, Any], prefix: str) -> None:
            for k, v in table.items():
                name = f"{prefix}{k}"
                if isinstance(v, dict):
                    walk(v, f"{name}.")
                else:
                    if name in out:
                        self.fail(f"{key}.{_quote(name)}", "is given twice")
                    out[name] = self.number(v, f"{key}.{_quote(name)}")

        walk(value, "")
        return out

    def plain_table(self, value: Any, key: str, sub_tables: tuple[str, ...] = ()
                    ) -> dict[str, Any]:
        """A table of name -> number, string, boolean or array of those; the keys in
        ``sub_tables`` may instead hold one level of such a table."""
        self.table(value, key, None)
        for k, v in value.items():
            if k in sub_tables and isinstance(v, dict):
                self.plain_table(v, _join(key, k))
                continue
            items = v if isinstance(v, list) else [v]
            for item in items:
                if not isinstance(item, bool | int | float | str):
                    self.fail(_join(key, k), f"got {_describe(v)}, expected a number, string, "
                              "boolean or an array of them")
                if isinstance(item, float) and not math.isfinite(item):
                    self.fail(_join(key, k), f"got {v!r}, expected finite numbers")
        return dict(value)

    # -------------------------------------------------------------- sections
    def scenario(self, data: dict[str, Any]) -> Scenario:
        self.table(data, "(top level)", TOP_KEYS, ("simulation",))
        sim = self.table(data["simulation"], "simulation", SIMULATION_KEYS,
                         ("step_size", "stop_time"))
        step = self.number(sim["step_size"], "simulation.step_size", "a number > 0 (s)")
        if step <= 0.0:
            self.fail("simulation.step_size", f"got {sim['step_size']!r}, expected a number > 0 "
                      "(s)")
        start = self.number(sim.get("start_time", 0.0), "simulation.start_time",
                            "a number (s)")
        stop = _check_stop_time(self.fail, sim["stop_time"], start, step, "simulation.stop_time")
        algorithm = sim.get("algorithm", "gauss-seidel")
        if algorithm not in ALGORITHMS:
            self.fail("simulation.algorithm", f"got {algorithm!r}, expected one of: "
                      + ", ".join(f'"{a}"' for a in ALGORITHMS))
        description = data.get("description", "")
        if not isinstance(description, str):
            self.fail("description", f"got {_describe(description)}, expected a string")

        self.table(data, "(top level)", TOP_KEYS, ("components",))
        comps = self.table(data["components"], "components", None)
        if not comps:
            self.fail("components", "is empty; expected at least one [components.<name>] table")
        components = {name: self.component(name, spec) for name, spec in comps.items()}
        names = tuple(components)

        connect = self.connect_blocks(data.get("connect", []), names)
        connections = self.connection_pairs(data.get("connections", []), names)
        inputs = self.numbers_by_name(data.get("inputs", {}), "inputs")
        for full in inputs:
            self.full_name(full, f"inputs.{_quote(full)}", names)

        record_table = self.table(data.get("record", {}), "record", RECORD_KEYS)
        record = None
        if "variables" in record_table:
            record = self.patterns(record_table["variables"], "record.variables", names)
        decimation = self.integer(record_table.get("decimation", 1), "record.decimation", 1)
        plots = self.plot_specs(data.get("plots", []), names)
        task = self.plain_table(data.get("task", {}), "task",
                                sub_tables=("randomize_parameters",))
        return Scenario(self.path.resolve(), step, stop, start, algorithm, description,
                        components, connect, connections, inputs, record, decimation, plots,
                        task, self.sources)

    def component(self, name: str, spec: Any) -> ComponentSpec:
        key = f"components.{_quote(name)}"
        if not _NAME.match(name):
            self.fail(key, f"component name {name!r} is not allowed; expected letters, digits "
                      "and underscores, without dots, not starting with a digit")
        self.table(spec, key, COMPONENT_KEYS)
        if ("type" in spec) == ("fmu" in spec):
            self.fail(key, "expected exactly one of 'type' (\"module:Class\") and 'fmu' "
                      "(an FMU file), got " + ("both" if "type" in spec else "neither"))
        type_path: str | None = None
        fmu: Path | None = None
        if "type" in spec:
            type_path = self.string(spec["type"], f"{key}.type", 'a "module:Class" string')
            _import_class(self.fail, type_path, f"{key}.type")
        else:
            text = self.string(spec["fmu"], f"{key}.fmu", "the path of an FMU file")
            fmu = (self.folder / Path(text).expanduser()).resolve()
            if not fmu.is_file():
                self.fail(f"{key}.fmu", f"no such file {str(fmu)!r}; expected an FMU file "
                          "(relative paths start at the scenario's folder)")
        rate = self.integer(spec.get("rate", 1), f"{key}.rate", 1)
        options = self.table(spec.get("options", {}), f"{key}.options", None)
        for opt in options:
            if not opt.isidentifier():
                self.fail(f"{key}.options.{_quote(opt)}", "is not a keyword argument name; "
                          "expected a Python identifier")
        parameters = self.numbers_by_name(spec.get("parameters", {}), f"{key}.parameters")
        return ComponentSpec(name, type_path, fmu, rate, dict(options), parameters)

    def full_name(self, full: str, key: str, names: tuple[str, ...]) -> None:
        comp, dot, var = full.partition(".")
        if not dot or not comp or not var:
            self.fail(key, f"got {full!r}, expected a variable name 'component.variable'")
        if comp not in names:
            self.fail(key, f"{full!r} names no component {comp!r}; expected one of: "
                      f"{', '.join(names)}")

    def patterns(self, value: Any, key: str, names: tuple[str, ...]) -> tuple[str, ...]:
        patterns = self.strings(value, key, "variable names or globs",
                                "a variable name or glob")
        for i, p in enumerate(patterns):
            if not any(ch in p for ch in _GLOB_CHARS):
                self.full_name(p, f"{key}[{i}]", names)
        return patterns

    def connect_blocks(self, value: Any, names: tuple[str, ...]) -> tuple[tuple[str, str], ...]:
        if not isinstance(value, list):
            self.fail("connect", f"got {_describe(value)}, expected an array of tables "
                      "([[connect]] with 'from' and 'to')")
        out = []
        for i, block in enumerate(value):
            key = f"connect[{i}]"
            self.table(block, key, CONNECT_KEYS, CONNECT_KEYS)
            ends = []
            for end in CONNECT_KEYS:
                comp = self.string(block[end], f"{key}.{end}", "a component name")
                if comp not in names:
                    self.fail(f"{key}.{end}", f"no component {comp!r}; expected one of: "
                              f"{', '.join(names)}")
                ends.append(comp)
            if ends[0] == ends[1]:
                self.fail(key, f"connects {ends[0]!r} to itself; expected two components")
            out.append((ends[0], ends[1]))
        return tuple(out)

    def connection_pairs(self, value: Any, names: tuple[str, ...]
                         ) -> tuple[tuple[str, str], ...]:
        what = 'an array of ["source.output", "target.input"] pairs'
        if not isinstance(value, list):
            self.fail("connections", f"got {_describe(value)}, expected {what} (top-level "
                      "keys go before the first [table])")
        out = []
        for i, pair in enumerate(value):
            key = f"connections[{i}]"
            if not isinstance(pair, list) or len(pair) != 2:
                self.fail(key, f"got {_describe(pair)}, expected a pair "
                          '["source.output", "target.input"]')
            for j, full in enumerate(pair):
                self.string(full, f"{key}[{j}]", "a variable name 'component.variable'")
                self.full_name(full, f"{key}[{j}]", names)
            out.append((pair[0], pair[1]))
        return tuple(out)

    def plot_specs(self, value: Any, names: tuple[str, ...]) -> tuple[PlotSpec, ...]:
        if not isinstance(value, list):
            self.fail("plots", f"got {_describe(value)}, expected an array of tables "
                      "([[plots]] with 'title' and 'variables')")
        out = []
        for i, plot in enumerate(value):
            key = f"plots[{i}]"
            self.table(plot, key, PLOT_KEYS, PLOT_KEYS)
            title = self.string(plot["title"], f"{key}.title", "a non-empty title")
            out.append(PlotSpec(title, self.patterns(plot["variables"], f"{key}.variables",
                                                     names)))
        return tuple(out)


# ---------------------------------------------------------------------- helpers
def _check_stop_time(fail, value: Any, start: float, step: float, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        fail(key, f"got {_describe(value)}, expected a finite number of seconds")
    stop = float(value)
    if stop <= start:
        fail(key, f"got {value!r} s, expected a time after start_time = {start!r} s")
    n = (stop - start) / step
    if abs(n - round(n)) > 1e-6:
        fail(key, f"{stop!r} s is not start_time + k * step_size (k = {n:.6g}); expected a "
             f"whole number of {step!r} s steps")
    return stop


def _import_class(fail, path: str | None, key: str) -> type:
    m = _IMPORT_PATH.match(path or "")
    if m is None:
        fail(key, f'got {path!r}, expected an import path "module:Class" '
             '(e.g. "plant.servo:JointServo")')
    module_name, attr = m.groups()
    try:
        module = importlib.import_module(module_name)
    except Exception as exc:  # noqa: BLE001 - any import failure is reported, one line
        fail(key, f"cannot import module {module_name!r} ({type(exc).__name__}: {exc}); "
             "expected an importable module")
    obj: Any = module
    for part in attr.split("."):
        if not hasattr(obj, part):
            fail(key, f"module {module_name!r} has no {attr!r}; expected a cosim.Component "
                 "subclass defined there")
        obj = getattr(obj, part)
    if not (isinstance(obj, type) and issubclass(obj, Component)):
        fail(key, f"{path} is {_describe(obj)}, expected a subclass of cosim.Component")
    return obj


def _takes_keyword(factory: Any, name: str) -> bool:
    """Whether ``factory(...)`` has a keyword argument ``name``: a named one, or one its
    ``**kwargs`` declares in the class attribute ``keyword_options`` (a set of names)."""
    try:
        params = inspect.signature(factory).parameters
    except (TypeError, ValueError):  # pragma: no cover - builtins without signatures
        return False
    p = params.get(name)
    if p is not None:
        return p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)
    return (any(q.kind is q.VAR_KEYWORD for q in params.values())
            and name in getattr(factory, "keyword_options", ()))


def parse_setting(text: str) -> tuple[str, Any]:
    """``"plant.rolling_toes=true"`` -> ``("plant.rolling_toes", True)``.

    The value is read as a TOML value (``true``, ``20``, ``1e-3``, ``"flat"``, ``[10, -10]``),
    and taken as a bare string when it is none (``terrain=flat``).

    Raises
    ------
    ConfigurationError
        When there is no ``=``, or no ``COMPONENT.NAME`` before it.
    """
    name, eq, raw = text.partition("=")
    name, raw = name.strip(), raw.strip()
    comp, dot, var = name.partition(".")
    if not eq or not comp or not dot or not var or not raw:
        raise ConfigurationError(f"--set {text!r}: expected COMPONENT.NAME=VALUE, "
                                 "e.g. plant.rolling_toes=true or controller.pid.d=20")
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    items = value if isinstance(value, list) else [value]
    if not all(isinstance(v, bool | int | float | str) for v in items):
        value = raw     # a TOML date, time or table: taken as written
    return name, value


def _signature(factory: Any) -> str:
    """``Class(a=1.0, b, **kw)``: the constructor's arguments, for messages."""
    name = getattr(factory, "__qualname__", repr(factory))
    try:
        params = inspect.signature(factory).parameters.values()
    except (TypeError, ValueError):  # pragma: no cover - builtins without signatures
        return name
    shown = []
    for p in params:
        if p.kind is p.VAR_POSITIONAL:
            shown.append(f"*{p.name}")
        elif p.kind is p.VAR_KEYWORD:
            shown.append(f"**{p.name}")
        else:
            shown.append(p.name if p.default is p.empty else f"{p.name}={p.default!r}")
    return f"{name}({', '.join(shown)})"


def _source_key(spec: ComponentSpec) -> str:
    return "fmu" if spec.fmu is not None else "type"


def _key_of(message: str, pairs: list[tuple[tuple[str, str], str]]) -> str:
    """The key of the first connection a Master error message names (else 'connections')."""
    for (src, dst), key in pairs:
        if f"{src} -> {dst}" in message:
            return key
    for (src, dst), key in pairs:
        if src in message or dst in message:
            return key
    return "connections"


def _quote(key: str) -> str:
    """A key as TOML writes it in a dotted path: bare when it can be, else quoted."""
    return toml_key(key)


def _join(prefix: str, key: str) -> str:
    return _quote(key) if prefix == "(top level)" else f"{prefix}.{_quote(key)}"


def _describe(value: Any) -> str:
    """A short description of a TOML value, for messages."""
    kinds = {bool: "a boolean", int: "an integer", float: "a number", str: "a string",
             list: "an array", dict: "a table"}
    for t, word in kinds.items():
        if type(value) is t:
            text = repr(value)
            return f"{word} {text}" if len(text) <= 40 else word
    if isinstance(value, type):
        return f"the class {value.__qualname__}"
    return f"a {type(value).__name__}"


def _preview(names: list[str], n: int = 8) -> str:
    return ", ".join(names[:n]) + (", ..." if len(names) > n else "") if names else "(none)"


def _article(word: str) -> str:
    """``"an input"``, ``"a parameter"``."""
    return f"{'an' if word[:1].lower() in 'aeiou' else 'a'} {word}"


def _one_line(text: str) -> str:
    return " ".join(str(text).split())
