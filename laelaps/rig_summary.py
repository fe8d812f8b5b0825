"""The figures and plots of a leg on the test rig (:class:`plant.LegRig`) after a run.

For every ``LegRig`` in a run, the controller driving it (the component whose output
drives the rig's hip torque) gives the set-points and the rig the measurements:

* tracking: the distance between the rig's toe and the planner's target (rms, max, and
  the rms with the toe on and off the ground), the hip and knee angle errors (rms, max),
  and the extent of both paths (semi-axes of the ellipse) after the start transient;
* the step response, when the controller's ellipse-centre input ``L.toe.xc`` or
  ``L.toe.yc`` is driven by a recorded piecewise-constant signal that changes: rise time
  (10-90 %), overshoot and settling time (2 %) of the toe coordinate it moves (x or y),
  from ``control.step_info``, and the final error against the new command;
* plots ``rig-<name>-toe-path.png`` (toe path against the reference, x-y, when the
  reference moves), ``rig-<name>-joints.png`` (set-points against angles) and
  ``rig-<name>-step.png`` (the step response).

The controller's outputs are held from the step that computed them, so the value
recorded at ``t + h`` (``h`` its step) is the target for ``t``: the set-points are
compared with the measurements ``h`` earlier.
"""

from __future__ import annotations

import io
import math
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from cosim.files import write_atomic

if TYPE_CHECKING:  # pragma: no cover
    from cosim import Master

SETTLE_TIME = 1.0
"""Start transient the tracking figures skip, s: the rig settles onto the ground from the
start pose and hops into its gait (at most half the run is skipped)."""

SETTLING_BAND = 0.02
"""Settling band of the step response, a fraction of the response's final change."""

RISE_LIMITS = (0.1, 0.9)
"""Rise time from 10 % to 90 % of the response's final change."""


@dataclass(frozen=True)
class RigLoop:
    """One rig, its leg, the controller driving it and the step it is given.

    Parameters
    ----------
    rig : str
        The ``LegRig`` component's name.
    leg : str
        Its leg (``"LF"`` ...).
    controller : str
        The component driving the rig's hip torque.
    period : float
        The controller's step, s (its rate times the base step).
    step_input : str or None
        ``"controller.L.toe.yc"`` (or ``xc``) when a connection drives it, else None.
    step_source : str or None
        The output driving ``step_input`` (full name), else None.
    """

    rig: str
    leg: str
    controller: str
    period: float
    step_input: str | None = None
    step_source: str | None = None


def find_rig_loops(master: Master) -> list[RigLoop]:
    """Every ``plant.LegRig`` of ``master`` with the controller driving it."""
    rig_module = sys.modules.get("plant.rig")
    if rig_module is None:      # no LegRig can have been built
        return []
    drivers = {(c.target, c.input): c for c in master.connections}
    loops = []
    for name, comp in master.components.items():
        if not isinstance(comp, rig_module.LegRig):
            continue
        leg = next(iter(comp.legs))
        hip = drivers.get((name, f"{leg}.hip.torque"))
        if hip is None:
            continue
        ctrl = hip.source
        step_input = step_source = None
        for coord in ("yc", "xc"):
            link = drivers.get((ctrl, f"{leg}.toe.{coord}"))
            if link is not None:
                step_input, step_source = f"{ctrl}.{link.input}", f"{link.source}.{link.output}"
                break
        period = master.step_size * master.rates.get(ctrl, 1)
        loops.append(RigLoop(name, leg, ctrl, period, step_input, step_source))
    return loops


# ---------------------------------------------------------------------- figures
def _rms(values: np.ndarray) -> float | None:
    return float(np.sqrt(np.mean(values ** 2))) if values.size else None


def _max(values: np.ndarray) -> float | None:
    return float(np.max(np.abs(values))) if values.size else None


def _finite(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def held_target(time: np.ndarray, recorded: np.ndarray, period: float) -> np.ndarray:
    """The target for each sample time from a held output recorded one step later.

    Parameters
    ----------
    time : numpy.ndarray
        Record times, s.
    recorded : numpy.ndarray
        A controller output as recorded (the value at ``t`` was computed at ``t - period``).
    period : float
        The controller's step, s.

    Returns
    -------
    numpy.ndarray
        ``recorded`` at ``time + period`` (interpolated; NaN past the last sample).
    """
    shifted = np.interp(time + period, time, recorded)
    shifted[time + period > time[-1] + 1e-9 * max(1.0, abs(time[-1]))] = np.nan
    return shifted


def find_step(time: np.ndarray, command: np.ndarray) -> tuple[int, int] | None:
    """Sample indices ``(i, j)`` of the first change of a piecewise-constant command.

    ``command[i]`` is the first sample holding the new value, ``j`` the end (exclusive)
    of the span that holds it: the next change or the end of the record. None when the
    command never changes.
    """
    changes = np.flatnonzero(np.diff(command) != 0.0) + 1
    if changes.size == 0:
        return None
    i = int(changes[0])
    j = int(changes[1]) if changes.size > 1 else len(time)
    return i, j


def step_figures(time: np.ndarray, command: np.ndarray, response: np.ndarray
                 ) -> dict[str, float | None] | None:
    """Rise time, overshoot and settling time of ``response`` to a step of ``command``.

    Parameters
    ----------
    time : numpy.ndarray
        Record times, s.
    command : numpy.ndarray
        The stepped command (piecewise constant), in the response's unit.
    response : numpy.ndarray
        The coordinate it moves, in the same unit.

    Returns
    -------
    dict or None
        ``time`` (s, first sample with the new command), ``command_from``,
        ``command_to``, ``response_from``, ``response_to`` (the last value before the
        step and at the end of the span), ``rise_time`` (s, 10-90 % of the response's
        change), ``overshoot`` (% of that change), ``settling_time`` (s after the step,
        from when the response stays within 2 % of the change around ``response_to``),
        ``peak_time`` (s after the step), ``final_error`` (``response_to -
        command_to``), from ``control.step_info`` over the span the new command holds.
        None when the command does not change.
    """
    import control

    found = find_step(time, command)
    if found is None:
        return None
    i, j = found
    t0 = float(time[i])
    span = slice(i - 1, j)
    change = response[span] - response[i - 1]
    info = control.step_info(change, timepts=time[span] - t0,
                             SettlingTimeThreshold=SETTLING_BAND, RiseTimeLimits=RISE_LIMITS)
    out = {"time": t0, "command_from": float(command[i - 1]), "command_to": float(command[i]),
           "response_from": float(response[i - 1]), "response_to": float(response[j - 1]),
           "rise_time": info["RiseTime"], "overshoot": info["Overshoot"],
           "settling_time": info["SettlingTime"], "peak_time": info["PeakTime"],
           "final_error": float(response[j - 1] - command[i])}
    return {k: _finite(v) for k, v in out.items()}


def _window(time: np.ndarray, period: float, end: float | None) -> np.ndarray:
    """Samples after the start transient (SETTLE_TIME, at most half the run) and before
    ``end`` (s) whose target is known (the target of the last ``period`` is not)."""
    eps = 1e-9 * max(1.0, abs(float(time[-1])))
    start = float(time[0]) + min(SETTLE_TIME, 0.5 * float(time[-1] - time[0]))
    keep = (time >= start - eps) & (time + period <= time[-1] + eps)
    if end is not None:
        keep &= time < end - eps
    return keep


def rig_figures(arrays: Mapping[str, np.ndarray], loop: RigLoop) -> dict[str, Any]:
    """The summary of one rig (see the module's description).

    Parameters
    ----------
    arrays : mapping of str to numpy.ndarray
        Recorded signals by full name, with ``time``.
    loop : RigLoop
        The rig and its controller.

    Returns
    -------
    dict
        ``leg``, ``controller``, ``from_time``/``to_time`` (s, the tracking window:
        after the start transient, before the step if any), ``toe_error_rms``,
        ``toe_error_max``, ``toe_error_rms_on_ground``, ``toe_error_rms_off_ground``
        (m), ``hip_error_rms``, ``hip_error_max``, ``knee_error_rms``,
        ``knee_error_max`` (rad), ``ref_semi_axes`` and ``toe_semi_axes`` (m: half the
        x range and the y range of the reference and of the toe path), and ``step``
        (see :func:`step_figures`, with the ``input`` stepped and the ``response``
        measured) or None. A figure whose signals were not recorded is None.
    """
    time = np.asarray(arrays["time"], dtype=float)
    r, c, leg = loop.rig, loop.controller, loop.leg

    def signal(full: str) -> np.ndarray | None:
        values = arrays.get(full)
        return None if values is None else np.asarray(values, dtype=float)

    def target(var: str) -> np.ndarray | None:
        values = signal(f"{c}.{leg}.{var}")
        return None if values is None else held_target(time, values, loop.period)

    out: dict[str, Any] = {"leg": leg, "controller": c, "step": None}
    command = signal(loop.step_source) if loop.step_source else None
    step_end = None
    if command is not None:
        found = find_step(time, command)
        if found is not None:
            # the first target computed from the new command (Gauss-Seidel: one step early)
            step_end = float(time[found[0]]) - loop.period
            coord = "y" if loop.step_input.endswith("yc") else "x"
            response = signal(f"{r}.{leg}.toe.{coord}")
            if response is not None:
                out["step"] = {"input": loop.step_input,
                               "response": f"{r}.{leg}.toe.{coord}",
                               **step_figures(time, command, response)}
    window = _window(time, loop.period, step_end)
    x, y = signal(f"{r}.{leg}.toe.x"), signal(f"{r}.{leg}.toe.y")
    x_ref, y_ref = target("toe.x_ref"), target("toe.y_ref")
    out["from_time"] = float(time[window][0]) if window.any() else None
    out["to_time"] = float(time[window][-1]) if window.any() else None
    keys = ("toe_error_rms", "toe_error_max", "toe_error_rms_on_ground",
            "toe_error_rms_off_ground", "ref_semi_axes", "toe_semi_axes")
    out.update(dict.fromkeys(keys))
    if all(v is not None for v in (x, y, x_ref, y_ref)) and window.any():
        e = np.hypot(x - x_ref, y - y_ref)[window]
        out["toe_error_rms"], out["toe_error_max"] = _rms(e), _max(e)
        force = signal(f"{r}.{leg}.toe.contact_force")
        if force is not None:
            on = force[window] > 0.0
            out["toe_error_rms_on_ground"] = _rms(e[on])
            out["toe_error_rms_off_ground"] = _rms(e[~on])
        out["ref_semi_axes"] = [0.5 * float(np.ptp(x_ref[window])), float(np.ptp(y_ref[window]))]
        out["toe_semi_axes"] = [0.5 * float(np.ptp(x[window])), float(np.ptp(y[window]))]
    for joint in ("hip", "knee"):
        angle, ref = signal(f"{r}.{leg}.{joint}.angle"), target(f"{joint}.angle_ref")
        if angle is None or ref is None or not window.any():
            out[f"{joint}_error_rms"] = out[f"{joint}_error_max"] = None
            continue
        e = (angle - ref)[window]
        out[f"{joint}_error_rms"], out[f"{joint}_error_max"] = _rms(e), _max(e)
    return out


# ---------------------------------------------------------------------- plots
def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    return buf.getvalue()


def _figure(width: float, height: float):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=110, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def draw_toe_path(time: np.ndarray, x: np.ndarray, y: np.ndarray, x_ref: np.ndarray,
                  y_ref: np.ndarray, window: np.ndarray, title: str) -> bytes:
    """PNG of the toe path against the reference in the leg plane (x-y, m)."""
    fig = _figure(6.0, 5.0)
    ax = fig.subplots()
    ax.plot(x_ref[window], y_ref[window], "k--", lw=1.2, label="planner's reference")
    ax.plot(x[window], y[window], lw=1.0, color="tab:blue", label="rig toe")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("toe x, leg plane (m)")
    ax.set_ylabel("toe y, leg plane (m)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small", loc="best")
    ax.set_title(f"{title}, {time[window][0]:.2f}-{time[window][-1]:.2f} s")
    return _png(fig)


def draw_joints(time: np.ndarray, joints: Mapping[str, tuple[np.ndarray, np.ndarray]],
                title: str) -> bytes:
    """PNG of each joint's set-point and angle (rad) against time (s)."""
    fig = _figure(8.0, 2.4 * len(joints) + 0.9)
    axes = fig.subplots(len(joints), 1, sharex=True, squeeze=False)[:, 0]
    for ax, (joint, (ref, angle)) in zip(axes, joints.items(), strict=True):
        ax.plot(time, ref, "k--", lw=1.0, label=f"{joint} set-point")
        ax.plot(time, angle, lw=1.0, label=f"{joint} angle")
        ax.set_ylabel(f"{joint} (rad)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="small", loc="best")
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(title)
    return _png(fig)


def draw_step(time: np.ndarray, command: np.ndarray, response: np.ndarray,
              step: Mapping[str, Any], title: str) -> bytes:
    """PNG of a step response: command and response (m) against time after the step (s),
    with the 10 % and 90 % levels, the 2 % band and the settling time."""
    t0 = step["time"]
    keep = time >= t0 - 0.1
    fig = _figure(8.0, 3.6)
    ax = fig.subplots()
    ax.plot(time[keep] - t0, command[keep], "k--", lw=1.0, label="command")
    ax.plot(time[keep] - t0, response[keep], lw=1.2, label="response")
    y0, y1 = step["response_from"], step["response_to"]
    for level in RISE_LIMITS:
        ax.axhline(y0 + level * (y1 - y0), color="0.6", lw=0.6, ls=":")
    band = SETTLING_BAND * abs(y1 - y0)
    ax.axhspan(y1 - band, y1 + band, color="tab:green", alpha=0.15, label="2 % band")
    if step["settling_time"] is not None:
        ax.axvline(step["settling_time"], color="tab:green", lw=0.8,
                   label=f"settled {step['settling_time']:.3f} s")
    rise = "n/a" if step["rise_time"] is None else f"{step['rise_time'] * 1e3:.0f} ms"
    over = "n/a" if step["overshoot"] is None else f"{step['overshoot']:.1f} %"
    ax.set_title(f"{title}: rise {rise}, overshoot {over}")
    ax.set_xlabel("time after the step (s)")
    ax.set_ylabel("m")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small", loc="best")
    return _png(fig)


def write_rig_plots(folder: Path, arrays: Mapping[str, np.ndarray], loop: RigLoop,
                    figures: Mapping[str, Any]) -> list[str]:
    """Write the rig's plots into ``folder``; returns the file names written."""
    time = np.asarray(arrays["time"], dtype=float)
    r, c, leg = loop.rig, loop.controller, loop.leg
    written = []

    def get(full: str) -> np.ndarray | None:
        values = arrays.get(full)
        return None if values is None else np.asarray(values, dtype=float)

    def save(stem: str, png: bytes) -> None:
        name = f"rig-{r}-{stem}.png"
        write_atomic(folder / name, png)
        written.append(name)

    x, y = get(f"{r}.{leg}.toe.x"), get(f"{r}.{leg}.toe.y")
    x_ref, y_ref = get(f"{c}.{leg}.toe.x_ref"), get(f"{c}.{leg}.toe.y_ref")
    moving = any(figures.get("ref_semi_axes") or ())    # no path to draw for a still target
    if all(v is not None for v in (x, y, x_ref, y_ref)) and moving:
        window = (time >= figures["from_time"]) & (time <= figures["to_time"])
        save("toe-path", draw_toe_path(time, x, y, held_target(time, x_ref, loop.period),
                                       held_target(time, y_ref, loop.period), window,
                                       f"{r} ({leg}): toe path and reference"))
    joints = {}
    for joint in ("hip", "knee"):
        angle, ref = get(f"{r}.{leg}.{joint}.angle"), get(f"{c}.{leg}.{joint}.angle_ref")
        if angle is not None and ref is not None:
            joints[joint] = (held_target(time, ref, loop.period), angle)
    if joints:
        save("joints", draw_joints(time, joints, f"{r} ({leg}): joint set-points and angles"))
    step = figures.get("step")
    if step is not None:
        save("step", draw_step(time, get(loop.step_source), get(step["response"]), step,
                               f"{r} ({leg}): {step['input']} step, {step['response']}"))
    return written


# ---------------------------------------------------------------------- the run
def summarize_rigs(folder: str | Path, master: Master, arrays: Mapping[str, np.ndarray]
                   ) -> dict[str, dict[str, Any]]:
    """Figures (and plots in ``folder``) of every leg rig of a run, by rig name.

    Each entry is :func:`rig_figures`'s dict plus ``plots`` (the file names written).
    Empty when the run has no ``plant.LegRig`` driven by a controller, or no samples.
    """
    if len(arrays.get("time", ())) < 2:
        return {}
    out = {}
    for loop in find_rig_loops(master):
        figures = rig_figures(arrays, loop)
        figures["plots"] = write_rig_plots(Path(folder), arrays, loop, figures)
        out[loop.rig] = figures
    return out


def format_rigs(rigs: Mapping[str, Mapping[str, Any]] | None) -> list[str]:
    """Lines printed after a run's summary: each rig's tracking and step figures."""
    def mm(value: float | None) -> str:
        return "n/a" if value is None else f"{value * 1e3:.1f} mm"

    def mrad(value: float | None) -> str:
        return "n/a" if value is None else f"{value * 1e3:.1f} mrad"

    lines = []
    for name, f in (rigs or {}).items():
        if f.get("from_time") is not None:
            lines.append(
                f"  {name} ({f['leg']}, {f['from_time']:.2f}-{f['to_time']:.2f} s): toe error "
                f"rms {mm(f['toe_error_rms'])} (on ground {mm(f['toe_error_rms_on_ground'])}, "
                f"off {mm(f['toe_error_rms_off_ground'])}), max {mm(f['toe_error_max'])}; "
                f"hip rms {mrad(f['hip_error_rms'])}, max {mrad(f['hip_error_max'])}; knee "
                f"rms {mrad(f['knee_error_rms'])}, max {mrad(f['knee_error_max'])}")
        s = f.get("step")
        if s is not None:
            def sec(key: str, s: Mapping[str, Any] = s) -> str:
                return "n/a" if s[key] is None else f"{s[key]:.3f} s"

            over = "n/a" if s["overshoot"] is None else f"{s['overshoot']:.1f} %"
            lines.append(
                f"  {name} step {s['input']} {s['command_from']:+.3f} -> "
                f"{s['command_to']:+.3f} at {s['time']:.3f} s: rise {sec('rise_time')}, "
                f"overshoot {over}, settling {sec('settling_time')}, final error "
                f"{mm(s['final_error'])}")
    return lines
