"""How often a run's training episodes scored well, per window of agent steps.

A run's own evaluations are two deterministic episodes every 500 steps: too few to see a
trend. Its training episodes (with exploration noise) are many, so the share of them
that reached a score, per window of agent steps, shows whether a run is still improving
and lets runs be compared. For each run folder (or its ``progress.csv``), print for each
window of ``--window`` agent steps the episodes that ended in it, the share that scored
at least ``--score`` (2.9, about the ramp's end, penalty included) and their mean return.

Run: .venv/bin/python examples/training_shares.py RUN [RUN ...] [--window 1000] [--score 2.9]
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
from pathlib import Path


def episode_returns(path: Path) -> list[tuple[int, float]]:
    """(agent step at the episode's end, return) of every training episode in the log."""
    file = path / "progress.csv" if path.is_dir() else path
    try:
        with file.open(newline="") as handle:
            rows = list(csv.DictReader(handle))
    except OSError as exc:
        raise SystemExit(f"training_shares: cannot read {file}: {exc}") from None
    if not rows or not {"step", "episode_reward"} <= set(rows[0]):
        raise SystemExit(f"training_shares: {file} is not a training log (no step and "
                         f"episode_reward columns)")
    out = []
    for row in rows:
        if row["episode_reward"]:
            value = float(row["episode_reward"])
            if math.isfinite(value):
                out.append((int(row["step"]), value))
    return out


def shares(returns: list[tuple[int, float]], window: int,
           score: float) -> list[tuple[int, int, float, float]]:
    """Per window [k, k + window): (k, episodes, share >= score, mean return)."""
    groups: dict[int, list[float]] = {}
    for step, value in returns:
        groups.setdefault(step // window * window, []).append(value)
    return [(k, len(v), sum(x >= score for x in v) / len(v), sum(v) / len(v))
            for k, v in sorted(groups.items())]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path, metavar="RUN",
                        help="run folder or its progress.csv")
    parser.add_argument("--window", type=int, default=1000, help="agent steps per window")
    parser.add_argument("--score", type=float, default=2.9, help="episode return counted")
    args = parser.parse_args(argv)
    if args.window < 1:
        raise SystemExit(f"training_shares: --window must be >= 1 agent step, got {args.window}")
    for run in args.runs:
        print(f"{run}: training episodes scoring >= {args.score:g}, per {args.window} steps")
        print("  from step | episodes | share | mean return")
        for k, n, share, mean in shares(episode_returns(run), args.window, args.score):
            print(f"  {k:9d} | {n:8d} | {share:5.2f} | {mean:6.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
