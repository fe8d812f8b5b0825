"""``laelaps export-fmu controller|plant|minimal-plant OUT.fmu``: one of our components as
an FMI 2.0 co-simulation FMU (:mod:`laelaps.fmu_export`)."""

from __future__ import annotations

import argparse
import tomllib
from pathlib import Path
from typing import Any

from ..options import CliError

NAME = "export-fmu"
HELP = "export the controller or a plant as an FMI 2.0 co-simulation FMU"

#: What each name exports: the class, and the plant preset whose options it starts from
#: (``scenarios/plants/NAME.toml``; None: the class's defaults).
COMPONENTS: dict[str, tuple[str, str | None]] = {
    "controller": ("controller:LaelapsController", None),
    "plant": ("plant:LaelapsPlant", "exudyn"),
    "minimal-plant": ("plant:MinimalPlant", "minimal"),
}


def option_arg(text: str) -> tuple[str, Any]:
    """``--option NAME=VALUE``: the name and the value (read as TOML, else a string)."""
    name, eq, raw = text.partition("=")
    name, raw = name.strip(), raw.strip()
    if not eq or not name.isidentifier() or not raw:
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE, e.g. terrain=ramp or "
                                         f"rolling_toes=true, got {text!r}")
    from cosim.scenario import parse_value

    return name, parse_value(raw)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("component", choices=list(COMPONENTS),
                        help="controller (LaelapsController), plant (LaelapsPlant in "
                             "Exudyn, the exudyn preset: reduced=true) or minimal-plant "
                             "(MinimalPlant, the minimal preset)")
    parser.add_argument("out", metavar="OUT.fmu", help="the FMU file to write")
    parser.add_argument("--option", dest="options", action="append", type=option_arg,
                        default=[], metavar="NAME=VALUE",
                        help="a constructor option frozen into the FMU, the value read as "
                             "TOML (e.g. terrain=ramp, ramp_angle_deg=10, reduced=false); "
                             "repeatable")


def component_options(component: str, given: list[tuple[str, Any]]) -> dict[str, Any]:
    """The preset's options of ``component`` updated by the ``--option`` pairs."""
    from laelaps_data import preset_names, preset_path

    options: dict[str, Any] = {}
    preset = COMPONENTS[component][1]
    if preset is not None and preset in preset_names("plant"):
        with open(preset_path("plant", preset), "rb") as f:
            spec = tomllib.load(f).get("components", {}).get("plant", {})
        options.update(spec.get("options", {}))
    seen: set[str] = set()
    for name, value in given:
        if name in seen:
            raise CliError(f"--option {name}: given twice")
        seen.add(name)
        options[name] = value
    return options


def main(args: argparse.Namespace) -> int:
    out = Path(args.out)
    if out.suffix.lower() != ".fmu":
        raise CliError(f"{args.out}: expected the path of the FMU to write, ending in .fmu")
    try:
        from ..fmu_export import export_fmu
    except ImportError as exc:
        raise CliError(f"export-fmu needs pythonfmu (pip install pythonfmu, in the test "
                       f"extras): {exc}") from None
    kind = COMPONENTS[args.component][0]
    options = component_options(args.component, args.options)
    path = export_fmu(kind, options, out)
    shown = ", ".join(f"{k}={v!r}" for k, v in options.items()) or "its defaults"
    print(f"{kind} with {shown}: an FMI 2.0 co-simulation FMU; it runs where the "
          "laelaps-cosim package is importable")
    print(path.resolve())
    return 0
