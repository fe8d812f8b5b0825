"""Figures of recorded signals, drawn with matplotlib's Agg canvas (no display needed).

The figure is built on :class:`matplotlib.figure.Figure` directly, never through
``pyplot``, so drawing a plot changes no global backend and leaks no open figures.

A plot spanning more than :data:`LONG_SPAN` (some fifteen gait cycles) would draw its
signals as a solid block, so it shows the whole run as an envelope instead (each
signal's min-max band and mean over windows of one gait cycle, :func:`envelope`) with,
below it, the raw signals in three zoomed windows of a few gait cycles: the start, the
largest value and the end (:func:`zoom_windows`). Shorter plots draw every sample.
"""

from __future__ import annotations

import io
import math
import re
from collections.abc import Mapping
from typing import NamedTuple

import numpy as np

from controller.parameters import PAPER_TOE_NUMBER, ControllerParameters

FIGURE_WIDTH = 8.0  # in
AXES_HEIGHT = 2.4  # in, per unit group
ZOOM_HEIGHT = 2.0  # in, per unit group's row of zoomed windows
DPI = 110
LEGEND_MAX = 10  # more lines than this in one axes: no legend
GAIT_CYCLE = 2.0 * math.pi / ControllerParameters().omega  # s, one toe ellipse (0.21 s)
LONG_SPAN = 3.0  # s: a longer plot is drawn as an envelope with zoomed windows
ZOOM_CYCLES = 3  # gait cycles in each zoomed window
_LEG = re.compile(r"(?:^|\.)(" + "|".join(PAPER_TOE_NUMBER) + r")(?:\.|$)")


class Envelope(NamedTuple):
    """A signal's band over consecutive time windows: each window's mid time (s) and the
    minimum, maximum and mean of its finite samples (NaN where it has none)."""

    time: np.ndarray
    low: np.ndarray
    high: np.ndarray
    mean: np.ndarray


class ZoomWindow(NamedTuple):
    """A zoomed time window: its panel title, start and end (s), and the time of the
    largest value it is centred on (s; None for the start and the end)."""

    title: str
    start: float
    end: float
    event: float | None = None


def group_by_unit(names: list[str], units: Mapping[str, str]) -> dict[str, list[str]]:
    """Signal names grouped by unit, groups and names in first-seen order."""
    groups: dict[str, list[str]] = {}
    for name in names:
        groups.setdefault(units.get(name, ""), []).append(name)
    return groups


def legend_label(name: str) -> str:
    """``name``, with the paper's toe number beside a leg's name (``"plant.RH.toe.x"`` ->
    ``"plant.RH.toe.x (paper toe 1)"``); other names as they are."""
    match = _LEG.search(name)
    return f"{name} (paper toe {PAPER_TOE_NUMBER[match.group(1)]})" if match else name


def envelope(time: np.ndarray, values: np.ndarray, window: float = GAIT_CYCLE) -> Envelope:
    """Min, max and mean of ``values`` over consecutive windows of ``window`` s.

    Parameters
    ----------
    time : numpy.ndarray
        Sample times, s, non-decreasing.
    values : numpy.ndarray
        The signal, as long as ``time``; NaNs are left out of each window.
    window : float
        Width of a window, s (> 0); the first starts at ``time[0]``, the last may be
        shorter.

    Returns
    -------
    Envelope
        One entry per window that holds a sample.
    """
    time = np.asarray(time, dtype=float)
    values = np.asarray(values, dtype=float)
    if not window > 0.0:
        raise ValueError(f"envelope window must be > 0 s, got {window}")
    if time.size == 0:
        empty = np.array([])
        return Envelope(empty, empty, empty, empty)
    count = int(math.floor((time[-1] - time[0]) / window)) + 1
    starts = np.unique(np.searchsorted(time, time[0] + window * np.arange(count)))
    starts = starts[starts < time.size]
    ends = np.append(starts[1:], time.size)
    finite = np.isfinite(values)
    n = np.add.reduceat(finite.astype(float), starts)
    total = np.add.reduceat(np.where(finite, values, 0.0), starts)
    with np.errstate(invalid="ignore"):
        low = np.fmin.reduceat(np.where(finite, values, np.nan), starts)
        high = np.fmax.reduceat(np.where(finite, values, np.nan), starts)
        mean = np.where(n > 0, total / np.maximum(n, 1.0), np.nan)
    return Envelope(0.5 * (time[starts] + time[ends - 1]), low, high, mean)


def zoom_windows(time: np.ndarray, signals: Mapping[str, np.ndarray],
                 span: float = ZOOM_CYCLES * GAIT_CYCLE) -> list[ZoomWindow]:
    """The start, the largest value and the end of a run, ``span`` s each.

    The window of the largest value (the highest finite value of any of ``signals``) is
    centred on it, moved inside the run where it would overhang; it is left out when
    no signal has a finite value.

    Parameters
    ----------
    time : numpy.ndarray
        Sample times, s, non-decreasing (at least one).
    signals : mapping of str to numpy.ndarray
        The plotted signals by name, each as long as ``time``.
    span : float
        Width of each window, s (at most the run's).

    Returns
    -------
    list of ZoomWindow
        "start", "largest value, t = ... s" (when there is one) and "end", in that order.
    """
    time = np.asarray(time, dtype=float)
    t0, t1 = float(time[0]), float(time[-1])
    span = min(span, t1 - t0)
    out = [ZoomWindow("start", t0, t0 + span)]
    best, when = -math.inf, None
    for values in signals.values():
        values = np.asarray(values, dtype=float)
        finite = np.isfinite(values)
        if finite.any():
            i = int(np.argmax(np.where(finite, values, -np.inf)))
            if values[i] > best:
                best, when = float(values[i]), float(time[i])
    if when is not None:
        start = min(max(when - 0.5 * span, t0), t1 - span)
        out.append(ZoomWindow(f"largest value, t = {when:.2f} s", start, start + span, when))
    out.append(ZoomWindow("end", t1 - span, t1))
    return out


def render_png(
    time: np.ndarray,
    signals: Mapping[str, np.ndarray],
    units: Mapping[str, str],
    title: str,
) -> bytes:
    """Draw ``signals`` against ``time`` and return the PNG file's bytes.

    A plot over more than :data:`LONG_SPAN` s draws, per unit, the whole run's envelope
    above three zoomed windows (see the module's note); a shorter one draws every sample.

    Parameters
    ----------
    time : numpy.ndarray
        Sample times, s.
    signals : mapping of str to numpy.ndarray
        Each signal by name, as long as ``time``.
    units : mapping of str to str
        Each signal's unit (``"rad"``, ``"N.m"``, ...); signals sharing a unit share
        one axes, labelled with the unit.
    title : str
        The figure's title.

    Returns
    -------
    bytes
        A PNG image.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    time = np.asarray(time, dtype=float)
    for name, values in signals.items():
        if np.shape(values) != time.shape:
            raise ValueError(f"signal {name!r} has shape {np.shape(values)}, expected "
                             f"{time.shape} like time")
    groups = group_by_unit(list(signals), units) or {"": []}
    long = time.size > 1 and time[-1] - time[0] > LONG_SPAN
    height = (AXES_HEIGHT + ZOOM_HEIGHT) * len(groups) + 1.3 if long else \
        AXES_HEIGHT * len(groups) + 0.9
    fig = Figure(figsize=(FIGURE_WIDTH, height), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    if long:
        _draw_long(fig, time, signals, groups)
    else:
        axes = fig.subplots(len(groups), 1, sharex=True, squeeze=False)[:, 0]
        for ax, (unit, names) in zip(axes, groups.items(), strict=True):
            for name in names:
                ax.plot(time, signals[name], linewidth=1.0, label=legend_label(name))
            ax.set_ylabel(unit or "(no unit)")
            ax.grid(True, alpha=0.3)
            if 0 < len(names) <= LEGEND_MAX:
                ax.legend(fontsize="small", loc="best")
        axes[-1].set_xlabel("time (s)")
    fig.suptitle(title)
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    return buf.getvalue()


def _draw_long(fig, time: np.ndarray, signals: Mapping[str, np.ndarray],
               groups: Mapping[str, list[str]]) -> None:
    """Per unit group, the whole run's envelope above its three zoomed windows."""
    grid = fig.add_gridspec(2 * len(groups), 3,
                            height_ratios=[AXES_HEIGHT, ZOOM_HEIGHT] * len(groups))
    span = ZOOM_CYCLES * GAIT_CYCLE
    for g, (unit, names) in enumerate(groups.items()):
        ylabel = unit or "(no unit)"
        whole = fig.add_subplot(grid[2 * g, :])
        windows = zoom_windows(time, {n: signals[n] for n in names}, span)
        for i, name in enumerate(names):
            env = envelope(time, signals[name])
            whole.fill_between(env.time, env.low, env.high, color=f"C{i % 10}", alpha=0.25,
                               linewidth=0)
            whole.plot(env.time, env.mean, color=f"C{i % 10}", linewidth=1.0,
                       label=legend_label(name))
        for w in windows:
            whole.axvspan(w.start, w.end, color="0.5", alpha=0.15, linewidth=0)
            if w.event is not None:
                whole.axvline(w.event, color="0.3", linestyle="--", linewidth=0.8)
        whole.set_title(f"whole run: band min-max, line mean over {GAIT_CYCLE:.2f} s "
                        "windows (one gait cycle)", fontsize="small")
        whole.set_xlim(time[0], time[-1])
        whole.set_xlabel("time (s)")
        whole.set_ylabel(ylabel)
        whole.grid(True, alpha=0.3)
        if 0 < len(names) <= LEGEND_MAX:
            whole.legend(fontsize="x-small", loc="upper right")
        columns = (0, 1, 2) if len(windows) == 3 else (0, 2)
        for k, w in zip(columns, windows, strict=True):
            ax = fig.add_subplot(grid[2 * g + 1, k])
            keep = (time >= w.start) & (time <= w.end)
            for i, name in enumerate(names):
                ax.plot(time[keep], np.asarray(signals[name])[keep], color=f"C{i % 10}",
                        linewidth=1.0)
            if w.event is not None:
                ax.axvline(w.event, color="0.3", linestyle="--", linewidth=0.8)
            ax.set_xlim(w.start, w.end)
            ax.set_title(w.title, fontsize="small")
            ax.set_xlabel("time (s)")
            ax.set_ylabel(ylabel)
            ax.grid(True, alpha=0.3)
    fig.supxlabel(f"Shaded on the whole run: the zoomed windows below it ({ZOOM_CYCLES} gait "
                  f"cycles, {span:.2f} s each); dashed line: the time of the largest value.",
                  fontsize="small")
