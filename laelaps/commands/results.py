"""``laelaps results``: regenerate docs/results.md's numbers and figures (the evaluation plan)."""

from __future__ import annotations

import argparse

NAME = "results"
HELP = "regenerate docs/results.md's numbers and figures (the evaluation plan)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", metavar="DIR", default="runs/results",
                        help="folder of the evaluations, tables and figures (default "
                             "runs/results; entries already there are reused)")
    parser.add_argument("--workers", type=int, default=2, metavar="N",
                        help="processes per evaluation (default 2)")
    parser.add_argument("--only", metavar="TEXT", default=None,
                        help="run only the entries whose label contains TEXT")
    parser.add_argument("--cards", action="store_true",
                        help="also write the figures into policies/*.toml and *.pt")


def main(args: argparse.Namespace) -> int:
    from ..reproduce import results_command

    return results_command(args)
