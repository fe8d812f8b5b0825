"""Our components as FMUs, in our Master and in a master we did not write (OSP libcosim).

Exports the controller and the reduced Exudyn plant on the 10 deg ramp as FMI 2.0 FMUs
(``laelaps export-fmu``), then runs the same closed loop three ways for ``--seconds``:
the native components in ``cosim.Master``, the two FMUs in ``cosim.Master``, and the two
FMUs in libcosim (``pip install libcosimpy``), all with the Jacobi coupling libcosim
uses, and prints the body's end position and the wall time of each.

Run: .venv/bin/python examples/fmu_exchange.py [--seconds 0.5] [--plant minimal]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from controller import LaelapsController
from cosim import FmuComponent, Master
from cosim.master import matching_connections
from laelaps.fmu_export import export_fmu
from laelaps.libcosim_run import run_in_libcosim
from plant import LaelapsPlant, MinimalPlant

POSE = ("body.x", "body.y", "body.z")
STEP = 1e-3
PLANTS = {"exudyn": ("plant:LaelapsPlant", LaelapsPlant, {"reduced": True}),
          "minimal": ("plant:MinimalPlant", MinimalPlant,
                      {"rolling_toes": True, "internal_step": 0.00025})}


def in_our_master(comps: dict, steps: int) -> tuple[np.ndarray, float]:
    """Pose after each step of ``comps`` coupled by name in cosim.Master, and the wall time."""
    master = Master(comps, matching_connections(comps, "controller", "plant")
                    + matching_connections(comps, "plant", "controller"), step_size=STEP,
                    algorithm="jacobi")
    master.initialize()
    rows, began = [], time.perf_counter()
    for _ in range(steps):
        master.step()
        rows.append([master.get(f"plant.{n}") for n in POSE])
    wall = time.perf_counter() - began
    master.terminate()
    return np.array(rows), wall


def main(argv: list[str] | None = None) -> list[tuple[str, np.ndarray, float]]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=0.5, help="simulated time, s")
    parser.add_argument("--plant", choices=sorted(PLANTS), default="exudyn")
    args = parser.parse_args(argv)
    steps = int(round(args.seconds / STEP))
    kind, cls, extra = PLANTS[args.plant]
    options = {"terrain": "ramp", "ramp_angle_deg": 10.0, **extra}
    with tempfile.TemporaryDirectory() as tmp:
        cfmu = export_fmu("controller:LaelapsController", {}, Path(tmp) / "controller.fmu")
        pfmu = export_fmu(kind, options, Path(tmp) / "plant.fmu")
        rows = [("native, cosim.Master",
                 *in_our_master({"plant": cls(**options), "controller": LaelapsController()},
                                steps)),
                ("FMUs, cosim.Master",
                 *in_our_master({"plant": FmuComponent(str(pfmu)),
                                 "controller": FmuComponent(str(cfmu))}, steps)),
                ("FMUs, libcosim",
                 *run_in_libcosim({"controller": cfmu, "plant": pfmu}, None,
                                  [f"plant.{n}" for n in POSE], STEP, steps))]
    native = rows[0][1]
    print(f"{args.plant} plant, {args.seconds:g} s at {STEP * 1e3:g} ms, Jacobi coupling")
    print(f"{'run':<22} {'x [m]':>9} {'y [m]':>9} {'z [m]':>9} {'wall [s]':>9} "
          f"{'|diff| from native':>19}")
    for name, pose, wall in rows:
        x, y, z = pose[-1]
        print(f"{name:<22} {x:9.5f} {y:9.5f} {z:9.5f} {wall:9.2f} "
              f"{np.abs(pose - native).max():19.2e}")
    return rows


if __name__ == "__main__":
    main()
