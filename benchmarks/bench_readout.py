"""Where a plant step's time goes outside Exudyn's solver: us per call, side by side.

Times, on a started plant (full and reduced) after 20 ms of free fall onto its toes,
best of 5 x 300 calls each:

- reading every body frame through ``plant.readout.BodyFrames`` (the shipped path) and
  through one Exudyn output call per body and quantity (``GetObjectOutputBody``),
- the plant's whole output update (``_write_outputs``: motor angles and rates, toes,
  contact forces, springs, body attitude), the motor model with the torque loads
  (``_command``) and the ground check,
- one ``LaelapsController.do_step`` (8 motors), for scale.

Usage::

    python -m benchmarks.bench_readout
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from controller import LaelapsController
from plant import LaelapsPlant


def per_call_us(fn: Callable[[], object], calls: int = 300, repeats: int = 5) -> float:
    """Best mean time of ``fn()`` over ``repeats`` batches of ``calls``, us."""
    best = float("inf")
    for _ in range(repeats):
        began = time.perf_counter()
        for _ in range(calls):
            fn()
        best = min(best, (time.perf_counter() - began) / calls)
    return best * 1e6


def started_plant(reduced: bool) -> LaelapsPlant:
    """A plant through the FMI start-up, stepped 20 ms with zero torques."""
    plant = LaelapsPlant(reduced=reduced)
    plant.setup_experiment(0.0)
    plant.enter_initialization_mode()
    plant.exit_initialization_mode()
    for k in range(20):
        plant.do_step(k * 1e-3, 1e-3)
    return plant


def exudyn_frames(plant: LaelapsPlant) -> None:
    """Every body's pose and rates by one Exudyn output call per body and quantity."""
    for b in plant.body_list():
        plant._pos(b), plant._rot(b), plant._vel(b), plant._omega(b)


def main() -> None:
    ctrl = LaelapsController()
    ctrl.setup_experiment(0.0)
    ctrl.enter_initialization_mode()
    ctrl.exit_initialization_mode()
    clock = {"t": 0.0}

    def control_step() -> None:
        ctrl.do_step(clock["t"], 1e-3)
        clock["t"] += 1e-3

    rows = []
    for reduced in (False, True):
        plant = started_plant(reduced)
        tau = np.linspace(-5.0, 5.0, 8)
        label = "reduced" if reduced else "full"
        n = len(plant.body_list())
        rows += [
            (label, f"all {n} body frames, plant.readout.BodyFrames", per_call_us(
                plant._update_frames)),
            (label, f"all {n} body frames, Exudyn output calls", per_call_us(
                lambda p=plant: exudyn_frames(p))),
            (label, "plant outputs (_write_outputs)", per_call_us(plant._write_outputs)),
            (label, "motor model + torque loads (_command)", per_call_us(
                lambda p=plant, t=tau: p._command(t))),
            (label, "ground check", per_call_us(lambda p=plant: p._check_ground(0.0))),
        ]
    rows.append(("-", "LaelapsController.do_step", per_call_us(control_step)))
    print(f"{'plant':8s} {'what':48s} {'us/call':>9s}")
    for plant_kind, what, us in rows:
        print(f"{plant_kind:8s} {what:48s} {us:9.1f}")


if __name__ == "__main__":
    main()
