"""Determinism: the same seed gives bit-identical trajectories and trainings.

The closed loop of the controller and a plant (the minimal-coordinate plant and the
reduced Exudyn plant) is run for 0.5 s with seeded ellipse centres, twice in this
process and once in a fresh interpreter; the body pose and the motor torques of every
step must be equal bit for bit (``np.array_equal``). A short DDPG training on the
minimal-plant task is run twice with the same seed; the actor weights and the rows of
``progress.csv`` (wall times aside) must be equal bit for bit.
"""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch

ROOT = Path(__file__).resolve().parents[2]
TASK = ROOT / "scenarios" / "ramp_up_10.toml"
MINIMAL = ROOT / "scenarios" / "plants" / "minimal.toml"
PLANTS = {"minimal": (str(MINIMAL),), "exudyn-reduced": ()}
"""Overlays that pick each plant (the task file's own plant is the reduced Exudyn one)."""
SECONDS = 0.5
"""Simulated time of each trajectory, s."""
WALL_COLUMNS = ("steps_per_s", "wall_s")
"""Columns of progress.csv that depend on wall-clock time (excluded from the comparison)."""


def trajectory(overlays: tuple[str, ...], seed: int) -> dict[str, np.ndarray]:
    """Run the closed loop for :data:`SECONDS` with ellipse centres drawn from ``seed``.

    Parameters
    ----------
    overlays : tuple of str
        Overlay files merged over the task's scenario (the plant preset).
    seed : int
        Seed of the ellipse centres set on the controller every 0.1 s.

    Returns
    -------
    dict of str to numpy.ndarray
        ``pose``: the body's variables per step (steps x 12); ``torque``: the
        controller's torques per step (steps x 8).
    """
    from cosim.scenario import read_scenario

    master = read_scenario(TASK, overlays).build(record=False)
    master.initialize()
    rng = np.random.default_rng(seed)
    pose_names = master.variables("plant.body.*")
    torque_names = master.variables("controller.*.torque")
    centres = master.variables("controller.*.toe.xc")
    n = int(round(SECONDS / master.step_size))
    pose = np.empty((n, len(pose_names)))
    torque = np.empty((n, len(torque_names)))
    for k in range(n):
        if k % 100 == 0:
            for name in centres:
                master.set(name, float(rng.uniform(-0.05, 0.05)))
        master.step()
        pose[k] = [master.get(v) for v in pose_names]
        torque[k] = [master.get(v) for v in torque_names]
    master.terminate()
    return {"pose": pose, "torque": torque}


@pytest.mark.parametrize("plant", sorted(PLANTS))
def test_closed_loop_is_bit_identical(plant, tmp_path):
    overlays = PLANTS[plant]
    first = trajectory(overlays, seed=7)
    second = trajectory(overlays, seed=7)
    other = trajectory(overlays, seed=8)
    assert np.all(np.isfinite(first["pose"])) and np.all(np.isfinite(first["torque"]))
    for key in ("pose", "torque"):
        assert np.array_equal(first[key], second[key]), key
    assert not np.array_equal(first["pose"], other["pose"])   # the seed matters
    script = (
        "import sys, numpy as np\n"
        f"sys.path.insert(0, {str(ROOT)!r})\n"
        "from tests.reliability.test_determinism import trajectory\n"
        f"out = trajectory({overlays!r}, 7)\n"
        f"np.savez({str(tmp_path / 'fresh.npz')!r}, **out)\n"
    )
    subprocess.run([sys.executable, "-c", script], cwd=ROOT, check=True, timeout=120)
    fresh = np.load(tmp_path / "fresh.npz")
    for key in ("pose", "torque"):
        assert np.array_equal(first[key], fresh[key]), f"{key} differs in a fresh process"


def short_training(out: Path, parallel_eval: bool = False) -> tuple[dict, list[dict]]:
    """Train DDPG for 30 agent steps on the minimal-plant task (0.05 s agent period).

    Parameters
    ----------
    out : Path
        The run folder.
    parallel_eval : bool
        Evaluate in a second process instead of the training one.

    Returns
    -------
    tuple of (dict, list of dict)
        The final actor's ``state_dict`` and the rows of ``progress.csv`` without
        wall-clock columns.
    """
    from agent.checkpoint import load_checkpoint
    from agent.config import DDPGConfig, TrainConfig
    from agent.env import EnvConfig, ScenarioEnvFactory
    from agent.train import train
    from cosim.scenario import read_scenario

    overlays = (str(MINIMAL),)
    task = EnvConfig.from_scenario(read_scenario(TASK, overlays))
    task = replace(task, agent_period=0.05, time_limit=0.5, start_jitter=0.02)
    env_fn = ScenarioEnvFactory(str(TASK), task, (), overlays)
    config = TrainConfig(total_steps=30, eval_interval=15, eval_episodes=1,
                         parallel_eval=parallel_eval, progress=False, tensorboard=False,
                         ddpg=DDPGConfig(hidden=(16, 16), warmup=8, batch_size=8, seed=5))
    train(env_fn, config, out)
    payload = load_checkpoint(out / "checkpoint.pt")
    weights = {k: v.clone() for k, v in payload["agent"]["actor"].items()}
    lines = (out / "progress.csv").read_text().splitlines()
    header = lines[0].split(",")
    keep = [i for i, name in enumerate(header) if name not in WALL_COLUMNS]
    rows = [{header[i]: row.split(",")[i] for i in keep} for row in lines[1:]]
    return weights, rows


def test_short_training_is_bit_identical(tmp_path):
    torch.set_num_threads(1)
    weights_a, rows_a = short_training(tmp_path / "a")
    weights_b, rows_b = short_training(tmp_path / "b")
    assert rows_a and json.dumps(rows_a) == json.dumps(rows_b)
    assert weights_a.keys() == weights_b.keys()
    for name in weights_a:
        assert torch.equal(weights_a[name], weights_b[name]), name
