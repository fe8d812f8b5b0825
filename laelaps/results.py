"""The result folder of a run: resolved scenario, signals, plots and ``summary.json``.

A run writes ``runs/<scenario>-<YYYYmmdd-HHMMSS>[-n]/`` holding

* ``scenario.toml``: the scenario as resolved (absolute paths, defaults filled in,
  globs expanded); reading it back builds the same system;
* ``signals.npz`` and ``signals.csv``: every recorded signal and ``time``;
* one PNG per ``[[plots]]`` entry, or ``recorded-signals.png`` when there is none;
* ``summary.json``: the figures a person looks for first (see :func:`summarize`); a
  run with a leg rig adds ``rigs`` and ``rig-*.png`` (see :mod:`laelaps.rig_summary`).

Every file is written atomically: to a temporary file in the same folder, then
renamed over its name with :func:`os.replace`.
"""

from __future__ import annotations

import datetime as _dt
import fnmatch
import inspect
import itertools
import json
import math
import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from agent.task import slope_distance
from cosim.files import write_atomic

if TYPE_CHECKING:  # pragma: no cover
    from cosim import Master, Recorder
    from cosim.scenario import Scenario

SUMMARY_KEYS = ("distance", "drift", "max_roll", "max_pitch", "max_yaw", "max_torque",
                "sim_time", "wall_time", "realtime_factor")
RAMP_ANGLE_KEY = "ramp_angle_deg"
RAMP_ANGLES_KEY = "ramp_angles_deg"
DEFAULT_PLOT_TITLE = "Recorded signals"


@dataclass(frozen=True)
class RunOutcome:
    """How a run ended: ``status`` is "completed", "stopped" (a component asked to end the
    run: ``error`` says which and when; the run exits 0), "failed" or "interrupted"."""

    status: str = "completed"
    error: str | None = None


def make_run_folder(out_dir: str | os.PathLike, name: str,
                    now: _dt.datetime | None = None) -> Path:
    """Create ``out_dir/<name>-<YYYYmmdd-HHMMSS>``, or ``...-1``, ``...-2`` when taken.

    The folder is created with an exclusive ``mkdir``, so two runs started in the same
    second (even in two processes) never share one.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    base = f"{name}-{(now or _dt.datetime.now()).strftime('%Y%m%d-%H%M%S')}"
    for n in itertools.count():
        folder = out / (base if n == 0 else f"{base}-{n}")
        try:
            folder.mkdir()
        except FileExistsError:
            continue
        return folder
    raise AssertionError("unreachable")  # pragma: no cover


# ---------------------------------------------------------------------- summary
def _constructor_defaults(obj: Any) -> dict[str, Any]:
    try:
        params = inspect.signature(type(obj)).parameters.values()
    except (TypeError, ValueError):  # pragma: no cover - classes without a signature
        return {}
    return {p.name: p.default for p in params if p.default is not p.empty}


def ramp_angle_rad(scenario: Scenario, component: str, master: Master | None = None
                   ) -> float | None:
    """The single ramp angle (rad) ``component`` walks on, or None.

    Each setting is taken from the component's scenario ``options``, else its
    ``parameters``, else the constructor's default (with ``master``, from the built
    component's class). The angle is ``ramp_angle_deg`` (else an attribute of that
    name on the built component), except that a ``terrain`` of ``"flat"`` has no ramp,
    and a list ``ramp_angles_deg`` (several slopes), a ``"steps"`` terrain and a ramp
    turned about the vertical (``ramp_yaw_deg`` not 0) have no single angle along x.
    """
    spec = scenario.components.get(component)
    built = master.components.get(component) if master is not None else None
    defaults = _constructor_defaults(built) if built is not None else {}

    def setting(name: str) -> Any:
        if spec is not None and name in spec.options:
            return spec.options[name]
        if spec is not None and name in spec.parameters:
            return spec.parameters[name]
        return defaults.get(name)

    if setting("terrain") in ("flat", "steps") or setting(RAMP_ANGLES_KEY) \
            or setting("ramp_yaw_deg"):
        return None
    value = setting(RAMP_ANGLE_KEY)
    if value is None and built is not None:
        value = getattr(built, RAMP_ANGLE_KEY, None)
    if isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value):
        return math.radians(value)
    return None


def _body_source(arrays: Mapping[str, np.ndarray]) -> str | None:
    for name in arrays:
        if name.endswith(".body.x"):
            return name[: -len(".body.x")]
    return None


def _finite_or_none(value: float | None) -> float | None:
    if value is None or not math.isfinite(value):
        return None
    return float(value)


def summarize(
    arrays: Mapping[str, np.ndarray],
    sim_time: float,
    wall_time: float,
    ramp_angle: float | None = None,
) -> dict[str, float | None]:
    """The figures of ``summary.json`` from the recorded signals.

    Parameters
    ----------
    arrays : mapping of str to numpy.ndarray
        Recorded signals by full name (``"plant.body.x"``), as ``Recorder.arrays()``.
    sim_time : float
        Simulated time covered, s.
    wall_time : float
        Wall-clock time the run took, s.
    ramp_angle : float or None
        Ramp angle of the body's component, rad (None when it has no ramp setting).

    Returns
    -------
    dict
        ``distance`` (m): body displacement along the slope, ``dx / cos(ramp_angle)``
        when a ramp angle is known, else ``sqrt(dx^2 + dz^2)`` signed like ``dx``
        (``dz`` = 0 when ``body.z`` is not recorded); ``drift`` (m): final ``|body.y|``;
        ``max_roll``, ``max_pitch``, ``max_yaw`` (rad): largest absolute value;
        ``max_torque`` (N.m): largest absolute value of any recorded ``*.torque``;
        ``sim_time``, ``wall_time`` (s); ``realtime_factor``: simulated s per wall s.
        A figure whose signal was not recorded is None (JSON null). The body is the
        first component with a recorded ``body.x``.
    """
    out: dict[str, float | None] = dict.fromkeys(SUMMARY_KEYS)
    body = _body_source(arrays)

    def signal(var: str) -> np.ndarray | None:
        if body is None:
            return None
        values = arrays.get(f"{body}.{var}")
        return None if values is None or len(values) == 0 else np.asarray(values, dtype=float)

    x, y, z = signal("body.x"), signal("body.y"), signal("body.z")
    if x is not None:
        dx = float(x[-1] - x[0])
        if ramp_angle is not None:
            out["distance"] = slope_distance(dx, ramp_angle)
        else:
            dz = float(z[-1] - z[0]) if z is not None else 0.0
            out["distance"] = math.copysign(math.hypot(dx, dz), dx)
    if y is not None:
        out["drift"] = abs(float(y[-1]))
    for angle in ("roll", "pitch", "yaw"):
        values = signal(f"body.{angle}")
        if values is not None:
            out[f"max_{angle}"] = float(np.max(np.abs(values)))
    torques = [np.asarray(v, dtype=float) for n, v in arrays.items()
               if fnmatch.fnmatchcase(n, "*.torque") and len(v)]
    if torques:
        out["max_torque"] = float(max(np.max(np.abs(t)) for t in torques))
    out["sim_time"] = float(sim_time)
    out["wall_time"] = float(wall_time)
    out["realtime_factor"] = float(sim_time) / wall_time if wall_time > 0.0 else None
    return {k: _finite_or_none(v) for k, v in out.items()}


# ---------------------------------------------------------------------- the folder
def _slug(title: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", title.lower()).strip("-") or "plot"


def _units(master: Master, names: Sequence[str]) -> dict[str, str]:
    units = {}
    for full in names:
        comp, _, var = full.partition(".")
        units[full] = master.components[comp].model_description.variable(var).unit
    return units


def write_results(
    folder: str | os.PathLike,
    scenario: Scenario,
    master: Master,
    recorder: Recorder,
    wall_time: float,
    outcome: RunOutcome | None = None,
) -> dict[str, Any]:
    """Write the whole result folder of a run of ``scenario`` on ``master``.

    Parameters
    ----------
    folder : path
        An existing folder, normally from :func:`make_run_folder`.
    scenario : Scenario
        The scenario that was run (``master.scenario``).
    master : Master
        The master after the run; its time ends the simulated span.
    recorder : Recorder
        The recorder of the run (``master.recorder``).
    wall_time : float
        Wall-clock time the run took, s.
    outcome : RunOutcome, optional
        How the run ended (default: completed).

    Returns
    -------
    dict
        The summary written to ``summary.json``.
    """
    from .plots import render_png

    folder = Path(folder)
    outcome = outcome or RunOutcome()
    header = (f"Scenario {scenario.name}, resolved from {scenario.path}\n"
              f"written by laelaps on {_dt.datetime.now().isoformat(timespec='seconds')}")
    import tomli_w

    comment = "".join(f"# {line}".rstrip() + "\n" for line in header.splitlines())
    write_atomic(folder / "scenario.toml", comment + tomli_w.dumps(scenario.resolved(master)))
    recorder.to_npz(folder / "signals.npz")
    recorder.to_csv(folder / "signals.csv")

    arrays = recorder.arrays()
    plots = [(p.title, names) for p, names in scenario.plot_variables(master.components)]
    if not plots:
        plots = [(DEFAULT_PLOT_TITLE, list(recorder.names))]
    used: set[str] = set()
    for title, names in plots:
        stem = _slug(title)
        for n in itertools.count(2):
            if stem not in used:
                break
            stem = f"{_slug(title)}-{n}"
        used.add(stem)
        png = render_png(arrays["time"], {n: arrays[n] for n in names}, _units(master, names),
                         title)
        write_atomic(folder / f"{stem}.png", png)

    body = _body_source(arrays)
    angle = ramp_angle_rad(scenario, body, master) if body is not None else None
    summary: dict[str, Any] = summarize(arrays, master.time - scenario.start_time, wall_time,
                                        angle)
    summary.update(scenario=str(scenario.path), status=outcome.status, error=outcome.error,
                   robot_images=_draw_robots(folder, master, arrays))
    from .rig_summary import summarize_rigs

    rigs = summarize_rigs(folder, master, arrays)
    if rigs:
        summary["rigs"] = rigs
    write_atomic(folder / "summary.json", json.dumps(summary, indent=2, allow_nan=False) + "\n")
    from .report import write_report

    write_report(folder)
    return summary


def _draw_robots(folder: Path, master: Master, arrays: Mapping[str, np.ndarray]) -> list[str]:
    """A picture of every robot plant (a component with ``skeleton()`` and a ``trunk``
    body, as :func:`plant.render.draw_robot` needs) in its final pose.

    Returns the file names written. The body path is drawn when it was recorded.
    """
    written = []
    for name, comp in master.components.items():
        if not callable(getattr(comp, "skeleton", None)) or not hasattr(comp, "trunk"):
            continue
        from plant.render import draw_robot

        keys = [f"{name}.body.{axis}" for axis in "xyz"]
        path = np.column_stack([arrays[k] for k in keys]) if all(k in arrays for k in keys) \
            else None
        target = folder / f"robot-{name}.png"
        draw_robot(comp, target, path_xyz=path)
        written.append(target.name)
    return written
