"""The resolved form of a scenario: plain TOML-ready data that builds the same system.

Result folders keep it as ``scenario.toml`` (written with :mod:`tomli_w`); reading it
back needs none of the files the scenario was composed from.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

from ..errors import CosimError
from ..variables import Causality

if TYPE_CHECKING:  # pragma: no cover
    from ..master import Master
    from .model import Scenario


def resolved(scenario: Scenario, master: Master | None = None) -> dict[str, Any]:
    """:meth:`Scenario.resolved`: absolute paths and every default filled in; with the
    ``master`` built from it, connections, record and plot variables expanded and every
    parameter value listed."""
    comps = _components(scenario, master)
    out: dict[str, Any] = {}
    if scenario.description:
        out["description"] = scenario.description
    sim = {"step_size": scenario.step_size, "stop_time": scenario.stop_time,
           "start_time": scenario.start_time, "algorithm": scenario.algorithm}
    if master is None:
        out["connections"] = [list(p) for p in scenario.connections]
        if scenario.connect:
            out["connect"] = [{"from": a, "to": b} for a, b in scenario.connect]
        record = list(scenario.record) if scenario.record is not None else None
        plots = [{"title": p.title, "variables": list(p.variables)} for p in scenario.plots]
    else:
        out["connections"] = [list(p) for p, _ in
                              scenario.resolve_connections(master.components)]
        record = scenario.recorded_variables(master.components)
        plots = [{"title": p.title, "variables": v}
                 for p, v in scenario.plot_variables(master.components)]
    out["simulation"] = sim
    out["components"] = comps
    out["inputs"] = dict(scenario.inputs)
    out["record"] = {"decimation": scenario.decimation}
    if record is not None:
        out["record"]["variables"] = record
    if plots:
        out["plots"] = plots
    if scenario.task:
        out["task"] = dict(scenario.task)
    if scenario.train:
        out["train"] = dict(scenario.train)
    return out


def _components(scenario: Scenario, master: Master | None) -> dict[str, Any]:
    """The ``[components.<name>]`` tables, with every finite Real parameter of ``master``
    (of an FMU that failed fatally, which can no longer be read: the file's own)."""
    comps: dict[str, Any] = {}
    for spec in scenario.components.values():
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
                    try:
                        value = comp.get(v.name)
                    except CosimError:   # a failed FMU (fatal) reads nothing: the file's own
                        break
                    if math.isfinite(value):
                        params[v.name] = value
        entry["parameters"] = params
        comps[spec.name] = entry
    return comps
