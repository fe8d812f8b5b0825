"""The analysis scripts under examples/ on small known inputs."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest
import torch

from agent.checkpoint import export_policy, load_policy, save_checkpoint
from agent.ddpg import DDPG, Actor, DDPGConfig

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


def test_ensemble_means_the_actions_or_takes_the_critics_favourite(tmp_path, capsys):
    ensemble = _load("ensemble_actors")
    torch.manual_seed(0)
    paths = [export_policy(Actor(6, 8, (4, 3)), tmp_path / f"a{i}.pt") for i in range(3)]
    policies = [load_policy(p) for p in paths]
    obs = np.linspace(-0.2, 0.2, 6).astype(np.float32)
    actions = np.stack([p(obs) for p in policies])
    assert np.allclose(ensemble.Ensemble(policies)(obs), actions.mean(axis=0), atol=1e-7)
    agent = DDPG(6, 8, DDPGConfig(hidden=(4, 3)))
    ckpt = save_checkpoint(tmp_path / "checkpoint.pt",
                           {"kind": "ddpg-training", "agent": agent.state_dict()})
    critic = ensemble.load_critic(ckpt, 6, 8)
    with torch.no_grad():
        q = critic(torch.from_numpy(np.repeat(obs[None], 3, 0)), torch.from_numpy(actions))
    best = actions[int(torch.argmax(q))]
    assert np.array_equal(ensemble.Ensemble(policies, critic)(obs), best)
    task = str(EXAMPLES.parent / "scenarios" / "ramp_up_10_minimal.toml")
    out = tmp_path / "report.json"
    assert ensemble.main([task, *map(str, paths), "--mode", "critic", "--critic", str(ckpt),
                          "--episodes", "1", "--time-limit", "0.3", "--out", str(out)]) == 0
    assert json.loads(out.read_text())["mode"] == "critic"
    assert "3 actors (critic): reached the end in 0 / 1" in capsys.readouterr().out
    assert ensemble.main([task, str(paths[0]), "--mode", "critic"]) == 2
    assert "needs --critic" in capsys.readouterr().err
    small = DDPG(3, 1, DDPGConfig(hidden=(4, 3)))
    other = save_checkpoint(tmp_path / "other.pt", {"kind": "ddpg-training",
                                                    "agent": small.state_dict()})
    assert ensemble.main([task, str(paths[0]), "--mode", "critic", "--critic", str(other)]) == 2
    assert "takes 3 observations and 1 actions" in capsys.readouterr().err


def test_gait_use_counts_torques_at_the_limit_by_joint_and_by_tenth(tmp_path, capsys):
    gait = _load("gait_use")
    t = np.arange(0.0, 2.0, 0.01) + 0.05              # an episode that starts at 0.05 s
    since = (t - t[0]) % 1.0
    hip = np.where(since < 0.1, 50.0, 10.0)           # at the limit in each first tenth
    zeros = np.zeros_like(t)
    np.savez(tmp_path / "episode-0.npz", time=t, **{
        "controller.LF.hip.torque": hip, "controller.LF.knee.torque": -50.0 + zeros,
        "plant.body.wx": 1.0 + zeros, "plant.body.wy": zeros, "plant.body.wz": -2.0 + zeros})
    use = gait.torque_use([tmp_path], 50.0, 1.0)
    assert use["episodes"] == 1
    assert use["joints"] == {"LF.hip": pytest.approx(0.1), "LF.knee": 1.0}
    assert use["by_tenth"][0]["at_limit"] == 1.0          # both joints
    assert use["by_tenth"][5]["at_limit"] == 0.5          # the knee only
    assert use["by_tenth"][3]["rates"] == pytest.approx([1.0, 0.0, 2.0])
    assert gait.main(["torques", str(tmp_path / "none")]) == 2
    assert "no episode-*.npz" in capsys.readouterr().err


def test_gait_use_front_shift_moves_only_the_front_toes(tmp_path, capsys):
    gait = _load("gait_use")

    def asks(obs):
        return np.array([0.5, 0.9, -0.2, 0.0, 0.1, 0.2, 0.3, 0.4], dtype=np.float32)

    shifted = gait.FrontShifted(asks, 0.03, (-0.1, 0.1), (-0.13, 0.13))(np.zeros(6))
    xc = 0.13 * shifted[:4]                           # what the widened env makes of it
    assert xc == pytest.approx([0.05, 0.09 + 0.03, -0.02 + 0.03, 0.0], abs=1e-6)
    assert shifted[4:] == pytest.approx([0.1, 0.2, 0.3, 0.4])
    policy = export_policy(Actor(6, 8, (4, 3)), tmp_path / "a.pt")
    task = str(EXAMPLES.parent / "scenarios" / "ramp_up_10_minimal.toml")
    assert gait.main(["actions", str(policy), task, "--episodes", "1", "--time-limit", "0.3",
                      "--front-shift", "0.03"]) == 0
    out = capsys.readouterr().out
    assert "actions over 1 episodes" in out and "reached the end in 0 / 1" in out
    assert gait.main(["actions", str(policy), task, "--front-shift", "0.03",
                      "--wide-by", "0.01"]) == 2
    assert "--wide-by 0.01 m is less than the shift" in capsys.readouterr().err


def _start_report(path: Path, outcomes: dict[int, tuple[bool, str, float, float]],
                  exact: bool, repeat: int | None = None) -> Path:
    """An evaluation.json with one episode per (start: success, reason, end time, drift)."""
    episodes = [{"seed": 10 + s, "start_steps": s, "success": ok, "reason": why,
                 "sim_time": t, "drift": d} for s, (ok, why, t, d) in outcomes.items()]
    if repeat is not None:
        episodes.append({**episodes[repeat], "seed": 99})
    path.mkdir()
    (path / "evaluation.json").write_text(json.dumps(
        {"policy": f"/p/{path.name}.pt", "all_starts": exact, "episode": episodes}))
    return path


def test_start_outcomes_counts_per_start_and_shared_failures(tmp_path, capsys):
    outcomes = _load("start_outcomes")
    goal = (True, "goal", 14.0, 0.01)
    a = _start_report(tmp_path / "a", {0: goal, 1: (False, "yaw", 3.0, 0.0),
                                       2: (False, "roll", 12.0, 0.0), 3: (True, "goal", 15, 0.2)},
                      exact=True)
    b = _start_report(tmp_path / "b", {0: (False, "yaw", 1.0, 0.0), 1: (False, "yaw", 6.0, 0.1),
                                       2: goal, 3: goal}, exact=False, repeat=1)
    assert outcomes.main([str(a), str(b / "evaluation.json")]) == 0
    out = capsys.readouterr().out
    assert "a.pt" in out and "exact: every start" in out
    assert "reached the end 2/4 (0.500), 1 within 0.05 m; failures: 1 yaw, 1 roll" in out
    assert "failures by end time (s; <2, <5, <10, <15, <20, later): [0, 1, 0, 1, 0, 0]" in out
    assert "seeded: 5 episodes, 4 distinct starts" in out     # the repeated start counts once
    assert "failures: 2 yaw" in out
    # a fails from 1, 2; b from 0, 1: one shared; independent: 2 * 2 / 4 = 1.0
    assert "both fail from 1 of 4 starts (independent failures would share 1.0)" in out
    (tmp_path / "old").mkdir()
    (tmp_path / "old" / "evaluation.json").write_text(json.dumps(
        {"episode": [{"seed": 1, "success": True}]}))
    with pytest.raises(SystemExit, match="do not record start_steps"):
        outcomes.main([str(tmp_path / "old")])


def test_training_shares_counts_episodes_per_window(tmp_path, capsys):
    shares = _load("training_shares")
    log = tmp_path / "progress.csv"
    log.write_text("step,episode,episode_reward,eval_reward\n"
                   "10,1,3.0,\n500,,,2.5\n900,2,1.0,\n1000,3,2.9,\n1999,4,3.2,\n2500,5,-0.5,\n")
    rows = shares.shares(shares.episode_returns(tmp_path), 1000, 2.9)
    assert rows == [(0, 2, 0.5, 2.0), (1000, 2, 1.0, pytest.approx(3.05)), (2000, 1, 0.0, -0.5)]
    assert shares.main([str(log), "--window", "1000"]) == 0
    out = capsys.readouterr().out
    assert "        0 |        2 |  0.50 |   2.00" in out
    (tmp_path / "other.csv").write_text("a,b\n1,2\n")
    with pytest.raises(SystemExit, match="is not a training log"):
        shares.main([str(tmp_path / "other.csv")])
    with pytest.raises(SystemExit, match="--window must be >= 1"):
        shares.main([str(log), "--window", "0"])


def test_speed_by_distance_bins_window_speeds(tmp_path, capsys):
    speed = _load("speed_by_distance")
    t = np.arange(0.0, 3.001, 0.01)
    np.savez(tmp_path / "episode-0.npz", time=t, **{"plant.body.x": -0.5 * t})  # down: x < 0
    t1 = np.arange(0.0, 1.501, 0.01)
    np.savez(tmp_path / "episode-1.npz", time=t1, **{"plant.body.x": -0.2 * t1})
    report = {"episode": [{"seed": 0, "success": True}, {"seed": 1, "success": False}]}
    (tmp_path / "evaluation.json").write_text(json.dumps(report))
    rows = speed.window_speeds(t, -0.5 * t, 1.0)
    assert [r[0] for r in rows] == pytest.approx([0.0, 0.5, 1.0])   # three whole windows
    assert [r[1] for r in rows] == pytest.approx([0.5, 0.5, 0.5])
    assert speed.last_speed(t1, -0.2 * t1, 1.0) == pytest.approx(0.2)
    assert speed.main([str(tmp_path), "--bin", "0.4"]) == 0
    out = capsys.readouterr().out
    assert "0.0- 0.4 m:    1 windows, mean 0.500 m/s" in out
    assert "0.4- 0.8 m:    1 windows, mean 0.500 m/s" in out
    assert "last 1 s before each of 1 failures: mean speed 0.200 m/s" in out
    with pytest.raises(SystemExit, match="cannot read"):
        speed.main([str(tmp_path / "none")])


def test_stance_damping_more_d_damps_the_standing_robot_more():
    stance = _load("stance_damping")
    low, high = (stance.step_response(d, "roll", 0.01) for d in (10.0, 20.0))
    # the left toes drop, so the left side rises: positive roll, of about the step / hip width
    assert 0.01 < low["change"] < 0.06 and 0.01 < high["change"] < 0.06
    assert 0.0 < high["overshoot"] < low["overshoot"]
    assert low["zeta"] < high["zeta"] < 1.0
    assert high["max_torque"] <= 50.0 + 1e-9


def test_stance_damping_refuses_a_bad_step(capsys):
    stance = _load("stance_damping")
    with pytest.raises(SystemExit):
        stance.main(["--step", "0.5"])
    assert "--step must be in (0, 0.02] m" in capsys.readouterr().err


SCENARIOS = EXAMPLES.parent / "scenarios"


def test_gain_sweep_evaluates_each_value(tmp_path, capsys):
    sweep = _load("gain_sweep")
    code = sweep.main(["baseline", str(SCENARIOS / "ramp_down_10_minimal.toml"), "--param",
                       "pid.d", "--values", "10", "20", "--episodes", "1", "--time-limit",
                       "0.5", "--out", str(tmp_path)])
    assert code == 0
    rows = [line for line in capsys.readouterr().out.splitlines() if line.startswith("| 1")
            or line.startswith("| 2")]
    assert [r.split(" | ")[0] for r in rows] == ["| 10", "| 20"]
    assert all("0 / 1 = 0.000" in r and "1 time limit" in r for r in rows)
    reports = [json.loads(p.read_text()) for p in tmp_path.glob("evaluate-*/evaluation.json")]
    assert sorted(r["settings"]["controller.pid.d"] for r in reports) == [10.0, 20.0]


def test_gain_sweep_refuses_an_unknown_component(tmp_path, capsys):
    sweep = _load("gain_sweep")
    code = sweep.main(["baseline", str(SCENARIOS / "ramp_down_10_minimal.toml"), "--param",
                       "pid.d", "--values", "10", "--component", "ctrl", "--out", str(tmp_path)])
    assert code == 2
    assert "--set ctrl.pid.d: names no component 'ctrl'; expected one of: plant, controller" \
        in capsys.readouterr().err


def test_leg_loads_carry_the_weight_and_name_bad_input(capsys):
    # the baseline trot on the start platform for 2 s: averaged over whole gait cycles
    # the toes' normal forces carry the robot's weight (vertical momentum balance)
    loads = _load("leg_loads")
    task = EXAMPLES.parent / "scenarios" / "ramp_up_10_minimal_reference.toml"
    total = loads.leg_loads(Path("baseline"), task, seed=0, periods=2, settings={})
    from plant import MinimalPlant

    plant = MinimalPlant()
    weight = plant.params.total_mass * plant.gravity
    carried = float(np.sum(total["force"] / total["n"]))
    assert carried == pytest.approx(weight, rel=0.05)
    assert np.all(total["contact"] > 0) and np.all(np.isfinite(total["slip"]))
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 4 and lines[-1].startswith("all")
    assert loads.main(["baseline", str(task), "--periods", "0"]) == 2
    assert "--periods must be >= 1" in capsys.readouterr().err


def test_sensitivity_check_a_fine_step_keeps_a_tiny_change_tiny(capsys):
    check = _load("sensitivity_check")
    # the minimal plant at 5e-5 s, 1 s of trot: the 1e-9 m change stays within 1e-6 rad
    # (at its default 5e-4 s it grows to about 1e-3 rad in that time; docs/plant.md)
    base = check.trot("minimal", 0.0, 1.0, internal_step=5e-5, rolling_toes=True)
    nudged = check.trot("minimal", check.NUDGE, 1.0, internal_step=5e-5, rolling_toes=True)
    assert np.abs(base - nudged)[:, 3:].max() < 1e-6
    assert np.abs(base[:, 5]).max() > 0.01  # the trot does turn: the check is not vacuous
    assert check.main(["--seconds", "0.5"]) == 0
    out = capsys.readouterr().out
    assert "minimal, internal step 0.0005 s; left hips moved 1e-09 m" in out
    assert out.count(" s  ") == 1


def test_sensitivity_check_refuses_bad_input(capsys):
    check = _load("sensitivity_check")
    for argv, message in ((["--seconds", "0"], "--seconds must be > 0"),
                          (["--internal-step", "-1"], "--internal-step must be > 0"),
                          (["--plant", "exudyn", "--rolling-toes"], "an option of the minimal"),
                          (["--option", "contact_damping=abc"], "NAME=VALUE with a Python"),
                          (["--option", "no_such=1", "--seconds", "0.01"],
                           "not one the minimal plant takes")):
        with pytest.raises(SystemExit):
            check.main(argv)
        assert message in capsys.readouterr().err
