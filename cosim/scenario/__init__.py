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

Modules: :mod:`~cosim.scenario.model` (the data model and the format's keys),
:mod:`~cosim.scenario.compose` (files, ``extends`` and overlays),
:mod:`~cosim.scenario.parser` (data -> Scenario), :mod:`~cosim.scenario.builder`
(Scenario -> Master), :mod:`~cosim.scenario.resolved` (the plain-data form),
:mod:`~cosim.scenario.settings` (``--set``), :mod:`~cosim.scenario.classes` (component
classes and their options), :mod:`~cosim.scenario.sources` (which file wrote a key),
:mod:`~cosim.scenario.text` (wording of messages).

Example
-------
>>> master = load_scenario("scenarios/controller_servo.toml")   # doctest: +SKIP
>>> master.initialize(master.scenario.start_time, master.scenario.stop_time)  # doctest: +SKIP
>>> master.run(master.scenario.stop_time)                       # doctest: +SKIP
"""

from __future__ import annotations

from .builder import load_scenario
from .compose import Overlay, compose_scenario
from .model import (
    ALGORITHMS,
    COMPONENT_KEYS,
    CONNECT_KEYS,
    PLOT_KEYS,
    RECORD_KEYS,
    SIMULATION_KEYS,
    TOP_KEYS,
    ComponentSpec,
    PlotSpec,
    Scenario,
    ScenarioError,
)
from .parser import read_scenario
from .settings import parse_setting, parse_value
from .sources import Sources
from .text import toml_key

__all__ = [
    "ALGORITHMS", "COMPONENT_KEYS", "CONNECT_KEYS", "PLOT_KEYS", "RECORD_KEYS",
    "SIMULATION_KEYS", "TOP_KEYS", "ComponentSpec", "Overlay", "PlotSpec", "Scenario",
    "ScenarioError", "Sources", "compose_scenario", "load_scenario", "parse_setting", "parse_value",
    "read_scenario", "toml_key",
]
