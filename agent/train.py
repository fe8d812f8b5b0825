"""The training loop: any gymnasium env factory, DDPG, evaluation, checkpoints, logs.

``train(env_fn, config, out_dir)`` trains :class:`agent.ddpg.DDPG` on the environments
that ``env_fn()`` builds (Pendulum-v1 now, the Laelaps env later). The env must use
actions in [-1, 1] (a ``Box(-1, 1, (n,))``): the actor's tanh range. An env with another
action range is wrapped in :class:`UnitActions`, which maps [-1, 1] linearly onto it
(Pendulum's torque in [-2, 2] N.m, for instance).

Per agent step: noisy action (clipped) -> ``env.step`` -> store the transition
(``terminated`` kept apart from ``truncated``) -> one gradient step once warmed up.
With ``collectors = n >= 2`` (:mod:`agent.collectors`) ``n`` envs in other processes or
Ray actors step at once, each with its own noise process, while the ``n`` gradient steps
of the previous ``n`` transitions run here; an agent step is one transition, whichever. Every
``eval_interval`` steps the current actor is evaluated on ``eval_episodes``
deterministic episodes (fixed seeds, a separate env; in a second process when
``parallel_eval``), the best and the latest actor are exported and a checkpoint is
written atomically. ``resume=True`` continues from the folder's checkpoint: a kill
loses at most one evaluation interval, and a resumed run continues exactly as the
uninterrupted run would have (bit for bit when the env can be pickled, as gymnasium's
classic-control envs can; otherwise from a fresh episode).

The run folder holds ``checkpoint.pt``, ``actor_latest.pt``, ``actor_best.pt``,
``progress.csv``, ``tensorboard/`` and ``config.json``.
"""

from __future__ import annotations

import copy
import functools
import json
import math
import os
import pickle
import random
import sys
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch

from cosim.errors import ConfigurationError

from .checkpoint import (
    CHECKPOINT_NAME,
    CheckpointError,
    check_compatible,
    export_policy,
    load_checkpoint,
    load_policy,
    save_checkpoint,
)
from .collectors import Collectors, OneEnv, make_collectors
from .config import TrainConfig
from .ddpg import DDPG
from .logging import RunLogger
from .parallel import EvalResult, EvalWorker, SerialEvaluator, actor_weights
from .progress import StepProgress
from .warmstart import start_from_checkpoint, start_from_policy

BEST_ACTOR_NAME = "actor_best.pt"
LATEST_ACTOR_NAME = "actor_latest.pt"
SNAPSHOT_ACTOR_NAME = "actor_step_{step:06d}.pt"
ENV_STATE_LIMIT_BYTES = 32 * 2**20
CHECKPOINT_KEYS = ("kind", "agent", "loop", "config", "rng", "env", "env_rng")

EnvFactory = Callable[[], gym.Env]


#: Settings that may differ between a run and its resumption (``ddpg.ou_sigma``: less
#: exploration for the rest of a run; the noise process keeps its state).
RESUMABLE_CHANGES = frozenset({"total_steps", "parallel_eval", "progress", "tensorboard",
                               "save_env_state", "keep_actors", "ddpg.ou_sigma",
                               "init_policy", "init_checkpoint",  # unused on resume
                               "collectors", "collector_backend", "ray_address"})


@dataclass
class TrainResult:
    """What :func:`train` returns.

    Attributes
    ----------
    steps, episodes : int
        Agent steps and finished training episodes, over all sessions of the run.
    best_eval_reward, last_eval_reward : float
        Mean evaluation returns (NaN before the first evaluation).
    wall_s : float
        Wall-clock time of this session, s.
    steps_per_s : float
        Agent steps of this session per wall-clock second.
    out_dir : Path
        The run folder.
    agent : DDPG
        The trained agent.
    evaluations : list of EvalResult
        The evaluations finished in this session.
    """

    steps: int
    episodes: int
    best_eval_reward: float
    last_eval_reward: float
    wall_s: float
    steps_per_s: float
    out_dir: Path
    agent: DDPG
    evaluations: list[EvalResult]

    @property
    def best_actor(self) -> Path:
        return self.out_dir / BEST_ACTOR_NAME

    @property
    def latest_actor(self) -> Path:
        return self.out_dir / LATEST_ACTOR_NAME


# ---------------------------------------------------------------------------- envs
class UnitActions(gym.ActionWrapper):
    """Expose a bounded ``Box`` action space as ``[-1, 1]^n``, mapped linearly onto it.

    ``a_env = low + (a + 1) (high - low) / 2``; picklable, unlike gymnasium's
    ``RescaleAction``, so it can travel to the evaluation worker.
    """

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        space = env.action_space
        if not isinstance(space, gym.spaces.Box) or not space.is_bounded():
            raise ConfigurationError(
                f"UnitActions needs a bounded Box action space, got {space}"
            )
        self._low = space.low.astype(np.float64)
        self._half = (space.high.astype(np.float64) - self._low) / 2.0
        self.action_space = gym.spaces.Box(-1.0, 1.0, space.shape, dtype=np.float32)

    def action(self, action: np.ndarray) -> np.ndarray:
        a = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
        return (self._low + (a + 1.0) * self._half).astype(self.env.action_space.dtype)


def make_gym_env(env_id: str, unit_actions: bool = True, **kwargs: Any) -> gym.Env:
    """``gymnasium.make(env_id, **kwargs)``, wrapped in :class:`UnitActions` by default."""
    env = gym.make(env_id, **kwargs)
    return UnitActions(env) if unit_actions else env


def gym_env_factory(env_id: str, **kwargs: Any) -> EnvFactory:
    """A picklable factory of :func:`make_gym_env` (for ``train`` and parallel evaluation)."""
    return functools.partial(make_gym_env, env_id, **kwargs)


def env_dims(env: gym.Env) -> tuple[int, int]:
    """(obs_dim, act_dim) of an env fit for DDPG; anything else is refused clearly."""
    obs_space, act_space = env.observation_space, env.action_space
    if not isinstance(obs_space, gym.spaces.Box) or len(obs_space.shape) != 1:
        raise ConfigurationError(
            f"DDPG needs a 1-D Box observation space, got {obs_space}"
        )
    if not isinstance(act_space, gym.spaces.Box) or len(act_space.shape) != 1:
        raise ConfigurationError(f"DDPG needs a 1-D Box action space, got {act_space}")
    if not (np.all(act_space.low == -1.0) and np.all(act_space.high == 1.0)):
        raise ConfigurationError(
            f"DDPG acts in [-1, 1], but the env's action space is {act_space}; map the actions "
            "in the env or wrap it: agent.train.UnitActions(env)"
        )
    return int(obs_space.shape[0]), int(act_space.shape[0])


# ---------------------------------------------------------------------------- state
def _rng_states() -> dict[str, Any]:
    version, internal, gauss = random.getstate()
    kind, keys, pos, has_gauss, cached = np.random.get_state()  # noqa: NPY002 (global, for envs)
    return {
        "python": [version, list(internal), gauss],
        "numpy": [kind, torch.from_numpy(np.asarray(keys).astype(np.int64)), int(pos),
                  int(has_gauss), float(cached)],
        "torch": torch.get_rng_state(),
    }


def _set_rng_states(s: dict[str, Any]) -> None:
    version, internal, gauss = s["python"]
    random.setstate((int(version), tuple(int(x) for x in internal), gauss))
    kind, keys, pos, has_gauss, cached = s["numpy"]
    np.random.set_state((kind, keys.numpy().astype(np.uint32), pos, has_gauss, cached))  # noqa: NPY002
    torch.set_rng_state(s["torch"])


def _env_blob(env: gym.Env) -> bytes | None:
    try:
        blob = pickle.dumps(env)
    except Exception:  # noqa: BLE001 - not picklable: resume from a fresh episode
        return None
    return blob if len(blob) <= ENV_STATE_LIMIT_BYTES else None


def _env_rng_state(env: gym.Env) -> dict[str, Any] | None:
    gen = getattr(env.unwrapped, "_np_random", None)
    return gen.bit_generator.state if isinstance(gen, np.random.Generator) else None


def _check_resumable(path: Path, saved: dict[str, Any], config: TrainConfig) -> None:
    mine = config.to_dict()
    # a setting added after the checkpoint was written counts with its default value
    defaults = TrainConfig().to_dict()
    saved = {**defaults, **saved, "ddpg": {**defaults["ddpg"], **saved.get("ddpg", {})}}
    diffs = [k for k in mine if k not in RESUMABLE_CHANGES and k != "ddpg"
             and mine[k] != saved.get(k)]
    diffs += [f"ddpg.{k}" for k, v in mine["ddpg"].items()
              if saved["ddpg"].get(k) != v and f"ddpg.{k}" not in RESUMABLE_CHANGES]
    if diffs:
        shown = ", ".join(f"{k} ({_lookup(saved, k)!r} there, {_lookup(mine, k)!r} here)"
                          for k in diffs)
        raise CheckpointError(f"checkpoint {path} was written with other settings: {shown}")


def _lookup(d: dict[str, Any], dotted: str) -> Any:
    for part in dotted.split("."):
        d = d.get(part) if isinstance(d, dict) else None
    return d


@dataclass
class _Loop:
    """The training loop's own state (checkpointed with the agent)."""

    step: int = 0
    episode: int = 0
    episode_reward: float = 0.0
    episode_length: int = 0
    best_eval_reward: float = -math.inf
    last_eval_reward: float = math.nan
    wall_s: float = 0.0
    obs: list[float] = field(default_factory=list)


# ---------------------------------------------------------------------------- training
def train(env_fn: EnvFactory, config: TrainConfig | None = None,
          out_dir: str | os.PathLike = "runs/train", resume: bool = False,
          eval_env_fn: EnvFactory | None = None) -> TrainResult:
    """Train DDPG on ``env_fn()``'s environments.

    Parameters
    ----------
    env_fn : callable
        Builds a gymnasium env with a 1-D Box observation space and actions in [-1, 1];
        called once for training and once (in the worker, when ``parallel_eval``) for
        evaluation. Must be picklable for parallel evaluation.
    config : TrainConfig, optional
        Loop and algorithm settings; the paper's defaults when omitted.
    out_dir : path-like
        The run folder (created). A folder that already holds a checkpoint is refused
        unless ``resume`` is true.
    resume : bool
        Continue from ``out_dir/checkpoint.pt``: its settings must equal ``config``'s
        except those in :data:`RESUMABLE_CHANGES` (e.g. a larger ``total_steps``). With no
        checkpoint there yet, training starts from scratch.
    eval_env_fn : callable, optional
        Factory of the evaluation env (default ``env_fn``).

    Returns
    -------
    TrainResult

    Raises
    ------
    CheckpointError
        A checkpoint that is corrupt, truncated, or made for other sizes or settings.
    ConfigurationError
        An env whose spaces do not fit DDPG.
    """
    config = config or TrainConfig()
    out = Path(out_dir)
    ckpt_path = out / CHECKPOINT_NAME
    if ckpt_path.exists() and not resume:
        raise CheckpointError(
            f"{out} already holds a training run ({CHECKPOINT_NAME}); pass resume=True to "
            "continue it or choose another folder"
        )
    payload = load_checkpoint(ckpt_path) if resume and ckpt_path.exists() else None
    if payload is not None:
        missing = [k for k in CHECKPOINT_KEYS if k not in payload]
        if missing or payload.get("kind") != "ddpg-training":
            raise CheckpointError(
                f"checkpoint {ckpt_path} is not a DDPG training checkpoint (kind "
                f"{payload.get('kind')!r}, missing {missing})"
            )
    if resume and payload is None:
        print(f"no checkpoint in {out}: starting a new run", file=sys.stderr)

    torch.set_num_threads(1)
    env = env_fn()
    obs_dim, act_dim = env_dims(env)
    names = getattr(env, "observation_names", None)  # recorded with every exported actor
    seen = {} if names is None else {"observation": list(names)}
    agent = DDPG(obs_dim, act_dim, config.ddpg)
    loop = _Loop()
    n = config.collectors
    if payload is None:
        if config.init_checkpoint is not None:
            start_from_checkpoint(agent, Path(config.init_checkpoint), names)
        if config.init_policy is not None:   # over the checkpoint's actor, if both
            start_from_policy(agent, Path(config.init_policy), names)
        agent.use_collectors(n)
        collector = _collectors(env, env_fn, config)
        obs = collector.reset(seed=config.ddpg.seed)
        for i in range(n):
            agent.begin_episode(i)
    else:
        check_compatible(ckpt_path, payload["agent"], obs_dim, act_dim, config.ddpg.hidden)
        _check_resumable(ckpt_path, payload["config"], config)
        if payload["config"]["ddpg"]["ou_sigma"] != config.ddpg.ou_sigma:
            print(f"resuming with exploration noise sigma {config.ddpg.ou_sigma} "
                  f"({payload['config']['ddpg']['ou_sigma']} before)", file=sys.stderr)
        agent.load_state_dict(payload["agent"])
        loop = _Loop(**payload["loop"])
        agent.use_collectors(n)
        collector, obs = _restore_collectors(payload, env, env_fn, loop, agent, config)
        _set_rng_states(payload["rng"])
        best = out / BEST_ACTOR_NAME
        if best.exists():  # a parallel evaluation may have finished after the checkpoint
            reward = load_policy(best).metadata.get("eval_reward", -math.inf)
            loop.best_eval_reward = max(loop.best_eval_reward, float(reward))
    out.mkdir(parents=True, exist_ok=True)
    for name in (CHECKPOINT_NAME, BEST_ACTOR_NAME, LATEST_ACTOR_NAME, "progress.csv",
                 SNAPSHOT_ACTOR_NAME.replace("{step:06d}", "*")):
        for stale in out.glob(f".{name}.*.tmp"):   # left by a write that a kill cut short
            stale.unlink()
    (out / "config.json").write_text(json.dumps(config.to_dict(), indent=2) + "\n")

    seeds = [config.eval_seed + i for i in range(config.eval_episodes)]
    evaluator_cls = EvalWorker if config.parallel_eval else SerialEvaluator
    evaluator = evaluator_cls(eval_env_fn or env_fn, obs_dim, act_dim, config.ddpg.hidden,
                              seeds)
    logger = RunLogger(out, resume_step=loop.step if payload else 0,
                       tensorboard=config.tensorboard)
    bar = StepProgress(config.total_steps, enabled=config.progress, initial=loop.step)
    finished: list[EvalResult] = []
    sums = np.zeros(3)
    n_updates, window_steps = 0, 0
    t_start = t_window = time.perf_counter()
    start_step, wall_before = loop.step, loop.wall_s

    def window() -> dict[str, float | None]:
        nonlocal sums, n_updates, window_steps, t_window
        now = time.perf_counter()
        means = sums / n_updates if n_updates else [None] * 3
        row = {"critic_loss": means[0], "actor_loss": means[1], "q_mean": means[2],
               "steps_per_s": window_steps / max(now - t_window, 1e-9),
               "wall_s": wall_before + now - t_start}
        sums, n_updates, window_steps, t_window = np.zeros(3), 0, 0, now
        return row

    def on_evaluations(results: list[EvalResult]) -> None:
        for res in results:
            finished.append(res)
            reward = res.mean_reward
            loop.last_eval_reward = reward
            logger.log(res.step, episode=loop.episode, eval_reward=reward,
                       wall_s=taken_at.pop(res.step, None))
            if reward > loop.best_eval_reward:
                loop.best_eval_reward = reward
                export_policy(pending_actors[res.step], out / BEST_ACTOR_NAME,
                              {"step": res.step, "eval_reward": reward, **seen})
            pending_actors.pop(res.step, None)
            bar.update(loop.step, force=True, eval=reward)

    def learn(transitions: int) -> None:
        nonlocal sums, n_updates
        for _ in range(transitions):
            stats = agent.step()
            if stats is not None:
                sums += (stats["critic_loss"], stats["actor_loss"], stats["q_mean"])
                n_updates += 1

    pending_actors: dict[int, Any] = {}
    taken_at: dict[int, float] = {}       # training wall time when each evaluated actor was taken
    ep_rewards = [loop.episode_reward] + [0.0] * (n - 1)
    ep_lengths = [loop.episode_length] + [0] * (n - 1)
    try:
        while loop.step < config.total_steps:
            actions = np.stack([agent.act(obs[i], explore=True, collector=i)
                                for i in range(n)])
            collector.step_async(actions)
            if n > 1:
                learn(n)          # while the collectors step
            got = collector.step_wait()
            for i in range(n):
                agent.observe(obs[i], actions[i], got.rewards[i], got.next_obs[i],
                              got.terminated[i])
            if n == 1:
                learn(1)
            before = loop.step
            loop.step += n
            window_steps += n
            ended = got.terminated | got.truncated
            row = window() if ended.any() else {}      # one window for the step's episodes
            for i in range(n):
                ep_rewards[i] += float(got.rewards[i])
                ep_lengths[i] += 1
                if ended[i]:
                    loop.episode += 1
                    logger.log(loop.step, episode=loop.episode,
                               episode_reward=ep_rewards[i], **row)
                    bar.update(loop.step, ep_reward=ep_rewards[i])
                    ep_rewards[i], ep_lengths[i] = 0.0, 0
                    agent.begin_episode(i)
            obs = got.obs
            if (loop.step // config.eval_interval > before // config.eval_interval
                    or loop.step >= config.total_steps):
                pending_actors[loop.step] = _actor_copy(agent)
                taken_at[loop.step] = wall_before + time.perf_counter() - t_start
                if config.keep_actors:
                    export_policy(agent.actor, out / SNAPSHOT_ACTOR_NAME.format(step=loop.step),
                                  {"step": loop.step, **seen})
                evaluator.submit(loop.step, actor_weights(agent.actor))
                loop.obs = np.asarray(obs[0], dtype=np.float64).tolist()
                loop.episode_reward, loop.episode_length = ep_rewards[0], ep_lengths[0]
                loop.wall_s = wall_before + time.perf_counter() - t_start
                _checkpoint(ckpt_path, agent, loop, config,
                            collector.env if isinstance(collector, OneEnv) else None, out, seen)
            on_evaluations(evaluator.poll())
            bar.update(loop.step)
        on_evaluations(evaluator.drain())
    finally:
        collector.close()
        evaluator.close()
        logger.close()
        bar.close()
    wall = time.perf_counter() - t_start
    steps = loop.step - start_step
    return TrainResult(loop.step, loop.episode, loop.best_eval_reward, loop.last_eval_reward,
                       wall, steps / max(wall, 1e-9), out, agent, finished)


def _actor_copy(agent: DDPG) -> Any:
    return copy.deepcopy(agent.actor)


def _collectors(env: gym.Env, env_fn: EnvFactory, config: TrainConfig) -> Collectors:
    """The run's collectors: ``env`` itself for one, else ``collectors`` new envs from
    ``env_fn`` on the configured back-end (``env``, built for the sizes, is closed)."""
    if config.collectors == 1:
        return OneEnv(env)
    env.close()
    return make_collectors(env_fn, config.collectors, config.collector_backend,
                           config.ray_address)


def _restore_collectors(payload: dict[str, Any], env: gym.Env, env_fn: EnvFactory,
                        loop: _Loop, agent: DDPG, config: TrainConfig
                        ) -> tuple[Collectors, np.ndarray]:
    """The collectors and observations to continue from, as the checkpoint allows."""
    n = config.collectors
    if n == 1 and isinstance(payload.get("env"), bytes):
        env.close()
        return OneEnv(pickle.loads(payload["env"])), np.asarray(loop.obs, np.float32)[None]
    # Not picklable, or several collectors: start fresh episodes, seeded from the run's
    # seed and step, then continue the env's saved random stream where it can be restored.
    collector = _collectors(env, env_fn, config)
    obs = collector.reset(seed=config.ddpg.seed * 1_000_003 + loop.step)
    state = payload.get("env_rng")
    gen = getattr(env.unwrapped, "_np_random", None)
    if n == 1 and state is not None and isinstance(gen, np.random.Generator):
        gen.bit_generator.state = state
    for i in range(n):
        agent.begin_episode(i)
    loop.episode_reward, loop.episode_length = 0.0, 0
    return collector, obs


def _checkpoint(path: Path, agent: DDPG, loop: _Loop, config: TrainConfig,
                env: gym.Env | None, out: Path, metadata: dict[str, Any]) -> None:
    env_blob = _env_blob(env) if config.save_env_state and env is not None else None
    payload = {
        "kind": "ddpg-training",
        "agent": agent.state_dict(),
        "loop": asdict(loop),
        "config": config.to_dict(),
        "rng": _rng_states(),
        "env": env_blob,
        "env_rng": None if env is None else _env_rng_state(env),
        **metadata,  # what the networks observe, for runs that start from this one
    }
    save_checkpoint(path, payload)
    export_policy(agent.actor, out / LATEST_ACTOR_NAME,
                  {"step": loop.step, "best_eval_reward": loop.best_eval_reward, **metadata})


__all__ = ["TrainConfig", "TrainResult", "UnitActions", "gym_env_factory",
           "make_gym_env", "train"]
