"""The scenario's ``[train]`` table: checked in one line per mistake, and run by `laelaps train`."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from laelaps.cli import main
from laelaps.options import CliError
from laelaps.recipe import POLICY_NAME, Recipe, Selection
from laelaps.training import recipe_of

ROOT = Path(__file__).resolve().parents[2]


def test_the_shipped_tasks_carry_the_recipe():
    up = recipe_of(ROOT / "scenarios" / "ramp_up_10.toml")
    down = recipe_of(ROOT / "scenarios" / "ramp_down_10.toml")   # extends the up-ramp task
    assert up == down
    assert up.plant == "minimal" and up.steps == 6_000 and up.task["w_drift"] == 5.0
    assert up.task["fall_penalty"] == 1.0
    assert up.select == Selection(last=6, episodes=10, seed=100)
    assert not set(up.select.seeds()) & set(range(1000, 1020))   # apart from the reported
    refine = up.refine       # the drift stage, from the first stage's choice and critic
    assert refine.critic == "first-stage" and refine.steps == 2_500
    assert refine.task == {"w_drift": 10.0}
    assert refine.ddpg == {"actor_delay": 500, "ou_sigma": 0.1}
    assert refine.select == Selection(last=6, episodes=20, seed=100)
    assert not set(refine.select.seeds()) & set(range(1000, 1020))


@pytest.mark.parametrize("table, match", [
    ({"stpes": 3}, "[train] stpes: got 'stpes', expected one of the keys"),
    ({"steps": 0}, "[train] steps: got 0, expected a whole number of agent steps >= 1"),
    ({"steps": 2.5}, "[train] steps: got 2.5"),
    ({"plant": 3}, "[train] plant: got 3, expected a preset name"),
    ({"ddpg": {"actor_rate": 1e-3}}, "[train] ddpg.actor_rate: got 'actor_rate', expected a "
                                     "DDPG setting"),
    ({"ddpg": 3}, "[train] ddpg: got 3, expected a table"),
    ({"select": {"episodes": 0}}, "[train] select.episodes: got 0, expected a whole number >= 1"),
    ({"select": {"rank_by": "luck"}}, "[train] select.rank_by: got 'luck'"),
    ({"select": {"drift_limit": -1}}, "[train] select.drift_limit: got -1"),
    ({"select": {"lats": 2}}, "[train] select.lats: got 'lats', expected one of last"),
    ({"refine": {"eval_interval": 2}}, "[train] refine.steps: got None, expected the "
                                       "refinement stage's agent steps"),
    ({"refine": {"steps": 2, "plant": "minimal"}}, "[train] refine.plant: got 'plant', "
                                                   "expected one of the keys steps"),
    ({"refine": {"steps": 2, "ddpg": {"sigma": 1}}}, "[train] refine.ddpg.sigma"),
    ({"refine": 3}, "[train] refine: got 3, expected a table"),
])
def test_a_bad_recipe_is_a_one_line_error(table, match):
    with pytest.raises(CliError) as err:
        Recipe.from_table(table, "task.toml")
    message = str(err.value)
    assert message.startswith("task.toml: ") and match in message and "\n" not in message


def test_a_bad_recipe_in_a_file_stops_train_in_one_line(tmp_path, capsys):
    task = tmp_path / "task.toml"
    task.write_text(f'extends = "{ROOT / "scenarios" / "ramp_up_10.toml"}"\n'
                    "[train.ddpg]\ntua = 0.1\n")
    assert main(["train", str(task), "--steps", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "[train] ddpg.tua" in err[0]


def test_train_runs_the_recipe_and_a_flag_wins(tmp_path, capsys):
    """The table's plant, training-only task changes, DDPG settings and the choice of the
    policy, all from the file; --steps from the command line."""
    task = tmp_path / "task.toml"
    task.write_text(f'extends = "{ROOT / "scenarios" / "ramp_up_10.toml"}"\n'
                    "[train]\nsteps = 500\neval_interval = 2\n"
                    "[train.ddpg]\ntau = 0.01\nbuffer_size = 600\n"
                    "[train.select]\nlast = 2\nepisodes = 1\nseed = 7\n")
    out = tmp_path / "run"
    assert main(["train", str(task), "--steps", "4", "--time-limit", "1", "--serial",
                 "--no-refine",
                 "--seed", "3", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "recipe of" in printed and "plant minimal" in printed
    config = json.loads((out / "config.json").read_text())
    assert config["total_steps"] == 4 and config["eval_interval"] == 2
    assert config["ddpg"]["tau"] == 0.01 and config["ddpg"]["buffer_size"] == 600
    assert config["ddpg"]["seed"] == 3 and config["ddpg"]["actor_lr"] == 1e-4  # the paper's
    assert config["keep_actors"]                  # the choice needs the kept actors
    selection = json.loads((out / "selection.json").read_text())
    assert [r["step"] for r in sorted(selection["ranking"], key=lambda r: r["step"])] == [2, 4]
    assert selection["seeds"] == [7]
    # the choice runs the file's own task on the training plant: not the training weights
    assert selection["task"]["w_drift"] == 2.0 and not selection["task"]["randomize_parameters"]
    assert any("minimal" in str(o) for o in selection["overlays"])
    chosen = selection["ranking"][0]["actor"]
    assert (out / POLICY_NAME).read_bytes() == Path(chosen).read_bytes()


REFINED = ("[train]\nsteps = 4\neval_interval = 2\n"
           "[train.ddpg]\nbuffer_size = 600\n"
           "[train.select]\nlast = 2\nepisodes = 1\nseed = 7\n"
           "[train.refine]\nsteps = 500\neval_interval = 1\n"
           "[train.refine.task]\nw_drift = 9.0\n"
           "[train.refine.ddpg]\nactor_delay = 3\nou_sigma = 0.05\n"
           "[train.refine.select]\nlast = 3\nepisodes = 1\nseed = 8\n")


def test_a_refinement_stage_starts_from_the_first_choice_and_ships_its_own(tmp_path, capsys):
    task = tmp_path / "task.toml"
    task.write_text(f'extends = "{ROOT / "scenarios" / "ramp_up_10.toml"}"\n' + REFINED)
    out = tmp_path / "run"
    assert main(["train", str(task), "--refine-steps", "3", "--time-limit", "1", "--serial",
                 "--seed", "3", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "then a refinement stage of 500 steps" in printed
    # critic = "first-stage" comes with the shipped task this file extends
    assert ("refinement stage: 3 steps from stage-1.pt and the first stage's critic, task "
            "w_drift = 9.0") in printed
    first = json.loads((out / "selection.json").read_text())
    assert (out / "stage-1.pt").read_bytes() == Path(first["ranking"][0]["actor"]).read_bytes()
    config = json.loads((out / "refine" / "config.json").read_text())
    assert config["total_steps"] == 3 and config["eval_interval"] == 1
    assert config["init_policy"] == str(out / "stage-1.pt") and config["keep_actors"]
    assert config["ddpg"]["actor_delay"] == 3 and config["ddpg"]["ou_sigma"] == 0.05
    assert config["ddpg"]["buffer_size"] == 600 and config["ddpg"]["seed"] == 3  # stage 1's
    second = json.loads((out / "refine" / "selection.json").read_text())
    # the stage's kept actors and its start (step 0), on the stage's own seeds
    assert sorted(r["step"] for r in second["ranking"]) == [0, 1, 2, 3]
    assert second["seeds"] == [8]
    start = next(r for r in second["ranking"] if r["step"] == 0)
    assert Path(start["actor"]) == out / "stage-1.pt"
    assert second["task"]["w_drift"] == 2.0     # the choice runs the file's own task
    assert (out / POLICY_NAME).read_bytes() == Path(second["ranking"][0]["actor"]).read_bytes()
    # resuming the finished recipe trains nothing more and chooses the same
    assert main(["train", str(task), "--resume", "--time-limit", "1", "--out", str(out)]) == 0
    assert (out / POLICY_NAME).read_bytes() == Path(second["ranking"][0]["actor"]).read_bytes()
    assert json.loads((out / "refine" / "config.json").read_text())["total_steps"] == 3


def test_no_refine_ships_the_first_stages_choice(tmp_path, capsys):
    task = tmp_path / "task.toml"
    task.write_text(f'extends = "{ROOT / "scenarios" / "ramp_up_10.toml"}"\n' + REFINED)
    out = tmp_path / "run"
    assert main(["train", str(task), "--no-refine", "--time-limit", "1", "--serial",
                 "--out", str(out)]) == 0
    assert (out / POLICY_NAME).is_file() and not (out / "refine").exists()
    assert not (out / "stage-1.pt").exists()


def test_select_episodes_zero_skips_the_choice(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["train", str(ROOT / "scenarios" / "ramp_up_10.toml"), "--steps", "2",
                 "--eval-interval", "1", "--time-limit", "1", "--serial", "--select-episodes",
                 "0", "--out", str(out)]) == 0
    assert not (out / POLICY_NAME).exists() and not (out / "selection.json").exists()


def test_another_learner_trains_on_the_recipe_and_its_choice_works_alike(tmp_path, capsys):
    """--learner td3: Stable-Baselines3 on the same env and settings; the run's kept
    actors are ranked and the chosen one is policy.pt, as with our DDPG."""
    pytest.importorskip("stable_baselines3")
    out = tmp_path / "td3"
    assert main(["train", str(ROOT / "scenarios" / "ramp_up_10.toml"), "--learner", "td3",
                 "--steps", "4", "--eval-interval", "2", "--warmup", "2", "--batch-size", "2",
                 "--hidden", "16", "16", "--time-limit", "1", "--serial", "--select-episodes",
                 "1", "--out", str(out)]) == 0
    config = json.loads((out / "config.json").read_text())
    assert config["learner"] == "td3" and config["ddpg"]["hidden"] == [16, 16]
    assert (out / POLICY_NAME).is_file()
    assert main(["train", str(ROOT / "scenarios" / "ramp_up_10.toml"), "--learner", "sac",
                 "--init-policy", str(out / POLICY_NAME), "--steps", "1"]) == 2
    assert "starts from scratch" in capsys.readouterr().err


def test_no_recipe_trains_on_the_files_own_task_with_the_papers_settings(tmp_path, capsys):
    out = tmp_path / "plain"
    assert main(["train", str(ROOT / "scenarios" / "ramp_up_10.toml"), "--no-recipe",
                 "--plant", "minimal", "--steps", "2", "--eval-interval", "1", "--time-limit",
                 "1", "--serial", "--out", str(out)]) == 0
    assert "recipe of" not in capsys.readouterr().out
    config = json.loads((out / "config.json").read_text())
    assert not config["keep_actors"] and not (out / POLICY_NAME).exists()
    assert config["ddpg"]["tau"] == 0.001


def test_a_refinement_stage_may_start_from_the_first_stages_critic(tmp_path, capsys):
    """critic = "first-stage": the stage's critic and targets are the first stage's
    trained ones (the first stage takes gradient steps, the stage none within its
    warm-up, so they stay equal), where the default starts a fresh critic; a value other
    than the two is a one-line error."""
    import torch

    from agent.checkpoint import load_checkpoint

    def recipe(critic: str) -> str:
        return (f'extends = "{ROOT / "scenarios" / "ramp_up_10.toml"}"\n'
                "[train]\nsteps = 6\neval_interval = 3\n"
                "[train.ddpg]\nbuffer_size = 600\nwarmup = 2\nbatch_size = 2\n"
                "[train.select]\nlast = 1\nepisodes = 1\nseed = 7\n"
                f'[train.refine]\nsteps = 2\ncritic = "{critic}"\n'
                "[train.refine.ddpg]\nwarmup = 100\n")

    same = {}
    for critic in ("first-stage", "fresh"):
        task = tmp_path / f"{critic}.toml"
        task.write_text(recipe(critic))
        out = tmp_path / critic
        assert main(["train", str(task), "--time-limit", "1", "--serial", "--out",
                     str(out)]) == 0
        printed = capsys.readouterr().out
        assert ("and the first stage's critic" in printed) == (critic == "first-stage")
        config = json.loads((out / "refine" / "config.json").read_text())
        assert config["init_checkpoint"] == (str(out) if critic == "first-stage" else None)
        first, second = (load_checkpoint(p / "checkpoint.pt")["agent"]
                         for p in (out, out / "refine"))
        same[critic] = all(torch.equal(first[net][k], second[net][k])
                           for net in ("critic", "critic_target") for k in first[net])
    assert same == {"first-stage": True, "fresh": False}
    bad = tmp_path / "bad.toml"
    bad.write_text(recipe("old"))
    assert main(["train", str(bad), "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and '[train] refine.critic: got \'old\', expected "fresh" or' in err[0]


def test_a_refinement_keeps_its_start_unless_an_actor_beats_it(tmp_path, capsys):
    """Kept actors that do exactly as the start does (the same weights) tie with it on
    every seed: the start, ranked first among equals, is the choice."""
    from laelaps.tasks import scenario_env
    from laelaps.training import choose_policy

    actor = ROOT / "tests" / "data" / "actor_small_8obs.pt"
    run = tmp_path / "refine"
    run.mkdir()
    for step in (250, 500):
        (run / f"actor_step_{step:06d}.pt").write_bytes(actor.read_bytes())
    start = tmp_path / "stage-1.pt"
    start.write_bytes(actor.read_bytes())
    scenario = ROOT / "scenarios" / "ramp_up_10.toml"
    _, env_fn = scenario_env(scenario, 1.0, None, {}, ())
    chosen = choose_policy(run, scenario, env_fn, Selection(last=2, episodes=2, seed=3),
                           into=tmp_path, start=start)
    table = json.loads((run / "selection.json").read_text())
    assert [r["step"] for r in table["ranking"]] == [0, 250, 500]
    assert "chosen: the start, unchanged" in capsys.readouterr().out
    assert chosen == tmp_path / POLICY_NAME and chosen.read_bytes() == actor.read_bytes()
