"""Long runs: minutes to an hour of simulated trotting, and a long training run, with the
resident memory over time.

``trot``: ``scenarios/flat_trot.toml`` (the open-loop trot, the controller at 1 kHz) on
a plant preset (``exudyn``: the reduced Exudyn robot; ``minimal``: the
minimal-coordinate plant), with the ellipse's half-length ``controller.trajectory.a``
cut from 30 mm to the few millimetres at which that plant trots on the spot
(:data:`STEP_LENGTH`, measured: under 1 cm/s forward or back), on flat ground of
:data:`GROUND` m square around the start (the scenario's own is 60 x 20 m, which an
hour of the trot's slow turning and sidestepping leaves). The master runs without a
recorder in chunks of ``--sample-every`` simulated seconds; after each chunk the
process's resident memory (``VmRSS`` of ``/proc/self/status``), the trunk's position
and attitude are sampled. A failure is a ``StepFailed``, a non-finite output, the trunk
below 0.3 m, or roll or pitch beyond 0.5 rad.

``train``: ``laelaps train SCENARIO --steps N --serial --out RUN`` in a child process
(the file's recipe: its plant, its settings); its resident memory is read from
``/proc/PID/status`` every ``--sample-every`` wall seconds, beside the agent step its
``progress.csv`` has reached. The replay buffer holds at most ``N`` transitions, so
the memory the run may grow by is that buffer's size (``agent.ddpg.ReplayBuffer``'s
float32 arrays of observation, action, reward, next observation and done, whose pages
are touched as they fill). ``watch PID RUN`` samples a ``laelaps train`` process that
is already running (one of ``laelaps replicate``'s, say) in the same way.

``plot``: the memory of one or more result files against time, one panel each.

Growth is measured from the first sample (after the first chunk: imports, compiled
kernels and the first allocations are behind it) to the last; for a training run, over
training proper, from the first evaluation (agent step ``eval_interval``) to the last
step, without the recipe's choice of an actor after it (which builds an env of its own).

Run::

    B=".venv/bin/python benchmarks/long_runs.py"
    $B trot --plant exudyn --sim-time 600 --out runs/long/exudyn.json
    $B trot --plant minimal --sim-time 3600 --out runs/long/minimal.json
    $B train scenarios/ramp_up_10.toml --steps 20000 --out runs/long/train.json
    $B watch PID RUN --out runs/long/train.json      # a laelaps train run going on
    $B plot runs/long/*.json --out docs/figures/memory.png

Linux only (``/proc``). Each run prints a table and exits with status 1 on a failure or
when memory grew by more than ``--max-growth`` (default 5 %).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

FLAT_TROT = ROOT / "scenarios" / "flat_trot.toml"
STEP_LENGTH = {"minimal": 0.0065, "exudyn": 0.007}
"""The ellipse's half-length at which each plant trots on the spot, m (the task's is
0.03 m; 5 mm walks back, 7.5 mm forward, at about 3 cm/s on the minimal plant)."""
GROUND = 400.0
"""Side of the square of flat ground, m, centred on the start."""
OBSERVED, ACTIONS = 8, 8
"""Observed values and actions of the shipped tasks (the replay buffer's widths)."""
MIN_HEIGHT = 0.3
"""Trunk height below which the trot counts as failed, m."""
MAX_TILT = 0.5
"""Roll or pitch beyond which the trot counts as failed, rad."""


def resident_mib(pid: int | str = "self") -> float:
    """Resident memory of a process (``VmRSS``), MiB."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    raise RuntimeError(f"no VmRSS in /proc/{pid}/status")


def growth(samples: list[dict[str, Any]]) -> float:
    """Relative growth of ``rss_mib`` from the first sample to the last."""
    first, last = samples[0]["rss_mib"], samples[-1]["rss_mib"]
    return (last - first) / first


def trot(plant: str, sim_time: float, every: float, step_length: float | None = None
         ) -> dict[str, Any]:
    """The open-loop trot on the spot for ``sim_time`` s of the plant preset ``plant``."""
    from dataclasses import replace

    import numpy as np

    from cosim import StepFailed
    from cosim.scenario import read_scenario
    from laelaps.options import preset_overlay
    from plant.terrain import flat

    scenario = read_scenario(FLAT_TROT, [preset_overlay("plant", plant)])
    spec = scenario.components["plant"]     # the preset's plant on the large ground
    scenario.components["plant"] = replace(spec, options={
        **spec.options, "terrain": flat(GROUND, GROUND, -GROUND / 2)})
    a = STEP_LENGTH.get(plant, STEP_LENGTH["exudyn"]) if step_length is None else step_length
    scenario = scenario.with_settings({"controller.trajectory.a": a})
    scenario = scenario.with_stop_time(sim_time)
    master = scenario.build(record=False)
    master.initialize(0.0, sim_time)
    names = [f"plant.body.{n}" for n in ("x", "y", "z", "roll", "pitch", "yaw")]
    samples, failure, began = [], None, time.perf_counter()
    chunks = max(1, round(sim_time / every))
    for k in range(1, chunks + 1):
        try:
            master.run(min(sim_time, k * every))
        except StepFailed as exc:
            failure = str(exc)
        x, y, z, roll, pitch, yaw = (float(master.get(n)) for n in names)
        samples.append({"sim_time": master.time, "wall_s": time.perf_counter() - began,
                        "rss_mib": resident_mib(), "x": x, "y": y, "z": z, "roll": roll,
                        "pitch": pitch, "yaw": yaw})
        if failure is None and not np.all(np.isfinite([x, y, z, roll, pitch, yaw])):
            failure = f"non-finite trunk state at t = {master.time:.3f} s"
        if failure is None and (z < MIN_HEIGHT or max(abs(roll), abs(pitch)) > MAX_TILT):
            failure = (f"the trunk fell at t = {master.time:.3f} s (z {z:.3f} m, roll "
                       f"{roll:.3f}, pitch {pitch:.3f} rad)")
        if failure is not None:
            break
    master.terminate()
    return {"kind": "trot", "plant": plant, "sim_time": sim_time, "sample_every": every,
            "step_length": a,
            "failure": failure, "samples": samples,
            "command": f"long_runs.py trot --plant {plant} --sim-time {sim_time:g}"}


def _progress_step(run: Path) -> int:
    try:
        with open(run / "progress.csv", newline="") as fh:
            rows = list(csv.DictReader(fh))
    except (OSError, csv.Error):
        return 0
    steps = [int(r["step"]) for r in rows if r.get("step", "").isdigit()]
    return max(steps, default=0)


def buffer_mib(obs: int, act: int, transitions: int) -> float:
    """Size of a float32 replay buffer of ``transitions`` (obs, act, reward, next, done)."""
    return transitions * 4 * (2 * obs + act + 2) / 2**20


def _sample_training(pid: int, run: Path, every: float, running: Any) -> list[dict[str, Any]]:
    samples, began = [], time.perf_counter()
    while running():
        time.sleep(every)
        try:
            rss = resident_mib(pid)
        except (OSError, RuntimeError):
            break
        samples.append({"wall_s": time.perf_counter() - began, "rss_mib": rss,
                        "step": _progress_step(run)})
    return [s for s in samples if s["step"] > 0] or samples


def _training_result(run: Path, every: float, samples: list[dict[str, Any]],
                     failure: str | None, command: str) -> dict[str, Any]:
    config = json.loads((run / "config.json").read_text()) if (run / "config.json").is_file() \
        else {}
    steps = int(config.get("total_steps") or (samples[-1]["step"] if samples else 0))
    first_eval = int(config.get("eval_interval") or 0)
    return {"kind": "train", "steps": steps, "eval_interval": first_eval, "run": str(run),
            "sample_every": every, "failure": failure, "samples": samples,
            "buffer_mib": buffer_mib(OBSERVED, ACTIONS, steps), "command": command}


def training_window(result: dict[str, Any]) -> list[dict[str, Any]]:
    """The samples of training proper: from the first evaluation (its env and actor are
    built by then) until the last step (what follows, the recipe's choice of an actor,
    builds an env of its own)."""
    s = result["samples"]
    window = [x for x in s if result.get("eval_interval", 0) <= x["step"] < result["steps"]]
    return window or s


def train(scenario: Path, steps: int, every: float, out: Path | None) -> dict[str, Any]:
    """``laelaps train SCENARIO --steps STEPS --serial`` with its memory sampled."""
    run = Path(tempfile.mkdtemp(prefix="long-train-")) if out is None else out
    cmd = [sys.executable, "-m", "laelaps", "train", str(scenario), "--steps", str(steps),
           "--serial", "--select-episodes", "0", "--out", str(run)]
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"}
    child = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.DEVNULL,
                             stderr=subprocess.PIPE, text=True)
    samples = _sample_training(child.pid, run, every, lambda: child.poll() is None)
    err = child.communicate()[1]
    failure = None if child.returncode == 0 else (err.strip().splitlines() or ["?"])[-1]
    return _training_result(run, every, samples, failure,
                            f"long_runs.py train {scenario} --steps {steps}")


def watch(pid: int, run: Path, every: float) -> dict[str, Any]:
    """The memory of a ``laelaps train`` process already running into ``run``."""
    def running() -> bool:
        try:
            state = Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0]
        except OSError:
            return False
        return state != "Z"

    samples = _sample_training(pid, run, every, running)
    done = (run / "checkpoint.pt").is_file() or any(run.glob("checkpoint*"))
    return _training_result(run, every, samples, None if done else "no checkpoint at the end",
                            f"long_runs.py watch PID {run}")


def table(result: dict[str, Any], max_growth: float) -> tuple[str, bool]:
    """A short table of ``result`` and whether it passed."""
    s = result["samples"]
    if not s:
        return f"{result['kind']}: no samples ({result['failure']})", False
    g = growth(s)
    rows = [("run", result["command"]), ("failure", result["failure"] or "none"),
            ("samples", len(s)), ("wall time", f"{s[-1]['wall_s']:.0f} s"),
            ("memory first / last / peak",
             f"{s[0]['rss_mib']:.1f} / {s[-1]['rss_mib']:.1f} / "
             f"{max(x['rss_mib'] for x in s):.1f} MiB"),
            ("growth", f"{100 * g:+.2f} %")]
    ok = result["failure"] is None
    if result["kind"] == "trot":
        rows.append(("simulated", f"{s[-1]['sim_time']:.1f} s"))
        rows.append(("trunk at the end", f"x {s[-1]['x']:+.3f} y {s[-1]['y']:+.3f} "
                     f"z {s[-1]['z']:.3f} m, yaw {s[-1]['yaw']:+.3f} rad"))
        ok = ok and math.isclose(s[-1]["sim_time"], result["sim_time"], abs_tol=1e-6)
        ok = ok and g < max_growth
    else:
        w = training_window(result)
        allowed = result["buffer_mib"] + max_growth * w[0]["rss_mib"]
        grown = w[-1]["rss_mib"] - w[0]["rss_mib"]
        rows.append(("agent steps", s[-1]["step"]))
        rows.append(("training, steps", f"{w[0]['step']} to {w[-1]['step']}"))
        rows.append(("training, memory first / last / peak",
                     f"{w[0]['rss_mib']:.1f} / {w[-1]['rss_mib']:.1f} / "
                     f"{max(x['rss_mib'] for x in w):.1f} MiB"))
        rows.append(("replay buffer when full", f"{result['buffer_mib']:.1f} MiB"))
        rows.append(("training grown / allowed", f"{grown:.1f} / {allowed:.1f} MiB"))
        ok = ok and grown <= allowed
    width = max(len(str(k)) for k, _ in rows)
    return "\n".join(f"{k:<{width}}  {v}" for k, v in rows), ok


def plot(files: list[Path], out: Path) -> None:
    """Memory against time of each result file, one panel each."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from cosim.files import write_atomic_with

    results = [json.loads(f.read_text()) for f in files]
    fig, axes = plt.subplots(1, len(results), figsize=(4.2 * len(results), 3.2), squeeze=False)
    for ax, r in zip(axes[0], results, strict=True):
        s = r["samples"]
        if r["kind"] == "trot":
            t, label = [x["sim_time"] / 60 for x in s], "simulated time, min"
            title = f"trot on the spot, {r['plant']} plant"
        else:
            t, label = [x["step"] for x in s], "agent steps"
            title = f"training, {r['steps']} steps"
        ax.plot(t, [x["rss_mib"] for x in s], lw=1.2)
        ax.set(xlabel=label, ylabel="resident memory, MiB", title=title)
        ax.set_ylim(0, 1.2 * max(x["rss_mib"] for x in s))
        ax.grid(alpha=0.3)
    fig.tight_layout()
    write_atomic_with(out, lambda fh: fig.savefig(fh, format="png", dpi=110))
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="what", required=True)
    t = sub.add_parser("trot", help="simulated trotting on the spot")
    t.add_argument("--plant", default="exudyn", help="plant preset (default exudyn)")
    t.add_argument("--sim-time", type=float, default=600.0, help="simulated s (default 600)")
    t.add_argument("--sample-every", type=float, default=10.0,
                   help="simulated s between samples (default 10)")
    r = sub.add_parser("train", help="a long training run")
    r.add_argument("scenario", type=Path)
    r.add_argument("--steps", type=int, default=20000)
    r.add_argument("--sample-every", type=float, default=10.0,
                   help="wall s between samples (default 10)")
    r.add_argument("--run", type=Path, help="the run folder (default: a temporary one)")
    w = sub.add_parser("watch", help="the memory of a laelaps train process running")
    w.add_argument("pid", type=int)
    w.add_argument("run", type=Path, help="its run folder (for the step it has reached)")
    w.add_argument("--sample-every", type=float, default=10.0,
                   help="wall s between samples (default 10)")
    p = sub.add_parser("plot", help="memory over time of result files")
    p.add_argument("files", nargs="+", type=Path)
    t.add_argument("--step-length", type=float,
                   help="the ellipse's half-length, m (default: the plant's on-the-spot value)")
    for q in (t, r, w, p):
        q.add_argument("--out", type=Path, required=q is p, help="result file (JSON) or PNG")
    for q in (t, r, w):
        q.add_argument("--max-growth", type=float, default=0.05,
                       help="largest relative growth of resident memory (default 0.05)")
    args = parser.parse_args(argv)
    if args.what == "plot":
        plot(args.files, args.out)
        print(args.out)
        return 0
    if not Path("/proc/self/status").is_file():
        parser.error("needs Linux's /proc to read the resident memory")
    if args.what == "trot":
        if not (args.sim_time > 0 and args.sample_every > 0):
            parser.error("--sim-time and --sample-every must be > 0")
        result = trot(args.plant, args.sim_time, args.sample_every, args.step_length)
    elif args.what == "watch":
        result = watch(args.pid, args.run, args.sample_every)
    else:
        if args.steps < 1 or not args.scenario.is_file():
            parser.error("train needs a scenario file and --steps >= 1")
        result = train(args.scenario, args.steps, args.sample_every, args.run)
    text, ok = table(result, args.max_growth)
    print(text)
    if args.out is not None:
        from cosim.files import write_atomic

        write_atomic(args.out, json.dumps(result, indent=1) + "\n")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
