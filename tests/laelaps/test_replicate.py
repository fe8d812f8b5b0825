"""`laelaps replicate`: the recipe on several seeds, held-out evaluation, the spread."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from laelaps.cli import main
from laelaps.replicate import markdown, summarize_replicates

ROOT = Path(__file__).resolve().parents[2]
UP = ROOT / "scenarios" / "ramp_up_10.toml"


def test_replicate_trains_evaluates_and_resumes(tmp_path, capsys):
    out = tmp_path / "rep"
    args = ["replicate", str(UP), "--runs", "2", "--steps", "2", "--time-limit", "1",
            "--select-episodes", "1", "--refine-steps", "1", "--episodes", "2",
            "--plants", "minimal",
            "--out", str(out)]
    assert main(args) == 0
    summary = json.loads((out / "replicate.json").read_text())
    rows = summary["tasks"]["ramp_up_10"]["rows"]
    assert [r["run"] for r in rows] == ["seed-1", "seed-2"]
    for k, row in enumerate(rows, start=1):
        run = out / "ramp_up_10" / f"seed-{k}"
        assert json.loads((run / "config.json").read_text())["ddpg"]["seed"] == k
        held = json.loads((run / "heldout-minimal" / "evaluation.json").read_text())
        assert held["seeds"] == [1000, 1001] and row["minimal"]["episodes"] == 2
        assert row["recipe_wall"] > 0
        refined = json.loads((run / "refine" / "config.json").read_text())
        assert refined["total_steps"] == 1 and refined["init_checkpoint"] == str(run)
    assert summary["held_out_seeds"] == [1000, 1001] and (out / "curves.png").is_file()
    assert "### ramp_up_10" in (out / "replicate.md").read_text()
    # again: every part is there, so nothing is trained or evaluated anew
    before = (out / "ramp_up_10" / "seed-1" / "heldout-minimal" / "evaluation.json").stat()
    capsys.readouterr()
    assert main(args) == 0
    printed = capsys.readouterr().out
    assert printed.count("done before") == 2 and "evaluating" not in printed
    after = (out / "ramp_up_10" / "seed-1" / "heldout-minimal" / "evaluation.json").stat()
    assert before.st_mtime_ns == after.st_mtime_ns
    # the chosen step names both stages: the first's choice, then the refinement's
    run = out / "ramp_up_10" / "seed-1"
    first = json.loads((run / "selection.json").read_text())["ranking"][0]["step"]
    refined = json.loads((run / "refine" / "selection.json").read_text())["ranking"][0]
    assert rows[0]["chosen"] == (f"{first}, kept" if refined["step"] == 0
                                 else f"{first} + {refined['step']}")
    # a policy.pt chosen again (another file) is evaluated again; the other is kept
    other = sorted(run.glob("actor_step_*.pt"))[0]
    if other.read_bytes() == (run / "policy.pt").read_bytes():
        other = run / "refine" / "actor_latest.pt"
    (run / "policy.pt").write_bytes(other.read_bytes())
    assert main(args) == 0
    printed = capsys.readouterr().out
    assert "evaluating 1 policies of ramp_up_10 on minimal" in printed
    held = json.loads((run / "heldout-minimal" / "evaluation.json").read_text())
    assert held["policy_sha256"] == hashlib.sha256(other.read_bytes()).hexdigest()


def test_the_summary_of_made_up_runs(tmp_path):
    """Known counts in, the figures out: the IQM of 5 runs' rates, runs at the target,
    the first crossing of the reward threshold."""
    task = tmp_path / "ramp_up_10"
    successes = [20, 19, 18, 10, 20]
    for k, wins in enumerate(successes, start=1):
        run = task / f"seed-{k}"
        (run / "heldout-task").mkdir(parents=True)
        episodes = [{"success": i < wins, "drift": 0.01 * (k if i == 0 else 1)}
                    for i in range(20)]
        (run / "heldout-task" / "evaluation.json").write_text(json.dumps(
            {"episodes": 20, "episode": episodes}))
        rows = ["step,episode,episode_reward,eval_reward,critic_loss,actor_loss,q_mean,"
                "steps_per_s,wall_s", f"500,3,,{k - 1.5},,,,,60", f"1000,5,,{k + 0.5},,,,,120"]
        (run / "progress.csv").write_text("\n".join(rows) + "\n")
        # the choice on the selection seeds: seed 3 ranks first (7 on target; seed 5 ties
        # it on target and loses on ends), whatever the held-out counts say
        on_target, ends = {3: (7, 10), 5: (7, 9)}.get(k, (k, 10))
        choice = {"step": 1000, "on_target": on_target, "successes": ends, "episodes": 10,
                  "mean_distance": 3.3}
        (run / "selection.json").write_text(json.dumps(
            {"seeds": list(range(100, 110)), "rank_by": "on-target", "ranking": [choice]}))
    summary = summarize_replicates(tmp_path, [tmp_path / "ramp_up_10.toml"], ["task"], 5,
                                   0.05, 3.0, 18)
    figures = summary["tasks"]["ramp_up_10"]
    assert figures["task"]["runs_at_target"] == 4
    assert abs(figures["task"]["iqm"] - (18 + 19 + 20) / 3 / 20) < 1e-12   # middle three
    assert figures["task"]["low"] <= figures["task"]["iqm"] <= figures["task"]["high"]
    rows = figures["rows"]
    assert [r["steps_to_threshold"] for r in rows] == [None, None, 1000, 1000, 500]
    assert [r["wall_to_threshold"] for r in rows] == [None, None, 120, 120, 60]
    assert rows[4]["task"]["max_drift"] == 0.05 and rows[4]["task"]["within_drift"] == 20
    assert figures["median_steps_to_threshold"] == 1000
    assert figures["best_on_selection"] == "seed-3"
    text = markdown(summary)
    assert "| seed-4 | 1000 | 10/20 / 10, 0.040 | 1000 | 2.0 | - |" in text
    assert ("best on the selection seeds 100-109: seed-3 (7 of 10 ends within 0.05 m, 10 "
            "ends), the one to ship") in text
    # a refinement stage's choice is the one that made policy.pt
    refine = task / "seed-4" / "refine"
    refine.mkdir()
    (refine / "selection.json").write_text(json.dumps(
        {"seeds": list(range(100, 110)), "rank_by": "on-target",
         "ranking": [{"step": 250, "on_target": 9, "successes": 10, "episodes": 10,
                      "mean_distance": 3.4}]}))
    summary = summarize_replicates(tmp_path, [tmp_path / "ramp_up_10.toml"], ["task"], 5,
                                   0.05, 3.0, 18)
    assert summary["tasks"]["ramp_up_10"]["best_on_selection"] == "seed-4"
    assert summary["tasks"]["ramp_up_10"]["rows"][3]["chosen_step"] == 250


def test_replicate_no_refine_runs_the_first_stage_alone(tmp_path, capsys):
    out = tmp_path / "first"
    assert main(["replicate", str(UP), "--runs", "1", "--steps", "2", "--time-limit", "1",
                 "--select-episodes", "1", "--no-refine", "--episodes", "1", "--plants",
                 "minimal", "--out", str(out)]) == 0
    run = out / "ramp_up_10" / "seed-1"
    assert (run / "policy.pt").is_file() and not (run / "refine").exists()
    assert json.loads((out / "replicate.json").read_text())["tasks"]["ramp_up_10"]["rows"][0][
        "chosen"] == str(json.loads((run / "selection.json").read_text())["ranking"][0]["step"])
