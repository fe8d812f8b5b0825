"""The training loop: transitions stored, resume equality, refusals, logs, exported actors."""

from __future__ import annotations

import functools
from dataclasses import replace

import gymnasium as gym
import numpy as np
import pytest
import torch

from agent import CheckpointError, TrainConfig, UnitActions, gym_env_factory, load_policy, train
from agent.checkpoint import save_checkpoint
from agent.ddpg import DDPGConfig
from agent.logging import CSV_COLUMNS, read_csv
from cosim import ConfigurationError

torch.set_num_threads(1)
PENDULUM = gym_env_factory("Pendulum-v1")
SMALL = TrainConfig(total_steps=400, eval_interval=150, eval_episodes=1, parallel_eval=False,
                    progress=False, tensorboard=False,
                    ddpg=DDPGConfig(hidden=(24, 16), warmup=64, batch_size=32, seed=11))


class TallyEnv(gym.Env):
    """Episode k lasts 3 steps: it terminates (odd k) or is truncated (even k).

    Observation = [step in episode, episode index]; reward = step in episode.
    """

    observation_space = gym.spaces.Box(-np.inf, np.inf, (2,), np.float32)
    action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)

    def __init__(self):
        self.k, self.t = -1, 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.k, self.t = self.k + 1, 0
        return np.array([0.0, self.k], np.float32), {}

    def step(self, action):
        self.t += 1
        end = self.t == 3
        return (np.array([self.t, self.k], np.float32), float(self.t), end and self.k % 2 == 1,
                end and self.k % 2 == 0, {})


def test_terminated_and_truncated_kept_apart(tmp_path):
    cfg = replace(SMALL, total_steps=12, eval_interval=100, eval_seed=0,
                  ddpg=replace(SMALL.ddpg, warmup=100, batch_size=8))
    res = train(TallyEnv, cfg, tmp_path)
    buf = res.agent.buffer
    assert len(buf) == 12 and res.episodes == 4
    ends = buf.next_obs[:12, 0] == 3
    np.testing.assert_array_equal(buf.terminated[:12][ends], [0, 1, 0, 1])   # k = 0, 1, 2, 3
    assert not buf.terminated[:12][~ends].any()
    np.testing.assert_array_equal(buf.reward[:12], np.tile([1, 2, 3], 4))
    np.testing.assert_array_equal(buf.obs[3, :], [0, 1])       # a reset started episode 1
    assert np.all(np.abs(buf.action[:12]) <= 1.0)


def test_resume_continues_bit_for_bit(tmp_path):
    whole = train(PENDULUM, SMALL, tmp_path / "whole")
    first = train(PENDULUM, replace(SMALL, total_steps=300), tmp_path / "split")
    assert first.steps == 300
    rest = train(PENDULUM, SMALL, tmp_path / "split", resume=True)
    assert (rest.steps, rest.episodes) == (whole.steps, whole.episodes)
    for name in ("actor", "critic", "actor_target", "critic_target"):
        a, b = getattr(whole.agent, name).state_dict(), getattr(rest.agent, name).state_dict()
        assert all(torch.equal(a[k], b[k]) for k in a), name
    assert rest.agent.rng.bit_generator.state == whole.agent.rng.bit_generator.state
    np.testing.assert_array_equal(whole.agent.buffer.obs, rest.agent.buffer.obs)
    assert rest.last_eval_reward == whole.last_eval_reward
    a, b = read_csv(tmp_path / "whole/progress.csv"), read_csv(tmp_path / "split/progress.csv")
    for col in ("step", "episode", "episode_reward", "eval_reward"):
        np.testing.assert_array_equal(a[col], b[col])


def test_resume_without_env_state_starts_a_fresh_episode(tmp_path):
    cfg = replace(SMALL, save_env_state=False)
    train(PENDULUM, replace(cfg, total_steps=150), tmp_path)
    res = train(PENDULUM, cfg, tmp_path, resume=True)
    assert res.steps == 400
    # 150 steps: episode 0 unfinished at the checkpoint; a new one began at step 150,
    # so episodes end at steps 350 (and the run stops at 400).
    steps = [s for s, r in zip(*(read_csv(tmp_path / "progress.csv")[c]
                                 for c in ("step", "episode_reward")), strict=True)
             if not np.isnan(r)]
    assert steps == [350.0]


def test_resume_after_kill_replays_at_most_one_interval(tmp_path):
    """A run killed between checkpoints: the newest checkpoint is at most one interval old."""
    train(PENDULUM, replace(SMALL, total_steps=300), tmp_path)
    # what a kill at step ~420 of a 600-step run leaves: the step-300 checkpoint
    res = train(PENDULUM, replace(SMALL, total_steps=450), tmp_path, resume=True)
    assert res.steps == 450
    rows = read_csv(tmp_path / "progress.csv")
    assert rows["step"] == sorted(rows["step"])   # no duplicated stretch in the log


def test_existing_run_needs_resume_and_same_settings(tmp_path):
    train(PENDULUM, replace(SMALL, total_steps=150), tmp_path)
    with pytest.raises(CheckpointError, match="resume=True"):
        train(PENDULUM, SMALL, tmp_path)
    with pytest.raises(CheckpointError, match=r"eval_interval \(150 there, 100 here\)"):
        train(PENDULUM, replace(SMALL, eval_interval=100), tmp_path, resume=True)
    with pytest.raises(CheckpointError, match="ddpg.tau"):
        train(PENDULUM, replace(SMALL, ddpg=replace(SMALL.ddpg, tau=0.01)), tmp_path,
              resume=True)
    with pytest.raises(CheckpointError, match=r"hidden \[24, 16\].*hidden \[32, 16\]"):
        train(PENDULUM, replace(SMALL, ddpg=replace(SMALL.ddpg, hidden=(32, 16))), tmp_path,
              resume=True)
    with pytest.raises(CheckpointError, match="obs_dim 3, act_dim 1.*obs_dim 2, act_dim 1"):
        train(TallyEnv, SMALL, tmp_path, resume=True)


def test_corrupt_checkpoint_refused_on_resume(tmp_path):
    train(PENDULUM, replace(SMALL, total_steps=150), tmp_path)
    ckpt = tmp_path / "checkpoint.pt"
    ckpt.write_bytes(ckpt.read_bytes()[:-10])
    with pytest.raises(CheckpointError, match="corrupt or truncated"):
        train(PENDULUM, SMALL, tmp_path, resume=True)
    save_checkpoint(ckpt, {"nothing": 1})
    with pytest.raises(CheckpointError, match="not a DDPG training checkpoint"):
        train(PENDULUM, SMALL, tmp_path, resume=True)


def test_resume_without_checkpoint_starts_clean(tmp_path):
    (tmp_path / "progress.csv").write_text("step,episode\n999,3\n")   # left by a killed run
    res = train(PENDULUM, replace(SMALL, total_steps=200), tmp_path, resume=True)
    assert res.steps == 200
    assert 999.0 not in read_csv(tmp_path / "progress.csv")["step"]


def test_logs_and_exported_actors(tmp_path):
    res = train(PENDULUM, replace(SMALL, tensorboard=True), tmp_path)
    rows = read_csv(tmp_path / "progress.csv")
    assert tuple(rows) == CSV_COLUMNS
    evals = [s for s, r in zip(rows["step"], rows["eval_reward"], strict=True) if r == r]
    assert evals == [150.0, 300.0, 400.0]
    assert sum(r == r for r in rows["episode_reward"]) == res.episodes == 2
    assert all(v > 0 for v in rows["steps_per_s"] if v == v)
    assert any(p.name.startswith("events.out.tfevents") for p in (tmp_path / "tensorboard")
               .iterdir())
    best = load_policy(res.best_actor)
    assert best.metadata["eval_reward"] == res.best_eval_reward
    assert res.best_eval_reward == pytest.approx(max(r for r in rows["eval_reward"] if r == r),
                                                 rel=1e-9)
    latest = load_policy(res.latest_actor)
    obs = np.array([1.0, 0.0, 0.5], np.float32)
    with torch.no_grad():
        np.testing.assert_array_equal(latest(obs), res.agent.actor(torch.from_numpy(obs)))


def test_env_must_act_in_unit_box(tmp_path):
    with pytest.raises(ConfigurationError, match="UnitActions"):
        train(functools.partial(gym.make, "Pendulum-v1"), SMALL, tmp_path)


def test_unit_actions_map_linearly():
    env = UnitActions(gym.make("MountainCarContinuous-v0"))
    assert env.action_space.low[0] == -1.0 and env.action_space.high[0] == 1.0
    inner = gym.spaces.Box(np.array([-2.0, 0.0]), np.array([2.0, 10.0]), dtype=np.float64)

    class Two(gym.Env):
        observation_space, action_space = inner, inner

    w = UnitActions(Two())
    np.testing.assert_allclose(w.action(np.array([-1.0, 1.0])), [-2.0, 10.0])
    np.testing.assert_allclose(w.action(np.array([0.0, 0.0])), [0.0, 5.0])
    np.testing.assert_allclose(w.action(np.array([3.0, -3.0])), [2.0, 0.0])   # clipped


KILLED_RUN = """
import sys
from dataclasses import replace
from agent import TrainConfig, gym_env_factory, train
from agent.ddpg import DDPGConfig
cfg = TrainConfig(total_steps=10**6, eval_interval=100, eval_episodes=1, parallel_eval=False,
                  progress=False, tensorboard=False,
                  ddpg=DDPGConfig(hidden=(24, 16), warmup=64, batch_size=32, seed=11))
train(gym_env_factory("Pendulum-v1"), cfg, sys.argv[1])
"""


def test_resume_after_a_real_kill(tmp_path):
    import os
    import signal
    import subprocess
    import sys
    import time
    from pathlib import Path

    from agent.checkpoint import load_checkpoint

    root = Path(__file__).resolve().parents[2]
    proc = subprocess.Popen([sys.executable, "-c", KILLED_RUN, str(tmp_path)], cwd=root,
                            stderr=subprocess.PIPE)
    ckpt = tmp_path / "checkpoint.pt"
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None:
            if ckpt.exists() and load_checkpoint(ckpt)["loop"]["step"] >= 300:
                break
            time.sleep(0.05)
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
    assert proc.returncode == -signal.SIGKILL, proc.stderr.read().decode()
    saved = load_checkpoint(ckpt)["loop"]["step"]     # intact although killed at any point
    assert saved >= 300 and saved % 100 == 0
    cfg = TrainConfig(total_steps=saved + 150, eval_interval=100, eval_episodes=1,
                      parallel_eval=False, progress=False, tensorboard=False,
                      ddpg=DDPGConfig(hidden=(24, 16), warmup=64, batch_size=32, seed=11))
    (tmp_path / ".checkpoint.pt.k1ll3d.tmp").write_bytes(b"half")   # a write cut short
    res = train(PENDULUM, cfg, tmp_path, resume=True)
    assert res.steps == saved + 150
    assert not [p.name for p in tmp_path.iterdir() if p.suffix == ".tmp"]
    rows = read_csv(tmp_path / "progress.csv")
    evals = [s for s, r in zip(rows["step"], rows["eval_reward"], strict=True) if r == r]
    assert evals == list(np.arange(100.0, saved + 101.0, 100.0)) + [saved + 150.0]


def test_training_can_start_from_a_trained_actor(tmp_path):
    first = train(PENDULUM, replace(SMALL, total_steps=150), tmp_path / "first")
    policy = load_policy(first.latest_actor)
    # with the actor held for the whole run, it ends exactly where it started
    held = replace(SMALL, total_steps=150, init_policy=str(first.latest_actor),
                   ddpg=replace(SMALL.ddpg, actor_delay=10**6, seed=5))
    res = train(PENDULUM, held, tmp_path / "held")
    obs = np.array([[1.0, 0.0, 0.5], [0.2, -0.9, -3.0]], np.float32)
    with torch.no_grad():
        np.testing.assert_array_equal(res.agent.actor(torch.from_numpy(obs)).numpy(),
                                      policy(obs))
        # (the soft update of an unchanged actor only rounds)
        np.testing.assert_allclose(res.agent.actor_target(torch.from_numpy(obs)).numpy(),
                                   policy(obs), atol=1e-6)
    # the critic learned meanwhile, and once the delay is over the actor moves too
    moving = replace(held, ddpg=replace(held.ddpg, actor_delay=20))
    res = train(PENDULUM, moving, tmp_path / "moving")
    with torch.no_grad():
        assert not np.allclose(res.agent.actor(torch.from_numpy(obs)).numpy(), policy(obs))


def test_init_policy_of_other_sizes_is_refused(tmp_path):
    first = train(PENDULUM, replace(SMALL, total_steps=150), tmp_path / "first")
    other = replace(SMALL, init_policy=str(first.latest_actor),
                    ddpg=replace(SMALL.ddpg, hidden=(8, 8)))
    with pytest.raises(CheckpointError, match="hidden \\[24, 16\\].*needs.*hidden \\[8, 8\\]"):
        train(PENDULUM, other, tmp_path / "other")


def test_negative_actor_delay_is_refused():
    with pytest.raises(ConfigurationError, match="actor_delay"):
        DDPGConfig(actor_delay=-1)


def test_keep_actors_exports_every_evaluation(tmp_path):
    res = train(PENDULUM, replace(SMALL, keep_actors=True), tmp_path)
    names = sorted(p.name for p in tmp_path.glob("actor_step_*.pt"))
    assert names == ["actor_step_000150.pt", "actor_step_000300.pt", "actor_step_000400.pt"]
    last = load_policy(tmp_path / "actor_step_000400.pt")
    assert last.metadata["step"] == 400
    obs = np.array([0.3, -0.2, 0.1], np.float32)
    np.testing.assert_allclose(last(obs), res.agent.act(obs, explore=False), atol=1e-6)


def test_resume_may_lower_the_exploration_noise(tmp_path, capsys):
    train(PENDULUM, replace(SMALL, total_steps=150), tmp_path)
    quiet = replace(SMALL, ddpg=replace(SMALL.ddpg, ou_sigma=0.05))
    res = train(PENDULUM, quiet, tmp_path, resume=True)
    assert res.steps == 400 and res.agent.noise.sigma == 0.05
    assert "noise sigma 0.05 (0.2 before)" in capsys.readouterr().err
