"""``laelaps train SCENARIO``: train DDPG on a scenario's task."""

from __future__ import annotations

import argparse

from ..options import add_settings_option
from ..training import TRAIN_OUT

NAME = "train"
HELP = "train DDPG on a scenario's task (checkpoints, logs, best/latest actor)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    # defaults are TrainConfig's; not imported here so that the parser never loads torch
    parser.add_argument("scenario", metavar="SCENARIO", help="scenario file of the task (TOML)")
    parser.add_argument("--out", metavar="DIR", default=None,
                        help=f"run folder (default: {TRAIN_OUT}/train-<scenario>)")
    parser.add_argument("--resume", action="store_true",
                        help="continue from the run folder's checkpoint after a kill")
    parser.add_argument("--steps", type=int, default=None,
                        help="agent steps to train for (default 5000)")
    parser.add_argument("--eval-interval", type=int, default=None,
                        help="agent steps between evaluations (default 500)")
    parser.add_argument("--seed", type=int, default=None,
                        help="training seed (default 0; with --resume: the run's own)")
    parser.add_argument("--time-limit", type=float, default=None,
                        help="episode time limit, s (default: the scenario's [task] "
                             "time_limit, else 30)")
    parser.add_argument("--serial", action="store_true",
                        help="evaluate in the training process instead of a second one "
                             "(with --resume: the run's own unless given)")
    parser.add_argument("--start-jitter", type=float, default=None, metavar="S",
                        help="seeded random start of training episodes, 0..S s of neutral "
                             "trotting (default: the scenario's [task] start_jitter, else 0: "
                             "every episode from the same state)")
    parser.add_argument("--init-policy", metavar="POLICY", default=None,
                        help="start the actor from this policy file (refine a trained one)")
    parser.add_argument("--init-checkpoint", metavar="RUN", default=None,
                        help="start actor, critic and targets from this run folder's (or "
                             "checkpoint file's) networks, with a fresh replay buffer: for a "
                             "changed task; values the run did not observe get zero weights; "
                             "with --init-policy: the critic from here, the actor from there")
    parser.add_argument("--actor-delay", type=int, default=None, metavar="N",
                        help="critic-only gradient steps before the actor learns (default 0; "
                             "with --resume: the run's own)")
    parser.add_argument("--noise-sigma", type=float, default=None, metavar="SIGMA",
                        help="exploration noise scale in action units (default 0.2, the "
                             "paper's; smaller when refining a trained actor; with --resume: "
                             "the run's own unless given)")
    parser.add_argument("--keep-actors", action="store_true",
                        help="also keep the actor of every evaluation (actor_step_NNNNNN.pt; "
                             "with --resume: the run's own unless given)")
    parser.add_argument("--buffer-size", type=int, default=None, metavar="N",
                        help="replay buffer capacity, transitions (default 10000, the "
                             "paper's; with --resume: the run's own unless given)")
    parser.add_argument("--batch-size", type=int, default=None, metavar="N",
                        help="mini-batch of each gradient step (default 128, the paper's; "
                             "with --resume: the run's own unless given)")
    parser.add_argument("--updates-per-step", type=int, default=None, metavar="N",
                        help="gradient steps per agent step (default 1, the paper's; with "
                             "--resume: the run's own unless given)")
    add_settings_option(parser)




def main(args: argparse.Namespace) -> int:
    from ..training import train_command

    return train_command(args)
