"""Plots: a PNG per figure, one axes per unit."""

from __future__ import annotations

import io

import numpy as np
import pytest
from matplotlib import image

from laelaps.plots import group_by_unit, render_png


def test_group_by_unit_keeps_first_seen_order():
    units = {"a.x": "m", "a.t": "N.m", "b.x": "m", "c": ""}
    assert group_by_unit(["a.x", "a.t", "b.x", "c"], units) == {
        "m": ["a.x", "b.x"], "N.m": ["a.t"], "": ["c"]}


def test_render_png_draws_the_signals():
    t = np.linspace(0.0, 1.0, 200)
    png = render_png(t, {"p.x": np.sin(6 * t), "p.tau": np.cos(6 * t)},
                     {"p.x": "m", "p.tau": "N.m"}, "Two units")
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    pixels = image.imread(io.BytesIO(png))
    height, width = pixels.shape[:2]
    assert width == 880 and height > 500  # 8 in at 110 dpi, two axes stacked
    assert pixels[..., :3].std() > 0.05  # not a blank canvas


def test_render_png_refuses_a_signal_of_the_wrong_length():
    with pytest.raises(ValueError, match="signal 'p.x' has shape"):
        render_png(np.zeros(3), {"p.x": np.zeros(4)}, {}, "bad")
