"""A scenario as an SSP 1.0 package: every component an FMU, the connections as the SSD's.

:func:`export_ssp` builds each native component's FMU with :func:`laelaps.fmu_export.
export_fmu` (its options frozen in), copies an FMU component's file as it is, lists every
component's inputs, outputs and tunable parameters as connectors (with their units), binds
the scenario's parameter values inline, and writes ``SystemStructure.ssd`` with the master's
step and algorithm in an annotation (:mod:`cosim.ssp`). ``laelaps run OUT.ssp`` (or
``cosim.load_scenario``) runs the package in our Master, and fmpy's SSP reader and OSP
libcosim read it too. Inputs the scenario sets in ``[inputs]`` are not part of SSP 1.0's
system description and are refused with a one-line error (set them as the components'
start values instead).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from cosim.variables import Causality


def export_ssp(scenario_path: str | Path, out: str | Path, overlays: Sequence[Any] = (),
               settings: Mapping[str, Any] | None = None) -> Path:
    """Write the scenario of ``scenario_path`` (with overlays and settings) as an SSP.

    Returns the ``.ssp`` path. Raises :class:`cosim.ssp.SspError` (one line) for what
    SSP 1.0 cannot hold here, :class:`cosim.ConfigurationError` for an option a component
    does not take.
    """
    import tempfile

    from cosim.scenario import read_scenario
    from cosim.ssp import SspError, write_ssp

    from .fmu_export import export_fmu

    scenario = read_scenario(scenario_path, overlays).with_settings(dict(settings or {}))
    if scenario.inputs:
        names = ", ".join(sorted(scenario.inputs))
        raise SspError(f"{scenario_path}: [inputs] ({names}) have no place in an SSP 1.0 "
                       "system; expected none (give the components start values instead)")
    master = scenario.build(record=False)
    connectors: dict[str, list[tuple[str, str, str]]] = {}
    parameters: dict[str, dict[str, float]] = {}
    with tempfile.TemporaryDirectory(prefix="ssp-export-") as tmp:
        fmus = {}
        for name, spec in scenario.components.items():
            if spec.fmu is not None:
                fmus[name] = Path(spec.fmu)
            else:
                fmus[name] = export_fmu(spec.type, dict(spec.options), Path(tmp) / f"{name}.fmu",
                                        model_name=f"{name.capitalize()}Fmu")
            md = master.components[name].model_description
            kinds = {Causality.INPUT: "input", Causality.OUTPUT: "output",
                     Causality.PARAMETER: "parameter"}
            connectors[name] = [(v.name, kinds[v.causality], v.unit) for v in md.variables
                                if v.causality in kinds and v.type == "Real"]
            if spec.parameters:
                parameters[name] = {k: float(v) for k, v in spec.parameters.items()}
        pairs = [(f"{c.source}.{c.output}", f"{c.target}.{c.input}")
                 for c in master.connections]
        return write_ssp(out, scenario.name, fmus, connectors, pairs, parameters,
                         scenario.start_time, scenario.stop_time, scenario.step_size,
                         master.algorithm)
