"""Figures of recorded signals, drawn with matplotlib's Agg canvas (no display needed).

The figure is built on :class:`matplotlib.figure.Figure` directly, never through
``pyplot``, so drawing a plot changes no global backend and leaks no open figures.
"""

from __future__ import annotations

import io
from collections.abc import Mapping

import numpy as np

FIGURE_WIDTH = 8.0  # in
AXES_HEIGHT = 2.4  # in, per unit group
DPI = 110
LEGEND_MAX = 10  # more lines than this in one axes: no legend


def group_by_unit(names: list[str], units: Mapping[str, str]) -> dict[str, list[str]]:
    """Signal names grouped by unit, groups and names in first-seen order."""
    groups: dict[str, list[str]] = {}
    for name in names:
        groups.setdefault(units.get(name, ""), []).append(name)
    return groups


def render_png(
    time: np.ndarray,
    signals: Mapping[str, np.ndarray],
    units: Mapping[str, str],
    title: str,
) -> bytes:
    """Draw ``signals`` against ``time`` and return the PNG file's bytes.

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
    fig = Figure(figsize=(FIGURE_WIDTH, AXES_HEIGHT * len(groups) + 0.9), dpi=DPI,
                 layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(len(groups), 1, sharex=True, squeeze=False)[:, 0]
    for ax, (unit, names) in zip(axes, groups.items(), strict=True):
        for name in names:
            ax.plot(time, signals[name], linewidth=1.0, label=name)
        ax.set_ylabel(unit or "(no unit)")
        ax.grid(True, alpha=0.3)
        if 0 < len(names) <= LEGEND_MAX:
            ax.legend(fontsize="small", loc="best")
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(title)
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    return buf.getvalue()
