"""examples/failure_onset.py and examples/average_actors.py on small known inputs."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest
import torch

from agent.checkpoint import export_policy, load_policy
from agent.ddpg import Actor

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def _load(name: str):
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_failure_onset_reads_the_period_before_the_last(tmp_path, capsys):
    onset = _load("failure_onset")
    t = np.arange(0.0, 5.001, 0.01)
    # yaw 0.15 early (before the window), calm past the last decision (4 s), then over
    yaw = np.where(t < 2.0, 0.15, np.where(t < 4.2, 0.05, 0.3))
    roll = np.where(t < 3.5, 0.25, 0.02)         # large inside the window [3 s, 4 s]
    np.savez(tmp_path / "episode-3.npz", time=t, **{"plant.body.yaw": yaw,
                                                    "plant.body.roll": roll})
    report = {"episode": [{"seed": 3, "success": False, "reason": "yaw", "distance": 1.0},
                          {"seed": 4, "success": True, "reason": "goal", "distance": 3.2}]}
    (tmp_path / "evaluation.json").write_text(json.dumps(report))
    row = onset.onset(tmp_path / "episode-3.npz", 1.0, "plant")
    assert row["yaw_before"] == pytest.approx(0.05) and row["roll_before"] == pytest.approx(0.25)
    assert row["yaw_end"] == pytest.approx(0.3)
    assert onset.main([str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "1 failed episodes; in 0 of them" in out   # roll 0.25 in [3 s, 4 s]: not calm
    assert onset.main([str(tmp_path / "none")]) == 2
    assert "no readable evaluation.json" in capsys.readouterr().err


def test_average_actors_writes_the_mean_weights(tmp_path, capsys):
    average = _load("average_actors")
    torch.manual_seed(0)
    nets = [Actor(6, 8, (4, 3)) for _ in range(3)]
    paths = [export_policy(n, tmp_path / f"actor_step_{i:06d}.pt", {"step": i})
             for i, n in enumerate(nets)]
    assert average.main([str(tmp_path / "mean.pt"), *map(str, paths)]) == 0
    mean = load_policy(tmp_path / "mean.pt").actor.state_dict()
    for key, value in mean.items():
        expected = sum(n.state_dict()[key] for n in nets) / 3
        assert torch.allclose(value, expected, atol=1e-6)
    export_policy(Actor(6, 8, (5, 3)), tmp_path / "other.pt")
    assert average.main([str(tmp_path / "x.pt"), str(paths[0]), str(tmp_path / "other.pt")]) == 2
    assert "differ in size" in capsys.readouterr().err
    assert average.main([str(tmp_path / "x.pt")]) == 2
