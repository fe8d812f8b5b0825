"""``laelaps info SCENARIO|FMU``: components, variables, units, starts and connections."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..options import CliError, add_settings_option

NAME = "info"
HELP = "what a scenario or an FMU holds: components, variables, units, connections"
CAUSALITIES = ("input", "output", "parameter", "local")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("target", metavar="SCENARIO|FMU",
                        help="a scenario file (TOML) or an FMU (.fmu)")
    parser.add_argument("--causality", action="append", choices=CAUSALITIES, default=[],
                        help="show only variables of this causality (repeatable)")
    parser.add_argument("--match", metavar="PATTERN", default=None,
                        help="show only variables whose name matches this shell pattern "
                             "(e.g. 'LF.*')")
    parser.add_argument("--json", action="store_true", help="write JSON instead of text")
    add_settings_option(parser)


def main(args: argparse.Namespace) -> int:
    from ..info import describe_fmu, describe_scenario, format_info, info_to_json
    from ..options import overlays_of, settings_of

    path = Path(args.target)
    if not path.is_file():
        raise CliError(f"{path}: no such file; expected a scenario (.toml) or an FMU (.fmu)")
    causalities = set(args.causality) or None
    if path.suffix.lower() == ".fmu":
        info = describe_fmu(path, causalities, args.match)
    else:
        info = describe_scenario(path, overlays_of(args), settings_of(args), causalities,
                                 args.match)
    print(info_to_json(info) if args.json else format_info(info))
    return 0
