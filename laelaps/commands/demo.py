"""``laelaps demo``: the shipped up-ramp policy climbing, else the open-loop trot."""

from __future__ import annotations

import argparse
from pathlib import Path

import laelaps_data

from ..options import CliError, add_run_options, preset_overlay

NAME = "demo"
#: The folder the demo's files below are taken from; None: the shipped ones
#: (:func:`laelaps_data.data_root`: the checkout's root, or the installed package).
ROOT: Path | None = None
DEMO_SCENARIO = "scenarios/ramp_up_10_open_loop.toml"
DEMO_FALLBACK = "scenarios/controller_servo.toml"  # while DEMO_SCENARIO does not exist
DEMO_POLICY = "policies/ramp_up_10.pt"
DEMO_TASK = "scenarios/ramp_up_10.toml"
DEMO_TIME_LIMIT = 30.0  # s of simulated time for the demo episode
HELP = f"the shipped policy climbing the 10 deg ramp (else {DEMO_SCENARIO})"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_run_options(parser)
    parser.add_argument("--open-loop", action="store_true",
                        help=f"run {DEMO_SCENARIO} even when a trained policy is shipped")
    parser.add_argument("--plant", metavar="NAME", default=None,
                        help="plant preset for the policy's episode (default exudyn; "
                             "minimal: the faster minimal-coordinate plant)")


def demo_root() -> Path:
    """The folder that holds the demo's ``scenarios/`` and ``policies/`` files."""
    return laelaps_data.data_root() if ROOT is None else ROOT


def demo_scenario(root: Path | None = None) -> Path:
    """The demo's scenario file: DEMO_SCENARIO, or DEMO_FALLBACK while it does not exist
    (below ``root``; None: :func:`demo_root`)."""
    root = demo_root() if root is None else root
    for candidate in (DEMO_SCENARIO, DEMO_FALLBACK):
        path = root / candidate
        if path.is_file():
            return path
    raise CliError(f"no demo scenario: neither {root / DEMO_SCENARIO} nor "
                   f"{root / DEMO_FALLBACK} exists")


def main(args: argparse.Namespace) -> int:
    """``laelaps demo``: the shipped up-ramp policy climbing, else the open-loop trot.

    With DEMO_POLICY shipped, one evaluation episode of it on its 10 deg up-ramp task
    DEMO_TASK, on the reduced Exudyn plant (``--plant minimal`` for the faster
    minimal-coordinate plant), and its figures; ``--open-loop`` (or no policy) runs
    DEMO_SCENARIO.
    """
    root = demo_root()
    policy = root / DEMO_POLICY
    if policy.is_file() and not args.open_loop and args.stop_time is None:
        from ..evaluating import run_evaluation

        plant = args.plant or "exudyn"
        print(f"demo: the shipped policy {DEMO_POLICY} on {DEMO_TASK}, {plant} plant (one "
              f"episode, up to {DEMO_TIME_LIMIT:g} s simulated; --plant minimal is faster, "
              f"--open-loop runs the open-loop trot)", flush=True)
        folder, report = run_evaluation(str(policy), root / DEMO_TASK, episodes=1,
                                        time_limit=DEMO_TIME_LIMIT, start_jitter=0.0,
                                        out=Path(args.out),
                                        overlays=(preset_overlay("plant", plant),))
        pictures = sorted(folder.glob("*.png"))
        ep = report["episode"][0]
        print(f"  reached the ramp's end: {ep['success']} ({ep['reason']}) at "
              f"{ep['sim_time']:.1f} s, distance {ep['distance']:.3f} m, drift "
              f"{ep['drift']:+.3f} m, max |yaw| {ep['max_yaw']:.3f} rad, max |torque| "
              f"{ep['max_torque']:.1f} N.m")
        print(f"  pictures: {', '.join(p.name for p in pictures)} in the folder below")
        print(folder.resolve())
        return 0
    from ..running import run_scenario

    return run_scenario(demo_scenario(root), Path(args.out), args.stop_time,
                        progress=not args.no_progress)


