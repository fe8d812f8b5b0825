"""Signal sources: components without inputs whose outputs follow a table of time.

:class:`Steps` holds each output piecewise constant, from ``[time, value]`` rows: the
way a scenario schedules a set-point change (a step at a given time) on another
component's free input, by connecting the source's output to it::

    [components.setpoint]
    type = "cosim.sources:Steps"
    options = { steps = { "LF.toe.yc" = [[0.0, -0.55], [0.5, -0.50]] },
                units = { "LF.toe.yc" = "m" } }

    [[connect]]
    from = "setpoint"
    to = "controller"
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Mapping, Sequence

from .component import Component, real
from .errors import ConfigurationError


class Steps(Component):
    """Outputs that step from value to value at given times.

    Parameters
    ----------
    steps : mapping of str to sequence of [float, float]
        Each output's name and its rows ``[time (s), value]``, times increasing. The
        output holds the value of the last row whose time is at or before the current
        time, and the first row's value before it.
    units : mapping of str to str, optional
        Units of some outputs (``"m"``, ``"rad"``); the others have none.

    Notes
    -----
    As every output of a component, the value after ``do_step(t, h)`` is the value at
    ``t + h``: with the Gauss-Seidel algorithm a component stepped after the source
    reads, in its step from ``t``, the value at ``t + h``.

    Raises
    ------
    ConfigurationError
        For no output, a row that is not two finite numbers, times not increasing, or a
        unit given for an output that is not in ``steps``.
    """

    def __init__(self, steps: Mapping[str, Sequence[Sequence[float]]],
                 units: Mapping[str, str] | None = None) -> None:
        if not isinstance(steps, Mapping) or not steps:
            raise ConfigurationError("Steps: steps must be a table of output name -> "
                                     "[[time, value], ...] rows, with at least one output")
        units = dict(units or {})
        unknown = sorted(set(units) - set(steps))
        if unknown:
            raise ConfigurationError(f"Steps: units given for {', '.join(unknown)}, which "
                                     "steps does not name")
        self._times: list[list[float]] = []
        self._levels: list[list[float]] = []
        variables = []
        for name, rows in steps.items():
            times, levels = _checked_rows(name, rows)
            self._times.append(times)
            self._levels.append(levels)
            variables.append(real(name, "output", levels[0], str(units.get(name, "")),
                                  "piecewise-constant source", variability="discrete"))
        super().__init__(variables, description="piecewise-constant sources")

    def value_at(self, t: float) -> list[float]:
        """Every output's value at time ``t`` (s), in declaration order."""
        out = []
        for times, levels in zip(self._times, self._levels, strict=True):
            k = bisect.bisect_right(times, t + 1e-9 * max(1.0, abs(t))) - 1
            out.append(levels[max(k, 0)])
        return out

    def _on_exit_initialization(self) -> None:
        self._values[:] = self.value_at(self.time)

    def _on_do_step(self, current_time: float, step_size: float) -> None:
        self._values[:] = self.value_at(current_time + step_size)


def _checked_rows(name: str, rows: object) -> tuple[list[float], list[float]]:
    """The times (s) and values of one output's rows, checked."""
    what = f"Steps: {name}: expected a non-empty array of [time, value] rows"
    if isinstance(rows, str | bytes) or not isinstance(rows, Sequence) or not rows:
        raise ConfigurationError(f"{what}, got {rows!r}")
    times: list[float] = []
    levels: list[float] = []
    for row in rows:
        if (isinstance(row, str | bytes) or not isinstance(row, Sequence) or len(row) != 2
                or not all(isinstance(v, int | float) and not isinstance(v, bool)
                           and math.isfinite(v) for v in row)):
            raise ConfigurationError(f"{what} of two finite numbers, got {row!r}")
        if times and row[0] <= times[-1]:
            raise ConfigurationError(f"Steps: {name}: row times must increase, got "
                                     f"{row[0]!r} s after {times[-1]!r} s")
        times.append(float(row[0]))
        levels.append(float(row[1]))
    return times, levels
