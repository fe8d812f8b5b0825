"""Evaluation in a second process: the same training, the same evaluations, clear failures."""

from __future__ import annotations

import functools
from dataclasses import replace

import numpy as np
import pytest
import torch

from agent import TrainConfig, gym_env_factory, train
from agent.ddpg import Actor, DDPGConfig
from agent.parallel import (
    EvaluationError,
    EvalWorker,
    SerialEvaluator,
    actor_weights,
    run_episodes,
)
from agent.train import make_gym_env

torch.set_num_threads(1)
PENDULUM = gym_env_factory("Pendulum-v1")
CFG = TrainConfig(total_steps=300, eval_interval=100, eval_episodes=2, parallel_eval=False,
                  progress=False, tensorboard=False,
                  ddpg=DDPGConfig(hidden=(24, 16), warmup=64, batch_size=32, seed=4))


def test_parallel_evaluation_trains_identically(tmp_path):
    serial = train(PENDULUM, CFG, tmp_path / "serial")
    parallel = train(PENDULUM, replace(CFG, parallel_eval=True), tmp_path / "parallel")
    a, b = serial.agent.actor.state_dict(), parallel.agent.actor.state_dict()
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert [e.step for e in parallel.evaluations] == [100, 200, 300]
    assert [e.mean_reward for e in serial.evaluations] == [
        e.mean_reward for e in parallel.evaluations]
    assert serial.best_eval_reward == parallel.best_eval_reward


def test_worker_and_inline_evaluations_agree():
    torch.manual_seed(0)
    actor = Actor(3, 1, (8, 8))
    seeds = [3, 4]
    inline = SerialEvaluator(PENDULUM, 3, 1, (8, 8), seeds)
    worker = EvalWorker(PENDULUM, 3, 1, (8, 8), seeds)
    try:
        inline.submit(7, actor_weights(actor))
        worker.submit(7, actor_weights(actor))
        assert worker.busy
        [w] = worker.drain()
        [i] = inline.poll()
        assert not worker.busy and w.step == i.step == 7
        assert [e.reward for e in w.episodes] == [e.reward for e in i.episodes]
        assert all(e.truncated and not e.terminated and e.length == 200 for e in w.episodes)
    finally:
        worker.close()
        inline.close()


def test_run_episodes_is_deterministic_per_seed():
    env = PENDULUM()
    policy = lambda obs: np.array([np.tanh(obs[2])], np.float32)  # noqa: E731
    a = run_episodes(env, policy, [1, 2])
    b = run_episodes(env, policy, [2, 1])
    assert a[0].reward == b[1].reward and a[1].reward == b[0].reward != a[0].reward
    assert run_episodes(env, policy, [1], max_steps=5)[0].length == 5


def test_unpicklable_factory_refused():
    with pytest.raises(EvaluationError, match="picklable env factory"):
        EvalWorker(lambda: PENDULUM(), 3, 1, (8, 8), [0])


def test_worker_failure_is_reported(tmp_path):
    broken = functools.partial(make_gym_env, "NoSuchEnv-v0")
    with pytest.raises(EvaluationError, match="failed starting: .*NoSuchEnv"):
        train(PENDULUM, replace(CFG, parallel_eval=True), tmp_path, eval_env_fn=broken)
