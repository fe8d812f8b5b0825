"""Building: a :class:`~cosim.scenario.Scenario` -> a :class:`~cosim.Master`.

Constructs the components, sets their parameters, checks every connection, input and
recorded name against their model descriptions, and only then builds the Master and
its recorder. Every mistake raises the scenario's :class:`~cosim.scenario.ScenarioError`.
"""

from __future__ import annotations

import fnmatch
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..component import Component
from ..errors import ConfigurationError
from ..variables import Causality, Variable
from .classes import check_options, factory_of, signature, source_key
from .model import GLOB_CHARS, ComponentSpec, PlotSpec, Scenario
from .text import article, preview, toml_key

if TYPE_CHECKING:  # pragma: no cover
    from ..master import Master


def load_scenario(path: str | Path) -> Master:
    """Read a scenario file and build its Master (not yet initialised).

    The parsed :class:`Scenario` is ``master.scenario``; the recorder of its
    ``[record]`` variables is ``master.recorder``.

    Raises
    ------
    ScenarioError
        For any mistake in the file, see :func:`read_scenario` and :meth:`Scenario.build`.
    """
    from .parser import read_scenario

    return read_scenario(path).build()


def build(scenario: Scenario, record: bool = True) -> Master:
    """:meth:`Scenario.build`: the components, every name checked, then the Master."""
    from ..master import Master

    built: dict[str, Component] = {}
    try:
        for spec in scenario.components.values():
            built[spec.name] = construct(scenario, spec)
        for spec in scenario.components.values():
            set_parameters(scenario, spec, built[spec.name])
        pairs = resolve_connections(scenario, built)
        connected = {dst for (_, dst), _ in pairs}
        _check_inputs(scenario, built, connected)
        names = recorded_variables(scenario, built)
        try:
            master = Master(built, [p for p, _ in pairs], scenario.step_size, scenario.algorithm,
                            {s.name: s.rate for s in scenario.components.values()})
        except ConfigurationError as exc:
            scenario._fail(_key_of(str(exc), pairs), str(exc))
        set_inputs(scenario, master)
        master.recorder = master.add_recorder(names, scenario.decimation) if record else None
        master.scenario = scenario
    except BaseException:
        for comp in built.values():
            try:
                comp.terminate()
            except Exception:  # noqa: BLE001 - already failing; free what we can
                pass
        raise
    return master


def apply_settings(scenario: Scenario, master: Master) -> None:
    """:meth:`Scenario.apply_settings`: the parameters and ``[inputs]`` set again."""
    for spec in scenario.components.values():
        set_parameters(scenario, spec, master.components[spec.name])
    set_inputs(scenario, master)


def set_inputs(scenario: Scenario, master: Master) -> None:
    """Set the scenario's ``[inputs]`` on ``master``."""
    for full, value in scenario.inputs.items():
        key = f"inputs.{toml_key(full)}"
        value = typed_value(scenario, master.variable(full), value, key)
        try:
            master.set(full, value)
        except ConfigurationError as exc:
            scenario._fail(key, str(exc))


def typed_value(scenario: Scenario, var: Variable, value: float | int | bool, key: str
                ) -> float | int | bool:
    """``value`` as the type of ``var``: a TOML boolean for a Boolean variable, a TOML
    integer for an Integer one, any number (made float) for a Real one."""
    if var.type == "Boolean":
        if not isinstance(value, bool):
            scenario._fail(key, f"{var.name} is Boolean; got {value!r}, expected true or "
                           "false")
        return value
    if isinstance(value, bool):
        scenario._fail(key, f"{var.name} is {var.type}; got a boolean {value!r}, expected "
                       "a number")
    if var.type == "Integer":
        if not isinstance(value, int):
            scenario._fail(key, f"{var.name} is Integer; got {value!r}, expected a TOML "
                           "integer")
        return value
    return float(value) if var.type == "Real" else value


def construct(scenario: Scenario, spec: ComponentSpec) -> Component:
    """The component of ``spec``, made with its options (checked first)."""
    key = f"components.{spec.name}"
    factory = factory_of(scenario._fail, spec, f"{key}.type")
    if spec.fmu is not None:
        args: tuple[Any, ...] = (str(spec.fmu),)
        what = f"FMU {spec.fmu}"
    else:
        args = ()
        what = spec.type
    check_options(scenario, spec, factory, what)
    try:
        comp = factory(*args, **spec.options)
    except TypeError as exc:
        scenario._fail(f"{key}.options", f"{what} rejected the options ({exc}); expected the "
                       f"keyword arguments of {signature(factory)}")
    except Exception as exc:  # noqa: BLE001 - any constructor error is a config error here
        scenario._fail(f"{key}.options" if spec.options else f"{key}.{source_key(spec)}",
                       f"constructing {what} failed: {type(exc).__name__}: {exc}")
    if not isinstance(comp, Component):
        scenario._fail(f"{key}.{source_key(spec)}",
                       f"{what} made a {type(comp).__name__}, expected a cosim.Component")
    return comp


def set_parameters(scenario: Scenario, spec: ComponentSpec, comp: Component) -> None:
    """Set the parameters of ``spec`` on ``comp``, each checked to be a parameter."""
    md = comp.model_description
    for var, value in spec.parameters.items():
        key = f"components.{spec.name}.parameters.{toml_key(var)}"
        if not md.has(var):
            scenario._fail(key, f"{spec.name} has no variable {var!r}; expected one of its "
                           f"parameters: {preview(md.names(Causality.PARAMETER))}")
        causality = md.variable(var).causality
        if var in getattr(comp, "structural_parameters", {}):
            try:
                comp.set(var, value)        # always refused, with the reason
            except ConfigurationError as exc:
                scenario._fail(key, str(exc))
        if causality is not Causality.PARAMETER:
            hint = " (set inputs under [inputs])" if causality is Causality.INPUT else ""
            scenario._fail(key, f"{spec.name}.{var} is {article(causality.value)}, expected a "
                           f"parameter{hint}")
        value = typed_value(scenario, md.variable(var), value, key)
        try:
            comp.set(var, value)
        except ConfigurationError as exc:
            scenario._fail(key, str(exc))


def resolve_connections(scenario: Scenario, components: Mapping[str, Component]
                        ) -> list[tuple[tuple[str, str], str]]:
    """:meth:`Scenario.resolve_connections`: every connection with its key."""
    from ..master import matching_connections

    out: list[tuple[tuple[str, str], str]] = []
    driven: dict[str, str] = {}

    def add(pair: tuple[str, str], key: str) -> None:
        if pair[1] in driven:
            scenario._fail(key, f"input {pair[1]} is already connected by {driven[pair[1]]}; "
                           "expected each input to be driven by one output")
        driven[pair[1]] = key
        out.append((pair, key))

    for i, (src, dst) in enumerate(scenario.connect):
        try:
            found = matching_connections(components, src, dst)
        except ConfigurationError as exc:
            scenario._fail(f"connect[{i}]", f"{exc}; expected at least one output of {src!r} "
                           f"named like an input of {dst!r}")
        for pair in found:
            add(pair, f"connect[{i}]")
    for i, (src, dst) in enumerate(scenario.connections):
        key = f"connections[{i}]"
        src_var = _variable(scenario, components, src, f"{key}[0]")
        dst_var = _variable(scenario, components, dst, f"{key}[1]")
        if src_var.causality is not Causality.OUTPUT:
            scenario._fail(f"{key}[0]", f"{src} is {article(src_var.causality.value)}, "
                           "expected an output")
        if dst_var.causality is not Causality.INPUT:
            scenario._fail(f"{key}[1]", f"{dst} is {article(dst_var.causality.value)}, "
                           "expected an input")
        add((src, dst), key)
    return out


def _variable(scenario: Scenario, components: Mapping[str, Component], full: str,
              key: str) -> Variable:
    comp, _, var = full.partition(".")
    md = components[comp].model_description
    if not md.has(var):
        scenario._fail(key, f"component {comp!r} has no variable {var!r}; expected one of "
                       f"{preview(md.names())}")
    return md.variable(var)


def _check_inputs(scenario: Scenario, components: Mapping[str, Component],
                  connected: set[str]) -> None:
    for full in scenario.inputs:
        key = f"inputs.{toml_key(full)}"
        var = _variable(scenario, components, full, key)
        if var.causality not in (Causality.INPUT, Causality.PARAMETER):
            scenario._fail(key, f"{full} is {article(var.causality.value)}, expected a free "
                           "input or a parameter")
        if full in connected:
            scenario._fail(key, f"{full} is driven by a connection, expected a free input")


def resolve_patterns(scenario: Scenario, patterns: tuple[str, ...],
                     components: Mapping[str, Component], key: str) -> list[str]:
    """:meth:`Scenario.resolve_patterns`: the Real, Integer and Boolean variables
    matching names or globs."""
    every = [f"{c}.{v.name}" for c, comp in components.items()
             for v in comp.model_description.variables
             if v.type in ("Real", "Integer", "Boolean")]
    names: list[str] = []
    for i, pattern in enumerate(patterns):
        if any(ch in pattern for ch in GLOB_CHARS):
            found = [n for n in every if fnmatch.fnmatchcase(n, pattern)]
            if not found:
                scenario._fail(f"{key}[{i}]", f"pattern {pattern!r} matches no variable; "
                               "expected a glob matching at least one Real, Integer or Boolean "
                               "'component.variable'")
        else:
            var = _variable(scenario, components, pattern, f"{key}[{i}]")
            if var.type not in ("Real", "Integer", "Boolean"):
                scenario._fail(f"{key}[{i}]", f"{pattern} is {article(var.type)}; expected a "
                               "Real, Integer or Boolean variable (only those are recorded)")
            found = [pattern]
        names.extend(n for n in found if n not in names)
    return names


def recorded_variables(scenario: Scenario, components: Mapping[str, Component]) -> list[str]:
    """:meth:`Scenario.recorded_variables`: the recorded, then the plotted variables."""
    if scenario.record is None:
        names = [f"{c}.{v.name}" for c, comp in components.items()
                 for v in comp.model_description.variables
                 if v.causality is Causality.OUTPUT and v.type == "Real"]
    else:
        names = resolve_patterns(scenario, scenario.record, components, "record.variables")
    for _plot, variables in plot_variables(scenario, components):
        names.extend(n for n in variables if n not in names)
    return names


def plot_variables(scenario: Scenario, components: Mapping[str, Component]
                   ) -> list[tuple[PlotSpec, list[str]]]:
    """:meth:`Scenario.plot_variables`: each plot with its variables' full names."""
    return [(p, resolve_patterns(scenario, p.variables, components, f"plots[{i}].variables"))
            for i, p in enumerate(scenario.plots)]


def _key_of(message: str, pairs: list[tuple[tuple[str, str], str]]) -> str:
    """The key of the first connection a Master error message names (else 'connections')."""
    for (src, dst), key in pairs:
        if f"{src} -> {dst}" in message:
            return key
    for (src, dst), key in pairs:
        if src in message or dst in message:
            return key
    return "connections"
