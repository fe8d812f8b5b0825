"""``laelaps info SCENARIO|FMU``: what a scenario or an FMU holds, before anything runs.

For a scenario: its components (type, rate, options), every variable of each (causality,
variability, type, unit, start, description) and the resolved connections; for an FMU:
its model description as :class:`cosim.FmuComponent` reads it. The first thing someone
swapping a plant needs: which names, units and causalities the other side must match.
``--json`` writes the same as one JSON document; ``--causality`` and ``--match`` filter
the variables.
"""

from __future__ import annotations

import fnmatch
import json
from pathlib import Path
from typing import Any

from cosim.variables import Causality, ModelDescription


def describe_variables(md: ModelDescription, causalities: set[str] | None = None,
                       pattern: str | None = None) -> list[dict[str, Any]]:
    """The variables of a model description as plain rows, filtered.

    Parameters
    ----------
    md : ModelDescription
        The component's variables.
    causalities : set of str, optional
        Keep only these causalities (``input``, ``output``, ``parameter``, ``local``).
    pattern : str, optional
        Keep only names matching this shell pattern (``LF.*``).
    """
    rows = []
    for v in md.variables:
        if causalities and v.causality.value not in causalities:
            continue
        if pattern and not fnmatch.fnmatchcase(v.name, pattern):
            continue
        rows.append({"name": v.name, "causality": v.causality.value,
                     "variability": v.variability.value, "type": v.type, "unit": v.unit,
                     "start": v.start, "value_reference": v.value_reference,
                     "description": v.description})
    return rows


def describe_fmu(path: Path, causalities: set[str] | None = None,
                 pattern: str | None = None) -> dict[str, Any]:
    """An FMU's model description, as :func:`describe_scenario` gives a component's."""
    from cosim import FmuComponent

    md = FmuComponent(str(path)).model_description
    return {"fmu": str(path.resolve()), "model_name": md.model_name,
            "description": md.description,
            "variables": describe_variables(md, causalities, pattern)}


def describe_scenario(path: Path, overlays: tuple[Any, ...] = (),
                      settings: dict[str, Any] | None = None,
                      causalities: set[str] | None = None,
                      pattern: str | None = None) -> dict[str, Any]:
    """A scenario's components, their variables and its connections (built, not run)."""
    from cosim.scenario import read_scenario

    scenario = read_scenario(path, overlays).with_settings(settings or {})
    master = scenario.build(record=False)
    resolved = scenario.resolved(master)
    components = {}
    for name, comp in master.components.items():
        spec = resolved["components"].get(name, {})
        components[name] = {
            "type": spec.get("type") or spec.get("fmu"), "rate": master.rates[name],
            "options": spec.get("options", {}),
            "model_name": comp.model_description.model_name,
            "variables": describe_variables(comp.model_description, causalities, pattern)}
    return {"scenario": str(path.resolve()), "description": scenario.description,
            "step_size": scenario.step_size, "algorithm": master.algorithm,
            "components": components,
            "connections": [str(c) for c in master.connections],
            "free_inputs": sorted(
                f"{n}.{v.name}" for n, c in master.components.items()
                for v in c.model_description.variables
                if v.causality is Causality.INPUT
                and not any(k.target == n and k.input == v.name for k in master.connections))}


def format_variables(rows: list[dict[str, Any]]) -> list[str]:
    """Aligned text lines: name, causality, variability, type, unit, start."""
    if not rows:
        return ["    (no variables match)"]
    width = max(len(r["name"]) for r in rows)
    lines = []
    for r in rows:
        start = "" if r["start"] is None else f"start {r['start']!r}"
        unit = r["unit"] or "-"
        lines.append(f"    {r['name']:<{width}}  {r['causality']:<9} {r['variability']:<10} "
                     f"{r['type']:<7} {unit:<7} {start}".rstrip())
    return lines


def format_info(info: dict[str, Any]) -> str:
    """The text ``laelaps info`` prints for a description."""
    if "fmu" in info:
        return "\n".join([f"FMU {info['fmu']}: {info['model_name']}",
                          *([f"  {info['description']}"] if info["description"] else []),
                          "  variables:", *format_variables(info["variables"])])
    lines = [f"scenario {info['scenario']}", f"  {info['description']}",
             f"  step {info['step_size']:g} s, {info['algorithm']}"]
    for name, comp in info["components"].items():
        options = ", ".join(f"{k}={v!r}" for k, v in comp["options"].items())
        lines.append(f"  component {name}: {comp['type']} (rate {comp['rate']}"
                     f"{', ' + options if options else ''})")
        lines += format_variables(comp["variables"])
    lines.append(f"  connections ({len(info['connections'])}):")
    lines += [f"    {c}" for c in info["connections"]]
    if info["free_inputs"]:
        lines.append(f"  free inputs ({len(info['free_inputs'])}): set by [inputs], --set "
                     f"or the agent")
        lines += [f"    {n}" for n in info["free_inputs"]]
    return "\n".join(lines)


def info_to_json(info: dict[str, Any]) -> str:
    """The description as JSON (start values that JSON cannot hold as strings)."""
    return json.dumps(info, indent=2, default=str) + "\n"
