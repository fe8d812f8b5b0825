"""``laelaps export-ssp SCENARIO OUT.ssp``: a scenario as an SSP 1.0 package of FMUs."""

from __future__ import annotations

import argparse

from ..options import add_settings_option

NAME = "export-ssp"
HELP = "write a scenario as an SSP 1.0 package (its components as FMUs)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scenario", metavar="SCENARIO", help="scenario file (TOML)")
    parser.add_argument("out", metavar="OUT.ssp", help="the SSP file to write")
    add_settings_option(parser)


def main(args: argparse.Namespace) -> int:
    from ..options import CliError, overlays_of, settings_of
    from ..ssp_export import export_ssp

    if not args.out.lower().endswith(".ssp"):
        raise CliError(f"{args.out}: expected an output file name ending in .ssp")
    path = export_ssp(args.scenario, args.out, overlays_of(args), settings_of(args))
    print(path.resolve())
    return 0
