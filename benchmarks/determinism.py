"""Determinism at length: bit-identical trajectories on every plant and a bit-identical
training run of thousands of agent steps.

``trajectories``: the closed loop of ``scenarios/ramp_up_10.toml`` (the controller at
1 kHz) on each plant preset (``minimal``, ``exudyn``, ``exudyn-full``), with the four
ellipse centres ``controller.*.toe.xc`` set every 0.1 s from
``numpy.random.default_rng(seed)``, for ``--seconds`` simulated seconds; each run in its
own fresh interpreter, twice per plant. The twelve ``plant.body.*`` values and the eight
``controller.*.torque`` of every step must be equal (``np.array_equal``).

``training``: ``laelaps train scenarios/ramp_up_10.toml --steps N --seed S --serial
--select-episodes 0`` (the file's recipe: the minimal plant, its randomised knee
torque limit, its reward, the paper's DDPG; one torch thread, as ``agent.train`` sets),
twice, the two runs side by side in two processes. Every tensor of the final
checkpoint's agent (actor, critic, their targets, the optimisers' states) must be
equal (``torch.equal``) and so must every row of ``progress.csv`` but its wall-time
columns; so must the kept actors of every evaluation. The script prints a table and
exits with status 1 when anything differs.

Run::

    .venv/bin/python benchmarks/determinism.py trajectories --seconds 10
    .venv/bin/python benchmarks/determinism.py training --steps 2000
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

TASK = ROOT / "scenarios" / "ramp_up_10.toml"
PLANTS = ("minimal", "exudyn", "exudyn-full")
WALL_COLUMNS = ("steps_per_s", "wall_s")
"""Columns of ``progress.csv`` that depend on wall-clock time."""
CENTRE_PERIOD = 0.1
"""Seconds between two draws of the ellipse centres."""


def trajectory(plant: str, seconds: float, seed: int, out: Path) -> None:
    """Run the closed loop on ``plant`` and save ``pose`` and ``torque`` to ``out``."""
    from cosim.scenario import read_scenario
    from laelaps.options import preset_overlay

    scenario = read_scenario(TASK, [preset_overlay("plant", plant)]).with_stop_time(seconds)
    master = scenario.build(record=False)
    master.initialize(0.0, seconds)
    body = [f"plant.body.{n}" for n in ("x", "y", "z", "roll", "pitch", "yaw", "wx", "wy",
                                        "wz", "vx", "vy", "vz")]
    torques = [f"controller.{leg}.{joint}.torque" for leg in ("LF", "RF", "LH", "RH")
               for joint in ("hip", "knee")]
    rng = np.random.default_rng(seed)
    every = round(CENTRE_PERIOD / master.step_size)
    steps = round(seconds / master.step_size)
    pose, torque = np.empty((steps, len(body))), np.empty((steps, len(torques)))
    for k in range(steps):
        if k % every == 0:
            for leg, xc in zip(("LF", "RF", "LH", "RH"), rng.uniform(-0.05, 0.05, 4),
                               strict=True):
                master.set(f"controller.{leg}.toe.xc", float(xc))
        master.step()
        pose[k] = [master.get(n) for n in body]
        torque[k] = [master.get(n) for n in torques]
    master.terminate()
    np.savez(out, pose=pose, torque=torque)


def _fresh(args: list[str]) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"}
    return subprocess.Popen([sys.executable, *args], cwd=ROOT, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def _wait(procs: list[subprocess.Popen]) -> list[str | None]:
    errors = []
    for p in procs:
        err = p.communicate()[1]
        errors.append(None if p.returncode == 0 else (err.strip().splitlines() or ["?"])[-1])
    return errors


def trajectories(seconds: float, seed: int, plants: list[str]) -> list[tuple[Any, ...]]:
    """Each plant's closed loop twice in fresh interpreters: table rows."""
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for plant in plants:
            began = time.perf_counter()
            files = [Path(tmp) / f"{plant}-{k}.npz" for k in range(2)]
            errors = _wait([_fresh([__file__, "_trajectory", plant, str(seconds), str(seed),
                                    str(f)]) for f in files])
            wall = time.perf_counter() - began
            if any(errors):
                rows.append((plant, f"{seconds:g}", "-", "-", f"failed: {errors}", wall))
                continue
            a, b = (np.load(f) for f in files)
            same = all(np.array_equal(a[k], b[k]) for k in ("pose", "torque"))
            values = a["pose"].size + a["torque"].size
            rows.append((plant, f"{seconds:g}", a["pose"].shape[0], values,
                         "identical" if same else "DIFFER", wall))
    return rows


def _progress_rows(path: Path) -> list[str]:
    lines = path.read_text().splitlines()
    header = lines[0].split(",")
    keep = [i for i, name in enumerate(header) if name not in WALL_COLUMNS]
    return [",".join(row.split(",")[i] for i in keep) for row in lines]


def _tensors(obj: Any, prefix: str = "") -> dict[str, Any]:
    import torch

    if isinstance(obj, torch.Tensor):
        return {prefix: obj}
    if isinstance(obj, dict):
        out = {}
        for k, v in obj.items():
            out.update(_tensors(v, f"{prefix}.{k}" if prefix else str(k)))
        return out
    if isinstance(obj, (list, tuple)):
        out = {}
        for i, v in enumerate(obj):
            out.update(_tensors(v, f"{prefix}[{i}]"))
        return out
    return {}


def training(steps: int, seed: int) -> list[tuple[Any, ...]]:
    """Two identical training runs side by side: table rows."""
    import torch

    from agent.checkpoint import load_checkpoint

    with tempfile.TemporaryDirectory() as tmp:
        runs = [Path(tmp) / name for name in ("a", "b")]
        began = time.perf_counter()
        errors = _wait([_fresh(["-m", "laelaps", "train", str(TASK), "--steps", str(steps),
                                "--seed", str(seed), "--serial", "--select-episodes", "0",
                                "--out", str(run)]) for run in runs])
        wall = time.perf_counter() - began
        if any(errors):
            return [("training", steps, "-", f"failed: {errors}", wall)]
        a, b = (load_checkpoint(run / "checkpoint.pt")["agent"] for run in runs)
        ta, tb = _tensors(a), _tensors(b)
        same_t = ta.keys() == tb.keys() and all(torch.equal(ta[k], tb[k]) for k in ta)
        pa, pb = (_progress_rows(run / "progress.csv") for run in runs)
        kept = sorted(p.name for p in runs[0].glob("actor_step_*.pt"))
        same_kept = kept == sorted(p.name for p in runs[1].glob("actor_step_*.pt")) and all(
            (runs[0] / k).read_bytes() == (runs[1] / k).read_bytes() for k in kept)
        return [("checkpoint tensors", steps, len(ta), "identical" if same_t else "DIFFER",
                 wall),
                ("progress.csv rows (wall columns aside)", steps, len(pa) - 1,
                 "identical" if pa == pb else "DIFFER", wall),
                ("kept actors (files, byte for byte)", steps, len(kept),
                 "identical" if same_kept else "DIFFER", wall)]


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] == "_trajectory":               # the child of `trajectories`
        plant, seconds, seed, out = argv[1:5]
        trajectory(plant, float(seconds), int(seed), Path(out))
        return 0
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="what", required=True)
    t = sub.add_parser("trajectories", help="closed loop on each plant, twice")
    t.add_argument("--seconds", type=float, default=10.0, help="simulated s (default 10)")
    t.add_argument("--plants", default=",".join(PLANTS), help="plant presets, comma-separated")
    r = sub.add_parser("training", help="a training run, twice")
    r.add_argument("--steps", type=int, default=2000, help="agent steps (default 2000)")
    for q in (t, r):
        q.add_argument("--seed", type=int, default=3)
    args = parser.parse_args(argv)
    if args.what == "trajectories":
        if not args.seconds > 0:
            parser.error("--seconds must be > 0")
        rows = trajectories(args.seconds, args.seed, args.plants.split(","))
        header = ("plant", "simulated s", "steps", "values compared", "two runs", "wall s")
    else:
        if args.steps < 1:
            parser.error("--steps must be >= 1")
        rows = training(args.steps, args.seed)
        header = ("compared", "agent steps", "items", "two runs", "wall s")
    print("| " + " | ".join(header) + " |")
    print("|" + "---|" * len(header))
    for row in rows:
        print("| " + " | ".join(f"{v:.0f}" if isinstance(v, float) else str(v) for v in row)
              + " |")
    return 0 if all("identical" in str(row) for row in rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
