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
        from libcosimpy.CosimEnums import CosimVariableCausality
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
        from libcosimpy.CosimObserver import CosimObserver
        from libcosimpy.CosimSlave import CosimLocalSlave
    except ImportError:
        return None
    log_output_level(CosimLogLevel.ERROR)
    ex = CosimExecution.from_step_size(step_size=int(round(STEP * 1e9)))
    ci = ex.add_local_slave(CosimLocalSlave(fmu_path=str(controller_fmu),
                                            instance_name="controller"))
    pi = ex.add_local_slave(CosimLocalSlave(fmu_path=str(plant_fmu), instance_name="plant"))
    c = {v.name.decode(): v for v in ex.slave_variables(ci)}
    p = {v.name.decode(): v for v in ex.slave_variables(pi)}
    out, inp = CosimVariableCausality.OUTPUT.value, CosimVariableCausality.INPUT.value
    for (src, a, b), dst in (((ci, c, p), pi), ((pi, p, c), ci)):
        for name, var in a.items():
            if var.causality == out and name in b and b[name].causality == inp:
                ex.connect_real_variables(src, var.reference, dst, b[name].reference)
    observer = CosimObserver.create_last_value()
    ex.add_observer(observer)
    refs = [p[n].reference for n in POSE]
    rows = []
    began = time.perf_counter()
    for _ in range(STEPS):
        ex.step()
        rows.append(observer.last_real_values(pi, refs))
    return time.perf_counter() - began, np.array(rows)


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
