"""``--set COMPONENT.NAME=VALUE``: reading a setting, and applying settings to a scenario.

A NAME the component's class takes as a keyword argument sets an option; any other
sets a parameter variable (checked against the component when the scenario is built).
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from dataclasses import replace
from typing import TYPE_CHECKING, Any

from ..errors import ConfigurationError
from .classes import factory_of, signature, takes_keyword
from .sources import overwritten

if TYPE_CHECKING:  # pragma: no cover
    from .model import Scenario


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
    return name, parse_value(raw)


def parse_value(raw: str) -> Any:
    """A command-line value read as TOML (``true``, ``20``, ``2.5e-4``, ``"flat"``,
    ``[10, -10]``), else the text as written (also for a TOML date, time or table)."""
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        return raw
    items = value if isinstance(value, list) else [value]
    return value if all(isinstance(v, bool | int | float | str) for v in items) else raw


def with_settings(scenario: Scenario, settings: Mapping[str, Any],
                  key: str = "--set") -> Scenario:
    """:meth:`Scenario.with_settings`: a copy with options or parameters changed."""
    comps = dict(scenario.components)
    sources = dict(scenario.sources)
    fail = scenario._fail
    for full, value in settings.items():
        where = f"{key} {full}"
        name, dot, var = str(full).partition(".")
        if not dot or not name or not var:
            fail(where, "expected COMPONENT.NAME=VALUE (an option or a parameter "
                 "of one component)")
        if name not in comps:
            fail(where, f"names no component {name!r}; expected one of: {', '.join(comps)}")
        spec = comps[name]
        factory = factory_of(fail, spec, where)
        if takes_keyword(factory, var):
            comps[name] = replace(spec, options={**spec.options, var: value})
            overwritten(sources, ("components", name, "options", var))
            continue
        if isinstance(value, bool) or not isinstance(value, int | float) \
                or not math.isfinite(value):
            fail(where, f"got {value!r}: {signature(factory)} takes no option "
                 f"{var!r}, so this sets a parameter, which expects a finite number")
        kept = value if isinstance(value, int) else float(value)   # Integer parameters
        comps[name] = replace(spec, parameters={**spec.parameters, var: kept})
        overwritten(sources, ("components", name, "parameters", var))
    return replace(scenario, components=comps, sources=sources)
