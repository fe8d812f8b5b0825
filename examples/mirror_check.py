"""Is the trotting robot left-right symmetric? Run it, and its mirror image, and compare.

The reference model's hips are not symmetric (left 0.216 m, right -0.184 m from the
body's mid-plane). This script runs the fixed-centre trot on the minimal plant three
ways and prints yaw (rad) and lateral position y (m) every 0.5 s:
- as modelled;
- with symmetric hips (+-0.2 m);
- with the hips mirrored (left 0.184, right -0.216).
Then it compares the model with its exact mirror image (hips mirrored and the trot's
diagonal pairs swapped), and with itself after a 1e-9 m change of one hip. A symmetric
model gives mirrored motion (y, roll and yaw change sign). Differences larger than those
the 1e-9 m change makes are asymmetry, not chaos.

Run: .venv/bin/python examples/mirror_check.py [--ramp-deg -10] [--seconds 4] [--plant exudyn]
     [--symmetric-data]
"""

from __future__ import annotations

import argparse
import math
from dataclasses import replace

import numpy as np

from controller import LaelapsController
from cosim import Master
from cosim.master import matching_connections
from plant import LaelapsPlant, MinimalPlant
from plant.laelaps import LaelapsParameters

TROT = {"LF": 0.0, "RF": math.pi, "LH": math.pi, "RH": 0.0}
MIRRORED_TROT = {"LF": math.pi, "RF": 0.0, "LH": 0.0, "RH": math.pi}
POSE = ("x", "y", "z", "roll", "pitch", "yaw")
MIRROR_SIGN = np.array([1, -1, 1, -1, 1, -1])  # y, roll and yaw change sign
STEP = 1e-3  # s, the control period the master steps at
PRINT_EVERY = 0.5  # s, between the printed yaw and y values
PLANTS = {"minimal": MinimalPlant, "exudyn": LaelapsPlant}


def trot(hips: tuple[float, float], phases: dict[str, float], seconds: float,
         ramp_deg: float, reduced: bool = True, plant: str = "minimal",
         data: LaelapsParameters | None = None) -> np.ndarray:
    """Body pose (x, y, z m; roll, pitch, yaw rad) at each 1 ms step of a fixed-centre trot.

    ``data``: the robot's parameters (default the reference model's); ``hips`` replaces
    their lateral hip positions.
    """
    params = data or LaelapsParameters()
    params = replace(params, body=replace(params.body, hip_y_left=hips[0], hip_y_right=hips[1]))
    terrain = "flat" if ramp_deg == 0 else "ramp"
    comps = {"plant": PLANTS[plant](terrain=terrain, ramp_angle_deg=ramp_deg or 10.0,
                                    params=params, reduced=reduced),
             "controller": LaelapsController()}
    master = Master(comps, matching_connections(comps, "controller", "plant")
                    + matching_connections(comps, "plant", "controller"), step_size=STEP)
    for leg, phase in phases.items():
        master.set(f"controller.{leg}.trajectory.phase", phase)
    master.initialize()
    rows = []
    for _ in range(int(round(seconds / STEP))):
        master.step()
        rows.append([master.get(f"plant.body.{n}") for n in POSE])
    master.terminate()
    return np.array(rows)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ramp-deg", type=float, default=-10.0,
                        help="ramp angle, deg (negative down; 0: flat; default -10)")
    parser.add_argument("--seconds", type=float, default=4.0, help="trot length, s (default 4)")
    parser.add_argument("--plant", choices=sorted(PLANTS), default="minimal",
                        help="the reduced plant to trot (default minimal)")
    parser.add_argument("--symmetric-data", action="store_true",
                        help="compare with the mirror image on left-right symmetric data "
                             "(hips at +-0.2 m, planar links), where it must agree")
    args = parser.parse_args(argv)
    if not args.seconds > 0:
        parser.error(f"--seconds must be > 0, got {args.seconds}")
    model = LaelapsParameters().body
    hips = (model.hip_y_left, model.hip_y_right)
    every = int(round(PRINT_EVERY / STEP))
    for label, h in (("as modelled", hips), ("symmetric hips", (0.2, -0.2)),
                     ("hips mirrored", (-hips[1], -hips[0]))):
        pose = trot(h, TROT, args.seconds, args.ramp_deg, plant=args.plant)
        marks = ", ".join(f"{(i + 1) * STEP:.1f} s: {pose[i, 5]:+.3f}/{pose[i, 1]:+.3f}"
                          for i in range(every - 1, len(pose), every))
        print(f"{label:>15} (hips {h[0]:+.3f}, {h[1]:+.3f}) yaw/y: {marks}")
    data = LaelapsParameters().mirror_symmetric() if args.symmetric_data else None
    if data is not None:
        hips = (data.body.hip_y_left, data.body.hip_y_right)
    kw = {"plant": args.plant, "data": data}
    base = trot(hips, TROT, 1.0, args.ramp_deg, **kw)
    mirrored = trot((-hips[1], -hips[0]), MIRRORED_TROT, 1.0, args.ramp_deg, **kw)
    nudged = trot((hips[0] + 1e-9, hips[1]), TROT, 1.0, args.ramp_deg, **kw)
    print(f"{'symmetric' if data is not None else 'the reference'} data; largest difference, "
          "roll and yaw (rad), and of the whole pose (m, rad): the mirror image | the 1e-9 m "
          "change")
    for until in (0.05, 0.1, 0.2, 0.3, 0.5, 1.0):
        n = int(round(until / STEP))
        m = np.abs(base[:n] - MIRROR_SIGN * mirrored[:n]).max(axis=0)
        c = np.abs(base[:n] - nudged[:n]).max(axis=0)
        print(f"  first {until:.2f} s: {m[3]:.2e} {m[5]:.2e} {m.max():.2e} | "
              f"{c[3]:.2e} {c[5]:.2e} {c.max():.2e}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
