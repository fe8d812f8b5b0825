"""Where a trot's thrust goes: per agent period and leg, load, torque limits and toe slip.

One seeded episode of POLICY on SCENARIO (the start ``laelaps evaluate --seed`` gives it),
stepped one agent period at a time. For every period it prints the body's x (m) and
pitch (rad), and for every leg: the share of samples the toe touches the ground (normal
force above 1 N), its mean normal force while it does (N), the shares of samples at which
the hip and the knee deliver their torque limit, and how far the toe's centre moves along
world x while in contact (mm; negative: sliding back down a climb). The toe slip needs
the plant's ``toe_positions()`` (``MinimalPlant``); other plants print ``-`` there.
A last line gives the same figures over the whole episode.

Run: .venv/bin/python examples/leg_loads.py policies/ramp_up_10_reference.pt \\
         scenarios/ramp_up_15_minimal_reference.toml --seed 2 --periods 25
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np

from cosim.errors import ConfigurationError
from cosim.scenario import parse_setting
from laelaps.cli import CliError
from laelaps.training import check_policy_fits, scenario_env
from plant.laelaps import LaelapsParameters

LEGS = ("RH", "RF", "LF", "LH")
TOUCH = 1.0            # N: normal force above which a toe counts as in contact


def new_tally() -> dict[str, np.ndarray]:
    """Per-leg sums over samples: samples, contact samples, normal force, limits, slip."""
    return {k: np.zeros(len(LEGS)) for k in ("n", "contact", "force", "hip", "knee", "slip")}


def sample(tally: dict[str, np.ndarray], master: Any, plant: str, limit: np.ndarray,
           moved: np.ndarray) -> None:
    """Add one 1 ms sample of every leg to ``tally``; ``moved``: toe x change, m (or NaN)."""
    for i, leg in enumerate(LEGS):
        force = master.get(f"{plant}.{leg}.toe.contact_force")
        tally["n"][i] += 1
        if force > TOUCH:
            tally["contact"][i] += 1
            tally["force"][i] += force
            tally["slip"][i] += moved[i]
        tally["hip"][i] += abs(master.get(f"{plant}.{leg}.hip.torque_applied")) >= limit[0]
        tally["knee"][i] += abs(master.get(f"{plant}.{leg}.knee.torque_applied")) >= limit[1]


def row(tally: dict[str, np.ndarray]) -> str:
    """One line of per-leg figures from a tally."""
    parts = []
    for i, leg in enumerate(LEGS):
        n, c = tally["n"][i], tally["contact"][i]
        force = tally["force"][i] / c if c else 0.0
        slip = "     -" if np.isnan(tally["slip"][i]) else f"{1000 * tally['slip'][i]:+6.0f}"
        parts.append(f"{leg} {c / n:4.2f} {force:4.0f} {tally['hip'][i] / n:4.2f} "
                     f"{tally['knee'][i] / n:4.2f} {slip}")
    return " | ".join(parts)


def toe_x(component: Any) -> np.ndarray:
    """World x of the toe centres (m), or NaN where the plant cannot tell."""
    if not hasattr(component, "toe_positions"):
        return np.full(len(LEGS), np.nan)
    toes = component.toe_positions()
    return np.array([toes[leg][0] for leg in LEGS])


def leg_loads(policy_path: Path, scenario: Path, seed: int, periods: int,
              settings: dict[str, Any]) -> dict[str, np.ndarray]:
    """Print the table for one episode; return the whole episode's tally (per-leg sums:
    samples ``n``, ``contact`` samples, normal ``force`` (N) over them, samples at the
    ``hip`` and ``knee`` limits, toe ``slip`` (m))."""
    _, factory = scenario_env(scenario, None, None, settings)
    env = factory()
    try:
        policy, label = check_policy_fits(str(policy_path), env.config)
        obs, _ = env.reset(seed=seed)
        master, plant = env.master, env.config.plant
        component = master.components[plant]
        a = getattr(component, "params", LaelapsParameters()).actuator
        limit = np.array([a.hip_torque_limit, a.knee_torque_limit]) - 1e-9
        steps = round(env.config.agent_period / master.step_size)
        total = new_tally()
        print(f"{label} on {scenario.name}, seed {seed}; per leg: contact share, mean normal "
              "force N, hip and knee at the limit (shares), toe x moved in contact mm")
        for k in range(periods):
            tally = new_tally()
            x0 = master.get(f"{plant}.body.x")
            before = toe_x(component)
            env.apply_action(policy(obs))
            for _ in range(steps):
                master.step()
                after = toe_x(component)
                sample(tally, master, plant, limit, after - before)
                before = after
            for key in total:
                total[key] += tally[key]
            x = master.get(f"{plant}.body.x")
            print(f"{k + 1:3d} x {x:6.3f} ({x - x0:+.3f}) pitch "
                  f"{master.get(f'{plant}.body.pitch'):+.3f} | {row(tally)}")
            obs = env.observe()
            if abs(master.get(f"{plant}.body.roll")) > env.config.max_roll or \
                    abs(master.get(f"{plant}.body.yaw")) > env.config.max_yaw:
                print("  (the attitude left the task's limits: stopped)")
                break
        print(f"all   {row(total)}")
    finally:
        env.close()
    return total


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("policy", type=Path, help="trained actor (.pt) or 'baseline'")
    parser.add_argument("scenario", type=Path, help="scenario file of the task")
    parser.add_argument("--seed", type=int, default=0, help="episode seed (default 0)")
    parser.add_argument("--periods", type=int, default=20, help="agent periods (default 20)")
    parser.add_argument("--set", dest="settings", action="append", default=[],
                        metavar="COMPONENT.NAME=VALUE", help="as laelaps evaluate --set")
    args = parser.parse_args(argv)
    try:
        if args.periods < 1:
            raise ConfigurationError(f"--periods must be >= 1, got {args.periods}")
        settings = dict(parse_setting(s) for s in args.settings)
        leg_loads(args.policy, args.scenario, args.seed, args.periods, settings)
        return 0
    except (CliError, ConfigurationError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
