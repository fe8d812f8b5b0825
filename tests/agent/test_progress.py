"""Progress displays: a run's simulated time, training steps, evaluation episodes.

Each in its plain-log mode (a StringIO) and its terminal mode (a StringIO that says it is
a terminal, into which tqdm draws); the wall clock is a fake one moved by hand.
"""

from __future__ import annotations

import io
import subprocess
import sys
from pathlib import Path

import pytest

from agent.progress import RunProgress, StepProgress, episode_progress

ROOT = Path(__file__).resolve().parents[2]


class Clock:
    """A wall clock the test moves by hand (s)."""

    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


class Terminal(io.StringIO):
    """A stream that says it is a terminal."""

    def isatty(self) -> bool:
        return True


def draws(text: str) -> list[str]:
    """The successive redraws tqdm wrote (one per carriage return), trailing blanks cut."""
    return [d.rstrip() for d in text.split("\r")[1:]]


# --- a run's simulated time -------------------------------------------------------------

@pytest.mark.parametrize("stream", [io.StringIO, Terminal])
def test_short_runs_print_nothing(stream):
    clock, out = Clock(), stream()
    bar = RunProgress(0.0, 5.0, out, delay=3.0, clock=clock)
    clock.now += 2.9
    bar.update(4.0)
    bar.close(5.0)
    assert out.getvalue() == "" and not bar.shown


def test_long_runs_report_time_and_real_time_factor_into_a_log():
    clock, out = Clock(), io.StringIO()
    bar = RunProgress(1.0, 11.0, out, delay=3.0, clock=clock)
    clock.now += 4.0
    bar.update(3.0)  # 2 s simulated in 4 s: 0.5x real time, 8 s left -> 16 s
    clock.now += 1.0
    bar.update(3.5)  # too soon for another line into a file
    clock.now += 20.0
    bar.close(11.0)
    assert out.getvalue().splitlines() == [
        "t = 3.000 / 11.000 s, 0.5x real time, 16 s left",
        "t = 11.000 / 11.000 s, 0.4x real time, 0 s left",
    ]


def test_a_log_line_comes_every_interval():
    clock, out = Clock(), io.StringIO()
    bar = RunProgress(0.0, 100.0, out, delay=0.0, interval=10.0, clock=clock)
    for _ in range(25):
        clock.now += 1.0
        bar.update(clock.now - 100.0)
    assert len(out.getvalue().splitlines()) == 3  # at 1, 11 and 21 s


def test_a_terminal_gets_a_tqdm_bar_redrawn_in_place():
    clock, out = Clock(), Terminal()
    bar = RunProgress(0.0, 1.0, out, delay=0.0, clock=clock)
    for k in range(1, 5):
        clock.now += 0.5
        bar.update(0.25 * k)  # 0.25 s per 0.5 s: 0.5x real time
    bar.close(1.0)
    text = out.getvalue()
    assert text.endswith("\n") and text.count("\n") == 1
    shown = draws(text)
    assert len(shown) == 5  # four updates and the final report
    assert shown[0].startswith(" 25%|") and shown[0].endswith(
        "| t = 0.250 / 1.000 s, 0.5x real time, 2 s left")
    assert shown[-1] == "100%|" + "#" * 10 + "| t = 1.000 / 1.000 s, 0.5x real time, 0 s left"


def test_a_terminal_bar_waits_for_the_delay_and_redraws_at_most_every_interval():
    clock, out = Clock(), Terminal()
    bar = RunProgress(0.0, 10.0, out, delay=3.0, interval=0.5, clock=clock)
    for k in range(1, 41):
        clock.now += 0.25
        bar.update(0.25 * k)  # 1x real time
    bar.close(10.0)
    shown = draws(out.getvalue())
    assert len(shown) == 16  # from 3 s to 10 s every 0.5 s, and the final report
    assert shown[0].startswith(" 30%|") and shown[0].endswith("t = 3.000 / 10.000 s, "
                                                               "1x real time, 7 s left")


def test_progress_needs_a_span():
    with pytest.raises(ValueError, match="stop > start"):
        RunProgress(1.0, 1.0, io.StringIO())


# --- training steps -------------------------------------------------------------------

def test_steps_into_a_log_report_the_rewards_and_throttle():
    clock, out = Clock(), io.StringIO()
    bar = StepProgress(1000, stream=out, enabled=True, interval=3600, clock=clock)
    clock.now += 1.0
    bar.update(1, ep_reward=-1200.0)            # the first update is shown
    bar.update(2, ep_reward=-1100.0)            # throttled: not shown
    clock.now += 9.0
    bar.update(500, force=True, eval=-150.25)   # forced
    bar.update(600, eval=None)                  # None keeps the last value
    bar.close()                                 # 600 was not shown yet
    assert out.getvalue().splitlines() == [
        "step 1 / 1000, 1 steps/s, ep_reward -1200, 999 s left",
        "step 500 / 1000, 50 steps/s, ep_reward -1100 eval -150.2, 10 s left",
        "step 600 / 1000, 60 steps/s, ep_reward -1100 eval -150.2, 7 s left",
    ]


def test_steps_count_from_where_a_resumed_run_began():
    clock, out = Clock(), io.StringIO()
    bar = StepProgress(1000, stream=out, enabled=True, initial=400, clock=clock)
    clock.now += 2.0
    bar.update(500, force=True)
    bar.close()
    assert out.getvalue() == "step 500 / 1000, 50 steps/s, 10 s left\n"


def test_steps_are_silent_on_a_non_terminal_unless_enabled():
    quiet = io.StringIO()
    bar = StepProgress(10, stream=quiet)
    bar.update(5, force=True, ep_reward=1.0)
    bar.close()
    assert quiet.getvalue() == "" and not bar.enabled
    off = Terminal()
    bar = StepProgress(10, stream=off, enabled=False)
    bar.update(5, force=True)
    bar.close()
    assert off.getvalue() == ""


def test_steps_on_a_terminal_get_a_tqdm_bar():
    clock, out = Clock(), Terminal()
    bar = StepProgress(1000, stream=out, interval=3600, clock=clock)  # enabled: a terminal
    bar.update(1, force=True, ep_reward=-1200.0)
    bar.update(2, ep_reward=-1100.0)                # throttled: not drawn
    bar.update(500, force=True, eval=-150.25)
    bar.close()
    text = out.getvalue()
    assert text.endswith("\n") and text.count("\n") == 1
    shown = draws(text)
    assert len(shown) == 4  # when created, two forced updates, the final draw
    assert shown[0].startswith("  0%|") and "| 0/1000 [" in shown[0]
    assert "| 1/1000 [" in shown[1] and shown[1].endswith("step/s, ep_reward -1200]")
    assert shown[2].startswith(" 50%|") and "| 500/1000 [" in shown[2]
    assert shown[2].endswith("step/s, ep_reward -1100 eval -150.2]")
    assert "| 500/1000 [" in shown[3]


# --- evaluation episodes --------------------------------------------------------------

RECORDS = [{"seed": 7, "reason": "goal", "distance": 2.5, "success": True},
           {"seed": 8, "reason": "fell", "success": False}]


def test_episodes_into_a_log_are_a_line_each():
    out = io.StringIO()
    with episode_progress(2, "evaluate ramp", stream=out) as tick:
        for record in RECORDS:
            tick(record)
    lines = out.getvalue().splitlines()
    assert len(lines) == 2
    assert lines[0].startswith("evaluate ramp: 1/2 episodes, 1 at the end (seed 7: goal, "
                               "2.50 m), ")
    assert lines[1].startswith("evaluate ramp: 2/2 episodes, 1 at the end (seed 8: fell), ")


def test_episodes_on_a_terminal_get_a_tqdm_bar_that_goes_away():
    out = Terminal()
    with episode_progress(2, "evaluate ramp", stream=out) as tick:
        for record in RECORDS:
            tick(record)
    shown = draws(out.getvalue())  # tqdm throttles the ticks on its own timer
    assert shown[0].startswith("evaluate ramp:   0%|") and "| 0/2 [" in shown[0]
    assert shown[-1] == ""  # cleared (leave=False)


def test_episodes_disabled_show_nothing():
    out = Terminal()
    with episode_progress(2, "x", enabled=False, stream=out) as tick:
        tick(RECORDS[0])
    assert out.getvalue() == ""


def test_the_module_loads_neither_torch_nor_tqdm():
    code = "import sys, agent.progress; print('torch' in sys.modules, 'tqdm' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                         text=True, check=True)
    assert out.stdout.split() == ["False", "False"]
