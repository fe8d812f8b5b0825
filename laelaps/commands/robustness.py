"""``laelaps robustness POLICY [SCENARIO]``: the standard robustness sweep, as heat maps."""

from __future__ import annotations

import argparse

from ..options import add_backend_options, add_policy_task_arguments, add_settings_option

NAME = "robustness"
HELP = "a policy over slope, payload and friction: success and drift heat maps"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_policy_task_arguments(parser)
    parser.add_argument("--coarse", action="store_true",
                        help="the coarse grids (slope -10..20 deg in 4, payload 0 and 5 kg, "
                             "friction 0.4, 0.8, 1.2), for the Exudyn plant; default: slope "
                             "-15..20 deg in 8, payload 0-5 kg in 4, friction 0.4-1.2 in 5")
    parser.add_argument("--episodes", type=int, default=5, metavar="N",
                        help="episodes of each cell (default 5)")
    parser.add_argument("--seed", type=int, default=1000,
                        help="seed of each cell's first episode (default 1000)")
    add_backend_options(parser)
    add_settings_option(parser)


def main(args: argparse.Namespace) -> int:
    from ..robustness import robustness_command

    return robustness_command(args)
