"""pythonfmu slave: the first-order lag dy/dt = k (u - y), stepped exactly (FMI 2.0).

Built into an FMU at test time by ``tests/cosim/fmu_build.py``; the same model as the C
test FMUs (``first_order_model.h``), with fewer variables.
"""

import math

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class first_order_slave(Fmi2Slave):  # noqa: N801 - pythonfmu names the FMU after the class
    author = "laelaps-cosim tests"
    description = "first-order lag dy/dt = k (u - y)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.k = 1.0
        self.u = 0.0
        self.y = 0.0
        self.register_variable(Real("k", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.fixed))
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.output))

    def do_step(self, current_time: float, step_size: float) -> bool:
        self.y = self.u + (self.y - self.u) * math.exp(-self.k * step_size)
        return True
