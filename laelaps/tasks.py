"""A scenario's learning task, for the commands that train and evaluate on it.

:func:`scenario_env` reads a scenario (with its overlays and ``--set`` settings) into the
scenario and a picklable env factory; the rest checks the options an evaluation of the
task takes, and finds the task a policy's card names.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import laelaps_data

from .options import CliError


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


def start_count(scenario: Any, start_jitter: float) -> int:
    """Distinct starts of the scenario's task at ``start_jitter`` s (``agent.env.start_count``)."""
    from agent.env import start_count as count

    return count(start_jitter, scenario.step_size)


def check_all_starts(config: Any, option: str = "--episodes all") -> None:
    """Refuse the every-start evaluation of a task that randomises more than the start:
    its episodes of one start differ, so one from each is not the exact rate."""
    drawn = [name for name, _, _ in config.randomize_parameters]
    drawn += [f"the start {name}" for name, _, _ in config.start_offsets]
    if config.latency_range[0] != config.latency_range[1]:
        drawn.append("the sensor latency")
    if any(std > 0 for _, std in config.obs_noise):
        drawn.append("the sensor noise")
    if drawn:
        raise CliError(f"{option}: this task also randomises {', '.join(drawn)} per episode, "
                       f"so one episode from each start is not its exact rate; expected a "
                       f"number of seeded episodes")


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
    try:
        return laelaps_data.scenario_path(card.task)
    except (FileNotFoundError, ValueError):
        expected = laelaps_data.scenarios_dir() / f"{card.task}.toml"
        raise CliError(f"policy {policy_name}: its task {card.task!r} is not a scenario of "
                       f"this project (expected {expected})") from None
