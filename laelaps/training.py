"""``laelaps train``: DDPG on a scenario's task, into a run folder that can be resumed."""

from __future__ import annotations

import argparse
import json
from dataclasses import replace
from pathlib import Path
from typing import Any

from cosim.files import write_atomic

from .options import CliError, overlays_of, settings_of
from .tasks import scenario_env

TRAIN_OUT = "runs"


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
