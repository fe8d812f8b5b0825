"""CSV/TensorBoard logger and the progress bar."""

from __future__ import annotations

import io
import math

import pytest

from agent.logging import CSV_COLUMNS, ProgressBar, RunLogger, read_csv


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


def test_progress_bar_shows_eval_reward_and_throttles():
    s = io.StringIO()
    bar = ProgressBar(1000, stream=s, enabled=True, min_interval=3600)
    bar.update(1, force=True, ep_reward=-1200.0)
    bar.update(2, ep_reward=-1100.0)                # throttled: not drawn
    bar.update(500, force=True, eval=-150.25)
    bar.close()
    text = s.getvalue()
    assert text.count("\r") == 2 and "500/1000" in text and "eval -150.2" in text
    assert "ep_reward -1100" in text and text.endswith("\n")
    quiet = io.StringIO()
    ProgressBar(10, stream=quiet).update(5, force=True)   # not a terminal: silent by default
    assert quiet.getvalue() == ""
