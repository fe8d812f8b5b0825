"""Starting a run's networks from another run: widened inputs, refusals, the loop's use."""

from __future__ import annotations

import functools
from dataclasses import replace

import gymnasium as gym
import numpy as np
import pytest
import torch

from agent import CheckpointError, TrainConfig, UnitActions, train
from agent.checkpoint import load_checkpoint
from agent.ddpg import DDPG, DDPGConfig
from agent.env import OBSERVED
from agent.warmstart import (
    FIRST_LAYER,
    source_observation,
    start_from_checkpoint,
    start_from_policy,
    widen_inputs,
)

torch.set_num_threads(1)
PENDULUM_NAMES = ("cos", "sin", "w")
SMALL = TrainConfig(total_steps=200, eval_interval=100, eval_episodes=1, parallel_eval=False,
                    progress=False, tensorboard=False,
                    ddpg=DDPGConfig(hidden=(24, 16), warmup=64, batch_size=32, seed=3))


class NamedPendulum(gym.ObservationWrapper):
    """Pendulum-v1 observing the values ``names`` (of cos, sin, w and a constant ``bias``)."""

    def __init__(self, names: tuple[str, ...], bias: float = 0.7):
        super().__init__(UnitActions(gym.make("Pendulum-v1")))
        self.observation_names, self.bias = names, bias
        self.observation_space = gym.spaces.Box(-10.0, 10.0, (len(names),), np.float32)

    def observation(self, obs):
        values = dict(zip(PENDULUM_NAMES, obs, strict=True), bias=self.bias)
        return np.array([values[n] for n in self.observation_names], np.float32)


def named(names, bias=0.7):
    return functools.partial(NamedPendulum, tuple(names), bias)


def test_widened_layer_moves_columns_and_adds_zero_ones():
    net = torch.nn.Linear(3, 4)
    wide = widen_inputs(net.state_dict(), "weight", ("a", "b", "c"), ("c", "x", "a", "b"))
    w = net.weight.detach()
    np.testing.assert_array_equal(wide["weight"].numpy(),
                                  torch.stack([w[:, 2], torch.zeros(4), w[:, 0], w[:, 1]], 1))
    np.testing.assert_array_equal(wide["bias"].numpy(), net.bias.detach().numpy())
    assert net.weight.shape == (4, 3)              # the source is not changed


@pytest.mark.parametrize("have, want, match", [
    (("a", "b", "c"), ("a", "b"), r"missing \['c'\]"),
    (("a", "b"), ("a", "b", "c"), "reads \\(3,\\) values, not the 2"),
])
def test_widening_refuses_what_does_not_fit(have, want, match):
    with pytest.raises(CheckpointError, match=match):
        widen_inputs(torch.nn.Linear(3, 4).state_dict(), "weight", have, want)


def test_files_without_names_observe_the_papers_six(tmp_path):
    assert source_observation(None, 6, tmp_path) == OBSERVED
    assert source_observation(["y", "x"], 2, tmp_path) == ("y", "x")
    with pytest.raises(CheckpointError, match="does not record what it observes"):
        source_observation(None, 8, tmp_path)
    with pytest.raises(CheckpointError, match="records 1 observed values"):
        source_observation(["x"], 2, tmp_path)


def test_checkpoint_networks_carry_over_to_a_wider_observation(tmp_path):
    first = train(named(PENDULUM_NAMES), SMALL, tmp_path / "first")
    payload = load_checkpoint(tmp_path / "first" / "checkpoint.pt")
    assert payload["observation"] == list(PENDULUM_NAMES)   # recorded for later runs
    wider = ("w", "bias", "cos", "sin")
    agent = DDPG(4, 1, SMALL.ddpg)
    start_from_checkpoint(agent, tmp_path / "first", wider)   # a run folder will do
    rng = np.random.default_rng(0)
    obs = rng.uniform(-1, 1, (5, 3)).astype(np.float32)
    act = rng.uniform(-1, 1, (5, 1)).astype(np.float32)
    for bias in (0.0, 5.0):          # the new input has no weight yet
        wide = np.column_stack([obs[:, 2], np.full(5, bias), obs[:, 0], obs[:, 1]])
        wide = torch.from_numpy(wide.astype(np.float32))
        with torch.no_grad():
            for net in ("actor", "actor_target"):
                np.testing.assert_allclose(getattr(agent, net)(wide).numpy(),
                                           getattr(first.agent, net)(torch.from_numpy(obs)),
                                           rtol=1e-6, atol=1e-6)
            for net in ("critic", "critic_target"):
                np.testing.assert_allclose(
                    getattr(agent, net)(wide, torch.from_numpy(act)).numpy(),
                    getattr(first.agent, net)(torch.from_numpy(obs), torch.from_numpy(act)),
                    rtol=1e-6, atol=1e-6)
    assert len(agent.buffer) == 0 and agent.updates == 0    # only the networks come along
    assert agent.critic.state_dict()[FIRST_LAYER["critic"]].shape == (24, 4)


def test_a_run_started_from_a_checkpoint_trains_on_with_the_new_input(tmp_path):
    train(named(PENDULUM_NAMES), SMALL, tmp_path / "first")
    config = replace(SMALL, total_steps=150, init_checkpoint=str(tmp_path / "first"),
                     ddpg=replace(SMALL.ddpg, seed=4))
    res = train(named(("cos", "sin", "w", "bias")), config, tmp_path / "second")
    column = res.agent.critic.state_dict()["obs_layer.0.weight"][:, 3]
    assert torch.any(column != 0)            # it learns what the new value is worth


def test_both_sources_give_the_checkpoints_critic_and_the_policys_actor(tmp_path):
    first = train(named(PENDULUM_NAMES), SMALL, tmp_path / "first")
    other = train(named(PENDULUM_NAMES), replace(SMALL, ddpg=replace(SMALL.ddpg, seed=9)),
                  tmp_path / "other")
    agent = DDPG(3, 1, SMALL.ddpg)
    start_from_checkpoint(agent, tmp_path / "first", PENDULUM_NAMES)
    start_from_policy(agent, other.latest_actor, PENDULUM_NAMES)
    config = replace(SMALL, total_steps=1, eval_interval=1, init_checkpoint=str(tmp_path / "first"),
                     init_policy=str(other.latest_actor),
                     ddpg=replace(SMALL.ddpg, actor_delay=10, warmup=10))
    res = train(named(PENDULUM_NAMES), config, tmp_path / "both")
    obs = torch.tensor([[0.3, -0.9, 1.5]])
    act = torch.tensor([[0.2]])
    with torch.no_grad():      # one step, before any gradient step: the loaded networks
        assert torch.equal(res.agent.actor(obs), agent.actor(obs))
        assert not torch.equal(res.agent.actor(obs), first.agent.actor(obs))
        assert torch.equal(res.agent.critic(obs, act), first.agent.critic(obs, act))
        assert torch.equal(res.agent.critic_target(obs, act), agent.critic_target(obs, act))


def test_sources_that_observe_more_or_other_sizes_are_refused(tmp_path):
    first = train(named(("cos", "sin", "w", "bias")), SMALL, tmp_path / "first")
    narrow = DDPG(3, 1, SMALL.ddpg)
    with pytest.raises(CheckpointError, match=r"missing \['bias'\]"):
        start_from_checkpoint(narrow, tmp_path / "first", PENDULUM_NAMES)
    with pytest.raises(CheckpointError, match=r"missing \['bias'\]"):
        start_from_policy(narrow, first.latest_actor, PENDULUM_NAMES)
    other = DDPG(4, 1, replace(SMALL.ddpg, hidden=(8, 8)))
    with pytest.raises(CheckpointError, match=r"hidden \[24, 16\].*needs.*hidden \[8, 8\]"):
        start_from_checkpoint(other, tmp_path / "first", ("cos", "sin", "w", "bias"))
    with pytest.raises(CheckpointError, match="checkpoint"):
        start_from_checkpoint(narrow, first.latest_actor, PENDULUM_NAMES)


def test_policy_of_fewer_values_starts_a_wider_actor(tmp_path):
    first = train(named(PENDULUM_NAMES), SMALL, tmp_path / "first")
    agent = DDPG(4, 1, SMALL.ddpg)
    start_from_policy(agent, first.latest_actor, ("cos", "sin", "w", "bias"))
    obs = np.array([[0.3, -0.2, 1.5]], np.float32)
    with torch.no_grad():
        np.testing.assert_allclose(
            agent.actor(torch.from_numpy(np.append(obs, [[9.0]], 1).astype(np.float32))).numpy(),
            first.agent.actor(torch.from_numpy(obs)).numpy(), rtol=1e-6, atol=1e-6)
