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
TASK = [str(ROOT / "scenarios" / "ramp_up_10.toml"), "--plant", "minimal"]


def _kept_run(tmp_path: Path, seed: int, steps: tuple[int, ...]) -> Path:
    """A run folder holding tiny random kept actors at ``steps``."""
    run = tmp_path / "run"
    run.mkdir()
    torch.manual_seed(seed)
    for step in steps:
        export_policy(Actor(8, 8, (8, 8)), run / f"actor_step_{step:06d}.pt", {"step": step})
    return run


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
    # more ends but fewer within the limit: first only when ranking by ends
    reaches = {**row, "successes": 3, "on_target": 0}
    assert sorted([row, reaches], key=rank_key, reverse=True)[0] is row
    assert sorted([row, reaches], key=lambda r: rank_key(r, "end"), reverse=True)[0] is reaches


def test_select_ranks_kept_actors_and_reuses_their_evaluations(tmp_path, capsys):
    run = _kept_run(tmp_path, 0, (500, 1000))
    args = ["select", str(run), *TASK, "--episodes", "1", "--time-limit", "0.5"]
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
    # a report made before a task setting existed counts as made with its default
    report = json.loads(done.read_text())
    del report["task"]["w_heading"]
    done.write_text(json.dumps(report))
    first = done.stat().st_mtime_ns
    assert main(args) == 0
    assert done.stat().st_mtime_ns == first
    report["task"]["w_heading"] = 1.0                  # made with another value: not reused
    done.write_text(json.dumps(report))
    first = done.stat().st_mtime_ns
    assert main(args) == 0
    assert done.stat().st_mtime_ns != first
    assert main(args[:-2] + ["--time-limit", "0.6"]) == 0
    assert done.stat().st_mtime_ns != first           # other settings: evaluated again
    def set_aside(k):                                 # the earlier ones, kept
        return json.loads((done.parent.with_name(f"actor_step_000500.replaced-{k}")
                           / "evaluation.json").read_text())
    assert set_aside(1)["task"]["w_heading"] == 1.0
    assert set_aside(2)["time_limit"] == 0.5 and set_aside(2)["task"]["w_heading"] == 0.0
    capsys.readouterr()


def test_select_reuses_only_evaluations_made_with_the_same_set(tmp_path, capsys):
    run = _kept_run(tmp_path, 1, (500,))
    args = ["select", str(run), *TASK, "--episodes", "1", "--time-limit", "0.5"]
    assert main(args) == 0
    done = run / "selection" / "actor_step_000500" / "evaluation.json"
    report = json.loads(done.read_text())
    assert report["settings"] == {}
    del report["settings"]                  # made before --set existed: the file as written
    del report["system"]                    # and before the digest: the same file's path
    done.write_text(json.dumps(report))
    first = done.stat().st_mtime_ns
    assert main(args) == 0
    assert done.stat().st_mtime_ns == first
    assert main(args + ["--set", "controller.pid.d=20"]) == 0
    assert done.stat().st_mtime_ns != first                      # another plant: evaluated again
    assert json.loads(done.read_text())["settings"] == {"controller.pid.d": 20}
    table = json.loads((run / "selection.json").read_text())
    assert table["settings"] == {"controller.pid.d": 20}
    capsys.readouterr()


def test_select_reuses_evaluations_of_a_moved_run_on_a_copied_scenario(tmp_path, capsys):
    """The cache compares the system a scenario builds, not the file's path: a run
    folder moved and ranked on a copy of its scenario elsewhere is not evaluated again;
    the copy with one plant option changed is."""
    run = _kept_run(tmp_path, 2, (500,))
    tail = ["--plant", "minimal", "--episodes", "1", "--time-limit", "0.5"]
    assert main(["select", str(run), TASK[0], *tail]) == 0
    moved = run.rename(tmp_path / "moved")
    copy = tmp_path / "elsewhere" / "task.toml"
    copy.parent.mkdir()
    copy.write_text((ROOT / "scenarios" / "ramp_up_10.toml").read_text())
    done = moved / "selection" / "actor_step_000500" / "evaluation.json"
    first = done.stat().st_mtime_ns
    assert main(["select", str(moved), str(copy), *tail]) == 0
    assert done.stat().st_mtime_ns == first
    assert json.loads((moved / "selection.json").read_text())["scenario"] == str(copy)
    copy.write_text(copy.read_text().replace("reduced = true", "reduced = true, friction = 0.9"))
    assert main(["select", str(moved), str(copy), *tail]) == 0
    assert done.stat().st_mtime_ns != first
    capsys.readouterr()


def test_select_refuses_a_run_without_kept_actors(tmp_path, capsys):
    assert main(["select", str(tmp_path), *TASK]) == 2
    assert "no kept actors" in capsys.readouterr().err
    assert main(["select", str(tmp_path / "nope"), *TASK]) == 2
    assert "no training run folder" in capsys.readouterr().err


def test_confirm_ranks_the_leaders_again_on_fresh_seeds_alone(tmp_path, capsys):
    run = _kept_run(tmp_path, 1, (500, 1000, 1500))
    args = ["select", str(run), *TASK, "--episodes", "1", "--time-limit", "0.3",
            "--confirm", "2", "--confirm-episodes", "2", "--rank-by", "end"]
    assert main(args) == 0
    table = json.loads((run / "selection.json").read_text())
    assert table["rank_by"] == "end"
    second = table["confirmation"]
    assert second["seeds"] == [101, 102]                 # right after the ranking's seed 100
    leaders = {r["step"] for r in table["ranking"][:2]}
    assert {r["step"] for r in second["ranking"]} == leaders
    assert second["chosen"] == second["ranking"][0]
    for row in second["ranking"]:
        report = json.loads((run / "selection" / "confirm" / Path(row["actor"]).stem
                             / "evaluation.json").read_text())
        assert [e["seed"] for e in report["episode"]] == [101, 102]
        assert row["episodes"] == 2                      # the second stage's episodes only
    out = capsys.readouterr().out
    assert "second stage" in out and f"chosen: step {second['chosen']['step']}" in out


def test_confirm_refuses_seeds_that_overlap_the_ranking(tmp_path, capsys):
    run = tmp_path / "run"
    run.mkdir()
    export_policy(Actor(8, 8, (8, 8)), run / "actor_step_000500.pt", {"step": 500})
    assert main(["select", str(run), *TASK, "--confirm", "1", "--confirm-seed", "105"]) == 2
    err = capsys.readouterr().err
    assert "overlap the ranking's 100-109" in err and len(err.strip().splitlines()) == 1
    assert main(["select", str(run), *TASK, "--confirm", "-1"]) == 2
    assert "--confirm must be >= 0" in capsys.readouterr().err
    assert main(["select", str(run), *TASK, "--confirm", "1", "--confirm-episodes", "0"]) == 2
    assert "--confirm-episodes must be >= 1, got 0" in capsys.readouterr().err


def test_confirm_on_every_start_gives_exact_rates(tmp_path, capsys):
    run = _kept_run(tmp_path, 2, (500, 1000))
    # 0.002 s of jitter at 1 ms: three starts; six seeded episodes repeat some of them
    args = ["select", str(run), *TASK, "--episodes", "6", "--time-limit", "0.3",
            "--start-jitter", "0.002", "--confirm", "2"]
    assert main(args + ["--confirm-episodes", "4"]) == 0
    seeded = json.loads((run / "selection.json").read_text())["confirmation"]
    assert not seeded["all_starts"] and seeded["repeated_starts"] == 4  # all 3 seen already
    assert "4 of its 4 episodes start where one of the ranking's did" in capsys.readouterr().out
    assert main(args + ["--confirm-episodes", "all"]) == 0
    exact = json.loads((run / "selection.json").read_text())["confirmation"]
    assert exact["all_starts"] and exact["seeds"] == [0, 1, 2]   # seed k from start k
    assert exact["homogeneity"] is None and "repeated_starts" not in exact
    for row in exact["ranking"]:
        report = json.loads((run / "selection" / "exact" / Path(row["actor"]).stem
                             / "evaluation.json").read_text())
        assert [e["start_steps"] for e in report["episode"]] == [0, 1, 2]
        low, high = row["success_interval"]
        assert low == high == row["successes"] / 3       # the rate itself, no interval
    assert "all 3 starts each (exact rates)" in capsys.readouterr().out
    assert main(["select", str(run), *TASK, "--episodes", "all", "--confirm", "1"]) == 2
    assert "--confirm after --episodes all" in capsys.readouterr().err
    assert main(args + ["--confirm-episodes", "all", "--confirm-seed", "50"]) == 2
    assert "no seeds to choose" in capsys.readouterr().err
    # an exact first stage finds the exact evaluations the second stage made
    exact_file = run / "selection" / "exact" / "actor_step_000500" / "evaluation.json"
    before = exact_file.stat().st_mtime_ns
    assert main(["select", str(run), *TASK, "--episodes", "all", "--time-limit", "0.3",
                 "--start-jitter", "0.002"]) == 0
    assert exact_file.stat().st_mtime_ns == before
    table = json.loads((run / "selection.json").read_text())
    assert table["homogeneity"] is None and table["starts"] == [0, 1, 2]
