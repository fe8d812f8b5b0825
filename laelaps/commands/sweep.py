"""``laelaps sweep POLICY SCENARIO --grid NAME=v1,v2,...``: a policy over parameter grids."""

from __future__ import annotations

import argparse

from ..options import add_backend_options, add_policy_task_arguments, add_settings_option

NAME = "sweep"
HELP = "evaluate a policy on every combination of parameter grids"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_policy_task_arguments(parser)
    parser.add_argument("--grid", action="append", default=[], metavar="NAME=v1,v2,...",
                        help="values of one sweep dimension, repeatable (every combination "
                             "is evaluated): a component option or parameter as --set takes "
                             "it (plant.friction, controller.pid.d), 'slope' (the plant's "
                             "ramp_angle_deg, deg) or 'seed' (the first seed)")
    parser.add_argument("--episodes", type=int, default=10, metavar="N",
                        help="episodes of each combination (default 10)")
    parser.add_argument("--seed", type=int, default=1000,
                        help="seed of each combination's first episode (default 1000)")
    add_backend_options(parser)
    add_settings_option(parser)


def main(args: argparse.Namespace) -> int:
    from ..sweep import sweep_command

    return sweep_command(args)
