"""``laelaps train`` and ``laelaps evaluate``: DDPG on a scenario, and policy evaluation.

``evaluate`` runs seeded episodes of a saved policy (or, with ``--baseline``, of fixed
ellipse centres: the controller without the learned layer) and writes
``evaluation.json``: ``episodes``, ``success_rate`` with its 95 % interval
(``success_interval``) and each episode's summary (final x/y/z, distance, drift,
max |roll|, |pitch|, |yaw| and max |torque|).
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

from cosim.files import write_atomic

from .cli import (
    ALL,
    ROOT,
    CliError,
    add_settings_option,
    episodes_arg,
    overlays_of,
    register,
    settings_of,
)

TRAIN_OUT = "runs"


def scenario_env(path: Path, time_limit: float | None,
                 start_jitter: float | None = None,
                 settings: dict[str, Any] | None = None,
                 overlays: Sequence[Any] = ()) -> tuple[Any, Any]:
    """The scenario of ``path`` and a picklable factory of its task's env.

    The task's settings are the scenario's ``[task]`` table over :class:`EnvConfig`'s
    defaults, the ramp angle the plant's (:meth:`agent.env.EnvConfig.from_scenario`);
    ``time_limit`` (s) and ``start_jitter`` (s) override the task's when given (None:
    keep them). ``settings`` (``--set``) change components' options or parameters, in
    the returned scenario and in every env the factory builds; ``overlays``
    (``--plant``, ``--controller``: files or tables, :func:`cosim.scenario.read_scenario`)
    are merged over the file before them, there too.
    """
    from agent.env import EnvConfig, ScenarioEnvFactory
    from cosim.scenario import read_scenario

    overlays = tuple(dict(o) if isinstance(o, Mapping) else str(Path(o).resolve())
                     for o in overlays)   # absolute: the workers' folder may differ
    scenario = read_scenario(path, overlays).with_settings(settings or {})
    cfg = EnvConfig.from_scenario(scenario)
    if time_limit is not None:
        cfg = replace(cfg, time_limit=time_limit)
    if start_jitter is not None:
        cfg = replace(cfg, start_jitter=start_jitter)
    return scenario, ScenarioEnvFactory(str(path.resolve()), cfg,
                                        tuple(sorted((settings or {}).items())), overlays)


# ---------------------------------------------------------------------- train
def _add_train_arguments(parser: argparse.ArgumentParser) -> None:
    # defaults are TrainConfig's; not imported here so that the parser never loads torch
    parser.add_argument("scenario", metavar="SCENARIO", help="scenario file of the task (TOML)")
    parser.add_argument("--out", metavar="DIR", default=None,
                        help=f"run folder (default: {TRAIN_OUT}/train-<scenario>)")
    parser.add_argument("--resume", action="store_true",
                        help="continue from the run folder's checkpoint after a kill")
    parser.add_argument("--steps", type=int, default=None,
                        help="agent steps to train for (default 5000)")
    parser.add_argument("--eval-interval", type=int, default=None,
                        help="agent steps between evaluations (default 500)")
    parser.add_argument("--seed", type=int, default=None,
                        help="training seed (default 0; with --resume: the run's own)")
    parser.add_argument("--time-limit", type=float, default=None,
                        help="episode time limit, s (default: the scenario's [task] "
                             "time_limit, else 30)")
    parser.add_argument("--serial", action="store_true",
                        help="evaluate in the training process instead of a second one "
                             "(with --resume: the run's own unless given)")
    parser.add_argument("--start-jitter", type=float, default=None, metavar="S",
                        help="seeded random start of training episodes, 0..S s of neutral "
                             "trotting (default: the scenario's [task] start_jitter, else 0: "
                             "every episode from the same state)")
    parser.add_argument("--init-policy", metavar="POLICY", default=None,
                        help="start the actor from this policy file (refine a trained one)")
    parser.add_argument("--init-checkpoint", metavar="RUN", default=None,
                        help="start actor, critic and targets from this run folder's (or "
                             "checkpoint file's) networks, with a fresh replay buffer: for a "
                             "changed task; values the run did not observe get zero weights; "
                             "with --init-policy: the critic from here, the actor from there")
    parser.add_argument("--actor-delay", type=int, default=None, metavar="N",
                        help="critic-only gradient steps before the actor learns (default 0; "
                             "with --resume: the run's own)")
    parser.add_argument("--noise-sigma", type=float, default=None, metavar="SIGMA",
                        help="exploration noise scale in action units (default 0.2, the "
                             "paper's; smaller when refining a trained actor; with --resume: "
                             "the run's own unless given)")
    parser.add_argument("--keep-actors", action="store_true",
                        help="also keep the actor of every evaluation (actor_step_NNNNNN.pt; "
                             "with --resume: the run's own unless given)")
    parser.add_argument("--buffer-size", type=int, default=None, metavar="N",
                        help="replay buffer capacity, transitions (default 10000, the "
                             "paper's; with --resume: the run's own unless given)")
    parser.add_argument("--batch-size", type=int, default=None, metavar="N",
                        help="mini-batch of each gradient step (default 128, the paper's; "
                             "with --resume: the run's own unless given)")
    parser.add_argument("--updates-per-step", type=int, default=None, metavar="N",
                        help="gradient steps per agent step (default 1, the paper's; with "
                             "--resume: the run's own unless given)")
    add_settings_option(parser)


def train_command(args: argparse.Namespace) -> int:
    """Train DDPG on the scenario's task; print the run folder last."""
    from agent.checkpoint import CHECKPOINT_NAME
    from agent.train import TrainConfig, train

    path = Path(args.scenario)
    if args.start_jitter is not None and not args.start_jitter >= 0:
        raise CliError(f"--start-jitter must be >= 0 s, got {args.start_jitter}")
    if args.actor_delay is not None and args.actor_delay < 0:
        raise CliError(f"--actor-delay must be >= 0 gradient steps, got {args.actor_delay}")
    if args.noise_sigma is not None and not args.noise_sigma >= 0:
        raise CliError(f"--noise-sigma must be >= 0, got {args.noise_sigma}")
    for option, value in (("--buffer-size", args.buffer_size), ("--batch-size", args.batch_size),
                          ("--updates-per-step", args.updates_per_step)):
        if value is not None and value < 1:
            raise CliError(f"{option} must be >= 1, got {value}")
    if args.init_policy is not None and not Path(args.init_policy).is_file():
        raise CliError(f"--init-policy: no policy file {args.init_policy}")
    if args.init_checkpoint is not None:
        source = Path(args.init_checkpoint)
        if not (source.is_file() or (source / CHECKPOINT_NAME).is_file()):
            raise CliError(f"--init-checkpoint: no checkpoint file or run folder with one at "
                           f"{source}")
    given_settings = settings_of(args)
    scenario, env_fn = scenario_env(path, args.time_limit, args.start_jitter, given_settings,
                                    overlays_of(args))
    out = Path(args.out) if args.out else Path(TRAIN_OUT) / f"train-{scenario.name}"
    _check_run_settings(out, given_settings, args.resume)
    base = TrainConfig()
    given = {"seed": args.seed, "actor_delay": args.actor_delay, "ou_sigma": args.noise_sigma,
             "buffer_size": args.buffer_size, "batch_size": args.batch_size,
             "updates_per_step": args.updates_per_step}
    run_own = _run_settings(out) if args.resume else {}
    settings = {name: value if value is not None else run_own.get(name, getattr(base.ddpg, name))
                for name, value in given.items()}   # a resume takes the run's own if not given
    if settings["batch_size"] > settings["buffer_size"]:
        raise CliError(f"--batch-size {settings['batch_size']} exceeds the replay buffer "
                       f"({settings['buffer_size']} transitions)")
    keep_actors = args.keep_actors or bool(run_own.get("keep_actors", False))
    parallel_eval = not args.serial and bool(run_own.get("parallel_eval", True))
    config = replace(base, keep_actors=keep_actors, total_steps=args.steps or base.total_steps,
                     eval_interval=args.eval_interval or run_own.get("eval_interval",
                                                                     base.eval_interval),
                     parallel_eval=parallel_eval, init_policy=args.init_policy,
                     init_checkpoint=args.init_checkpoint,
                     ddpg=replace(base.ddpg, **settings))
    result = train(env_fn, config, out, resume=args.resume)
    print(f"trained {scenario.name}: best evaluation reward {result_best(result)}")
    print(out.resolve())
    return 0


SETTINGS_NAME = "settings.json"
"""The run folder's record of the ``--set`` settings it was trained with."""


def _check_run_settings(out: Path, settings: dict[str, Any], resume: bool) -> None:
    """Write the run's ``--set`` settings; on a resume, refuse settings that differ.

    A run folder without the file was trained before ``--set`` existed, without any.
    """
    from agent.checkpoint import CHECKPOINT_NAME

    record = out / SETTINGS_NAME
    trained = (out / CHECKPOINT_NAME).is_file()
    if resume and trained:
        try:
            own = json.loads(record.read_text()) if record.is_file() else {}
        except (OSError, ValueError) as exc:
            raise CliError(f"{record}: unreadable ({exc}); expected the run's --set "
                           "settings as JSON") from None
        if own != json.loads(json.dumps(settings)):
            shown = " ".join(f"--set {k}={v!r}" for k, v in own.items()) or "no --set"
            raise CliError(f"--resume: {out} was trained with {shown}; give the same "
                           f"settings to continue it")
        return
    if trained:
        return              # train() refuses the folder without --resume
    out.mkdir(parents=True, exist_ok=True)
    write_atomic(record, json.dumps(settings, indent=2) + "\n")


def _run_settings(out: Path) -> dict[str, Any]:
    """The run's own settings that the CLI sets (``out``/config.json); {} if unreadable.

    The evaluation interval, whether it evaluates in a second process and keeps every
    evaluation's actor, and the DDPG seed, actor delay, noise, replay and update settings:
    what a resume must repeat, so it takes them from the run unless given.
    """
    types = {"seed": int, "actor_delay": int, "ou_sigma": float, "buffer_size": int,
             "batch_size": int, "updates_per_step": int}
    try:
        config = json.loads((out / "config.json").read_text())
        own = {name: kind(config["ddpg"][name]) for name, kind in types.items()
               if name in config["ddpg"]}
        if "eval_interval" in config:
            own["eval_interval"] = int(config["eval_interval"])
        for name in ("keep_actors", "parallel_eval"):
            if isinstance(config.get(name), bool):
                own[name] = config[name]
        return own
    except (OSError, ValueError, KeyError, TypeError):
        return {}


def result_best(result: Any) -> str:
    value = getattr(result, "best_eval_reward", None)
    return "n/a" if value is None else f"{value:.3f}"


# ---------------------------------------------------------------------- evaluate
def _add_evaluate_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("policy", metavar="POLICY",
                        help="trained actor (.pt), or 'baseline' for fixed ellipse centres")
    parser.add_argument("scenario", metavar="SCENARIO", nargs="?", default=None,
                        help="scenario file of the task (TOML; default: the task named in "
                             "the policy's card)")
    parser.add_argument("--episodes", type=episodes_arg, default=10, metavar="N|all",
                        help="episodes (default 10); 'all': one from each start the start "
                             "jitter can draw (211 at 0.21 s), the task's every episode, "
                             "so the rate is exact")
    parser.add_argument("--seed", type=int, default=0, help="seed of the first episode")
    parser.add_argument("--time-limit", type=float, default=None,
                        help="episode time limit, s (default: the scenario's [task] "
                             "time_limit, else 30)")
    parser.add_argument("--start-jitter", type=float, default=0.21, metavar="S",
                        help="seeded random start, 0..S s of neutral trotting before each "
                             "episode (default 0.21 s, one gait cycle; 0: identical starts)")
    parser.add_argument("--workers", type=int, default=1, metavar="N",
                        help="run the episodes in N processes (default 1); each episode "
                             "depends on its seed only, so the report is the same")
    parser.add_argument("--out", metavar="DIR", default="runs",
                        help="folder that receives the result folder (default: runs/)")
    parser.add_argument("--no-progress", action="store_true",
                        help="no progress on stderr (a bar on a terminal, a line per "
                             "episode in a log)")
    add_settings_option(parser)


def start_count(scenario: Any, start_jitter: float) -> int:
    """Distinct starts of the scenario's task at ``start_jitter`` s (``agent.env.start_count``)."""
    from agent.env import start_count as count

    return count(start_jitter, scenario.step_size)


def check_all_starts(config: Any, option: str = "--episodes all") -> None:
    """Refuse the every-start evaluation of a task that randomises more than the start:
    its episodes of one start differ, so one from each is not the exact rate."""
    if config.randomize_parameters:
        names = ", ".join(name for name, _, _ in config.randomize_parameters)
        raise CliError(f"{option}: this task also randomises {names} per episode, so one "
                       f"episode from each start is not its exact rate; expected a number "
                       f"of seeded episodes")


def evaluate_command(args: argparse.Namespace) -> int:
    """Evaluate a policy on seeded episodes; write evaluation.json; print the folder last."""
    scenario = Path(args.scenario) if args.scenario else task_scenario(args.policy)
    folder, report = run_evaluation(args.policy, scenario, args.episodes, args.seed,
                                    args.time_limit, args.start_jitter, Path(args.out),
                                    workers=args.workers, settings=settings_of(args),
                                    overlays=overlays_of(args),
                                    progress=not args.no_progress)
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
                   overlays: Sequence[Any] = (), progress: bool = True
                   ) -> tuple[Path, dict[str, Any]]:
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
    """
    from agent.evaluation import check_fits, evaluate_policy, policy_label

    from .progress import episode_progress
    from .results import make_run_folder

    everyone = episodes == ALL
    check_evaluation_options(1 if everyone else episodes, start_jitter, workers)
    scenario, env_fn = scenario_env(scenario_path, time_limit, start_jitter, settings, overlays)
    if everyone:
        check_all_starts(env_fn.config)
        episodes = start_count(scenario, start_jitter)
    check_fits(policy_name, env_fn.config)  # before any work
    label = policy_label(policy_name)
    folder = make_run_folder(out, f"evaluate-{scenario.name}")
    seeds = list(range(seed, seed + episodes))
    starts = list(range(episodes)) if everyone else None
    with episode_progress(episodes, f"evaluate {scenario.name}", progress) as tick:
        report = evaluate_policy(env_fn, policy_name, seeds, folder, starts, workers, tick)
    report.update(policy=label, policy_label=label, scenario=str(scenario_path.resolve()),
                  settings=dict(env_fn.settings), overlays=list(env_fn.overlays),
                  time_limit=env_fn.config.time_limit,
                  start_jitter=start_jitter, all_starts=everyone)
    write_atomic(folder / "evaluation.json", json.dumps(report, indent=2) + "\n")
    return folder, report


def check_evaluation_options(episodes: int, start_jitter: float, workers: int) -> None:
    """Refuse, with a one-line CliError, episodes < 1, start jitter < 0 s or workers < 1."""
    if episodes < 1:
        raise CliError(f"--episodes must be >= 1, got {episodes}")
    if not start_jitter >= 0:
        raise CliError(f"--start-jitter must be >= 0 s, got {start_jitter}")
    if workers < 1:
        raise CliError(f"--workers must be >= 1, got {workers}")


def task_scenario(policy_name: str) -> Path:
    """The scenario of a policy's own task, from the card stored in the policy file."""
    if policy_name == "baseline":
        raise CliError("the baseline has no task of its own: give a SCENARIO")
    from agent.cards import card_of
    from agent.checkpoint import load_policy

    card = card_of(load_policy(policy_name).metadata, policy_name)
    if card is None:
        raise CliError(f"policy {policy_name} has no card naming its task: give a SCENARIO")
    path = ROOT / "scenarios" / f"{card.task}.toml"
    if not path.is_file():
        raise CliError(f"policy {policy_name}: its task {card.task!r} is not a scenario of "
                       f"this project (expected {path})")
    return path


register("train", "train DDPG on a scenario's task (checkpoints, logs, best/latest actor)",
         _add_train_arguments, "laelaps.training:train_command")
register("evaluate", "evaluate a policy (or 'baseline') on seeded episodes",
         _add_evaluate_arguments, "laelaps.training:evaluate_command")
