"""Experience collectors: each env steps as it would alone; training with several."""

from __future__ import annotations

import importlib.util
from dataclasses import replace

import numpy as np
import pytest
import torch

from agent import TrainConfig, gym_env_factory, train
from agent.checkpoint import load_checkpoint
from agent.collectors import OneEnv, make_collectors
from agent.ddpg import DDPG, DDPGConfig
from agent.logging import read_csv
from cosim import ConfigurationError

torch.set_num_threads(1)
#: Pendulum cut to 5-step episodes: several ends (with their resets) in a few steps.
SHORT_PENDULUM = gym_env_factory("Pendulum-v1", max_episode_steps=5)
PENDULUM = gym_env_factory("Pendulum-v1")
SMALL = TrainConfig(total_steps=400, eval_interval=100, eval_episodes=1, parallel_eval=False,
                    progress=False, tensorboard=False, collectors=2,
                    ddpg=DDPGConfig(hidden=(16, 16), warmup=64, batch_size=32, seed=5))
HAVE_RAY = importlib.util.find_spec("ray") is not None


@pytest.fixture(scope="module")
def ray_cluster():
    """A local Ray cluster of two workers, shared by this module's Ray tests."""
    if not HAVE_RAY:
        pytest.skip("Ray is not installed (pip install .[ray])")
    import ray

    ray.init(num_cpus=2, include_dashboard=False, logging_level="error", log_to_driver=False)
    yield
    ray.shutdown()


def _alone(seed: int, actions: np.ndarray) -> list:
    """One env stepped alone: the reference each collector's env must reproduce."""
    one = OneEnv(SHORT_PENDULUM())
    obs = [one.reset(seed=seed)[0]]
    steps = []
    for a in actions:
        one.step_async(a[None])
        steps.append(one.step_wait())
    one.close()
    return obs, steps


def test_each_collector_steps_as_its_env_alone():
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (12, 2, 1)).astype(np.float32)
    collectors = make_collectors(SHORT_PENDULUM, 2, "process")
    try:
        first = collectors.reset(seed=40)
        got = []
        for a in actions:
            collectors.step_async(a)
            got.append(collectors.step_wait())
    finally:
        collectors.close()
    for i in range(2):
        obs, alone = _alone(40 + i, actions[:, i])
        np.testing.assert_array_equal(first[i], obs[0])
        for mine, ref in zip(got, alone, strict=True):
            np.testing.assert_array_equal(mine.next_obs[i], ref.next_obs[0])
            np.testing.assert_array_equal(mine.obs[i], ref.obs[0])
            assert mine.rewards[i] == ref.rewards[0]
            assert mine.truncated[i] == ref.truncated[0]
    ends = [k for k, step in enumerate(got) if step.truncated[0]]
    assert ends == [4, 9]                 # 5-step episodes, reset in the same step
    assert not np.array_equal(got[4].next_obs[0], got[4].obs[0])


def test_one_noise_process_per_collector():
    agent = DDPG(3, 2, DDPGConfig(hidden=(8, 8), seed=1))
    agent.use_collectors(3)
    obs = np.zeros(3, np.float32)
    for _ in range(4):
        for i in range(3):
            agent.act(obs, explore=True, collector=i)
    states = [n.x.copy() for n in agent.noises]
    assert len(states) == 3 and not np.array_equal(states[0], states[1])
    agent.begin_episode(1)
    assert np.all(agent.noises[1].x == 0) and np.any(agent.noises[0].x != 0)
    again = DDPG(3, 2, DDPGConfig(hidden=(8, 8), seed=2))
    again.load_state_dict(agent.state_dict())
    assert len(again.noises) == 3
    for mine, theirs in zip(again.noises, agent.noises, strict=True):
        np.testing.assert_array_equal(mine.x, theirs.x)


def _eval_steps(run) -> list[int]:
    log = read_csv(run / "progress.csv")
    return [int(s) for s, r in zip(log["step"], log["eval_reward"], strict=True) if r == r]


def test_training_with_two_collectors(tmp_path):
    res = train(PENDULUM, SMALL, tmp_path / "run")
    assert res.steps == 400 and res.episodes == 2          # two envs, 200 steps each
    assert _eval_steps(tmp_path / "run") == [100, 200, 300, 400]
    payload = load_checkpoint(tmp_path / "run" / "checkpoint.pt")
    assert payload["env"] is None                  # the envs live in other processes
    assert payload["agent"]["buffer"]["size"] == 400
    assert len(payload["agent"]["more_noises"]) == 1
    # an odd count ends at the first multiple at or past total_steps
    odd = train(PENDULUM, replace(SMALL, collectors=3, total_steps=100, eval_interval=50),
                tmp_path / "odd")
    assert odd.steps == 102


def test_resume_with_other_collectors(tmp_path):
    one = replace(SMALL, collectors=1, total_steps=200)
    train(PENDULUM, one, tmp_path / "run")
    res = train(PENDULUM, replace(SMALL, total_steps=400), tmp_path / "run", resume=True)
    assert res.steps == 400
    assert _eval_steps(tmp_path / "run") == [100, 200, 300, 400]


def test_ray_collectors_train_as_the_processes_do(ray_cluster, tmp_path):
    """Ray actors step the same envs from the same seeds: the same transitions, weights."""
    config = replace(SMALL, total_steps=150, eval_interval=75)
    local = train(PENDULUM, config, tmp_path / "local")
    ray = train(PENDULUM, replace(config, collector_backend="ray"), tmp_path / "ray")
    for name, tensor in local.agent.actor.state_dict().items():
        assert torch.equal(tensor, ray.agent.actor.state_dict()[name]), name


def test_bad_collector_settings():
    with pytest.raises(ConfigurationError, match="collectors must be >= 1"):
        TrainConfig(collectors=0)
    with pytest.raises(ConfigurationError, match="collector_backend"):
        TrainConfig(collector_backend="threads")
    with pytest.raises(ConfigurationError, match="n >= 2"):
        make_collectors(PENDULUM, 1)
