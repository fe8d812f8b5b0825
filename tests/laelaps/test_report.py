"""The one-page report of a result folder, long-signal plots and the robot's framing."""

from __future__ import annotations

import base64
import contextlib
import html
import io
import json
import re
from pathlib import Path

import numpy as np
import pytest
from matplotlib import image

from laelaps import cli
from laelaps.plots import (
    GAIT_CYCLE,
    envelope,
    legend_label,
    render_png,
    zoom_windows,
)
from laelaps.report import REPORT_NAME, write_report
from plant.render import VIEW_SPAN, frame_views

ROOT = Path(__file__).resolve().parents[2]
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
RUNS = {"controller_servo": [str(ROOT / "scenarios/controller_servo.toml")],
        "flat_trot": [str(ROOT / "scenarios/flat_trot.toml"), "--stop-time", "0.3"]}


def _last_line(capsys) -> Path:
    return Path(capsys.readouterr().out.strip().splitlines()[-1])


def _cli_folder(args: list[str]) -> Path:
    """Run ``laelaps ARGS``; the folder it printed last."""
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert cli.main(args) == 0
    return Path(buf.getvalue().strip().splitlines()[-1])


@pytest.fixture(scope="module")
def run_folders(tmp_path_factory) -> dict[str, Path]:
    out = tmp_path_factory.mktemp("runs")
    return {name: _cli_folder(["run", *args, "--out", str(out), "--no-progress"])
            for name, args in RUNS.items()}


@pytest.fixture(scope="module")
def evaluation_folder(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("evaluations")
    return _cli_folder(["evaluate", "baseline", str(ROOT / "scenarios/ramp_up_10.toml"),
                        "--plant", "minimal", "--episodes", "2", "--time-limit", "0.5",
                        "--out", str(out), "--no-progress"])


def _images(page: str) -> list[bytes]:
    return [base64.b64decode(m) for m in re.findall(r'src="data:image/png;base64,([^"]+)"',
                                                     page)]


def _check_images(page: str, folder: Path) -> None:
    pngs = _images(page)
    assert len(pngs) == len(list(folder.glob("*.png"))) > 0
    for png in pngs:
        assert png[:8] == PNG_MAGIC
        assert image.imread(io.BytesIO(png)).shape[0] > 100


def _check_self_contained(page: str) -> None:
    assert "http://" not in page and "https://" not in page
    assert page.startswith("<!DOCTYPE html>") and page.rstrip().endswith("</html>")


# ---------------------------------------------------------------------- the page
@pytest.mark.parametrize("name", list(RUNS))
def test_a_run_writes_a_page_with_its_summary_scenario_and_figures(run_folders, name):
    folder = run_folders[name]
    page = (folder / REPORT_NAME).read_text()
    _check_self_contained(page)
    summary = json.loads((folder / "summary.json").read_text())
    for key in ("max_torque", "sim_time", "distance", "drift"):
        value = summary[key]
        shown = "&ndash;" if value is None else f"{value:.4g}"
        assert re.search(rf"<th>{key}</th><td[^>]*>{re.escape(shown)}</td>", page), key
    scenario = (folder / "scenario.toml").read_text()
    assert f"<pre>{html.escape(scenario)}</pre>" in page
    _check_images(page, folder)
    if name == "flat_trot":
        assert (folder / "robot-plant.png").is_file()
        assert page.index("robot-plant.png") < page.index("toe-contact-forces.png")


def test_an_evaluation_writes_a_page_with_a_row_per_episode(evaluation_folder):
    page = (evaluation_folder / REPORT_NAME).read_text()
    _check_self_contained(page)
    report = json.loads((evaluation_folder / "evaluation.json").read_text())
    rows = re.findall(r'<tr class="(?:ok|fail)">(.*?)</tr>', page)
    assert len(rows) == len(report["episode"]) == 2
    for row, episode in zip(rows, report["episode"], strict=True):
        cells = re.findall(r"<td[^>]*>(.*?)</td>", row)
        assert cells[:4] == [str(episode["seed"]), str(episode["start_steps"]),
                             "success" if episode["success"] else "failure",
                             episode["reason"]]
        assert cells[4] == f"{episode['distance']:.4g}"
    summary = json.loads((evaluation_folder / "summary.json").read_text())
    assert f"{summary['distance']:.4g}" in page
    _check_images(page, evaluation_folder)


def test_the_report_command_remakes_the_page_of_an_old_folder(run_folders, capsys):
    folder = run_folders["controller_servo"]
    page = folder / REPORT_NAME
    page.unlink()
    assert cli.main(["report", str(folder)]) == 0
    assert _last_line(capsys) == page.resolve()
    assert "<h2>Summary</h2>" in page.read_text()


def test_a_training_folder_gets_its_curves_and_configuration(tmp_path):
    rows = ["step,episode,episode_reward,eval_reward",
            *(f"{100 * k},{k},{0.1 * k},{'' if k % 2 else 0.2 * k}" for k in range(1, 9))]
    (tmp_path / "progress.csv").write_text("\n".join(rows) + "\n")
    (tmp_path / "config.json").write_text(json.dumps({"total_steps": 800, "seed": 3}))
    page = write_report(tmp_path).read_text()
    assert (tmp_path / "training-curves.png").is_file()
    assert "&quot;total_steps&quot;: 800" in page and "Last logged row (of 8)" in page
    _check_images(page, tmp_path)


def test_a_folder_that_is_no_result_folder_is_a_one_line_error(tmp_path, capsys):
    (tmp_path / "notes.txt").write_text("nothing here")
    assert cli.main(["report", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"laelaps: error: {tmp_path}: not a result folder (no summary.json, " \
        "evaluation.json or progress.csv)"
    assert cli.main(["report", str(tmp_path / "missing")]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


# ---------------------------------------------------------------------- long signals
def _sine(seconds: float = 40.0):
    t = np.arange(0.0, seconds + 1e-9, 1e-3)
    return t, np.sin(2.0 * np.pi * 10.0 * t)  # 10 Hz: a whole period in each window


def test_the_envelope_of_a_long_sine_is_its_band_per_gait_cycle():
    t, v = _sine()
    env = envelope(t, v)
    assert len(env.time) == int(40.0 // GAIT_CYCLE) + 1
    assert np.all(env.low >= -1.0) and np.all(env.high <= 1.0)
    full = env.time < t[-1] - GAIT_CYCLE  # the last window may be short
    assert np.all(env.high[full] > 0.999) and np.all(env.low[full] < -0.999)
    # each window against a direct computation
    for k in (0, 57, len(env.time) - 1):
        keep = (t >= k * GAIT_CYCLE) & (t < (k + 1) * GAIT_CYCLE)
        assert env.low[k] == v[keep].min() and env.high[k] == v[keep].max()
        assert env.mean[k] == pytest.approx(v[keep].mean())
        assert t[keep][0] <= env.time[k] <= t[keep][-1]


def test_the_envelope_leaves_nans_out():
    t = np.arange(0.0, 1.0, 0.01)
    v = np.where(t < 0.5, np.nan, t)
    env = envelope(t, v, 0.25)
    assert np.isnan(env.low[0]) and np.isnan(env.mean[1])
    assert env.low[2] == pytest.approx(0.5) and env.high[3] == pytest.approx(0.99)


def test_zoom_windows_cover_the_start_the_end_and_the_largest_value():
    t, v = _sine()
    v = v + 2.0 * np.exp(-((t - 23.425) / 0.02) ** 2)  # the largest value, 23.425 s
    start, event, end = zoom_windows(t, {"a": v, "b": -v})
    span = end.end - end.start
    assert span == pytest.approx(3 * GAIT_CYCLE)
    assert start.start == 0.0 and start.end == pytest.approx(span)
    assert end.end == 40.0
    assert event.start < 23.425 < event.end and event.event == pytest.approx(23.425)
    assert "t = 23.4" in event.title
    # a largest value at the very end: its window stays inside the run
    assert zoom_windows(t, {"a": t})[1].end == 40.0


def test_a_long_plot_is_drawn_as_envelope_and_zooms_and_a_short_one_as_before():
    t, v = _sine()
    signals = {"plant.RH.toe.contact_force": v, "plant.LF.toe.contact_force": -v}
    long_png = render_png(t, signals, dict.fromkeys(signals, "N"), "long")
    short = t < 1.0
    short_png = render_png(t[short], {k: s[short] for k, s in signals.items()},
                           dict.fromkeys(signals, "N"), "short")
    long_img, short_img = (image.imread(io.BytesIO(p)) for p in (long_png, short_png))
    assert long_img.shape[1] == short_img.shape[1] == 880
    assert long_img.shape[0] > short_img.shape[0] + 150  # a row of zoomed windows more


def test_leg_legends_carry_the_papers_toe_number():
    assert legend_label("plant.RH.toe.contact_force") == \
        "plant.RH.toe.contact_force (paper toe 1)"
    assert legend_label("controller.LH.hip.torque").endswith("(paper toe 4)")
    assert legend_label("plant.body.x") == "plant.body.x"


# ---------------------------------------------------------------------- the robot's views
def test_the_robot_views_frame_the_body_far_off_to_the_side():
    centre = np.array([17.3, -3.6, 0.52])
    points = centre + np.array([[0.3, 0.25, 0.05], [-0.3, -0.25, -0.5], [0.35, 0.2, -0.52]])
    views = frame_views(centre, points, ground_z=(-0.05, 0.0))
    (sx, sz), (tx, ty) = views["side"], views["top"]
    assert sx == tx
    for (low, high), c in ((sx, centre[0]), (ty, centre[1])):
        assert low < c < high and high - low == pytest.approx(VIEW_SPAN)
        assert (low + high) / 2 == pytest.approx(c)
    for p in points:
        assert sx[0] < p[0] < sx[1] and ty[0] < p[1] < ty[1] and sz[0] < p[2] < sz[1]
    assert sz[0] < -0.05 and sz[1] > centre[2]
    # a sprawled robot wider than the window widens the view to hold it
    wide = frame_views(centre, np.vstack([points, centre + [1.2, 0.0, 0.0]]))
    assert wide["top"][0][1] > centre[0] + 1.2
