"""DDPG pieces: networks, soft update, noise, replay, clipping, Bellman targets."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from agent.ddpg import (
    DDPG,
    Actor,
    Critic,
    DDPGConfig,
    GaussianNoise,
    OUNoise,
    ReplayBuffer,
    soft_update,
)
from cosim import ConfigurationError

torch.set_num_threads(1)
SMALL = DDPGConfig(hidden=(32, 24), batch_size=16, warmup=16, buffer_size=100, seed=7)


def test_paper_defaults():
    c = DDPGConfig()
    assert c.hidden == (500, 400)
    assert (c.actor_lr, c.critic_lr, c.gamma, c.tau) == (1e-4, 1e-4, 0.99, 0.001)
    assert (c.batch_size, c.buffer_size, c.warmup) == (128, 10_000, 300)
    assert (c.noise, c.ou_theta, c.ou_sigma, c.updates_per_step) == ("ou", 0.15, 0.2, 1)


def test_network_shapes_and_ranges():
    actor, critic = Actor(6, 8, (500, 400)), Critic(6, 8, (500, 400))
    assert [m.weight.shape for m in actor.net if isinstance(m, torch.nn.Linear)] == [
        (500, 6), (400, 500), (8, 400)]
    assert critic.obs_layer[0].weight.shape == (500, 6)
    assert critic.out[0].weight.shape == (400, 508)      # action joined after layer 1
    obs = torch.randn(5, 6) * 100.0
    a = actor(obs)
    assert a.shape == (5, 8) and bool((a.abs() <= 1.0).all())
    assert critic(obs, a).shape == (5,)
    assert actor(obs[0]).shape == (8,)


def test_soft_update_is_polyak_average():
    torch.manual_seed(0)
    src, dst = Actor(3, 2, (4, 4)), Actor(3, 2, (4, 4))
    before = [p.clone() for p in dst.parameters()]
    soft_update(dst, src, 0.25)
    for b, s, d in zip(before, src.parameters(), dst.parameters(), strict=True):
        torch.testing.assert_close(d, 0.25 * s + 0.75 * b)
    soft_update(dst, src, 1.0)
    for s, d in zip(src.parameters(), dst.parameters(), strict=True):
        assert torch.equal(s, d)


def test_ou_noise_statistics():
    theta, sigma = 0.15, 0.2
    noise = OUNoise(2, np.random.default_rng(1), theta, sigma)
    x = np.array([noise.sample() for _ in range(100_000)])[1_000:]   # drop the transient
    stationary_sd = sigma / np.sqrt(theta * (2.0 - theta))           # AR(1) with dt = 1
    assert abs(x.mean()) < 0.03
    np.testing.assert_allclose(x.std(axis=0), stationary_sd, rtol=0.05)
    lag1 = np.corrcoef(x[:-1, 0], x[1:, 0])[0, 1]
    assert lag1 == pytest.approx(1.0 - theta, abs=0.02)
    noise.reset()
    np.testing.assert_array_equal(noise.x, [0.0, 0.0])


def test_gaussian_noise_is_uncorrelated():
    noise = GaussianNoise(1, np.random.default_rng(2), sigma=0.1)
    x = np.array([noise.sample()[0] for _ in range(20_000)])
    assert x.std() == pytest.approx(0.1, rel=0.05)
    assert abs(np.corrcoef(x[:-1], x[1:])[0, 1]) < 0.03


def test_replay_buffer_wraps_around():
    buf = ReplayBuffer(5, obs_dim=1, act_dim=1)
    for i in range(7):
        buf.add(np.array([i]), np.array([0.1 * i]), float(i), np.array([i + 1]), i == 6)
    assert len(buf) == 5 and buf.pos == 2
    np.testing.assert_array_equal(buf.reward, [5, 6, 2, 3, 4])   # 0 and 1 overwritten
    np.testing.assert_array_equal(buf.terminated, [0, 1, 0, 0, 0])
    batch = buf.sample(200, np.random.default_rng(0))
    assert set(batch["reward"].tolist()) == {2.0, 3.0, 4.0, 5.0, 6.0}
    np.testing.assert_array_equal(batch["next_obs"][:, 0], batch["reward"] + 1)


def test_actions_clipped_after_noise_and_before_storing():
    cfg = DDPGConfig(hidden=(8, 8), ou_sigma=50.0, noise="gaussian", seed=0)
    agent = DDPG(3, 4, cfg)
    actions = np.array([agent.act(np.zeros(3), explore=True) for _ in range(200)])
    assert actions.min() == -1.0 and actions.max() == 1.0        # noise saturates both ends
    agent.observe(np.zeros(3), np.array([5.0, -5.0, 0.5, 1.0]), 0.0, np.zeros(3), False)
    np.testing.assert_array_equal(agent.buffer.action[0], [1.0, -1.0, 0.5, 1.0])
    plain = agent.act(np.zeros(3), explore=False)
    assert np.array_equal(plain, agent.act(np.zeros(3), explore=False))   # deterministic


def test_bellman_targets_terminated_vs_truncated():
    agent = DDPG(2, 1, SMALL)
    nxt = torch.tensor([[0.5, -0.2], [0.5, -0.2]])
    batch = {"obs": torch.zeros(2, 2), "action": torch.zeros(2, 1),
             "reward": torch.tensor([1.5, 1.5]), "next_obs": nxt,
             "terminated": torch.tensor([1.0, 0.0])}     # row 2: truncated (not terminal)
    y = agent.critic_target_values(batch)
    with torch.no_grad():
        q_next = agent.critic_target(nxt, agent.actor_target(nxt))
    assert float(y[0]) == pytest.approx(1.5)              # no bootstrap at a terminal state
    assert float(y[1]) == pytest.approx(1.5 + 0.99 * float(q_next[1]))
    assert abs(float(q_next[1])) > 1e-4                    # the bootstrap term is really there


def test_update_lowers_critic_loss_on_fixed_batch():
    cfg = DDPGConfig(hidden=(64, 64), critic_lr=1e-3, actor_lr=1e-4, batch_size=32, seed=3)
    agent = DDPG(3, 1, cfg)
    g = torch.Generator().manual_seed(0)
    obs, action = torch.randn(32, 3, generator=g), torch.rand(32, 1, generator=g) * 2 - 1
    batch = {"obs": obs, "action": action, "reward": 3.0 * obs[:, 0] - 2.0 * action[:, 0],
             "next_obs": torch.randn(32, 3, generator=g), "terminated": torch.ones(32)}
    losses = [agent.update(batch)["critic_loss"] for _ in range(150)]
    assert losses[-1] < 0.05 * losses[0]
    assert agent.updates == 150


def test_warmup_gates_learning():
    agent = DDPG(2, 1, SMALL)
    for i in range(15):
        agent.observe(np.zeros(2), np.zeros(1), 0.0, np.zeros(2), False)
        assert agent.step() is None, i
    agent.observe(np.zeros(2), np.zeros(1), 0.0, np.zeros(2), False)
    assert set(agent.step()) == {"critic_loss", "actor_loss", "q_mean"}


def test_uniform_warmup_actions_then_policy():
    agent = DDPG(2, 3, DDPGConfig(hidden=(8, 8), warmup=10, batch_size=4,
                                  warmup_actions="uniform", ou_sigma=0.0))
    a = np.array([agent.act(np.zeros(2), explore=True) for _ in range(500)])
    assert a.min() < -0.9 and a.max() > 0.9          # uniform in [-1, 1]
    for _ in range(10):
        agent.observe(np.zeros(2), np.zeros(3), 0.0, np.zeros(2), False)
    np.testing.assert_array_equal(agent.act(np.zeros(2), explore=True),
                                  agent.act(np.zeros(2), explore=False))  # sigma 0: the actor


def test_state_dict_round_trip_continues_identically():
    a, b = DDPG(2, 1, SMALL), DDPG(2, 1, DDPGConfig(**{**SMALL.to_dict(), "seed": 99}))
    rng = np.random.default_rng(0)
    for _ in range(40):
        a.observe(rng.normal(size=2), a.act(rng.normal(size=2), True), 1.0,
                  rng.normal(size=2), False)
        a.step()
    b.load_state_dict(a.state_dict())
    obs = np.array([0.3, -0.1])
    assert np.array_equal(a.act(obs, True), b.act(obs, True))
    assert a.update() == b.update()


@pytest.mark.parametrize(("kwargs", "word"), [
    ({"hidden": (500,)}, "hidden"), ({"tau": 0.0}, "tau"), ({"gamma": 1.5}, "gamma"),
    ({"noise": "pink"}, "noise"), ({"batch_size": 200, "buffer_size": 100}, "batch_size"),
    ({"warmup": 20_000}, "warmup"), ({"actor_lr": float("nan")}, "actor_lr"),
])
def test_bad_settings_are_refused(kwargs, word):
    with pytest.raises(ConfigurationError, match=word):
        DDPGConfig(**kwargs)
    with pytest.raises(ConfigurationError, match="no setting"):
        DDPGConfig.from_dict({"learning_rate": 1.0})
