"""Sanity benchmark: the project's DDPG on gymnasium Pendulum-v1.

Trains ``agent.train`` (the same code that trains the robot) for ``--steps`` agent steps
(20 000) on each of ``--seeds`` (0 1 2), with the paper's settings (``paper``) and/or the
settings of the standard Pendulum task (``pendulum``), then scores the final and the best
actor on 10 deterministic episodes (seeds never used in training or its evaluations) and
prints a table. Target: mean return >= -200 in at least 2 of 3 seeds.

``--speed N`` instead trains N steps twice, with evaluation inline and in a second
process, and prints the steps/s of both.

Pendulum's torque in [-2, 2] N.m is reached through ``agent.train.UnitActions``, which maps
the actor's [-1, 1] linearly onto it.

Usage::

    .venv/bin/python benchmarks/bench_ddpg_pendulum.py                 # both configs
    .venv/bin/python benchmarks/bench_ddpg_pendulum.py --config pendulum --seeds 0
    .venv/bin/python benchmarks/bench_ddpg_pendulum.py --speed 3000
"""

from __future__ import annotations

import argparse
import functools
import shutil
import sys
import time
from dataclasses import replace
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from agent.checkpoint import load_policy  # noqa: E402
from agent.ddpg import DDPGConfig  # noqa: E402
from agent.parallel import run_episodes  # noqa: E402
from agent.train import TrainConfig, gym_env_factory, make_gym_env, train  # noqa: E402

TARGET = -200.0
SCORE_SEED = 5_000_000  # scoring episodes use seeds SCORE_SEED + i, unseen in training

def returns(policy_path: Path, env_fn, episodes: int) -> list[float]:
    """Returns of deterministic episodes of a saved policy on seeds SCORE_SEED + i."""
    env = env_fn()
    try:
        seeds = [SCORE_SEED + i for i in range(episodes)]
        return [r.reward for r in run_episodes(env, load_policy(policy_path), seeds)]
    finally:
        env.close()


#: Settings per benchmark configuration; everything not named keeps the paper's default.
CONFIGS: dict[str, dict[str, object]] = {
    "paper": {},
    # What the standard Pendulum task needs: faster learning rates and target updates,
    # a longer memory, a random warm-up and small uncorrelated noise (episodes are 200
    # steps of 0.05 s; the paper's OU noise with sigma 0.2 per step is very strong there).
    "pendulum": {"actor_lr": 1e-3, "critic_lr": 1e-3, "tau": 0.005, "buffer_size": 100_000,
                 "warmup": 1_000, "warmup_actions": "uniform", "noise": "gaussian",
                 "ou_sigma": 0.1},
}


class CostlyStep(gym.Wrapper):
    """Pendulum with ``cost_ms`` of busy CPU work per step: a stand-in for a heavy plant."""

    def __init__(self, env: gym.Env, cost_ms: float) -> None:
        super().__init__(env)
        self.cost_s = cost_ms / 1e3

    def step(self, action):
        end = time.perf_counter() + self.cost_s
        while time.perf_counter() < end:
            pass
        return self.env.step(action)


def make_costly_pendulum(cost_ms: float) -> gym.Env:
    return CostlyStep(make_gym_env("Pendulum-v1"), cost_ms)


def run_one(name: str, seed: int, steps: int, episodes: int, out_root: Path,
            parallel: bool, env_cost_ms: float = 0.0) -> dict[str, float]:
    env_fn = (functools.partial(make_costly_pendulum, env_cost_ms) if env_cost_ms > 0
              else gym_env_factory("Pendulum-v1"))
    ddpg = replace(DDPGConfig(seed=seed), **CONFIGS[name])
    cfg = TrainConfig(total_steps=steps, eval_interval=500, eval_episodes=2,
                      parallel_eval=parallel, progress=None, ddpg=ddpg)
    out = out_root / name / f"seed{seed}"
    shutil.rmtree(out, ignore_errors=True)
    t0 = time.perf_counter()
    res = train(env_fn, cfg, out)
    wall = time.perf_counter() - t0
    final = returns(res.latest_actor, env_fn, episodes)
    best = returns(res.best_actor, env_fn, episodes)
    return {"final": float(np.mean(final)), "best": float(np.mean(best)),
            "best_eval": res.best_eval_reward, "steps_per_s": res.steps_per_s, "wall_s": wall}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=20_000)
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("--config", choices=[*CONFIGS, "both"], default="both")
    p.add_argument("--episodes", type=int, default=10)
    p.add_argument("--parallel", action="store_true", help="evaluate in a second process")
    p.add_argument("--speed", type=int, default=0, metavar="N",
                   help="only measure steps/s over N steps, serial vs parallel evaluation")
    p.add_argument("--env-cost", type=float, default=0.0, metavar="MS",
                   help="with --speed: busy CPU work per env step, ms (a heavy plant)")
    p.add_argument("--out", type=Path, default=Path("runs/bench_ddpg_pendulum"))
    args = p.parse_args(argv)
    torch.set_num_threads(1)
    names = list(CONFIGS) if args.config == "both" else [args.config]

    if args.speed:
        print(f"DDPG on Pendulum-v1, {args.speed} steps, config {names[0]}, seed "
              f"{args.seeds[0]}, env cost {args.env_cost:g} ms/step: evaluation every 500 "
              "steps, 2 episodes of 200 steps")
        print(f"{'evaluation':<12} {'steps/s':>9} {'wall s':>8}")
        for parallel in (False, True):
            r = run_one(names[0], args.seeds[0], args.speed, 1, args.out / "speed", parallel,
                        args.env_cost)
            label = "2nd process" if parallel else "inline"
            print(f"{label:<12} {r['steps_per_s']:9.1f} {r['wall_s']:8.1f}", flush=True)
        return 0

    print(f"DDPG on Pendulum-v1: {args.steps} steps per run, score = mean return of "
          f"{args.episodes} deterministic episodes (target >= {TARGET:g})")
    print(f"{'config':<9} {'seed':>4} {'final':>9} {'best':>9} {'best eval':>10} "
          f"{'steps/s':>8} {'wall s':>7}", flush=True)
    summary = []
    for name in names:
        passed = 0
        for seed in args.seeds:
            r = run_one(name, seed, args.steps, args.episodes, args.out, args.parallel)
            passed += r["final"] >= TARGET
            print(f"{name:<9} {seed:>4} {r['final']:9.1f} {r['best']:9.1f} "
                  f"{r['best_eval']:10.1f} {r['steps_per_s']:8.1f} {r['wall_s']:7.0f}",
                  flush=True)
        summary.append(f"{name}: final actor >= {TARGET:g} in {passed} of {len(args.seeds)} "
                       "seeds")
    print("\n".join(summary))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
