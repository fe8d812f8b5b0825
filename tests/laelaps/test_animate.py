"""`laelaps animate RUN`: GIFs of a real run and a real evaluation episode, the body box
and legs where the recorded pose puts them, one-line errors."""

from __future__ import annotations

import argparse
import contextlib
import io
import math
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from scipy.spatial.transform import Rotation

from controller.parameters import ControllerParameters
from laelaps import animate
from laelaps.cli import CliError, main
from plant.laelaps import BodyParameters

ROOT = Path(__file__).resolve().parents[2]
BODY = BodyParameters()
L1, L2 = ControllerParameters().l1, ControllerParameters().l2


def _last_line(argv: list[str]) -> tuple[int, str]:
    """Exit code and last stdout line of ``laelaps ARGV``."""
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = main(argv)
    return code, out.getvalue().strip().splitlines()[-1]


def _animate(*argv: str) -> tuple[int, str]:
    parser = argparse.ArgumentParser()
    animate.add_arguments(parser)
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = animate.animate_command(parser.parse_args(list(argv)))
    return code, out.getvalue().strip().splitlines()[-1]


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 0.3 s open-loop trot on flat ground (full Exudyn plant, 1 kHz recording)."""
    out = tmp_path_factory.mktemp("runs")
    code, last = _last_line(["run", str(ROOT / "scenarios/flat_trot.toml"), "--stop-time",
                             "0.3", "--out", str(out), "--no-progress"])
    assert code == 0
    return Path(last)


@pytest.fixture(scope="module")
def evaluation_folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One 1 s episode of the shipped up-ramp policy on the minimal plant (100 Hz)."""
    out = tmp_path_factory.mktemp("evaluations")
    code, last = _last_line(["evaluate", str(ROOT / "policies/ramp_up_10.pt"), "--plant",
                             "minimal", "--episodes", "1", "--time-limit", "1", "--out",
                             str(out), "--no-progress"])
    assert code == 0
    return Path(last)


# ---------------------------------------------------------------------- whole command
def test_run_animation_has_one_frame_per_tenth_of_a_second(run_folder: Path) -> None:
    code, last = _animate(str(run_folder), "--fps", "10")
    gif = run_folder / "animation.gif"
    assert code == 0 and Path(last) == gif.resolve()
    with Image.open(gif) as im:
        assert im.n_frames == 4                      # t = 0, 0.1, 0.2, 0.3 s
        assert im.size == (800, 400)                 # side and top view
    rec, _ = animate.load_folder(run_folder)
    assert set(rec.joints) == {"LF", "RF", "LH", "RH"}
    assert rec.terrain.name == "flat"
    # the legs stand on the ground: the recorded pose and angles, the virtual leg's
    # kinematics and the hips put the lowest toe (centre) one toe radius above z = 0
    toes = [pts[2] for pts in animate.frame_geometry(rec, 0).legs.values()]
    assert min(t[2] for t in toes) == pytest.approx(0.018, abs=0.004)


def test_evaluation_animation_of_its_first_episode(evaluation_folder: Path,
                                                   tmp_path: Path) -> None:
    code, last = _animate(str(evaluation_folder), "--fps", "10")
    gif = evaluation_folder / "episode-0.gif"
    assert code == 0 and Path(last) == gif.resolve()
    rec, source = animate.load_folder(evaluation_folder)
    assert source.name == "episode-0.npz"
    assert set(rec.joints) == {"LF", "RF", "LH", "RH"}    # recorded by the evaluation
    assert math.degrees(rec.terrain.slope(1.0)) == pytest.approx(10.0)   # ramp_up_10
    last = animate.frame_geometry(rec, len(rec.time) - 1)
    gaps = [toe[2] - rec.terrain.height(toe[0]) for toe in (p[2] for p in last.legs.values())]
    assert min(gaps) == pytest.approx(0.018, abs=0.004)   # a stance toe on the ground
    span = rec.time[-1] - rec.time[0]
    with Image.open(gif) as im:
        assert im.n_frames == math.floor(span * 10 + 1e-9) + 1
    side = tmp_path / "side.gif"
    code, last = _animate(str(evaluation_folder), "--episode", "0", "--fps", "10",
                          "--speed", "2", "--view", "side", "--out", str(side))
    assert Path(last) == side.resolve()
    with Image.open(side) as im:
        assert im.n_frames == math.floor(span * 5 + 1e-9) + 1
        assert im.size == (400, 400)


# ---------------------------------------------------------------------- geometry
def test_pitch_tilts_the_front_edge() -> None:
    pitch = math.radians(-10.0)                       # nose up, as on an up-ramp
    com = np.array([1.0, 0.2, 0.5])
    corners = animate.body_corners(com, animate.rotation_matrix(0.0, pitch, 0.0), BODY)
    front = corners[[k for k in range(8) if k & 1]]
    rear = corners[[k for k in range(8) if not k & 1]]
    rise = front[:, 2].mean() - rear[:, 2].mean()
    assert rise == pytest.approx(BODY.size[0] * math.sin(math.radians(10.0)))
    # the box is centred on the body's reference point, com_x behind which is the CoM
    centre = corners.mean(axis=0)
    assert centre == pytest.approx(com - BODY.com_x * np.array([math.cos(pitch), 0.0,
                                                                -math.sin(pitch)]))
    # the front face stays square to the body's x axis
    assert np.ptp(front[:, 0] + (front[:, 2] - centre[2]) * math.tan(-pitch)) < 1e-12


def test_roll_and_yaw() -> None:
    level = animate.body_corners([0.0, 0.0, 0.5], animate.rotation_matrix(0.0, 0.0, 0.0), BODY)
    assert level[:, 2].min() == pytest.approx(0.5 - BODY.size[2] / 2)
    rolled = animate.body_corners([0.0, 0.0, 0.5], animate.rotation_matrix(0.2, 0.0, 0.0), BODY)
    left = rolled[[k for k in range(8) if k & 2]]
    right = rolled[[k for k in range(8) if not k & 2]]
    assert left[:, 2].mean() - right[:, 2].mean() == pytest.approx(BODY.size[1] * math.sin(0.2))
    turned = animate.body_corners([0.0, 0.0, 0.5], animate.rotation_matrix(0.0, 0.0, math.pi / 2),
                                  BODY)
    front = turned[[k for k in range(8) if k & 1]]
    assert front[:, 1] == pytest.approx(np.full(4, BODY.size[0] / 2 - BODY.com_x))


def test_rotation_is_z_y_x() -> None:
    roll, pitch, yaw = 0.3, -0.2, 1.1
    expected = Rotation.from_euler("ZYX", [yaw, pitch, roll]).as_matrix()
    assert animate.rotation_matrix(roll, pitch, yaw) == pytest.approx(expected)


def test_legs_hang_from_their_hips() -> None:
    R = animate.rotation_matrix(0.0, 0.0, 0.0)
    com = np.array([0.0, 0.0, 0.7])
    origin = com - [BODY.com_x, 0.0, 0.0]
    straight = animate.leg_points(com, R, "LF", 0.0, 0.0, L1, L2, BODY)
    hip = origin + BODY.hip_position("LF")
    assert straight == pytest.approx(np.array([hip, hip - [0, 0, L1], hip - [0, 0, L1 + L2]]))
    # a positive angle swings the toe forward; the leg plane is the body's x-z plane
    swung = animate.leg_points(com, R, "RH", 0.3, 0.3, L1, L2, BODY)
    hip = origin + BODY.hip_position("RH")
    assert swung[2] - hip == pytest.approx([(L1 + L2) * math.sin(0.3), 0.0,
                                            -(L1 + L2) * math.cos(0.3)])
    # pitched nose-up, a leg straight down the body's -z axis swings its toe forward
    pitched = animate.leg_points(com, animate.rotation_matrix(0.0, -0.2, 0.0), "LF", 0.0, 0.0,
                                 L1, L2, BODY)
    assert pitched[2] - pitched[0] == pytest.approx([(L1 + L2) * math.sin(0.2), 0.0,
                                                     -(L1 + L2) * math.cos(0.2)])


def test_frames_sample_the_recording() -> None:
    time = np.round(np.arange(101) * 0.01, 10)
    assert list(animate.frame_indices(time, 10.0, 1.0)) == list(range(0, 101, 10))
    assert list(animate.frame_indices(time, 10.0, 2.0)) == list(range(0, 101, 20))
    assert len(animate.frame_indices(time[:1], 20.0, 1.0)) == 1


def test_view_follows_the_body() -> None:
    rec = animate.recording_from_arrays({
        "time": np.array([0.0, 1.0]), "plant.body.x": np.array([0.0, 3.0]),
        "plant.body.y": np.zeros(2), "plant.body.z": np.full(2, 0.55),
        "plant.body.roll": np.zeros(2), "plant.body.pitch": np.zeros(2),
        "plant.body.yaw": np.zeros(2)})
    scene = animate.make_figure(rec, "both")
    animate.draw_frame(scene, rec, animate.frame_geometry(rec, 1))
    side, top = (v.ax for v in scene.views)
    assert side.get_xlim() == pytest.approx((2.25, 3.75))
    assert side.get_ylim() == pytest.approx((-0.2, 1.3))
    assert top.get_ylim() == pytest.approx((-0.75, 0.75))


# ---------------------------------------------------------------------- errors
def _one_line_error(*argv: str) -> str:
    with pytest.raises(CliError) as info:
        _animate(*argv)
    message = str(info.value)
    assert "\n" not in message
    return message


def test_missing_folder(tmp_path: Path) -> None:
    assert "no such folder" in _one_line_error(str(tmp_path / "nowhere"))


def test_unknown_episode(evaluation_folder: Path) -> None:
    message = _one_line_error(str(evaluation_folder), "--episode", "7")
    assert "episode-7.npz" in message and "episodes: 0" in message


def test_no_body_pose(tmp_path: Path) -> None:
    np.savez(tmp_path / "signals.npz", time=np.arange(3.0), **{"plant.LF.hip.angle": np.zeros(3)})
    assert "no recorded body pose" in _one_line_error(str(tmp_path))


def test_mp4_without_ffmpeg(run_folder: Path, tmp_path: Path,
                            monkeypatch: pytest.MonkeyPatch) -> None:
    from matplotlib import animation as mpl_animation

    monkeypatch.setattr(mpl_animation.writers, "is_available", lambda name: False)
    message = _one_line_error(str(run_folder), "--out", str(tmp_path / "a.mp4"))
    assert "ffmpeg" in message and "a.gif" in message
    assert "expected a .gif" in _one_line_error(str(run_folder), "--out",
                                                str(tmp_path / "a.png"))
