"""Cost of LaelapsController.do_step for all 8 motors: plain floats vs numpy.

Prints microseconds per call (best of REPEATS runs of STEPS calls) for
  1. LaelapsController.do_step as shipped (the law on plain Python floats, math module),
  2. the same component with the law vectorised over the four legs with numpy,
  3. the law alone (no Component.do_step bookkeeping), for both,
and the share of real time each takes at the 1 kHz control rate. Both variants are
first checked to give the same outputs over a run with NaN and unreachable targets.
Target: <= 20 us per call. Run: .venv/bin/python benchmarks/bench_controller.py
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from controller import LaelapsController  # noqa: E402
from controller.kinematics import forward, inverse  # noqa: E402
from controller.pid import pid_step_array  # noqa: E402
from controller.trajectory import toe_targets  # noqa: E402
from cosim import StepFailed  # noqa: E402

STEPS = 20_000
REPEATS = 5
H = 1e-3
TARGET_US = 20.0


class VectorisedController(LaelapsController):
    """The same control law, vectorised over the legs with numpy (for comparison only)."""

    def _configure(self, q) -> None:
        super()._configure(q)
        self._phase_array = np.array(self._phases)
        self._speed_limits = np.tile([q.hip_speed_limit, q.knee_speed_limit], 4)

    def _law(self, t: float, u: list[float], commit: bool) -> list[float]:
        q = self.parameters
        ik = self._ik
        a = np.asarray(u).reshape(4, 6)
        if not np.isfinite(a[:, 2:]).all():
            raise StepFailed(self.instance_name, t, "a measured motor angle/velocity is NaN")
        x, y = toe_targets(t, a[:, 0], a[:, 1], self._phase_array, q.a, q.b, q.omega, q.sense)
        finite = np.isfinite(x) & np.isfinite(y)
        x = np.where(finite, x, 0.0)
        y = np.where(finite, y, 0.0)
        r = np.hypot(x, y)
        moved = (r > ik.r_max) | (r < ik.r_min)
        direction = np.arctan2(y, x)
        rc = np.clip(r, ik.r_min, ik.r_max)
        x = np.where(moved, rc * np.cos(direction), x)
        y = np.where(moved, rc * np.sin(direction), y)
        hip, knee = inverse(x, y, ik.l1, ik.l2)
        outside = ((hip < ik.hip_min) | (hip > ik.hip_max) | (knee < ik.knee_min)
                   | (knee > ik.knee_max))
        hip = np.clip(hip, ik.hip_min, ik.hip_max)
        knee = np.clip(knee, ik.knee_min, ik.knee_max)
        relative = knee - hip
        held = np.asarray(self._held).reshape(4, 2)
        hold = ~finite | (r == 0.0) | (outside & ((relative < ik.theta1_min)
                                                  | (relative > ik.theta1_max)))
        hip = np.where(hold, held[:, 0], hip)
        knee = np.where(hold, held[:, 1], knee)
        saturated = hold | moved | outside
        fx, fy = forward(hip, knee, ik.l1, ik.l2)
        x = np.where(saturated, fx, x)
        y = np.where(saturated, fy, y)
        refs = np.column_stack([hip, knee]).ravel()
        angles = a[:, [2, 4]].ravel()
        velocities = a[:, [3, 5]].ravel()
        previous = np.asarray(self._previous) if self._started else angles
        rate = (angles - previous) / q.period if self._difference else velocities
        tau, integral = pid_step_array(refs - angles, rate, velocities,
                                       np.asarray(self._integral), q.p, q.i, q.d, q.period,
                                       q.torque_limit, q.integral_limit, self._speed_limits)
        if commit:
            self._held = refs.tolist()
            self._integral = integral.tolist()
            self._previous = angles.tolist()
            self._started = True
        return np.column_stack([tau[0::2], tau[1::2], x, y, hip, knee,
                                saturated.astype(float)]).ravel().tolist()


def started(cls):
    c = cls(i=50.0)  # a visible integrator for the equivalence check
    c.setup_experiment(0.0)
    c.enter_initialization_mode()
    c.exit_initialization_mode()
    return c


def check_equivalence() -> float:
    """Largest output difference between the two variants over a varied 2 s run."""
    a, b = started(LaelapsController), started(VectorisedController)
    outputs = a._out_idx
    worst = 0.0
    for k in range(2000):
        for c in (a, b):
            c.set("LF.hip.angle", -0.5 + 0.2 * math.sin(0.01 * k))
            c.set("RF.knee.velocity", 3.0 * math.cos(0.02 * k))
            c.set("LH.toe.xc", math.nan if k % 97 == 0 else 0.1 * math.sin(0.003 * k))
            c.set("RH.toe.yc", -0.9 if k % 50 < 5 else -0.52)
            c.do_step(c.time, H)
        worst = max(worst, float(np.max(np.abs(a._values[outputs] - b._values[outputs]))))
    return worst


def best_of(fn) -> float:
    """Best wall time over REPEATS runs of ``fn()``, in microseconds per call."""
    times = []
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times) / STEPS * 1e6


def time_do_step(cls) -> float:
    c = started(cls)
    t = c.time

    def loop() -> None:
        nonlocal t
        step = c.do_step
        for _ in range(STEPS):
            step(t, H)
            t = c.time

    return best_of(loop)


def time_law(cls) -> float:
    c = started(cls)
    u = c._values[c._in_idx].tolist()

    def loop() -> None:
        law = c._law
        for k in range(STEPS):
            law(k * H, u, True)

    return best_of(loop)


def main() -> int:
    worst = check_equivalence()
    print(f"plain-float and numpy laws agree to {worst:.2e} (outputs, over 2000 steps)")
    rows = [
        ("do_step, plain floats (shipped)", time_do_step(LaelapsController)),
        ("do_step, numpy vectorised", time_do_step(VectorisedController)),
        ("law only, plain floats", time_law(LaelapsController)),
        ("law only, numpy vectorised", time_law(VectorisedController)),
    ]
    print(f"{'variant (8 motors per call)':36s} {'us/call':>9s} {'% of real time at 1 kHz':>24s}")
    for name, us in rows:
        print(f"{name:36s} {us:9.2f} {us / 1e3 * 100:23.2f}%")
    shipped = rows[0][1]
    verdict = "meets" if shipped <= TARGET_US else "MISSES"
    print(f"shipped do_step {shipped:.2f} us {verdict} the target of {TARGET_US:.0f} us")
    return 0 if worst < 1e-9 else 1


if __name__ == "__main__":
    sys.exit(main())
