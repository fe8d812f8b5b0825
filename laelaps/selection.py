"""``laelaps select``: rank a training run's kept actors on more episodes than it evaluated.

A run trained with ``--keep-actors`` holds ``actor_step_NNNNNN.pt`` for every evaluation.
Its own evaluations (2 deterministic episodes, as the paper) are a weak guide to how
robust an actor is, so ``select`` evaluates each kept actor on ``--episodes`` seeded
episodes (seeds ``--seed`` .. ``--seed + episodes - 1``: choose them apart from the seeds
the results are reported on) and ranks them: first by the episodes that reached the end
with a lateral drift within ``--drift-limit``, then by the episodes that reached the end,
then by the mean distance along the slope (``--rank-by end`` puts the episodes that
reached the end first).

A count out of ten episodes is a rough measure: at a true success rate of 0.7 it spreads
over about 5 to 9. So the table gives each actor's 95 % (Wilson) interval of the rate,
and ``select`` tests whether the actors' counts differ more than chance alone would make
them if all had the same rate (a chi-square test of homogeneity over the actors): a
large p-value says the ranking cannot tell them apart, and that the top one's count is
mostly luck; evaluate the leaders on more seeds before choosing.

That is the second stage, ``--confirm K``: the K first of the ranking are run on
``--confirm-episodes`` (default 50) fresh seeds, from ``--confirm-seed`` (default: the
seed after the ranking's), and ranked again on those episodes alone. The first stage's
counts are left out of it, since they are what made the leaders leaders (the winner's
bias); with few leaders and many episodes the chosen actor's second count is close to a
fair measure of its rate.

``--episodes all`` or ``--confirm-episodes all`` runs every start the start jitter can
draw once instead (seed k from start k): without other randomisation those are all the
task's episodes, so the rates are exact and need neither interval nor test.

Each actor's evaluation goes to ``RUN/selection/actor_step_NNNNNN/evaluation.json``; an
actor that already has one there (with the same seeds and settings) is not run again, so
``select`` can be repeated while the run goes on, also from another checkout or after
the run folder moved (the system is compared by content: see :func:`system_digest`,
not by the scenario's path); the second stage's go under
``RUN/selection/confirm/``, the exact ones under ``RUN/selection/exact/``. An evaluation
made with other settings is renamed to ``<folder>.replaced-<k>`` before it is redone.
The ranking (and the second stage's, with the chosen actor) is printed and written to
``RUN/selection.json``.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import re
from dataclasses import asdict
from pathlib import Path
from typing import Any

from cosim.files import write_atomic

from .options import (
    ALL,
    CliError,
    overlays_of,
    settings_of,
)
from .rates import homogeneity, wilson_interval

SNAPSHOT_PATTERN = re.compile(r"actor_step_(\d+)\.pt$")
SELECTION_DIR = "selection"
SELECTION_FILE = "selection.json"
CONFIRM_DIR = "confirm"
EXACT_DIR = "exact"
#: Keys of an evaluation's settings that say where its scenario was read from, for a
#: reader; the cache compares the system they build (``system``) instead.
WHERE_KEYS = ("scenario", "overlays")


def kept_actors(run: Path, from_step: int = 0) -> list[tuple[int, Path]]:
    """``(step, path)`` of the run's kept actors from ``from_step`` on, by step."""
    found = []
    for path in run.glob("actor_step_*.pt"):
        match = SNAPSHOT_PATTERN.search(path.name)
        if match and int(match.group(1)) >= from_step:
            found.append((int(match.group(1)), path))
    return sorted(found)


def score(report: dict[str, Any], drift_limit: float) -> dict[str, Any]:
    """The ranking figures of one evaluation report."""
    wins = [e for e in report["episode"] if e["success"]]
    on_target = [e for e in wins if e["drift"] is not None and abs(e["drift"]) <= drift_limit]
    drifts = [abs(e["drift"]) for e in wins if e["drift"] is not None]
    if report.get("all_starts"):     # every episode of the task: the rate itself
        low = high = len(wins) / report["episodes"]
    else:
        low, high = wilson_interval(len(wins), report["episodes"])
    return {"successes": len(wins), "on_target": len(on_target), "episodes": report["episodes"],
            "success_interval": [low, high], "mean_distance": report["mean_distance"],
            "max_drift": max(drifts) if drifts else None}


def rank_key(row: dict[str, Any], by: str = "on-target") -> tuple[int, int, float]:
    """Sort key, best first when sorted in reverse.

    ``by="on-target"``: the ends within the drift limit, then all ends, then the mean
    distance; ``by="end"``: all ends first, then those within the limit, then the distance.
    """
    if by == "end":
        return row["successes"], row["on_target"], row["mean_distance"]
    return row["on_target"], row["successes"], row["mean_distance"]


def _set_aside(folder: Path) -> Path:
    """Rename a non-empty ``folder`` (an evaluation made with other settings) to
    ``<name>.replaced-<k>`` so that a new one never mixes with its episode files nor
    destroys them; return ``folder``, now free."""
    if folder.exists() and any(folder.iterdir()):
        k = 1
        while folder.with_name(f"{folder.name}.replaced-{k}").exists():
            k += 1
        folder.rename(folder.with_name(f"{folder.name}.replaced-{k}"))
    return folder


def _cached(folder: Path, settings: dict[str, Any]) -> dict[str, Any] | None:
    """The report in ``folder`` if it was made with ``settings``, else None.

    A task setting that the report does not name is one added to :class:`EnvConfig`
    after it was made; such settings are off by default, so the report counts as made
    with their defaults and is reused when the task has them too.
    """
    from agent.env import EnvConfig

    try:
        report = json.loads((folder / "evaluation.json").read_text())
    except (OSError, ValueError):
        return None
    if isinstance(report.get("task"), dict):
        defaults = json.loads(json.dumps(asdict(EnvConfig())))
        report = {**report, "task": {**defaults, **report["task"]}}
    report = {"settings": {}, "overlays": [], **report}  # made before --set, --plant existed
    # made before the system's digest existed: the same scenario file and overlays instead
    skip = ("system",) if "system" not in report else WHERE_KEYS
    same = all(report.get(k) == v for k, v in settings.items() if k not in skip)
    return report if same else None


def _evaluate_all(env_fn: Any, actors: list[tuple[int, Path]], root: Path,
                  settings: dict[str, Any], workers: int) -> dict[int, dict[str, Any]]:
    """Evaluation report per step of ``actors`` on ``settings["seeds"]``.

    Each report goes to ``root/actor_step_NNNNNN/evaluation.json``; one already there with
    the same settings is reused. The episodes of the others are spread over ``workers``
    processes (:func:`agent.evaluation.evaluate_policies`).
    """
    from agent.evaluation import evaluate_policies
    from agent.progress import episode_progress

    seeds, starts = settings["seeds"], settings.get("starts")
    reports: dict[int, dict[str, Any]] = {}
    todo = []
    for step, path in actors:
        folder = root / path.stem
        cached = _cached(folder, settings)
        if cached is not None:
            reports[step] = cached
        else:
            todo.append((step, path, _set_aside(folder)))
    for *_, folder in todo:
        folder.mkdir(parents=True, exist_ok=True)
    with episode_progress(len(todo) * len(seeds), f"select: {len(todo)} actors") as tick:
        done = evaluate_policies(env_fn, [str(p) for _, p, _ in todo], seeds,
                                 [f for *_, f in todo], starts, workers, tick)
    for (step, path, folder), report in zip(todo, done, strict=True):
        report.update(policy=str(path.resolve()), all_starts=starts is not None, **settings)
        write_atomic(folder / "evaluation.json", json.dumps(report, indent=2) + "\n")
        reports[step] = report
    return reports


def select_command(args: argparse.Namespace) -> int:
    """Evaluate the run's kept actors, print and write their ranking."""
    from agent.evaluation import check_fits

    from .tasks import check_all_starts, check_evaluation_options, scenario_env, start_count

    run = Path(args.run)
    if not run.is_dir():
        raise CliError(f"no training run folder {run}")
    every, every_confirm = args.episodes == ALL, args.confirm_episodes == ALL
    check_evaluation_options(1 if every else args.episodes, args.start_jitter, args.workers)
    if not args.drift_limit > 0:
        raise CliError(f"--drift-limit must be > 0 m, got {args.drift_limit}")
    if args.confirm < 0:
        raise CliError(f"--confirm must be >= 0 actors, got {args.confirm}")
    if args.confirm and not every_confirm and args.confirm_episodes < 1:
        raise CliError(f"--confirm-episodes must be >= 1, got {args.confirm_episodes}")
    if args.confirm and every:
        raise CliError("--confirm after --episodes all: the ranking's rates are already "
                       "exact; expected a seeded first stage (--episodes N)")
    if args.confirm and every_confirm and args.confirm_seed is not None:
        raise CliError("--confirm-seed with --confirm-episodes all: every start runs once "
                       "(seed k from start k), so there are no seeds to choose")
    actors = kept_actors(run, args.from_step)
    if not actors:
        raise CliError(f"{run} holds no kept actors (actor_step_*.pt) from step "
                       f"{args.from_step} on: train with --keep-actors")
    scenario, env_fn = scenario_env(Path(args.scenario), args.time_limit, args.start_jitter,
                                    settings_of(args), overlays_of(args))
    if every or every_confirm:
        check_all_starts(env_fn.config, "--episodes all" if every else "--confirm-episodes all")
    count = start_count(scenario, args.start_jitter)
    episodes = count if every else args.episodes
    confirm_episodes = count if every_confirm else args.confirm_episodes
    confirm_seed = args.seed + episodes if args.confirm_seed is None else args.confirm_seed
    # every start once: seed k from start k, whatever --seed, so that the exact
    # evaluation of an actor is one, in RUN/selection/exact/, for both stages
    seeds = list(range(count)) if every else list(range(args.seed, args.seed + episodes))
    confirm_seeds = (list(range(count)) if every_confirm
                     else list(range(confirm_seed, confirm_seed + confirm_episodes)))
    if args.confirm and not every_confirm and set(seeds) & set(confirm_seeds):
        raise CliError(f"--confirm-seed {confirm_seed}: the second stage's seeds "
                       f"{confirm_seeds[0]}-{confirm_seeds[-1]} overlap the ranking's "
                       f"{seeds[0]}-{seeds[-1]}; expected fresh seeds")
    for _, path in actors:
        check_fits(str(path), env_fn.config)
    settings = _settings(Path(args.scenario), env_fn, seeds, args.start_jitter,
                         list(range(count)) if every else None)
    first = _evaluate_all(env_fn, actors, run / SELECTION_DIR / (EXACT_DIR if every else ""),
                          settings, args.workers)
    rows = _ranking(actors, first, args.drift_limit, args.rank_by)
    test = None if every else homogeneity(rows)   # exact rates: no chance to test for
    table = {**settings, "drift_limit": args.drift_limit, "rank_by": args.rank_by,
             "ranking": rows, "homogeneity": test}
    print(f"{scenario.name}: {len(rows)} actors, {_stage_words(every, seeds)}, best first")
    _print_table(rows, test)
    write_atomic(run / SELECTION_FILE, json.dumps(table, indent=2) + "\n")  # before stage 2
    if args.confirm:
        leaders = [(r["step"], Path(r["actor"])) for r in rows[:args.confirm]]
        second = {**settings, "seeds": confirm_seeds,
                  "starts": list(range(count)) if every_confirm else None}
        stage = EXACT_DIR if every_confirm else CONFIRM_DIR
        reports = _evaluate_all(env_fn, leaders, run / SELECTION_DIR / stage, second,
                                args.workers)
        again = _ranking(leaders, reports, args.drift_limit, args.rank_by)
        table["confirmation"] = {"seeds": confirm_seeds, "all_starts": every_confirm,
                                 "ranking": again,
                                 "homogeneity": None if every_confirm else homogeneity(again),
                                 "chosen": again[0]}
        if not every_confirm:
            repeats = _repeated_starts(first[rows[0]["step"]], reports[again[0]["step"]])
            table["confirmation"]["repeated_starts"] = repeats
        print(f"second stage: the {len(again)} first, {_stage_words(every_confirm, confirm_seeds)}"
              f", ranked on these alone")
        if not every_confirm and repeats is not None:
            print(f"  {repeats} of its {confirm_episodes} episodes start where one of the "
                  f"ranking's did (the same episode: --confirm-episodes all avoids this)")
        _print_table(again, table["confirmation"]["homogeneity"])
        print(f"chosen: step {again[0]['step']} ({again[0]['actor']})")
        write_atomic(run / SELECTION_FILE, json.dumps(table, indent=2) + "\n")
    print((run / SELECTION_FILE).resolve())
    return 0


def _settings(scenario: Path, env_fn: Any, seeds: list[int], start_jitter: float,
              starts: list[int] | None) -> dict[str, Any]:
    """What an evaluation of the selection is made with (its cache key): the system the
    scenario and its overlays build (:func:`system_digest`), ``--set`` settings, seeds,
    starts (None: seeded draws) and the task as run (agent period, observation, weights,
    ...: an edited ``[task]`` table must not reuse evaluations made under the old one),
    in JSON types, as the cache holds them; and, for a reader, the scenario's and the
    overlays' paths (:data:`WHERE_KEYS`, not compared)."""
    from cosim.scenario import read_scenario

    settings = dict(env_fn.settings)
    system = read_scenario(scenario, env_fn.overlays).with_settings(settings)
    return {"scenario": str(scenario.resolve()), "system": system_digest(system),
            "settings": json.loads(json.dumps(settings)),
            "overlays": json.loads(json.dumps(list(env_fn.overlays))), "seeds": seeds,
            "time_limit": env_fn.config.time_limit, "start_jitter": start_jitter,
            "starts": starts, "task": json.loads(json.dumps(asdict(env_fn.config)))}


def system_digest(scenario: Any) -> str:
    """SHA-256 of what a scenario builds: its step, algorithm, components (type, FMU file
    name, rate, options, parameters), connections and inputs, after its ``extends``
    chain, overlays and settings are applied. Two files, in any folders, that compose
    the same system have the same digest; the task table is compared on its own."""
    components = {name: {"type": c.type, "fmu": c.fmu.name if c.fmu else None,
                         "rate": c.rate, "options": c.options, "parameters": c.parameters}
                  for name, c in sorted(scenario.components.items())}
    system = {"step_size": scenario.step_size, "start_time": scenario.start_time,
              "algorithm": scenario.algorithm, "components": components,
              "connect": sorted(scenario.connect), "connections": sorted(scenario.connections),
              "inputs": scenario.inputs}
    text = json.dumps(system, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def rank_kept_actors(run: Path, scenario: Path, env_fn: Any, actors: list[tuple[int, Path]],
                     seeds: list[int], drift_limit: float = 0.05, rank_by: str = "on-target",
                     workers: int = 1) -> dict[str, Any]:
    """Rank ``actors`` (:func:`kept_actors` of ``run``) on seeded episodes of ``env_fn``'s
    task; write and return the table of ``RUN/selection.json`` (``ranking`` best first).

    The seeded first stage of ``laelaps select``, for a training recipe's own choice.
    """
    settings = _settings(scenario, env_fn, seeds, env_fn.config.start_jitter, None)
    reports = _evaluate_all(env_fn, actors, run / SELECTION_DIR, settings, workers)
    rows = _ranking(actors, reports, drift_limit, rank_by)
    test = homogeneity(rows)
    table = {**settings, "drift_limit": drift_limit, "rank_by": rank_by, "ranking": rows,
             "homogeneity": test}
    print(f"{scenario.stem}: {len(rows)} actors, {_stage_words(False, seeds)}, best first")
    _print_table(rows, test)
    write_atomic(run / SELECTION_FILE, json.dumps(table, indent=2) + "\n")
    return table


def _stage_words(every: bool, seeds: list[int]) -> str:
    if every:
        return f"all {len(seeds)} starts each (exact rates)"
    return f"{len(seeds)} episodes each (seeds {seeds[0]}-{seeds[-1]})"


def _repeated_starts(ranked: dict[str, Any], confirming: dict[str, Any]) -> int | None:
    """How many of ``confirming``'s episodes start where one of ``ranked``'s did: without
    more randomisation than the start, those are episodes the ranking already ran."""
    seen = {e.get("start_steps") for e in ranked["episode"]}
    if None in seen:
        return None     # a report made before episodes recorded their start
    return sum(e.get("start_steps") in seen for e in confirming["episode"])


def _ranking(actors: list[tuple[int, Path]], reports: dict[int, dict[str, Any]],
             drift_limit: float, by: str) -> list[dict[str, Any]]:
    """Rows of :func:`score` per actor, best first (:func:`rank_key` ``by``)."""
    return sorted(({"step": step, "actor": str(path), **score(reports[step], drift_limit)}
                   for step, path in actors), key=lambda row: rank_key(row, by), reverse=True)


def _print_table(rows: list[dict[str, Any]], test: dict[str, Any] | None) -> None:
    print(f"{'step':>7} {'end':>5} {'rate 95% interval':>17} {'drift ok':>8} {'mean dist':>9} "
          f"{'max drift':>9}")
    for r in rows:
        drift = "-" if r["max_drift"] is None else f"{r['max_drift']:.3f}"
        low, high = r["success_interval"]
        print(f"{r['step']:>7} {r['successes']:>5} {f'{low:.2f}-{high:.2f}':>17} "
              f"{r['on_target']:>8} {r['mean_distance']:>9.3f} {drift:>9}")
    if test is not None:
        verdict = ("the counts differ no more than chance would make them: the ranking "
                   "cannot tell these actors apart" if test["p_value"] >= 0.05 else
                   "the counts differ more than chance alone would make them")
        print(f"pooled rate {test['pooled_rate']:.2f}; chi-square test of one rate for all: "
              f"p = {test['p_value']:.2f} ({verdict})")
