"""SB3's TD3 and SAC trained into a run folder like our DDPG's (tiny runs, minimal plant)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch

from agent.checkpoint import load_policy
from agent.config import DDPGConfig, TrainConfig
from agent.evaluation import check_fits
from agent.logging import read_csv
from agent.sb3_learner import SB3_CHECKPOINT_NAME, sb3_actor, train_sb3
from cosim.errors import ConfigurationError

pytest.importorskip("stable_baselines3")

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def env_fn():
    from laelaps.options import preset_overlay
    from laelaps.tasks import scenario_env

    _, factory = scenario_env(ROOT / "scenarios" / "ramp_up_10.toml", 2.0, 0.0, {},
                              (preset_overlay("plant", "minimal"),))
    return factory


def tiny(total_steps: int = 6) -> TrainConfig:
    return TrainConfig(total_steps=total_steps, eval_interval=3, eval_episodes=1,
                       parallel_eval=False, progress=False, tensorboard=False,
                       keep_actors=True,
                       ddpg=DDPGConfig(hidden=(16, 16), warmup=2, batch_size=2, buffer_size=50))


def _same_as_predict(model, obs_dim: int) -> None:
    actor = sb3_actor(model)
    obs = np.random.default_rng(0).uniform(-1, 1, (5, obs_dim)).astype(np.float32)
    want, _ = model.predict(obs, deterministic=True)
    with torch.no_grad():
        have = actor(torch.from_numpy(obs)).numpy()
    np.testing.assert_allclose(have, want, atol=1e-6)


@pytest.mark.parametrize("algorithm", ["td3", "sac"])
def test_run_folder_like_ddpg(tmp_path, env_fn, algorithm):
    result = train_sb3(env_fn, tiny(), tmp_path, algorithm)
    assert result.steps == 6 and [e.step for e in result.evaluations] == [3, 6]
    log = read_csv(tmp_path / "progress.csv")
    evals = [(s, w) for s, r, w in zip(log["step"], log["eval_reward"], log["wall_s"],
                                       strict=True) if not np.isnan(r)]
    assert [s for s, _ in evals] == [3, 6] and all(w > 0 for _, w in evals)
    assert any(not np.isnan(r) for r in log["episode_reward"])
    for step in (3, 6):
        path = tmp_path / f"actor_step_{step:06d}.pt"
        assert load_policy(path).metadata["step"] == step
        check_fits(str(path), env_fn.config)
    for name in ("actor_latest.pt", "actor_best.pt"):
        check_fits(str(tmp_path / name), env_fn.config)
    _same_as_predict(result.agent, load_policy(tmp_path / "actor_latest.pt").obs_dim)
    latest = load_policy(tmp_path / "actor_latest.pt")
    obs = np.zeros(latest.obs_dim, dtype=np.float32)
    np.testing.assert_allclose(latest(obs), result.agent.predict(obs, deterministic=True)[0],
                               atol=1e-6)


@pytest.mark.parametrize("algorithm", ["td3", "sac"])
def test_resume_continues_to_total_steps(tmp_path, env_fn, algorithm):
    first = train_sb3(env_fn, tiny(3), tmp_path, algorithm)
    assert first.steps == 3
    with pytest.raises(ConfigurationError, match="already holds"):
        train_sb3(env_fn, tiny(6), tmp_path, algorithm)
    other = "sac" if algorithm == "td3" else "td3"
    with pytest.raises(ConfigurationError, match="not a"):
        train_sb3(env_fn, tiny(6), tmp_path, other, resume=True)
    second = train_sb3(env_fn, tiny(6), tmp_path, algorithm, resume=True)
    assert second.steps == 6 and [e.step for e in second.evaluations] == [6]
    assert second.agent.num_timesteps == 6
    log = read_csv(tmp_path / "progress.csv")
    assert [s for s, r in zip(log["step"], log["eval_reward"], strict=True)
            if not np.isnan(r)] == [3, 6]
    assert (tmp_path / "sb3_model_000006.zip").is_file()
    assert not (tmp_path / "sb3_model_000003.zip").exists()
    assert (tmp_path / SB3_CHECKPOINT_NAME).is_file()
    with pytest.raises(ConfigurationError, match="other settings"):
        train_sb3(env_fn, replace(tiny(9), eval_seed=7), tmp_path, algorithm, resume=True)


def test_unknown_algorithm_is_refused(tmp_path, env_fn):
    with pytest.raises(ConfigurationError, match="unknown SB3 learner 'ppo'") as info:
        train_sb3(env_fn, tiny(), tmp_path, "ppo")
    assert "\n" not in str(info.value)
