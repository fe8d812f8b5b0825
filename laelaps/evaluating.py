"""Evaluating a policy on a task into a result folder (``laelaps evaluate``, the demo,
``laelaps results``).

The episodes themselves run in :mod:`agent.evaluation`; this writes the folder: the
request (``request.json``, first), every episode's record (``episode-<seed>.json``, as it
finishes) and signals (npz, CSV), then ``evaluation.json``, ``summary.json`` and the
figures. Every file is written atomically, so an evaluation killed mid-way leaves its
finished episodes whole, and ``--resume FOLDER`` with the same request runs only the
episodes that have no record.
"""

from __future__ import annotations

import argparse
import hashlib
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from cosim.files import write_atomic

from .options import ALL, CliError, overlays_of, settings_of
from .tasks import (
    check_all_starts,
    check_evaluation_options,
    scenario_env,
    start_count,
    task_scenario,
)


def evaluate_command(args: argparse.Namespace) -> int:
    """Evaluate a policy on seeded episodes; write evaluation.json; print the folder last."""
    scenario = Path(args.scenario) if args.scenario else task_scenario(args.policy)
    folder, report = run_evaluation(args.policy, scenario, args.episodes, args.seed,
                                    args.time_limit, args.start_jitter, Path(args.out),
                                    workers=args.workers, settings=settings_of(args),
                                    overlays=overlays_of(args),
                                    progress=not args.no_progress,
                                    resume=Path(args.resume) if args.resume else None)
    low, high = report["success_interval"]
    if report.get("all_starts"):
        spread = f"exact: all {report['episodes']} starts"
    else:
        spread = f"95% interval {low:.0%}-{high:.0%}"
        if report.get("distinct_starts") not in (None, report["episodes"]):
            spread += f"; {report['distinct_starts']} distinct starts"
    print(f"{report['policy_label']} on {scenario.stem}: success "
          f"{report['success_rate']:.0%} ({report['successes']}/{report['episodes']}, "
          f"{spread}), mean distance {report['mean_distance']:.3f} m")
    print(folder.resolve())
    return 0


def run_evaluation(policy_name: str, scenario_path: Path, episodes: int | str, seed: int = 0,
                   time_limit: float | None = None, start_jitter: float = 0.21,
                   out: Path = Path("runs"), workers: int = 1,
                   settings: dict[str, Any] | None = None,
                   overlays: Sequence[Any] = (), progress: bool = True,
                   resume: Path | None = None) -> tuple[Path, dict[str, Any]]:
    """Evaluate ``policy_name`` (a .pt file or ``"baseline"``); return (folder, report).

    The folder (``out/evaluate-<scenario>-<time>``) receives ``evaluation.json`` and each
    episode's signals. With ``workers`` > 1 the seeds are shared out over that many
    spawned processes, each with its own environment; an episode depends on its seed
    alone, so the report equals the serial one (but for the wall times). ``settings``
    and ``overlays`` change the scenario as in :func:`scenario_env`.

    ``episodes="all"`` runs one episode from each start the jitter can draw (seed
    ``seed + k`` from start k): the start is all that tells the task's episodes apart,
    so its success rate is the policy's exact rate on the task (``all_starts`` true in
    the report). Seeded episodes draw their starts with replacement, and repeat some.

    ``resume`` is the folder of an unfinished evaluation (one that was killed) of the
    same request: its finished episodes' records are kept and only the others run; a
    request that differs (policy file, scenario, seeds, settings, ...) is a one-line
    :class:`~laelaps.options.CliError` naming what differs.
    """
    from agent.evaluation import check_fits, evaluate_policy, policy_label, summarize
    from agent.progress import episode_progress

    from .figures import episode_figures
    from .report import write_report
    from .results import make_run_folder

    everyone = episodes == ALL
    check_evaluation_options(1 if everyone else episodes, start_jitter, workers)
    scenario, env_fn = scenario_env(scenario_path, time_limit, start_jitter, settings, overlays)
    if everyone:
        check_all_starts(env_fn.config)
        episodes = start_count(scenario, start_jitter)
    check_fits(policy_name, env_fn.config)  # before any work
    label = policy_label(policy_name)
    seeds = list(range(seed, seed + episodes))
    starts = list(range(episodes)) if everyone else None
    request = evaluation_request(policy_name, scenario_path, seeds, everyone, env_fn,
                                 start_jitter)
    if resume is None:
        folder = make_run_folder(out, f"evaluate-{scenario.name}")
        write_atomic(folder / REQUEST_NAME, json.dumps(request, indent=2) + "\n")
        done: dict[int, dict[str, Any]] = {}
    else:
        folder = resume
        check_resumable(folder, request)
        done = finished_episodes(folder, seeds)
    todo = [k for k, s in enumerate(seeds) if s not in done]

    def keep(record: dict[str, Any]) -> None:
        write_atomic(folder / f"episode-{record['seed']}.json",
                     json.dumps(record, indent=2) + "\n")
        done[record["seed"]] = record
        tick(record)

    what = f"evaluate {scenario.name}" + (f" ({len(done)} done)" if done else "")
    with episode_progress(len(todo), what, progress) as tick:
        if todo:
            evaluate_policy(env_fn, policy_name, [seeds[k] for k in todo], folder,
                            None if starts is None else [starts[k] for k in todo],
                            workers, keep)
    report = summarize([done[s] for s in seeds])
    report.update(policy=label, policy_label=label, scenario=str(scenario_path.resolve()),
                  settings=dict(env_fn.settings), overlays=list(env_fn.overlays),
                  time_limit=env_fn.config.time_limit,
                  start_jitter=start_jitter, all_starts=everyone)
    write_atomic(folder / "evaluation.json", json.dumps(report, indent=2) + "\n")
    write_atomic(folder / "summary.json",
                 json.dumps(evaluation_summary(report), indent=2) + "\n")
    episode_figures({Path(policy_name).stem: folder}, folder)
    write_report(folder)
    return folder, report


REQUEST_NAME = "request.json"


def evaluation_request(policy_name: str, scenario_path: Path, seeds: Sequence[int],
                       all_starts: bool, env_fn: Any, start_jitter: float) -> dict[str, Any]:
    """What an evaluation runs, as ``request.json`` holds it (a resume must match it).

    The policy is named by its resolved path and the SHA-256 of its file, so a policy
    retrained in place is not mixed with the first one's episodes.
    """
    from agent.evaluation import BASELINE, policy_label

    digest = (None if policy_name == BASELINE
              else hashlib.sha256(Path(policy_name).read_bytes()).hexdigest())
    request = {"policy": policy_label(policy_name), "policy_sha256": digest,
               "scenario": str(scenario_path.resolve()), "seeds": [int(s) for s in seeds],
               "all_starts": all_starts, "settings": dict(env_fn.settings),
               "overlays": list(env_fn.overlays), "time_limit": env_fn.config.time_limit,
               "start_jitter": start_jitter}
    return json.loads(json.dumps(request))       # as read back from the file


def check_resumable(folder: Path, request: dict[str, Any]) -> None:
    """Refuse, in one line, a resume of a folder that is not this request's evaluation."""
    path = folder / REQUEST_NAME
    try:
        before = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise CliError(f"--resume {folder}: no {REQUEST_NAME} there, expected the folder "
                       f"of an evaluation to resume") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise CliError(f"--resume {folder}: cannot read {REQUEST_NAME} "
                       f"({type(exc).__name__}), expected the request of an evaluation"
                       ) from None
    if not isinstance(before, dict):
        raise CliError(f"--resume {folder}: {REQUEST_NAME} holds no request")
    for key, value in request.items():
        if before.get(key) != value:
            was = before.get(key)
            shown = (f"{len(was)} seeds from {was[0]}" if key == "seeds" and was
                     else repr(was))
            raise CliError(f"--resume {folder}: that evaluation's {key} was {shown}, this "
                           f"one's differs; resume it with the command that started it")


def finished_episodes(folder: Path, seeds: Sequence[int]) -> dict[int, dict[str, Any]]:
    """The records of the episodes of ``seeds`` that ``folder`` holds (unreadable: none)."""
    done = {}
    for seed in seeds:
        try:
            record = _read_record(folder, seed)
        except (OSError, UnicodeDecodeError, json.JSONDecodeError):
            continue
        if isinstance(record, dict) and record.get("seed") == seed:
            done[seed] = record
    return done


def _read_record(folder: Path, seed: int) -> Any:
    return json.loads((folder / f"episode-{seed}.json").read_text(encoding="utf-8"))


def evaluation_summary(report: dict[str, Any]) -> dict[str, Any]:
    """The figures of a run's ``summary.json`` over an evaluation's episodes.

    ``success_rate`` and its interval; ``distance`` (m, mean along the slope), ``drift``
    (m, the largest final |y| of the episodes that reached the end, None if none did),
    ``max_roll``, ``max_pitch``, ``max_yaw`` (rad), ``max_torque`` (N.m): the largest of
    any episode; ``sim_time``, ``wall_time`` (s, totals) and ``realtime_factor``.
    """
    episodes = report["episode"]
    ends = [abs(e["drift"]) for e in episodes if e["success"] and e["drift"] is not None]
    sim = sum(e["sim_time"] or 0.0 for e in episodes)
    wall = sum(e["wall_time"] for e in episodes)
    return {
        "episodes": report["episodes"], "success_rate": report["success_rate"],
        "success_interval": report["success_interval"],
        "distance": report["mean_distance"], "drift": max(ends) if ends else None,
        **{k: max(e[k] for e in episodes) for k in ("max_roll", "max_pitch", "max_yaw")},
        "max_torque": max((e["max_torque"] or 0.0) for e in episodes),
        "sim_time": sim, "wall_time": wall, "realtime_factor": sim / wall if wall else None,
    }
