"""Conditioning of the plants: how far does a 1e-9 m change of the hips move the trot?

Runs the fixed-centre trot up the 10 deg ramp (the reference controller, a reduced plant)
twice, the second time with the left hips moved 1e-9 m outward, and prints a table of
the largest roll and yaw difference between the two runs (rad) and the first run's yaw
(rad) and lateral position y (m) up to 0.5, 1, 2 and 4 s. A well-conditioned simulation
keeps the difference near 1e-9; one whose step map jumps (a contact or friction switch
inside a linearly implicit step) amplifies it to the size of the motion within a second,
and then no single trot is a reproducible measurement of drift.

Usage::

    python benchmarks/bench_conditioning.py [--plant minimal|exudyn] [--internal-step 5e-4]
        [--rolling-toes] [--seconds 2] [--option contact_damping=0.0 ...]
"""

from __future__ import annotations

import argparse
import ast
from dataclasses import replace
from typing import Any

import numpy as np

from controller import LaelapsController
from cosim import Master
from cosim.master import matching_connections
from plant import LaelapsParameters, LaelapsPlant, MinimalPlant

PLANTS = {"minimal": MinimalPlant, "exudyn": LaelapsPlant}
POSE = ("x", "y", "z", "roll", "pitch", "yaw")
STEP = 1e-3                   # s, the control period
NUDGE = 1e-9                  # m, the change of the left hips' lateral position
MARKS = (0.5, 1.0, 2.0, 4.0)  # s, the ends of the windows in the table


def trot(plant: str, nudge: float, seconds: float, **options: Any) -> np.ndarray:
    """Body pose at each 1 ms step of the fixed-centre reference trot up the 10 deg ramp.

    Parameters
    ----------
    plant : {"minimal", "exudyn"}
        The reduced plant to run.
    nudge : float
        Outward shift of the left hips, m.
    seconds : float
        Length of the trot, s.
    **options
        Other options of the plant's constructor.

    Returns
    -------
    numpy.ndarray
        One row per step: x, y, z (m), roll, pitch, yaw (rad).
    """
    p = LaelapsParameters()
    p = replace(p, body=replace(p.body, hip_y_left=p.body.hip_y_left + nudge))
    comps = {"plant": PLANTS[plant](terrain="ramp", ramp_angle_deg=10.0, params=p,
                                    reduced=True, **options),
             "controller": LaelapsController(convention="reference", derivative="error")}
    master = Master(comps, matching_connections(comps, "controller", "plant")
                    + matching_connections(comps, "plant", "controller"), step_size=STEP)
    master.initialize()
    rows = []
    for _ in range(int(round(seconds / STEP))):
        master.step()
        rows.append([master.get(f"plant.body.{n}") for n in POSE])
    master.terminate()
    return np.array(rows)


def table(base: np.ndarray, nudged: np.ndarray) -> list[tuple[float, float, float, float, float]]:
    """Per mark within the run: (until s, roll diff rad, yaw diff rad, yaw rad, y m)."""
    rows = []
    for until in MARKS:
        n = int(round(until / STEP))
        if n > len(base):
            break
        d = np.abs(base[:n] - nudged[:n]).max(axis=0)
        rows.append((until, d[3], d[5], base[n - 1, 5], base[n - 1, 1]))
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--plant", choices=sorted(PLANTS), default="minimal",
                        help="the reduced plant (default minimal)")
    parser.add_argument("--internal-step", type=float, default=5e-4,
                        help="the plant's internal step, s (default 5e-4, both plants' default)")
    parser.add_argument("--rolling-toes", action="store_true",
                        help="minimal plant: friction on the contact point's slip")
    parser.add_argument("--seconds", type=float, default=2.0, help="trot length, s (default 2)")
    parser.add_argument("--option", action="append", default=[], metavar="NAME=VALUE",
                        help="another plant option (a Python literal), repeatable")
    args = parser.parse_args(argv)
    if not args.seconds > 0:
        parser.error(f"--seconds must be > 0, got {args.seconds}")
    if not args.internal_step > 0:
        parser.error(f"--internal-step must be > 0, got {args.internal_step}")
    if args.rolling_toes and args.plant != "minimal":
        parser.error("--rolling-toes is an option of the minimal plant")
    options: dict[str, Any] = {"internal_step": args.internal_step}
    if args.rolling_toes:
        options["rolling_toes"] = True
    for item in args.option:
        name, _, value = item.partition("=")
        try:
            options[name] = ast.literal_eval(value)
        except (ValueError, SyntaxError):
            parser.error(f"--option takes NAME=VALUE with a Python literal value, got {item!r}")
    try:
        base = trot(args.plant, 0.0, args.seconds, **options)
    except TypeError as exc:
        parser.error(f"a plant option is not one the {args.plant} plant takes: {exc}")
    nudged = trot(args.plant, NUDGE, args.seconds, **options)
    extra = "".join(f", {item}" for item in args.option)
    print(f"{args.plant}, internal step {args.internal_step:g} s"
          f"{', rolling toes' if args.rolling_toes else ''}{extra}; left hips moved {NUDGE:g} m")
    print("| until, s | roll diff, rad | yaw diff, rad | yaw, rad | y, m |")
    print("|---|---|---|---|---|")
    for until, roll, yaw_diff, yaw, y in table(base, nudged):
        print(f"| {until:.1f} | {roll:.1e} | {yaw_diff:.1e} | {yaw:+.3f} | {y:+.3f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
