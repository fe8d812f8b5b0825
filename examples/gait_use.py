"""How much of their range the trot's torques and a policy's actions use.

Three diagnostics of the layers below and at the learned one:

- ``torques EVAL_DIR ...``: from the episodes an evaluation recorded
  (``episode-<seed>.npz``, 100 Hz), the share of samples at which each joint's torque is
  at its limit, and the same share and the body's mean angular rates by the time since
  the agent's last decision (tenths of the agent period).
- ``actions POLICY SCENARIO``: the mean, spread and extremes of each action a policy
  takes over seeded episodes (actions -1 .. 1, in the order xc RH RF LF LH, yc RH RF LF LH).
- ``actions ... --front-shift M``: the same policy with its front toes' xc moved M metres
  forward of what it asks (the env's xc range widened, by M or by ``--wide-by``, so that
  every other centre stays where the policy puts it), and the episodes' outcome.

Run: .venv/bin/python examples/gait_use.py torques runs/EVAL_FOLDER
     .venv/bin/python examples/gait_use.py actions policies/ramp_down_10_lateral.pt \\
         scenarios/ramp_down_10_minimal_lateral_1s.toml --episodes 6 --seed 200
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from cosim.errors import ConfigurationError
from laelaps.cli import CliError
from laelaps.training import check_policy_fits, evaluate, scenario_env

ACTION_NAMES = tuple(f"{c} {leg}" for c in ("xc", "yc") for leg in ("RH", "RF", "LF", "LH"))
FRONT = (1, 2)                 # RF, LF in the action order
BINS = 10                      # tenths of the agent period


def torque_use(folders: list[Path], limit: float, agent_period: float,
               body: str = "plant") -> dict[str, object]:
    """Share of samples at the torque limit, per joint and by time since the last decision.

    Parameters
    ----------
    folders : list of Path
        Evaluation folders holding ``episode-*.npz`` (the first sample is the episode's
        start, where the first decision is taken).
    limit : float
        Torque limit, N.m; a sample within 0.1 % of it counts as at the limit.
    agent_period : float
        The agent period, s.
    """
    files = sorted(f for d in folders for f in d.glob("episode-*.npz"))
    if not files:
        raise ConfigurationError(f"no episode-*.npz in {', '.join(map(str, folders))}")
    joints: dict[str, list[np.ndarray]] = {}
    at_limit = np.zeros(BINS)
    rates = np.zeros((BINS, 3))
    counts = np.zeros(BINS)
    for path in files:
        data = np.load(path)
        names = [k for k in data.files if k.endswith(".torque")]
        saturated = np.stack([np.abs(data[k]) >= 0.999 * limit for k in names])
        for k, row in zip(names, saturated, strict=True):
            joints.setdefault(k.split(".", 1)[1].rsplit(".", 1)[0], []).append(row)
        t = data["time"] - data["time"][0]
        tenth = np.minimum((t % agent_period) / agent_period * BINS, BINS - 1).astype(int)
        w = np.stack([np.abs(data[f"{body}.body.{n}"]) for n in ("wx", "wy", "wz")], axis=1)
        for b in range(BINS):
            mask = tenth == b
            at_limit[b] += saturated[:, mask].sum() / len(names)
            rates[b] += w[mask].sum(axis=0)
            counts[b] += mask.sum()
    return {"episodes": len(files),
            "joints": {k: float(np.concatenate(v).mean()) for k, v in joints.items()},
            "by_tenth": [{"at_limit": float(at_limit[b] / counts[b]),
                          "rates": (rates[b] / counts[b]).tolist()} for b in range(BINS)]}


class FrontShifted:
    """``obs -> action`` of ``policy`` with the front toes' xc ``shift`` m further forward.

    The env must map actions to ``xc_range = wide``; every other centre stays where
    ``policy`` puts it under the paper's range ``narrow``.
    """

    def __init__(self, policy, shift: float, narrow: tuple[float, float],
                 wide: tuple[float, float]) -> None:
        self.policy, self.shift = policy, shift
        self.narrow_mid, self.narrow_half = (narrow[0] + narrow[1]) / 2, (narrow[1] - narrow[0]) / 2
        self.wide_mid, self.wide_half = (wide[0] + wide[1]) / 2, (wide[1] - wide[0]) / 2

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return self.moved(self.policy(obs))

    def moved(self, asked: np.ndarray) -> np.ndarray:
        """The action, in the wide range, for the policy's action ``asked``."""
        action = np.asarray(asked, dtype=np.float64).copy()
        xc = self.narrow_mid + self.narrow_half * action[:4]
        xc[list(FRONT)] += self.shift
        action[:4] = (xc - self.wide_mid) / self.wide_half
        return np.clip(action, -1.0, 1.0).astype(np.float32)


def _torques(args: argparse.Namespace) -> int:
    use = torque_use(args.folders, args.limit, args.agent_period)
    print(f"{use['episodes']} episodes; share of samples at the {args.limit:g} N.m limit:")
    print("  " + "  ".join(f"{k} {v:.2f}" for k, v in use["joints"].items())
          + f"  all {np.mean(list(use['joints'].values())):.2f}")
    print("by time since the last decision (tenths of the agent period):")
    print(f"{'tenth':>5} {'at limit':>8} {'|wx|':>6} {'|wy|':>6} {'|wz|':>6}  (rad/s)")
    for b, row in enumerate(use["by_tenth"]):
        print(f"{b:>5} {row['at_limit']:>8.3f} " + " ".join(f"{r:>6.3f}" for r in row["rates"]))
    return 0


def _actions(args: argparse.Namespace) -> int:
    _, env_fn = scenario_env(args.scenario, args.time_limit, args.start_jitter)
    policy, _ = check_policy_fits(str(args.policy), env_fn.config)
    taken: list[np.ndarray] = []
    shifted = None
    if args.front_shift:
        narrow = env_fn.config.xc_range
        extra = abs(args.front_shift) if args.wide_by is None else args.wide_by
        if extra < abs(args.front_shift):
            raise ConfigurationError(f"--wide-by {extra} m is less than the shift "
                                     f"{args.front_shift} m")
        wide = (narrow[0] - extra, narrow[1] + extra)
        env_fn = replace(env_fn, config=replace(env_fn.config, xc_range=wide))
        shifted = FrontShifted(policy, args.front_shift, narrow, wide)

    def recording(obs: np.ndarray) -> np.ndarray:
        asked = policy(obs)
        taken.append(asked)
        return asked if shifted is None else shifted.moved(asked)
    env = env_fn()
    try:
        report = evaluate(env, recording, range(args.seed, args.seed + args.episodes))
    finally:
        env.close()
    a = np.array(taken)
    print(f"{len(a)} actions over {args.episodes} episodes (-1 .. 1, as the policy asks them)")
    for stat, values in (("mean", a.mean(0)), ("spread", a.std(0)), ("min", a.min(0)),
                         ("max", a.max(0))):
        print(f"{stat:>6} " + " ".join(f"{n}:{v:+.2f}" for n, v in zip(ACTION_NAMES, values,
                                                                       strict=True)))
    wins = sum(e["success"] for e in report["episode"])
    low, high = report["success_interval"]
    reasons: dict[str, int] = {}
    for e in report["episode"]:
        reasons[e["reason"]] = reasons.get(e["reason"], 0) + 1
    print(f"reached the end in {wins} / {report['episodes']} (95 % interval {low:.2f}-{high:.2f}); "
          + ", ".join(f"{n} {k}" for k, n in sorted(reasons.items(), key=lambda kv: -kv[1])))
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="what", required=True)
    torques = sub.add_parser("torques", help="torque-limit share of recorded episodes")
    torques.add_argument("folders", nargs="+", type=Path, help="evaluation folders")
    torques.add_argument("--limit", type=float, default=50.0, help="N.m (default 50)")
    torques.add_argument("--agent-period", type=float, default=1.0, help="s (default 1)")
    actions = sub.add_parser("actions", help="a policy's actions over seeded episodes")
    actions.add_argument("policy", type=Path)
    actions.add_argument("scenario", type=Path)
    actions.add_argument("--episodes", type=int, default=6)
    actions.add_argument("--seed", type=int, default=200)
    actions.add_argument("--time-limit", type=float, default=None, help="s (default: the task's)")
    actions.add_argument("--start-jitter", type=float, default=0.21, help="s (default 0.21)")
    actions.add_argument("--front-shift", type=float, default=0.0, metavar="M",
                         help="move the front toes' xc M metres forward (default 0)")
    actions.add_argument("--wide-by", type=float, default=None, metavar="M",
                         help="with --front-shift: widen the env's xc range by M on each "
                              "side (default: the shift); the centres are the same, only "
                              "their float32 rounding differs")
    args = parser.parse_args(argv)
    try:
        if args.what == "torques":
            if not (args.limit > 0 and args.agent_period > 0):
                raise ConfigurationError("--limit and --agent-period must be > 0")
            return _torques(args)
        if args.episodes < 1:
            raise ConfigurationError(f"--episodes must be >= 1, got {args.episodes}")
        return _actions(args)
    except (CliError, ConfigurationError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
