"""Parsing: composed TOML data -> a checked :class:`~cosim.scenario.Scenario`.

:class:`Parser` checks the structure, types and values key by key and imports the
component classes; every failure is one :class:`~cosim.scenario.ScenarioError` naming
the file that wrote the key. :func:`read_scenario` composes a file and parses it.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

from .classes import import_class
from .compose import TOO_DEEP, Overlay, compose
from .model import (
    ALGORITHMS,
    COMPONENT_KEYS,
    CONNECT_KEYS,
    GLOB_CHARS,
    PLOT_KEYS,
    RECORD_KEYS,
    SIMULATION_KEYS,
    TOP_KEYS,
    ComponentSpec,
    PlotSpec,
    Scenario,
    ScenarioError,
    check_stop_time,
)
from .sources import Sources, origin
from .text import describe, join, toml_key

_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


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
    data, sources = compose(path, overlays)
    try:
        return Parser(path, sources).scenario(data)
    except RecursionError:
        raise ScenarioError(path, None, TOO_DEEP) from None


class Parser:
    """Checks the parsed TOML document, key by key; every failure is one ScenarioError."""

    def __init__(self, path: Path, sources: Sources | None = None) -> None:
        self.path = path
        self.folder = path.resolve().parent
        self.sources: Sources = sources or {}

    def fail(self, key: str | None, reason: str) -> NoReturn:
        raise ScenarioError(origin(self.sources, self.path, key), key, reason)

    # -------------------------------------------------------------- typed values
    def table(self, value: Any, key: str, allowed: tuple[str, ...] | None,
              required: tuple[str, ...] = ()) -> dict[str, Any]:
        if not isinstance(value, dict):
            self.fail(key, f"got {describe(value)}, expected a table")
        if allowed is not None:
            for k in value:
                if k not in allowed:
                    self.fail(join(key, k), f"unknown key; expected one of: {', '.join(allowed)}")
        for k in required:
            if k not in value:
                self.fail(join(key, k), "is missing; it is required")
        return value

    def number(self, value: Any, key: str, what: str = "a number") -> float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            self.fail(key, f"got {describe(value)}, expected {what}")
        x = float(value)
        if not math.isfinite(x):
            self.fail(key, f"got {value!r}, expected a finite number")
        return x

    def integer(self, value: Any, key: str, minimum: int) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            self.fail(key, f"got {describe(value)}, expected an integer >= {minimum}")
        if value < minimum:
            self.fail(key, f"got {value}, expected an integer >= {minimum}")
        return value

    def string(self, value: Any, key: str, what: str = "a non-empty string") -> str:
        if not isinstance(value, str) or not value.strip():
            self.fail(key, f"got {describe(value)}, expected {what}")
        return value

    def strings(self, value: Any, key: str, plural: str, singular: str) -> tuple[str, ...]:
        if not isinstance(value, list) or not value:
            self.fail(key, f"got {describe(value)}, expected a non-empty array of {plural}")
        return tuple(self.string(v, f"{key}[{i}]", singular) for i, v in enumerate(value))

    def numbers_by_name(self, value: Any, key: str) -> dict[str, float | int | bool]:
        """A table of name -> number or boolean; dotted TOML keys are flattened back to
        dotted names. TOML integers stay int and booleans bool (for Integer and Boolean
        variables), other numbers become float."""
        self.table(value, key, None)
        out: dict[str, float | int | bool] = {}

        def walk(table: dict[str, Any], prefix: str) -> None:
            for k, v in table.items():
                name = f"{prefix}{k}"
                if isinstance(v, dict):
                    walk(v, f"{name}.")
                else:
                    if name in out:
                        self.fail(f"{key}.{toml_key(name)}", "is given twice")
                    where = f"{key}.{toml_key(name)}"
                    out[name] = v if isinstance(v, bool | int) else self.number(
                        v, where, "a number or a boolean")

        walk(value, "")
        return out

    def plain_table(self, value: Any, key: str, sub_tables: tuple[str, ...] = (),
                    depth: int = 0) -> dict[str, Any]:
        """A table of name -> number, string, boolean or array of those; the keys in
        ``sub_tables`` may instead hold one level of such a table, and with ``depth`` > 0
        any key may hold such a table, nested ``depth`` levels deep."""
        self.table(value, key, None)
        for k, v in value.items():
            if isinstance(v, dict) and (k in sub_tables or depth > 0):
                self.plain_table(v, join(key, k), depth=max(depth - 1, 0))
                continue
            items = v if isinstance(v, list) else [v]
            for item in items:
                if not isinstance(item, bool | int | float | str):
                    self.fail(join(key, k), f"got {describe(v)}, expected a number, string, "
                              "boolean or an array of them")
                if isinstance(item, float) and not math.isfinite(item):
                    self.fail(join(key, k), f"got {v!r}, expected finite numbers")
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
        stop = check_stop_time(self.fail, sim["stop_time"], start, step, "simulation.stop_time")
        algorithm = sim.get("algorithm", "gauss-seidel")
        if algorithm not in ALGORITHMS:
            self.fail("simulation.algorithm", f"got {algorithm!r}, expected one of: "
                      + ", ".join(f'"{a}"' for a in ALGORITHMS))
        description = data.get("description", "")
        if not isinstance(description, str):
            self.fail("description", f"got {describe(description)}, expected a string")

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
            self.full_name(full, f"inputs.{toml_key(full)}", names)

        record_table = self.table(data.get("record", {}), "record", RECORD_KEYS)
        record = None
        if "variables" in record_table:
            record = self.patterns(record_table["variables"], "record.variables", names)
        decimation = self.integer(record_table.get("decimation", 1), "record.decimation", 1)
        plots = self.plot_specs(data.get("plots", []), names)
        task = self.plain_table(data.get("task", {}), "task",
                                sub_tables=("randomize_parameters",))
        train = self.plain_table(data.get("train", {}), "train", depth=3)
        return Scenario(self.path.resolve(), step, stop, start, algorithm, description,
                        components, connect, connections, inputs, record, decimation, plots,
                        task, train, self.sources)

    def component(self, name: str, spec: Any) -> ComponentSpec:
        key = f"components.{toml_key(name)}"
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
            import_class(self.fail, type_path, f"{key}.type")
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
                self.fail(f"{key}.options.{toml_key(opt)}", "is not a keyword argument name; "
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
            if not any(ch in p for ch in GLOB_CHARS):
                self.full_name(p, f"{key}[{i}]", names)
        return patterns

    def connect_blocks(self, value: Any, names: tuple[str, ...]) -> tuple[tuple[str, str], ...]:
        if not isinstance(value, list):
            self.fail("connect", f"got {describe(value)}, expected an array of tables "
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
            self.fail("connections", f"got {describe(value)}, expected {what} (top-level "
                      "keys go before the first [table])")
        out = []
        for i, pair in enumerate(value):
            key = f"connections[{i}]"
            if not isinstance(pair, list) or len(pair) != 2:
                self.fail(key, f"got {describe(pair)}, expected a pair "
                          '["source.output", "target.input"]')
            for j, full in enumerate(pair):
                self.string(full, f"{key}[{j}]", "a variable name 'component.variable'")
                self.full_name(full, f"{key}[{j}]", names)
            out.append((pair[0], pair[1]))
        return tuple(out)

    def plot_specs(self, value: Any, names: tuple[str, ...]) -> tuple[PlotSpec, ...]:
        if not isinstance(value, list):
            self.fail("plots", f"got {describe(value)}, expected an array of tables "
                      "([[plots]] with 'title' and 'variables')")
        out = []
        for i, plot in enumerate(value):
            key = f"plots[{i}]"
            self.table(plot, key, PLOT_KEYS, PLOT_KEYS)
            title = self.string(plot["title"], f"{key}.title", "a non-empty title")
            out.append(PlotSpec(title, self.patterns(plot["variables"], f"{key}.variables",
                                                     names)))
        return tuple(out)
