"""Running our exported FMUs in OSP's libcosim, a co-simulation master we did not write.

:func:`run_in_libcosim` couples FMUs in libcosim (``pip install libcosimpy``) by its own
connections, steps it at a fixed step (libcosim steps every slave from the previous
step's outputs: a Jacobi step) and returns the observed signals after every step, the
same way for the test, the benchmark and the example that compare it with our Master.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from .options import CliError


def run_in_libcosim(fmus: Mapping[str, Path], connections: Sequence[tuple[str, str]] | None,
                    observe: Sequence[str], step_size: float, steps: int
                    ) -> tuple[np.ndarray, float]:
    """Signals after each of ``steps`` libcosim steps, and the wall time of the steps (s).

    Parameters
    ----------
    fmus : mapping of str to Path
        Instance name -> FMU file.
    connections : sequence of ("a.out", "b.in"), or None
        The couplings; None: every output of one FMU to the input of the same name of
        another (as :func:`cosim.master.matching_connections` pairs our components).
    observe : sequence of str
        ``"instance.variable"`` names of Real variables to return, in order.
    step_size : float
        The fixed step, s (libcosim counts nanoseconds).
    steps : int
        Steps to run.

    Raises
    ------
    CliError
        libcosimpy is not installed (one line saying how to install it).
    """
    try:
        from libcosimpy.CosimEnums import CosimVariableCausality
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
        from libcosimpy.CosimObserver import CosimObserver
        from libcosimpy.CosimSlave import CosimLocalSlave
    except ImportError:
        raise CliError("libcosim is not installed: pip install libcosimpy") from None
    log_output_level(CosimLogLevel.ERROR)
    execution = CosimExecution.from_step_size(step_size=int(round(step_size * 1e9)))
    index = {name: execution.add_local_slave(CosimLocalSlave(fmu_path=str(path),
                                                             instance_name=name))
             for name, path in fmus.items()}
    variables = {name: {v.name.decode(): v for v in execution.slave_variables(i)}
                 for name, i in index.items()}
    if connections is None:
        out, inp = CosimVariableCausality.OUTPUT.value, CosimVariableCausality.INPUT.value
        connections = [(f"{a}.{n}", f"{b}.{n}") for a in fmus for b in fmus if a != b
                       for n, v in variables[a].items()
                       if v.causality == out and n in variables[b]
                       and variables[b][n].causality == inp]
    for src, dst in connections:
        (sa, _, sv), (da, _, dv) = src.partition("."), dst.partition(".")
        execution.connect_real_variables(index[sa], variables[sa][sv].reference,
                                         index[da], variables[da][dv].reference)
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    wanted = [(index[n.partition(".")[0]],
               variables[n.partition(".")[0]][n.partition(".")[2]].reference) for n in observe]
    by_slave: dict[int, list[int]] = {}
    for slave, ref in wanted:
        by_slave.setdefault(slave, []).append(ref)
    rows = []
    began = time.perf_counter()
    for _ in range(steps):
        execution.step()
        values = {s: dict(zip(refs, observer.last_real_values(s, refs), strict=True))
                  for s, refs in by_slave.items()}
        rows.append([values[s][r] for s, r in wanted])
    return np.array(rows), time.perf_counter() - began
