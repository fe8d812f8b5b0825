"""How does a policy fare as one option or parameter of a component changes? One table.

For each value, one ``laelaps evaluate`` of the policy on the scenario with
``--set <component>.<param>=<value>`` (an option when the component's class takes that
keyword, else a parameter variable; the scenario file itself is not changed), then one
table row: the episodes that reached the end, those of them that ended within
|drift| <= 0.05 m of the centre line, how the others ended, and the largest |torque|.
Each evaluation's folder goes under ``--out``; its ``evaluation.json`` lists the value
under ``settings``.

Run: .venv/bin/python examples/sweep_parameter.py POLICY SCENARIO --param pid.d --values 10 20
     [--component controller] [--plant NAME|FILE] [--controller NAME|FILE]
     [--episodes 10|all] [--seed 0] [--time-limit S] [--start-jitter 0.21] [--workers 1]
     [--out runs/sweep]
e.g. .venv/bin/python examples/sweep_parameter.py policies/ramp_down_10.pt \\
         scenarios/ramp_down_10.toml --plant minimal --param pid.d --values 10 20
POLICY is a trained actor (.pt) or ``baseline`` (fixed ellipse centres); ``--plant`` and
``--controller`` swap in a preset as ``laelaps evaluate`` does.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections import Counter
from pathlib import Path
from typing import Any

from cosim import ConfigurationError
from laelaps.evaluating import run_evaluation
from laelaps.options import CliError, add_preset_options, episodes_arg, overlays_of
from laelaps.selection import score

DRIFT_OK = 0.05  # m, largest |lateral offset| at the end that counts as on target


def row(value: float, report: dict[str, Any]) -> str:
    """One markdown table row of an evaluation report (a ``laelaps evaluate`` result).

    Parameters
    ----------
    value : float
        The swept value, in the parameter's unit.
    report : dict
        The evaluation report: ``report["episode"]`` lists each episode's outcome.
    """
    episodes = report["episode"]
    counts = score(report, DRIFT_OK)  # the counts `laelaps select` ranks by
    ends, on_target = counts["successes"], counts["on_target"]
    others = Counter(e["reason"] for e in episodes if not e["success"])
    how = ", ".join(f"{n} {reason}" for reason, n in others.most_common()) or "-"
    torque = max(e["max_torque"] for e in episodes)
    return (f"| {value:g} | {ends} / {len(episodes)} = {ends / len(episodes):.3f} | "
            f"{on_target} | {how} | {torque:.1f} |")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("policy", help="trained actor (.pt), or 'baseline'")
    parser.add_argument("scenario", type=Path, help="scenario file of the task (TOML)")
    parser.add_argument("--param", required=True,
                        help="option or parameter variable, e.g. pid.d or internal_step")
    parser.add_argument("--values", type=float, nargs="+", required=True,
                        help="values to evaluate, in the parameter's unit")
    parser.add_argument("--component", default="controller",
                        help="component that holds it (default controller)")
    add_preset_options(parser)
    parser.add_argument("--episodes", type=episodes_arg, default=10,
                        help="episodes per value, or 'all' (default 10)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the first episode")
    parser.add_argument("--time-limit", type=float, default=None,
                        help="episode time limit, s (default: the scenario's)")
    parser.add_argument("--start-jitter", type=float, default=0.21,
                        help="random start, 0..S s of neutral trotting (default 0.21)")
    parser.add_argument("--workers", type=int, default=1, help="processes (default 1)")
    parser.add_argument("--out", type=Path, default=Path("runs/sweep"),
                        help="folder of the evaluations (default runs/sweep)")
    args = parser.parse_args(argv)
    if not all(math.isfinite(v) for v in args.values):
        parser.error(f"--values must be finite numbers, got {args.values}")
    name = f"{args.component}.{args.param}"
    rows = []
    try:
        overlays = overlays_of(args)
        for value in args.values:
            _, report = run_evaluation(args.policy, args.scenario, args.episodes, args.seed,
                                       args.time_limit, args.start_jitter, args.out,
                                       args.workers, settings={name: value},
                                       overlays=overlays)
            rows.append(row(value, report))
    except (ValueError, ConfigurationError, CliError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"{args.policy} on {args.scenario}, {name}:")
    print(f"| {args.param} | reached the end | of those, drift <= {DRIFT_OK} m | other ends |"
          " max torque, N.m |")
    print("|---|---|---|---|---|")
    print("\n".join(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
