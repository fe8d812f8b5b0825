"""How does a policy fare as one option or parameter of a component changes? One run each.

For each value the script runs ``laelaps evaluate`` with ``--set <component>.<param>=value``
(an option when the component's class takes that keyword, else a parameter variable;
the scenario file is not copied) and prints a table: episodes that reached the end,
those of them with |drift| <= 0.05 m, how the others ended, and the largest |torque|.
The result folders go under ``--out``; each ``evaluation.json`` lists the value under
``settings``.

Run: .venv/bin/python examples/gain_sweep.py POLICY SCENARIO --param pid.d --values 10 20 30
     [--component controller] [--episodes N|all] [--seed 0] [--time-limit S] [--workers N]
     [--start-jitter S] [--out runs/gain-sweep]
"""

from __future__ import annotations

import argparse
import math
import sys
from collections import Counter
from pathlib import Path
from typing import Any

from cosim import ConfigurationError
from laelaps.cli import CliError, episodes_arg
from laelaps.selection import score
from laelaps.training import run_evaluation

DRIFT_OK = 0.05  # m, the end-drift target


def row(value: float, report: dict[str, Any]) -> str:
    """One markdown table row of an evaluation report."""
    eps = report["episode"]
    counts = score(report, DRIFT_OK)   # the counts `laelaps select` ranks by
    ends, ok = counts["successes"], counts["on_target"]
    others = Counter(e["reason"] for e in eps if not e["success"])
    how = ", ".join(f"{n} {r}" for r, n in others.most_common()) or "-"
    torque = max(e["max_torque"] for e in eps)
    return (f"| {value:g} | {ends} / {len(eps)} = {ends / len(eps):.3f} | {ok} | "
            f"{how} | {torque:.1f} |")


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
    parser.add_argument("--episodes", type=episodes_arg, default=10,
                        help="episodes per value, or 'all' (default 10)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the first episode")
    parser.add_argument("--time-limit", type=float, default=None,
                        help="episode time limit, s (default: the scenario's)")
    parser.add_argument("--start-jitter", type=float, default=0.21,
                        help="random start, 0..S s of neutral trotting (default 0.21)")
    parser.add_argument("--workers", type=int, default=1, help="processes (default 1)")
    parser.add_argument("--out", type=Path, default=Path("runs/gain-sweep"),
                        help="folder of the results (default runs/gain-sweep)")
    args = parser.parse_args(argv)
    if not all(math.isfinite(v) for v in args.values):
        parser.error(f"--values must be finite numbers, got {args.values}")
    try:
        rows = []
        for value in args.values:
            _, report = run_evaluation(args.policy, args.scenario, args.episodes, args.seed,
                                       args.time_limit, args.start_jitter, args.out,
                                       args.workers,
                                       settings={f"{args.component}.{args.param}": value})
            rows.append(row(value, report))
    except (ValueError, ConfigurationError, CliError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"{args.policy} on {args.scenario}, {args.component}.{args.param}:")
    print(f"| {args.param} | reached the end | of those, drift <= {DRIFT_OK} m | other ends |"
          " max torque, N.m |")
    print("|---|---|---|---|---|")
    print("\n".join(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
