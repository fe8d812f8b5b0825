"""``laelaps train``: DDPG on a scenario's task, into a run folder that can be resumed."""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable
from dataclasses import fields, replace
from pathlib import Path
from typing import Any

from cosim.files import write_atomic

from .options import CliError, preset_overlay, settings_of
from .recipe import POLICY_NAME, REFINE_DIR, STAGE1_NAME, START_STEP, Recipe, Selection
from .tasks import scenario_env

TRAIN_OUT = "runs"

#: The command-line name of each DDPG setting (a field of agent.config.DDPGConfig) and
#: what it is; the flags, their types and defaults are made from the dataclass.
DDPG_FLAGS = {
    "seed": ("seed", "training seed: networks, noise, replay sampling"),
    "actor_lr": ("actor-lr", "actor's Adam learning rate"),
    "critic_lr": ("critic-lr", "critic's Adam learning rate"),
    "gamma": ("gamma", "discount per agent step"),
    "tau": ("tau", "soft target update rate"),
    "batch_size": ("batch-size", "transitions per gradient step"),
    "buffer_size": ("buffer-size", "replay capacity, transitions"),
    "warmup": ("warmup", "transitions stored before the first gradient step"),
    "updates_per_step": ("updates-per-step", "gradient steps per agent step"),
    "actor_delay": ("actor-delay", "critic-only gradient steps before the actor learns "
                                   "(for refining a trained actor)"),
    "noise": ("noise", "exploration noise: ou (the paper's) or gaussian"),
    "ou_theta": ("noise-theta", "OU noise mean reversion rate"),
    "ou_sigma": ("noise-sigma", "exploration noise scale, action units (smaller when "
                                "refining a trained actor)"),
    "warmup_actions": ("warmup-actions", "actions of the warm-up: policy (the noisy actor) "
                                         "or uniform"),
    "hidden": ("hidden", "sizes of the two hidden layers of actor and critic"),
}


def train_command(args: argparse.Namespace) -> int:
    """Train DDPG on the scenario's task; print the run folder last."""
    from agent.checkpoint import CHECKPOINT_NAME
    from agent.config import DDPGConfig, TrainConfig
    from agent.train import train
    from cosim.errors import ConfigurationError

    path = Path(args.scenario)
    if args.start_jitter is not None and not args.start_jitter >= 0:
        raise CliError(f"--start-jitter must be >= 0 s, got {args.start_jitter}")
    if args.init_policy is not None and not Path(args.init_policy).is_file():
        raise CliError(f"--init-policy: no policy file {args.init_policy}")
    if args.init_checkpoint is not None:
        source = Path(args.init_checkpoint)
        if not (source.is_file() or (source / CHECKPOINT_NAME).is_file()):
            raise CliError(f"--init-checkpoint: no checkpoint file or run folder with one at "
                           f"{source}")
    recipe = Recipe() if args.no_recipe else recipe_of(path)
    given_settings = {**recipe.settings, **settings_of(args)}
    overlays = _overlays(args, recipe, path)
    training = overlays + (({"task": recipe.task},) if recipe.task else ())
    scenario, env_fn = scenario_env(path, args.time_limit, args.start_jitter, given_settings,
                                    training)
    if args.resume and not args.out:
        raise CliError("--resume: give the run folder to continue with --out RUN")
    out = Path(args.out) if args.out else _new_run_folder(scenario.name)
    _check_run_settings(out, given_settings, args.resume)
    base = TrainConfig()
    run_own = _run_config(out) if args.resume else {}
    own_ddpg = run_own.get("ddpg", {})
    given = {f.name: getattr(args, f"ddpg_{f.name}", None) for f in fields(DDPGConfig)}
    # a flag, else (on a resume) the run's own, else the recipe's, else the paper's
    ddpg = {name: value if value is not None else
            own_ddpg.get(name, recipe.ddpg.get(name, getattr(base.ddpg, name)))
            for name, value in given.items()}
    if ddpg["batch_size"] > ddpg["buffer_size"] >= 1:
        raise CliError(f"--batch-size {ddpg['batch_size']} exceeds the replay buffer "
                       f"({ddpg['buffer_size']} transitions)")
    try:
        ddpg_config = DDPGConfig(**ddpg)
    except ConfigurationError as exc:
        message = str(exc)
        for name, (flag, _) in DDPG_FLAGS.items():   # name the flag, not the field
            message = message.replace(f"DDPGConfig.{name} ", f"--{flag} ")
        raise CliError(message) from None

    def own(name: str, recipe_value: Any = None) -> Any:
        return run_own.get(name, getattr(base, name) if recipe_value is None else recipe_value)

    select = recipe.select if args.select_episodes != 0 else None
    if select is not None and args.select_episodes is not None:
        select = replace(select, episodes=args.select_episodes)
    config = replace(base, keep_actors=(args.keep_actors or bool(own("keep_actors"))
                                        or select is not None),
                     total_steps=args.steps or own("total_steps", recipe.steps),
                     eval_interval=args.eval_interval or own("eval_interval",
                                                             recipe.eval_interval),
                     parallel_eval=not args.serial and bool(own("parallel_eval")),
                     init_policy=args.init_policy, init_checkpoint=args.init_checkpoint,
                     **_collector_settings(args, own), ddpg=ddpg_config)
    learner = args.learner or run_own.get("learner") or recipe.learner
    refine = recipe.refine if not (args.no_refine or args.no_recipe) else None
    skipped = None
    if refine is not None and (select is None or learner != "ddpg"):
        skipped = "no choice to start from (--select-episodes 0)" if select is None \
            else f"it refines with our DDPG, and this run's learner is {learner}"
        refine = None
    if scenario.train and not args.no_recipe:
        plant = args.plant or recipe.plant or "the file's own"
        print(f"recipe of {path}: {describe_recipe(recipe, config, select, plant, refine)}")
    if skipped:
        print(f"recipe of {path}: refinement stage skipped: {skipped}")
    if args.refine_steps is not None and args.refine_steps < 1:
        raise CliError(f"--refine-steps must be >= 1, got {args.refine_steps}")
    if learner != "ddpg" and config.collectors > 1:
        raise CliError(f"--collectors: the {learner} learner collects with one environment")
    if learner != "ddpg" and (args.init_policy or args.init_checkpoint):
        raise CliError(f"--init-policy and --init-checkpoint start our DDPG's networks; "
                       f"the {learner} learner starts from scratch")
    if learner == "ddpg":
        result = train(env_fn, config, out, resume=args.resume)
    else:
        from agent.sb3_learner import train_sb3

        result = train_sb3(env_fn, config, out, learner, resume=args.resume)
    from .report import write_report

    write_report(out)     # report.html: the curves, the last evaluation, the settings
    print(f"trained {scenario.name}: best evaluation reward {result_best(result)}")
    if select is not None:
        _, select_env = scenario_env(path, args.time_limit, args.start_jitter, given_settings,
                                     overlays)
        chosen = choose_policy(out, path, select_env, select,
                               STAGE1_NAME if refine is not None else POLICY_NAME)
        if refine is not None:
            refine_stage(args, path, recipe, refine, config, given_settings, overlays, chosen,
                         select, out)
    print(out.resolve())
    return 0


def refine_stage(args: argparse.Namespace, path: Path, recipe: Recipe, refine: Recipe,
                 first: Any, settings: dict[str, Any], overlays: tuple[Any, ...],
                 start: Path, select: Selection, out: Path) -> Path:
    """The recipe's ``[train.refine]`` stage in ``out/refine``, from the actor ``start``.

    Its ``--set`` settings, training-only task keys and DDPG settings are the first
    stage's with ``refine``'s over them; its plant, learner and seed are the first
    stage's. Its choice (``refine.select``, else the first stage's ``select``) is copied
    to ``out/policy.pt``. With ``--resume`` an unfinished stage is resumed.
    """
    from agent.checkpoint import CHECKPOINT_NAME
    from agent.config import DDPGConfig
    from agent.train import train

    folder = out / REFINE_DIR
    stage_settings = {**settings, **refine.settings}
    task = {**recipe.task, **refine.task}
    _, env_fn = scenario_env(path, args.time_limit, args.start_jitter, stage_settings,
                             overlays + (({"task": task},) if task else ()))
    resume = args.resume and (folder / CHECKPOINT_NAME).is_file()
    own = _run_config(folder) if resume else {}     # a resume repeats the stage's own
    ddpg = {f.name: getattr(first.ddpg, f.name) for f in fields(DDPGConfig)}
    ddpg.update({k: v for k, v in refine.ddpg.items() if getattr(args, f"ddpg_{k}") is None})
    ddpg.update({k: v for k, v in own.get("ddpg", {}).items()
                 if k in ddpg and getattr(args, f"ddpg_{k}", None) is None})
    config = replace(first, total_steps=args.refine_steps or own.get("total_steps")
                     or refine.steps,
                     eval_interval=own.get("eval_interval") or refine.eval_interval
                     or first.eval_interval,
                     keep_actors=True, init_policy=str(start),
                     init_checkpoint=str(out) if refine.critic == "first-stage" else None,
                     ddpg=DDPGConfig(**ddpg))
    _check_run_settings(folder, stage_settings, resume)
    words = [f"{config.total_steps} steps from {start.name}"
             + (" and the first stage's critic" if refine.critic == "first-stage" else "")]
    words += [f"task {k} = {v}" for k, v in refine.task.items()]
    words += [f"{k} = {v}" for k, v in {**refine.settings, **refine.ddpg}.items()]
    print(f"refinement stage: {', '.join(words)}")
    result = train(env_fn, config, folder, resume=resume)
    from .report import write_report

    write_report(folder)
    print(f"refined {path.stem}: best evaluation reward {result_best(result)}")
    stage_select = refine.select or select
    if args.select_episodes is not None and refine.select is not None:
        stage_select = replace(stage_select, episodes=args.select_episodes)
    _, select_env = scenario_env(path, args.time_limit, args.start_jitter, stage_settings,
                                 overlays)
    return choose_policy(folder, path, select_env, stage_select, POLICY_NAME, out, start)


def recipe_of(path: Path) -> Recipe:
    """The checked ``[train]`` table of the scenario file at ``path`` (empty: none)."""
    from cosim.errors import ConfigurationError
    from cosim.scenario import read_scenario

    try:
        table = read_scenario(path).train
    except (ConfigurationError, OSError) as exc:
        raise CliError(str(exc)) from None
    return Recipe.from_table(table, str(path))


def _overlays(args: argparse.Namespace, recipe: Recipe, path: Path) -> tuple[Any, ...]:
    """The plant and controller overlays: a flag's, else the recipe's (a file named there
    is found from the scenario's folder)."""
    out = []
    for kind in ("plant", "controller"):
        flag, own = getattr(args, kind, None), getattr(recipe, kind)
        if flag is not None:
            out.append(preset_overlay(kind, flag))
        elif own is not None:
            is_file = own.endswith((".toml", ".fmu")) or "/" in own
            out.append(preset_overlay(kind, str(path.parent / own) if is_file else own))
    return tuple(out)


def describe_recipe(recipe: Recipe, config: Any, select: Selection | None, plant: str,
                    refine: Recipe | None = None) -> str:
    """One line: what the run does (plant, steps, training-only task changes, DDPG
    settings that are not the paper's, the selection, ``refine``: the refinement stage
    that runs, if one does)."""
    words = [f"plant {plant}", f"{config.total_steps} steps"]
    words += [f"{k} = {v}" for k, v in recipe.settings.items()]
    words += [f"task {k} = {v}" for k, v in recipe.task.items()]
    words += [f"{k} = {v}" for k, v in recipe.ddpg.items()]
    if select is not None:
        seeds = select.seeds()
        words.append(f"then the last {select.last} kept actors ranked on seeds {seeds[0]}-"
                     f"{seeds[-1]}")
    if refine is not None:
        words.append(f"then a refinement stage of {refine.steps} steps from the choice")
    return ", ".join(words)


def choose_policy(run: Path, scenario: Path, env_fn: Any, select: Selection,
                  name: str = POLICY_NAME, into: Path | None = None,
                  start: Path | None = None) -> Path:
    """Rank the run's last kept actors on ``select``'s seeds; copy the first to
    ``INTO/name`` (``into`` defaults to ``run``; atomically) and return its path.

    ``start``: the actor the run started from (a refinement stage's), ranked with them
    as step :data:`START_STEP` and first among equals, so that the stage's choice is
    never worse than its start on these seeds.
    """
    from .selection import kept_actors, rank_kept_actors

    actors = kept_actors(run)[-select.last:]
    if not actors:
        raise CliError(f"{run} holds no kept actors (actor_step_*.pt) to choose from")
    if start is not None:
        actors = [(START_STEP, start), *actors]
    table = rank_kept_actors(run, scenario, env_fn, actors, select.seeds(),
                             select.drift_limit, select.rank_by)
    best = table["ranking"][0]
    target = (run if into is None else into) / name
    write_atomic(target, Path(best["actor"]).read_bytes())
    chosen = "the start, unchanged" if best["step"] == START_STEP else f"step {best['step']}"
    print(f"chosen: {chosen} -> {target}")
    return target


SETTINGS_NAME = "settings.json"
"""The run folder's record of the ``--set`` settings it was trained with."""


def _check_run_settings(out: Path, settings: dict[str, Any], resume: bool) -> None:
    """Write the run's ``--set`` settings; on a resume, refuse settings that differ.

    A run folder without the file was trained before ``--set`` existed, without any.
    """
    from agent.checkpoint import CHECKPOINT_NAME, SB3_CHECKPOINT_NAME

    record = out / SETTINGS_NAME
    trained = (out / CHECKPOINT_NAME).is_file() or (out / SB3_CHECKPOINT_NAME).is_file()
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


def _collector_settings(args: argparse.Namespace, own: Callable[[str], Any]
                        ) -> dict[str, Any]:
    """TrainConfig's collector fields from ``--collectors`` and ``--ray`` (else the run's)."""
    collectors = args.collectors if args.collectors is not None else int(own("collectors"))
    if collectors < 1:
        raise CliError(f"--collectors must be >= 1, got {collectors}")
    if args.ray is not None:
        if collectors < 2:
            raise CliError("--ray runs the collectors as Ray actors: give --collectors 2 or "
                           "more")
        from agent.parallel import import_ray

        import_ray()       # a one-line error now, not after the run has started
        return {"collectors": collectors, "collector_backend": "ray",
                "ray_address": None if args.ray == "local" else args.ray}
    if args.collectors is None:      # the run's own back-end on a resume
        return {"collectors": collectors, "collector_backend": own("collector_backend"),
                "ray_address": own("ray_address")}
    return {"collectors": collectors, "collector_backend": "process", "ray_address": None}


def _new_run_folder(name: str) -> Path:
    """A new, time-stamped run folder under TRAIN_OUT (as every result folder is)."""
    from .results import make_run_folder

    return make_run_folder(Path(TRAIN_OUT), f"train-{name}")


def _run_config(out: Path) -> dict[str, Any]:
    """The run's own configuration (``out``/config.json, TrainConfig.to_dict()); {} if
    unreadable. What a resume must repeat, so it takes it from the run unless given."""
    try:
        config = json.loads((out / "config.json").read_text())
    except (OSError, ValueError):
        return {}
    return config if isinstance(config, dict) and isinstance(config.get("ddpg"), dict) else {}


def result_best(result: Any) -> str:
    value = getattr(result, "best_eval_reward", None)
    return "n/a" if value is None else f"{value:.3f}"
