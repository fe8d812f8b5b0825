"""Draw the figures of docs/controller.md (docs/figures/controller_*.png).

Run from the repository root: MPLBACKEND=Agg .venv/bin/python docs/figures/controller_figures.py
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import control
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from controller import LaelapsController  # noqa: E402
from controller.kinematics import forward, workspace_radii  # noqa: E402
from controller.parameters import LEGS, PAPER_TOE_NUMBER, ControllerParameters  # noqa: E402
from controller.trajectory import toe_targets  # noqa: E402
from plant.servo import ServoParameters  # noqa: E402
from tests.controller.servo_loop import (  # noqa: E402
    MOTORS,
    build_loop,
    joint_references,
    linear_loop,
    loop_transfer,
)

OUT = ROOT / "docs" / "figures"


def trajectory_figure() -> None:
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 3.8))
    t = np.linspace(0.0, 2 * math.pi / 30.0, 400)
    for name, (a, b), style in (("paper a=0.06, b=0.03", (0.06, 0.03), "-"),
                                ("reference a=0.03, b=0.06", (0.03, 0.06), "--")):
        x, y = toe_targets(t, 0.0, -0.525, 0.0, a, b, 30.0, 1.0)
        ax1.plot(x, y, style, label=name)
    x, y = toe_targets(t, 0.0, -0.525, 0.0, 0.06, 0.03, 30.0, 1.0)
    for k in (40, 120, 280, 330):
        ax1.annotate("", xy=(x[k + 5], y[k + 5]), xytext=(x[k], y[k]),
                     arrowprops=dict(arrowstyle="->", color="k"))
    ax1.set(xlabel="x (m, forward)", ylabel="y (m, up)", aspect="equal",
            title="toe path, sense +1: stance sweeps back")
    ax1.legend(fontsize=8, loc="upper right")
    q = ControllerParameters()
    t = np.linspace(0.0, 0.42, 800)
    for leg in LEGS:
        x, y = toe_targets(t, 0.0, -0.525, q.phase(leg), q.a, q.b, q.omega, q.sense)
        ax2.plot(t, y, label=f"{leg} (toe {PAPER_TOE_NUMBER[leg]}, phi={q.phase(leg):.2f})")
    ax2.set(xlabel="t (s)", ylabel="y_toe (m)", title="diagonal pairs in antiphase")
    ax2.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(OUT / "controller_trajectory.png", dpi=110)
    plt.close(fig)


def step_figure() -> None:
    c = LaelapsController(a=0.0, b=0.0)
    q = c.parameters
    master = build_loop(c)
    r0 = joint_references(q, np.array([0.0]), {leg: 0.0 for leg in LEGS},
                          {leg: q.yc_start for leg in LEGS})
    for m in MOTORS:
        master.set(f"plant.{m}.angle_start", float(r0[m][0]))
    rec = master.add_recorder(["plant.LF.*", "controller.LF.*"])
    master.initialize()
    master.run(0.05)
    master.set("controller.LF.toe.xc", 0.015)
    master.run(0.3)
    d = rec.arrays()
    t = d["time"]
    xc = {leg: np.where(t >= 0.05 - 1e-12, 0.015, 0.0) if leg == "LF" else np.zeros_like(t)
          for leg in LEGS}
    refs = joint_references(q, t, xc, {leg: np.full_like(t, q.yc_start) for leg in LEGS})
    servo = master.components["plant"]
    fig, axes = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    for joint, color in (("hip", "C0"), ("knee", "C1")):
        m = f"LF.{joint}"
        loop = linear_loop(servo.get(f"{m}.inertia"), servo.get(f"{m}.damping"), q)
        q0 = d[f"plant.{m}.angle"][0]
        resp = control.forced_response(loop, T=t, U=refs[m] - q0, X0=0.0)
        err = np.max(np.abs(resp.outputs[0] + q0 - d[f"plant.{m}.angle"]))
        axes[0].plot(t, refs[m], ":", color=color, label=f"{m} set-point")
        axes[0].plot(t, d[f"plant.{m}.angle"], color=color, label=f"{m} master")
        axes[0].plot(t, resp.outputs[0] + q0, "x", color="k", ms=3, markevery=7,
                     label=f"{m} python-control (max diff {err:.1e} rad)")
        axes[1].plot(t, d[f"controller.{m}.torque"], color=color, label=f"{m} torque")
    axes[0].set(ylabel="motor angle (rad)", title="LF toe step xc 0 -> 0.015 m at 0.05 s")
    axes[0].legend(fontsize=7, ncol=2)
    axes[1].set(xlabel="t (s)", ylabel="torque (N.m)")
    axes[1].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(OUT / "controller_step.png", dpi=110)
    plt.close(fig)


def tracking_figure() -> None:
    c = LaelapsController()
    q = c.parameters
    master = build_loop(c)
    r0 = joint_references(q, np.array([0.0]), {leg: q.xc_start for leg in LEGS},
                          {leg: q.yc_start for leg in LEGS})
    for m in MOTORS:
        master.set(f"plant.{m}.angle_start", float(r0[m][0]))
    rec = master.add_recorder(["plant.*"])
    master.initialize()
    master.run(1.0)
    d = rec.arrays()
    t = d["time"]
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 3.8))
    x, y = toe_targets(t, q.xc_start, q.yc_start, q.phase("LF"), q.a, q.b, q.omega, q.sense)
    fx, fy = forward(d["plant.LF.hip.angle"], d["plant.LF.knee.angle"], q.l1, q.l2)
    late = t > 0.6
    ax1.plot(x[late], y[late], label="planned (eq. 4)")
    ax1.plot(fx[late], fy[late], label="servo leg (FK of motor angles)")
    ax1.set(xlabel="x (m)", ylabel="y (m)", aspect="equal", title="LF toe, PD 700/10, 30 rad/s")
    ax1.legend(fontsize=8)
    for leg in LEGS:
        x, y = toe_targets(t, q.xc_start, q.yc_start, q.phase(leg), q.a, q.b, q.omega, q.sense)
        fx, fy = forward(d[f"plant.{leg}.hip.angle"], d[f"plant.{leg}.knee.angle"], q.l1, q.l2)
        ax2.plot(t, 1e3 * np.hypot(fx - x, fy - y), label=leg)
    ax2.set(xlabel="t (s)", ylabel="toe error (mm)", title="distance planned - followed")
    ax2.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(OUT / "controller_tracking.png", dpi=110)
    plt.close(fig)


def loop_figure() -> None:
    sp = ServoParameters()
    q = ControllerParameters()
    w = np.logspace(-1, math.log10(math.pi / q.period) - 1e-6, 2000)
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    for joint in ("hip", "knee"):
        resp = loop_transfer(sp.inertia(joint), getattr(sp, f"{joint}_damping"), q)(
            np.exp(1j * w * q.period))
        ax1.semilogx(w, 20 * np.log10(np.abs(resp)), label=joint)
        ax2.semilogx(w, np.degrees(np.unwrap(np.angle(resp))), label=joint)
    ax1.axhline(0.0, color="k", lw=0.5)
    ax2.axhline(-180.0, color="k", lw=0.5)
    ax1.set(ylabel="|L| (dB)", title="loop transfer at the plant input, default gains, 1 kHz")
    ax2.set(xlabel="frequency (rad/s)", ylabel="phase (deg)")
    ax1.legend()
    fig.tight_layout()
    fig.savefig(OUT / "controller_loop.png", dpi=110)
    plt.close(fig)


def workspace_figure() -> None:
    q = ControllerParameters()
    fig, ax = plt.subplots(figsize=(5, 5))
    a = np.linspace(0, 2 * math.pi, 400)
    for r in workspace_radii(q.l1, q.l2, q.workspace_margin):
        ax.plot(r * np.cos(a), r * np.sin(a), "k-", lw=0.8)
    hip, knee = np.meshgrid(np.linspace(q.hip_angle_min, q.hip_angle_max, 60),
                            np.linspace(q.knee_angle_min, q.knee_angle_max, 60))
    ok = ((knee - hip) >= 0.0)
    x, y = forward(hip[ok], knee[ok], q.l1, q.l2)
    ax.plot(x, y, ".", ms=1.5, color="C0", label="within the motor ranges +-1.25 rad")
    ax.add_patch(plt.Rectangle((-0.16, -0.55), 0.32, 0.08, fill=False, color="C3",
                               label="agent's centres +- semi-axes"))
    ax.set(xlabel="x (m)", ylabel="y (m)", aspect="equal", title="reachable toe positions")
    ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    fig.savefig(OUT / "controller_workspace.png", dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    OUT.mkdir(parents=True, exist_ok=True)
    trajectory_figure()
    step_figure()
    tracking_figure()
    loop_figure()
    workspace_figure()
    print("\n".join(str(p.relative_to(ROOT)) for p in sorted(OUT.glob("controller_*.png"))))
