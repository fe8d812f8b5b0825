"""``laelaps evaluate POLICY [SCENARIO]``: a policy (or the baseline) on seeded episodes."""

from __future__ import annotations

import argparse

from ..options import add_settings_option, episodes_arg

NAME = "evaluate"
HELP = "evaluate a policy (or 'baseline') on seeded episodes"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("policy", metavar="POLICY",
                        help="trained actor (.pt), or 'baseline' for fixed ellipse centres")
    parser.add_argument("scenario", metavar="SCENARIO", nargs="?", default=None,
                        help="scenario file of the task (TOML; default: the task named in "
                             "the policy's card)")
    parser.add_argument("--episodes", type=episodes_arg, default=10, metavar="N|all",
                        help="episodes (default 10); 'all': one from each start the start "
                             "jitter can draw (211 at 0.21 s), the task's every episode, "
                             "so the rate is exact")
    parser.add_argument("--seed", type=int, default=0, help="seed of the first episode")
    parser.add_argument("--time-limit", type=float, default=None,
                        help="episode time limit, s (default: the scenario's [task] "
                             "time_limit, else 30)")
    parser.add_argument("--start-jitter", type=float, default=0.21, metavar="S",
                        help="seeded random start, 0..S s of neutral trotting before each "
                             "episode (default 0.21 s, one gait cycle; 0: identical starts)")
    parser.add_argument("--workers", type=int, default=1, metavar="N",
                        help="run the episodes in N processes (default 1); each episode "
                             "depends on its seed only, so the report is the same")
    parser.add_argument("--out", metavar="DIR", default="runs",
                        help="folder that receives the result folder (default: runs/)")
    parser.add_argument("--no-progress", action="store_true",
                        help="no progress on stderr (a bar on a terminal, a line per "
                             "episode in a log)")
    add_settings_option(parser)




def main(args: argparse.Namespace) -> int:
    from ..evaluating import evaluate_command

    return evaluate_command(args)
