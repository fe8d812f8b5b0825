"""Experience collectors: the environments a training run steps, one or several at once.

The training loop (:func:`agent.train.train`) sees every collector the same way: ``n``
environments stepped together, ``reset(seed)`` giving an ``(n, obs_dim)`` array and
``step_async(actions)`` / ``step_wait()`` giving a :class:`Transitions`. An episode that
ends is reset in the same step (its last observation in ``final_obs``), so the loop
never waits for one environment to start again.

- :class:`OneEnv`: the training env in this process (the default, ``collectors = 1``);
  it stays picklable, so a checkpoint can hold it for a bit-exact resume.
- :func:`process_collectors`: ``n`` environments in spawned processes, gymnasium's
  ``AsyncVectorEnv`` with same-step autoreset. While they step, the learner's gradient
  updates run in the training process.
- :class:`RayCollectors`: ``n`` environments in Ray actors (a local cluster or one
  joined by address), for collectors on more machines than this one.

Environment ``i`` of ``n`` is seeded with ``seed + i`` at the first reset; afterwards
each continues its own random stream.
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import gymnasium as gym
import numpy as np

from cosim.errors import ConfigurationError

from .config import COLLECTOR_BACKENDS
from .parallel import EnvFactory, ray_get, ray_session


@dataclass
class Transitions:
    """One step of every collecting environment.

    Attributes
    ----------
    next_obs : numpy.ndarray
        ``(n, obs_dim)``: the observation each step reached (the last one of an episode
        that ended), the one to store with the transition.
    obs : numpy.ndarray
        ``(n, obs_dim)``: the observation to act on next (a fresh episode's first one
        where an episode ended).
    rewards : numpy.ndarray
        ``(n,)`` rewards.
    terminated, truncated : numpy.ndarray
        ``(n,)`` booleans: how each episode ended, if it did.
    """

    next_obs: np.ndarray
    obs: np.ndarray
    rewards: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray


class Collectors(Protocol):
    """What the training loop needs of its environments."""

    num_envs: int

    def reset(self, seed: int | None = None) -> np.ndarray: ...

    def step_async(self, actions: np.ndarray) -> None: ...

    def step_wait(self) -> Transitions: ...

    def close(self) -> None: ...


def _one_step(env: gym.Env, action: np.ndarray) -> tuple[Any, ...]:
    """Step ``env``, resetting it when its episode ends (same-step autoreset)."""
    next_obs, reward, terminated, truncated, _ = env.step(action)
    obs = next_obs
    if terminated or truncated:
        obs, _ = env.reset()
    return next_obs, obs, float(reward), bool(terminated), bool(truncated)


def _stack(steps: Sequence[tuple[Any, ...]]) -> Transitions:
    next_obs, obs, rewards, terminated, truncated = zip(*steps, strict=True)
    return Transitions(np.stack([np.asarray(o) for o in next_obs]),
                       np.stack([np.asarray(o) for o in obs]),
                       np.asarray(rewards, dtype=np.float64),
                       np.asarray(terminated, dtype=bool), np.asarray(truncated, dtype=bool))


class OneEnv:
    """One environment in this process, seen as a collector of ``n = 1``.

    Parameters
    ----------
    env : gymnasium.Env
        The training env; :attr:`env` stays reachable (and picklable) for checkpoints.
    """

    num_envs = 1

    def __init__(self, env: gym.Env) -> None:
        self.env = env
        self._action: np.ndarray | None = None

    def reset(self, seed: int | None = None) -> np.ndarray:
        obs, _ = self.env.reset(seed=seed)
        return np.asarray(obs)[None]

    def step_async(self, actions: np.ndarray) -> None:
        self._action = np.asarray(actions)[0]

    def step_wait(self) -> Transitions:
        action, self._action = self._action, None
        return _stack([_one_step(self.env, action)])

    def close(self) -> None:
        self.env.close()


class _VectorCollectors:
    """gymnasium's ``AsyncVectorEnv`` (same-step autoreset) behind :class:`Collectors`."""

    def __init__(self, env_fn: EnvFactory, n: int) -> None:
        self._vec = gym.vector.AsyncVectorEnv(
            [env_fn] * n, context="spawn", shared_memory=False,
            autoreset_mode=gym.vector.AutoresetMode.SAME_STEP)
        self.num_envs = n

    def reset(self, seed: int | None = None) -> np.ndarray:
        obs, _ = self._vec.reset(seed=seed)
        return np.asarray(obs)

    def step_async(self, actions: np.ndarray) -> None:
        self._vec.step_async(np.asarray(actions))

    def step_wait(self) -> Transitions:
        obs, rewards, terminated, truncated, info = self._vec.step_wait()
        next_obs = np.array(obs, copy=True)
        ended = np.asarray(info.get("_final_obs", np.zeros(self.num_envs, bool)), dtype=bool)
        for i in np.flatnonzero(ended):
            next_obs[i] = info["final_obs"][i]
        return Transitions(next_obs, np.asarray(obs), np.asarray(rewards, dtype=np.float64),
                           np.asarray(terminated, bool), np.asarray(truncated, bool))

    def close(self) -> None:
        self._vec.close()


def process_collectors(env_fn: EnvFactory, n: int) -> Collectors:
    """``n`` environments from ``env_fn`` in spawned processes (``n >= 2``).

    ``env_fn`` must be picklable, and a script that trains this way must guard its entry
    point with ``if __name__ == "__main__":`` (multiprocessing's ``spawn``).
    """
    if mp.current_process().daemon:
        raise ConfigurationError("collectors > 1 cannot start inside a daemon process "
                                 "(an evaluation or pool worker); use collectors = 1 there")
    return _VectorCollectors(env_fn, n)


class _EnvActor:
    """One environment inside a Ray actor."""

    def __init__(self, env_fn: EnvFactory) -> None:
        import torch

        torch.set_num_threads(1)
        self.env = env_fn()

    def reset(self, seed: int | None) -> np.ndarray:
        return np.asarray(self.env.reset(seed=seed)[0])

    def step(self, action: np.ndarray) -> tuple[Any, ...]:
        return _one_step(self.env, action)


class RayCollectors:
    """``n`` environments from ``env_fn``, each in a Ray actor of one CPU.

    Parameters
    ----------
    env_fn : callable
        Picklable env factory (Ray ships it to the actors).
    n : int
        Environments.
    address : str, optional
        A running cluster to join; by default a local one of ``n`` CPUs is started and
        shut down again by :meth:`close`.
    """

    def __init__(self, env_fn: EnvFactory, n: int, address: str | None = None) -> None:
        self._session = contextlib.ExitStack()
        self._ray = ray = self._session.enter_context(ray_session(n, address))
        actor_cls = ray.remote(num_cpus=1)(_EnvActor)
        self._actors = [actor_cls.remote(env_fn) for _ in range(n)]
        self._refs: list[Any] = []
        self.num_envs = n

    def reset(self, seed: int | None = None) -> np.ndarray:
        refs = [a.reset.remote(None if seed is None else seed + i)
                for i, a in enumerate(self._actors)]
        return np.stack([ray_get(self._ray, r) for r in refs])

    def step_async(self, actions: np.ndarray) -> None:
        self._refs = [a.step.remote(np.asarray(act))
                      for a, act in zip(self._actors, actions, strict=True)]

    def step_wait(self) -> Transitions:
        refs, self._refs = self._refs, []
        return _stack([ray_get(self._ray, r) for r in refs])

    def close(self) -> None:
        for actor in self._actors:
            self._ray.kill(actor)
        self._actors = []
        self._session.close()


def make_collectors(env_fn: EnvFactory, n: int, backend: str = "process",
                    address: str | None = None) -> Collectors:
    """The collectors of a run with ``n >= 2`` environments on ``backend``.

    Parameters
    ----------
    env_fn : callable
        Picklable env factory.
    n : int
        Environments stepped at once (2 or more).
    backend : {"process", "ray"}
        Spawned local processes, or Ray actors (``address``: a cluster to join).

    Raises
    ------
    ConfigurationError
        An unknown back-end, fewer than two environments, or Ray not installed.
    """
    if int(n) < 2:
        raise ConfigurationError(f"make_collectors needs n >= 2 environments, got {n}")
    if backend == "process":
        return process_collectors(env_fn, int(n))
    if backend == "ray":
        return RayCollectors(env_fn, int(n), address)
    raise ConfigurationError(
        f"collector back-end must be one of {COLLECTOR_BACKENDS}, got {backend!r}")


__all__ = ["Collectors", "OneEnv", "RayCollectors", "Transitions",
           "make_collectors", "process_collectors"]
