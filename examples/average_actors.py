"""Make a policy file from kept actors' averaged weights, or from a checkpoint's target actor.

Two ways to smooth the actor a DDPG run ends with, to compare with its kept actors:
- the plain average of the weights of several kept actors of one run
  (``actor_step_*.pt``, all of one size), as stochastic weight averaging does;
- the run's target actor (the soft copy that follows the actor with rate tau), read
  from its ``checkpoint.pt``.
The result is an ordinary policy file for ``laelaps evaluate`` and ``laelaps select``.

Run: .venv/bin/python examples/average_actors.py OUT.pt runs/RUN/actor_step_*.pt
     .venv/bin/python examples/average_actors.py OUT.pt --target-of runs/RUN/checkpoint.pt
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import torch

from agent.checkpoint import CheckpointError, export_policy, load_policy, load_training_state
from agent.ddpg import Actor


def average(paths: list[Path]) -> tuple[Actor, dict]:
    """An actor whose weights are the mean of the policies' at ``paths`` (one size)."""
    policies = [load_policy(p) for p in paths]
    first = policies[0]
    sizes = {(p.actor.obs_dim, p.actor.act_dim, tuple(p.actor.hidden)) for p in policies}
    if len(sizes) != 1:
        raise CheckpointError(f"the actors differ in size ({sorted(sizes)}); expected one size")
    observations = {tuple(p.metadata.get("observation") or ()) for p in policies}
    if len(observations) != 1:
        raise CheckpointError("the actors observe different values; expected one observation")
    mean = {k: torch.zeros_like(v, dtype=torch.float64)
            for k, v in first.actor.state_dict().items()}
    for p in policies:
        for k, v in p.actor.state_dict().items():
            mean[k] += v.double()
    actor = Actor(first.actor.obs_dim, first.actor.act_dim, tuple(first.actor.hidden))
    actor.load_state_dict({k: (v / len(policies)).float() for k, v in mean.items()})
    meta = {"averaged_from": [str(p) for p in paths],
            "observation": list(observations.pop()) or None}
    return actor, meta


def target_actor(checkpoint: Path) -> tuple[Actor, dict]:
    """The target actor held in a training checkpoint."""
    payload, agent = load_training_state(checkpoint, ("actor_target",))
    hidden = tuple(agent["config"]["hidden"])
    actor = Actor(agent["obs_dim"], agent["act_dim"], hidden)
    actor.load_state_dict(agent["actor_target"])
    meta = {"target_of": str(checkpoint), "step": payload["loop"]["step"],
            "observation": payload.get("observation")}
    return actor, meta


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path, help="policy file to write (.pt)")
    parser.add_argument("actors", nargs="*", type=Path, help="kept actors to average")
    parser.add_argument("--target-of", type=Path, metavar="CHECKPOINT",
                        help="write this checkpoint's target actor instead")
    args = parser.parse_args(argv)
    if bool(args.actors) == (args.target_of is not None):
        print("error: give either actors to average or --target-of CHECKPOINT", file=sys.stderr)
        return 2
    try:
        actor, meta = (target_actor(args.target_of) if args.target_of is not None
                       else average(args.actors))
    except (CheckpointError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    export_policy(actor, args.out, {k: v for k, v in meta.items() if v is not None})
    print(args.out.resolve())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
