"""The data model of a scenario: :class:`Scenario`, its component and plot entries, the
format's keys, and :class:`ScenarioError`.

A :class:`Scenario` is checked data (:mod:`~cosim.scenario.parser` makes it); its
methods hand the work to :mod:`~cosim.scenario.builder` (components and the Master),
:mod:`~cosim.scenario.settings` (``--set``) and :mod:`~cosim.scenario.resolved` (the
plain-data form).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, NoReturn

from ..errors import ConfigurationError
from .sources import Sources, origin
from .text import describe, one_line

if TYPE_CHECKING:  # pragma: no cover
    from ..component import Component
    from ..master import Master

ALGORITHMS = ("gauss-seidel", "jacobi")

TOP_KEYS = ("extends", "description", "connections", "simulation", "components", "connect",
            "inputs", "record", "plots", "task", "train")
SIMULATION_KEYS = ("step_size", "stop_time", "start_time", "algorithm")
COMPONENT_KEYS = ("type", "fmu", "rate", "options", "parameters")
CONNECT_KEYS = ("from", "to")
RECORD_KEYS = ("variables", "decimation")
PLOT_KEYS = ("title", "variables")

#: A name holding one of these is a glob pattern (:mod:`fnmatch`), not a variable name.
GLOB_CHARS = "*?["

Fail = Callable[[str | None, str], NoReturn]
"""``fail(key, reason)``: raise the ScenarioError of ``key``."""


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
        self.reason = one_line(reason)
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
    parameters : dict of str to float, int or bool
        Parameter variables set by name before initialisation.
    """

    name: str
    type: str | None
    fmu: Path | None
    rate: int = 1
    options: dict[str, Any] = field(default_factory=dict)
    parameters: dict[str, float | int | bool] = field(default_factory=dict)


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
    as :class:`agent.LaelapsEnv`, which checks its keys. ``train`` is the file's
    ``[train]`` table as written (plain values and tables of them, nested up to three
    levels): the training recipe that ``laelaps train`` runs and checks. The master
    ignores both.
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
    inputs: dict[str, float | int | bool] = field(default_factory=dict)
    record: tuple[str, ...] | None = None
    decimation: int = 1
    plots: tuple[PlotSpec, ...] = ()
    task: dict[str, Any] = field(default_factory=dict)
    train: dict[str, Any] = field(default_factory=dict)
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
        raise ScenarioError(origin(self.sources, self.path, key), key, reason)

    def with_stop_time(self, stop_time: float, key: str = "simulation.stop_time") -> Scenario:
        """A copy with another stop time (s), checked like the file's own."""
        stop = check_stop_time(self._fail, stop_time, self.start_time, self.step_size, key)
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
        from .settings import with_settings

        return with_settings(self, settings, key)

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
        from .builder import build

        return build(self, record)

    def apply_settings(self, master: Master) -> None:
        """Set the scenario's parameters and ``[inputs]`` on ``master`` again.

        A ``master.reset()`` returns every variable to its start value; call this after
        it (and before ``master.initialize``) to get the scenario's values back.
        """
        from .builder import apply_settings

        apply_settings(self, master)

    def resolve_connections(
        self, components: Mapping[str, Component]
    ) -> list[tuple[tuple[str, str], str]]:
        """Every connection, from ``[[connect]]`` blocks then ``connections``, with its key.

        Returns
        -------
        list of ((str, str), str)
            ``(("src.output", "dst.input"), key)`` in the order they were written.
        """
        from .builder import resolve_connections

        return resolve_connections(self, components)

    def resolve_patterns(self, patterns: tuple[str, ...], components: Mapping[str, Component],
                         key: str) -> list[str]:
        """Full names of the Real variables matching ``patterns`` (names or globs), in order."""
        from .builder import resolve_patterns

        return resolve_patterns(self, patterns, components, key)

    def recorded_variables(self, components: Mapping[str, Component]) -> list[str]:
        """What is recorded: ``[record] variables`` (default: every Real output), then plotted."""
        from .builder import recorded_variables

        return recorded_variables(self, components)

    def plot_variables(
        self, components: Mapping[str, Component]
    ) -> list[tuple[PlotSpec, list[str]]]:
        """Each plot with the full names of the variables it shows."""
        from .builder import plot_variables

        return plot_variables(self, components)

    # ------------------------------------------------------------------ resolved form
    def resolved(self, master: Master | None = None) -> dict[str, Any]:
        """The scenario as plain TOML-ready data: absolute paths and every default filled in.

        With the ``master`` built from it, connections, record and plot variables are
        expanded to full names and each component's parameters list all its parameter
        values. Reading the result back builds the same system.
        """
        from .resolved import resolved

        return resolved(self, master)


#: The most steps a scenario may ask for: 1e9 control steps take weeks of wall time on the
#: fastest plant, so a larger stop time is a typo (and the Exudyn solver fails on times of
#: that size instead of saying so).
MAX_STEPS = 10**9


def check_stop_time(fail: Fail, value: Any, start: float, step: float, key: str) -> float:
    """``value`` as a stop time after ``start`` by a whole number of ``step`` (s)."""
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        fail(key, f"got {describe(value)}, expected a finite number of seconds")
    stop = float(value)
    if stop <= start:
        fail(key, f"got {value!r} s, expected a time after start_time = {start!r} s")
    n = (stop - start) / step
    if n > MAX_STEPS:
        fail(key, f"{stop!r} s is {n:.3g} steps of {step!r} s; expected at most {MAX_STEPS:.0e} "
             f"steps (a stop time of at most {start + MAX_STEPS * step:.6g} s)")
    if abs(n - round(n)) > 1e-6:
        fail(key, f"{stop!r} s is not start_time + k * step_size (k = {n:.6g}); expected a "
             f"whole number of {step!r} s steps")
    return stop
