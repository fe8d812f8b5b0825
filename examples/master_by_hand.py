"""A co-simulation built by hand: the robot plant and its controller in one cosim.Master.

Shows the whole API a scenario file hides: construct the two components, list the
connections as ("source.output", "target.input") pairs, set the free inputs (the ellipse
centres an agent would choose), initialise, run, read variables by name, record signals,
and take a snapshot to go back in time. The plant is the reduced Exudyn robot on a 10 deg
ramp; the controller is the 1 kHz toe planner, leg IK and joint PIDs.

Prints the body pose after ``--seconds`` and checks that restoring the snapshot taken at
``--snapshot-at`` and running again gives the same pose to the last bit.

Run: .venv/bin/python examples/master_by_hand.py [--seconds 1.0] [--snapshot-at 0.5]
     [--xc 0.0] [--yc -0.525]
"""

from __future__ import annotations

import argparse
import time

from controller import LaelapsController
from cosim import Master
from plant import LEGS, LaelapsPlant

STEP = 1e-3  # s, the control period: the master's communication step
POSE = ("x", "y", "z", "roll", "pitch", "yaw")
JOINTS = ("hip", "knee")


def connections() -> list[tuple[str, str]]:
    """Every wire between controller and plant, as ``("source.output", "target.input")``.

    The controller drives each motor's torque (N.m); the plant returns each motor's angle
    (rad) and velocity (rad/s). ``cosim.master.matching_connections(components,
    "controller", "plant")`` builds the same list from the variables' names.
    """
    pairs = []
    for leg in LEGS:
        for joint in JOINTS:
            pairs.append((f"controller.{leg}.{joint}.torque", f"plant.{leg}.{joint}.torque"))
            for signal in ("angle", "velocity"):
                pairs.append((f"plant.{leg}.{joint}.{signal}",
                              f"controller.{leg}.{joint}.{signal}"))
    return pairs


def build(xc: float = 0.0, yc: float = -0.525) -> Master:
    """The plant and the controller, connected, with every ellipse centre at (xc, yc) m.

    Returns
    -------
    Master
        Not yet initialised.
    """
    components = {
        "plant": LaelapsPlant(terrain="ramp", ramp_angle_deg=10.0, reduced=True),
        "controller": LaelapsController(),
    }
    master = Master(components, connections(), step_size=STEP)
    for leg in LEGS:  # free inputs: what the learned layer would set once per agent period
        master.set(f"controller.{leg}.toe.xc", xc)
        master.set(f"controller.{leg}.toe.yc", yc)
    return master


def pose(master: Master) -> tuple[float, ...]:
    """The body's position (m) and attitude (rad, z-y-x) now."""
    return tuple(master.get(f"plant.body.{name}") for name in POSE)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=1.0, help="run length, s (default 1)")
    parser.add_argument("--snapshot-at", type=float, default=0.5,
                        help="time of the snapshot, s (default 0.5)")
    parser.add_argument("--xc", type=float, default=0.0,
                        help="ellipse centre x of every leg, m (default 0, a zero action)")
    parser.add_argument("--yc", type=float, default=-0.525,
                        help="ellipse centre y of every leg, m (default -0.525)")
    args = parser.parse_args(argv)
    if not 0.0 < args.snapshot_at < args.seconds:
        parser.error(f"--snapshot-at must be in (0, --seconds), got {args.snapshot_at}")

    master = build(args.xc, args.yc)
    print(f"order of a macro step: {' then '.join(master.order)}; "
          f"{len(master.connections)} connections")
    recorder = master.add_recorder(["plant.body.x", "plant.body.z", "controller.*.torque"])
    began = time.perf_counter()
    master.initialize(start_time=0.0, stop_time=args.seconds)
    master.run(args.snapshot_at)
    snapshot = master.snapshot()
    master.run(args.seconds)
    first = pose(master)
    wall = time.perf_counter() - began
    torques = [n for n in recorder.names if n.endswith("torque")]
    peak = max(abs(recorder[n]).max() for n in torques)

    master.restore(snapshot)  # back to t = snapshot_at; the recorder forgets the later rows
    rows_at_snapshot = len(recorder)
    master.run(args.seconds)
    again = pose(master)
    master.terminate()

    print(f"after {args.seconds:g} s ({wall:.1f} s of wall time):")
    print("| " + " | ".join(f"{n} ({'m' if n in 'xyz' else 'rad'})" for n in POSE) + " |")
    print("|" + "---|" * len(POSE))
    print("| " + " | ".join(f"{v:+.4f}" for v in first) + " |")
    print(f"largest |torque| commanded: {peak:.1f} N.m; recorded {len(recorder)} rows "
          f"({rows_at_snapshot} at the snapshot)")
    print(f"restored the snapshot of t = {args.snapshot_at:g} s and ran again: "
          f"{'the same pose, bit for bit' if again == first else 'a different pose'}")
    return 0 if again == first else 1


if __name__ == "__main__":
    raise SystemExit(main())
