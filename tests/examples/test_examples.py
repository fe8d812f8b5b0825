"""Every script under examples/ (and benchmarks/bench_conditioning.py) run at small settings.

Each test calls the script's ``main()`` as a user would run it and checks what it
printed or wrote against what the system must do: the robot stands and trots forward,
a restored snapshot replays bit for bit, an FMU of a plant matches the plant it wraps,
the controller tracks its set-points within measured bounds.
"""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"
SCENARIOS = ROOT / "scenarios"


def _load(path: Path) -> ModuleType:
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _example(name: str) -> ModuleType:
    return _load(EXAMPLES / f"{name}.py")


def _rows(out: str) -> list[list[str]]:
    """The body rows of the markdown tables in ``out``, split into stripped cells."""
    lines = [line for line in out.splitlines() if line.startswith("|")]
    rows = [[c.strip() for c in line.strip("|").split("|")] for line in lines]
    body = []
    for i, row in enumerate(rows):
        is_separator = all(set(c) <= {"-"} for c in row)
        is_header = i + 1 < len(rows) and all(set(c) <= {"-"} for c in rows[i + 1])
        if not (is_separator or is_header):
            body.append(row)
    return body


# ---------------------------------------------------------------------- master_by_hand
def test_master_by_hand_trots_and_replays_a_snapshot_bit_for_bit(capsys):
    example = _example("master_by_hand")
    from cosim.master import matching_connections

    master = example.build()
    # the hand-written wires are exactly those the variables' names match
    assert set(example.connections()) == set(
        matching_connections(master.components, "controller", "plant")
        + matching_connections(master.components, "plant", "controller"))
    assert master.get("controller.RH.toe.yc") == -0.525
    master.terminate()

    assert example.main([]) == 0               # 1 s, a snapshot at 0.5 s (the defaults)
    out = capsys.readouterr().out
    assert "controller then plant; 24 connections" in out
    assert "the same pose, bit for bit" in out
    assert "recorded 1001 rows (501 at the snapshot)" in out
    x, y, z, roll, pitch, yaw = (float(c) for c in _rows(out)[0])
    assert 0.45 < z < 0.6                      # standing on its toes, not fallen
    assert max(abs(roll), abs(pitch), abs(yaw)) < 0.15
    assert abs(x) < 0.15 and abs(y) < 0.1      # 1 s of trot: the first steps
    with pytest.raises(SystemExit):
        example.main(["--snapshot-at", "2"])
    assert "--snapshot-at must be in (0, --seconds)" in capsys.readouterr().err


# ---------------------------------------------------------------------- swap_plant
def test_swap_plant_the_fmu_equals_the_plant_it_wraps_and_all_walk_up(capsys):
    pytest.importorskip("pythonfmu", reason="the FMU row needs pythonfmu (test extras)")
    example = _example("swap_plant")
    assert example.main(["--seconds", "2"]) == 0
    rows = {r[0]: r for r in _rows(capsys.readouterr().out)}
    assert list(rows) == ["exudyn", "minimal", "fmu"]
    for name in rows:                           # 2 s of trot: up the ramp, ~0.2-0.3 m
        assert 0.1 < float(rows[name][1]) < 0.6, rows[name]
    # the exported minimal plant: every sample of x the same as the native one's
    assert rows["fmu"][1:4] == rows["minimal"][1:4] and rows["fmu"][3] == "0"
    assert 0 < float(rows["exudyn"][3]) < 0.2   # another model: close, not equal


def test_swap_plant_takes_a_users_plant_fmu(tmp_path, capsys):
    pytest.importorskip("pythonfmu", reason="exporting the plant needs pythonfmu")
    exporter = _example("plant_fmu")
    assert exporter.main(["plant:MinimalPlant", "--option", "terrain='ramp'",
                          "--option", "rolling_toes=True", "--option", "internal_step=0.00025",
                          "--out", str(tmp_path)]) == 0
    path = Path(capsys.readouterr().out.strip())
    assert path == tmp_path / "PlantFmu.fmu" and path.is_file()
    from cosim import FmuComponent

    fmu = FmuComponent(path)
    md = fmu.model_description
    assert md.variable("body.x").unit == "m" and md.variable("LF.hip.torque").unit == "N.m"
    assert not any(md.feedthrough.values())     # no output depends on the torques: no loop
    fmu.terminate()

    example = _example("swap_plant")
    assert example.main(["--plants", "minimal", "fmu", "--fmu", str(path),
                         "--seconds", "0.3"]) == 0
    rows = {r[0]: r for r in _rows(capsys.readouterr().out)}
    assert rows["fmu"][1:4] == rows["minimal"][1:4] and rows["fmu"][3] == "0"
    with pytest.raises(SystemExit):
        example.main(["--fmu", str(tmp_path / "none.fmu")])
    assert "no such file" in capsys.readouterr().err


# ---------------------------------------------------------------------- validate_controller
def test_validate_controller_tracks_within_measured_bounds(capsys):
    example = _example("validate_controller")
    assert example.main([]) == 0                # 1 s on each plant, from 0.1 s on
    rows = {(r[0], r[1]): (float(r[2]), float(r[3])) for r in _rows(capsys.readouterr().out)}
    # bounds about twice what was measured, rms / max: servo hip 0.014 / 0.035 rad, knee
    # 0.005 / 0.013 rad; rig (10 kg, frictionless) toe x 0.025 / 0.058 m, toe y 0.021 /
    # 0.045 m, hip 0.033 / 0.078 rad, knee 0.099 / 0.21 rad
    rig = "rig, LF, 10 kg, friction 0"
    bounds = {("servo", "hip angles, 4 motors (rad)"): (0.03, 0.07),
              ("servo", "knee angles, 4 motors (rad)"): (0.01, 0.03),
              (rig, "toe x (m)"): (0.05, 0.12),
              (rig, "toe y (m)"): (0.045, 0.09),
              (rig, "hip angle (rad)"): (0.07, 0.16),
              (rig, "knee angle (rad)"): (0.2, 0.4)}
    assert set(rows) == set(bounds)
    for key, (rms, peak) in rows.items():
        assert 0 < rms <= peak, key
        assert rms < bounds[key][0] and peak < bounds[key][1], (key, rms, peak)
    # a light slider loads the leg less in stance: the toe follows the ellipse closer
    light = example.rig_errors(1.0, 0.1, carried_mass=2.0)
    assert light["toe y (m)"][0] < 0.5 * rows[(rig, "toe y (m)")][0]


# ---------------------------------------------------------------------- run_scenario
def test_run_scenario_summarises_and_writes_the_recorded_signals(tmp_path, capsys):
    example = _example("run_scenario")
    flat = str(SCENARIOS / "flat_trot.toml")
    assert example.main([flat, "--stop-time", "0.3", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "flat_trot: 0.3 s simulated" in out and "301 rows of 56 signals" in out
    rows = {r[0]: r for r in _rows(out)}
    assert rows["plant.body.z"][1] == "m" and rows["controller.LF.hip.torque"][1] == "N.m"
    assert str(tmp_path / "flat_trot.csv") in out
    header = (tmp_path / "flat_trot.csv").read_text().splitlines()[0].split(",")
    data = np.loadtxt(tmp_path / "flat_trot.csv", delimiter=",", skiprows=1)
    assert header[:3] == ["time", "plant.body.x", "plant.body.y"] and data.shape == (301, 57)
    assert data[-1, 0] == pytest.approx(0.3)
    z = data[:, header.index("plant.body.z")]
    assert float(rows["plant.body.z"][3]) == pytest.approx(z[-1], rel=1e-3)
    assert 0.4 < z.min() and z.max() < 0.65     # lands on its toes and stays up
    torques = data[:, [i for i, n in enumerate(header) if n.endswith(".torque")]]
    assert np.abs(torques).max() <= 50.0 + 1e-9  # the PID's saturation


def test_run_scenario_takes_the_files_stop_time_and_names_bad_input(tmp_path, capsys):
    example = _example("run_scenario")
    servo = str(SCENARIOS / "controller_servo.toml")
    assert example.main([servo, "--stop-time", "0", "--signals", "plant.LF.*.angle",
                         "nothing", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "controller_servo: 2 s simulated" in out and "2001 rows" in out
    assert [r[0] for r in _rows(out)] == ["plant.LF.hip.angle", "plant.LF.knee.angle",
                                          "nothing"]
    assert example.main([str(tmp_path / "none.toml")]) == 2
    assert "none.toml: no such file" in capsys.readouterr().err
    assert example.main([servo, "--stop-time", "0.0005"]) == 2
    assert "--stop-time" in capsys.readouterr().err


# ---------------------------------------------------------------------- sweep_parameter
def test_sweep_parameter_evaluates_the_policy_once_per_value(tmp_path, capsys):
    pytest.importorskip("torch")
    example = _example("sweep_parameter")
    policy = ROOT / "policies" / "ramp_down_10.pt"
    task = SCENARIOS / "ramp_down_10.toml"
    assert example.main([str(policy), str(task), "--plant", "minimal", "--param", "pid.d",
                         "--values", "10", "20", "--episodes", "1", "--time-limit", "2",
                         "--out", str(tmp_path)]) == 0
    rows = _rows(capsys.readouterr().out)
    assert [r[0] for r in rows] == ["10", "20"]
    assert all(r[1] == "0 / 1 = 0.000" and r[3] == "1 time limit" for r in rows)  # 2 s: no end
    reports = {r["settings"]["controller.pid.d"]: r for r in
               (json.loads(p.read_text()) for p in tmp_path.glob("evaluate-*/evaluation.json"))}
    assert sorted(reports) == [10.0, 20.0]
    ends = [reports[d]["episode"][0] for d in (10.0, 20.0)]
    assert all(e["distance"] > 0.1 for e in ends)           # it trotted down the ramp
    assert ends[0]["final_x"] != ends[1]["final_x"]         # and d took effect


def test_sweep_parameter_refuses_an_unknown_component(tmp_path, capsys):
    example = _example("sweep_parameter")
    task = str(SCENARIOS / "ramp_down_10.toml")
    assert example.main(["baseline", task, "--param", "pid.d", "--values", "10",
                         "--component", "ctrl", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "ctrl.pid.d" in err and "names no component 'ctrl'" in err
    assert not list(tmp_path.iterdir())                      # refused before any work
    assert example.main(["baseline", task, "--param", "pid.d", "--values", "10",
                         "--plant", "no-such-plant", "--out", str(tmp_path)]) == 2
    assert "--plant no-such-plant: no such preset" in capsys.readouterr().err


# ---------------------------------------------------------------------- bench_conditioning
def test_bench_conditioning_a_fine_step_keeps_a_tiny_change_tiny(capsys):
    bench = _load(ROOT / "benchmarks" / "bench_conditioning.py")
    # the minimal plant at 5e-5 s with rolling toes: the 1e-9 m change of the left hips
    # stays near 1e-9 rad over 0.5 s (measured 1.2e-9 rad roll, 2e-10 rad yaw)
    assert bench.main(["--seconds", "0.5", "--internal-step", "5e-5", "--rolling-toes"]) == 0
    out = capsys.readouterr().out
    assert "minimal, internal step 5e-05 s, rolling toes; left hips moved 1e-09 m" in out
    (row,) = _rows(out)
    until, roll, yaw_diff, yaw, y = (float(c) for c in row)
    assert until == 0.5 and 0 < roll < 1e-7 and yaw_diff < 1e-7
    assert abs(yaw) > 0.01          # the trot does turn: the comparison is not vacuous


def test_bench_conditioning_refuses_bad_input(capsys):
    bench = _load(ROOT / "benchmarks" / "bench_conditioning.py")
    for argv, message in ((["--seconds", "0"], "--seconds must be > 0"),
                          (["--internal-step", "-1"], "--internal-step must be > 0"),
                          (["--plant", "exudyn", "--rolling-toes"], "an option of the minimal"),
                          (["--option", "contact_damping=abc"], "NAME=VALUE with a Python"),
                          (["--option", "no_such=1", "--seconds", "0.01"],
                           "not one the minimal plant takes")):
        with pytest.raises(SystemExit):
            bench.main(argv)
        assert message in capsys.readouterr().err


def test_fmu_exchange_runs_the_exported_fmus_in_both_masters_alike():
    pytest.importorskip("libcosimpy", reason="libcosimpy (OSP libcosim) is not installed")
    module = _example("fmu_exchange")
    rows = module.main(["--seconds", "0.1", "--plant", "minimal"])
    (_, native, _), (_, ours, _), (_, theirs, _) = rows
    assert np.array_equal(ours, native)            # our Master through FMUs: bit for bit
    assert np.abs(theirs - native).max() < 1e-9    # libcosim: round-off
