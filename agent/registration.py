"""Gymnasium ids of the shipped slope tasks, registered when :mod:`agent` is imported.

======================== ========================== =====================
id                       scenario                   slope
======================== ========================== =====================
``laelaps/RampUp10-v0``    ``scenarios/ramp_up_10``     10 deg up
``laelaps/RampDown10-v0``  ``scenarios/ramp_down_10``   10 deg down
``laelaps/RampUp15-v0``    ``scenarios/ramp_up_15``     15 deg up
``laelaps/RampDown15-v0``  ``scenarios/ramp_down_15``   15 deg down
======================== ========================== =====================

``gymnasium.make(id, plant="minimal")`` applies the plant preset
``scenarios/plants/minimal.toml`` as an overlay (``"exudyn"``, ``"exudyn-full"``: the
others; default: the scenario's own plant, the reduced Exudyn robot); any other keyword
goes to :class:`agent.env.LaelapsEnv` (``overlays``, ``settings``, ``config`` or single
:class:`agent.env.EnvConfig` fields such as ``time_limit=5.0``)::

    import agent, gymnasium
    env = gymnasium.make("laelaps/RampUp10-v0", plant="minimal", time_limit=10.0)

Without importing :mod:`agent` first, gymnasium imports it from the id's module prefix:
``gymnasium.make("agent:laelaps/RampUp10-v0")``. The episode's own time limit truncates
it (``max_episode_steps`` is not set).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import gymnasium as gym

from .resources import scenario_path

if TYPE_CHECKING:  # pragma: no cover
    from .env import LaelapsEnv

#: The registered ids and the scenario stems they make.
TASKS = {
    "laelaps/RampUp10-v0": "ramp_up_10",
    "laelaps/RampDown10-v0": "ramp_down_10",
    "laelaps/RampUp15-v0": "ramp_up_15",
    "laelaps/RampDown15-v0": "ramp_down_15",
}
#: The plant presets ``plant=`` names (``scenarios/plants/<name>.toml``).
PLANTS = ("minimal", "exudyn", "exudyn-full")


def make_env(task: str, plant: str | None = None,
             overlays: Sequence[str | Path | Mapping[str, Any]] = (),
             **kwargs: Any) -> LaelapsEnv:
    """The env of a shipped task, optionally on a plant preset (the ids' entry point).

    Parameters
    ----------
    task : str
        Scenario stem, e.g. ``"ramp_up_10"`` (:func:`agent.resources.scenario_path`).
    plant : str, optional
        A plant preset from :data:`PLANTS`, merged over the scenario before
        ``overlays``. None: the scenario's plant.
    overlays : sequence of path or mapping
        Further overlays (:class:`agent.env.LaelapsEnv`).
    **kwargs
        Passed to :class:`agent.env.LaelapsEnv` (``settings``, ``config``, ``randomize``
        or :class:`agent.env.EnvConfig` fields, e.g. ``time_limit`` in s).

    Returns
    -------
    LaelapsEnv
        The environment, its settings the scenario's task
        (:meth:`agent.env.EnvConfig.from_scenario`) unless overridden.

    Raises
    ------
    ValueError
        An unknown plant preset.
    """
    from .env import LaelapsEnv

    presets: tuple[Path, ...] = ()
    if plant is not None:
        if plant not in PLANTS:
            raise ValueError(f"plant must be one of {', '.join(PLANTS)} (a preset in "
                             f"scenarios/plants/), got {plant!r}")
        presets = (scenario_path(f"plants/{plant}"),)
    return LaelapsEnv(scenario=scenario_path(task), overlays=(*presets, *overlays), **kwargs)


def register_envs() -> None:
    """Register :data:`TASKS` with gymnasium (ids already registered are left as they are)."""
    for env_id, task in TASKS.items():
        if env_id not in gym.registry:
            gym.register(env_id, entry_point="agent.registration:make_env",
                         kwargs={"task": task})
