"""examples/train_sb3.py at tiny settings: SB3's TD3 trains on a registered task and is
evaluated, its table printed and its model saved."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

pytest.importorskip("stable_baselines3")


def _example():
    spec = importlib.util.spec_from_file_location("train_sb3", ROOT / "examples" / "train_sb3.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module   # its dataclass looks its module up there
    spec.loader.exec_module(module)
    return module


def _rows(out: str) -> list[list[str]]:
    """The markdown table's body rows, split into stripped cells (header, separator
    left out)."""
    lines = [line for line in out.splitlines() if line.startswith("|")]
    return [[c.strip() for c in line.strip("|").split("|")] for line in lines[2:]]


def test_td3_trains_on_a_registered_task_and_is_evaluated(tmp_path, capsys):
    from stable_baselines3 import TD3

    example = _example()
    saved = tmp_path / "td3.zip"
    code = example.main(["--steps", "24", "--learning-starts", "8", "--hidden", "32", "32",
                         "--batch-size", "16", "--time-limit", "2", "--episodes", "2",
                         "--save", str(saved)])
    out = capsys.readouterr().out
    assert code == 0, out
    assert "TD3 on laelaps/RampUp10-v0 (plant minimal): 24 steps, 16 updates" in out
    model = TD3.load(saved)
    assert model.num_timesteps == 24 and model.policy.actor.mu[0].out_features == 32
    rows = _rows(out)
    assert [r[0] for r in rows] == ["1000", "1001", "mean"]
    for _seed, ret, distance, drift, steps, end in rows[:2]:
        assert 1 <= int(steps) <= 2 and end in {"time limit", "roll", "pitch", "yaw",
                                                 "lateral drift", "goal", "plant failure"}
        assert float(distance) >= 0.0 and abs(float(drift)) < 1.0
        # the return is the summed reward: progress along the slope less twice the drift
        assert float(ret) == pytest.approx(float(distance) - 2 * abs(float(drift)), abs=3e-3)
    mean = rows[2]
    assert float(mean[1]) == pytest.approx((float(rows[0][1]) + float(rows[1][1])) / 2,
                                           abs=1e-3)


def test_bad_arguments_are_refused():
    example = _example()
    for argv in (["--steps", "0"], ["--plant", "mujoco"], ["--learning-starts", "-1"]):
        with pytest.raises(SystemExit) as info:
            example.main(argv)
        assert info.value.code == 2
