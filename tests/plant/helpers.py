"""Shared helpers for the plant tests: start a plant, hold a pose with a joint PD."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from plant.laelaps import StartPose

STEP = 1.0e-3
"""Communication step of the tests, s."""

KP, KD = 700.0, 10.0
"""The reference controller's PD gains (N.m/rad, N.m.s/rad)."""


def started(plant):
    """Run the FMI start-up sequence on ``plant`` and return it."""
    plant.setup_experiment(0.0)
    plant.enter_initialization_mode()
    plant.exit_initialization_mode()
    return plant


def pd_step(plant, k: int, targets: Callable[[str, float], tuple[float, float]] | None = None
            ) -> None:
    """One step of a joint PD toward ``targets(leg, t)`` (default: the start pose)."""
    t = k * STEP
    start = StartPose()
    for leg in plant.legs:
        hip_ref, knee_ref = targets(leg, t) if targets else (start.hip, start.knee)
        for joint, ref in (("hip", hip_ref), ("knee", knee_ref)):
            e = ref - plant.get(f"{leg}.{joint}.angle")
            plant.set(f"{leg}.{joint}.torque", KP * e - KD * plant.get(f"{leg}.{joint}.velocity"))
    plant.do_step(t, STEP)


def run_pd(plant, seconds: float, targets=None, start_step: int = 0,
           record: Callable[[object], object] | None = None) -> list:
    """Step ``plant`` with the PD for ``seconds``; return ``record(plant)`` of every step."""
    out = []
    n = int(round(seconds / STEP))
    for k in range(start_step, start_step + n):
        pd_step(plant, k, targets)
        if record is not None:
            out.append(record(plant))
    return out


def swing(amplitude: float = 0.15, omega: float = 20.0):
    """Targets that swing hip and knee of every leg about the start pose, rad."""
    start = StartPose()

    def targets(leg: str, t: float) -> tuple[float, float]:
        phase = 0.0 if leg in ("LF", "RH") else np.pi
        return (start.hip + amplitude * np.sin(omega * t + phase),
                start.knee + amplitude * np.cos(omega * t + phase) - amplitude)

    return targets


def energy_balance(plant, seconds: float) -> tuple[np.ndarray, np.ndarray]:
    """Hold the start pose with the PD for ``seconds`` on a started ``plant``.

    Returns, per step, E(t) - E(0) - (work of the motors) in J, and the sum of the toe
    contact forces in N. The torque is held over each step, so a motor's work over a step
    is exactly its applied torque times its angle change.
    """
    names = [f"{leg}.{j}" for leg in plant.legs for j in ("hip", "knee")]
    e0 = plant.energy()["total"]
    work, balance, contact = 0.0, [], []
    for k in range(int(round(seconds / STEP))):
        before = np.array([plant.get(f"{n}.angle") for n in names])
        pd_step(plant, k)
        after = np.array([plant.get(f"{n}.angle") for n in names])
        tau = np.array([plant.get(f"{n}.torque_applied") for n in names])
        work += float(tau @ (after - before))
        balance.append(plant.energy()["total"] - e0 - work)
        contact.append(sum(plant.get(f"{leg}.toe.contact_force") for leg in plant.legs))
    return np.array(balance), np.array(contact)
