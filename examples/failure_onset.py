"""How suddenly do evaluation episodes fail? The attitude one agent period before each fall.

For every episode of ``laelaps evaluate`` folders that ended on a limit (roll, pitch,
yaw, lateral drift) or a plant failure, print the largest |roll| and |yaw| (rad) over
the agent period before the last one (an episode ends on an agent step, so the last
decision was taken one period before the end, after that window), and at the end. A
fall whose attitude was well inside the limits over that window came on faster than
the learned layer acts: the agent saw no sign of it when it last chose.

Run: .venv/bin/python examples/failure_onset.py runs/evaluate-... [more folders]
     [--period 1.0] [--plant plant]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from agent.env import EnvConfig

#: Half the task's default limits (rad): the attitude counted as calm.
CALM_ROLL, CALM_YAW = EnvConfig().max_roll / 2, EnvConfig().max_yaw / 2


def onset(record: Path, period: float, plant: str) -> dict[str, float]:
    """Max |roll|, |yaw| (rad) over the period before a recorded episode's last, and at its end."""
    data = np.load(record)
    t = data["time"]
    roll, yaw = np.abs(data[f"{plant}.body.roll"]), np.abs(data[f"{plant}.body.yaw"])
    before = (t >= t[-1] - 2 * period) & (t <= t[-1] - period)
    if not before.any():  # ended within its first period: the start is all it saw
        before = t <= t[0]
    return {"end_time": float(t[-1]), "roll_before": float(roll[before].max()),
            "yaw_before": float(yaw[before].max()), "roll_end": float(roll[-1]),
            "yaw_end": float(yaw[-1])}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folders", nargs="+", type=Path, help="laelaps evaluate result folders")
    parser.add_argument("--period", type=float, default=1.0, help="agent period, s (default 1)")
    parser.add_argument("--plant", default="plant", help="plant component name (default plant)")
    args = parser.parse_args(argv)
    rows = []
    for folder in args.folders:
        try:
            report = json.loads((folder / "evaluation.json").read_text())
        except (OSError, ValueError) as exc:
            print(f"error: {folder} holds no readable evaluation.json ({exc})", file=sys.stderr)
            return 2
        for ep in report["episode"]:
            if ep["success"] or ep["reason"] in ("time limit", None):
                continue
            record = folder / f"episode-{ep['seed']}.npz"
            if not record.is_file():
                print(f"error: {record} is missing (the episode's signals)", file=sys.stderr)
                return 2
            rows.append({"folder": folder.name, "seed": ep["seed"], "reason": ep["reason"],
                         "distance": ep["distance"] or 0.0,
                         **onset(record, args.period, args.plant)})
    print(f"{'seed':>5} {'ended by':>14} {'at s':>6} {'dist m':>6} "
          f"{'|roll| before':>13} {'|yaw| before':>12} {'|roll| end':>10} {'|yaw| end':>9}")
    for r in rows:
        print(f"{r['seed']:>5} {r['reason']:>14} {r['end_time']:>6.2f} {r['distance']:>6.2f} "
              f"{r['roll_before']:>13.3f} {r['yaw_before']:>12.3f} {r['roll_end']:>10.3f} "
              f"{r['yaw_end']:>9.3f}")
    if rows:
        calm = sum(r["roll_before"] < CALM_ROLL and r["yaw_before"] < CALM_YAW for r in rows)
        print(f"{len(rows)} failed episodes; in {calm} of them |roll| < {CALM_ROLL:g} and "
              f"|yaw| < {CALM_YAW:g} rad over the period before the last (half the limits)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
