"""`laelaps run scenarios/controller_rig.toml`: the controller on the one-leg rig.

The rig summary's figures against the values measured when the scenario was written
(docs/controller.md, "Validating the controller on the leg rig"); the bounds are a few
per cent wide, so a change of the controller, the rig or the summary shows.
"""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path

import numpy as np
import pytest

from laelaps import cli
from laelaps.rig_summary import find_step, held_target, step_figures

ROOT = Path(__file__).resolve().parents[2]
SCENARIO = ROOT / "scenarios" / "controller_rig.toml"


@pytest.fixture(scope="module")
def run(tmp_path_factory) -> tuple[Path, dict, str]:
    out = tmp_path_factory.mktemp("runs")
    printed, errors = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(printed), contextlib.redirect_stderr(errors):
        code = cli.main(["run", str(SCENARIO), "--out", str(out), "--no-progress"])
    assert code == 0, errors.getvalue()
    (folder,) = out.iterdir()
    return folder, json.loads((folder / "summary.json").read_text()), printed.getvalue()


def test_the_trotting_leg_tracks_the_ellipse_in_the_air_and_sags_under_the_load(run) -> None:
    _, summary, _ = run
    rig = summary["rigs"]["rig"]
    assert rig["leg"] == "LF" and rig["controller"] == "controller" and rig["step"] is None
    assert rig["from_time"] == pytest.approx(1.0) and rig["to_time"] == pytest.approx(1.999)
    # the planner's ellipse: the reference implementation's semi-axes
    assert rig["ref_semi_axes"] == pytest.approx([0.03, 0.06], abs=1e-6)
    # measured: off the ground 4.0 mm rms; on it 39.9 mm (the knee saturates at 50 N.m)
    assert 0.0035 < rig["toe_error_rms_off_ground"] < 0.0046
    assert 0.037 < rig["toe_error_rms_on_ground"] < 0.043
    assert 0.026 < rig["toe_error_rms"] < 0.030          # 27.9 mm
    assert 0.064 < rig["toe_error_max"] < 0.075          # 69.2 mm
    assert 0.031 < rig["hip_error_rms"] < 0.036          # 33.5 mrad
    assert 0.077 < rig["hip_error_max"] < 0.090          # 83.7 mrad
    assert 0.078 < rig["knee_error_rms"] < 0.090         # 83.7 mrad
    assert 0.19 < rig["knee_error_max"] < 0.22           # 205 mrad
    # the frictionless landing slides the toe forward: the path is wider than the ellipse
    assert 0.045 < rig["toe_semi_axes"][0] < 0.060       # 52 mm
    assert 0.058 < rig["toe_semi_axes"][1] < 0.072       # 65 mm


def test_the_standing_leg_steps_like_a_lightly_damped_mass_on_a_spring(run) -> None:
    _, summary, _ = run
    stand = summary["rigs"]["stand_rig"]
    assert stand["controller"] == "stand"
    # before the step: the static sag under (10 kg + leg) g, 9.4 mm (P = 700 N.m/rad)
    assert stand["to_time"] == pytest.approx(1.198)
    assert 0.0088 < stand["toe_error_rms"] < 0.0100
    step = stand["step"]
    assert step["input"] == "stand.LF.toe.yc" and step["response"] == "stand_rig.LF.toe.y"
    assert step["time"] == pytest.approx(1.2)
    assert (step["command_from"], step["command_to"]) == pytest.approx((-0.50, -0.51))
    assert 0.036 < step["rise_time"] < 0.044             # 40 ms
    assert 40.0 < step["overshoot"] < 48.0               # 44.3 %
    assert 0.44 < step["settling_time"] < 0.54           # 0.491 s
    assert 0.0072 < step["final_error"] < 0.0084         # 7.8 mm of sag remains
    assert stand["ref_semi_axes"] == [0.0, 0.0]          # a still target


def test_the_run_writes_the_rig_plots_and_prints_the_figures(run) -> None:
    folder, summary, printed = run
    for name, plots in (("rig", ["toe-path", "joints"]), ("stand_rig", ["joints", "step"])):
        files = [f"rig-{name}-{p}.png" for p in plots]
        assert summary["rigs"][name]["plots"] == files
        for f in files:
            assert (folder / f).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not (folder / "rig-stand_rig-toe-path.png").exists()
    assert summary["robot_images"] == []                 # no robot to draw on a rig
    rig = summary["rigs"]["rig"]
    assert f"toe error rms {rig['toe_error_rms'] * 1e3:.1f} mm" in printed
    step = summary["rigs"]["stand_rig"]["step"]
    assert f"overshoot {step['overshoot']:.1f} %" in printed
    assert f"settling {step['settling_time']:.3f} s" in printed


def test_step_figures_of_a_second_order_response() -> None:
    """zeta 0.25, omega_n 32 rad/s, as the standing rig: the textbook figures."""
    zeta, wn = 0.25, 32.0
    t = np.arange(0.0, 2.0, 1e-4)
    command = np.where(t >= 0.5, 1.0, 0.0)
    tau = np.clip(t - 0.5, 0.0, None)
    wd = wn * np.sqrt(1 - zeta ** 2)
    response = 1 - np.exp(-zeta * wn * tau) * (np.cos(wd * tau) + zeta * wn / wd
                                                * np.sin(wd * tau))
    s = step_figures(t, command, response)
    assert find_step(t, command)[0] == 5000 and s["time"] == pytest.approx(0.5)
    assert s["overshoot"] == pytest.approx(100 * np.exp(-np.pi * zeta / np.sqrt(1 - zeta ** 2)),
                                           rel=1e-3)
    assert s["peak_time"] == pytest.approx(np.pi / wd, abs=2e-4)
    after = t - 0.5 >= s["settling_time"] - 1e-9
    assert np.all(np.abs(response[after] - 1.0) < 0.02)      # stays in the 2 % band
    assert abs(response[~after][-1] - 1.0) >= 0.02            # and had just left it
    assert s["settling_time"] == pytest.approx(4.0 / (zeta * wn), rel=0.15)   # envelope
    assert s["final_error"] == pytest.approx(0.0, abs=1e-5)   # the last sample is the final


def test_held_targets_are_compared_one_controller_step_earlier() -> None:
    t = np.arange(5) * 0.001
    recorded = np.array([0.0, 0.0, 1.0, 2.0, 3.0])     # computed at t - 1 ms
    shifted = held_target(t, recorded, 0.001)
    assert shifted[:4].tolist() == [0.0, 1.0, 2.0, 3.0] and np.isnan(shifted[4])
