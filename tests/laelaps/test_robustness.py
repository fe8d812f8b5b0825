"""`laelaps robustness`: the three sweeps, their tables and heat maps, on the minimal plant."""

from __future__ import annotations

import json
from pathlib import Path

from laelaps import robustness
from laelaps.cli import main
from laelaps.options import preset_overlay

ROOT = Path(__file__).resolve().parents[2]
TASK = ROOT / "scenarios" / "ramp_up_10.toml"
TINY = {robustness.SLOPE: [0.0, 10.0], robustness.PAYLOAD: [0.0, 5.0],
        robustness.FRICTION: [0.8, 1.2]}


def test_three_sweeps_of_two_quantities_each_set_what_they_name():
    result = robustness.run_robustness("baseline", TASK, TINY, 1, seed=3,
                                       overlays=(preset_overlay("plant", "minimal"),),
                                       time_limit=1.0)
    assert [s["pair"] for s in result["sweeps"]] == [list(p) for p in robustness.PAIRS]
    for sweep in result["sweeps"]:
        a, b = sweep["pair"]
        assert {(r[a], r[b]) for r in sweep["rows"]} == {(x, y) for x in TINY[a]
                                                          for y in TINY[b]}
        assert all(r["episodes"] == 1 for r in sweep["rows"])
    by_payload = {r[robustness.PAYLOAD]: r for r in result["sweeps"][0]["rows"]
                  if r["slope"] == 10.0}
    # 5 kg on the trunk changes the episode (same seed, same start)
    assert by_payload[0.0]["mean_distance"] != by_payload[5.0]["mean_distance"]
    text = robustness.markdown(result)
    assert "slope, deg x payload, kg" in text and "| 5 | " in text


def test_the_command_writes_tables_and_heat_maps(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(robustness, "COARSE", TINY)
    assert main(["robustness", "baseline", str(TASK), "--plant", "minimal", "--coarse",
                 "--episodes", "1", "--time-limit", "0.5", "--no-progress", "--out",
                 str(tmp_path)]) == 0
    folder = Path(capsys.readouterr().out.strip().splitlines()[-1])
    result = json.loads((folder / "robustness.json").read_text())
    assert result["grids"] == TINY and len(result["sweeps"]) == 3 and result["wall_s"] > 0
    assert (folder / "robustness.md").read_text().startswith("# Robustness of baseline")
    maps = sorted(p.name for p in folder.glob("robustness-*.png"))
    assert maps == sorted(f"robustness-{a.rsplit('.', 1)[-1]}-{b.rsplit('.', 1)[-1]}-{k}.png"
                          for a, b in robustness.PAIRS for k in ("success", "drift"))


def test_bad_episodes_is_one_line(tmp_path, capsys):
    assert main(["robustness", "baseline", str(TASK), "--episodes", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--episodes must be >= 1" in err[0]
