"""Stable-Baselines3's TD3 or SAC on the task our DDPG trains on, in a run folder like ours.

For the comparison of learners on the same task: :func:`train_sb3` trains SB3's TD3 or
SAC on exactly the env that :func:`agent.train.train` trains on (``env_fn()``), and writes
a run folder that the rest of the project reads like a DDPG run's: ``progress.csv``
(:class:`agent.logging.RunLogger`), ``actor_latest.pt``, ``actor_best.pt`` and, with
``keep_actors``, ``actor_step_NNNNNN.pt`` (:func:`agent.checkpoint.export_policy`, with
the same metadata, so that :func:`agent.evaluation.check_fits` and the actor selection
accept them) and ``config.json``. The evaluations are our training's: every
``eval_interval`` agent steps the deterministic SB3 actor is copied into our
:class:`agent.ddpg.Actor` (the same layers: Linear-ReLU-Linear-ReLU-Linear-Tanh) and
evaluated by :class:`agent.parallel.SerialEvaluator` (or :class:`agent.parallel.EvalWorker`
when ``parallel_eval``) on ``eval_episodes`` episodes with seeds ``eval_seed + i``.

How the settings of :class:`agent.config.TrainConfig` map onto SB3's
-------------------------------------------------------------------
* ``ddpg.hidden`` -> ``policy_kwargs={"net_arch": list(hidden), "activation_fn": ReLU}``
  (actor and critics alike);
* ``ddpg.actor_lr`` -> ``learning_rate``: SB3 uses one learning rate for actor, critics
  (and SAC's entropy coefficient); ``ddpg.critic_lr`` is not used. ``config.json`` records
  the rate used as ``sb3_learning_rate``;
* ``ddpg.gamma``, ``tau``, ``batch_size``, ``buffer_size``, ``seed`` -> the same names;
  ``ddpg.warmup`` -> ``learning_starts`` (SB3 acts uniformly at random during it, as
  ``warmup_actions="uniform"``; ``warmup_actions`` is not used);
  ``ddpg.updates_per_step`` -> ``gradient_steps`` with ``train_freq=1``;
* TD3's exploration: ``NormalActionNoise(0, ou_sigma)``: the Ornstein-Uhlenbeck process is
  not used unless ``ddpg.noise == "ou"``, which gives SB3's
  ``OrnsteinUhlenbeckActionNoise(theta=ou_theta, sigma=ou_sigma, dt=ou_dt)`` (mean
  ``ou_mu``); the rest of TD3 is SB3's (twin critics that take ``[obs, action]`` at their
  input, policy delay 2, target policy smoothing 0.2 clipped at 0.5);
* SAC's exploration is its own: a squashed Gaussian policy whose entropy coefficient is
  tuned automatically (``ent_coef="auto"``, target entropy ``-act_dim``); the ``noise``
  and ``ou_*`` settings are not used. Its deterministic action is ``tanh(mu(latent))``,
  the mean of the Gaussian; ``log_std`` only serves the sampling;
* ``ddpg.actor_delay`` is not used; ``device="cpu"`` and one torch thread, as our DDPG.

Both treat a time limit (``truncated``) as non-terminal, as our DDPG does.

Checkpoints: after every evaluation interval the SB3 model (``model.save``) and its replay
buffer (``model.save_replay_buffer``) are written, each atomically, as
``sb3_model_NNNNNN.zip`` and ``sb3_replay_buffer_NNNNNN.pkl``; then ``sb3_checkpoint.json``
(the loop's counters and which files belong together) is written atomically and the
older pair removed, so that a kill leaves a consistent checkpoint. ``resume=True``
continues from it, from a fresh episode (not bit for bit, unlike our DDPG's resume).
"""

from __future__ import annotations

import copy
import json
import math
import os
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

from cosim.errors import ConfigurationError
from cosim.files import write_atomic

from .checkpoint import (
    CHECKPOINT_NAME,
    SB3_CHECKPOINT_NAME,
    CheckpointError,
    export_policy,
    load_policy,
)
from .config import TrainConfig
from .ddpg import Actor
from .logging import RunLogger
from .parallel import EvalResult, EvalWorker, SerialEvaluator, actor_weights
from .progress import StepProgress
from .train import (
    BEST_ACTOR_NAME,
    LATEST_ACTOR_NAME,
    SNAPSHOT_ACTOR_NAME,
    EnvFactory,
    TrainResult,
    _check_resumable,
    env_dims,
)

#: The learners :func:`train_sb3` trains.
ALGORITHMS = ("td3", "sac")
#: The manifest of an SB3 run's checkpoint (the loop's state and its two files).
SB3_MODEL_NAME = "sb3_model_{step:06d}.zip"
SB3_BUFFER_NAME = "sb3_replay_buffer_{step:06d}.pkl"
SB3_KIND = "sb3-training"


def _sb3() -> Any:
    """The ``stable_baselines3`` package, or a one-line ConfigurationError without it."""
    try:
        import stable_baselines3
    except ImportError:
        raise ConfigurationError(
            "the td3 learner needs Stable-Baselines3: pip install stable-baselines3") from None
    return stable_baselines3


def sb3_actor(model: Any) -> Actor:
    """Our :class:`Actor` computing ``model``'s deterministic action (TD3 or SAC).

    Parameters
    ----------
    model : stable_baselines3.TD3 or stable_baselines3.SAC
        A model with an MLP policy of two hidden ReLU layers and a flat observation.

    Returns
    -------
    Actor
        A copy of the weights: TD3's ``actor.mu`` (Linear-ReLU-Linear-ReLU-Linear-Tanh)
        layer for layer; SAC's ``actor.latent_pi`` (Linear-ReLU-Linear-ReLU) then
        ``actor.mu`` (Linear), whose mean SB3 squashes with ``tanh`` for the
        deterministic action.

    Raises
    ------
    ConfigurationError
        For a policy whose layers are not those of :class:`Actor` (other activations,
        layer counts, gSDE, a feature extractor that is not a flattening).
    """
    from stable_baselines3.common.torch_layers import FlattenExtractor

    pol = model.actor
    if not isinstance(pol.features_extractor, FlattenExtractor):
        raise ConfigurationError(f"the SB3 actor's feature extractor is "
                                 f"{type(pol.features_extractor).__name__}, not a flattening")
    if hasattr(pol, "latent_pi"):  # SAC
        if getattr(pol, "use_sde", False):
            raise ConfigurationError("an SB3 SAC actor with gSDE does not map onto our actor")
        layers = [*pol.latent_pi, pol.mu, torch.nn.Tanh()]
    else:                          # TD3
        layers = list(pol.mu)
    kinds = [type(m) for m in layers]
    want = [torch.nn.Linear, torch.nn.ReLU] * 2 + [torch.nn.Linear, torch.nn.Tanh]
    if kinds != want:
        raise ConfigurationError(
            f"the SB3 actor's layers are {[k.__name__ for k in kinds]}; our actor's are "
            f"{[k.__name__ for k in want]}")
    first, second, last = layers[0], layers[2], layers[4]
    actor = Actor(first.in_features, last.out_features,
                  (first.out_features, second.out_features))
    state = {f"net.{i}.{name}": getattr(layers[i], name).detach().clone().cpu()
             for i in (0, 2, 4) for name in ("weight", "bias")}
    actor.load_state_dict(state)
    return actor.eval()


def _action_noise(config: TrainConfig, act_dim: int) -> Any:
    """TD3's exploration noise: Gaussian ``N(0, ou_sigma)``, or OU when ``noise == "ou"``."""
    from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise

    d = config.ddpg
    if d.noise == "ou":
        return OrnsteinUhlenbeckActionNoise(np.full(act_dim, d.ou_mu), np.full(act_dim, d.ou_sigma),
                                            theta=d.ou_theta, dt=d.ou_dt)
    return NormalActionNoise(np.zeros(act_dim), np.full(act_dim, d.ou_sigma))


def _new_model(algorithm: str, env: Any, config: TrainConfig, act_dim: int) -> Any:
    sb3 = _sb3()
    d = config.ddpg
    common = {
        "policy_kwargs": {"net_arch": list(d.hidden), "activation_fn": torch.nn.ReLU},
        "learning_rate": d.actor_lr, "gamma": d.gamma, "tau": d.tau,
        "batch_size": d.batch_size, "buffer_size": d.buffer_size,
        "learning_starts": d.warmup, "train_freq": 1, "gradient_steps": d.updates_per_step,
        "seed": d.seed, "device": "cpu", "verbose": 0,
    }
    if algorithm == "td3":
        return sb3.TD3("MlpPolicy", env, action_noise=_action_noise(config, act_dim), **common)
    return sb3.SAC("MlpPolicy", env, **common)


def _save_checkpoint(out: Path, model: Any, state: dict[str, Any]) -> None:
    """The model and its replay buffer (each atomically), then the manifest naming them."""
    step = int(state["step"])
    files = {"model": SB3_MODEL_NAME.format(step=step),
             "replay_buffer": SB3_BUFFER_NAME.format(step=step)}
    for key, save in (("replay_buffer", model.save_replay_buffer), ("model", model.save)):
        tmp = out / f".{files[key]}.{os.getpid()}.tmp"
        save(tmp)
        os.replace(tmp, out / files[key])
    write_atomic(out / SB3_CHECKPOINT_NAME,
                 json.dumps({**state, **files}, indent=2) + "\n")
    for pattern in (SB3_MODEL_NAME, SB3_BUFFER_NAME):
        for old in out.glob(pattern.replace("{step:06d}", "*")):
            if old.name not in files.values():
                old.unlink()


def _read_manifest(out: Path, algorithm: str) -> dict[str, Any]:
    path = out / SB3_CHECKPOINT_NAME
    try:
        manifest = json.loads(path.read_text())
        kind, learner = manifest.get("kind"), manifest.get("learner")
    except (OSError, ValueError, AttributeError) as exc:
        raise CheckpointError(f"cannot read the SB3 checkpoint {path}: {exc}") from None
    if kind != SB3_KIND or learner != algorithm:
        raise CheckpointError(f"{out} holds a {learner!r} run ({kind!r}), not a {algorithm!r} "
                              "run; choose another folder")
    missing = [manifest.get(k) for k in ("model", "replay_buffer")
               if not (out / str(manifest.get(k))).is_file()]
    if missing:
        raise CheckpointError(f"the SB3 checkpoint {path} names missing files {missing}")
    return manifest


def _episode_callback(logger: RunLogger, bar: StepProgress, loop: dict[str, Any],
                      clock: Any) -> Any:
    """An SB3 callback that logs one ``progress.csv`` row per finished training episode."""
    from stable_baselines3.common.callbacks import BaseCallback

    class EpisodeLog(BaseCallback):
        def _on_step(self) -> bool:
            loop["step"] = int(self.model.num_timesteps)
            loop["episode_reward"] += float(np.asarray(self.locals["rewards"]).reshape(-1)[0])
            loop["window_steps"] += 1
            bar.update(loop["step"])
            if bool(np.asarray(self.locals["dones"]).reshape(-1)[0]):
                loop["episode"] += 1
                now = time.perf_counter()
                rate = loop["window_steps"] / max(now - loop["window_t"], 1e-9)
                logger.log(loop["step"], episode=loop["episode"],
                           episode_reward=loop["episode_reward"], steps_per_s=rate,
                           wall_s=clock())
                bar.update(loop["step"], ep_reward=loop["episode_reward"])
                loop["episode_reward"], loop["window_steps"], loop["window_t"] = 0.0, 0, now
            return True

    return EpisodeLog()


def train_sb3(env_fn: EnvFactory, config: TrainConfig, out: str | os.PathLike,
              algorithm: str, resume: bool = False) -> TrainResult:
    """Train SB3's TD3 or SAC on ``env_fn()``'s env; a run folder like :func:`agent.train.train`'s.

    Parameters
    ----------
    env_fn : callable
        Builds the env (a :class:`agent.env.LaelapsEnv`, or any gymnasium env with a 1-D
        Box observation and actions in [-1, 1]); called for training and for evaluation.
        Picklable when ``config.parallel_eval``.
    config : TrainConfig
        The loop's settings and, in ``config.ddpg``, the algorithm's where SB3 has them
        (see the module's docstring; SB3 uses ``ddpg.actor_lr`` for actor and critics).
    out : path-like
        The run folder (created). A folder that already holds a run is refused unless
        ``resume`` is true.
    algorithm : {"td3", "sac"}
        The learner.
    resume : bool
        Continue from the folder's SB3 checkpoint up to ``config.total_steps`` (settings
        as :func:`agent.train.train` allows); without a checkpoint there, start anew.

    Returns
    -------
    TrainResult
        As :func:`agent.train.train`'s; ``agent`` is the SB3 model.

    Raises
    ------
    ConfigurationError
        An unknown algorithm, Stable-Baselines3 missing, an env that does not fit, a
        folder that holds another run (or, on resume, a DDPG or other learner's run).
    CheckpointError
        A checkpoint that cannot be read or was written with other settings.
    """
    if algorithm not in ALGORITHMS:
        raise ConfigurationError(f"unknown SB3 learner {algorithm!r}; expected one of "
                                 f"{', '.join(ALGORITHMS)}")
    sb3 = _sb3()
    out = Path(out)
    manifest_path = out / SB3_CHECKPOINT_NAME
    if (out / CHECKPOINT_NAME).exists():
        raise CheckpointError(f"{out} already holds a DDPG training run ({CHECKPOINT_NAME}); "
                              "choose another folder")
    if not resume and (manifest_path.exists() or (out / LATEST_ACTOR_NAME).exists()):
        raise CheckpointError(f"{out} already holds a training run; pass resume=True to "
                              "continue it or choose another folder")
    manifest = _read_manifest(out, algorithm) if resume and manifest_path.exists() else None
    if resume and manifest is None:
        print(f"no SB3 checkpoint in {out}: starting a new run", file=sys.stderr)
    if manifest is not None:
        _check_resumable(manifest_path, manifest["config"], config)

    torch.set_num_threads(1)
    env = env_fn()
    obs_dim, act_dim = env_dims(env)
    names = getattr(env, "observation_names", None)  # recorded with every exported actor
    seen = {} if names is None else {"observation": list(names)}
    cls = sb3.TD3 if algorithm == "td3" else sb3.SAC
    loop: dict[str, Any] = {"step": 0, "episode": 0, "best_eval_reward": -math.inf,
                            "last_eval_reward": math.nan, "wall_s": 0.0}
    if manifest is None:
        model = _new_model(algorithm, env, config, act_dim)
    else:
        model = cls.load(out / manifest["model"], env=env, device="cpu")
        model.load_replay_buffer(out / manifest["replay_buffer"])
        if algorithm == "td3":  # a fresh episode; ou_sigma may have changed
            model.action_noise = _action_noise(config, act_dim)
        for key in ("step", "episode", "wall_s"):
            loop[key] = manifest[key]
        loop["best_eval_reward"] = _from_json(manifest["best_eval_reward"], -math.inf)
        loop["last_eval_reward"] = _from_json(manifest["last_eval_reward"], math.nan)
        best = out / BEST_ACTOR_NAME
        if best.exists():  # a parallel evaluation may have finished after the checkpoint
            reward = load_policy(best).metadata.get("eval_reward", -math.inf)
            loop["best_eval_reward"] = max(loop["best_eval_reward"], float(reward))
        if int(model.num_timesteps) != loop["step"]:
            raise CheckpointError(f"{manifest_path} is at step {loop['step']}, its model at "
                                  f"{model.num_timesteps}")
    out.mkdir(parents=True, exist_ok=True)
    for stale in out.glob(".*.tmp"):   # left by a write that a kill cut short
        if stale.name.startswith((".sb3_", ".actor_", ".progress.csv", ".config.json")):
            stale.unlink()
    sb3_config = {"learner": algorithm, "sb3_learning_rate": config.ddpg.actor_lr,
                  "sb3_learning_rate_note": "SB3 uses one learning rate for actor and "
                  "critics: ddpg.actor_lr; ddpg.critic_lr is not used",
                  "sb3_version": sb3.__version__}
    write_atomic(out / "config.json", json.dumps({**config.to_dict(), **sb3_config},
                                                 indent=2) + "\n")

    seeds = [config.eval_seed + i for i in range(config.eval_episodes)]
    evaluator_cls = EvalWorker if config.parallel_eval else SerialEvaluator
    evaluator = evaluator_cls(env_fn, obs_dim, act_dim, config.ddpg.hidden, seeds)
    logger = RunLogger(out, resume_step=loop["step"] if manifest else 0,
                       tensorboard=config.tensorboard)
    bar = StepProgress(config.total_steps, enabled=config.progress, initial=loop["step"])
    finished: list[EvalResult] = []
    pending_actors: dict[int, Actor] = {}
    taken_at: dict[int, float] = {}
    t_start = time.perf_counter()
    start_step, wall_before = loop["step"], loop["wall_s"]

    def clock() -> float:
        return wall_before + time.perf_counter() - t_start

    def on_evaluations(results: list[EvalResult]) -> None:
        for res in results:
            finished.append(res)
            reward = res.mean_reward
            loop["last_eval_reward"] = reward
            logger.log(res.step, episode=loop["episode"], eval_reward=reward,
                       wall_s=taken_at.pop(res.step, None))
            if reward > loop["best_eval_reward"]:
                loop["best_eval_reward"] = reward
                export_policy(pending_actors[res.step], out / BEST_ACTOR_NAME,
                              {"step": res.step, "eval_reward": reward, **seen})
            pending_actors.pop(res.step, None)
            bar.update(loop["step"], force=True, eval=reward)

    loop.update(episode_reward=0.0, window_steps=0, window_t=t_start)
    callback = _episode_callback(logger, bar, loop, clock)
    try:
        while loop["step"] < config.total_steps:
            target = min((loop["step"] // config.eval_interval + 1) * config.eval_interval,
                         config.total_steps)
            model.learn(target - loop["step"], reset_num_timesteps=False, callback=callback,
                        progress_bar=False)
            step = loop["step"] = int(model.num_timesteps)
            actor = sb3_actor(model)
            pending_actors[step] = copy.deepcopy(actor)
            taken_at[step] = loop["wall_s"] = clock()
            if config.keep_actors:
                export_policy(actor, out / SNAPSHOT_ACTOR_NAME.format(step=step),
                              {"step": step, **seen})
            evaluator.submit(step, actor_weights(actor))
            _save_checkpoint(out, model, {
                "kind": SB3_KIND, "learner": algorithm, "step": step,
                "episode": loop["episode"], "wall_s": loop["wall_s"],
                "best_eval_reward": _to_json(loop["best_eval_reward"]),
                "last_eval_reward": _to_json(loop["last_eval_reward"]),
                "config": config.to_dict()})
            export_policy(actor, out / LATEST_ACTOR_NAME,
                          {"step": step, "best_eval_reward": loop["best_eval_reward"], **seen})
            on_evaluations(evaluator.poll())
        on_evaluations(evaluator.drain())
    finally:
        evaluator.close()
        logger.close()
        bar.close()
        env.close()
    wall = time.perf_counter() - t_start
    steps = loop["step"] - start_step
    return TrainResult(loop["step"], loop["episode"], loop["best_eval_reward"],
                       loop["last_eval_reward"], wall, steps / max(wall, 1e-9), out, model,
                       finished)


def _to_json(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _from_json(x: float | None, default: float) -> float:
    return default if x is None else float(x)


__all__ = ["ALGORITHMS", "sb3_actor", "train_sb3"]
