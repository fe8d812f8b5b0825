"""``laelaps results``: every number and figure of docs/results.md, regenerated.

Runs a fixed plan of evaluations (:data:`PLAN`): each shipped policy on its tasks, on the
reduced Exudyn plant, the full mechanism and the minimal-coordinate plant, and the
fixed-centre baseline beside it, all on the held-out seeds :data:`REPORT_SEEDS` (never
used to choose a policy: selection used seeds below 1000). Each entry's evaluation
folder goes under ``OUT/<label>/``; an entry whose folder already holds an
``evaluation.json`` is not run again, so an interrupted run continues where it stopped.
Then it writes ``OUT/tables.md`` (one table per task), ``OUT/results.json`` and the
figures (``OUT/figures/``); with ``--cards`` it also writes the figures into the
policies' cards and policy files.
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import laelaps_data
from cosim.files import write_atomic

from .options import CliError, preset_overlay

#: First seed and count of the reported episodes (held out from every selection).
REPORT_SEEDS = (1000, 20)
#: A landing within this lateral distance of the start line meets the drift target, m.
DRIFT_TARGET = 0.05


@dataclass(frozen=True)
class Entry:
    """One evaluation of the plan.

    Parameters
    ----------
    policy : str
        A shipped policy's name, or ``"baseline"`` (fixed ellipse centres).
    task : str
        A scenario's stem in ``scenarios/``.
    plant : str
        A plant preset (``--plant``): ``exudyn``, ``exudyn-full`` or ``minimal``.
    episodes : int
        Episodes, from the first reported seed.
    """

    policy: str
    task: str
    plant: str
    episodes: int = REPORT_SEEDS[1]

    @property
    def label(self) -> str:
        return f"{self.task}-{self.policy}-{self.plant}"


def _plan() -> tuple[Entry, ...]:
    own = {"ramp_up_10": "ramp_up_10", "ramp_up_15": "ramp_up_10",
           "ramp_down_10": "ramp_down_10", "ramp_down_15": "ramp_down_10"}
    entries = []
    for task, policy in own.items():
        entries.append(Entry(policy, task, "exudyn"))
        entries.append(Entry(policy, task, "minimal"))
        entries.append(Entry("baseline", task, "minimal"))
    for task in ("ramp_up_10", "ramp_down_10"):
        entries.append(Entry(own[task], task, "exudyn-full", 10))
        entries.append(Entry("baseline", task, "exudyn", 5))
    return tuple(entries)


#: Every evaluation ``laelaps results`` runs.
PLAN: tuple[Entry, ...] = _plan()


def run_plan(out: Path, workers: int, only: str | None = None) -> dict[str, dict[str, Any]]:
    """Run (or reuse) every entry of the plan; return each entry's figures by label."""
    from .evaluating import run_evaluation

    figures = {}
    entries = [e for e in PLAN if only is None or only in e.label]
    if not entries:
        raise CliError(f"--only {only!r}: no entry of the plan matches; labels are "
                       f"{', '.join(e.label for e in PLAN)}")
    for k, entry in enumerate(entries, 1):
        folder = _done(out / entry.label)
        if folder is None:
            began = time.perf_counter()
            policy = ("baseline" if entry.policy == "baseline"
                      else str(laelaps_data.policy_path(entry.policy)))
            folder, _ = run_evaluation(policy, laelaps_data.scenario_path(entry.task),
                                       entry.episodes, REPORT_SEEDS[0],
                                       out=out / entry.label, workers=workers,
                                       overlays=(preset_overlay("plant", entry.plant),))
            print(f"[{k}/{len(entries)}] {entry.label}: "
                  f"{time.perf_counter() - began:.0f} s", flush=True)
        report = json.loads((folder / "evaluation.json").read_text())
        figures[entry.label] = entry_figures(entry, report, folder)
    return figures


def _done(parent: Path) -> Path | None:
    found = sorted(parent.glob("*/evaluation.json")) if parent.is_dir() else []
    return found[-1].parent if found else None


def entry_figures(entry: Entry, report: dict[str, Any], folder: Path) -> dict[str, Any]:
    """The figures a table row and a card quote, from an evaluation report."""
    from scipy.stats import binomtest

    episodes = report["episode"]
    n = len(episodes)
    wins = [e for e in episodes if e["success"]]
    within = [e for e in wins if abs(e["drift"]) <= DRIFT_TARGET]

    def interval(k: int) -> list[float]:
        ci = binomtest(k, n).proportion_ci(0.95, method="wilson")
        return [round(float(ci.low), 3), round(float(ci.high), 3)]

    failures: dict[str, int] = {}
    for e in episodes:
        if not e["success"]:
            reason = str(e.get("reason") or "time limit")   # roll, yaw, plant failure, ...
            failures[reason] = failures.get(reason, 0) + 1
    return {
        "task": entry.task, "policy": entry.policy, "plant": entry.plant,
        "seeds": [REPORT_SEEDS[0], REPORT_SEEDS[0] + n - 1], "episodes": n,
        "successes": len(wins), "success_interval": interval(len(wins)),
        "within_drift": len(within), "within_drift_interval": interval(len(within)),
        "max_drift": round(max((abs(e["drift"]) for e in wins), default=float("nan")), 3),
        "mean_time": round(sum(e["sim_time"] for e in wins) / len(wins), 2) if wins else None,
        "max_torque": round(max(e["max_torque"] for e in episodes), 1),
        "failures": failures, "folder": str(folder),
    }


def tables(figures: dict[str, dict[str, Any]]) -> str:
    """Markdown: one table per task, its policies and the baseline on each plant."""
    lines = []
    for task in dict.fromkeys(f["task"] for f in figures.values()):
        lines += [f"### {task}", "",
                  "| policy | plant | seeds | at the end (95 % interval) | "
                  "end within 0.05 m | largest drift | mean time to the end | "
                  "largest torque | failures |",
                  "|---|---|---|---|---|---|---|---|---|"]
        for f in (f for f in figures.values() if f["task"] == task):
            lo, hi = f["success_interval"]
            time_ = "-" if f["mean_time"] is None else f"{f['mean_time']:.1f} s"
            drift = "-" if not f["successes"] else f"{f['max_drift']:.3f} m"
            fails = ", ".join(f"{v} {k}" for k, v in f["failures"].items()) or "-"
            lines.append(
                f"| {f['policy']} | {f['plant']} | {f['seeds'][0]}-{f['seeds'][1]} | "
                f"{f['successes']}/{f['episodes']} ({lo:.2f}-{hi:.2f}) | "
                f"{f['within_drift']}/{f['episodes']} | {drift} | {time_} | "
                f"{f['max_torque']:.1f} N.m | {fails} |")
        lines.append("")
    return "\n".join(lines)


def cards_folder() -> Path:
    """The checkout's ``policies/``, which ``--cards`` writes into.

    Raises
    ------
    CliError
        The shipped files are an installed package's (a wheel), not a checkout's sources.
    """
    if laelaps_data.checkout_root() is None:
        raise CliError(f"--cards writes the policies' cards in a source checkout, and "
                       f"{laelaps_data.policies_dir()} is an installed package's: run it "
                       "from a checkout (pip install -e .)")
    return laelaps_data.policies_dir()


def update_cards(figures: dict[str, dict[str, Any]]) -> list[Path]:
    """Write each policy's measured figures into its card and its policy file, in the
    checkout's ``policies/`` (:func:`cards_folder`)."""
    from dataclasses import replace

    from agent.cards import embed_card, read_card, write_card

    folder = cards_folder()
    written = []
    for name in sorted({f["policy"] for f in figures.values()} - {"baseline"}):
        path = folder / f"{name}.toml"
        card = read_card(path)
        evaluation = tuple(
            {k: v for k, v in f.items() if k not in ("policy", "folder")}
            | {"command": f"laelaps evaluate policies/{name}.pt scenarios/{f['task']}.toml "
                          f"--plant {f['plant']} --episodes {f['episodes']} "
                          f"--seed {f['seeds'][0]}"}
            for f in figures.values() if f["policy"] == name)
        card = replace(card, evaluation=evaluation)
        written.append(write_card(card, path))
        written.append(embed_card(folder / f"{name}.pt", card))
    return written


def results_command(args: argparse.Namespace) -> int:
    """Run the plan; write tables.md, results.json and figures; print the folder last."""
    out = Path(args.out)
    if args.workers < 1:
        raise CliError(f"--workers {args.workers}: expected a whole number >= 1")
    if args.cards:
        cards_folder()      # refused before the evaluations, not after them
    began = time.perf_counter()
    figures = run_plan(out, args.workers, args.only)
    write_atomic(out / "results.json", json.dumps(figures, indent=2) + "\n")
    write_atomic(out / "tables.md", tables(figures) + "\n")
    _draw(figures, out / "figures")
    if args.cards:
        for path in update_cards(figures):
            print(path)
    print(tables(figures))
    print(f"{len(figures)} evaluations in {time.perf_counter() - began:.0f} s")
    print(out.resolve())
    return 0


def _draw(figures: dict[str, dict[str, Any]], out: Path) -> None:
    from .figures import episode_figures

    out.mkdir(parents=True, exist_ok=True)
    for task in dict.fromkeys(f["task"] for f in figures.values()):
        runs = {f"{f['policy']} ({f['plant']})": Path(f["folder"]) for f in figures.values()
                if f["task"] == task and f["plant"] in ("exudyn", "minimal")
                and (f["plant"] == "exudyn" or f["policy"] == "baseline")}
        if runs:
            (out / task).mkdir(exist_ok=True)
            episode_figures(runs, out / task)
