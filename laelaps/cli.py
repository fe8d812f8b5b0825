"""The ``laelaps`` command line: ``laelaps run SCENARIO``, ``laelaps demo``, ...

Each subcommand is a module of :mod:`laelaps.commands` with ``NAME``, ``HELP``,
``add_arguments(parser)`` and ``main(args) -> int``; this entry point imports the list
explicitly (:data:`laelaps.commands.COMMANDS`), and a command imports its heavy parts
(torch, Exudyn) only when it runs, so building the parser stays fast. The last line a
command prints to stdout is the path of its result folder.

Every expected failure (a bad scenario, a failed step, a missing file) prints
``laelaps: error: <one line>`` to stderr and exits with code 2, never a traceback.
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading
from collections.abc import Sequence
from typing import Any

from cosim import interrupt

from .commands import COMMANDS
from .options import CliError, one_line
from .running import EXIT_INTERRUPTED

PROG = "laelaps"
EXIT_ERROR = 2


# ---------------------------------------------------------------------- main
def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every registered subcommand."""
    parser = argparse.ArgumentParser(
        prog=PROG, description="Laelaps II slope-trotting co-simulation.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for command in COMMANDS:
        p = sub.add_parser(command.NAME, help=command.HELP, description=command.HELP)
        command.add_arguments(p)
        p.set_defaults(handler=command.main)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``laelaps`` console script; returns the exit code."""
    args = build_parser().parse_args(argv)
    from cosim import CosimError

    previous = _interrupt_on_signals()
    try:
        return int(args.handler(args) or 0)
    except (CliError, CosimError, OSError) as exc:
        print(f"{PROG}: error: {_describe(exc)}", file=sys.stderr)
        return EXIT_ERROR
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
        interrupt.clear()


def _raise_interrupt(signum: int, frame: Any) -> None:
    interrupt.request_stop()
    raise KeyboardInterrupt


def _interrupt_on_signals() -> dict[int, Any]:
    """Let Ctrl-C and a SIGTERM (``kill``, a scheduler's stop) take one path.

    A command then stops as on Ctrl-C: a training closes its evaluation process and keeps
    its last checkpoint, a run writes what it recorded, and the one-line "interrupted"
    replaces Python's silent death. The stop is also recorded (:mod:`cosim.interrupt`),
    so that a step a native solver cut short is not taken for a plant failure. Returns
    the handlers it replaced (none off the main thread, where signals cannot be handled).
    """
    if threading.current_thread() is not threading.main_thread():
        return {}
    return {signum: signal.signal(signum, _raise_interrupt)
            for signum in (signal.SIGINT, signal.SIGTERM)}


def _describe(exc: BaseException) -> str:
    if isinstance(exc, OSError) and exc.filename is not None:
        return one_line(f"{exc.filename}: {exc.strerror or exc}")
    return one_line(str(exc))


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
