"""``laelaps evaluate POLICY [SCENARIO]``: a policy (or the baseline) on seeded episodes."""

from __future__ import annotations

import argparse

from ..options import add_policy_task_arguments, add_settings_option, episodes_arg

NAME = "evaluate"
HELP = "evaluate a policy (or 'baseline') on seeded episodes"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_policy_task_arguments(parser)
    parser.add_argument("--episodes", type=episodes_arg, default=10, metavar="N|all",
                        help="episodes (default 10); 'all': one from each start the start "
                             "jitter can draw (211 at 0.21 s), the task's every episode, "
                             "so the rate is exact")
    parser.add_argument("--seed", type=int, default=0, help="seed of the first episode")
    parser.add_argument("--workers", type=int, default=1, metavar="N",
                        help="run the episodes in N processes (default 1); each episode "
                             "depends on its seed only, so the report is the same")
    parser.add_argument("--out", metavar="DIR", default="runs",
                        help="folder that receives the result folder (default: runs/)")
    parser.add_argument("--resume", metavar="FOLDER",
                        help="finish the evaluation in FOLDER (one that was stopped or "
                             "killed) with the same command: its finished episodes are "
                             "kept, the others run")
    parser.add_argument("--no-progress", action="store_true",
                        help="no progress on stderr (a bar on a terminal, a line per "
                             "episode in a log)")
    add_settings_option(parser)




def main(args: argparse.Namespace) -> int:
    from ..evaluating import evaluate_command

    return evaluate_command(args)
