"""Do runs killed and resumed learn as well as runs left alone? Paired over training seeds.

For each training seed ``s`` this runs :mod:`benchmarks.kill_resume` (``R`` SIGKILLs at
seeded random moments, a resume after each, and the same command once without kills) on
the scenario's recipe (its DDPG settings, ``--seed s``, no actor choice), then evaluates
both runs' final actors (``actor_latest.pt``, the actor at step ``S``) on the same
held-out episodes of the training plant. A resume starts a fresh episode where the
uninterrupted run was mid-episode, so the two runs part at the first resume and after
it are two draws of the same learning process; the question is whether the kills move
the result. Per seed, the difference killed minus unkilled of the held-out mean reward
and success rate; over seeds, the mean difference with its 95 % bootstrap interval
(``scipy.stats.bootstrap``) and the Wilcoxon signed-rank test's p-value
(``scipy.stats.wilcoxon``). An interval that holds 0 says the kills' effect is not
distinguishable from the spread between two unkilled runs.

Run::

    .venv/bin/python benchmarks/kill_resume_stats.py --seeds 1,2,3,4,5 --steps 1500 \\
        --eval-interval 100 --kills 10 --episodes 10

Prints a table per seed and the paired statistics; exits with status 1 when a
kill/resume check of :mod:`benchmarks.kill_resume` fails.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks import kill_resume  # noqa: E402


def held_out(scenario: Path, policies: list[Path], seeds: list[int], workers: int
             ) -> list[dict]:
    """Each policy's held-out report on the training plant (``evaluate_policies``)."""
    from agent.evaluation import evaluate_policies
    from laelaps.options import preset_overlay
    from laelaps.tasks import scenario_env

    _, env_fn = scenario_env(scenario, None, None, {}, (preset_overlay("plant", "minimal"),))
    return evaluate_policies(env_fn, [str(p) for p in policies], seeds, workers=workers)


def paired(diffs: np.ndarray) -> tuple[float, float, float, float]:
    """Mean of the paired differences, its 95 % bootstrap interval, Wilcoxon's p."""
    from scipy import stats

    mean = float(np.mean(diffs))
    if len(diffs) < 2 or np.all(diffs == diffs[0]):
        return mean, mean, mean, 1.0
    boot = stats.bootstrap((diffs,), np.mean, confidence_level=0.95, n_resamples=10_000,
                           random_state=np.random.default_rng(0), method="percentile")
    nonzero = diffs[diffs != 0]
    p = float(stats.wilcoxon(nonzero).pvalue) if len(nonzero) else 1.0
    return mean, float(boot.confidence_interval.low), float(boot.confidence_interval.high), p


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", default="scenarios/ramp_up_10.toml")
    parser.add_argument("--seeds", default="1,2,3,4,5", help="training seeds")
    parser.add_argument("--steps", type=int, default=1500, help="agent steps per run")
    parser.add_argument("--eval-interval", type=int, default=100,
                        help="agent steps between checkpoints (the most a kill can lose)")
    parser.add_argument("--kills", type=int, default=10, help="SIGKILLs per killed run")
    parser.add_argument("--time-limit", type=float, default=60.0,
                        help="episode time limit of training, s (default 60, the task's)")
    parser.add_argument("--episodes", type=int, default=10,
                        help="held-out episodes per final actor")
    parser.add_argument("--first-episode", type=int, default=1000,
                        help="seed of the first held-out episode")
    parser.add_argument("--workers", type=int, default=1, help="evaluation processes")
    parser.add_argument("--out", default=None, help="folder of the runs (default: temp)")
    args = parser.parse_args(argv)
    seeds = [int(s) for s in args.seeds.split(",")]
    out = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="kill-stats-"))
    episodes = list(range(args.first_episode, args.first_episode + args.episodes))
    scenario = ROOT / args.scenario
    t0 = time.monotonic()
    rows, failed = [], 0
    for seed in seeds:
        run = out / f"seed-{seed}"
        log = io.StringIO()
        with contextlib.redirect_stdout(log):
            code = kill_resume.main([
                "--scenario", args.scenario, "--steps", str(args.steps),
                "--eval-interval", str(args.eval_interval), "--kills", str(args.kills),
                "--time-limit", str(args.time_limit), "--seed", str(seed),
                "--extra", f"--seed {seed} --select-episodes 0", "--out", str(run)])
        (out / f"seed-{seed}-kill-resume.txt").write_text(log.getvalue())
        failed += code != 0
        last = [ln for ln in log.getvalue().splitlines() if ln.startswith("final:")]
        reference = run.parent / (run.name + "-reference")
        killed, unkilled = held_out(scenario, [run / "actor_latest.pt",
                                               reference / "actor_latest.pt"],
                                    episodes, args.workers)
        rows.append((seed, killed, unkilled, code, last[0] if last else ""))
        print(f"seed {seed}: checks {'passed' if code == 0 else 'FAILED'}; held-out mean "
              f"reward killed {killed['mean_reward']:.3f}, unkilled "
              f"{unkilled['mean_reward']:.3f} ({time.monotonic() - t0:.0f} s)",
              file=sys.stderr, flush=True)
    print(f"{args.scenario}: {args.steps} agent steps per run, checkpoints every "
          f"{args.eval_interval}, {args.kills} kills; final actors on {args.episodes} "
          f"held-out episodes (seeds {episodes[0]}-{episodes[-1]}, minimal plant)\n")
    print("| training seed | kill checks | killed: mean reward | unkilled: mean reward | "
          "killed: ends | unkilled: ends |")
    print("|---:|---|---:|---:|---:|---:|")
    for seed, killed, unkilled, code, _ in rows:
        print(f"| {seed} | {'pass' if code == 0 else 'FAIL'} | {killed['mean_reward']:.3f} | "
              f"{unkilled['mean_reward']:.3f} | {killed['successes']}/{killed['episodes']} | "
              f"{unkilled['successes']}/{unkilled['episodes']} |")
    print()
    for name, key in (("mean reward", "mean_reward"), ("success rate", "success_rate")):
        diffs = np.array([k[key] - u[key] for _, k, u, _, _ in rows], dtype=float)
        mean, low, high, p = paired(diffs)
        verdict = "holds 0" if low <= 0.0 <= high else "excludes 0"
        print(f"killed - unkilled, {name}: mean {mean:+.3f}, 95 % bootstrap interval "
              f"{low:+.3f} to {high:+.3f} ({verdict}); Wilcoxon signed-rank p = {p:.2f} "
              f"({len(diffs)} seeds)")
    print(f"\nwhole benchmark {time.monotonic() - t0:.0f} s; kill/resume checks failed for "
          f"{failed} of {len(seeds)} seeds")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
