"""``laelaps replicate SCENARIO...``: the training recipe on several seeds, held-out results."""

from __future__ import annotations

import argparse

NAME = "replicate"
HELP = "run each task's training recipe on several seeds; held-out results with their spread"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scenarios", nargs="+", metavar="SCENARIO",
                        help="scenario files of the tasks (their [train] recipes)")
    parser.add_argument("--learner", choices=("ddpg", "td3", "sac"), default=None,
                        help="train with this learner instead of the recipe's (td3, sac: "
                             "Stable-Baselines3)")
    parser.add_argument("--runs", type=int, default=5,
                        help="training seeds per task (default 5)")
    parser.add_argument("--first-seed", type=int, default=1,
                        help="the first training seed (default 1)")
    parser.add_argument("--workers", type=int, default=2, metavar="N",
                        help="training runs (and evaluation processes) at a time (default 2)")
    parser.add_argument("--plants", default="task,minimal", metavar="LIST",
                        help="comma-separated plants of the held-out evaluation: 'task' (the "
                             "scenario's own, the Exudyn one on the shipped tasks) and presets "
                             "(default task,minimal)")
    parser.add_argument("--episodes", type=int, default=20,
                        help="held-out episodes per run and plant (default 20)")
    parser.add_argument("--seed", type=int, default=1000,
                        help="seed of the first held-out episode (default 1000; the recipe "
                             "selects on its own seeds, 100-109 on the shipped tasks)")
    parser.add_argument("--drift-limit", type=float, default=0.05, metavar="M",
                        help="lateral drift within which an end counts on target (0.05 m)")
    parser.add_argument("--threshold", type=float, default=3.0,
                        help="evaluation reward whose first crossing is timed (default 3.0, "
                             "the paper's)")
    parser.add_argument("--target", type=int, default=18,
                        help="ends out of the held-out episodes a run must reach to count "
                             "(default 18)")
    parser.add_argument("--out", default="runs/replicate", metavar="DIR",
                        help="output folder (default runs/replicate); finished parts in it "
                             "are kept and reused")
    smoke = parser.add_argument_group("shorter runs (for a check of the pipeline)")
    smoke.add_argument("--steps", type=int, default=None, help="agent steps per training run")
    smoke.add_argument("--time-limit", type=float, default=None,
                       help="episode time limit, s, in training and evaluation")
    smoke.add_argument("--select-episodes", type=int, default=None, metavar="N",
                       help="episodes per actor of the recipe's choice")
    smoke.add_argument("--refine-steps", type=int, default=None, metavar="N",
                       help="agent steps of the recipe's refinement stage")
    parser.add_argument("--no-refine", action="store_true",
                        help="the recipe's first stage and its choice only")


def main(args: argparse.Namespace) -> int:
    from ..replicate import replicate_command

    return replicate_command(args)
