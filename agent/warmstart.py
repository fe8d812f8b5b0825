"""Start a new training run's networks from a trained actor or another run's networks.

Two sources:

- a policy file (``init_policy``): the actor and its target start from its weights; the
  critic starts fresh;
- a training checkpoint (``init_checkpoint``): the actor, the critic and both targets
  start from the checkpoint's; the replay buffer, the optimisers, the noise and the
  counters start fresh, since the new run's task may differ (another reward, more
  observations).

Either source may observe fewer values than the new run, by name: the first layer of each
network gets a zero-weight input column for every value the source did not observe, so
that the networks compute exactly what they computed before until training moves those
weights. A source that observes a value the new run does not is refused. Sources written
before the observation became configurable do not record what they observe; those of
six values observe the paper's six (``agent.env.OBSERVED``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import torch

from .checkpoint import (
    CHECKPOINT_NAME,
    CheckpointError,
    check_sizes,
    load_policy,
    load_training_state,
)
from .ddpg import DDPG
from .env import OBSERVED

#: Name of the first layer's weight in each network's ``state_dict`` (the observation input).
FIRST_LAYER = {"actor": "net.0.weight", "critic": "obs_layer.0.weight"}
_NETWORKS = ("actor", "critic", "actor_target", "critic_target")


def widen_inputs(state: Mapping[str, torch.Tensor], key: str, have: Sequence[str],
                 want: Sequence[str]) -> dict[str, torch.Tensor]:
    """A copy of ``state`` whose layer ``key`` takes the observation ``want``.

    Parameters
    ----------
    state : mapping
        A network's ``state_dict``; ``state[key]`` has shape ``(units, len(have))``.
    key : str
        The weight of the layer that reads the observation.
    have, want : sequence of str
        Names of the values the source observes, and of those the new network observes,
        in their orders. Every name of ``have`` must be in ``want``.

    Returns
    -------
    dict
        The same tensors (copied), with ``state[key]`` of shape ``(units, len(want))``:
        the column of each name of ``have`` moved to its place in ``want``, and zeros in
        the columns of the names the source did not observe.

    Raises
    ------
    CheckpointError
        A name of ``have`` missing from ``want``, or a layer that does not read
        ``len(have)`` values.
    """
    missing = [name for name in have if name not in want]
    if missing:
        raise CheckpointError(
            f"the source observes {list(have)}, which this run does not all observe "
            f"(missing {missing}); this run observes {list(want)}")
    weight = state[key]
    if weight.ndim != 2 or weight.shape[1] != len(have):
        raise CheckpointError(
            f"layer {key} reads {tuple(weight.shape)[1:]} values, not the {len(have)} "
            f"named {list(have)}")
    out = {name: value.clone() for name, value in state.items()}
    wide = torch.zeros(weight.shape[0], len(want), dtype=weight.dtype)
    for column, name in enumerate(have):
        wide[:, list(want).index(name)] = weight[:, column]
    out[key] = wide
    return out


def source_observation(recorded: Sequence[str] | None, obs_dim: int, path: Path) -> tuple[str, ...]:
    """The names a source file observes: as it records them, else the paper's six."""
    if recorded is not None:
        names = tuple(str(name) for name in recorded)
        if len(names) != obs_dim:
            raise CheckpointError(
                f"{path} records {len(names)} observed values {list(names)} but its "
                f"networks read {obs_dim}")
        return names
    if obs_dim == len(OBSERVED):
        return OBSERVED
    raise CheckpointError(
        f"{path} does not record what it observes and reads {obs_dim} values; only files "
        f"of the paper's {len(OBSERVED)} ({', '.join(OBSERVED)}) can be read without it")


def start_from_policy(agent: DDPG, path: Path, names: Sequence[str] | None) -> None:
    """Load a policy file's actor into the agent's actor and actor target.

    ``names`` are the values the agent observes (``None``: an env without names, whose
    observation must then be the policy's, size for size).
    """
    policy = load_policy(path)
    check_sizes(f"init source {path}", (policy.obs_dim, policy.act_dim, tuple(policy.hidden)),
                agent.obs_dim if names is None else None, agent.act_dim, agent.config.hidden)
    state = policy.actor.state_dict()
    if names is not None:
        have = source_observation(policy.metadata.get("observation"), policy.obs_dim, path)
        state = widen_inputs(state, FIRST_LAYER["actor"], have, names)
    agent.actor.load_state_dict(state)
    agent.actor_target.load_state_dict(state)


def start_from_checkpoint(agent: DDPG, path: Path, names: Sequence[str] | None) -> None:
    """Load a training checkpoint's four networks into the agent (nothing else).

    ``path`` is a ``checkpoint.pt`` or a run folder holding one. ``names`` as in
    :func:`start_from_policy`.
    """
    path = Path(path)
    if path.is_dir():
        path = path / CHECKPOINT_NAME
    payload, state = load_training_state(path, ("obs_dim", "act_dim", "config", *_NETWORKS))
    obs_dim = int(state["obs_dim"])
    check_sizes(f"init source {path}", (obs_dim, state["act_dim"], state["config"]["hidden"]),
                agent.obs_dim if names is None else None, agent.act_dim, agent.config.hidden)
    have = None if names is None else source_observation(payload.get("observation"),
                                                         obs_dim, path)
    for network in _NETWORKS:
        weights: Any = state[network]
        if names is not None:
            first = FIRST_LAYER[network.removesuffix("_target")]
            weights = widen_inputs(weights, first, have, names)
        getattr(agent, network).load_state_dict(weights)

