"""``laelaps animate RUN``: an animation (GIF, or MP4 with ffmpeg) of a recorded run or
evaluation episode, the robot and the terrain around it, drawn headless."""

from __future__ import annotations

import argparse

NAME = "animate"
HELP = "an animation of a recorded run or evaluation episode (GIF or MP4)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from ..animate import add_arguments as add

    add(parser)


def main(args: argparse.Namespace) -> int:
    from ..animate import animate_command

    return animate_command(args)
