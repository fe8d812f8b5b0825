"""`laelaps select`: kept actors evaluated on seeded episodes, ranked, cached."""

from __future__ import annotations

import json
from pathlib import Path

import torch

from agent.checkpoint import export_policy
from agent.ddpg import Actor
from laelaps.cli import main
from laelaps.selection import rank_key, score

ROOT = Path(__file__).resolve().parents[2]
TASK = str(ROOT / "scenarios" / "ramp_up_10_minimal.toml")


def _episode(success, drift, distance):
    return {"success": success, "drift": drift, "distance": distance}


def test_score_counts_successes_within_the_drift_limit():
    report = {"episodes": 3, "mean_distance": 2.0,
              "episode": [_episode(True, -0.04, 3.2), _episode(True, 0.08, 3.2),
                          _episode(False, 0.01, 0.5)]}
    row = score(report, 0.05)
    assert (row["successes"], row["on_target"], row["max_drift"]) == (2, 1, 0.08)
    better = {**row, "on_target": 2}
    assert sorted([row, better], key=rank_key, reverse=True)[0] is better


def test_select_ranks_kept_actors_and_reuses_their_evaluations(tmp_path, capsys):
    run = tmp_path / "run"
    run.mkdir()
    torch.manual_seed(0)
    for step in (500, 1000):
        export_policy(Actor(6, 8, (8, 8)), run / f"actor_step_{step:06d}.pt", {"step": step})
    args = ["select", str(run), TASK, "--episodes", "1", "--time-limit", "0.5"]
    assert main(args) == 0
    table = json.loads((run / "selection.json").read_text())
    assert sorted(r["step"] for r in table["ranking"]) == [500, 1000]
    assert table["seeds"] == [100]
    assert all(0.0 <= r["success_interval"][0] <= r["success_interval"][1] <= 1.0
               for r in table["ranking"])
    assert "homogeneity" in table
    done = run / "selection" / "actor_step_000500" / "evaluation.json"
    first = done.stat().st_mtime_ns
    assert main(args + ["--from-step", "500"]) == 0
    assert done.stat().st_mtime_ns == first           # same seeds and settings: not rerun
    assert main(args[:-2] + ["--time-limit", "0.6"]) == 0
    assert done.stat().st_mtime_ns != first           # other settings: evaluated again
    capsys.readouterr()


def test_select_refuses_a_run_without_kept_actors(tmp_path, capsys):
    assert main(["select", str(tmp_path), TASK]) == 2
    assert "no kept actors" in capsys.readouterr().err
    assert main(["select", str(tmp_path / "nope"), TASK]) == 2
    assert "no training run folder" in capsys.readouterr().err
