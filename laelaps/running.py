"""Running a scenario file: build its master, run it, write its result folder.

``laelaps run`` and the demo's open-loop trot come here.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from .options import CliError, one_line

#: Exit code of a run stopped by Ctrl-C or SIGTERM (its results are written).
EXIT_INTERRUPTED = 130


def run_scenario(path: Path, out: Path, stop_time: float | None = None,
                 progress: bool = True, settings: dict[str, Any] | None = None,
                 overlays: Sequence[Any] = ()) -> int:
    """Load, run and save one scenario; print a short summary, then the result folder.

    Parameters
    ----------
    path : Path
        The scenario file.
    out : Path
        Folder in which the run's own result folder is created.
    stop_time : float, optional
        Overrides the scenario's stop time, s.
    progress : bool
        Show the progress bar on stderr (only once a run has lasted a few seconds).
    settings : dict, optional
        Component options or parameters changed from the file's (``--set``; see
        :meth:`cosim.scenario.Scenario.with_settings`); the result folder's scenario
        copy holds them.
    overlays : sequence, optional
        Overlay files or tables merged over the scenario before ``settings``
        (``--plant``, ``--controller``; :func:`cosim.scenario.read_scenario`); the
        result folder's scenario copy is the merged one.

    Returns
    -------
    int
        0 when the run completed, 2 when a step failed, 130 when interrupted (the result
        folder is written in every case once the scenario has loaded).
    """
    from agent.progress import RunProgress
    from cosim import CosimError
    from cosim.scenario import read_scenario

    from .results import RunOutcome, make_run_folder, write_results

    scenario = read_scenario(path, overlays).with_settings(settings or {})
    if stop_time is not None:
        scenario = scenario.with_stop_time(stop_time, key="--stop-time")
    if out.exists() and not out.is_dir():
        raise CliError(f"--out {out}: is a file, expected a folder")
    master = scenario.build()
    outcome = RunOutcome()
    bar = RunProgress(scenario.start_time, scenario.stop_time) if progress else None
    began = time.perf_counter()
    try:
        master.initialize(scenario.start_time, scenario.stop_time)
        every = max(1, min(100, scenario.n_steps // 100))
        master.run(scenario.stop_time,
                   callback=(lambda m: bar.update(m.time)) if bar else None,
                   callback_every=every)
        if master.stopped_by is not None:     # a component asked to end the run there
            who, at, why = master.stopped_by
            outcome = RunOutcome("stopped", one_line(
                f"{who} asked to stop the simulation at t = {at:.6g} s: {why}"))
    except CosimError as exc:
        outcome = RunOutcome("failed", one_line(str(exc)))
    except KeyboardInterrupt:
        outcome = RunOutcome("interrupted", f"interrupted at t = {master.time:.6g} s")
    wall = time.perf_counter() - began
    if bar is not None:
        bar.close(master.time)
    try:
        folder = make_run_folder(out, scenario.name)
        summary = write_results(folder, scenario, master, master.recorder, wall, outcome)
    finally:
        master.terminate()
    print_summary(scenario.name, summary)
    if outcome.status == "stopped":
        print(f"  stopped: {outcome.error}")
    print(folder.resolve())
    if outcome.status == "failed":
        raise CliError(f"{scenario.path}: run stopped: {outcome.error} "
                       f"(partial results in {folder.resolve()})")
    return EXIT_INTERRUPTED if outcome.status == "interrupted" else 0


def print_summary(name: str, summary: dict) -> None:
    """Print the two lines of a run's summary (and the rigs', if any)."""
    def fmt(key: str, unit: str) -> str:
        value = summary.get(key)
        return "n/a" if value is None else f"{value:.4g} {unit}".rstrip()

    print(f"{name}: {summary['status']}, simulated {fmt('sim_time', 's')} in "
          f"{fmt('wall_time', 's')} ({fmt('realtime_factor', 'x real time')})")
    print(f"  distance {fmt('distance', 'm')}, drift {fmt('drift', 'm')}, max |roll| "
          f"{fmt('max_roll', 'rad')}, |pitch| {fmt('max_pitch', 'rad')}, |yaw| "
          f"{fmt('max_yaw', 'rad')}, max |torque| {fmt('max_torque', 'N.m')}")
    if summary.get("rigs"):
        from .rig_summary import format_rigs

        for line in format_rigs(summary["rigs"]):
            print(line)
