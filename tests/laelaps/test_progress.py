"""The progress bar: quiet for short runs, then simulated time and real-time factor."""

from __future__ import annotations

import io

import pytest

from laelaps.progress import Progress


class Clock:
    """A wall clock the test moves by hand (s)."""

    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_short_runs_print_nothing():
    clock, out = Clock(), io.StringIO()
    bar = Progress(0.0, 5.0, out, delay=3.0, clock=clock)
    clock.now += 2.9
    bar.update(4.0)
    bar.close(5.0)
    assert out.getvalue() == "" and not bar.shown


def test_long_runs_report_time_and_real_time_factor_into_a_log():
    clock, out = Clock(), io.StringIO()
    bar = Progress(1.0, 11.0, out, delay=3.0, clock=clock)
    clock.now += 4.0
    bar.update(3.0)  # 2 s simulated in 4 s: 0.5x real time, 8 s left -> 16 s
    clock.now += 1.0
    bar.update(3.5)  # too soon for another line into a file
    clock.now += 20.0
    bar.close(11.0)
    lines = out.getvalue().splitlines()
    assert len(lines) == 2
    assert "20.0%" in lines[0] and "t = 3.000 / 11.000 s" in lines[0]
    assert "0.500x real time" in lines[0] and "16 s left" in lines[0]
    assert "100.0%" in lines[1] and "0.400x real time" in lines[1]


def test_a_terminal_redraws_in_place_and_ends_the_line():
    clock, out = Clock(), Terminal()
    bar = Progress(0.0, 1.0, out, delay=0.0, clock=clock)
    for k in range(1, 5):
        clock.now += 0.5
        bar.update(0.25 * k)
    bar.close(1.0)
    text = out.getvalue()
    assert text.count("\r") == 5 and text.endswith("\n") and text.count("\n") == 1
    assert "[" + "#" * 28 + "]" in text


def test_progress_needs_a_span():
    with pytest.raises(ValueError, match="stop > start"):
        Progress(1.0, 1.0, io.StringIO())
