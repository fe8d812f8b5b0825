"""``laelaps sweep POLICY SCENARIO --grid NAME=v1,v2,...``: a policy over parameter grids."""

from __future__ import annotations

import argparse

from ..options import add_policy_task_arguments, add_settings_option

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
    parser.add_argument("--workers", type=int, default=1, metavar="N",
                        help="processes of the local pool, or CPUs of the local Ray "
                             "cluster (default 1); the table is the same for any number")
    parser.add_argument("--ray", nargs="?", const="local", default=None, metavar="ADDRESS",
                        help="run the episodes as Ray tasks: on a local cluster started "
                             "for the run (--ray alone), or on the cluster at ADDRESS "
                             "(--ray=auto, --ray=ray://host:10001); needs pip install .[ray]")
    parser.add_argument("--out", metavar="DIR", default="runs",
                        help="folder that receives the result folder (default: runs/)")
    parser.add_argument("--no-progress", action="store_true",
                        help="no progress on stderr")
    add_settings_option(parser)


def main(args: argparse.Namespace) -> int:
    from ..sweep import sweep_command

    return sweep_command(args)
