"""Plant speed: wall seconds per simulated second, plant + controller.

Cases: the full and the reduced plant, and the reduced robot in minimal coordinates
(``plant.MinimalPlant``, no Exudyn), with the LaelapsController through the master
(Gauss-Seidel, 1 ms), on flat ground and on the 10 deg ramp, and the same full model
stepped monolithically: one Exudyn ``SolveDynamic`` over the whole run, the controller
called from Exudyn's pre-step function every 1 ms. Open-loop trot (fixed ellipse
centres), from the reference start pose.

Usage::

    python -m benchmarks.bench_plant [--seconds 2.0] [--only full-flat,reduced-flat] \
        [--option internal_step=0.001 ...]

The ``direct-minimal-*`` cases step the minimal full plant and the controller with a bare
loop (no master): the master's own cost on top of the components.

Targets: full <= 1.0 s/s, reduced <= 0.2 s/s, master / monolithic <= 1.10.
The CPU column (process time) is less disturbed by other work on a shared machine; use
it to compare settings.
"""

from __future__ import annotations

import argparse
import ast
import time

import exudyn as exu

from controller import LaelapsController
from cosim.master import Master, matching_connections
from plant import LaelapsPlant, MinimalPlant
from plant.laelaps import LEGS

STEP = 1.0e-3
CENTRES = (0.0, -0.525)

CASES = {
    "full-flat": dict(terrain="flat"),
    "full-ramp10": dict(terrain="ramp", ramp_angle_deg=10.0, start_x=0.3),
    "reduced-flat": dict(terrain="flat", reduced=True),
    "reduced-ramp10": dict(terrain="ramp", ramp_angle_deg=10.0, start_x=0.3, reduced=True),
    "minimal-flat": dict(terrain="flat"),
    "minimal-ramp10": dict(terrain="ramp", ramp_angle_deg=10.0, start_x=0.3),
    "minimal-full-flat": dict(terrain="flat", reduced=False),
    "minimal-full-ramp10": dict(terrain="ramp", ramp_angle_deg=10.0, start_x=0.3, reduced=False),
    "direct-minimal-full-flat": dict(terrain="flat", reduced=False),
    "direct-minimal-full-ramp10": dict(terrain="ramp", ramp_angle_deg=10.0, start_x=0.3,
                                       reduced=False),
    "monolithic-full-flat": dict(terrain="flat"),
    "monolithic-full-ramp10": dict(terrain="ramp", ramp_angle_deg=10.0, start_x=0.3),
}


def through_master(options: dict, seconds: float, kind: type = LaelapsPlant
                   ) -> tuple[float, float, float, int, int]:
    """Wall and CPU s per simulated s, final body x, Newton iterations, Jacobians."""
    plant = kind(**options)
    if kind is MinimalPlant:   # compile (or load) the jitted kernel outside the timing
        warm = MinimalPlant(**options)
        warm.setup_experiment(0.0)
        warm.enter_initialization_mode()
        warm.exit_initialization_mode()
        warm.do_step(0.0, STEP)
    comps = {"plant": plant, "controller": LaelapsController()}
    conns = (matching_connections(comps, "controller", "plant")
             + matching_connections(comps, "plant", "controller"))
    master = Master(comps, conns, step_size=STEP)
    for leg in LEGS:
        master.set(f"controller.{leg}.toe.xc", CENTRES[0])
        master.set(f"controller.{leg}.toe.yc", CENTRES[1])
    master.initialize(0.0)
    began, cpu = time.perf_counter(), time.process_time()
    master.run(seconds)
    wall, cpu = time.perf_counter() - began, time.process_time() - cpu
    if kind is MinimalPlant:
        return wall / seconds, cpu / seconds, master.get("plant.body.x"), 0, 0
    it = plant._solver.solver.it
    return (wall / seconds, cpu / seconds, master.get("plant.body.x"), it.newtonStepsCount,
            it.newtonJacobiCount)


def started_pair(plant, ctrl) -> tuple[list[int], list[int], list[int], list[int]]:
    """Start plant and controller (open-loop centres) outside a master.

    Returns the value references of the measured angles and speeds (plant, controller) and
    of the torques (controller, plant), in the same order.
    """
    for c in (plant, ctrl):
        c.setup_experiment(0.0)
        c.enter_initialization_mode()
    for leg in LEGS:
        ctrl.set(f"{leg}.toe.xc", CENTRES[0])
        ctrl.set(f"{leg}.toe.yc", CENTRES[1])
    plant.exit_initialization_mode()
    ctrl.exit_initialization_mode()
    measured = [f"{leg}.{j}.{q}" for leg in LEGS for j in ("hip", "knee")
                for q in ("angle", "velocity")]
    torques = [f"{leg}.{j}.torque" for leg in LEGS for j in ("hip", "knee")]
    return ([plant.value_reference(n) for n in measured],
            [ctrl.value_reference(n) for n in measured],
            [ctrl.value_reference(n) for n in torques],
            [plant.value_reference(n) for n in torques])


def monolithic(options: dict, seconds: float) -> tuple[float, float, float, int, int]:
    """The same model in one SolveDynamic, the controller in the pre-step function."""
    plant = LaelapsPlant(**options)
    ctrl = LaelapsController()
    p_refs, c_refs, ct_refs, pt_refs = started_pair(plant, ctrl)
    state = {"k": 0}

    def pre_step(mbs, t):
        k = state["k"]
        if t >= k * STEP - 1e-9:  # a communication point: sample, control, hold
            plant._write_outputs()
            ctrl.set_real(c_refs, plant.get_real(p_refs))
            ctrl.do_step(k * STEP, STEP)
            plant._command(ctrl.get_real(ct_refs))
            state["k"] = k + 1
        return True

    mbs = plant.mbs
    mbs.SetPreStepUserFunction(pre_step)
    settings = plant._solver.settings
    ti = settings.timeIntegration
    ti.startTime = 0.0
    ti.endTime = seconds
    ti.numberOfSteps = int(round(seconds / plant.solver_options.internal_step))
    ti.generalizedAlpha.computeInitialAccelerations = True
    began, cpu = time.perf_counter(), time.process_time()
    solver = exu.MainSolverImplicitSecondOrder()
    solver.SolveSystem(mbs, settings)
    wall, cpu = time.perf_counter() - began, time.process_time() - cpu
    plant._write_outputs()
    return (wall / seconds, cpu / seconds, plant.get("body.x"), solver.it.newtonStepsCount,
            solver.it.newtonJacobiCount)


def direct(options: dict, seconds: float) -> tuple[float, float, float, int, int]:
    """The minimal plant and the controller stepped by a bare loop, without the master.

    What the master costs on top of the two components: the loop copies the same values
    the master's connections copy, with precomputed value references.
    """
    plant, ctrl = MinimalPlant(**options), LaelapsController()
    p_refs, c_refs, ct_refs, pt_refs = started_pair(plant, ctrl)
    n = int(round(seconds / STEP))
    for k in range(n + 1):
        if k == 1:   # step 0 compiled (or loaded) the kernel: time the n steps after it
            began, cpu = time.perf_counter(), time.process_time()
        t = k * STEP
        ctrl.set_real(c_refs, plant.get_real(p_refs))
        ctrl.do_step(t, STEP)
        plant.set_real(pt_refs, ctrl.get_real(ct_refs))
        plant.do_step(t, STEP)
    wall, cpu = time.perf_counter() - began, time.process_time() - cpu
    return wall / seconds, cpu / seconds, plant.get("body.x"), 0, 0


def compare_reduced(seconds: float, terrain: dict) -> None:
    """How far the reduced plants depart from the full one on the same open-loop trot."""
    import numpy as np

    variants = {"full": (LaelapsPlant, {}), "reduced": (LaelapsPlant, {"reduced": True}),
                "minimal": (MinimalPlant, {}),
                "minimal-full": (MinimalPlant, {"reduced": False})}
    runs = {}
    for label, (kind, extra) in variants.items():
        plant = kind(**terrain, **extra)
        comps = {"plant": plant, "controller": LaelapsController()}
        conns = (matching_connections(comps, "controller", "plant")
                 + matching_connections(comps, "plant", "controller"))
        master = Master(comps, conns, step_size=STEP)
        for leg in LEGS:
            master.set(f"controller.{leg}.toe.xc", CENTRES[0])
            master.set(f"controller.{leg}.toe.yc", CENTRES[1])
        rec = master.add_recorder(["plant.body.*", "plant.*.toe.contact_force"])
        master.initialize(0.0)
        master.step()       # the first step compiles (or loads) the minimal plant's kernel
        began = time.perf_counter()
        master.run(seconds)
        runs[label] = (rec.arrays(), (time.perf_counter() - began) / seconds)
    print(f"{seconds:g} s open-loop trot, {terrain}: "
          + ", ".join(f"{k} {w:.2f} s/s" for k, (_, w) in runs.items()))
    full = runs["full"][0]
    print(f"{'signal':16s} {'full end':>9s} " + " ".join(
        f"{k + ' end':>12s} {'max|diff|':>9s} {'rms':>7s}" for k in runs if k != "full"))
    for n in ("x", "y", "z", "roll", "pitch", "yaw"):
        key = f"plant.body.{n}"
        row = f"body.{n:11s} {full[key][-1]:9.4f} "
        for k, (arr, _) in runs.items():
            if k == "full":
                continue
            d = arr[key] - full[key]
            row += f"{arr[key][-1]:12.4f} {np.max(np.abs(d)):9.4f} {np.sqrt(np.mean(d * d)):7.4f}"
        print(row)
    for leg in LEGS:
        key = f"plant.{leg}.toe.contact_force"
        print(f"{leg} toe force: mean " + " / ".join(f"{a[key].mean():.1f}" for a, _ in
                                                     runs.values())
              + " N, peak " + " / ".join(f"{a[key].max():.0f}" for a, _ in runs.values())
              + " N, stance " + " / ".join(f"{np.mean(a[key] > 0):.2f}" for a, _ in
                                            runs.values())
              + " (" + " / ".join(runs) + ")")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=2.0, help="simulated s per case")
    parser.add_argument("--only", default="", help="comma-separated case names")
    parser.add_argument("--compare", action="store_true",
                        help="compare the reduced plants with the full one instead")
    parser.add_argument("--option", action="append", default=[],
                        help="plant option NAME=VALUE for every case (Python literal)")
    args = parser.parse_args(argv)
    extra = {}
    for item in args.option:
        key, _, value = item.partition("=")
        extra[key] = ast.literal_eval(value)
    if args.compare:
        compare_reduced(args.seconds, {**CASES["full-flat"], **extra})
        return
    names = [n for n in args.only.split(",") if n] or list(CASES)
    print(f"{'case':26s} {'wall s / sim s':>14s} {'CPU s / sim s':>13s} {'body x [m]':>11s} "
          f"{'Newton its':>11s} {'Jacobians':>10s}")
    results = {}
    for name in names:
        opts = {**CASES[name], **extra}
        if name.startswith("monolithic"):
            rate, cpu, x, its, jacs = monolithic(opts, args.seconds)
        elif name.startswith("direct"):
            rate, cpu, x, its, jacs = direct(opts, args.seconds)
        else:
            kind = MinimalPlant if name.startswith("minimal") else LaelapsPlant
            rate, cpu, x, its, jacs = through_master(opts, args.seconds, kind)
        results[name] = (rate, cpu)
        print(f"{name:26s} {rate:14.3f} {cpu:13.3f} {x:11.3f} {its:11d} {jacs:10d}", flush=True)
    for terrain in ("flat", "ramp10"):
        for through, alone, label in (("full", "monolithic-full", "Exudyn full"),
                                      ("minimal-full", "direct-minimal-full", "minimal full")):
            a, b = results.get(f"{through}-{terrain}"), results.get(f"{alone}-{terrain}")
            if a and b:
                print(f"master / {'monolithic' if label == 'Exudyn full' else 'bare loop'} "
                      f"({label}, {terrain}): wall {a[0] / b[0]:.3f}, CPU {a[1] / b[1]:.3f}")


if __name__ == "__main__":
    main()
