"""Kill a training run with SIGKILL at random moments and resume it each time.

Starts ``laelaps train SCENARIO --plant minimal --steps S --eval-interval K --serial
--time-limit T --out RUN``, kills it with SIGKILL at ``R`` seeded random moments,
resumes it after every kill with ``--resume --out RUN`` and lets the last resume run to
the end. Then checks that

* the checkpoint left by every kill loads (:func:`agent.checkpoint.load_checkpoint`),
  and so does the final one;
* the agent steps lost per kill (steps done before the kill less the step the resume
  starts from) are at most one evaluation interval ``K``;
* the final checkpoint's config has ``total_steps == S`` and its loop reached ``S``;
* ``progress.csv`` holds exactly one evaluation row per interval;
* two attempts resumed from the same checkpoint log the same rows (wall time aside);
* (unless ``--no-reference``) ``progress.csv`` (wall-time column aside) equals that of
  the same command run once without kills, bit for bit, up to the first resume from a
  checkpoint. After it the runs part: a ``LaelapsEnv`` cannot be pickled (its master
  refuses), so the checkpoint holds no env state and a resume starts a fresh, seeded
  episode (``agent.train``), where the uninterrupted run was mid-episode.

The moments are ``R`` target agent steps drawn uniformly in ``1 .. S - 1`` and sorted
(one past the resumed step where a target lies behind it), each followed by a uniform
delay of 0 to 1 s after the attempt's log shows that step, so kills also land inside
evaluations and checkpoint writes. The step reached at a kill is
the last training step in ``progress.csv`` (a row per finished episode, flushed), so it
is at most one episode (``T`` s / agent period) behind the true step.

Run::

    .venv/bin/python benchmarks/kill_resume.py --steps 120 --eval-interval 20 --kills 5

Exits with status 1 when a check fails.
"""

from __future__ import annotations

import argparse
import csv
import os
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
LAELAPS = [sys.executable, "-m", "laelaps"]
WALL_COLUMNS = ("steps_per_s", "wall_s")
"""Columns of ``progress.csv`` that depend on wall-clock time (left out of comparisons)."""


@dataclass
class Kill:
    """One kill and the resume after it.

    Parameters
    ----------
    index : int
        Kill number, from 1.
    target : int
        The drawn agent step after which the kill came.
    at_step : int
        Last training step logged before the kill.
    resumed_from : int
        Agent step of the checkpoint the resume starts from.
    wall_s : float
        Wall time of the killed attempt, s.
    """

    index: int
    target: int
    at_step: int
    resumed_from: int
    wall_s: float

    @property
    def lost(self) -> int:
        """Agent steps done before the kill that the resume repeats."""
        return max(0, self.at_step - self.resumed_from)


def last_logged_step(run: Path) -> int:
    """The step of the last row of ``run/progress.csv`` (0 when there is none).

    Parameters
    ----------
    run : Path
        The run folder.

    Returns
    -------
    int
        The agent step of the last row.
    """
    try:
        rows = read_rows(run)
    except (OSError, csv.Error):
        return 0
    steps = [int(float(r["step"])) for r in rows if r.get("step") not in (None, "")]
    return max(steps, default=0)


def read_rows(run: Path) -> list[dict[str, str]]:
    """The rows of ``run/progress.csv`` (none when it is missing)."""
    path = run / "progress.csv"
    if not path.is_file():
        return []
    return list(csv.DictReader(path.read_text().splitlines()))


def first_difference(a: Path, b: Path) -> tuple[int | None, bool]:
    """Where two finished runs' logs part, and whether their networks are equal.

    Parameters
    ----------
    a, b : Path
        Run folders.

    Returns
    -------
    tuple of (int or None, bool)
        The step of the first ``progress.csv`` row that differs (:data:`WALL_COLUMNS`, a
        wall time, aside; None when the logs are equal), and whether the checkpoints'
        actor, critic and their targets are equal bit for bit.
    """
    import torch

    from agent.checkpoint import CHECKPOINT_NAME, load_checkpoint

    pa, pb = (load_checkpoint(r / CHECKPOINT_NAME)["agent"] for r in (a, b))
    same_nets = all(pa[n].keys() == pb[n].keys()
                    and all(torch.equal(pa[n][k], pb[n][k]) for k in pa[n])
                    for n in ("actor", "critic", "actor_target", "critic_target"))

    def rows(run: Path) -> list[dict[str, str]]:
        return [{k: v for k, v in r.items() if k not in WALL_COLUMNS} for r in read_rows(run)]

    ra, rb = rows(a), rows(b)
    for x, y in zip(ra, rb, strict=False):
        if x != y:
            return int(float(x["step"])), same_nets
    if len(ra) != len(rb):
        return int(float((ra if len(ra) > len(rb) else rb)[min(len(ra), len(rb))]["step"])), \
            same_nets
    return None, same_nets


def logged_since(run: Path, since: float) -> int:
    """The last logged step if ``progress.csv`` was written after ``since``, else -1.

    A resume first cuts the log back to its checkpoint's step, so rows left by the
    killed attempt do not count until the new attempt has written the file.

    Parameters
    ----------
    run : Path
        The run folder.
    since : float
        Wall-clock time (``time.time()``) the attempt started.

    Returns
    -------
    int
        The step, or -1 when the attempt has not written the log yet.
    """
    try:
        written = (run / "progress.csv").stat().st_mtime
    except OSError:
        return -1
    return last_logged_step(run) if written >= since else -1


def checkpoint_step(run: Path) -> tuple[int, dict | None]:
    """Load the run's checkpoint; its loop step and config (0 and None without one).

    Parameters
    ----------
    run : Path
        The run folder.

    Returns
    -------
    tuple of (int, dict or None)
        The checkpoint's agent step and its training config.

    Raises
    ------
    agent.checkpoint.CheckpointError
        For a corrupt checkpoint.
    """
    from agent.checkpoint import CHECKPOINT_NAME, load_checkpoint

    path = run / CHECKPOINT_NAME
    if not path.is_file():
        return 0, None
    payload = load_checkpoint(path)
    return int(payload["loop"]["step"]), payload["config"]


def command(args: argparse.Namespace, run: Path, resume: bool) -> list[str]:
    """The ``laelaps train`` command line of one attempt."""
    line = [*LAELAPS, "train", args.scenario, "--plant", "minimal", "--steps",
            str(args.steps), "--eval-interval", str(args.eval_interval), "--serial",
            "--time-limit", str(args.time_limit), "--no-refine", *args.extra.split(),
            "--out", str(run)]
    return [*line, "--resume"] if resume else line


def attempt(args: argparse.Namespace, run: Path, resume: bool, target: int | None,
            delay: float) -> tuple[bool, float, int]:
    """Run one attempt; kill it ``delay`` s after the log reaches ``target``.

    Parameters
    ----------
    args : argparse.Namespace
        The benchmark's options.
    run : Path
        The run folder.
    resume : bool
        Pass ``--resume``.
    target : int or None
        Kill after this logged step; None: let it finish.
    delay : float
        Seconds to wait after the target step is logged, before the kill.

    Returns
    -------
    tuple of (bool, float, int)
        Whether the attempt was killed, its wall time (s), and the last step it logged
        (-1 when it wrote no row).
    """
    start = time.monotonic()
    wall_start = time.time()
    proc = subprocess.Popen(command(args, run, resume), cwd=ROOT, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE)
    try:
        if target is not None:
            while proc.poll() is None and logged_since(run, wall_start) < target:
                time.sleep(0.05)
            time.sleep(delay)
            if proc.poll() is None:
                os.kill(proc.pid, signal.SIGKILL)
        _, err = proc.communicate(timeout=args.timeout)
    except subprocess.TimeoutExpired:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        raise RuntimeError(f"an attempt ran past {args.timeout} s") from None
    wall = time.monotonic() - start
    logged = logged_since(run, wall_start)
    if proc.returncode == -signal.SIGKILL:
        return True, wall, logged
    if proc.returncode != 0:
        raise RuntimeError(f"laelaps train exited with {proc.returncode}: "
                           f"{err.decode(errors='replace').strip()[-2000:]}")
    return False, wall, logged


def main(argv: list[str] | None = None) -> int:
    """Run the kill-and-resume benchmark; print the table; 1 when a check fails."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", default="scenarios/ramp_up_10.toml")
    parser.add_argument("--steps", type=int, default=120, help="total agent steps S")
    parser.add_argument("--eval-interval", type=int, default=20, help="K, agent steps")
    parser.add_argument("--kills", type=int, default=5, help="R, SIGKILLs")
    parser.add_argument("--time-limit", type=float, default=5.0,
                        help="episode time limit, s (short: a log row per episode)")
    parser.add_argument("--extra", default="--warmup 10 --batch-size 16",
                        help="further train flags (default: gradient steps from step 10, so "
                             "that replay, optimisers and networks change across the kills)")
    parser.add_argument("--no-reference", action="store_true",
                        help="skip the uninterrupted reference run and its comparison")
    parser.add_argument("--seed", type=int, default=0, help="seed of the kill moments")
    parser.add_argument("--timeout", type=float, default=600.0, help="s per attempt")
    parser.add_argument("--out", default=None, help="run folder (default: a fresh temp one)")
    args = parser.parse_args(argv)
    run = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="kill-resume-")) / "run"
    rng = np.random.default_rng(args.seed)
    kills: list[Kill] = []
    failures: list[str] = []
    resumed_from = 0
    t0 = time.monotonic()
    logs: dict[int, list[dict[str, str]]] = {}   # the log of an attempt, by its start step
    replays = 0
    drawn = np.sort(rng.integers(1, args.steps, size=args.kills))
    for k, step in enumerate(drawn, start=1):
        target = max(int(step), resumed_from + 1)
        delay = float(rng.uniform(0.0, 1.0))
        start_step = resumed_from
        killed, wall, logged = attempt(args, run, resume=k > 1, target=target, delay=delay)
        if not killed:
            print(f"kill {k}: the run finished before the kill", file=sys.stderr)
            break
        at_step = max(logged, start_step)
        if logged >= 0:
            log = [{k: v for k, v in r.items() if k not in WALL_COLUMNS} for r in read_rows(run)]
            earlier = logs.get(start_step)
            if earlier is not None:      # a second attempt from the same checkpoint
                n = min(len(earlier), len(log)) - 1      # the last row may be cut short
                replays += 1
                if earlier[:n] != log[:n]:
                    failures.append(f"kill {k}: two resumes from step {start_step} logged "
                                    f"different rows")
            if earlier is None or len(log) > len(earlier):
                logs[start_step] = log
        try:
            resumed_from, _ = checkpoint_step(run)
        except Exception as exc:  # noqa: BLE001 - reported as a failed check
            failures.append(f"kill {k}: corrupt checkpoint: {exc}")
            break
        kills.append(Kill(k, target, at_step, resumed_from, wall))
        if kills[-1].lost > args.eval_interval:
            failures.append(f"kill {k}: {kills[-1].lost} steps lost > {args.eval_interval}")
        if resumed_from < start_step:
            failures.append(f"kill {k}: the checkpoint went back from {start_step} to "
                            f"{resumed_from}")
    _, wall, _ = attempt(args, run, resume=bool(kills), target=None, delay=0.0)
    try:
        final_step, config = checkpoint_step(run)
    except Exception as exc:  # noqa: BLE001
        failures.append(f"final checkpoint corrupt: {exc}")
        final_step, config = -1, None
    total = None if config is None else config.get("total_steps")
    if total != args.steps or final_step != args.steps:
        failures.append(f"final: total_steps {total}, step {final_step}, expected {args.steps}")
    evals = [int(float(r["step"])) for r in read_rows(run) if r.get("eval_reward")]
    if evals != list(range(args.eval_interval, args.steps + 1, args.eval_interval)):
        failures.append(f"evaluation rows at steps {evals}, expected one per interval")
    parted: int | None = None
    same_nets = None
    first_resume = min((k.resumed_from for k in kills if k.resumed_from > 0), default=None)
    if not args.no_reference:
        reference = run.parent / (run.name + "-reference")
        attempt(args, reference, resume=False, target=None, delay=0.0)
        parted, same_nets = first_difference(run, reference)
        if parted is not None and (first_resume is None or parted <= first_resume):
            failures.append(f"the log differs from the uninterrupted run's at step {parted}, "
                            f"before any resume from a checkpoint")
    print(f"command: {' '.join(command(args, run, False)[2:])}  (then --resume)")
    print(f"S = {args.steps}, K = {args.eval_interval}, R = {args.kills}, seed = {args.seed}, "
          f"time limit {args.time_limit:g} s")
    print("| kill | drawn step | at step (logged) | resumed from step | lost steps | "
          "attempt wall s |")
    print("|---:|---:|---:|---:|---:|---:|")
    for kill in kills:
        print(f"| {kill.index} | {kill.target} | {kill.at_step} | {kill.resumed_from} | "
              f"{kill.lost} | {kill.wall_s:.1f} |")
    lost = [kill.lost for kill in kills]
    print(f"attempts resumed from the same checkpoint as an earlier one, their logs "
          f"compared row by row: {replays}")
    print(f"final: step {final_step}, total_steps {total}; last attempt {wall:.1f} s; "
          f"whole benchmark {time.monotonic() - t0:.0f} s; lost steps max "
          f"{max(lost, default=0)}, sum {sum(lost)}")
    if same_nets is not None:
        print(f"against the same command run once without kills: progress.csv "
              f"{'identical' if parted is None else f'identical up to step {parted}'} "
              f"(first resume from a checkpoint at step {first_resume}); networks "
              f"{'bit-identical' if same_nets else 'differ'}")
    for line in failures:
        print(f"FAILED: {line}")
    print("all checks passed" if not failures else f"{len(failures)} check(s) failed")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
