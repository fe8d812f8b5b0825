"""`laelaps sweep`: a policy over every combination of parameter grids, local or on Ray."""

from __future__ import annotations

import contextlib
import csv
import importlib.util
import io
import json
import sys
from pathlib import Path
from typing import Any

import pytest

from laelaps.cli import main
from laelaps.sweep import STAT_COLUMNS, parse_grid, sweep_row

ROOT = Path(__file__).resolve().parents[2]
SCENARIO = ROOT / "scenarios" / "ramp_up_10.toml"
POLICY = str(ROOT / "tests" / "data" / "actor_small_8obs.pt")
GRIDS = ["--grid", "controller.pid.d=10,20", "--grid", "slope=5,10"]
TASK = [str(SCENARIO), "--plant", "minimal", "--time-limit", "1", "--episodes", "2",
        "--no-progress"]


def _sweep(out: Path, *extra: str, policy: str = POLICY) -> tuple[int, str, Path | None]:
    """Run the command; (exit code, stdout, the result folder it printed last)."""
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        code = main(["sweep", policy, *TASK, *GRIDS, "--out", str(out), *extra])
    text = buf.getvalue()
    lines = text.strip().splitlines()
    return code, text, Path(lines[-1]) if code == 0 and lines else None


@pytest.fixture(scope="module")
def local(tmp_path_factory: pytest.TempPathFactory) -> tuple[str, Path, dict[str, Any]]:
    code, text, folder = _sweep(tmp_path_factory.mktemp("local"))
    assert code == 0 and folder is not None
    return text, folder, json.loads((folder / "sweep.json").read_text())


def test_parse_grid_reads_names_and_values():
    assert parse_grid("controller.pid.d=10, 20.5") == ("controller.pid.d", [10, 20.5])
    assert parse_grid("plant.terrain=flat,ramp") == ("plant.terrain", ["flat", "ramp"])
    assert parse_grid("seed=0,100") == ("seed", [0, 100])


def test_sweep_writes_one_row_per_combination(local):
    text, folder, sweep = local
    assert folder.is_dir() and folder.name.startswith("sweep-ramp_up_10-")
    rows = sweep["rows"]
    assert [(r["controller.pid.d"], r["slope"]) for r in rows] == [
        (10, 5), (10, 10), (20, 5), (20, 10)]
    assert sweep["grids"] == {"controller.pid.d": [10, 20], "slope": [5, 10]}
    for row in rows:
        assert list(row) == ["controller.pid.d", "slope", *STAT_COLUMNS]
        assert row["episodes"] == 2 and 0 <= row["successes"] <= 2
        assert row["success_low"] <= row["success_rate"] <= row["success_high"]
        assert row["success_rate"] == row["successes"] / 2
        assert 0 <= row["within_drift"] <= row["successes"]
        assert row["max_torque"] > 0
    # the grid changes the episodes: the gain moves the robot differently
    assert rows[0]["mean_distance"] != rows[2]["mean_distance"]
    with (folder / "sweep.csv").open() as f:
        table = list(csv.DictReader(f))
    assert len(table) == 4 and list(table[0]) == list(rows[0])
    assert [float(r["mean_distance"]) for r in table] == [r["mean_distance"] for r in rows]
    for name in ("sweep-controller.pid.d.png", "sweep-slope.png",
                 "sweep-controller.pid.d-slope.png"):
        assert (folder / name).stat().st_size > 0
    lines = text.strip().splitlines()
    assert lines[0].split()[:2] == ["controller.pid.d", "slope"] and len(lines) == 6


def test_a_row_is_the_evaluation_of_its_settings(local):
    from agent.evaluation import evaluate_policy
    from laelaps.options import preset_overlay
    from laelaps.tasks import scenario_env

    _, env_fn = scenario_env(SCENARIO, 1.0, 0.21,
                             {"controller.pid.d": 20, "plant.ramp_angle_deg": 10},
                             (preset_overlay("plant", "minimal"),))
    report = evaluate_policy(env_fn, POLICY, [1000, 1001])
    row = sweep_row({"controller.pid.d": 20, "slope": 10}, report["episode"])
    assert local[2]["rows"][3] == row


def test_ray_gives_the_same_rows(local, tmp_path):
    if importlib.util.find_spec("ray") is None:
        pytest.skip("Ray is not installed (pip install .[ray])")
    code, _, folder = _sweep(tmp_path, "--ray", "--workers", "2")
    assert code == 0 and folder is not None
    ray_sweep = json.loads((folder / "sweep.json").read_text())
    assert ray_sweep["rows"] == local[2]["rows"]
    assert ray_sweep["backend"].startswith("ray")


def test_ray_missing_is_a_one_line_error(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "ray", None)    # import ray: ImportError
    code, _, _ = _sweep(tmp_path, "--ray")
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "pip install .[ray]" in err[0]
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("grid, words", [("plant.nonsense=1", "nonsense"),
                                         ("slope=a,b", "slope"),
                                         ("controller.pid.d", "NAME=v1,v2")])
def test_a_bad_grid_is_a_one_line_error(grid, words, tmp_path, capsys):
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        code = main(["sweep", "baseline", *TASK, "--grid", grid, "--out", str(tmp_path)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1
    assert err[0].startswith("laelaps: error:") and words in err[0]
    assert not list(tmp_path.iterdir())
