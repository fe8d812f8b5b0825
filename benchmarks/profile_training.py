"""Where a training step's wall time goes: DDPG on the robot task with the training plant.

Builds the env exactly as ``laelaps train SCENARIO --plant NAME`` does
(:func:`laelaps.tasks.scenario_env` with the ``--plant`` preset overlay) and runs
``--steps`` agent steps (1 s each, 1000 master steps of 1 ms) with seeded random actions,
episodes reset as in training. The attribution:

* plant step, controller step: the two components' ``do_step`` calls, timed by
  replacing each component's bound ``do_step`` with a ``time.perf_counter`` wrapper
  (an instance attribute: the master's schedule calls ``comp.do_step``);
* master's exchange and overhead: the wrapped ``Master.step`` minus the two components;
* env's own work: ``LaelapsEnv.step`` and ``reset`` minus the master steps inside them
  (action, observation, reward, limits, the restore of an episode start);
* agent act + store: ``DDPG.act(obs, explore=True)`` and ``DDPG.observe``, per step;
* learner update: ``DDPG.step()`` (one gradient step, the paper's settings: 500-400
  MLPs, batch 128) on a replay buffer filled with ``--replay`` random transitions, torch
  on one thread as ``train`` sets it, timed separately;
* evaluation: an evaluation is ``--eval-episodes`` deterministic episodes every
  ``--eval-interval`` agent steps. One episode is measured (its env built with
  ``--eval-time-limit``), and its cost per agent step, plus its reset, is scaled to
  episodes of ``--eval-length`` agent steps (default: the task's time limit, i.e.
  episodes that never fall, the upper bound); the row is that cost spread over the
  interval.

The checkpoint written with each evaluation is not counted. The same steps (same seeds,
same actions) are run without the wrappers too, alternated with the wrapped runs
``--repeats`` times, to show the wrapping's cost; the table is the wrapped run with the
least wall time, the unwrapped figure the best of its runs. Under load the two differ by
noise more than by the wrapping, so the wrappers' own cost is also given as their
timed calls times the measured cost of one wrapped call of a no-op. Everything runs in one
process.

Run: .venv/bin/python benchmarks/profile_training.py [--plant minimal|exudyn] [--steps 60]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_SCENARIO = ROOT / "scenarios" / "ramp_up_10.toml"


def build_env_fn(scenario: Path, plant: str, time_limit: float | None = None):
    """The env factory of ``laelaps train SCENARIO --plant PLANT`` (``time_limit`` in s
    overrides the task's when given)."""
    from laelaps.options import preset_overlay
    from laelaps.tasks import scenario_env

    _, env_fn = scenario_env(scenario, time_limit, None, {}, (preset_overlay("plant", plant),))
    return env_fn


class Timer:
    """Accumulated wall time (s) and call count of one wrapped callable."""

    def __init__(self) -> None:
        self.total = 0.0
        self.calls = 0


def wrap(obj, name: str, timer: Timer) -> None:
    """Replace ``obj.name`` by a timed call of the bound original (on the instance)."""
    original = getattr(obj, name)
    clock = time.perf_counter

    def timed(*args, **kwargs):
        t0 = clock()
        try:
            return original(*args, **kwargs)
        finally:
            timer.total += clock() - t0
            timer.calls += 1

    setattr(obj, name, timed)


def unwrap(obj, *names: str) -> None:
    for name in names:
        obj.__dict__.pop(name, None)


def run_env(env, steps: int, seed: int) -> tuple[float, int]:
    """``steps`` agent steps with seeded uniform random actions, resetting ended episodes.

    Returns the wall time of the env calls (step and reset, s) and the episodes ended.
    """
    rng = np.random.default_rng(seed)
    clock = time.perf_counter
    t0 = clock()
    env.reset(seed=seed)
    wall = clock() - t0
    ended = 0
    for _ in range(steps):
        action = rng.uniform(-1.0, 1.0, 8).astype(np.float32)
        t0 = clock()
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            ended += 1
            env.reset()
        wall += clock() - t0
    return wall, ended


def wrapper_cost(calls: int = 200_000) -> float:
    """Seconds a :func:`wrap` adds to one call (a wrapped no-op less the bare no-op)."""

    class Target:
        def noop(self) -> None:
            pass

    bare, wrapped = Target(), Target()
    wrap(wrapped, "noop", Timer())
    clock = time.perf_counter
    best = {}
    for name, obj in (("bare", bare), ("wrapped", wrapped)) * 3:
        f = obj.noop
        t0 = clock()
        for _ in range(calls):
            f()
        best[name] = min(best.get(name, 1e9), clock() - t0)
    return max(0.0, (best["wrapped"] - best["bare"]) / calls)


def profile_env(env, steps: int, seed: int) -> dict[str, float]:
    """Seconds in each part over ``steps`` agent steps (wrapped run)."""
    m = env.master
    cfg = env.config
    plant, controller = m.components[cfg.plant], m.components[cfg.controller]
    timers = {"plant": Timer(), "controller": Timer(), "master": Timer()}
    wrap(plant, "do_step", timers["plant"])
    wrap(controller, "do_step", timers["controller"])
    wrap(m, "step", timers["master"])
    try:
        wall, ended = run_env(env, steps, seed)
    finally:
        unwrap(plant, "do_step")
        unwrap(controller, "do_step")
        unwrap(m, "step")
    p, c, ms = (timers[k].total for k in ("plant", "controller", "master"))
    return {"plant": p, "controller": c, "exchange": ms - p - c, "env": wall - ms,
            "wall": wall, "master_steps": timers["master"].calls,
            "wrapped_calls": sum(t.calls for t in timers.values()), "episodes_ended": ended}


def profile_agent(obs_dim: int, act_dim: int, replay: int, updates: int, seed: int
                  ) -> tuple[float, float]:
    """Seconds per ``DDPG.step()`` and per ``act`` + ``observe``, the paper's settings."""
    import torch

    from agent.config import DDPGConfig
    from agent.ddpg import DDPG

    torch.set_num_threads(1)
    cfg = DDPGConfig(seed=seed)
    agent = DDPG(obs_dim, act_dim, cfg)
    rng = np.random.default_rng(seed)
    buf = agent.buffer
    n = min(replay, buf.capacity)
    buf.obs[:n] = rng.normal(size=(n, obs_dim))
    buf.next_obs[:n] = rng.normal(size=(n, obs_dim))
    buf.action[:n] = rng.uniform(-1.0, 1.0, (n, act_dim))
    buf.reward[:n] = rng.normal(0.0, 0.05, n)
    buf.pos, buf.size = n % buf.capacity, n
    clock = time.perf_counter
    for _ in range(3):
        agent.step()             # first calls allocate the optimiser state
    t0 = clock()
    for _ in range(updates):
        agent.step()
    per_update = (clock() - t0) / updates
    obs = rng.normal(size=obs_dim).astype(np.float32)
    t0 = clock()
    for _ in range(updates):
        a = agent.act(obs, explore=True)
        agent.observe(obs, a, 0.0, obs, False)
    per_act = (clock() - t0) / updates
    return per_update, per_act


def profile_eval_episode(env, hidden: tuple[int, int], seed: int) -> tuple[float, float, int]:
    """One deterministic episode of a fresh actor, as the evaluator plays it.

    Returns the reset's seconds, the seconds per agent step and the agent steps played.
    """
    import torch

    from agent.ddpg import Actor
    from agent.parallel import actor_policy

    torch.manual_seed(seed)
    obs_dim, act_dim = env.observation_space.shape[0], env.action_space.shape[0]
    policy = actor_policy(Actor(obs_dim, act_dim, hidden).eval())
    clock = time.perf_counter
    t0 = clock()
    obs, _ = env.reset(seed=seed)
    t_reset = clock() - t0
    n, done = 0, False
    t0 = clock()
    while not done:
        obs, _, terminated, truncated, _ = env.step(policy(obs))
        done = terminated or truncated
        n += 1
    return t_reset, (clock() - t0) / n, n


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--plant", default="minimal", choices=("minimal", "exudyn"),
                        help="plant preset of scenarios/plants (default minimal)")
    parser.add_argument("--scenario", type=Path, default=DEFAULT_SCENARIO,
                        help="scenario file of the task (default scenarios/ramp_up_10.toml)")
    parser.add_argument("--steps", type=int, default=60, help="agent steps profiled (60)")
    parser.add_argument("--repeats", type=int, default=2,
                        help="unwrapped and wrapped runs, alternated; the best of each "
                             "is shown (2)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--replay", type=int, default=10_000,
                        help="transitions in the replay buffer (default 10000, its capacity)")
    parser.add_argument("--updates", type=int, default=30,
                        help="DDPG.step() calls timed (30)")
    parser.add_argument("--eval-time-limit", type=float, default=10.0, metavar="S",
                        help="time limit of the measured evaluation episode, s (10)")
    parser.add_argument("--eval-length", type=float, default=None, metavar="STEPS",
                        help="agent steps per evaluation episode assumed for the share "
                             "(default: the task's time limit / agent period)")
    parser.add_argument("--eval-interval", type=int, default=500)
    parser.add_argument("--eval-episodes", type=int, default=2)
    args = parser.parse_args()

    from agent.config import DDPGConfig

    env_fn = build_env_fn(args.scenario, args.plant)
    env = env_fn()
    cfg = env.config
    obs_dim, act_dim = env.observation_space.shape[0], env.action_space.shape[0]
    run_env(env, 1, args.seed + 1)          # warm-up: numba's cached code, first calls

    plain, wrapped = [], []
    for _ in range(args.repeats):      # alternated, so that load changes hit both alike
        plain.append(run_env(env, args.steps, args.seed)[0])
        wrapped.append(profile_env(env, args.steps, args.seed))
    t_plain = min(plain)
    parts = min(wrapped, key=lambda p: p["wall"])
    env.close()

    per_update, per_act = profile_agent(obs_dim, act_dim, args.replay, args.updates,
                                        args.seed)

    eval_env = build_env_fn(args.scenario, args.plant, args.eval_time_limit)()
    t_reset, per_eval_step, eval_n = profile_eval_episode(eval_env, DDPGConfig().hidden,
                                                          args.seed)
    eval_env.close()
    length = args.eval_length if args.eval_length is not None \
        else cfg.time_limit / cfg.agent_period
    per_eval = args.eval_episodes * (t_reset + length * per_eval_step) / args.eval_interval

    n = args.steps
    rows = [
        ("plant step (do_step)", parts["plant"] / n),
        ("controller step (do_step)", parts["controller"] / n),
        ("master exchange + overhead", parts["exchange"] / n),
        ("env's own work (action, obs, reward, resets)", parts["env"] / n),
        ("agent act + store transition", per_act),
        ("learner update (DDPG.step, batch 128)", per_update),
        (f"evaluation ({args.eval_episodes} x {length:g} steps / {args.eval_interval})",
         per_eval),
    ]
    total = sum(v for _, v in rows)
    print(f"plant {args.plant}, {args.scenario.name}, {n} agent steps with random actions, "
          f"{parts['master_steps']} master steps, {parts['episodes_ended']} episodes ended, "
          f"best of {args.repeats}")
    print(f"evaluation episode measured: {eval_n} agent steps (time limit "
          f"{args.eval_time_limit:g} s), {per_eval_step * 1e3:.1f} ms per step, reset "
          f"{t_reset * 1e3:.1f} ms; share assumes {length:g}-step episodes")
    print(f"replay {min(args.replay, DDPGConfig().buffer_size)} transitions, "
          f"{args.updates} updates timed")
    print()
    print(f"| {'part':52s} | {'ms per agent step':>17s} | {'share %':>7s} |")
    print(f"|{'-' * 54}|{'-' * 19}|{'-' * 9}|")
    for name, seconds in rows:
        print(f"| {name:52s} | {seconds * 1e3:17.2f} | {100 * seconds / total:7.1f} |")
    print(f"| {'total':52s} | {total * 1e3:17.2f} | {100.0:7.1f} |")
    print()
    wrapped, plain = parts["wall"] / n, t_plain / n
    cost = wrapper_cost() * parts["wrapped_calls"] / n
    print(f"env stepping per agent step: wrapped {wrapped * 1e3:.2f} ms, unwrapped "
          f"{plain * 1e3:.2f} ms (wrapped / unwrapped {wrapped / plain:.3f}); the wrappers' "
          f"own cost, {parts['wrapped_calls'] / n:.0f} timed calls per agent step: "
          f"{cost * 1e3:.2f} ms ({100 * cost / wrapped:.1f} %)")


if __name__ == "__main__":
    main()
