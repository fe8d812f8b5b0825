"""Evaluate several kept actors acting together: their mean action, or the one a critic rates best.

Two ways to act with an ensemble of one run's actors, to compare with a single actor:
- ``--mode mean``: the element-wise mean of the actors' actions;
- ``--mode critic``: each actor proposes its action and the critic of a training
  checkpoint (``--critic RUN/checkpoint.pt``) picks the one with the largest Q value.
Neither changes the plant, the controller or the agent period: the ensemble is only
another ``obs -> action`` map, evaluated as ``laelaps evaluate`` evaluates a policy.

Run: .venv/bin/python examples/ensemble_actors.py SCENARIO ACTOR.pt ACTOR.pt ... \\
         [--mode critic --critic RUN/checkpoint.pt] [--episodes 50 --seed 200] [--out report.json]
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import torch

from agent.checkpoint import CheckpointError, Policy, load_training_state
from agent.ddpg import Critic
from cosim.errors import ConfigurationError
from cosim.files import write_atomic
from laelaps.cli import CliError
from laelaps.training import check_policy_fits, evaluate, scenario_env


class Ensemble:
    """``obs -> action`` of several policies: their mean, or the critic's favourite.

    Parameters
    ----------
    policies : sequence of Policy
        Actors of one observation and action size.
    critic : Critic, optional
        When given, the action of the policy with the largest ``critic(obs, action)``;
        else the mean of all the policies' actions.
    """

    def __init__(self, policies: Sequence[Policy], critic: Critic | None = None) -> None:
        if not policies:
            raise ConfigurationError("an ensemble needs at least one actor")
        self.policies, self.critic = list(policies), critic

    @torch.no_grad()
    def __call__(self, obs: np.ndarray) -> np.ndarray:
        actions = np.stack([p(obs) for p in self.policies])
        if self.critic is None:
            return actions.mean(axis=0).astype(np.float32)
        many = torch.from_numpy(np.repeat(np.asarray(obs, np.float32)[None], len(actions), 0))
        q = self.critic(many, torch.from_numpy(actions)).numpy().ravel()
        return actions[int(np.argmax(q))]


def load_critic(checkpoint: Path, obs_dim: int, act_dim: int) -> Critic:
    """The critic held in a DDPG training checkpoint, refused unless its sizes fit."""
    _, agent = load_training_state(checkpoint, ("critic",))
    if (agent["obs_dim"], agent["act_dim"]) != (obs_dim, act_dim):
        raise CheckpointError(
            f"the critic of {checkpoint} takes {agent['obs_dim']} observations and "
            f"{agent['act_dim']} actions; the actors have {obs_dim} and {act_dim}")
    critic = Critic(obs_dim, act_dim, tuple(agent["config"]["hidden"]))
    critic.load_state_dict(agent["critic"])
    return critic.eval()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", type=Path, help="scenario file of the task (TOML)")
    parser.add_argument("actors", nargs="+", type=Path, help="policy files (.pt)")
    parser.add_argument("--mode", choices=("mean", "critic"), default="mean")
    parser.add_argument("--critic", type=Path, metavar="CHECKPOINT",
                        help="training checkpoint whose critic picks (--mode critic)")
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--seed", type=int, default=0, help="seed of the first episode")
    parser.add_argument("--time-limit", type=float, default=None, help="s (default: the task's)")
    parser.add_argument("--start-jitter", type=float, default=0.21, help="s (default 0.21)")
    parser.add_argument("--out", type=Path, help="write the evaluation report here (JSON)")
    args = parser.parse_args(argv)
    if (args.mode == "critic") != (args.critic is not None):
        print("error: --mode critic needs --critic CHECKPOINT, and only it", file=sys.stderr)
        return 2
    if args.episodes < 1:
        print(f"error: --episodes must be >= 1, got {args.episodes}", file=sys.stderr)
        return 2
    try:
        _, env_fn = scenario_env(args.scenario, args.time_limit, args.start_jitter)
        policies = [check_policy_fits(str(a), env_fn.config)[0] for a in args.actors]
        critic = (load_critic(args.critic, policies[0].obs_dim, policies[0].act_dim)
                  if args.critic is not None else None)
        ensemble = Ensemble(policies, critic)
    except (CliError, ConfigurationError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    env = env_fn()
    try:
        report = evaluate(env, ensemble, range(args.seed, args.seed + args.episodes))
    finally:
        env.close()
    report.update(mode=args.mode, actors=[str(a) for a in args.actors],
                  critic=None if args.critic is None else str(args.critic),
                  scenario=str(args.scenario.resolve()), time_limit=env_fn.config.time_limit,
                  start_jitter=args.start_jitter)
    wins = [e for e in report["episode"] if e["success"]]
    low, high = report["success_interval"]
    print(f"{len(args.actors)} actors ({args.mode}): reached the end in {len(wins)} / "
          f"{report['episodes']} (95 % interval {low:.2f}-{high:.2f}), "
          f"{sum(e['drift'] is not None and abs(e['drift']) <= 0.05 for e in wins)} "
          "of them within 0.05 m")
    if args.out is not None:
        write_atomic(args.out, json.dumps(report, indent=1) + "\n")
        print(args.out.resolve())
    return 0


if __name__ == "__main__":
    sys.exit(main())
