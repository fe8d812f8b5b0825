"""Small real components for the cosim tests: exact first-order lags and a static gain."""

from __future__ import annotations

import math

from cosim import Component, ConfigurationError, real


class FirstOrder(Component):
    """dx/dt = -a x + b u, y = x; the input is held over a step, which is integrated exactly."""

    def __init__(self, a: float = 1.0, b: float = 1.0, x0: float = 0.0) -> None:
        super().__init__(
            [
                real("a", "parameter", a, "1/s", "decay rate"),
                real("b", "parameter", b, "1/s", "input gain"),
                real("x0", "parameter", x0, "m", "initial state"),
                real("u", "input", 0.0, "m", "input"),
                real("y", "output", x0, "m", "state"),
            ]
        )
        self.steps = 0

    def _on_exit_initialization(self) -> None:
        self._values[4] = self._values[2]

    def _on_do_step(self, t: float, h: float) -> None:
        v = self._values
        a, b, u, x = v[0], v[1], v[3], v[4]
        e = math.exp(-a * h)
        v[4] = x * e + (b * u / a) * (1.0 - e)
        self.steps += 1

    def _get_internal_state(self):
        return self.steps

    def _set_internal_state(self, internal) -> None:
        self.steps = internal


class Gain(Component):
    """y = k u with direct feedthrough (computed in the step, held over it)."""

    def __init__(self, k: float = 2.0) -> None:
        super().__init__(
            [real("k", "parameter", k), real("u", "input", unit="m"),
             real("y", "output", unit="m")],
            feedthrough={"y": ["u"]},
        )

    def _on_do_step(self, t: float, h: float) -> None:
        self._values[2] = self._values[0] * self._values[1]


class Sink(Component):
    """Takes a length ``y`` (m) and an angle ``theta`` (rad); no outputs of its own but ``sum``."""

    def __init__(self) -> None:
        super().__init__([real("y", "input", unit="m"), real("theta", "input", unit="rad"),
                          real("sum", "output")])

    def _on_do_step(self, t: float, h: float) -> None:
        self._values[2] = self._values[0] + self._values[1]


class TunedGain(Component):
    """y = k u with ``k`` a tunable parameter (> 0) whose square the step uses."""

    def __init__(self, k: float = 2.0) -> None:
        super().__init__(
            [real("k", "parameter", k, variability="tunable"), real("u", "input", unit="m"),
             real("y", "output", unit="m")],
            feedthrough={"y": ["u"]},
        )
        self.tuned = 0
        self.k_squared = k * k          # what the model derives from k

    def _on_tune(self) -> None:
        k = self._values[0]
        if not k > 0:
            raise ConfigurationError(f"k must be > 0, got {k!r}")
        self.k_squared = k * k
        self.tuned += 1

    def _on_do_step(self, t: float, h: float) -> None:
        self._values[2] = self.k_squared * self._values[1]
