"""``laelaps sweep``: a policy evaluated over every combination of parameter grids.

Each ``--grid NAME=v1,v2,...`` names a component option or parameter as ``--set`` takes
it (``plant.friction``, ``controller.pid.d``), or ``slope`` (the plant's
``ramp_angle_deg``) or ``seed`` (the first episode seed). Every combination of the grids
is one evaluation of the same number of seeded episodes; all the episodes of all the
combinations form one job list, run here, over a local process pool
(:func:`agent.parallel.map_in_processes`) or as Ray tasks
(:func:`agent.parallel.ray_map`). An episode depends on its seed and its settings alone,
so the table is the same for any back-end and any number of workers.

The result folder (``OUT/sweep-<scenario>-<time>``) receives ``sweep.csv`` and
``sweep.json`` (one row per combination) and the plots (:func:`sweep_plots`).
"""

from __future__ import annotations

import argparse
import csv
import io
import itertools
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from cosim.files import write_atomic

from .options import CliError
from .reproduce import DRIFT_TARGET

#: Grid name of the plant's slope (its ``ramp_angle_deg`` option), deg.
SLOPE = "slope"
#: Grid name of the first episode seed of a combination.
SEED = "seed"
#: What ``--ray`` alone stands for: start a local Ray cluster for the run.
LOCAL_RAY = "local"
#: The statistics of a row, after its grid values (the columns of ``sweep.csv``).
STAT_COLUMNS = ("episodes", "successes", "success_rate", "success_low", "success_high",
                "within_drift", "mean_distance", "max_drift", "max_torque")

Grid = tuple[str, list[Any]]


# ---------------------------------------------------------------------- grids
def parse_grid(text: str) -> Grid:
    """``"controller.pid.d=10,20"`` -> ``("controller.pid.d", [10, 20])``.

    Each value is read as a TOML value (``20``, ``1e-3``, ``true``), else taken as a bare
    string; ``slope`` takes finite numbers and ``seed`` whole numbers.

    Raises
    ------
    CliError
        For a grid without ``=``, without values, with an empty value, with a NAME that
        is none of ``COMPONENT.NAME``, ``slope``, ``seed``, or with a value that NAME
        cannot take.
    """
    where = f"--grid {text!r}"
    name, eq, raw = text.partition("=")
    name = name.strip()
    if not eq or not name:
        raise CliError(f"{where}: expected NAME=v1,v2,... (NAME a COMPONENT.NAME as "
                       f"--set takes it, {SLOPE} or {SEED})")
    comp, dot, var = name.partition(".")
    if name not in (SLOPE, SEED) and not (comp and dot and var):
        raise CliError(f"{where}: {name!r} is no COMPONENT.NAME (e.g. controller.pid.d), "
                       f"{SLOPE} or {SEED}")
    parts = [p.strip() for p in raw.split(",")]
    if not raw.strip() or not all(parts):
        raise CliError(f"{where}: expected one or more comma-separated values")
    values = [_value(p) for p in parts]
    if name == SLOPE and not all(_is_number(v) and math.isfinite(v) for v in values):
        raise CliError(f"{where}: the slope takes numbers (deg), got {raw.strip()!r}")
    if name == SEED and not all(isinstance(v, int) and not isinstance(v, bool)
                                for v in values):
        raise CliError(f"{where}: the seed takes whole numbers, got {raw.strip()!r}")
    if len(set(map(repr, values))) != len(values):
        raise CliError(f"{where}: a value is given twice")
    return name, values


def _value(raw: str) -> Any:
    from cosim.scenario import parse_value

    value = parse_value(raw)
    return raw if isinstance(value, list) else value     # one grid value, not a list


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def check_grids(grids: Sequence[Grid], settings: dict[str, Any], plant: str) -> None:
    """Refuse no grid, a NAME given twice, or a NAME that ``--set`` also sets."""
    if not grids:
        raise CliError("expected at least one --grid NAME=v1,v2,...")
    names = [setting_name(name, plant) for name, _ in grids]
    for (name, _), full in zip(grids, names, strict=True):
        if names.count(full) > 1:
            raise CliError(f"--grid {name}: given twice")
        if full in settings:
            raise CliError(f"--grid {name}: --set {full} also sets it; give one of them")


def setting_name(name: str, plant: str = "plant") -> str:
    """The ``--set`` name a grid NAME changes (``slope``: ``<plant>.ramp_angle_deg``)."""
    return f"{plant}.ramp_angle_deg" if name == SLOPE else name


def combinations(grids: Sequence[Grid]) -> list[dict[str, Any]]:
    """Every combination of the grids' values, the last grid varying fastest."""
    names = [name for name, _ in grids]
    return [dict(zip(names, values, strict=True))
            for values in itertools.product(*(values for _, values in grids))]


# ---------------------------------------------------------------------- episodes
# ---------------------------------------------------------------------- rows
def sweep_row(values: dict[str, Any], episodes: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """A table row: the grid values, then the :data:`STAT_COLUMNS` of the episodes.

    ``success_low``/``success_high``: the 95 % Wilson interval of the success rate;
    ``within_drift``: the ends within 0.05 m of the start line; ``max_drift`` (m): the
    largest |drift| of the episodes that reached the end (None when none did);
    ``max_torque`` (N.m): the largest of any episode.
    """
    from agent.evaluation import summarize

    report = summarize(episodes)
    ends = [abs(e["drift"]) for e in report["episode"]
            if e["success"] and e["drift"] is not None]
    low, high = report["success_interval"]
    torques = [e["max_torque"] for e in report["episode"] if e["max_torque"] is not None]
    return {**values, "episodes": report["episodes"], "successes": report["successes"],
            "success_rate": report["success_rate"], "success_low": low, "success_high": high,
            "within_drift": sum(d <= DRIFT_TARGET for d in ends),
            "mean_distance": report["mean_distance"],
            "max_drift": max(ends) if ends else None,
            "max_torque": max(torques) if torques else None}


def run_sweep(policy: str, scenario_path: Path, grids: Sequence[Grid], episodes: int,
              seed: int = 1000, time_limit: float | None = None, start_jitter: float = 0.21,
              settings: dict[str, Any] | None = None, overlays: Sequence[Any] = (),
              workers: int = 1, ray: str | None = None, progress: bool = False
              ) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """Evaluate ``policy`` on every combination of ``grids``; (the sweep, its rows).

    Parameters
    ----------
    policy : str
        A policy file or ``"baseline"``.
    scenario_path : Path
        The task's scenario file.
    grids : sequence of (str, list)
        The grids, as :func:`parse_grid` reads them.
    episodes : int
        Episodes of each combination, seeds ``seed`` onwards (or the combination's seed).
    seed : int
        The first seed, where no grid is ``seed``.
    time_limit, start_jitter : float, optional
        As ``laelaps evaluate`` takes them, s.
    settings : dict, optional
        ``--set`` pairs, for every combination.
    overlays : sequence
        ``--plant`` and ``--controller`` overlays.
    workers : int
        Processes of the local pool, or CPUs of the local Ray cluster.
    ray : str, optional
        None: the local process pool; :data:`LOCAL_RAY`: a local Ray cluster started for
        the run; else the address of a Ray cluster to join.
    progress : bool
        Show the episodes' progress on stderr.

    Returns
    -------
    tuple
        The sweep's description (everything of ``sweep.json`` but its rows) and the rows
        (:func:`sweep_row`), one per combination in :func:`combinations` order.
    """
    from agent.evaluation import (
        BASELINE,
        cached_env,
        check_fits,
        close_cached_envs,
        episode_job,
        policy_label,
    )
    from agent.parallel import import_ray, map_in_processes, ray_map
    from agent.progress import episode_progress

    from .tasks import check_evaluation_options, scenario_env

    check_evaluation_options(episodes, start_jitter, workers)
    if ray is not None:
        import_ray()    # before any work
    settings = dict(settings or {})
    if policy != BASELINE:
        if not Path(policy).is_file():
            raise CliError(f"{policy}: no such policy file")
        policy = str(Path(policy).resolve())    # the workers' folder may differ
    scenario, base = scenario_env(scenario_path, time_limit, start_jitter, settings, overlays)
    plant = base.config.plant
    check_grids(grids, settings, plant)
    combos = combinations(grids)
    factories = []
    for values in combos:
        changed = {setting_name(k, plant): v for k, v in values.items() if k != SEED}
        _, env_fn = scenario_env(scenario_path, time_limit, start_jitter,
                                 {**settings, **changed}, overlays)
        if SLOPE in values and env_fn.config.ramp_angle_deg != float(values[SLOPE]):
            raise CliError(f"--grid {SLOPE}: this task's plant starts on "
                           f"{env_fn.config.ramp_angle_deg} deg whatever its ramp_angle_deg "
                           "(its terrain is flat or several ramps)")
        check_fits(policy, env_fn.config)
        factories.append(env_fn)
    try:
        cached_env(factories[0])   # a bad name or value fails here, before any episode
        jobs = [(env_fn, policy, first + k)
                for env_fn, values in zip(factories, combos, strict=True)
                for first in [int(values.get(SEED, seed))] for k in range(episodes)]
        with episode_progress(len(jobs), f"sweep {scenario.name}", progress) as tick:
            if ray is None:
                records = map_in_processes(episode_job, jobs, workers, on_result=tick)
            else:
                records = ray_map(episode_job, jobs, workers,
                                  None if ray == LOCAL_RAY else ray, on_result=tick)
    finally:
        close_cached_envs()
    rows = [sweep_row(values, records[k * episodes:(k + 1) * episodes])
            for k, values in enumerate(combos)]
    sweep = {"policy": policy_label(policy), "scenario": str(scenario_path.resolve()),
             "grids": {name: values for name, values in grids},
             "settings": settings, "overlays": list(base.overlays),
             "episodes": episodes, "seed": seed, "time_limit": base.config.time_limit,
             "start_jitter": start_jitter, "drift_target": DRIFT_TARGET,
             "backend": "local" if ray is None else f"ray ({ray})", "workers": workers}
    return sweep, rows


# ---------------------------------------------------------------------- output
def columns(rows: Sequence[dict[str, Any]]) -> list[str]:
    """The table's columns: the grid names, then :data:`STAT_COLUMNS`."""
    return list(rows[0]) if rows else list(STAT_COLUMNS)


def table_csv(rows: Sequence[dict[str, Any]]) -> str:
    """``sweep.csv``: a header, then one line per row (an empty cell for None)."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(columns(rows))
    for row in rows:
        writer.writerow(["" if v is None else v for v in row.values()])
    return buf.getvalue()


def table_text(rows: Sequence[dict[str, Any]]) -> str:
    """The table as aligned text columns (what the command prints)."""
    def cell(value: Any) -> str:
        if value is None:
            return "-"
        if isinstance(value, float):
            return f"{value:.3g}" if abs(value) < 1e4 else f"{value:.4g}"
        return str(value)

    head = columns(rows)
    body = [[cell(v) for v in row.values()] for row in rows]
    widths = [max(len(h), *(len(r[k]) for r in body)) for k, h in enumerate(head)]
    lines = ["  ".join(h.rjust(w) for h, w in zip(head, widths, strict=True))]
    lines += ["  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)) for r in body]
    return "\n".join(lines)


def _pooled(rows: Sequence[dict[str, Any]], keys: dict[str, Any]) -> tuple[float, float, float]:
    """Success rate and 95 % Wilson interval of the rows matching ``keys``, pooled."""
    from scipy.stats import binomtest

    match = [r for r in rows if all(r[k] == v for k, v in keys.items())]
    n = sum(r["episodes"] for r in match)
    wins = sum(r["successes"] for r in match)
    ci = binomtest(wins, n).proportion_ci(0.95, method="wilson")
    return wins / n, float(ci.low), float(ci.high)


def _positions(values: Sequence[Any]) -> tuple[list[float], bool]:
    """Where the values go on an axis: themselves when all numbers, else 0, 1, ..."""
    numeric = all(_is_number(v) for v in values)
    return ([float(v) for v in values] if numeric else list(range(len(values)))), numeric


def sweep_plots(grids: Sequence[Grid], rows: Sequence[dict[str, Any]], folder: Path
                ) -> list[Path]:
    """The sweep's plots in ``folder``; their paths.

    One ``sweep-<NAME>.png`` per grid: the success rate with its 95 % interval against
    the grid's values (the episodes of the other grids' combinations pooled), and one
    ``sweep-<NAME>-<NAME>.png`` heat map of the success rate per pair of grids (pooled
    over the others likewise).
    """
    from .figures import _figure, _save

    written = []
    for name, values in grids:
        fig, axes = _figure(size=(6.0, 4.0))
        ax = axes[0][0]
        xs, numeric = _positions(values)
        stats = [_pooled(rows, {name: v}) for v in values]
        rate = [s[0] for s in stats]
        ax.errorbar(xs, rate, yerr=[[s[0] - s[1] for s in stats], [s[2] - s[0] for s in stats]],
                    marker="o", capsize=4)
        if not numeric:
            ax.set_xticks(xs, [str(v) for v in values])
        ax.set_xlabel(name)
        ax.set_ylabel("success rate (95 % interval)")
        ax.set_ylim(-0.05, 1.05)
        if len(grids) > 1:
            ax.set_title("the other grids' combinations pooled", fontsize=9)
        ax.grid(True, alpha=0.3)
        written.append(_save(fig, folder / f"sweep-{_file_part(name)}.png"))
    for (a, va), (b, vb) in itertools.combinations(grids, 2):
        fig, axes = _figure(size=(6.0, 4.5))
        ax = axes[0][0]
        grid = [[_pooled(rows, {a: x, b: y})[0] for x in va] for y in vb]
        image = ax.imshow(grid, origin="lower", vmin=0.0, vmax=1.0, cmap="viridis",
                          aspect="auto")
        ax.set_xticks(range(len(va)), [str(v) for v in va])
        ax.set_yticks(range(len(vb)), [str(v) for v in vb])
        for j, line in enumerate(grid):
            for i, value in enumerate(line):
                ax.text(i, j, f"{value:.0%}", ha="center", va="center",
                        color="white" if value < 0.6 else "black")
        ax.set_xlabel(a)
        ax.set_ylabel(b)
        fig.colorbar(image, ax=ax, label="success rate")
        written.append(_save(fig, folder / f"sweep-{_file_part(a)}-{_file_part(b)}.png"))
    return written


def _file_part(name: str) -> str:
    return "".join(c if c.isalnum() or c in "._" else "_" for c in name)


def write_sweep(folder: Path, sweep: dict[str, Any], rows: Sequence[dict[str, Any]],
                grids: Sequence[Grid]) -> list[Path]:
    """Write ``sweep.csv``, ``sweep.json`` and the plots into ``folder``; their paths."""
    write_atomic(folder / "sweep.csv", table_csv(rows))
    write_atomic(folder / "sweep.json",
                 json.dumps({**sweep, "rows": list(rows)}, indent=2) + "\n")
    return [folder / "sweep.csv", folder / "sweep.json", *sweep_plots(grids, rows, folder)]


def sweep_command(args: argparse.Namespace) -> int:
    """``laelaps sweep``: run the sweep, write its folder, print the table and the folder."""
    from .options import overlays_of, settings_of
    from .results import make_run_folder
    from .tasks import task_scenario

    grids = [parse_grid(text) for text in args.grid]
    scenario = Path(args.scenario) if args.scenario else task_scenario(args.policy)
    sweep, rows = run_sweep(args.policy, scenario, grids, args.episodes, args.seed,
                            args.time_limit, args.start_jitter, settings_of(args),
                            overlays_of(args), args.workers, args.ray,
                            progress=not args.no_progress)
    folder = make_run_folder(Path(args.out), f"sweep-{scenario.stem}")
    write_sweep(folder, sweep, rows, grids)
    print(table_text(rows))
    print(folder.resolve())
    return 0
