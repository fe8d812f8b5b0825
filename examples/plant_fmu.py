"""Export a cosim Component (a plant, say) as an FMI 2.0 co-simulation FMU, with pythonfmu.

``build_component_fmu`` writes ``PlantFmu.fmu``: this module's :class:`PlantFmu` slave and
a small JSON file naming the component's class (``"module:Class"``) and its constructor
options. Inside the FMU the slave builds that component and forwards every FMI call to
it: each Real variable keeps its name, causality, variability, start value and unit, the
outputs keep their direct-feedthrough dependencies (so the master orders the FMU as it
orders the component), and ``fmi2GetFMUstate`` / ``fmi2SetFMUstate`` save and restore the
component's whole state (so ``Master.snapshot`` works).

The options are frozen into the FMU, the terrain among them. The FMU then goes wherever an
FMU goes: ``examples/swap_plant.py --fmu PlantFmu.fmu``, a scenario's
``[components.plant] fmu = "PlantFmu.fmu"``, or ``laelaps run SCENARIO --plant
PlantFmu.fmu``. It runs the project's Python code through pythonfmu's embedded
interpreter, so it works where the project is installed (this virtualenv); a plant from a
modelling tool would be a self-contained FMU instead (docs/cosim.md).

Run: .venv/bin/python examples/plant_fmu.py plant:MinimalPlant --option "terrain='ramp'"
     [--option rolling_toes=True --option internal_step=0.00025 ...] [--out runs/fmu]
"""

from __future__ import annotations

import argparse
import ast
import importlib
import json
import shutil
import sys
import tempfile
from pathlib import Path
from typing import Any
from xml.etree.ElementTree import Element, SubElement

from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Real

CONFIG = "plant_fmu.json"  # the component's class and options, inside the FMU's resources


def make_component(kind: str, options: dict[str, Any]):
    """Construct the cosim Component ``kind`` (``"module:Class"``) with ``options``."""
    module, _, name = kind.partition(":")
    return getattr(importlib.import_module(module), name)(**options)


class PlantFmu(Fmi2Slave):
    """An FMI 2.0 slave that runs one cosim Component, named in the FMU's resources."""

    author = "laelaps-cosim examples"
    description = "a cosim Component exported with pythonfmu"

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        config = json.loads((Path(self.resources) / CONFIG).read_text())
        self.component = make_component(config["type"], config["options"])
        md = self.component.model_description
        for v in md.variables:
            if v.type != "Real":
                continue
            causality = Fmi2Causality[v.causality.value]
            exact = causality is Fmi2Causality.output  # outputs declare their start value
            self.register_variable(Real(
                v.name, causality=causality, variability=Fmi2Variability[v.variability.value],
                initial=Fmi2Initial.exact if exact else None, description=v.description or None,
                getter=lambda ref=v.value_reference: float(self.component.get_real([ref])[0]),
                setter=lambda x, ref=v.value_reference: self.component.set_real([ref], [x])))

    # ------------------------------------------------------------------ FMI calls
    def setup_experiment(self, start_time: float, stop_time: float | None,
                         tolerance: float | None) -> None:
        self.component.setup_experiment(start_time, stop_time)

    def enter_initialization_mode(self) -> None:
        self.component.enter_initialization_mode()

    def exit_initialization_mode(self) -> None:
        self.component.exit_initialization_mode()

    def do_step(self, current_time: float, step_size: float) -> bool:
        try:
            self.component.do_step(current_time, step_size)
        except Exception as exc:  # noqa: BLE001 - reported to the importer as a failed step
            self.log(f"step at t = {current_time} s failed: {exc}")
            return False
        return True

    def terminate(self) -> None:
        self.component.terminate()

    def _get_fmu_state(self) -> Any:
        return self.component.get_state()

    def _set_fmu_state(self, state: Any) -> None:
        self.component.set_state(state)

    # ------------------------------------------------------------------ model description
    def to_xml(self, model_options: dict[str, str] | None = None) -> Element:
        """pythonfmu's model description, plus units and the outputs' dependencies."""
        root = super().to_xml(model_options or {})
        md = self.component.model_description
        index = {v.name: i + 1 for i, v in enumerate(self.vars.values())}  # FMI 1-based
        units = sorted({v.unit for v in md.variables if v.unit and v.name in index})
        if units:
            defs = Element("UnitDefinitions")
            for unit in units:
                SubElement(defs, "Unit", name=unit)
            root.insert(list(root).index(root.find("CoSimulation")) + 1, defs)  # schema order
        for scalar in root.find("ModelVariables"):
            unit = md.variable(scalar.get("name")).unit
            if unit:
                scalar.find("Real").set("unit", unit)
        outputs = root.find("ModelStructure/Outputs")
        for unknown in [] if outputs is None else outputs:
            name = list(index)[int(unknown.get("index")) - 1]
            deps = md.feedthrough.get(name, ())
            unknown.set("dependencies", " ".join(str(index[d]) for d in deps))
        return root


def build_component_fmu(kind: str, options: dict[str, Any], out: Path) -> Path:
    """Build ``PlantFmu.fmu`` of the component ``kind`` with ``options`` into ``out``.

    Parameters
    ----------
    kind : str
        Import path ``"module:Class"`` of a :class:`cosim.Component` subclass.
    options : dict
        Its constructor's keyword arguments (JSON values: numbers, strings, booleans).
    out : Path
        Folder of the FMU (made if missing).

    Returns
    -------
    Path
        The ``.fmu`` file.
    """
    from pythonfmu.builder import FmuBuilder

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        config = Path(tmp) / CONFIG
        config.write_text(json.dumps({"type": kind, "options": options}))
        script = Path(tmp) / Path(__file__).name
        shutil.copy2(__file__, script)
        path = FmuBuilder.build_FMU(script, dest=out, project_files=[config],
                                    canGetAndSetFMUstate=True)
        if tmp in sys.path:  # the builder leaves the script's folder on the path
            sys.path.remove(tmp)
    return Path(path)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("type", help="component class, module:Class (e.g. plant:MinimalPlant)")
    parser.add_argument("--option", action="append", default=[], metavar="NAME=VALUE",
                        help="a constructor option (a Python literal), repeatable")
    parser.add_argument("--out", type=Path, default=Path("runs/fmu"),
                        help="folder of the FMU (default runs/fmu)")
    args = parser.parse_args(argv)
    options: dict[str, Any] = {}
    for item in args.option:
        name, _, value = item.partition("=")
        try:
            options[name] = ast.literal_eval(value)
        except (ValueError, SyntaxError):
            parser.error(f"--option takes NAME=VALUE with a Python literal value, got {item!r}")
    print(build_component_fmu(args.type, options, args.out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
