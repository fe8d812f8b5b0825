"""The ``laelaps`` subcommands, one module each, in the order ``laelaps --help`` lists them.

A command module has ``NAME``, ``HELP``, ``add_arguments(parser)`` and ``main(args) ->
int``; it imports its heavy parts inside ``main``. The entry point
(``laelaps/cli.py``) imports this list and nothing else.
"""

from __future__ import annotations

from . import (
    animate,
    demo,
    evaluate,
    export_fmu,
    export_ssp,
    figures,
    info,
    replicate,
    report,
    results,
    robustness,
    run,
    select,
    sweep,
    train,
)

#: Every subcommand module, as ``laelaps --help`` lists them.
COMMANDS = (run, demo, info, train, evaluate, select, replicate, sweep, robustness, results,
            figures, animate, export_fmu, export_ssp, report)
