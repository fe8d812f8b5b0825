"""Train Stable-Baselines3's TD3 on a registered Laelaps task, then evaluate it. One table.

``import agent`` registers the shipped tasks with gymnasium (``laelaps/RampUp10-v0``,
``laelaps/RampDown10-v0``, ``laelaps/RampUp15-v0``, ``laelaps/RampDown15-v0``), so any
library that takes a gymnasium env trains on them: here SB3's TD3 with Gaussian
exploration noise (sigma 0.2 in action units, the scale ``laelaps train`` explores
with), on the minimal-coordinate plant (``plant="minimal"``: the preset
``scenarios/plants/minimal.toml``, no Exudyn, about 0.1 s of wall time per 1 s agent
step). The default few hundred steps show the loop working, not a walking policy (the
project's DDPG trains for thousands: ``laelaps train``).

Then ``--episodes`` seeded episodes of the deterministic policy on a fresh env (seeds
``--seed`` + 1000, + 1001, ...: not the training's), one table row each: return,
distance along the slope (m), final lateral offset (m), agent steps and how the episode
ended; and their mean.

Run: .venv/bin/python examples/train_sb3.py [--steps 200] [--learning-starts 50]
     [--hidden 400 300] [--batch-size 256] [--env laelaps/RampUp10-v0]
     [--plant minimal|exudyn|exudyn-full] [--episodes 3] [--time-limit S]
     [--agent-period S] [--seed 0] [--save runs/train_sb3/td3.zip]
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np

import agent  # noqa: F401 - registers the laelaps/* ids
from agent.registration import PLANTS, TASKS
from cosim import ConfigurationError


@dataclass(frozen=True)
class Episode:
    """One evaluation episode of the trained policy.

    Parameters
    ----------
    seed : int
        The reset's seed.
    reward : float
        Return (sum of the steps' rewards), m along the slope less twice the drift.
    distance : float
        Progress along the slope, m.
    drift : float
        Final lateral offset from the start, m.
    steps : int
        Agent steps.
    end : str
        How it ended: ``"goal"``, ``"time limit"``, a limit (``"yaw"``, ...) or
        ``"plant failure"``.
    """

    seed: int
    reward: float
    distance: float
    drift: float
    steps: int
    end: str


def make_env(args: argparse.Namespace) -> gymnasium.Env:
    """The registered task's env on the chosen plant, with the given episode settings."""
    overrides: dict[str, Any] = {}
    if args.time_limit is not None:
        overrides["time_limit"] = args.time_limit
    if args.agent_period is not None:
        overrides["agent_period"] = args.agent_period
    return gymnasium.make(args.env, plant=args.plant, **overrides)


def train(args: argparse.Namespace) -> Any:
    """TD3 trained for ``args.steps`` agent steps; returns the SB3 model."""
    from stable_baselines3 import TD3
    from stable_baselines3.common.noise import NormalActionNoise

    env = make_env(args)
    n = env.action_space.shape[0]
    model = TD3("MlpPolicy", env, learning_starts=args.learning_starts,
                batch_size=args.batch_size, policy_kwargs={"net_arch": list(args.hidden)},
                action_noise=NormalActionNoise(np.zeros(n), 0.2 * np.ones(n)),
                seed=args.seed, verbose=0)
    model.learn(total_timesteps=args.steps)
    env.close()
    return model


def evaluate(model: Any, env: gymnasium.Env, episodes: int, seed: int) -> list[Episode]:
    """``episodes`` episodes of the deterministic policy, seeds ``seed, seed + 1, ...``."""
    out = []
    for k in range(episodes):
        obs, info = env.reset(seed=seed + k)
        total, steps, done = 0.0, 0, False
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            obs, reward, terminated, truncated, info = env.step(action)
            total += float(reward)
            steps += 1
            done = terminated or truncated
        out.append(Episode(seed + k, total, float(info["distance"]), float(info["drift"]),
                           steps, str(info.get("reason"))))
    return out


def table(episodes: list[Episode]) -> str:
    """The episodes as a markdown table, with their mean as the last row."""
    lines = ["| episode (seed) | return | distance (m) | drift (m) | steps | end |",
             "|---|---|---|---|---|---|"]
    for e in episodes:
        lines.append(f"| {e.seed} | {e.reward:.3f} | {e.distance:.3f} | {e.drift:+.3f} "
                     f"| {e.steps} | {e.end} |")
    mean = {name: float(np.mean([getattr(e, name) for e in episodes]))
            for name in ("reward", "distance", "drift", "steps")}
    lines.append(f"| mean | {mean['reward']:.3f} | {mean['distance']:.3f} "
                 f"| {mean['drift']:+.3f} | {mean['steps']:.1f} | |")
    return "\n".join(lines)


def positive(kind: type) -> Any:
    """An argparse type: a number of ``kind`` > 0."""
    def parse(text: str) -> Any:
        value = kind(text)
        if not (math.isfinite(value) and value > 0):
            raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
        return value
    return parse


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=positive(int), default=200,
                   help="agent steps to train for (default 200)")
    p.add_argument("--learning-starts", type=int, default=50,
                   help="random-action steps before the first update (default 50)")
    p.add_argument("--hidden", type=positive(int), nargs=2, default=[400, 300],
                   metavar=("N1", "N2"),
                   help="hidden layer sizes of actor and critics (default 400 300, SB3's)")
    p.add_argument("--batch-size", type=positive(int), default=256,
                   help="mini-batch of each update (default 256, SB3's)")
    p.add_argument("--env", default="laelaps/RampUp10-v0", choices=sorted(TASKS),
                   help="registered task (default laelaps/RampUp10-v0)")
    p.add_argument("--plant", default="minimal", choices=PLANTS,
                   help="plant preset (default minimal)")
    p.add_argument("--episodes", type=positive(int), default=3,
                   help="evaluation episodes (default 3)")
    p.add_argument("--time-limit", type=positive(float), default=None, metavar="S",
                   help="episode time limit, s (default: the task's, 60)")
    p.add_argument("--agent-period", type=positive(float), default=None, metavar="S",
                   help="time each action is held, s (default: the task's, 1)")
    p.add_argument("--seed", type=int, default=0,
                   help="training seed (default 0); the evaluation's episodes reset with "
                        "seeds SEED + 1000, SEED + 1001, ...")
    p.add_argument("--save", type=Path, default=None, metavar="FILE",
                   help="write the trained model here (SB3 .zip; default: not saved)")
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    if args.learning_starts < 0:
        parser().error(f"--learning-starts must be >= 0, got {args.learning_starts}")
    began = time.perf_counter()
    try:
        model = train(args)
        trained = time.perf_counter() - began
        env = make_env(args)
        episodes = evaluate(model, env, args.episodes, args.seed + 1000)
        env.close()
    except ConfigurationError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"TD3 on {args.env} (plant {args.plant}): {model.num_timesteps} steps, "
          f"{model._n_updates} updates, {trained:.1f} s")
    if args.save is not None:
        args.save.parent.mkdir(parents=True, exist_ok=True)
        model.save(args.save)
        print(f"model: {args.save}")
    print(table(episodes))
    return 0


if __name__ == "__main__":
    sys.exit(main())
