"""Master overhead per macro step: two trivial components connected both ways.

Prints a table of microseconds per macro step for
  1. a hand-written loop calling the two native components directly,
  2. the same two components stepped by cosim.Master (Gauss-Seidel and Jacobi),
  3. two equivalent FMUs stepped by hand through fmpy (FMU2Slave), and
  4. the same FMUs as cosim.FmuComponent inside the Master.
The master's overhead is row 2 minus row 1. Run: .venv/bin/python benchmarks/bench_master.py
"""

from __future__ import annotations

import math
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from cosim import Component, Master, real  # noqa: E402

STEPS = 20_000
REPEATS = 5
H = 1e-3


class Lag(Component):
    """dy/dt = -y + u, integrated exactly with the input held over the step."""

    def __init__(self) -> None:
        super().__init__([real("u", "input"), real("y", "output", 1.0)])
        self._e = math.exp(-H)

    def _on_do_step(self, t: float, h: float) -> None:
        v = self._values
        v[1] = v[0] + (v[1] - v[0]) * self._e


def started_pair() -> tuple[Lag, Lag]:
    pair = Lag(), Lag()
    for c in pair:
        c.setup_experiment(0.0)
        c.enter_initialization_mode()
        c.exit_initialization_mode()
    return pair


def best_of(fn) -> float:
    """Best wall time over REPEATS runs of ``fn()``, in microseconds per step."""
    times = []
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times) / STEPS * 1e6


def hand_loop(checked: bool = True) -> float:
    """Direct calls; ``checked=False`` uses the unchecked input path the master uses."""
    a, b = started_pair()
    ref_u, ref_y = np.array([0]), np.array([1])
    set_a = a.set_real if checked else a._set_connected_inputs
    set_b = b.set_real if checked else b._set_connected_inputs

    def run() -> None:
        t = a.time
        for k in range(STEPS):
            tk = t + k * H
            set_b(ref_u, a.get_real(ref_y))
            set_a(ref_u, b.get_real(ref_y))
            a.do_step(tk, H)
            b.do_step(tk, H)
        a.time = b.time = t  # let the next repeat start from the same point

    return best_of(run)


def master_loop(algorithm: str, components=None) -> float:
    comps = components or {"A": Lag(), "B": Lag()}
    master = Master(comps, [("A.y", "B.u"), ("B.y", "A.u")], step_size=H, algorithm=algorithm)
    master.initialize()
    snap = master.snapshot()

    def run() -> None:
        master.restore(snap)
        step = master.step
        for _ in range(STEPS):
            step()

    return best_of(run)


def fmpy_hand_loop(paths: list[Path]) -> float:
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    slaves, refs, folders = [], [], []
    for i, path in enumerate(paths):
        md = read_model_description(str(path))
        vr = {v.name: v.valueReference for v in md.modelVariables}
        folders.append(extract(str(path)))
        s = FMU2Slave(guid=md.guid, unzipDirectory=folders[-1],
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName=f"f{i}")
        s.instantiate()
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.exitInitializationMode()
        slaves.append(s)
        refs.append((vr["u"], vr["y"]))
    (a, (ua, ya)), (b, (ub, yb)) = zip(slaves, refs, strict=True)
    clock = [0.0]

    def run() -> None:
        t0 = clock[0]
        for k in range(STEPS):
            tk = t0 + k * H
            b.setReal([ub], a.getReal([ya]))
            a.setReal([ua], b.getReal([yb]))
            a.doStep(tk, H)
            b.doStep(tk, H)
        clock[0] = t0 + STEPS * H

    result = best_of(run)
    for s in slaves:
        s.terminate()
        s.freeInstance()
    for folder in folders:
        shutil.rmtree(folder, ignore_errors=True)
    return result


def main() -> None:
    rows = [("hand loop, native, unchecked set (master's path)", hand_loop(checked=False))]
    rows.append(("cosim.Master gauss-seidel, native", master_loop("gauss-seidel")))
    rows.append(("cosim.Master jacobi, native", master_loop("jacobi")))
    rows.append(("hand loop, native, public set_real", hand_loop(checked=True)))
    try:
        from benchmarks.fmu_pair import build_fmu_pair
    except ImportError as exc:  # the FMU pair builder needs a C compiler
        print(f"(FMU rows skipped: {exc})")
    else:
        from cosim import FmuComponent

        with tempfile.TemporaryDirectory() as tmp:
            paths = build_fmu_pair(Path(tmp))
            rows.append(("hand-written fmpy loop, two FMUs", fmpy_hand_loop(paths)))
            comps = {"A": FmuComponent(paths[0]), "B": FmuComponent(paths[1])}
            rows.append(("cosim.Master gauss-seidel, two FmuComponents",
                         master_loop("gauss-seidel", comps)))
            for c in comps.values():
                c.terminate()
    print(f"{STEPS} macro steps, best of {REPEATS}, h = {H} s")
    print(f"{'loop':48s} {'us/step':>9s}")
    for name, us in rows:
        print(f"{name:48s} {us:9.2f}")
    overhead = rows[1][1] - rows[0][1]
    print(f"{'master overhead (gauss-seidel - hand loop)':48s} {overhead:9.2f}")
    print(f"{'master overhead (jacobi - hand loop)':48s} {rows[2][1] - rows[0][1]:9.2f}")


if __name__ == "__main__":
    main()
