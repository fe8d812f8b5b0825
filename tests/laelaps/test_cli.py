"""`laelaps run` / `laelaps demo`: result folders, summaries checked by hand, one-line errors."""

from __future__ import annotations

import json
import math
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cosim.scenario import read_scenario
from laelaps import cli, options

ROOT = Path(__file__).resolve().parents[2]
COMPONENTS = "tests.laelaps.components"

WALK = f"""
[simulation]
step_size = 0.01
stop_time = 2.0

[components.plant]
type = "{COMPONENTS}:Walker"
options = {{ ramp_angle_deg = 10.0 }}
parameters = {{ vx = 0.5, vy = -0.02, roll_amp = 0.1 }}

[components.controller]
type = "{COMPONENTS}:Driver"
parameters = {{ amplitude = 12.0 }}

[[connect]]
from = "controller"
to = "plant"

[record]
variables = ["plant.body.*", "*.torque"]

[[plots]]
title = "Body position"
variables = ["plant.body.x", "plant.body.y"]

[[plots]]
title = "Torque"
variables = ["controller.LF.hip.torque"]
"""


def scenario(tmp_path: Path, text: str = WALK, name: str = "walk.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def run(capsys, *argv: str) -> tuple[int, list[str], str]:
    code = cli.main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out.splitlines(), err


def test_run_writes_the_whole_result_folder(tmp_path, capsys):
    code, out, err = run(capsys, "run", scenario(tmp_path), "--out", tmp_path / "runs")
    assert code == 0, err
    folder = Path(out[-1])
    assert folder.parent == (tmp_path / "runs").resolve()
    assert re.fullmatch(r"walk-\d{8}-\d{6}", folder.name)
    assert sorted(p.name for p in folder.iterdir()) == [
        "body-position.png", "report.html", "scenario.toml", "signals.csv", "signals.npz",
        "summary.json", "torque.png"]

    summary = json.loads((folder / "summary.json").read_text())
    # the body moves 0.5 m/s for 2 s along x on a 10 degree ramp: 1 m / cos(10 deg)
    assert summary["distance"] == pytest.approx(1.0 / math.cos(math.radians(10.0)), rel=1e-12)
    assert summary["drift"] == pytest.approx(0.04, rel=1e-12)
    assert summary["max_roll"] == pytest.approx(0.1, rel=1e-12)  # sin(2 pi t) = 1 at t = 0.25
    assert summary["max_pitch"] == 0.0 and summary["max_yaw"] == 0.0
    assert summary["max_torque"] == pytest.approx(12.0, rel=1e-12)
    assert summary["sim_time"] == pytest.approx(2.0)
    assert summary["realtime_factor"] == pytest.approx(2.0 / summary["wall_time"])
    assert summary["status"] == "completed" and summary["error"] is None

    signals = np.load(folder / "signals.npz")
    np.testing.assert_allclose(signals["time"], np.linspace(0.0, 2.0, 201), atol=1e-12)
    np.testing.assert_allclose(signals["plant.body.x"], 0.5 * signals["time"], atol=1e-12)
    header = (folder / "signals.csv").read_text().splitlines()[0].split(",")
    assert header[0] == "time" and "controller.LF.hip.torque" in header
    for png in ("body-position.png", "torque.png"):
        assert (folder / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

    resolved = read_scenario(folder / "scenario.toml")
    assert resolved.components["plant"].parameters["vx"] == 0.5
    assert resolved.connections == (("controller.LF.hip.torque", "plant.LF.hip.torque"),)
    assert resolved.stop_time == 2.0 and resolved.algorithm == "gauss-seidel"
    assert "distance" in out[-3] or any("distance" in line for line in out[:-1])


def test_without_plots_a_default_plot_and_without_ramp_the_hypotenuse(tmp_path, capsys):
    text = (WALK.split("[[plots]]")[0]
            .replace("options = { ramp_angle_deg = 10.0 }", "")
            .replace("roll_amp = 0.1", "vz = 0.375"))
    code, out, _ = run(capsys, "run", scenario(tmp_path, text), "--out", tmp_path)
    assert code == 0
    folder = Path(out[-1])
    assert (folder / "recorded-signals.png").is_file()
    summary = json.loads((folder / "summary.json").read_text())
    # dx = 1.0 m, dz = 0.75 m: 1.25 m along the body's path
    assert summary["distance"] == pytest.approx(1.25, rel=1e-12)


def test_unrecorded_figures_are_null(tmp_path, capsys):
    text = WALK.replace('variables = ["plant.body.*", "*.torque"]', 'variables = ["plant.vx"]')
    text = text.split("[[plots]]")[0]
    code, out, _ = run(capsys, "run", scenario(tmp_path, text), "--out", tmp_path)
    assert code == 0
    summary = json.loads((Path(out[-1]) / "summary.json").read_text())
    for key in ("distance", "drift", "max_roll", "max_pitch", "max_yaw", "max_torque"):
        assert summary[key] is None


def test_stop_time_override_and_two_runs_get_two_folders(tmp_path, capsys):
    path = scenario(tmp_path)
    folders = []
    for _ in range(2):
        code, out, _ = run(capsys, "run", path, "--out", tmp_path, "--stop-time", "0.5")
        assert code == 0
        folders.append(Path(out[-1]))
    assert folders[0] != folders[1]
    signals = np.load(folders[1] / "signals.npz")
    assert signals["time"][-1] == pytest.approx(0.5) and len(signals["time"]) == 51
    assert read_scenario(folders[1] / "scenario.toml").stop_time == 0.5


def test_set_changes_an_option_and_a_parameter_and_the_folder_records_them(tmp_path, capsys):
    path = scenario(tmp_path)
    code, out, _ = run(capsys, "run", path, "--out", tmp_path, "--stop-time", "1",
                       "--set", "plant.vx=0.25", "--set", "plant.ramp_angle_deg=0")
    assert code == 0
    kept = read_scenario(Path(out[-1]) / "scenario.toml").components["plant"]
    assert kept.parameters["vx"] == 0.25 and kept.options == {"ramp_angle_deg": 0}
    assert read_scenario(path).components["plant"].parameters["vx"] == 0.5  # file untouched
    signals = np.load(Path(out[-1]) / "signals.npz")
    assert signals["plant.body.x"][-1] == pytest.approx(0.25, rel=0.05)  # 1 s at 0.25 m/s
    with pytest.raises(SystemExit) as info:     # argparse's own one-line error
        run(capsys, "run", path, "--set", "plant.vx")
    assert info.value.code == 2
    assert "--set 'plant.vx': expected COMPONENT.NAME=VALUE" in capsys.readouterr().err


@pytest.mark.parametrize("argv, fragments", [
    (["run", "{tmp}/none.toml"], ["none.toml: no such file"]),
    (["run", "{tmp}/walk.toml", "--stop-time", "-1"], ["--stop-time: got -1.0 s"]),
    (["run", "{tmp}/walk.toml", "--stop-time", "0.005"], ["whole number of 0.01 s steps"]),
    (["run", "{tmp}/walk.toml", "--out", "{tmp}/walk.toml"], ["--out", "is a file"]),
    (["run", "{tmp}/bad.toml"], ["bad.toml: components.plant.parameters.vw", "has no variable"]),
    (["run", "{tmp}/walk.toml", "--set", "pump.vx=1"], ["--set pump.vx", "names no component"]),
])
def test_expected_failures_are_one_line_and_exit_2(tmp_path, capsys, argv, fragments):
    scenario(tmp_path)
    scenario(tmp_path, WALK.replace("vx = 0.5", "vw = 0.5"), "bad.toml")
    code, out, err = run(capsys, *[a.format(tmp=tmp_path) for a in argv])
    assert code == 2
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("laelaps: error: "), err
    for fragment in fragments:
        assert fragment in lines[0]
    assert not list(tmp_path.glob("walk-*")) and not list(tmp_path.glob("runs"))


def test_a_failed_step_keeps_partial_results_and_exits_2(tmp_path, capsys):
    text = WALK.replace("ramp_angle_deg = 10.0", "ramp_angle_deg = 10.0, fail_at = 0.5")
    code, out, err = run(capsys, "run", scenario(tmp_path, text), "--out", tmp_path)
    assert code == 2
    assert err.count("\n") == 1 and "plant: step at t = 0.5 s failed: the body fell over" in err
    folder = Path(out[-1])
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["status"] == "failed" and "fell over" in summary["error"]
    assert summary["sim_time"] == pytest.approx(0.5)
    assert np.load(folder / "signals.npz")["time"][-1] == pytest.approx(0.5)


def test_python_dash_m_laelaps_in_a_fresh_process(tmp_path):
    path = scenario(tmp_path)
    env = dict(os.environ, MPLBACKEND="Agg")
    ok = subprocess.run([sys.executable, "-m", "laelaps", "run", str(path), "--out",
                         str(tmp_path / "r"), "--stop-time", "0.1"], cwd=ROOT, env=env,
                        capture_output=True, text=True, timeout=120)
    assert ok.returncode == 0, ok.stderr
    assert Path(ok.stdout.splitlines()[-1]).is_dir()
    bad = subprocess.run([sys.executable, "-m", "laelaps", "run", str(tmp_path / "x.toml")],
                         cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "Traceback" not in bad.stderr
    assert bad.stderr.strip() == f"laelaps: error: {tmp_path / 'x.toml'}: no such file; " \
        "expected a scenario TOML file"


def test_demo_scenario_prefers_the_ramp_and_falls_back(tmp_path):
    from laelaps.commands import demo

    with pytest.raises(options.CliError, match="no demo scenario"):
        demo.demo_scenario(tmp_path)
    (tmp_path / "scenarios").mkdir()
    (tmp_path / demo.DEMO_FALLBACK).write_text("")
    assert demo.demo_scenario(tmp_path) == tmp_path / demo.DEMO_FALLBACK
    (tmp_path / demo.DEMO_SCENARIO).write_text("")
    assert demo.demo_scenario(tmp_path) == tmp_path / demo.DEMO_SCENARIO


def test_every_subcommand_is_a_module_the_entry_point_lists(capsys):
    from laelaps import commands

    names = [c.NAME for c in commands.COMMANDS]
    assert names == ["run", "demo", "info", "train", "evaluate", "select", "replicate", "sweep",
                     "robustness", "results", "figures", "animate", "export-fmu", "export-ssp",
                     "report"]
    for command in commands.COMMANDS:
        assert command.HELP and callable(command.add_arguments) and callable(command.main)
    with pytest.raises(SystemExit) as info:
        cli.main([])
    assert info.value.code == 2


def test_the_commands_import_no_cycle_and_building_the_parser_loads_no_torch():
    # nothing but the entry point imports the entry point: no module of laelaps/ imports
    # laelaps.cli, so the commands cannot import each other through it
    package = ROOT / "laelaps"
    for path in [*package.glob("*.py"), *package.glob("commands/*.py")]:
        if path.name not in ("cli.py", "__main__.py"):
            text = path.read_text()
            assert "from .cli import" not in text and "laelaps.cli" not in text, path
    code = ("import sys, laelaps.cli as c; c.build_parser(); "
            "print(sorted(m for m in ('torch', 'exudyn', 'numba', 'laelaps.selection') "
            "if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


def test_run_of_an_fmu_that_asks_to_stop_ends_cleanly_with_the_reason(tmp_path, capsys):
    from tests.cosim import fmu_build

    if fmu_build.c_compiler() is None:
        pytest.skip("building the C test FMU needs a C compiler")
    fmu = fmu_build.build_first_order(tmp_path / "build", fmi_version=2)
    scenario = tmp_path / "lag.toml"
    scenario.write_text(
        f'[simulation]\nstep_size = 0.01\nstop_time = 1.0\n'
        f'[components.plant]\nfmu = "{fmu}"\nparameters = {{ stop_time = 0.3 }}\n'
        f'[inputs]\n"plant.u" = 1.0\n[record]\nvariables = ["plant.y"]\n')
    assert cli.main(["run", str(scenario), "--out", str(tmp_path / "runs")]) == 0
    out = capsys.readouterr().out
    assert "lag: stopped" in out and "plant asked to stop the simulation at t = 0.3 s" in out
    folder = Path(out.strip().splitlines()[-1])
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["status"] == "stopped" and summary["sim_time"] == pytest.approx(0.3)
