"""Export a cosim Component (a plant, say) as an FMI 2.0 co-simulation FMU, with pythonfmu.

A thin example of :func:`laelaps.fmu_export.export_fmu` (the library's exporter, also
behind ``laelaps export-fmu``): ``build_component_fmu`` writes ``PlantFmu.fmu``, whose
slave builds the component ``module:Class`` with the options frozen into the FMU and
forwards every FMI call to it, with the component's variables, units, start values,
feedthrough and FMU states.

The FMU then goes wherever an FMU goes: ``examples/swap_plant.py --fmu PlantFmu.fmu``, a
scenario's ``[components.plant] fmu = "PlantFmu.fmu"``, or ``laelaps run SCENARIO --plant
PlantFmu.fmu``. It runs the project's Python code through pythonfmu's embedded
interpreter, so it works where the project is installed (this virtualenv); a plant from a
modelling tool would be a self-contained FMU instead (docs/cosim.md).

Run: .venv/bin/python examples/plant_fmu.py plant:MinimalPlant --option "terrain='ramp'"
     [--option rolling_toes=True --option internal_step=0.00025 ...] [--out runs/fmu]
"""

from __future__ import annotations

import argparse
import ast
from pathlib import Path
from typing import Any

from laelaps.fmu_export import export_fmu

MODEL_NAME = "PlantFmu"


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
    return export_fmu(kind, options, Path(out), model_name=MODEL_NAME)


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
