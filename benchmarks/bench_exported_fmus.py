"""The exported FMUs' cost: the closed-loop trot through our Master and through libcosim.

Prints wall-clock ms per 1 ms step of the controller + minimal plant trot up the 10 deg
ramp (1 s), for
  1. the native components in cosim.Master (Jacobi),
  2. the exported FMUs (``laelaps export-fmu``, pythonfmu) as cosim.FmuComponent in
     cosim.Master (Jacobi),
  3. the same FMUs coupled in OSP's libcosim (libcosimpy), which steps Jacobi-style,
and the largest body-pose difference of rows 2 and 3 from row 1.
Run: .venv/bin/python benchmarks/bench_exported_fmus.py
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from controller import LaelapsController  # noqa: E402
from cosim import FmuComponent, Master  # noqa: E402
from cosim.master import matching_connections  # noqa: E402
from laelaps.fmu_export import export_fmu  # noqa: E402
from laelaps.libcosim_run import run_in_libcosim  # noqa: E402
from laelaps.options import CliError  # noqa: E402
from plant import MinimalPlant  # noqa: E402

OPTIONS = {"terrain": "ramp", "ramp_angle_deg": 10.0, "rolling_toes": True,
           "internal_step": 0.00025}
POSE = ("body.x", "body.y", "body.z", "body.roll", "body.pitch", "body.yaw")
STEP, STEPS = 1e-3, 1000


def ours(comps: dict) -> tuple[float, np.ndarray]:
    master = Master(comps, matching_connections(comps, "controller", "plant")
                    + matching_connections(comps, "plant", "controller"), step_size=STEP,
                    algorithm="jacobi")
    master.initialize()
    rows = []
    began = time.perf_counter()
    for _ in range(STEPS):
        master.step()
        rows.append([master.get(f"plant.{n}") for n in POSE])
    wall = time.perf_counter() - began
    master.terminate()
    return wall, np.array(rows)


def libcosim(controller_fmu: Path, plant_fmu: Path) -> tuple[float, np.ndarray] | None:
    try:
        rows, wall = run_in_libcosim({"controller": controller_fmu, "plant": plant_fmu}, None,
                                     [f"plant.{n}" for n in POSE], STEP, STEPS)
    except CliError:
        return None            # libcosimpy is not installed
    return wall, rows


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        cfmu = export_fmu("controller:LaelapsController", {}, Path(tmp) / "c.fmu")
        pfmu = export_fmu("plant:MinimalPlant", OPTIONS, Path(tmp) / "p.fmu")
        ours({"plant": MinimalPlant(**OPTIONS), "controller": LaelapsController()})  # warm
        native_wall, native = ours({"plant": MinimalPlant(**OPTIONS),
                                    "controller": LaelapsController()})
        fmu_wall, through = ours({"plant": FmuComponent(str(pfmu)),
                                  "controller": FmuComponent(str(cfmu))})
        rows = [("native components, cosim.Master", native_wall, 0.0),
                ("exported FMUs, cosim.Master", fmu_wall, np.abs(through - native).max())]
        other = libcosim(cfmu, pfmu)
        if other is not None:
            rows.append(("exported FMUs, libcosim", other[0], np.abs(other[1] - native).max()))
    print(f"| {'case':<34} | ms per step | vs native | largest pose difference |")
    print(f"|{'-' * 36}|-------------|-----------|-------------------------|")
    for name, wall, diff in rows:
        print(f"| {name:<34} | {1e3 * wall / STEPS:11.3f} | {wall / native_wall:8.2f}x "
              f"| {diff:23.2e} |")
    if other is None:
        print("(libcosimpy is not installed: pip install libcosimpy)")


if __name__ == "__main__":
    main()
