"""``laelaps figures``: re-make the paper's figures from training and evaluation runs."""

from __future__ import annotations

import argparse

NAME = "figures"
HELP = "re-make the paper's figures from training and evaluation runs"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--train", metavar="RUN", action="append", default=[],
                        help="training run folder (with progress.csv); repeatable")
    parser.add_argument("--eval", metavar="LABEL=FOLDER", action="append", default=[],
                        help="evaluation folder from laelaps evaluate, with a legend label")
    parser.add_argument("--out", metavar="DIR", default="docs/figures",
                        help="folder for the PNGs (default docs/figures)")


def main(args: argparse.Namespace) -> int:
    from ..figures import figures_command

    return figures_command(args)
