"""`laelaps train` and `laelaps evaluate` end to end on the real (reduced) robot task, briefly."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from laelaps.cli import main

ROOT = Path(__file__).resolve().parents[2]
TASK = [str(ROOT / "scenarios" / "ramp_up_10.toml"), "--plant", "minimal"]
TRAIN = [*TASK, "--no-refine"]     # the recipe's first stage: its refinement runs 2 500 steps
"""The up-ramp task on the fast minimal-coordinate plant (the Exudyn one is tested in
tests/agent)."""
SMALL_ACTOR = str(ROOT / "tests" / "data" / "actor_small_8obs.pt")
"""An untrained actor that observes what the shipped tasks observe."""


def last_line(capsys) -> Path:
    return Path(capsys.readouterr().out.strip().splitlines()[-1])


def test_evaluate_baseline_writes_evaluation_json(tmp_path, capsys):
    code = main(["evaluate", "baseline", *TASK, "--episodes", "1", "--time-limit", "1",
                 "--out", str(tmp_path)])
    assert code == 0
    report = json.loads((last_line(capsys) / "evaluation.json").read_text())
    assert report["episodes"] == 1 and 0.0 <= report["success_rate"] <= 1.0
    low, high = report["success_interval"]
    assert low <= report["success_rate"] <= high and high - low > 0.5  # one episode says little
    ep = report["episode"][0]
    assert ep["reason"] == "time limit" and ep["sim_time"] == pytest.approx(1.0)
    assert ep["failure"] is None                    # the plant's message, when it failed
    assert 0.0 < ep["max_torque"] <= 50.0 + 1e-9  # the controller's torque limit
    assert ep["final_z"] > 0.3  # still standing after a second of trotting


def test_figures_from_an_evaluation_and_a_training_log(tmp_path, capsys):
    assert main(["evaluate", "baseline", *TASK, "--episodes", "1", "--time-limit", "1",
                 "--out", str(tmp_path)]) == 0
    evaluation = last_line(capsys)
    assert (evaluation / "episode-0.npz").is_file()
    run = tmp_path / "train-x"
    run.mkdir()
    (run / "progress.csv").write_text(
        "step,episode,episode_reward,eval_reward\n5,1,0.1,\n10,2,0.2,0.15\n")
    out = tmp_path / "figs"
    assert main(["figures", "--train", str(run), "--eval", f"fixed={evaluation}",
                 "--out", str(out)]) == 0
    names = sorted(p.name for p in out.glob("*.png"))
    assert names == ["com_path.png", "phase_plane.png", "roll_yaw.png", "torques.png",
                     "training_train-x.png"]
    assert main(["figures", "--eval", "nolabel"]) == 2


def test_train_then_evaluate_the_exported_actor(tmp_path, capsys):
    out = tmp_path / "train"
    code = main(["train", *TRAIN, "--steps", "2", "--eval-interval", "2", "--serial",
                 "--time-limit", "1", "--out", str(out)])
    assert code == 0 and last_line(capsys) == out.resolve()
    assert (out / "checkpoint.pt").is_file() and (out / "actor_latest.pt").is_file()
    assert "progress" in (out / "report.html").read_text().lower()   # the training page
    code = main(["evaluate", str(out / "actor_latest.pt"), *TASK, "--episodes", "1",
                 "--time-limit", "1", "--out", str(tmp_path)])
    assert code == 0
    report = json.loads((last_line(capsys) / "evaluation.json").read_text())
    assert report["policy"].endswith("actor_latest.pt")


def test_bad_policy_file_is_one_line_error(tmp_path, capsys):
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a policy")
    assert main(["evaluate", str(bad), *TASK, "--episodes", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("laelaps: error:") and "bad.pt" in err[0]


def test_demo_runs_the_shipped_policy_when_there_is_one(tmp_path, capsys, monkeypatch):
    import shutil

    import torch

    from agent.checkpoint import export_policy
    from agent.ddpg import Actor
    from laelaps.commands import demo

    root = tmp_path / "root"
    (root / "policies").mkdir(parents=True)
    (root / "scenarios").mkdir()
    shutil.copy(ROOT / demo.DEMO_TASK, root / demo.DEMO_TASK)
    shutil.copytree(ROOT / "scenarios" / "plants", root / "scenarios" / "plants")
    torch.manual_seed(0)
    export_policy(Actor(8, 8, (16, 16)), root / demo.DEMO_POLICY)
    monkeypatch.setattr(demo, "ROOT", root)
    monkeypatch.setattr(demo, "DEMO_TIME_LIMIT", 1.0)
    assert main(["demo", "--plant", "minimal", "--out", str(tmp_path / "out")]) == 0
    out = capsys.readouterr().out
    folder = Path(out.strip().splitlines()[-1])
    assert "the shipped policy" in out and (folder / "evaluation.json").is_file()
    assert (folder / "com_path.png").is_file()


def test_train_refines_the_shipped_policy(tmp_path, capsys):
    out = tmp_path / "refine"
    code = main(["train", *TRAIN, "--steps", "1", "--eval-interval", "1", "--serial",
                 "--time-limit", "1", "--init-policy", str(ROOT / "policies" / "ramp_up_10.pt"),
                 "--actor-delay", "5", "--noise-sigma", "0.05", "--out", str(out)])
    assert code == 0
    config = json.loads((out / "config.json").read_text())
    assert config["init_policy"].endswith("ramp_up_10.pt")
    assert config["ddpg"]["actor_delay"] == 5 and config["ddpg"]["ou_sigma"] == 0.05
    resume = ["train", *TRAIN, "--steps", "2", "--eval-interval", "1", "--serial", "--time-limit",
              "1", "--init-policy", str(ROOT / "policies" / "ramp_up_10.pt"), "--actor-delay",
              "5", "--out", str(out), "--resume", "--keep-actors"]
    assert main(resume) == 0                    # keeps its own noise when none is given
    config = json.loads((out / "config.json").read_text())
    assert config["ddpg"]["ou_sigma"] == 0.05 and config["keep_actors"]
    assert (out / "actor_step_000002.pt").is_file()
    resume = [a for a in resume if a not in ("--serial", "--keep-actors")]
    resume[resume.index("--steps") + 1] = "3"
    assert main(resume) == 0                    # a resume keeps the run's serial, kept actors
    config = json.loads((out / "config.json").read_text())
    assert config["keep_actors"] and not config["parallel_eval"]
    assert (out / "actor_step_000003.pt").is_file()


def test_train_takes_replay_and_update_settings_and_keeps_them_on_resume(tmp_path, capsys):
    out = tmp_path / "utd"
    first = ["train", *TRAIN, "--steps", "1", "--eval-interval", "1", "--serial", "--time-limit",
             "1", "--buffer-size", "500", "--batch-size", "64", "--updates-per-step", "3",
             "--seed", "4", "--actor-delay", "2", "--out", str(out)]
    assert main(first) == 0
    own = (500, 64, 3, 4, 2)
    ddpg = json.loads((out / "config.json").read_text())["ddpg"]
    names = ("buffer_size", "batch_size", "updates_per_step", "seed", "actor_delay")
    assert tuple(ddpg[n] for n in names) == own
    resume = ["train", *TRAIN, "--steps", "2", "--serial", "--time-limit", "1", "--out", str(out),
              "--resume"]
    assert main(resume) == 0                    # not given again: the run's own settings
    config = json.loads((out / "config.json").read_text())
    assert tuple(config["ddpg"][n] for n in names) == own and config["eval_interval"] == 1
    assert config["total_steps"] == 2
    assert main(resume[:5] + resume[7:]) == 0   # no --steps: the run's own 2, not 5000
    assert json.loads((out / "config.json").read_text())["total_steps"] == 2
    capsys.readouterr()
    assert main([*resume[:-1], "--buffer-size", "600", "--resume", "--steps", "3"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "buffer_size" in err[0]


@pytest.mark.parametrize("args, match", [
    (["--buffer-size", "0"], "--buffer-size must be >= 1, got 0"),
    (["--batch-size", "-3"], "--batch-size must be >= 1, got -3"),
    (["--updates-per-step", "0"], "--updates-per-step must be >= 1, got 0"),
    (["--buffer-size", "100"], "--batch-size 128 exceeds the replay buffer (100 transitions)"),
    (["--init-policy", "no/such.pt"], "--init-policy: no policy file no/such.pt"),
    (["--actor-delay", "-1"], "--actor-delay must be >= 0"),
    (["--noise-sigma", "-0.1"], "--noise-sigma must be >= 0"),
    (["--tau", "2"], "--tau must be in (0, 1], got 2.0"),
    (["--hidden", "64", "0"], "--hidden must be two positive layer sizes"),
    (["--resume"], "--resume: give the run folder to continue with --out RUN"),
    (["--init-checkpoint", "no/such"], "--init-checkpoint: no checkpoint file or run folder"),
    (["--collectors", "0"], "--collectors must be >= 1, got 0"),
    (["--ray"], "--ray runs the collectors as Ray actors: give --collectors 2 or more"),
    (["--learner", "td3", "--collectors", "2"], "the td3 learner collects with one env"),
])
def test_bad_refine_options_are_one_line_errors(tmp_path, capsys, args, match):
    out = [] if args == ["--resume"] else ["--out", str(tmp_path / "x")]
    assert main(["train", *TRAIN, *out, *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and match in err[0]


def test_evaluate_in_two_processes_gives_the_serial_report(tmp_path, capsys):
    reports = {}
    for workers in ("1", "2"):
        assert main(["evaluate", "baseline", *TASK, "--episodes", "2", "--time-limit", "1",
                     "--workers", workers, "--out", str(tmp_path / workers)]) == 0
        folder = last_line(capsys)
        assert sorted(p.name for p in folder.glob("episode-*.npz")) == ["episode-0.npz",
                                                                       "episode-1.npz"]
        reports[workers] = json.loads((folder / "evaluation.json").read_text())
        for e in reports[workers]["episode"]:
            e.pop("wall_time")
    assert reports["1"] == reports["2"]
    assert main(["evaluate", "baseline", *TASK, "--workers", "0"]) == 2


def overlay(tmp_path: Path, text: str, name: str = "task.toml") -> str:
    """A scenario that extends the up-ramp task with ``text`` (TOML)."""
    path = tmp_path / name
    path.write_text(f'extends = "{ROOT / "scenarios" / "ramp_up_10.toml"}"\n{text}')
    return str(path)


def test_set_changes_a_component_in_every_worker_as_the_scenario_file_would(tmp_path, capsys):
    """``--set controller.pid.d=20`` on the task equals a file that extends it with that
    gain, with two workers too."""
    damped = overlay(tmp_path, '[components.controller]\nparameters = { "pid.d" = 20.0 }\n')
    runs = {"file": [damped, "--plant", "minimal"],
            "set": [*TASK, "--set", "controller.pid.d=20", "--workers", "2"],
            "plain": [*TASK]}
    reports = {}
    for name, args in runs.items():
        assert main(["evaluate", "baseline", *args, "--episodes", "2", "--time-limit", "1",
                     "--out", str(tmp_path / name)]) == 0
        reports[name] = json.loads((last_line(capsys) / "evaluation.json").read_text())
    assert reports["set"]["settings"] == {"controller.pid.d": 20}
    assert reports["file"]["settings"] == {} == reports["plain"]["settings"]

    def outcome(report):
        return [{k: v for k, v in e.items() if k != "wall_time"} for e in report["episode"]]

    assert outcome(reports["set"]) == outcome(reports["file"])
    assert outcome(reports["set"]) != outcome(reports["plain"])
    assert main(["evaluate", "baseline", *TASK, "--set", "controller.pid.d=20", "--set",
                 "controller.pid.d=30", "--out", str(tmp_path)]) == 2
    assert "given twice" in capsys.readouterr().err


def test_a_randomised_task_records_its_draws_and_refuses_the_every_start_rate(tmp_path,
                                                                             capsys):
    task = overlay(tmp_path, '[task.randomize_parameters]\n'
                             '"plant.knee_torque_limit" = [42.0, 50.0]\n')
    assert main(["evaluate", "baseline", task, "--plant", "minimal", "--episodes", "2",
                 "--time-limit", "0.3", "--out", str(tmp_path)]) == 0
    report = json.loads((last_line(capsys) / "evaluation.json").read_text())
    limits = [e["randomized"]["plant.knee_torque_limit"] for e in report["episode"]]
    assert len(set(limits)) == 2 and all(42.0 <= v <= 50.0 for v in limits)
    assert main(["evaluate", "baseline", task, "--plant", "minimal", "--episodes", "all"]) == 2
    assert "also randomises plant.knee_torque_limit per episode" in capsys.readouterr().err


@pytest.mark.parametrize("table, drawn", [
    ("start_yaw = [-0.05, 0.05]\n", "the start yaw"),
    ("obs_latency = [0.0, 0.02]\n", "the sensor latency"),
    ("obs_noise = [0.01, 0, 0, 0, 0, 0, 0, 0]\n", "the sensor noise"),
])
def test_a_task_with_start_or_sensor_draws_refuses_the_every_start_rate(tmp_path, capsys,
                                                                        table, drawn):
    task = overlay(tmp_path, "[task]\n" + table)
    assert main(["evaluate", "baseline", task, "--plant", "minimal", "--episodes", "all"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"also randomises {drawn} per episode" in err[0]


def test_a_run_keeps_its_set_settings_and_a_resume_must_repeat_them(tmp_path, capsys):
    out = tmp_path / "train"
    base = ["train", *TRAIN, "--eval-interval", "2", "--serial", "--time-limit", "1",
            "--out", str(out)]
    assert main([*base, "--steps", "2", "--set", "controller.pid.d=20"]) == 0
    assert json.loads((out / "settings.json").read_text()) == {"controller.pid.d": 20}
    capsys.readouterr()
    assert main([*base, "--steps", "4", "--resume"]) == 2
    err = capsys.readouterr().err
    assert "was trained with --set controller.pid.d=20; give the same settings" in err
    assert main([*base, "--steps", "4", "--resume", "--set", "controller.pid.d=20"]) == 0


def test_the_start_alone_tells_episodes_apart_and_all_runs_each_once(tmp_path, capsys):
    # 0.002 s of jitter at 1 ms: starts 0, 1, 2; six seeds draw some of them twice
    assert main(["evaluate", "baseline", *TASK, "--episodes", "6", "--start-jitter", "0.002",
                 "--time-limit", "0.3", "--out", str(tmp_path / "seeded")]) == 0
    seeded = json.loads((last_line(capsys) / "evaluation.json").read_text())
    by_start: dict[int, set] = {}
    for e in seeded["episode"]:
        by_start.setdefault(e["start_steps"], set()).add((e["reward"], e["final_x"]))
    assert seeded["distinct_starts"] == len(by_start) < 6 and not seeded["all_starts"]
    assert all(len(outcomes) == 1 for outcomes in by_start.values())  # same start, same run
    assert main(["evaluate", "baseline", *TASK, "--episodes", "all", "--start-jitter", "0.002",
                 "--time-limit", "0.3", "--seed", "40", "--workers", "2",
                 "--out", str(tmp_path / "all")]) == 0
    out = capsys.readouterr().out
    assert "exact: all 3 starts" in out
    every = json.loads((Path(out.strip().splitlines()[-1]) / "evaluation.json").read_text())
    assert every["all_starts"] and every["episodes"] == every["distinct_starts"] == 3
    assert [(e["seed"], e["start_steps"]) for e in every["episode"]] == [(40, 0), (41, 1),
                                                                          (42, 2)]
    for e in every["episode"]:
        if e["start_steps"] in by_start:
            assert by_start[e["start_steps"]] == {(e["reward"], e["final_x"])}
    with pytest.raises(SystemExit) as info:
        main(["evaluate", "baseline", *TASK, "--episodes", "most"])
    assert info.value.code == 2
    assert "expected a whole number or 'all', got 'most'" in capsys.readouterr().err


def test_the_scenario_task_table_reaches_training_and_evaluation(tmp_path, capsys):
    from agent.checkpoint import load_policy

    task = overlay(tmp_path, "[task]\nagent_period = 0.5\n")
    out = tmp_path / "train"
    assert main(["train", task, "--plant", "minimal", "--no-refine", "--steps", "2",
                 "--eval-interval", "2",
                 "--serial", "--time-limit", "1", "--out", str(out)]) == 0
    config = json.loads((out / "config.json").read_text())
    policy = load_policy(out / "actor_latest.pt")
    assert policy.obs_dim == 8 and policy.metadata["observation"][-2:] == ["y", "vy"]
    assert main(["evaluate", str(out / "actor_latest.pt"), task, "--plant", "minimal",
                 "--episodes", "1", "--time-limit", "2", "--out", str(tmp_path)]) == 0
    report = json.loads((last_line(capsys) / "evaluation.json").read_text())
    ep = report["episode"][0]
    assert ep["sim_time"] * 2 == pytest.approx(round(ep["sim_time"] * 2))  # 0.5 s steps
    assert config["total_steps"] == 2
    assert main(["evaluate", str(out / "actor_latest.pt"), task, "--plant", "minimal",
                 "--episodes", "1", "--out", str(tmp_path)]) == 0
    assert json.loads((last_line(capsys) / "evaluation.json").read_text())["time_limit"] == 60.0


def test_a_policy_that_does_not_fit_the_task_is_a_one_line_error(tmp_path, capsys):
    six = str(ROOT / "tests" / "data" / "actor_small_6obs.pt")
    assert main(["evaluate", six, *TASK, "--episodes", "1", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "observes 6 values; this task observes roll" in err[0]
    assert "[task] observe" in err[0]
    fast = overlay(tmp_path, "[task]\nagent_period = 0.5\n")
    shipped = str(ROOT / "policies" / "ramp_up_10.pt")
    assert main(["evaluate", shipped, fast, "--episodes", "1", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "acts every 1 s; this task's agent period is 0.5 s" in err[0]


def test_a_policy_alone_runs_on_the_task_its_card_names(tmp_path, capsys):
    shipped = str(ROOT / "policies" / "ramp_down_10.pt")
    assert main(["evaluate", shipped, "--plant", "minimal", "--episodes", "1",
                 "--time-limit", "1", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "on ramp_down_10:" in out
    report = json.loads((Path(out.strip().splitlines()[-1]) / "evaluation.json").read_text())
    assert report["scenario"] == str(ROOT / "scenarios" / "ramp_down_10.toml")
    assert main(["evaluate", SMALL_ACTOR, "--episodes", "1", "--out", str(tmp_path)]) == 2
    assert "has no card naming its task: give a SCENARIO" in capsys.readouterr().err
    assert main(["evaluate", "baseline", "--out", str(tmp_path)]) == 2


# (policy, task, least ends of 5, least of those within 0.05 m) on the minimal plant. The
# trot is sensitive to round-off on that plant (docs/plant.md, "Conditioning"): a single
# episode moves with the CPU the numbers are computed on, so each policy is held to a
# count over seeds 0-4 that its rate on the held-out seeds 1000-1019 (docs/results.md,
# the minimal plant's rows) meets with a chance of 97 % or more on any machine.
SHIPPED = [
    ("ramp_up_10", "ramp_up_10", 4, 1),      # 20/20, 13 within
    ("ramp_up_10", "ramp_up_15", 4, 0),      # 20/20, 7 within
    ("ramp_down_10", "ramp_down_10", 3, 1),  # 19/20, 13 within
]


@pytest.mark.parametrize("policy, task, ends, within", SHIPPED,
                         ids=[f"{p}-on-{t}" for p, t, _, _ in SHIPPED])
def test_the_shipped_policies_reach_the_end(tmp_path, capsys, policy, task, ends, within):
    assert main(["evaluate", str(ROOT / "policies" / f"{policy}.pt"),
                 str(ROOT / "scenarios" / f"{task}.toml"), "--plant", "minimal",
                 "--episodes", "5", "--seed", "0", "--out", str(tmp_path)]) == 0
    episodes = json.loads((last_line(capsys) / "evaluation.json").read_text())["episode"]
    goals = [ep for ep in episodes if ep["success"] and ep["reason"] == "goal"]
    assert len(goals) >= ends, [(ep["seed"], ep["reason"]) for ep in episodes]
    assert all(ep["sim_time"] < 40.0 for ep in goals)  # held out: 17 s at most
    assert sum(abs(ep["drift"]) <= 0.05 for ep in goals) >= within
    assert all(ep["max_torque"] <= 50.0 + 1e-9 for ep in episodes)


def test_a_killed_training_stops_as_on_ctrl_c_without_a_traceback(tmp_path):
    """SIGTERM to a training that evaluates in a second process: one line, exit 130,
    and the evaluation process gone quietly."""
    out, log = tmp_path / "run", tmp_path / "stderr.txt"
    with open(log, "w") as stderr:       # a file, not a pipe: nothing can block on it
        proc = subprocess.Popen(
            [sys.executable, "-m", "laelaps", "train", *TRAIN, "--out", str(out), "--steps",
             "100000", "--eval-interval", "5", "--time-limit", "3", "--seed", "1"],
            stdout=subprocess.DEVNULL, stderr=stderr, cwd=ROOT,
            env={**os.environ, "PYTHONWARNINGS": "ignore"})
        deadline = time.monotonic() + 240
        while not (out / "checkpoint.pt").is_file():    # past the first evaluation
            assert proc.poll() is None, log.read_text()
            assert time.monotonic() < deadline, "no checkpoint within 240 s"
            time.sleep(0.5)
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=120)
    err = log.read_text()
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "Error" not in err, err
    assert err.strip().splitlines()[-1] == "laelaps: interrupted"


def test_a_killed_exudyn_episode_is_an_interruption_not_a_plant_failure(tmp_path):
    """SIGTERM while Exudyn integrates a step: the solver stops short, and the step is
    reported as the interruption it is (one line, exit 130), not recorded as a plant
    failure of a finished episode."""
    out, log = tmp_path / "eval", tmp_path / "stderr.txt"
    with open(log, "w") as stderr:
        proc = subprocess.Popen(
            [sys.executable, "-m", "laelaps", "evaluate", SMALL_ACTOR,
             str(ROOT / "scenarios" / "ramp_up_10.toml"), "--episodes", "1",
             "--time-limit", "30", "--no-progress", "--out", str(out)],
            stdout=subprocess.DEVNULL, stderr=stderr, cwd=ROOT,
            env={**os.environ, "PYTHONWARNINGS": "ignore", "MPLBACKEND": "Agg"})
        deadline = time.monotonic() + 240
        while not list(out.glob("evaluate-*/request.json")):     # the episode has begun
            assert proc.poll() is None, log.read_text()
            assert time.monotonic() < deadline, "no evaluation folder within 240 s"
            time.sleep(0.2)
        time.sleep(4.0)                    # into the steps (building the plant: ~1 s)
        assert proc.poll() is None, log.read_text()
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=120)
    err = log.read_text()
    assert proc.returncode == 130, err
    assert err.strip().splitlines() == ["laelaps: interrupted"], err
    assert not list(out.glob("evaluate-*/episode-*.json"))     # no episode recorded


def _records(folder: Path) -> list[dict]:
    report = json.loads((folder / "evaluation.json").read_text())
    return [{k: v for k, v in e.items() if k != "wall_time"} for e in report["episode"]]


def test_a_killed_evaluation_keeps_its_episodes_and_resumes_to_the_same_report(tmp_path, capsys):
    argv = ["evaluate", SMALL_ACTOR, *TASK, "--episodes", "4", "--seed", "3", "--time-limit",
            "1", "--no-progress"]
    assert main([*argv, "--out", str(tmp_path / "whole")]) == 0
    whole = last_line(capsys)
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"}
    killed = subprocess.Popen([sys.executable, "-m", "laelaps", *argv, "--out",
                               str(tmp_path / "killed")], cwd=ROOT, env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and killed.poll() is None:
        folders = list((tmp_path / "killed").glob("evaluate-*"))
        if folders and len(list(folders[0].glob("episode-*.json"))) >= 2:
            break
        time.sleep(0.02)
    killed.send_signal(signal.SIGKILL)
    killed.wait()
    folder, = (tmp_path / "killed").glob("evaluate-*")
    kept = {p.name: p.stat().st_mtime_ns for p in folder.glob("episode-*.json")}
    assert 2 <= len(kept) < 4 and not (folder / "evaluation.json").exists()
    assert not list(folder.glob("*.tmp")) and not list(folder.glob(".*.tmp"))
    assert main([*argv, "--resume", str(folder)]) == 0
    assert last_line(capsys) == folder
    assert {p: folder.joinpath(p).stat().st_mtime_ns for p in kept} == kept  # not rerun
    assert _records(folder) == _records(whole)
    assert sorted(p.name for p in folder.glob("episode-*.json")) == [
        f"episode-{s}.json" for s in range(3, 7)]


@pytest.mark.parametrize("change, fragment", [
    (["--episodes", "3", "--time-limit", "1"], "that evaluation's seeds was 2 seeds from 0"),
    (["--episodes", "2", "--time-limit", "0.5"], "that evaluation's time_limit was 1.0"),
    (["--episodes", "2", "--time-limit", "1", "--set", "plant.knee_torque_limit=40"],
     "that evaluation's settings"),
])
def test_resuming_another_request_is_a_one_line_error(tmp_path, capsys, change, fragment):
    base = ["evaluate", "baseline", *TASK, "--no-progress"]
    assert main([*base, "--episodes", "2", "--time-limit", "1", "--out", str(tmp_path)]) == 0
    folder = last_line(capsys)
    assert main([*base, *change, "--resume", str(folder)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and fragment in err[0] and str(folder) in err[0]


def test_resume_needs_an_evaluation_folder(tmp_path, capsys):
    assert main(["evaluate", "baseline", *TASK, "--episodes", "1", "--resume",
                 str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no request.json there" in err[0]
