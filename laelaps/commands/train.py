"""``laelaps train SCENARIO``: train DDPG on a scenario's task."""

from __future__ import annotations

import argparse
from dataclasses import fields

from agent.config import NOISE_KINDS, WARMUP_ACTIONS, DDPGConfig, TrainConfig

from ..options import add_settings_option
from ..training import DDPG_FLAGS, TRAIN_OUT

TRAIN = TrainConfig()

NAME = "train"
HELP = "train DDPG on a scenario's task (checkpoints, logs, best/latest actor)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    # the defaults are TrainConfig's and DDPGConfig's (agent.config: no torch)
    parser.add_argument("scenario", metavar="SCENARIO", help="scenario file of the task (TOML)")
    parser.add_argument("--out", metavar="DIR", default=None,
                        help=f"run folder (default: a new {TRAIN_OUT}/train-<scenario>-<time>; "
                             f"--resume needs it)")
    parser.add_argument("--resume", action="store_true",
                        help="continue from the run folder's checkpoint after a kill")
    parser.add_argument("--steps", type=int, default=None,
                        help=f"agent steps to train for (default {TRAIN.total_steps}; with "
                             f"--resume: the run's own)")
    parser.add_argument("--eval-interval", type=int, default=None,
                        help=f"agent steps between evaluations (default {TRAIN.eval_interval}; "
                             f"with --resume: the run's own)")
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
    parser.add_argument("--keep-actors", action="store_true",
                        help="also keep the actor of every evaluation (actor_step_NNNNNN.pt; "
                             "with --resume: the run's own unless given)")
    parser.add_argument("--no-recipe", action="store_true",
                        help="ignore the file's [train] table: the paper's DDPG settings on the "
                             "file's own task and plant, no choice of a policy")
    parser.add_argument("--learner", choices=("ddpg", "td3", "sac"), default=None,
                        help="ddpg (ours, the paper's), or Stable-Baselines3's td3 or sac on the "
                             "same settings where they have them (default: the [train] "
                             "table's, else ddpg)")
    parser.add_argument("--select-episodes", type=int, default=None, metavar="N",
                        help="episodes per actor of the recipe's choice of the shipped "
                             "actor (default: the [train.select] table's; 0: no choice)")
    parser.add_argument("--refine-steps", type=int, default=None, metavar="N",
                        help="agent steps of the recipe's refinement stage (default: the "
                             "[train.refine] table's)")
    parser.add_argument("--no-refine", action="store_true",
                        help="stop after the recipe's first stage and its choice")
    parser.add_argument("--collectors", type=int, default=None, metavar="N",
                        help="environments stepped at once, in other processes, while the "
                             "learner updates here (default 1; with --resume: the run's own "
                             "unless given)")
    parser.add_argument("--ray", nargs="?", const="local", default=None, metavar="ADDRESS",
                        help="run the collectors as Ray actors: on a local cluster started "
                             "for the run (--ray alone), or on the cluster at ADDRESS "
                             "(--ray=auto, --ray=ray://host:10001); needs pip install .[ray]")
    add_ddpg_options(parser)
    add_settings_option(parser)


def add_ddpg_options(parser: argparse.ArgumentParser) -> None:
    """One flag per DDPG setting of :data:`DDPG_FLAGS`, typed and defaulted by DDPGConfig.

    Every flag defaults to None (not given): a new run takes DDPGConfig's default, a
    resumed one its own setting.
    """
    group = parser.add_argument_group("DDPG settings (default: the paper's; with --resume: "
                                      "the run's own unless given)")
    defaults = DDPGConfig()
    for f in fields(DDPGConfig):
        if f.name not in DDPG_FLAGS:
            continue
        flag, what = DDPG_FLAGS[f.name]
        default = getattr(defaults, f.name)
        kwargs: dict = {"dest": f"ddpg_{f.name}", "default": None}
        if isinstance(default, tuple):
            kwargs.update(type=int, nargs=len(default), metavar="N")
            shown = " ".join(map(str, default))
        elif isinstance(default, str):
            kwargs.update(choices={"noise": NOISE_KINDS, "warmup_actions": WARMUP_ACTIONS}[f.name])
            shown = default
        else:
            kwargs.update(type=type(default), metavar=flag.split("-")[-1].upper())
            shown = f"{default:g}"
        group.add_argument(f"--{flag}", help=f"{what} (default {shown})", **kwargs)


def main(args: argparse.Namespace) -> int:
    from ..training import train_command

    return train_command(args)
