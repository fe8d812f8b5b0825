"""FmuComponent: any FMI 2.0 or FMI 3.0 co-simulation FMU behind the Component contract.

The FMU is opened through fmpy (``FMU2Slave`` / ``FMU3Slave``) and every call goes to it:
nothing is mirrored in Python except what FMI forbids reading (values set before
initialization mode, and the final values after :meth:`FmuComponent.terminate`).

Life cycle (snake_case of the standard; the same states as :class:`cosim.Component`)::

    FmuComponent(path)          extract, load, fmi2Instantiate / fmi3InstantiateCoSimulation
    setup_experiment(t0, tf)    fmi2SetupExperiment (FMI 3: kept for the next call)
    enter_initialization_mode   fmi2EnterInitializationMode / fmi3EnterInitializationMode
    exit_initialization_mode    fmi2ExitInitializationMode / fmi3ExitInitializationMode
    do_step(t, h)               fmi2DoStep / fmi3DoStep
    get_state / set_state       get/setFMUstate (where canGetAndSetFMUstate)
    reset                       fmi2Reset / fmi3Reset
    terminate                   fmi2Terminate + fmi2FreeInstance, library unloaded,
                                extracted files removed

Errors are one line naming the component, the FMU file and the FMI call: a step that
returns discard, error or fatal raises :class:`cosim.StepFailed`, except an FMU's request
to stop (discard with ``fmi2Terminated``, or FMI 3 ``terminateSimulation``), which raises
:class:`cosim.StopRequested`; any other failed call raises :class:`FmuError`. The FMU's
log messages go to the ``cosim.fmu`` logger.

Modules: :mod:`~cosim.fmu.component` (FmuComponent), :mod:`~cosim.fmu.calls` (the FMI
calls per version), :mod:`~cosim.fmu.model` (reading ``modelDescription.xml``),
:mod:`~cosim.fmu.values` (value buffers), :mod:`~cosim.fmu.callbacks` (log messages),
:mod:`~cosim.fmu.resources` (files, library, instance), :mod:`~cosim.fmu.state` (saved
states), :mod:`~cosim.fmu.errors`. fmpy is imported only when an FMU is opened.
"""

from __future__ import annotations

from .component import FmuComponent
from .errors import FmuCopyError, FmuError
from .model import Alias, FmuModelDescription
from .state import FmuSnapshot, FmuState

__all__ = ["Alias", "FmuComponent", "FmuCopyError", "FmuError", "FmuModelDescription",
           "FmuSnapshot", "FmuState"]
