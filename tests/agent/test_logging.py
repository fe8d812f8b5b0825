"""CSV/TensorBoard logger."""

from __future__ import annotations

import math

import pytest

from agent.logging import CSV_COLUMNS, RunLogger, read_csv


def test_logger_rows_and_resume_truncation(tmp_path):
    with RunLogger(tmp_path, tensorboard=False) as log:
        log.log(100, episode=1, episode_reward=-5.5, critic_loss=0.25, steps_per_s=80.0)
        log.log(500, episode=2, eval_reward=-1.125)
        log.log(700, episode=3, episode_reward=-4.0)
    rows = read_csv(tmp_path / "progress.csv")
    assert tuple(rows) == CSV_COLUMNS and rows["step"] == [100.0, 500.0, 700.0]
    assert rows["eval_reward"][1] == -1.125 and math.isnan(rows["eval_reward"][0])
    with RunLogger(tmp_path, resume_step=500, tensorboard=False) as log:   # resumed at 500
        log.log(600, episode=3, episode_reward=-3.0)
    assert read_csv(tmp_path / "progress.csv")["step"] == [100.0, 500.0, 600.0]
    with RunLogger(tmp_path, tensorboard=False) as log, pytest.raises(KeyError, match="reward"):
        log.log(1, reward=1.0)

