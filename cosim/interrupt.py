"""A stop asked for by a signal (Ctrl-C, SIGTERM), kept where a native solver cannot hide it.

Python raises ``KeyboardInterrupt`` from its signal handler wherever the interpreter is
when the signal is handled. Inside a native solver's step (Exudyn's ``SolveSteps``) the
exception does not reach the caller: the solver stops short and reports a failed step,
which would be recorded as a plant failure and the run go on. So the handler that a
command line installs (``laelaps``) first calls :func:`request_stop`, and a component
whose step failed asks :func:`stop_requested` before it retries or reports a failure,
raising ``KeyboardInterrupt`` itself when a stop was asked for.
"""

from __future__ import annotations

_requested = False


def request_stop() -> None:
    """Record that a signal asked the process to stop."""
    global _requested
    _requested = True


def stop_requested() -> bool:
    """Whether a signal asked the process to stop since the last :func:`clear`."""
    return _requested


def clear() -> None:
    """Forget a recorded stop (when the command that handled it has ended)."""
    global _requested
    _requested = False
