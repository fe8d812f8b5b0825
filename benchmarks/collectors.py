"""Training throughput with one and with several experience collectors, side by side.

Each configuration is one ``python -m laelaps train SCENARIO`` run of the file's recipe
(its plant, task and DDPG settings) for ``--steps`` agent steps from scratch, with no
actor choice and evaluations (serial, in the training process) every
``--eval-interval`` steps, by default only one at the end, so that the figure is
collection plus learning: steps per second of training wall time (``progress.csv``'s
``wall_s`` when the last actor was taken, before its evaluation). With a shorter interval
the table also gives the agent steps and training minutes to the first evaluation reward
of ``--threshold`` (3.0, the paper's), the wall time then including the evaluations
before it. The configurations run one after another in one invocation, on the same seed,
so their ratios compare like with like; every run is a fresh process (its start-up, a
few seconds, is not in ``wall_s``).

Run: .venv/bin/python benchmarks/collectors.py [SCENARIO] [--steps 600]
     [--collectors 1,2,3] [--ray] [--eval-interval 500 --threshold 3.0]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_SCENARIO = ROOT / "scenarios" / "ramp_up_10.toml"
sys.path.insert(0, str(ROOT))


def run_one(scenario: Path, steps: int, collectors: int, ray: bool, folder: Path,
            seed: int, eval_interval: int, threshold: float) -> dict[str, float | None]:
    """One training run; its steps, training wall time and first crossing of
    ``threshold`` (agent steps, wall s; None when not reached) from ``progress.csv``."""
    from laelaps.aggregate import crossing, read_evaluation_curve

    out = folder / f"c{collectors}{'-ray' if ray else ''}"
    cmd = [sys.executable, "-m", "laelaps", "train", str(scenario), "--steps", str(steps),
           "--eval-interval", str(eval_interval), "--select-episodes", "0", "--serial",
           "--seed", str(seed), "--collectors", str(collectors), "--out", str(out)]
    if ray:
        cmd.append("--ray")
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    if done.returncode != 0:
        tail = (done.stderr.strip().splitlines() or ["(no message)"])[-1]
        raise SystemExit(f"{' '.join(cmd[2:])}: exit {done.returncode}: {tail}")
    curve = read_evaluation_curve(out / "progress.csv")
    step, wall = crossing(curve["step"], curve["eval_reward"], threshold, curve["wall_s"])
    return {"steps": int(curve["step"][-1]), "wall_s": float(curve["wall_s"][-1]),
            "to_step": step, "to_wall_s": wall}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", nargs="?", type=Path, default=DEFAULT_SCENARIO)
    parser.add_argument("--steps", type=int, default=600)
    parser.add_argument("--collectors", default="1,2,3",
                        help="comma-separated collector counts (default 1,2,3)")
    parser.add_argument("--ray", action="store_true",
                        help="also run each count >= 2 on Ray actors")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--eval-interval", type=int, default=None,
                        help="agent steps between evaluations (default: --steps, one)")
    parser.add_argument("--threshold", type=float, default=3.0,
                        help="evaluation reward whose first crossing is timed (3.0)")
    args = parser.parse_args(argv)
    counts = [int(c) for c in args.collectors.split(",")]
    configs = [(n, False) for n in counts] + [(n, True) for n in counts if args.ray and n > 1]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for n, ray in configs:
            got = run_one(args.scenario, args.steps, n, ray, Path(tmp), args.seed,
                          args.eval_interval or args.steps, args.threshold)
            rows.append((n, "ray" if ray else ("here" if n == 1 else "processes"), got))
            print(f"  {n} collector(s), {rows[-1][1]}: {got['steps']} steps in "
                  f"{got['wall_s']:.1f} s", file=sys.stderr)
    base = next((g["steps"] / g["wall_s"] for n, _, g in rows if n == 1), None)
    interval = args.eval_interval or args.steps
    print(f"\n{args.scenario.name}: {args.steps} agent steps of its recipe from seed "
          f"{args.seed}, serial evaluations every {interval} steps\n")
    print(f"| collectors | where | agent steps | training wall s | steps/s | vs one | "
          f"steps to {args.threshold:g} | min to {args.threshold:g} |")
    print("|---|---|---|---|---|---|---|---|")
    for n, where, got in rows:
        rate = got["steps"] / got["wall_s"]
        ratio = f"{rate / base:.2f}" if base else "-"
        to_step = "never" if got["to_step"] is None else f"{got['to_step']:.0f}"
        to_min = "-" if got["to_wall_s"] is None else f"{got['to_wall_s'] / 60:.1f}"
        print(f"| {n} | {where} | {got['steps']} | {got['wall_s']:.1f} | {rate:.2f} | "
              f"{ratio} | {to_step} | {to_min} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
