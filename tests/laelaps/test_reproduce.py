"""`laelaps results`: the evaluation plan, its reuse of finished entries, its tables; and
the shipped policies' cards, which it writes."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from agent.cards import PolicyCard, card_of, read_card
from agent.checkpoint import load_policy
from laelaps.cli import main
from laelaps.reproduce import PLAN, REPORT_SEEDS

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = sorted((ROOT / "policies").glob("*.pt"))


def test_the_plan_reports_every_shipped_policy_on_held_out_seeds():
    assert {e.policy for e in PLAN} == {p.stem for p in SHIPPED} | {"baseline"}
    assert REPORT_SEEDS[0] >= 1000   # selection used seeds below 1000
    for path in SHIPPED:
        card = read_card(path.with_suffix(".toml"))
        assert {e.task for e in PLAN if e.policy == card.name} == set(card.tasks())


@pytest.mark.parametrize("path", SHIPPED, ids=[p.stem for p in SHIPPED])
def test_a_shipped_policy_carries_its_card_and_its_card_its_measured_figures(path):
    card = read_card(path.with_suffix(".toml"))
    assert card_of(load_policy(path).metadata, str(path)) == card
    assert (ROOT / "scenarios" / f"{card.task}.toml").is_file()
    assert card.training["stages"] and card.training["selection"]
    plants = {(e["task"], e["plant"]) for e in card.evaluation}
    assert {(card.task, "exudyn"), (card.task, "minimal")} <= plants
    for e in card.evaluation:
        assert e["seeds"][0] == REPORT_SEEDS[0]
        lo, hi = e["success_interval"]
        assert lo <= e["successes"] / e["episodes"] <= hi
        assert e["max_torque"] <= 50.0 + 1e-9


@pytest.mark.parametrize("path", SHIPPED, ids=[p.stem for p in SHIPPED])
def test_a_shipped_policy_names_the_one_command_that_retrains_it(path):
    """The card's ``retrain`` is ``laelaps train`` on the card's own task with one seed
    (the file's recipe does the rest), and that seed is the run its ``runs`` call this
    policy."""
    import shlex

    from cosim.scenario import read_scenario
    from laelaps.cli import build_parser

    card = read_card(path.with_suffix(".toml"))
    words = shlex.split(card.training["retrain"])
    assert words[:2] == ["laelaps", "train"]
    args = build_parser().parse_args(words[1:])
    assert Path(args.scenario) == Path("scenarios") / f"{card.task}.toml"
    recipe = read_scenario(ROOT / args.scenario).train
    assert recipe["steps"] and recipe["select"] and recipe["refine"]["steps"]
    mine = [r for r in card.training["runs"] if "(this policy)" in r]
    seed = int(words[words.index("--seed") + 1])
    assert len(mine) == 1 and mine[0].startswith(f"seed {seed} ")


def test_a_card_with_a_missing_key_is_a_one_line_error(tmp_path):
    from agent.cards import CardError

    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\ntask = "ramp_up_10"\n')
    with pytest.raises(CardError, match="missing observation, agent_period, summary"):
        read_card(bad)
    with pytest.raises(CardError, match="agent_period must be a number > 0"):
        PolicyCard.from_dict({"name": "x", "task": "t", "observation": ["roll"],
                              "agent_period": 0, "summary": "s"})


def test_results_reuses_finished_entries_and_writes_tables_and_figures(tmp_path, capsys):
    entry = next(e for e in PLAN if e.label == "ramp_up_10-baseline-minimal")
    assert main(["evaluate", "baseline", str(ROOT / "scenarios" / f"{entry.task}.toml"),
                 "--plant", "minimal", "--episodes", "2", "--seed", str(REPORT_SEEDS[0]),
                 "--time-limit", "0.5", "--no-progress", "--out", str(tmp_path / "e")]) == 0
    folder = Path(capsys.readouterr().out.strip().splitlines()[-1])
    out = tmp_path / "results"
    shutil.copytree(folder, out / entry.label / folder.name)
    assert main(["results", "--out", str(out), "--only", entry.label]) == 0
    printed = capsys.readouterr().out
    assert "| baseline | minimal | 1000-1001 | 0/2" in printed   # reused, not re-run
    figures = json.loads((out / "results.json").read_text())[entry.label]
    assert figures["episodes"] == 2 and figures["successes"] == 0
    assert "### ramp_up_10" in (out / "tables.md").read_text()
    assert (out / "figures" / "ramp_up_10" / "com_path.png").is_file()
    assert main(["results", "--out", str(out), "--only", "nothing"]) == 2
    assert "no entry of the plan matches" in capsys.readouterr().err
