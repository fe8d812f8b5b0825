"""Evaluation of a policy on seeded episodes: the one path used by every command.

``laelaps evaluate``, ``laelaps select``, ``laelaps results``, the demo and the figures
all come here. What it does:

* loads a policy file or the fixed-centre ``baseline`` (:func:`load_actor`) and refuses a
  task it does not fit (:func:`check_fits`: the observation and agent period recorded in
  the policy file or its card);
* runs one deterministic episode per seed (:func:`run_episode`), recording the body pose
  and torques at 100 Hz (optionally saved as ``episode-<seed>.npz``), and summarises each
  episode and the whole evaluation (:func:`summarize`, with a 95 % Wilson interval);
* spreads the episodes over processes (:func:`evaluate_policy`, through
  :func:`agent.parallel.map_in_processes`): an episode depends on its seed and start
  alone, so the report is the same for any number of workers (but for wall times).
"""

from __future__ import annotations

import pickle
import time
from collections import OrderedDict
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from cosim.errors import ConfigurationError

#: The policy name of the fixed ellipse centres (a zero action): no learned layer.
BASELINE = "baseline"

Actor = Callable[[np.ndarray], np.ndarray]


def load_actor(name: str) -> tuple[Actor, Any]:
    """``(act, policy)`` for a policy file, or the baseline (``policy`` None).

    ``act(obs)`` returns the action in [-1, 1]; the baseline's is zero, which holds the
    ellipse centres at the controller's start values.
    """
    if name == BASELINE:
        return (lambda obs: np.zeros(8, dtype=np.float32)), None
    from .checkpoint import load_policy

    policy = load_policy(name)
    return policy, policy


def policy_label(name: str) -> str:
    """How a report names the policy: ``baseline (fixed centres)`` or its absolute path."""
    return "baseline (fixed centres)" if name == BASELINE else str(Path(name).resolve())


def check_fits(name: str, config: Any) -> None:
    """Refuse, with a one-line ConfigurationError, a task the policy does not fit.

    A policy fits a task (an :class:`agent.env.EnvConfig`) that observes what it
    observes, in order, and acts at its agent period; both are recorded in the policy
    file (its card, or plain metadata). A file that records neither is checked by its
    observation length only. The baseline observes nothing and fits every task.
    """
    if name == BASELINE:
        return
    from .cards import check_fits as card_fits
    from .checkpoint import load_policy

    policy = load_policy(name)
    want = tuple(config.observe)
    if policy.obs_dim != len(want):
        raise ConfigurationError(
            f"policy {name} observes {policy.obs_dim} values; this task observes "
            f"{', '.join(want)} (set [task] observe in the scenario to match)")
    card_fits(policy.metadata, want, config.agent_period, name)


def _recorder(env: Any) -> Any:
    """The env master's recorder of the evaluated signals (one per env, reused)."""
    rec = getattr(env, "_evaluation_recorder", None)
    if rec is None:
        plant, ctrl = env.config.plant, env.config.controller
        names = [f"{plant}.body.{n}" for n in ("x", "y", "z", "roll", "pitch", "yaw",
                                               "wx", "wy", "wz")]
        names.append(f"{plant}.*.angle")  # hip and knee motor angles, for animations
        rec = env.master.add_recorder(names + [f"{ctrl}.*.torque"], decimation=10)
        env._evaluation_recorder = rec
    return rec


def play(env: Any, act: Actor, seed: int, options: dict[str, Any] | None = None,
         on_reset: Callable[[dict[str, Any]], None] | None = None, max_steps: int | None = None
         ) -> tuple[float, int, bool, bool, dict[str, Any]]:
    """The episode loop: reset with ``seed``, act until the episode ends.

    Returns ``(return, agent steps, terminated, truncated, last info)``; ``on_reset``
    sees the reset's info; ``max_steps`` caps the length (then truncated). Every
    episode the project runs, in training and in evaluation, runs here.
    """
    obs, info = env.reset(seed=int(seed), options=options)
    if on_reset is not None:
        on_reset(info)
    total, n, terminated, truncated, info = 0.0, 0, False, False, {}
    while not (terminated or truncated):
        obs, reward, terminated, truncated, info = env.step(act(obs))
        total += float(reward)
        n += 1
        if max_steps is not None and n >= max_steps:
            truncated = True
    return total, n, bool(terminated), bool(truncated), info


def run_episode(env: Any, act: Actor, seed: int, start: int | None = None,
                folder: Path | None = None) -> dict[str, Any]:
    """One deterministic episode from ``seed`` (and start ``start``); its record.

    Parameters
    ----------
    env : LaelapsEnv
        The task.
    act : callable
        ``obs -> action`` in [-1, 1].
    seed : int
        The episode's seed (it draws the start and any randomised parameter).
    start : int, optional
        The start (``reset`` option ``start_steps``, control steps of neutral trotting);
        default: the seeded draw.
    folder : Path, optional
        Where the recorded signals go, as ``episode-<seed>.npz`` and ``.csv`` (100 Hz).

    Returns
    -------
    dict
        ``seed``, ``start_steps``, ``reward``, ``success``, ``reason``, ``failure``,
        ``sim_time`` (s), ``distance`` (m along the slope), ``drift`` (m, signed),
        ``final_x``, ``final_y``, ``final_z`` (m), ``max_roll``, ``max_pitch``,
        ``max_yaw`` (rad), ``max_torque`` (N.m), ``wall_time`` (s), and ``randomized``
        (the drawn parameters) when the task draws any.
    """
    began = time.perf_counter()
    master, rec = env.master, _recorder(env)
    plant = env.config.plant
    start_info: dict[str, Any] = {}

    def on_reset(info: dict[str, Any]) -> None:
        start_info.update(info)
        rec.clear()
        rec.sample(master.time)

    total, _, _, _, info = play(env, act, seed, {"start_steps": start}, on_reset)
    start_steps, randomized = start_info.get("start_steps"), start_info.get("randomized")
    a = rec.arrays()
    if folder is not None:
        rec.to_npz(Path(folder) / f"episode-{int(seed)}.npz")
        rec.to_csv(Path(folder) / f"episode-{int(seed)}.csv")
    torques = [v for k, v in a.items() if k.endswith(".torque")]

    def peak(name: str) -> float:
        return float(np.max(np.abs(a[f"{plant}.body.{name}"])))

    return {
        "seed": int(seed), "start_steps": start_steps, "reward": total,
        **({"randomized": randomized} if randomized else {}),
        "success": bool(info.get("success", False)),
        "reason": info.get("reason"), "failure": info.get("failure"),
        "sim_time": info.get("time"),
        "distance": info.get("distance"), "drift": info.get("drift"),
        "final_x": float(a[f"{plant}.body.x"][-1]), "final_y": float(a[f"{plant}.body.y"][-1]),
        "final_z": float(a[f"{plant}.body.z"][-1]),
        "max_roll": peak("roll"), "max_pitch": peak("pitch"), "max_yaw": peak("yaw"),
        "max_torque": float(max(np.max(np.abs(t)) for t in torques)) if torques else None,
        "wall_time": time.perf_counter() - began,
    }


def summarize(episodes: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The evaluation report of episode records (as :func:`run_episode` makes them).

    ``episodes``, ``successes``, ``success_rate`` with its 95 % Wilson interval
    (``success_interval``, scipy.stats), ``distinct_starts`` (None when a start is
    unknown), ``mean_reward``, ``mean_distance`` (m) and the records, by seed.
    """
    from scipy.stats import binomtest

    episodes = sorted(episodes, key=lambda e: e["seed"])
    n = len(episodes)
    wins = sum(bool(e["success"]) for e in episodes)
    starts = [e.get("start_steps") for e in episodes]
    ci = binomtest(wins, n).proportion_ci(0.95, method="wilson")
    return {
        "episodes": n,
        "successes": wins,
        # episodes of one start are the same episode unless the task randomises more
        "distinct_starts": None if None in starts else len(set(starts)),
        "success_rate": wins / n,
        "success_interval": [float(ci.low), float(ci.high)],
        "mean_reward": float(np.mean([e["reward"] for e in episodes])),
        "mean_distance": float(np.mean([e["distance"] or 0.0 for e in episodes])),
        "episode": list(episodes),
    }


def evaluate(env: Any, act: Actor, seeds: Sequence[int], folder: Path | None = None,
             starts: Sequence[int] | None = None,
             on_episode: Callable[[dict[str, Any]], None] | None = None) -> dict[str, Any]:
    """Run one episode per seed in ``env`` (from ``starts``, when given); the report."""
    seeds = list(seeds)
    starts = [None] * len(seeds) if starts is None else list(starts)
    if len(starts) != len(seeds):
        raise ValueError(f"evaluate: {len(starts)} starts for {len(seeds)} seeds")
    episodes = []
    for seed, start in zip(seeds, starts, strict=True):
        episodes.append(run_episode(env, act, seed, start, folder))
        if on_episode is not None:
            on_episode(episodes[-1])
    return summarize(episodes)


# Each worker process (and this one) keeps the envs of its latest tasks (a task: one env
# factory) and its actors, so that a task's episodes after its first build nothing.
_ENVS: OrderedDict[bytes, Any] = OrderedDict()
_ACTORS: dict[str, Actor] = {}
_KEEP_ENVS = 4


def cached_env(env_fn: Callable[[], Any]) -> Any:
    """The env of ``env_fn`` this process keeps (built on first use; the 4 latest kept)."""
    key = pickle.dumps(env_fn)
    if key in _ENVS:
        _ENVS.move_to_end(key)
        return _ENVS[key]
    _ENVS[key] = env_fn()
    while len(_ENVS) > _KEEP_ENVS:
        _ENVS.popitem(last=False)[1].close()
    return _ENVS[key]


def close_cached_envs() -> None:
    """Close the envs :func:`episode_job` keeps in this process."""
    while _ENVS:
        _ENVS.popitem()[1].close()


def episode_job(env_fn: Callable[[], Any], name: str, seed: int, start: int | None = None,
                folder: str | None = None) -> dict[str, Any]:
    """One episode of the policy ``name`` on the task of ``env_fn``: its record.

    The job every process pool runs (:func:`evaluate_policies`, ``laelaps sweep`` on
    processes or Ray): picklable arguments, the env and the actor kept in the process
    for the next job.
    """
    if name not in _ACTORS:
        _ACTORS[name] = load_actor(name)[0]
    return run_episode(cached_env(env_fn), _ACTORS[name], seed, start,
                       None if folder is None else Path(folder))


def evaluate_policies(env_fn: Callable[[], Any], names: Sequence[str], seeds: Sequence[int],
                      folders: Sequence[Path | None] | None = None,
                      starts: Sequence[int] | None = None, workers: int = 1,
                      on_episode: Callable[[dict[str, Any]], None] | None = None
                      ) -> list[dict[str, Any]]:
    """Evaluate each policy of ``names`` (files, or ``"baseline"``) on the same episodes.

    Parameters
    ----------
    env_fn : callable
        Builds the task's env; picklable when ``workers`` > 1.
    names : sequence of str
        Policy files or :data:`BASELINE`.
    seeds : sequence of int
        One episode per seed, for each policy.
    folders : sequence of Path or None, optional
        Per policy, where each episode's signals go (``episode-<seed>.npz``).
    starts : sequence of int, optional
        The start of each seed's episode (default: the seeded draw).
    workers : int
        Processes to spread the episodes over (1: this process).
    on_episode : callable, optional
        Called with each finished episode's record (in the order they finish).

    Returns
    -------
    list of dict
        One report (:func:`summarize`) per policy, in the order of ``names``.
    """
    from .parallel import map_in_processes

    if not names:
        return []
    seeds = [int(s) for s in seeds]
    starts = [None] * len(seeds) if starts is None else list(starts)
    if len(starts) != len(seeds):
        raise ValueError(f"evaluate: {len(starts)} starts for {len(seeds)} seeds")
    folders = [None] * len(names) if folders is None else list(folders)
    if workers <= 1 or len(seeds) * len(names) < 2:
        env = env_fn()
        try:
            return [evaluate(env, load_actor(name)[0], seeds, folder, starts, on_episode)
                    for name, folder in zip(names, folders, strict=True)]
        finally:
            env.close()
    jobs = [(env_fn, name, seed, start, None if folder is None else str(folder))
            for name, folder in zip(names, folders, strict=True)
            for seed, start in zip(seeds, starts, strict=True)]
    records = map_in_processes(episode_job, jobs, workers, on_result=on_episode)
    n = len(seeds)
    return [summarize(records[k * n:(k + 1) * n]) for k in range(len(names))]


def evaluate_policy(env_fn: Callable[[], Any], name: str, seeds: Sequence[int],
                    folder: Path | None = None, starts: Sequence[int] | None = None,
                    workers: int = 1,
                    on_episode: Callable[[dict[str, Any]], None] | None = None
                    ) -> dict[str, Any]:
    """Evaluate one policy (see :func:`evaluate_policies`); its report."""
    return evaluate_policies(env_fn, [name], seeds, [folder], starts, workers, on_episode)[0]
