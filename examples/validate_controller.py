"""The controller alone: how well does it track its own set-points, on two test plants?

1. ``plant.JointServo``: eight linear motor servos (inertia and viscous friction, no
   gravity, no contact). Each motor's angle against the controller's set-point
   ``controller.<leg>.<joint>.angle_ref``: the PID and the planner, nothing else.
   ``scenarios/controller_servo.toml`` is the same system as a scenario file.
2. ``plant.LegRig``: one real leg (the robot's mechanism, in Exudyn) whose hip rides a
   vertical slider carrying ``--carried-mass``, trotting in place on the ground. The toe
   (``plant.LF.toe.x``, ``.y``, in the leg plane) against the planner's reference
   ``controller.LF.toe.x_ref``, ``.y_ref``, and the two motor angles against theirs.
   The ground is frictionless by default (``--friction 0``): the slider holds the hip's
   horizontal position, so the stance toe must slide back under it as the ellipse
   sweeps; with friction it sticks and the stance error is the rig's, not the
   controller's.

Errors are measured over t >= ``--settle`` (the first 0.1 s start from the reset pose at
the torque and speed limits) and printed as a table of rms and largest |error|, in m for
toe positions and rad for motor angles. Each recorded row pairs the plant's value at
t_k+1 with the set-point the controller computed at t_k and held over the step.

Run: .venv/bin/python examples/validate_controller.py [--seconds 1] [--settle 0.1]
     [--carried-mass 10] [--friction 0]
"""

from __future__ import annotations

import argparse

import numpy as np

from controller import LaelapsController
from cosim import Component, Master
from cosim.master import matching_connections
from plant import LEGS, JointServo, LegRig


def run(plant: Component, seconds: float, record: list[str]) -> dict[str, np.ndarray]:
    """Run the controller on ``plant`` for ``seconds`` (s); the recorded signals by name.

    Connections go both ways by name: every torque the plant takes, every angle and
    velocity it gives. Inputs of the controller that the plant does not drive (the other
    three legs on the rig) keep their start values.
    """
    components = {"plant": plant, "controller": LaelapsController()}
    master = Master(components, matching_connections(components, "controller", "plant")
                    + matching_connections(components, "plant", "controller"), step_size=1e-3)
    recorder = master.add_recorder(record)
    master.initialize(0.0, seconds)
    master.run(seconds)
    master.terminate()
    return recorder.arrays()


def errors(measured: np.ndarray, reference: np.ndarray) -> tuple[float, float]:
    """Rms and largest absolute value of ``measured - reference`` (their unit)."""
    e = np.asarray(measured) - np.asarray(reference)
    return float(np.sqrt(np.mean(e * e))), float(np.abs(e).max())


def servo_errors(seconds: float, settle: float) -> dict[str, tuple[float, float]]:
    """Set-point tracking of all four hips and all four knees on the servo plant, rad."""
    signals = run(JointServo(), seconds, ["plant.*.angle", "controller.*.angle_ref"])
    late = signals["time"] >= settle
    out = {}
    for joint in ("hip", "knee"):
        angle = np.concatenate([signals[f"plant.{leg}.{joint}.angle"][late] for leg in LEGS])
        ref = np.concatenate([signals[f"controller.{leg}.{joint}.angle_ref"][late]
                              for leg in LEGS])
        out[f"{joint} angles, 4 motors (rad)"] = errors(angle, ref)
    return out


def rig_errors(seconds: float, settle: float, carried_mass: float, friction: float = 0.0
               ) -> dict[str, tuple[float, float]]:
    """Toe tracking (m) and motor-angle tracking (rad) of the LF leg on the rig.

    ``carried_mass`` is the slider's mass (kg), ``friction`` the toe's Coulomb friction
    coefficient on the ground.
    """
    signals = run(LegRig(leg="LF", carried_mass=carried_mass, friction=friction), seconds,
                  ["plant.LF.*", "controller.LF.*"])
    late = signals["time"] >= settle

    def pair(measured: str, reference: str) -> tuple[float, float]:
        return errors(signals[measured][late], signals[reference][late])

    return {"toe x (m)": pair("plant.LF.toe.x", "controller.LF.toe.x_ref"),
            "toe y (m)": pair("plant.LF.toe.y", "controller.LF.toe.y_ref"),
            "hip angle (rad)": pair("plant.LF.hip.angle", "controller.LF.hip.angle_ref"),
            "knee angle (rad)": pair("plant.LF.knee.angle", "controller.LF.knee.angle_ref")}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=1.0,
                        help="run length on each plant, s (default 1)")
    parser.add_argument("--settle", type=float, default=0.1,
                        help="errors count from this time on, s (default 0.1)")
    parser.add_argument("--carried-mass", type=float, default=10.0,
                        help="mass on the rig's slider, kg (default 10, a quarter of the body)")
    parser.add_argument("--friction", type=float, default=0.0,
                        help="friction coefficient of the rig's toe on the ground (default 0)")
    args = parser.parse_args(argv)
    if not 0.0 <= args.settle < args.seconds:
        parser.error(f"--settle must be in [0, --seconds), got {args.settle}")
    rows = [("servo", name, e) for name, e in servo_errors(args.seconds, args.settle).items()]
    rig = f"rig, LF, {args.carried_mass:g} kg, friction {args.friction:g}"
    rows += [(rig, name, e) for name, e in
             rig_errors(args.seconds, args.settle, args.carried_mass, args.friction).items()]
    print(f"tracking error, measured - set-point, over {args.settle:g} s <= t <= "
          f"{args.seconds:g} s:")
    print("| plant | signal | rms | max |")
    print("|---|---|---|---|")
    for plant, name, (rms, peak) in rows:
        print(f"| {plant} | {name} | {rms:.4f} | {peak:.4f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
