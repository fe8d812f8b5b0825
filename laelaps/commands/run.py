"""``laelaps run SCENARIO``: run a scenario file and write its result folder."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..options import add_run_options, add_settings_option, overlays_of, settings_of

NAME = "run"
HELP = "run a scenario file and write its result folder"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scenario", metavar="SCENARIO", help="scenario file (TOML)")
    add_run_options(parser)
    add_settings_option(parser)


def main(args: argparse.Namespace) -> int:
    from ..running import run_scenario

    return run_scenario(Path(args.scenario), Path(args.out), args.stop_time,
                        progress=not args.no_progress, settings=settings_of(args),
                        overlays=overlays_of(args))
