"""laelaps.aggregate: IQM with stratified bootstrap intervals, and learning curves."""

from __future__ import annotations

import math

import numpy as np
import pytest

from agent.logging import CSV_COLUMNS
from laelaps.aggregate import (
    crossing,
    iqm,
    iqm_interval,
    mean_curve,
    plot_curves,
    read_evaluation_curve,
)


def test_iqm_is_the_mean_of_the_middle_half():
    assert iqm([1, 2, 3, 4]) == pytest.approx(2.5)   # cuts int(0.25 * 4) = 1 per end
    # 8 values: 2 cut from each end, whatever their size -> mean of 3, 4, 5, 6
    assert iqm([-100, 1, 3, 4, 5, 6, 7, 1000]) == pytest.approx(4.5)
    assert iqm([5.0]) == 5.0
    with pytest.raises(ValueError, match="no values"):
        iqm([])


def test_interval_holds_the_iqm_is_seeded_and_widens_with_spread():
    rng = np.random.default_rng(1)
    values = {"up": rng.normal(3.0, 0.5, 10), "down": rng.normal(2.0, 0.5, 10)}
    result = iqm_interval(values, resamples=2000)
    assert result["low"] < result["iqm"] < result["high"]
    assert result["iqm"] == pytest.approx(iqm(np.concatenate(list(values.values()))))
    assert result["runs"] == {"up": 10, "down": 10}
    assert result["method"] == "stratified percentile bootstrap"
    assert iqm_interval(values, resamples=2000) == result
    assert iqm_interval(values, resamples=2000, seed=1) != result
    wide = iqm_interval({k: 4.0 * v for k, v in values.items()}, resamples=2000)
    assert wide["high"] - wide["low"] > 2.0 * (result["high"] - result["low"])
    narrow = iqm_interval(values, confidence=0.5, resamples=2000)
    assert result["low"] < narrow["low"] < narrow["high"] < result["high"]


def test_equal_values_give_a_point_interval():
    result = iqm_interval({"up": [0.1] * 5, "down": [0.1] * 3})
    assert result["low"] == result["high"] == result["iqm"] == pytest.approx(0.1)
    with pytest.raises(ValueError, match="at least one run"):
        iqm_interval({"up": [1.0], "down": []})


def test_stratified_resampling_never_mixes_tasks():
    # each resample keeps 5 zeros and 5 ones: its IQM is always exactly 0.5
    stratified = iqm_interval({"a": [0.0] * 5, "b": [1.0] * 5})
    assert stratified["low"] == stratified["high"] == stratified["iqm"] == 0.5
    pooled = iqm_interval({"all": [0.0] * 5 + [1.0] * 5})   # one task: plain bootstrap
    assert pooled["iqm"] == 0.5 and pooled["low"] < 0.5 < pooled["high"]


def test_crossing_finds_the_first_evaluation_at_the_threshold():
    steps = [0, 500, 1000, 1500, 2000]
    rewards = [0.5, math.nan, 3.0, 2.0, 4.0]
    walls = [0.0, 10.0, 20.0, 30.0, 40.0]
    assert crossing(steps, rewards, 3.0, walls) == (1000.0, 20.0)
    assert crossing(steps, rewards, 3.5, walls) == (2000.0, 40.0)
    assert crossing(steps, rewards, 5.0, walls) == (None, None)
    assert crossing(steps, rewards, 3.0) == (1000.0, None)
    assert crossing(steps, rewards, 3.0, [math.nan] * 5) == (1000.0, None)
    assert crossing(steps, [math.nan] * 5, -1.0) == (None, None)


def _write_progress(path, rows, columns=CSV_COLUMNS):
    lines = [",".join(columns)]
    for row in rows:
        lines.append(",".join("" if row.get(c) is None else str(row[c]) for c in columns))
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def test_read_evaluation_curve_keeps_the_evaluation_rows_sorted_last_wins(tmp_path):
    assert tuple(CSV_COLUMNS) == ("step", "episode", "episode_reward", "eval_reward",
                                  "critic_loss", "actor_loss", "q_mean", "steps_per_s",
                                  "wall_s")
    rows = [
        {"step": 200, "episode": 1, "episode_reward": 0.3, "critic_loss": 0.1, "wall_s": 5},
        {"step": 500, "eval_reward": 1.0, "wall_s": 12.5},
        {"step": 400, "episode": 2, "episode_reward": 0.8, "wall_s": 10},
        {"step": 0, "eval_reward": 0.1, "wall_s": 0.0},
        {"step": 1000, "eval_reward": 2.0, "wall_s": 25},
        {"step": 1000, "eval_reward": 2.5, "wall_s": 26},   # a resume re-evaluated it
    ]
    curve = read_evaluation_curve(_write_progress(tmp_path / "progress.csv", rows))
    np.testing.assert_array_equal(curve["step"], [0, 500, 1000])
    np.testing.assert_array_equal(curve["eval_reward"], [0.1, 1.0, 2.5])
    np.testing.assert_array_equal(curve["wall_s"], [0.0, 12.5, 26.0])

    old = _write_progress(tmp_path / "old.csv", rows, CSV_COLUMNS[:-1])   # no wall_s
    curve = read_evaluation_curve(old)
    np.testing.assert_array_equal(curve["eval_reward"], [0.1, 1.0, 2.5])
    assert np.isnan(curve["wall_s"]).all() and curve["wall_s"].shape == (3,)


def test_mean_curve_averages_the_common_steps():
    curves = [
        {"step": np.array([0.0, 500, 1000, 1500]), "eval_reward": np.array([0.0, 1, 2, 3])},
        {"step": np.array([0.0, 500, 1000]), "eval_reward": np.array([1.0, 2, 3])},
        {"step": np.array([0.0, 1000, 2000]), "eval_reward": np.array([2.0, 4, 9])},
    ]
    mean = mean_curve(curves)
    np.testing.assert_array_equal(mean["step"], [0, 1000])
    np.testing.assert_allclose(mean["mean"], [1.0, 3.0])
    assert mean["runs"] == 3
    assert np.all(mean["low"] < mean["mean"]) and np.all(mean["mean"] < mean["high"])
    assert np.all(mean["low"] >= [0.0, 2.0]) and np.all(mean["high"] <= [2.0, 4.0])
    assert mean_curve(curves)["low"].tolist() == mean["low"].tolist()   # seeded
    with pytest.raises(ValueError, match="no curves"):
        mean_curve([])
    with pytest.raises(ValueError, match="share no step"):
        mean_curve([curves[0], {"step": np.array([7.0]), "eval_reward": np.array([1.0])}])


def test_plot_curves_writes_a_png(tmp_path):
    rng = np.random.default_rng(0)
    steps = np.arange(0.0, 5001.0, 500.0)

    def run(rate):
        return {"step": steps, "eval_reward": 4.0 * (1.0 - np.exp(-steps / rate))
                + rng.normal(0.0, 0.2, steps.size)}

    path = plot_curves({"up 10 deg": [run(1500), run(2000), run(1800)],
                        "down 10 deg": [run(3000), run(3500)]},
                       tmp_path / "figs" / "curves.png",
                       reference={"up 10 deg": 2500, "down 10 deg": 4000}, title="ramps")
    assert path == tmp_path / "figs" / "curves.png"
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 1000
    assert [p.name for p in path.parent.iterdir()] == ["curves.png"]   # no temporary left
