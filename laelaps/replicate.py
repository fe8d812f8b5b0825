"""``laelaps replicate``: a task's training recipe from scratch on several training seeds,
each run's chosen policy on held-out episodes, and the spread, as RL results are reported.

For each scenario and each training seed it runs ``laelaps train SCENARIO --seed K``
(the file's ``[train]`` recipe, in its own process, ``--workers`` at a time) into
``OUT/<scenario>/seed-K/``; then it evaluates each run's ``policy.pt`` (the recipe's
choice, made on its own selection seeds) on ``--episodes`` held-out seeds from
``--seed`` (1000: disjoint from the selection's 100-109 and from training's own
evaluation seeds) on each plant of ``--plants`` (the file's own plant is ``task``), into
``OUT/<scenario>/seed-K/heldout-<plant>/evaluation.json``. Finished parts are kept: run
it again after a kill and it resumes the unfinished training runs (``--resume``) and
evaluations.

It writes ``OUT/replicate.json`` and ``OUT/replicate.md``: per run the ends (and those
within the drift limit) out of the episodes on each plant, the largest drift, the agent
steps and training wall time to an evaluation reward of ``--threshold`` (3.0, the
paper's), and the recipe's wall time; per task the interquartile mean of the runs'
success rates with a 95 % bootstrap interval over runs, and over all tasks the same with
the stratified bootstrap (:mod:`laelaps.aggregate`); and ``OUT/curves.png``, the runs'
evaluation reward against agent steps, mean and interval per task.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

from cosim.files import write_atomic

from .options import CliError, preset_overlay
from .recipe import POLICY_NAME, REFINE_DIR, START_STEP

TASK_PLANT = "task"
"""The name in ``--plants`` of the scenario file's own plant."""
PAPER_STEPS = {"ramp_up_10": 2500, "ramp_down_10": 4000}
"""Agent steps to an evaluation reward of about 3.0 in the paper (one training run each)."""
TIMES_NAME = "replicate-times.json"
"""Per run folder: the wall time of each ``laelaps train`` process that worked on it."""


def _train_one(scenario: Path, seed: int, run: Path, extra: list[str]) -> dict[str, Any]:
    """Run (or resume) the recipe of ``scenario`` with ``seed`` into ``run``."""
    from agent.checkpoint import CHECKPOINT_NAME, SB3_CHECKPOINT_NAME

    if (run / POLICY_NAME).is_file():
        return {"run": str(run), "status": "done before"}
    run.mkdir(parents=True, exist_ok=True)
    command = [sys.executable, "-m", "laelaps", "train", str(scenario), "--seed", str(seed),
               "--out", str(run), "--serial", *extra]
    if (run / CHECKPOINT_NAME).is_file() or (run / SB3_CHECKPOINT_NAME).is_file():
        command.append("--resume")
    began = time.perf_counter()
    with open(run / "train.log", "a", encoding="utf-8") as log:
        code = subprocess.call(command, stdout=log, stderr=subprocess.STDOUT,
                               env={**os.environ, "PYTHONUNBUFFERED": "1"})
    wall = time.perf_counter() - began
    times = _read_json(run / TIMES_NAME) or []
    write_atomic(run / TIMES_NAME, json.dumps([*times, wall], indent=2) + "\n")
    if code != 0:
        return {"run": str(run), "status": f"failed (exit {code}; see {run / 'train.log'})"}
    return {"run": str(run), "status": f"trained in {wall:.0f} s"}


def _read_json(path: Path) -> Any:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _evaluate(runs: list[tuple[Path, Path]], plant: str, seeds: list[int], workers: int,
              time_limit: float | None) -> None:
    """Evaluate the chosen policy of each ``(scenario, run)`` on ``plant`` and ``seeds``,
    where that evaluation is not there yet (same seeds, same policy file: a choice made
    again may have changed it)."""
    from agent.evaluation import evaluate_policies

    from .tasks import scenario_env

    overlays = () if plant == TASK_PLANT else (preset_overlay("plant", plant),)
    by_scenario: dict[Path, list[Path]] = {}
    for scenario, run in runs:
        if not (run / POLICY_NAME).is_file():
            continue
        report = _read_json(run / f"heldout-{plant}" / "evaluation.json") or {}
        if not (report.get("seeds") == seeds
                and report.get("policy_sha256") == _digest(run / POLICY_NAME)):
            by_scenario.setdefault(scenario, []).append(run)
    for scenario, todo in by_scenario.items():
        _, env_fn = scenario_env(scenario, time_limit, None, {}, overlays)
        print(f"evaluating {len(todo)} policies of {scenario.stem} on {plant}, "
              f"seeds {seeds[0]}-{seeds[-1]}", flush=True)
        reports = evaluate_policies(env_fn, [str(r / POLICY_NAME) for r in todo], seeds,
                                    None, None, workers)
        for run, report in zip(todo, reports, strict=True):
            report.update(seeds=seeds, plant=plant, scenario=str(scenario.resolve()),
                          policy=str((run / POLICY_NAME).resolve()),
                          policy_sha256=_digest(run / POLICY_NAME))
            folder = run / f"heldout-{plant}"
            folder.mkdir(exist_ok=True)
            write_atomic(folder / "evaluation.json", json.dumps(report, indent=2) + "\n")


def run_row(run: Path, plants: list[str], drift_limit: float, threshold: float
            ) -> dict[str, Any]:
    """The figures of one training run (its seed folder)."""
    from .aggregate import crossing, read_evaluation_curve

    row: dict[str, Any] = {"run": run.name}
    for plant in plants:
        report = _read_json(run / f"heldout-{plant}" / "evaluation.json")
        if report is None:
            row[plant] = None
            continue
        ends = [e for e in report["episode"] if e["success"]]
        drifts = [abs(e["drift"]) for e in ends if e.get("drift") is not None]
        row[plant] = {"episodes": report["episodes"], "successes": len(ends),
                      "within_drift": sum(d <= drift_limit for d in drifts),
                      "max_drift": max(drifts) if drifts else None,
                      "success_rate": len(ends) / report["episodes"]}
    curve_file = run / "progress.csv"
    if curve_file.is_file():
        curve = read_evaluation_curve(curve_file)
        step, wall = crossing(curve["step"], curve["eval_reward"], threshold, curve["wall_s"])
        row.update(steps_to_threshold=step, wall_to_threshold=wall,
                   train_wall=float(curve["wall_s"][-1]) if len(curve["wall_s"]) else None)
    times = _read_json(run / TIMES_NAME)
    row["recipe_wall"] = float(sum(times)) if times else None
    # the choice that made policy.pt: a refinement stage's, else the first stage's
    first, refined = _read_json(run / "selection.json"), _read_json(
        run / REFINE_DIR / "selection.json")
    selection = refined or first
    row["chosen_step"] = selection["ranking"][0]["step"] if selection else None
    row["chosen"] = None if selection is None else str(row["chosen_step"])
    if refined and first:
        start = first["ranking"][0]["step"]
        row["chosen"] = (f"{start}, kept" if row["chosen_step"] == START_STEP
                         else f"{start} + {row['chosen_step']}")
    if selection:
        first = selection["ranking"][0]
        row["selection"] = {"seeds": selection.get("seeds"),
                            "rank_by": selection.get("rank_by", "on-target"),
                            **{k: first[k] for k in ("on_target", "successes", "episodes",
                                                     "mean_distance")}}
    return row


def best_run(rows: list[dict[str, Any]]) -> str | None:
    """The run whose chosen policy ranks first on the selection seeds (never the
    held-out ones): the recipe's ranking (:func:`laelaps.selection.rank_key`) across runs;
    the lower seed on a tie. None when no run has a choice."""
    from .selection import rank_key

    chosen = [r for r in rows if r.get("selection")]
    if not chosen:
        return None
    return max(chosen, key=lambda r: rank_key(r["selection"], r["selection"]["rank_by"])
               )["run"]


def summarize_replicates(out: Path, scenarios: list[Path], plants: list[str], runs: int,
                         drift_limit: float, threshold: float, target: int) -> dict[str, Any]:
    """Rows, per-task and overall figures, and the curves figure of ``out``."""
    from statistics import median

    from .aggregate import iqm_interval, plot_curves, read_evaluation_curve

    tasks: dict[str, Any] = {}
    curves: dict[str, list[Any]] = {}
    for scenario in scenarios:
        folders = sorted((out / scenario.stem).glob("seed-*"),
                         key=lambda p: int(p.name.split("-")[1]))
        rows = [run_row(f, plants, drift_limit, threshold) for f in folders]
        figures: dict[str, Any] = {"rows": rows}
        for plant in plants:
            rates = [r[plant]["success_rate"] for r in rows if r.get(plant)]
            if rates:
                figures[plant] = {**iqm_interval({scenario.stem: rates}),
                                  "runs_at_target": sum(r[plant]["successes"] >= target
                                                        for r in rows if r.get(plant))}
        steps = [r["steps_to_threshold"] for r in rows if r.get("steps_to_threshold")]
        walls = [r["wall_to_threshold"] for r in rows if r.get("wall_to_threshold")]
        figures["reached_threshold"] = len(steps)
        figures["median_steps_to_threshold"] = median(steps) if steps else None
        figures["median_wall_to_threshold"] = median(walls) if walls else None
        figures["best_on_selection"] = best_run(rows)
        tasks[scenario.stem] = figures
        curves[scenario.stem] = [read_evaluation_curve(f / "progress.csv") for f in folders
                                 if (f / "progress.csv").is_file()]
    overall = {}
    for plant in plants:
        by_task = {t: [r[plant]["success_rate"] for r in f["rows"] if r.get(plant)]
                   for t, f in tasks.items()}
        by_task = {t: v for t, v in by_task.items() if v}
        if by_task:
            overall[plant] = iqm_interval(by_task)
    drawn = {name: c for name, c in curves.items() if c}
    if drawn:
        plot_curves(drawn, out / "curves.png", threshold,
                    {n: PAPER_STEPS[n] for n in drawn if n in PAPER_STEPS},
                    f"evaluation reward of the recipe, {runs} training seeds per task")
    return {"plants": plants, "drift_limit": drift_limit, "threshold": threshold,
            "target_successes": target, "tasks": tasks, "overall": overall}


def markdown(summary: dict[str, Any]) -> str:
    """The tables of ``replicate.md``."""
    plants, lines = summary["plants"], []
    for task, figures in summary["tasks"].items():
        lines += [f"### {task}", ""]
        head = " | ".join(f"{p}: ends / within {summary['drift_limit']} m, max drift"
                          for p in plants)
        lines += [f"| run | chosen step | {head} | steps to {summary['threshold']} | "
                  f"min to {summary['threshold']} | recipe min |",
                  "|---" * (len(plants) + 5) + "|"]
        for r in figures["rows"]:
            cells = []
            for p in plants:
                f = r.get(p)
                cells.append("-" if f is None else
                             f"{f['successes']}/{f['episodes']} / {f['within_drift']}, "
                             + ("-" if f["max_drift"] is None else f"{f['max_drift']:.3f}"))
            steps = r.get("steps_to_threshold")
            wall = r.get("wall_to_threshold")
            recipe = r.get("recipe_wall")
            lines.append(f"| {r['run']} | {r.get('chosen') or r.get('chosen_step') or '-'} | "
                         f"{' | '.join(cells)} | "
                         f"{'never' if steps is None else int(steps)} | "
                         f"{'-' if wall is None else f'{wall / 60:.1f}'} | "
                         f"{'-' if recipe is None else f'{recipe / 60:.0f}'} |")
        lines.append("")
        for p in plants:
            if p in figures:
                f = figures[p]
                lines.append(f"- {p}: IQM of the success rates {f['iqm']:.2f} (95 % bootstrap "
                             f"interval over runs {f['low']:.2f}-{f['high']:.2f}); "
                             f"{f['runs_at_target']} of {len(figures['rows'])} runs at "
                             f">= {summary['target_successes']} ends")
        med = figures["median_wall_to_threshold"]
        lines.append(f"- evaluation reward {summary['threshold']} reached by "
                     f"{figures['reached_threshold']} of {len(figures['rows'])} runs; median "
                     f"{figures['median_steps_to_threshold'] or '-'} agent steps, "
                     + ("-" if med is None else f"{med / 60:.1f} min") + " of training")
        best = next((r for r in figures["rows"] if r["run"] == figures.get("best_on_selection")),
                    None)
        if best is not None:
            sel = best["selection"]
            seeds = sel.get("seeds") or []
            where = f"seeds {seeds[0]}-{seeds[-1]}" if seeds else "the selection seeds"
            lines.append(f"- best on the selection {where}: {best['run']} ("
                         f"{sel['on_target']} of {sel['episodes']} ends within "
                         f"{summary['drift_limit']} m, {sel['successes']} ends), the one "
                         f"to ship")
        lines.append("")
    for p, f in summary["overall"].items():
        runs = ", ".join(f"{n} {t}" for t, n in f["runs"].items())
        lines.append(f"All tasks, {p}: IQM {f['iqm']:.2f}, stratified bootstrap 95 % interval "
                     f"{f['low']:.2f}-{f['high']:.2f} ({runs} runs)")
    return "\n".join(lines) + "\n"


def replicate_command(args: argparse.Namespace) -> int:
    """Train, evaluate, summarise; print the tables and the output folder last."""
    scenarios = [Path(s) for s in args.scenarios]
    for s in scenarios:
        if not s.is_file():
            raise CliError(f"no scenario file {s}")
    if args.runs < 1 or args.workers < 1 or args.episodes < 1:
        raise CliError("--runs, --workers and --episodes must be >= 1")
    plants = [p.strip() for p in args.plants.split(",") if p.strip()]
    for p in plants:
        if p != TASK_PLANT:
            preset_overlay("plant", p)           # an unknown preset: one line, before training
    out = Path(args.out)
    seeds = list(range(args.first_seed, args.first_seed + args.runs))
    extra = [*(["--learner", args.learner] if args.learner else []),
             *(["--steps", str(args.steps)] if args.steps else []),
             *(["--time-limit", str(args.time_limit)] if args.time_limit else []),
             *(["--select-episodes", str(args.select_episodes)]
               if args.select_episodes is not None else []),
             *(["--refine-steps", str(args.refine_steps)] if args.refine_steps else []),
             *(["--no-refine"] if args.no_refine else [])]
    # seed by seed, so that every task has its first runs when the study is cut short
    jobs = [(s, k, out / s.stem / f"seed-{k}") for k in seeds for s in scenarios]
    with ThreadPoolExecutor(args.workers) as pool:
        for done in pool.map(lambda job: _train_one(*job, extra), jobs):
            print(f"{done['run']}: {done['status']}", flush=True)
    held_out = list(range(args.seed, args.seed + args.episodes))
    for plant in plants:
        _evaluate([(s, run) for s, _, run in jobs], plant, held_out, args.workers,
                  args.time_limit)
    summary = summarize_replicates(out, scenarios, plants, args.runs, args.drift_limit,
                                   args.threshold, args.target)
    summary.update(seeds=seeds, held_out_seeds=[held_out[0], held_out[-1]],
                   command=(f"laelaps replicate {' '.join(args.scenarios)} --runs {args.runs}"
                            f" --first-seed {args.first_seed} --plants {args.plants} "
                            f"--episodes {args.episodes} --seed {args.seed} --out {args.out}"))
    write_atomic(out / "replicate.json", json.dumps(summary, indent=2) + "\n")
    text = markdown(summary)
    write_atomic(out / "replicate.md", text)
    print(text)
    print(out.resolve())
    return 0
