"""A training recipe's results over several training seeds, reported as careful RL papers do.

One training run says little about a recipe: runs that differ only in their seed spread
widely. Following Agarwal et al. (2021, "Deep reinforcement learning at the edge of the
statistical precipice") and the definitions of their library, rliable, a recipe is
summarised by

* the interquartile mean (IQM) of the runs' scores: the 25 % trimmed mean, the mean of
  the middle half of the sorted scores (:func:`iqm`), robust to a single failed or lucky
  run yet less noisy than the median;
* a stratified percentile bootstrap confidence interval of it (:func:`iqm_interval`):
  runs are resampled with replacement within each task (e.g. each ramp), independently
  per task, the IQM is computed on the pooled resample, and the interval is the central
  percentiles of those IQMs.

Learning curves (evaluation reward against agent steps, read from a run's
``progress.csv`` with :func:`read_evaluation_curve`) are averaged over runs with a
bootstrap interval of the mean (:func:`mean_curve`), compared with a reward threshold
(:func:`crossing`) and drawn (:func:`plot_curves`).
"""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence
from functools import reduce
from pathlib import Path
from typing import Any

import numpy as np

#: Part of the sorted scores cut from each end by the interquartile mean.
TRIM = 0.25


def iqm(values: Sequence[float]) -> float:
    """Interquartile mean: the 25 % trimmed mean (scipy.stats.trim_mean).

    Parameters
    ----------
    values : sequence of float
        Scores of the runs (any unit; the result has the same).

    Returns
    -------
    float
        Mean of the values left once ``int(0.25 * n)`` are cut from each end of the
        sorted values.
    """
    from scipy.stats import trim_mean

    array = np.asarray(values, dtype=float)
    if array.size == 0:
        raise ValueError("iqm of no values: need at least one")
    return float(trim_mean(array, TRIM))


def iqm_interval(values_by_task: Mapping[str, Sequence[float]], confidence: float = 0.95,
                 resamples: int = 10_000, seed: int = 0) -> dict[str, Any]:
    """IQM of all runs with its stratified percentile bootstrap confidence interval.

    Each resample draws, for every task independently, as many of that task's runs as
    it has, with replacement; the IQM of the pooled draw is one bootstrap value. With
    one task this is the plain percentile bootstrap over runs.

    Parameters
    ----------
    values_by_task : mapping of str to sequence of float
        Each task's run scores (at least one run per task, one task).
    confidence : float
        Confidence level of the interval, in (0, 1).
    resamples : int
        Bootstrap resamples (>= 1).
    seed : int
        Seed of the numpy Generator: the same inputs and seed give the same interval.

    Returns
    -------
    dict
        ``iqm`` (of the pooled scores), ``low`` and ``high`` (the interval's bounds, the
        scores' unit), ``runs`` (runs per task), ``confidence``, ``resamples`` and
        ``method`` (``"stratified percentile bootstrap"``).
    """
    from scipy.stats import trim_mean

    tasks = {task: np.asarray(v, dtype=float).ravel() for task, v in values_by_task.items()}
    if not tasks or any(v.size == 0 for v in tasks.values()):
        runs = {t: v.size for t, v in tasks.items()}
        raise ValueError(f"iqm_interval needs at least one run per task, got {runs}")
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence}")
    if resamples < 1:
        raise ValueError(f"resamples must be >= 1, got {resamples}")
    pooled = np.concatenate(list(tasks.values()))
    point = iqm(pooled)
    if np.all(pooled == pooled[0]):  # every resample is the same sample
        low = high = point
    else:
        rng = np.random.default_rng(seed)
        draws = [v[rng.integers(0, v.size, size=(resamples, v.size))] for v in tasks.values()]
        stats = trim_mean(np.concatenate(draws, axis=1), TRIM, axis=1)
        alpha = 1.0 - confidence
        low, high = (float(q) for q in np.quantile(stats, [alpha / 2, 1.0 - alpha / 2]))
    return {"iqm": point, "low": low, "high": high,
            "runs": {task: int(v.size) for task, v in tasks.items()},
            "confidence": confidence, "resamples": resamples,
            "method": "stratified percentile bootstrap"}


def crossing(steps: Sequence[float], values: Sequence[float], threshold: float,
             walls: Sequence[float] | None = None) -> tuple[float | None, float | None]:
    """First point of a learning curve at which it reaches ``threshold``.

    Parameters
    ----------
    steps : sequence of float
        Agent steps of the evaluations, in order.
    values : sequence of float
        Evaluation rewards, as long as ``steps``; NaN entries are skipped.
    threshold : float
        Reward to reach (``>=``).
    walls : sequence of float, optional
        Training wall time of each evaluation, s, as long as ``steps``.

    Returns
    -------
    (step, wall) : tuple of float or None
        Agent steps and wall time (s) of the first evaluation with a reward of at least
        ``threshold``; ``(None, None)`` if none has. ``wall`` is None without ``walls``
        or where that entry is NaN.
    """
    steps = np.asarray(steps, dtype=float)
    values = np.asarray(values, dtype=float)
    if values.shape != steps.shape or (walls is not None and np.shape(walls) != steps.shape):
        raise ValueError(f"steps, values and walls must have one length, got {steps.shape}, "
                         f"{values.shape} and {None if walls is None else np.shape(walls)}")
    reached = np.flatnonzero(np.isfinite(values) & (values >= threshold))
    if reached.size == 0:
        return None, None
    i = int(reached[0])
    wall = None if walls is None else float(walls[i])
    return float(steps[i]), (wall if wall is not None and np.isfinite(wall) else None)


def read_evaluation_curve(progress_csv: str | Path) -> dict[str, np.ndarray]:
    """The evaluation rows of a training run's ``progress.csv``.

    Parameters
    ----------
    progress_csv : str or Path
        The run's log (:data:`agent.logging.CSV_COLUMNS`; a file without ``wall_s``
        reads with NaN wall times).

    Returns
    -------
    dict of str to numpy.ndarray
        ``step`` (agent steps), ``eval_reward`` and ``wall_s`` (training wall time, s)
        of the rows with an evaluation reward, sorted by step; of rows sharing a step
        the last one is kept.
    """
    from agent.logging import read_csv

    columns = read_csv(progress_csv)
    step = np.asarray(columns["step"], dtype=float)
    reward = np.asarray(columns["eval_reward"], dtype=float)
    wall = np.asarray(columns["wall_s"], dtype=float)
    rows = np.flatnonzero(~np.isnan(reward))
    rows = rows[np.argsort(step[rows], kind="stable")]
    last = np.append(step[rows][1:] != step[rows][:-1], True)  # last of each equal step
    rows = rows[last]
    return {"step": step[rows], "eval_reward": reward[rows], "wall_s": wall[rows]}


def mean_curve(curves: Sequence[Mapping[str, np.ndarray]], key: str = "eval_reward",
               confidence: float = 0.95, resamples: int = 2000,
               seed: int = 0) -> dict[str, Any]:
    """Mean learning curve over runs, with a percentile bootstrap interval of the mean.

    Parameters
    ----------
    curves : sequence of mapping of str to numpy.ndarray
        Each run's curve: ``step`` (agent steps, unique) and ``key``, as from
        :func:`read_evaluation_curve`.
    key : str
        The column averaged.
    confidence : float
        Confidence level of the interval, in (0, 1).
    resamples : int
        Bootstrap resamples of the runs (>= 1).
    seed : int
        Seed of the numpy Generator.

    Returns
    -------
    dict
        On the steps every run has: ``step``, ``mean`` (over runs), ``low`` and
        ``high`` (the interval, resampling whole runs with replacement), all numpy
        arrays, and ``runs`` (int).
    """
    if not curves:
        raise ValueError("mean_curve of no curves: need at least one run")
    if not 0.0 < confidence < 1.0 or resamples < 1:
        raise ValueError(f"need 0 < confidence < 1 and resamples >= 1, got {confidence} "
                         f"and {resamples}")
    steps = [np.asarray(c["step"], dtype=float) for c in curves]
    common = reduce(np.intersect1d, steps)
    if common.size == 0:
        raise ValueError(f"the {len(curves)} curves share no step")
    table = np.stack([np.asarray(c[key], dtype=float)[np.intersect1d(
        common, s, return_indices=True)[2]] for c, s in zip(curves, steps, strict=True)])
    n = table.shape[0]
    rng = np.random.default_rng(seed)
    draws = rng.integers(0, n, size=(resamples, n)) + n * np.arange(resamples)[:, None]
    counts = np.bincount(draws.ravel(), minlength=resamples * n).reshape(resamples, n)
    means = counts @ table / n  # (resamples, steps): each resample's mean curve
    alpha = 1.0 - confidence
    low, high = np.quantile(means, [alpha / 2, 1.0 - alpha / 2], axis=0)
    return {"step": common, "mean": table.mean(axis=0), "low": low, "high": high,
            "runs": int(n)}


def plot_curves(curves_by_label: Mapping[str, Sequence[Mapping[str, np.ndarray]]],
                path: str | Path, threshold: float | None = 3.0,
                reference: Mapping[str, float] | None = None, title: str = "") -> Path:
    """Draw each label's runs and mean learning curve in one axes, written as a PNG.

    Parameters
    ----------
    curves_by_label : mapping of str to sequence of mapping
        Each label's (e.g. ``"up 10 deg"``) run curves, as from
        :func:`read_evaluation_curve`: thin lines, with their mean and its 95 %
        bootstrap interval (:func:`mean_curve`) as a line over a shaded band.
    path : str or Path
        The PNG file, written atomically.
    threshold : float or None
        Reward drawn as a dashed horizontal line; None for none.
    reference : mapping of str to float, optional
        Agent steps a label reached the threshold in the paper, drawn as a dotted
        vertical line in the label's colour.
    title : str
        The axes' title.

    Returns
    -------
    Path
        ``path``.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from cosim.files import write_atomic

    from .plots import DPI, FIGURE_WIDTH

    fig = Figure(figsize=(FIGURE_WIDTH, 4.5), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    colours = {label: f"C{i % 10}" for i, label in enumerate(curves_by_label)}
    for label, curves in curves_by_label.items():
        colour = colours[label]
        for c in curves:
            ax.plot(c["step"], c["eval_reward"], color=colour, linewidth=0.6, alpha=0.35)
        if not curves:
            continue
        try:
            mean = mean_curve(curves)
        except ValueError:  # the runs share no step: the thin lines only
            ax.plot([], [], color=colour, linewidth=0.6, label=f"{label}: {len(curves)} runs")
            continue
        ax.fill_between(mean["step"], mean["low"], mean["high"], color=colour, alpha=0.2,
                        linewidth=0)
        ax.plot(mean["step"], mean["mean"], color=colour, linewidth=1.8,
                label=f"{label}: mean of {mean['runs']} runs, 95 % interval")
    if threshold is not None:
        ax.axhline(threshold, color="0.3", linestyle="--", linewidth=1.0,
                   label=f"reward {float(threshold)}")
    for label, steps in (reference or {}).items():
        ax.axvline(steps, color=colours.get(label, "0.5"), linestyle=":", linewidth=1.4,
                   label=f"paper, {label}: {steps:.0f} steps")
    ax.set_xlabel("agent steps")
    ax.set_ylabel("evaluation reward (mean of 2 episodes)")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize="small", loc="best")
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    return write_atomic(path, buf.getvalue())
