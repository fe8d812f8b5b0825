"""How fast the robot travels along the slope, by distance, in an evaluation's episodes.

Does the robot speed up on the way down, and are the episodes that fail the faster ones?
For an evaluation folder (``laelaps evaluate``: ``evaluation.json`` and the episodes'
``episode-<seed>.npz``), cut each episode into windows of ``--window`` s of simulated
time and take the speed along x over each (|x| travelled / window, m/s). Print the mean
and spread of those speeds by the distance at the window's start, in bins of ``--bin`` m,
for the episodes that reached the end and those that did not, and the mean speed over
the last window before each failure.

Run: .venv/bin/python examples/speed_by_distance.py EVAL_DIR [--window 1.0] [--bin 0.4]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np


def window_speeds(time: np.ndarray, x: np.ndarray, window: float) -> list[tuple[float, float]]:
    """(|x| at the window's start, m; mean speed over it, m/s) for each whole window."""
    step = float(time[1] - time[0])
    n = max(1, int(round(window / step)))
    dist = np.abs(x)
    return [(float(dist[i]), float((dist[i + n] - dist[i]) / (time[i + n] - time[i])))
            for i in range(0, len(time) - n, n)]


def last_speed(time: np.ndarray, x: np.ndarray, window: float) -> float:
    """Mean speed (m/s) over the last ``window`` s of an episode (or all of it, if shorter)."""
    dist = np.abs(x)
    i0 = int(np.searchsorted(time, time[-1] - window))
    span = float(time[-1] - time[i0])
    return float((dist[-1] - dist[i0]) / span) if span > 0 else 0.0


def load(folder: Path, window: float) -> dict[str, list]:
    """Window speeds of the successes and the failures, and each failure's last speed."""
    try:
        report = json.loads((folder / "evaluation.json").read_text())
    except (OSError, ValueError) as exc:
        raise SystemExit(f"speed_by_distance: cannot read {folder / 'evaluation.json'}: "
                         f"{exc}") from None
    out: dict[str, list] = {"success": [], "failed": [], "last": []}
    for episode in report.get("episode", []):
        file = folder / f"episode-{episode['seed']}.npz"
        try:
            data = np.load(file)
            time, x = data["time"], data["plant.body.x"]
        except (OSError, KeyError, ValueError) as exc:
            raise SystemExit(f"speed_by_distance: {file}: no time and plant.body.x "
                             f"signals ({exc})") from None
        if len(time) < 2:
            continue
        speeds = window_speeds(time, x, window)
        if episode["success"]:
            out["success"].extend(speeds)
        else:
            out["failed"].extend(speeds)
            out["last"].append(last_speed(time, x, window))
    if not out["success"] and not out["failed"]:
        raise SystemExit(f"speed_by_distance: {folder} holds no episodes")
    return out


def by_bin(speeds: list[tuple[float, float]],
           width: float) -> list[tuple[float, int, float, float]]:
    """(bin start, m; windows; mean speed; standard deviation) for each occupied bin."""
    if not speeds:
        return []
    a = np.asarray(speeds)
    keys = np.floor(a[:, 0] / width + 1e-9).astype(int)
    return [(k * width, int((keys == k).sum()), float(a[keys == k, 1].mean()),
             float(a[keys == k, 1].std())) for k in sorted(set(keys.tolist()))]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", type=Path, metavar="EVAL_DIR")
    parser.add_argument("--window", type=float, default=1.0, help="window, s (default 1)")
    parser.add_argument("--bin", type=float, default=0.4, help="distance bin, m (default 0.4)")
    args = parser.parse_args(argv)
    if not (args.window > 0 and args.bin > 0):
        raise SystemExit("speed_by_distance: --window and --bin must be > 0")
    data = load(args.folder, args.window)
    for key, label in (("success", "reached the end"), ("failed", "did not")):
        print(f"episodes that {label}: speed along x over {args.window:g} s windows")
        for start, n, mean, sd in by_bin(data[key], args.bin):
            print(f"  {start:4.1f}-{start + args.bin:4.1f} m: {n:4d} windows, mean {mean:.3f} "
                  f"m/s, sd {sd:.3f}")
    if data["last"]:
        print(f"last {args.window:g} s before each of {len(data['last'])} failures: mean speed "
              f"{np.mean(data['last']):.3f} m/s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
