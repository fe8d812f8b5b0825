"""``laelaps robustness``: a policy over the standard robustness sweep, as heat maps.

Three two-dimensional sweeps (:func:`laelaps.sweep.run_sweep`, so one episode path and
either back-end: the local process pool or Ray), each with the third quantity at the
task's own value:

* slope (deg, the plant's ``ramp_angle_deg``) x payload (kg, ``plant.payload_mass`` at
  the trunk's centre of mass),
* slope x ground friction (``plant.friction``),
* payload x friction,

over :data:`STANDARD` (or :data:`COARSE`, for the slow Exudyn plant), each cell the same
seeded episodes. The folder (``OUT/robustness-<policy>-<time>``) receives
``robustness.json`` (every sweep's rows, the settings, the wall time),
``robustness.md`` (the tables) and two heat maps per pair: the success rate
(``robustness-A-B-success.png``) and the largest lateral drift of the episodes that
reached the end (``robustness-A-B-drift.png``, m).
"""

from __future__ import annotations

import argparse
import json
import math
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from cosim.files import write_atomic

from .options import CliError

PAYLOAD = "plant.payload_mass"
FRICTION = "plant.friction"
SLOPE = "slope"
#: The standard grids: slope (deg), payload (kg), friction (-).
STANDARD: dict[str, list[float]] = {
    SLOPE: [-15.0, -10.0, -5.0, 0.0, 5.0, 10.0, 15.0, 20.0],
    PAYLOAD: [0.0, 1.0, 2.5, 5.0],
    FRICTION: [0.4, 0.6, 0.8, 1.0, 1.2],
}
#: The coarse grids (``--coarse``), for the Exudyn plant.
COARSE: dict[str, list[float]] = {
    SLOPE: [-10.0, 0.0, 10.0, 20.0],
    PAYLOAD: [0.0, 5.0],
    FRICTION: [0.4, 0.8, 1.2],
}
#: The pairs swept, each a heat map.
PAIRS: tuple[tuple[str, str], ...] = ((SLOPE, PAYLOAD), (SLOPE, FRICTION), (PAYLOAD, FRICTION))
LABELS = {SLOPE: "slope, deg", PAYLOAD: "payload, kg", FRICTION: "ground friction"}


def run_robustness(policy: str, scenario: Path, grids: dict[str, list[float]], episodes: int,
                   seed: int = 1000, overlays: Sequence[Any] = (), workers: int = 1,
                   ray: str | None = None, progress: bool = False,
                   settings: dict[str, Any] | None = None, time_limit: float | None = None,
                   start_jitter: float = 0.21) -> dict[str, Any]:
    """Run the three sweeps of :data:`PAIRS` over ``grids``; the whole result.

    ``settings``, ``time_limit``, ``start_jitter``, ``overlays``, ``workers`` and ``ray``
    are as :func:`laelaps.sweep.run_sweep` takes them.

    Returns
    -------
    dict
        ``policy``, ``scenario``, ``grids``, ``episodes``, ``seed``, ``overlays``,
        ``backend``, ``workers``, ``wall_s`` (s, all three sweeps) and ``sweeps``: per
        pair ``{"pair": [A, B], "rows": [...], "wall_s": s}`` with the rows of
        :func:`laelaps.sweep.sweep_row`.
    """
    from .sweep import run_sweep

    began = time.perf_counter()
    sweeps, description = [], {}
    for a, b in PAIRS:
        start = time.perf_counter()
        description, rows = run_sweep(policy, scenario, [(a, grids[a]), (b, grids[b])],
                                      episodes, seed, time_limit, start_jitter, settings,
                                      overlays, workers, ray, progress)
        sweeps.append({"pair": [a, b], "rows": rows, "wall_s": time.perf_counter() - start})
    return {"policy": description["policy"], "scenario": str(scenario.resolve()),
            "grids": grids, "episodes": episodes, "seed": seed,
            "overlays": description["overlays"], "settings": description["settings"],
            "backend": description["backend"],
            "workers": workers, "wall_s": time.perf_counter() - began, "sweeps": sweeps}


def _cell(rows: Sequence[dict[str, Any]], a: str, x: float, b: str, y: float
          ) -> dict[str, Any]:
    for row in rows:
        if row[a] == x and row[b] == y:
            return row
    raise KeyError((a, x, b, y))   # pragma: no cover - every combination has a row


def heat_maps(result: dict[str, Any], folder: Path) -> list[Path]:
    """Two heat maps per swept pair (success rate; largest drift of the ends, m)."""
    from .figures import _figure, _save

    written = []
    for sweep in result["sweeps"]:
        a, b = sweep["pair"]
        xs, ys = result["grids"][a], result["grids"][b]
        cells = [[_cell(sweep["rows"], a, x, b, y) for x in xs] for y in ys]
        for kind in ("success", "drift"):
            fig, axes = _figure(size=(6.0, 4.5))
            ax = axes[0][0]
            if kind == "success":
                grid = [[c["success_rate"] for c in line] for line in cells]
                image = ax.imshow(grid, origin="lower", vmin=0.0, vmax=1.0, cmap="viridis",
                                  aspect="auto")
                text = [[f"{c['successes']}/{c['episodes']}" for c in line] for line in cells]
                label = "success rate"
            else:
                grid = [[math.nan if c["max_drift"] is None else c["max_drift"] for c in line]
                        for line in cells]
                image = ax.imshow(grid, origin="lower", vmin=0.0, vmax=0.2, cmap="magma_r",
                                  aspect="auto")
                text = [["-" if c["max_drift"] is None else f"{c['max_drift']:.3f}"
                         for c in line] for line in cells]
                label = "largest drift of the ends, m"
            for j, line in enumerate(text):
                for i, value in enumerate(line):
                    light = grid[j][i] >= 0.6 if kind == "success" else grid[j][i] < 0.1
                    ax.text(i, j, value, ha="center", va="center", fontsize=8,
                            color="grey" if value == "-" else "black" if light else "white")
            ax.set_xticks(range(len(xs)), [f"{v:g}" for v in xs])
            ax.set_yticks(range(len(ys)), [f"{v:g}" for v in ys])
            ax.set_xlabel(LABELS[a])
            ax.set_ylabel(LABELS[b])
            ax.set_title(f"{Path(result['policy']).stem}: {label}", fontsize=10)
            fig.colorbar(image, ax=ax, label=label)
            name = f"robustness-{_short(a)}-{_short(b)}-{kind}.png"
            written.append(_save(fig, folder / name))
    return written


def _short(name: str) -> str:
    return name.rsplit(".", 1)[-1]


def markdown(result: dict[str, Any]) -> str:
    """The tables of ``robustness.md``: per pair, the ends and the largest drift per cell."""
    lines = [f"# Robustness of {Path(result['policy']).name}", "",
             f"Task {Path(result['scenario']).stem}, {result['episodes']} episodes per cell "
             f"(seeds {result['seed']}-{result['seed'] + result['episodes'] - 1}), "
             f"overlays {result['overlays'] or 'none'}, {result['backend']} with "
             f"{result['workers']} workers, {result['wall_s']:.0f} s.", ""]
    for sweep in result["sweeps"]:
        a, b = sweep["pair"]
        xs, ys = result["grids"][a], result["grids"][b]
        lines += [f"## {LABELS[a]} x {LABELS[b]} (ends; largest drift of the ends, m)", "",
                  "| " + LABELS[b] + " \\ " + LABELS[a] + " | "
                  + " | ".join(f"{x:g}" for x in xs) + " |",
                  "|---|" + "---|" * len(xs)]
        for y in ys:
            cells = []
            for x in xs:
                c = _cell(sweep["rows"], a, x, b, y)
                drift = "-" if c["max_drift"] is None else f"{c['max_drift']:.3f}"
                cells.append(f"{c['successes']}/{c['episodes']}; {drift}")
            lines.append(f"| {y:g} | " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)


def robustness_command(args: argparse.Namespace) -> int:
    """Run the standard sweep, write the folder, print the tables and the folder last."""
    from .options import overlays_of, settings_of
    from .results import make_run_folder
    from .tasks import task_scenario

    if args.episodes < 1:
        raise CliError(f"--episodes must be >= 1, got {args.episodes}")
    scenario = Path(args.scenario) if args.scenario else task_scenario(args.policy)
    grids = COARSE if args.coarse else STANDARD
    result = run_robustness(args.policy, scenario, grids, args.episodes, args.seed,
                            overlays_of(args), args.workers, args.ray,
                            not args.no_progress, settings_of(args), args.time_limit,
                            args.start_jitter)
    name = "baseline" if args.policy == "baseline" else Path(args.policy).stem
    folder = make_run_folder(Path(args.out), f"robustness-{name}")
    write_atomic(folder / "robustness.json", json.dumps(result, indent=2) + "\n")
    text = markdown(result)
    write_atomic(folder / "robustness.md", text + "\n")
    heat_maps(result, folder)
    print(text)
    print(folder.resolve())
    return 0
