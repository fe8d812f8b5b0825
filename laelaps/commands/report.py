"""``laelaps report RUN``: remake the one-page ``report.html`` of a result folder."""

from __future__ import annotations

import argparse

NAME = "report"
HELP = "remake report.html, the one-page report of a run, evaluation or training folder"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the command's arguments to ``parser``."""
    parser.add_argument("run", metavar="RUN",
                        help="result folder of laelaps run, evaluate or train")


def main(args: argparse.Namespace) -> int:
    """Write the folder's report.html; print its path last."""
    from ..report import write_report

    print(write_report(args.run).resolve())
    return 0
