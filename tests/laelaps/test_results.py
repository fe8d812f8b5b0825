"""The result folder's parts: atomic files, unique folder names, the summary's figures."""

from __future__ import annotations

import datetime as dt
import math
import os
import stat
from pathlib import Path

import numpy as np
import pytest

from cosim.scenario import read_scenario
from laelaps.results import (
    SUMMARY_KEYS,
    make_run_folder,
    ramp_angle_rad,
    summarize,
    write_atomic,
)
from tests.laelaps.test_cli import WALK


def test_write_atomic_writes_and_leaves_no_temporary_file(tmp_path):
    path = write_atomic(tmp_path / "a.json", "{}\n")
    assert path.read_text() == "{}\n"
    write_atomic(path, b"\x00\x01")
    assert path.read_bytes() == b"\x00\x01"
    assert [p.name for p in tmp_path.iterdir()] == ["a.json"]
    mode = stat.S_IMODE(path.stat().st_mode)
    umask = os.umask(0)
    os.umask(umask)
    assert mode == 0o666 & ~umask


def test_write_atomic_failure_keeps_the_old_file(tmp_path, monkeypatch):
    path = write_atomic(tmp_path / "s.json", "old")

    def refuse(src, dst):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", refuse)
    with pytest.raises(OSError, match="No space left"):
        write_atomic(path, "new")
    monkeypatch.undo()
    assert path.read_text() == "old" and [p.name for p in tmp_path.iterdir()] == ["s.json"]


def test_run_folders_in_the_same_second_do_not_collide(tmp_path):
    now = dt.datetime(2026, 12, 14, 4, 5, 6)
    names = [make_run_folder(tmp_path / "runs", "ramp", now).name for _ in range(3)]
    assert names == ["ramp-20261214-040506", "ramp-20261214-040506-1", "ramp-20261214-040506-2"]


def test_summary_along_a_ramp_and_on_flat_ground():
    t = np.linspace(0.0, 4.0, 401)
    arrays = {
        "time": t,
        "plant.body.x": 0.2 + 0.25 * t,
        "plant.body.y": 0.01 * t,
        "plant.body.z": 0.4 + 0.1 * t,
        "plant.body.roll": 0.05 * np.sin(t),
        "plant.body.pitch": -0.3 + 0.0 * t,
        "plant.body.yaw": 0.02 * t,
        "controller.RH.knee.torque": -40.0 * np.cos(t),
        "plant.RH.knee.torque": 10.0 * np.cos(t),
    }
    s = summarize(arrays, sim_time=4.0, wall_time=8.0, ramp_angle=math.radians(15.0))
    assert tuple(s) == SUMMARY_KEYS
    assert s["distance"] == pytest.approx(1.0 / math.cos(math.radians(15.0)), rel=1e-12)
    assert s["drift"] == pytest.approx(0.04)
    assert s["max_roll"] == pytest.approx(0.05, rel=1e-4)
    assert s["max_pitch"] == pytest.approx(0.3) and s["max_yaw"] == pytest.approx(0.08)
    assert s["max_torque"] == pytest.approx(40.0)
    assert (s["sim_time"], s["wall_time"], s["realtime_factor"]) == (4.0, 8.0, 0.5)
    flat = summarize(arrays, sim_time=4.0, wall_time=0.0)
    assert flat["distance"] == pytest.approx(math.hypot(1.0, 0.4))
    assert flat["realtime_factor"] is None
    backwards = summarize({"p.body.x": np.array([1.0, 0.0])}, 1.0, 1.0)
    assert backwards["distance"] == -1.0 and backwards["drift"] is None


def test_summary_of_nothing_recorded_is_null():
    s = summarize({"time": np.zeros(3), "lag.y": np.ones(3)}, 1.0, 2.0)
    assert all(s[k] is None for k in SUMMARY_KEYS[:6]) and s["realtime_factor"] == 0.5


def test_ramp_angle_from_options_parameters_or_attribute(tmp_path):
    path = tmp_path / "w.toml"
    path.write_text(WALK)
    sc = read_scenario(path)
    assert ramp_angle_rad(sc, "plant") == pytest.approx(math.radians(10.0))
    assert ramp_angle_rad(sc, "controller") is None
    path.write_text(WALK.replace("options = { ramp_angle_deg = 10.0 }", ""))
    master = read_scenario(path).build()
    assert ramp_angle_rad(master.scenario, "plant", master) is None
    master.components["plant"].ramp_angle_deg = -15.0
    assert ramp_angle_rad(master.scenario, "plant", master) == pytest.approx(-math.pi / 12)


@pytest.mark.parametrize("course", ["course_steps", "course_side_slope", "course_10_to_15"])
def test_a_course_has_no_single_ramp_angle(course):
    """Steps, a turned ramp and a sequence of ramps: the run's distance is then the
    straight displacement, not dx / cos of one angle."""
    sc = read_scenario(Path(__file__).resolve().parents[2] / "scenarios" / f"{course}.toml")
    assert ramp_angle_rad(sc, "plant") is None


@pytest.mark.parametrize("options, degrees", [
    ("{ }", None),                                            # flat by default
    ("{ ramp_angle_deg = 15.0 }", None),                      # still flat ground
    ('{ terrain = "ramp" }', 10.0),                           # the constructor's default
    ('{ terrain = "ramp", ramp_angle_deg = -15.0 }', -15.0),
    ('{ terrain = "ramps", ramp_angles_deg = [5.0, 10.0] }', None),  # no single angle
])
def test_ramp_angle_follows_the_terrain_settings(tmp_path, options, degrees):
    path = tmp_path / "r.toml"
    path.write_text(WALK.replace("Walker", "RampWalker").replace(
        "options = { ramp_angle_deg = 10.0 }", f"options = {options}"))
    master = read_scenario(path).build()
    angle = ramp_angle_rad(master.scenario, "plant", master)
    assert angle == (None if degrees is None else pytest.approx(math.radians(degrees)))
