"""``laelaps select``: rank a training run's kept actors on seeded episodes."""

from __future__ import annotations

import argparse

from ..options import add_settings_option, episodes_arg

NAME = "select"
HELP = "rank a training run's kept actors on seeded episodes"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("run", metavar="RUN", help="training run folder (kept actors)")
    parser.add_argument("scenario", metavar="SCENARIO", help="scenario file of the task (TOML)")
    parser.add_argument("--episodes", type=episodes_arg, default=10, metavar="N|all",
                        help="episodes per actor (default 10); 'all': one from each start "
                             "the start jitter can draw, the exact rate")
    parser.add_argument("--seed", type=int, default=100,
                        help="seed of the first episode (default 100, apart from the 0-9 "
                             "that results are reported on)")
    parser.add_argument("--time-limit", type=float, default=None,
                        help="episode time limit, s (default: the scenario's [task] "
                             "time_limit, else 30)")
    parser.add_argument("--start-jitter", type=float, default=0.21, metavar="S",
                        help="seeded random start, 0..S s of neutral trotting (default 0.21)")
    parser.add_argument("--drift-limit", type=float, default=0.05, metavar="M",
                        help="lateral drift that counts as on target, m (default 0.05)")
    parser.add_argument("--rank-by", choices=("on-target", "end"), default="on-target",
                        help="rank first by the ends within the drift limit (on-target, "
                             "default) or by all ends (end)")
    parser.add_argument("--from-step", type=int, default=0, metavar="N",
                        help="only actors kept at step N or later (default 0)")
    parser.add_argument("--workers", type=int, default=1, metavar="N",
                        help="evaluate N actors at a time, one process each (default 1)")
    parser.add_argument("--confirm", type=int, default=0, metavar="K",
                        help="then run the K first of the ranking on --confirm-episodes "
                             "fresh seeds and rank them again on those alone (default 0: no "
                             "second stage)")
    parser.add_argument("--confirm-episodes", type=episodes_arg, default=50, metavar="M|all",
                        help="episodes per actor in the second stage (default 50); 'all': "
                             "every start once, the leaders' exact rates")
    parser.add_argument("--confirm-seed", type=int, default=None, metavar="S",
                        help="seed of the second stage's first episode (default: the one "
                             "after the ranking's seeds)")
    add_settings_option(parser)


def main(args: argparse.Namespace) -> int:
    from ..selection import select_command

    return select_command(args)
