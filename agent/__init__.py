"""Learning layer: DDPG over any gymnasium env, and the Laelaps env.

Imports :mod:`cosim` only (plus torch, numpy, gymnasium); the robot reaches it through
a scenario or an env factory. ``LaelapsEnv`` is imported lazily from :mod:`agent.env`.
Importing the package registers the shipped tasks with gymnasium
(``gymnasium.make("laelaps/RampUp10-v0", plant="minimal")``, :mod:`agent.registration`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from .checkpoint import CheckpointError, Policy, export_policy, load_policy
from .ddpg import DDPG, DDPGConfig
from .registration import register_envs
from .train import TrainConfig, TrainResult, UnitActions, gym_env_factory, train

register_envs()

if TYPE_CHECKING:  # pragma: no cover
    from .env import LaelapsEnv

__all__ = [
    "DDPG", "CheckpointError", "DDPGConfig", "LaelapsEnv", "Policy", "TrainConfig",
    "TrainResult", "UnitActions", "export_policy", "gym_env_factory", "load_policy",
    "register_envs", "train",
]


def __getattr__(name: str) -> Any:
    if name == "LaelapsEnv":
        from .env import LaelapsEnv

        globals()[name] = LaelapsEnv
        return LaelapsEnv
    raise AttributeError(f"module 'agent' has no attribute {name!r}")
