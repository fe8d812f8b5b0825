"""Progress on stderr: a run's simulated time, training steps, evaluation episodes.

Every display here has two modes. On a terminal a tqdm bar redraws in place (the
terminal mode); into a file or pipe plain lines are written now and then (the
plain-log mode), so that a log reads well.

* :class:`RunProgress`: a run's simulated time and real-time factor, for long runs only
  (nothing is shown until the run has taken ``delay`` seconds of wall time).
* :class:`StepProgress`: a training run's agent steps, with the last episode's reward and
  the last evaluation's (silent on a non-terminal unless enabled).
* :func:`episode_progress`: one tick per finished evaluation episode.

The wall clock of the plain-log mode and of the decisions of when to show or redraw
(``delay``, ``interval``) can be injected (``clock=``), and so can the stream
(``stream=``); tqdm, imported only when a bar is drawn, keeps its own timer for the
rates it shows. This module imports nothing heavy (no torch).
"""

from __future__ import annotations

import sys
import time as _time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any, TextIO

DELAY = 3.0  # s of wall time before a run's progress is shown
INTERVAL_TTY = 0.2  # s between redraws of a run's bar on a terminal
INTERVAL_LOG = 10.0  # s between a run's lines into a file or pipe
STEP_INTERVAL_TTY = 0.5  # s between redraws of the training bar on a terminal
STEP_INTERVAL_LOG = 60.0  # s between training lines into a file or pipe


def _is_tty(stream: Any) -> bool:
    """Whether ``stream`` is a terminal (false for streams without ``isatty``)."""
    isatty = getattr(stream, "isatty", None)
    return bool(isatty and isatty())


def _bar(**options: Any) -> Any:
    """A tqdm bar that draws whenever it is updated (the callers throttle on their clock)."""
    from tqdm import tqdm

    return tqdm(mininterval=0, miniters=0, dynamic_ncols=True, **options)


class RunProgress:
    """The progress of a simulation from ``start`` to ``stop`` (s of simulated time).

    The tqdm bar counts simulated seconds (total ``stop - start``) and is followed by the
    same text as a plain line: ``t = 1.234 / 5.000 s, 0.51x real time, 7 s left`` (the
    real-time factor and the time left are averages since the start).

    Parameters
    ----------
    start, stop : float
        Simulated span, s.
    stream : text stream, optional
        Where to write (default ``sys.stderr``).
    delay : float
        Wall time, s, before the first report.
    interval : float, optional
        Wall time, s, between reports (default :data:`INTERVAL_TTY` on a terminal,
        :data:`INTERVAL_LOG` into a file or pipe).
    clock : callable
        Wall clock in s (default :func:`time.monotonic`).

    Attributes
    ----------
    shown : bool
        Whether anything has been written.
    """

    def __init__(self, start: float, stop: float, stream: TextIO | None = None,
                 delay: float = DELAY, interval: float | None = None,
                 clock: Callable[[], float] = _time.monotonic) -> None:
        if not stop > start:
            raise ValueError(f"progress needs stop > start, got start={start}, stop={stop}")
        self.start = float(start)
        self.stop = float(stop)
        self.stream = stream if stream is not None else sys.stderr
        self.delay = float(delay)
        self.clock = clock
        self.tty = _is_tty(self.stream)
        default = INTERVAL_TTY if self.tty else INTERVAL_LOG
        self.interval = default if interval is None else float(interval)
        self.began = clock()
        self.shown = False
        self._last = -float("inf")
        self._bar: Any = None

    def line(self, sim_time: float, now: float) -> str:
        """The text of one report at simulated time ``sim_time`` and wall clock ``now``.

        Parameters
        ----------
        sim_time : float
            Simulated time reached, s.
        now : float
            Wall clock, s (of ``clock``).

        Returns
        -------
        str
            ``t = ... / ... s, ...x real time, ... s left`` (no time left while the
            simulation has not moved).
        """
        rtf = (sim_time - self.start) / max(now - self.began, 1e-9)
        text = f"t = {sim_time:.3f} / {self.stop:.3f} s, {rtf:.3g}x real time"
        if rtf > 0:
            text += f", {max(self.stop - sim_time, 0.0) / rtf:.0f} s left"
        return text

    def update(self, sim_time: float) -> None:
        """Report that the simulation has reached ``sim_time`` (s), if it is time to.

        Parameters
        ----------
        sim_time : float
            Simulated time reached, s.
        """
        now = self.clock()
        if now - self.began < self.delay or now - self._last < self.interval:
            return
        self._last = now
        self._report(sim_time, now)

    def close(self, sim_time: float) -> None:
        """Write the final report (only when something was shown) and end the line.

        Parameters
        ----------
        sim_time : float
            Simulated time reached, s.
        """
        if not self.shown:
            return
        if not self.tty:
            self._report(sim_time, self.clock())
            return
        self._set(sim_time, self.clock())
        self._bar.close()  # draws once more, then ends the line

    def _report(self, sim_time: float, now: float) -> None:
        self.shown = True
        if not self.tty:
            self.stream.write(self.line(sim_time, now) + "\n")
            self.stream.flush()
        elif self._bar is None:
            self._bar = _bar(total=self.stop - self.start, initial=self._done(sim_time),
                             unit="s", file=self.stream, leave=True,
                             bar_format=self._format(sim_time, now))
        else:
            self._set(sim_time, now)
            self._bar.refresh()

    def _set(self, sim_time: float, now: float) -> None:
        self._bar.n = self._done(sim_time)
        self._bar.bar_format = self._format(sim_time, now)

    def _done(self, sim_time: float) -> float:
        return min(max(sim_time - self.start, 0.0), self.stop - self.start)

    def _format(self, sim_time: float, now: float) -> str:
        # the text follows the bar as it is (tqdm's postfix would start with ", ")
        return "{l_bar}{bar}| " + self.line(sim_time, now)


class StepProgress:
    """The progress of a training run in agent steps, with the latest rewards.

    ``update`` records named values (``ep_reward=...``, ``eval=...``) shown after the
    count as ``ep_reward -1100 eval -150.2``. On a terminal a tqdm bar (steps, elapsed and
    remaining time, steps per second, the values); into a file or pipe, when enabled, a
    plain line ``step 500 / 1000, 80 steps/s, ep_reward -1100 eval -150.2, 6 s left``.

    Parameters
    ----------
    total : int
        Agent steps of the whole run.
    stream : text stream, optional
        Where to write (default ``sys.stderr``).
    enabled : bool, optional
        Default: only when ``stream`` is a terminal.
    interval : float, optional
        Wall time, s, between reports unless forced (default :data:`STEP_INTERVAL_TTY` on
        a terminal, :data:`STEP_INTERVAL_LOG` into a file or pipe).
    initial : int
        Steps already done (a resumed run); rates count from here.
    clock : callable
        Wall clock in s (default :func:`time.monotonic`).
    """

    def __init__(self, total: int, stream: TextIO | None = None, enabled: bool | None = None,
                 interval: float | None = None, initial: int = 0,
                 clock: Callable[[], float] = _time.monotonic) -> None:
        self.total = max(int(total), 1)
        self.stream = stream if stream is not None else sys.stderr
        self.tty = _is_tty(self.stream)
        self.enabled = self.tty if enabled is None else bool(enabled)
        default = STEP_INTERVAL_TTY if self.tty else STEP_INTERVAL_LOG
        self.interval = default if interval is None else float(interval)
        self.clock = clock
        self.fields: dict[str, float] = {}
        self.initial = self.step = self._reported = int(initial)
        self.began = clock()
        self._last = -float("inf")
        self._bar: Any = None
        if self.enabled and self.tty:
            self._bar = _bar(total=self.total, initial=self.initial, unit="step",
                             file=self.stream, leave=True)

    def text(self) -> str:
        """The recorded values, ``name value`` each (4 significant digits)."""
        return " ".join(f"{k} {v:.4g}" for k, v in self.fields.items())

    def line(self, now: float) -> str:
        """The plain line of the current step at wall clock ``now`` (the plain-log mode)."""
        rate = (self.step - self.initial) / max(now - self.began, 1e-9)
        parts = [f"step {self.step} / {self.total}", f"{rate:.3g} steps/s"]
        if self.fields:
            parts.append(self.text())
        if rate > 0:
            parts.append(f"{max(self.total - self.step, 0) / rate:.0f} s left")
        return ", ".join(parts)

    def update(self, step: int, force: bool = False, **fields: float | None) -> None:
        """Record ``step`` and ``fields`` (``None`` values are skipped); report if it is time.

        Parameters
        ----------
        step : int
            Agent steps so far.
        force : bool
            Report now, however recent the last report.
        **fields : float or None
            Values to show, kept until replaced.
        """
        self.step = int(step)
        if fields:
            self.fields.update({k: v for k, v in fields.items() if v is not None})
        if not self.enabled:
            return
        now = self.clock()
        if not force and now - self._last < self.interval:
            return
        self._last = now
        self._report(now)

    def close(self) -> None:
        """Report the last step if it was not, and end the line."""
        if not self.enabled:
            return
        if self._bar is not None:
            self._bar.set_postfix_str(self.text(), refresh=False)
            self._bar.n = self.step
            self._bar.close()  # draws once more (with the average rate), ends the line
            self._bar = None
        elif self.step != self._reported:
            self._report(self.clock())

    def _report(self, now: float) -> None:
        self._reported = self.step
        if self._bar is not None:
            self._bar.set_postfix_str(self.text(), refresh=False)
            self._bar.update(self.step - self._bar.n)  # draws: no tqdm throttling here
        else:
            self.stream.write(self.line(now) + "\n")
            self.stream.flush()


@contextmanager
def episode_progress(total: int, label: str, enabled: bool = True,
                     stream: TextIO | None = None) -> Iterator[Callable[[dict], None]]:
    """Progress of an evaluation, one tick per finished episode record.

    On a terminal a tqdm bar (episodes done, how many reached the end, time left); into a
    file or pipe one plain line per episode. Yields the tick function (a no-op when
    ``enabled`` is false).

    Parameters
    ----------
    total : int
        Episodes to come.
    label : str
        What is evaluated (the bar's description, the lines' prefix).
    enabled : bool
        Show anything at all.
    stream : text stream, optional
        Where to write (default ``sys.stderr``).

    Yields
    ------
    callable
        ``tick(record)``, to call with each finished episode's record (``success``,
        ``seed``, ``reason``, ``distance``).
    """
    stream = sys.stderr if stream is None else stream
    if not enabled:
        yield lambda record: None
        return
    done = {"n": 0, "ends": 0}
    if stream.isatty():
        from tqdm import tqdm

        with tqdm(total=total, desc=label, unit="episode", file=stream, leave=False,
                  dynamic_ncols=True) as bar:
            def tick(record: dict) -> None:
                done["ends"] += bool(record.get("success"))
                bar.set_postfix_str(f"{done['ends']} at the end", refresh=False)
                bar.update(1)

            yield tick
        return

    began = _time.monotonic()

    def line(record: dict) -> None:
        done["n"] += 1
        done["ends"] += bool(record.get("success"))
        distance = record.get("distance")
        print(f"{label}: {done['n']}/{total} episodes, {done['ends']} at the end "
              f"(seed {record.get('seed')}: {record.get('reason')}"
              f"{'' if distance is None else f', {distance:.2f} m'}), "
              f"{_time.monotonic() - began:.0f} s", file=stream, flush=True)

    yield line
