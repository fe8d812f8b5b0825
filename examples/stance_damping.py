"""How well damped is the standing robot? Step responses of its body for several PID d gains.

The robot stands on flat ground on the minimal reduced plant with its toes held still
(ellipse semi-axes a = b = 0, every centre at the trot's start, xc 0, yc -0.525 m).
After it has settled, every toe target steps at once:

- "roll": the left toes' yc drops by ``--step`` (m, the left side rises), which rolls
  the body;
- "height": every toe's yc drops by ``--step`` (the body rises).

For each derivative gain d (N.m.s/rad; the reference model's is 10) the script prints
the body's response: the final change, the overshoot past it (a fraction of the change),
the damping ratio an overshoot of that size means for one second-order mode,
zeta = -ln(OS) / sqrt(pi^2 + ln(OS)^2), and the largest torque. A well damped stance
leg overshoots little; an underdamped one rings at every touchdown.

Run: .venv/bin/python examples/stance_damping.py [--d 10 15 20 25 30] [--p 700] [--step 0.01]
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from controller import LaelapsController
from controller.parameters import LEGS
from cosim import Master
from cosim.master import matching_connections
from plant import MinimalPlant

STEP = 1e-3  # s, the control period the master steps at
SETTLE = 1.5  # s, standing before the step
AFTER = 1.5  # s, recorded after the step
SIGNAL = {"roll": "plant.body.roll", "height": "plant.body.z"}
LEFT = ("LF", "LH")


def step_response(d: float, mode: str, size: float, p: float = 700.0) -> dict[str, float]:
    """Body roll (rad) or height (m) response to a step of the toe targets, standing still.

    Parameters
    ----------
    d : float
        PID derivative gain, N.m.s/rad.
    mode : {"roll", "height"}
        Which toes step: the left ones (roll) or all (height).
    size : float
        Drop of the stepped toes' yc, m (> 0 lifts the body on that side).
    p : float
        PID proportional gain, N.m/rad (the reference model's is 700).

    Returns
    -------
    dict
        ``change`` (final minus initial value), ``overshoot`` (fraction of the change),
        ``zeta`` (damping ratio of that overshoot; 1.0 for none), ``max_torque`` (N.m).
    """
    comps = {"plant": MinimalPlant(terrain="flat", reduced=True),
             "controller": LaelapsController(a=0.0, b=0.0, p=p, d=d)}
    master = Master(comps, matching_connections(comps, "controller", "plant")
                    + matching_connections(comps, "plant", "controller"), step_size=STEP)
    master.initialize()
    for _ in range(int(round(SETTLE / STEP))):
        master.step()
    name = SIGNAL[mode]
    start = master.get(name)
    stepped = LEFT if mode == "roll" else LEGS
    for leg in stepped:
        master.set(f"controller.{leg}.toe.yc", master.get(f"controller.{leg}.toe.yc") - size)
    values, torque = [], 0.0
    for _ in range(int(round(AFTER / STEP))):
        master.step()
        values.append(master.get(name))
        torque = max(torque, max(abs(master.get(f"controller.{leg}.{j}.torque"))
                                 for leg in LEGS for j in ("hip", "knee")))
    master.terminate()
    trace = np.array(values) - start
    final = float(trace[-100:].mean())
    if final == 0.0:
        raise RuntimeError(f"the {mode} step moved nothing")
    over = max(0.0, float((trace / final).max()) - 1.0)
    zeta = 1.0 if over <= 0.0 else -math.log(over) / math.hypot(math.pi, math.log(over))
    return {"change": final, "overshoot": over, "zeta": zeta, "max_torque": torque}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--d", type=float, nargs="+", default=[10.0, 15.0, 20.0, 25.0, 30.0],
                        help="derivative gains, N.m.s/rad (default 10 15 20 25 30)")
    parser.add_argument("--p", type=float, default=700.0,
                        help="proportional gain, N.m/rad (default 700, the reference's)")
    parser.add_argument("--step", type=float, default=0.01,
                        help="drop of the stepped toes' yc, m (default 0.01)")
    args = parser.parse_args(argv)
    if not 0.0 < args.step <= 0.02:
        parser.error(f"--step must be in (0, 0.02] m, got {args.step}")
    if not (math.isfinite(args.p) and args.p > 0.0):
        parser.error(f"--p must be finite and > 0, got {args.p}")
    if any(not (math.isfinite(d) and d >= 0.0) for d in args.d):
        parser.error(f"--d gains must be finite and >= 0, got {args.d}")
    print(f"p = {args.p:g} N.m/rad")
    print("| d, N.m.s/rad | mode | final change | overshoot | damping ratio | max torque, N.m |")
    print("|---|---|---|---|---|---|")
    for d in args.d:
        for mode in ("roll", "height"):
            r = step_response(d, mode, args.step, args.p)
            unit = "rad" if mode == "roll" else "m"
            print(f"| {d:g} | {mode} | {r['change']:+.4f} {unit} | {r['overshoot']:.2f} | "
                  f"{r['zeta']:.2f} | {r['max_torque']:.1f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
