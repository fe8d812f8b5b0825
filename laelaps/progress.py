"""Progress on stderr: a run's simulated time, an evaluation's episodes.

:class:`Progress` shows a run's simulated time and real-time factor, for long runs only:
nothing is shown until the run has taken ``delay`` seconds of wall time, so short runs
stay quiet. On a terminal the bar redraws in place; into a file or pipe it writes a
plain line now and then. :func:`episode_progress` ticks once per evaluation episode
(tqdm on a terminal, a line per episode in a log).
"""

from __future__ import annotations

import sys
import time as _time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import TextIO

DELAY = 3.0  # s of wall time before anything is shown
INTERVAL_TTY = 0.2  # s between redraws on a terminal
INTERVAL_LOG = 10.0  # s between lines into a file or pipe
WIDTH = 28  # characters of bar


class Progress:
    """Report the progress of a simulation from ``start`` to ``stop`` (s of simulated time).

    Parameters
    ----------
    start, stop : float
        Simulated span, s.
    stream : text stream, optional
        Where to write (default ``sys.stderr``).
    delay : float
        Wall time, s, before the first report.
    clock : callable
        Wall clock in s (default :func:`time.monotonic`).
    """

    def __init__(self, start: float, stop: float, stream: TextIO | None = None,
                 delay: float = DELAY, clock: Callable[[], float] = _time.monotonic) -> None:
        if not stop > start:
            raise ValueError(f"progress needs stop > start, got start={start}, stop={stop}")
        self.start = float(start)
        self.stop = float(stop)
        self.stream = stream if stream is not None else sys.stderr
        self.delay = float(delay)
        self.clock = clock
        isatty = getattr(self.stream, "isatty", None)
        self.tty = bool(isatty and isatty())
        self.interval = INTERVAL_TTY if self.tty else INTERVAL_LOG
        self.began = clock()
        self.shown = False
        self._last = -float("inf")

    def line(self, sim_time: float, now: float) -> str:
        """The text of one report at simulated time ``sim_time`` and wall clock ``now``."""
        span = self.stop - self.start
        done = min(max((sim_time - self.start) / span, 0.0), 1.0)
        wall = max(now - self.began, 1e-9)
        rtf = (sim_time - self.start) / wall
        filled = int(round(done * WIDTH))
        bar = "#" * filled + "-" * (WIDTH - filled)
        eta = f"{(span - (sim_time - self.start)) / rtf:6.0f} s left" if rtf > 0 else ""
        return (f"[{bar}] {100 * done:5.1f}%  t = {sim_time:.3f} / {self.stop:.3f} s  "
                f"{rtf:7.3f}x real time  {eta}").rstrip()

    def update(self, sim_time: float) -> None:
        """Report that the simulation has reached ``sim_time`` (s), if it is time to."""
        now = self.clock()
        if now - self.began < self.delay or now - self._last < self.interval:
            return
        self._last = now
        self._write(self.line(sim_time, now))

    def close(self, sim_time: float) -> None:
        """Write the final report (only when something was shown) and end the line."""
        if not self.shown:
            return
        self._write(self.line(sim_time, self.clock()))
        if self.tty:
            self.stream.write("\n")
        self.stream.flush()

    def _write(self, text: str) -> None:
        if self.tty:
            self.stream.write("\r" + text + "\x1b[K")
        else:
            self.stream.write(text + "\n")
        self.stream.flush()
        self.shown = True


@contextmanager
def episode_progress(total: int, label: str, enabled: bool = True,
                     stream: TextIO | None = None) -> Iterator[Callable[[dict], None]]:
    """Progress of an evaluation, one tick per finished episode record.

    On a terminal a tqdm bar (episodes done, how many reached the end, time left); into a
    file or pipe one plain line per episode. Yields the tick function (a no-op when
    ``enabled`` is false).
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
