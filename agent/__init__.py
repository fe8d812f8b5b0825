"""Learning layer: DDPG over any gymnasium env, and the Laelaps env.

Imports :mod:`cosim` only (plus torch, numpy, gymnasium); the robot reaches it through
a scenario or an env factory. The public names are imported lazily from their modules.
Importing the package registers the shipped tasks with gymnasium
(``gymnasium.make("laelaps/RampUp10-v0", plant="minimal")``, :mod:`agent.registration`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from .registration import register_envs

register_envs()

if TYPE_CHECKING:  # pragma: no cover
    from .checkpoint import CheckpointError, Policy, export_policy, load_policy
    from .ddpg import DDPG, DDPGConfig
    from .env import LaelapsEnv
    from .train import TrainConfig, TrainResult, UnitActions, gym_env_factory, train

#: The public names, imported from their modules on first use, so that the light modules
#: (agent.cards, agent.resources, agent.registration, agent.task) load without torch.
_LAZY = {"CheckpointError": ".checkpoint", "Policy": ".checkpoint",
         "export_policy": ".checkpoint", "load_policy": ".checkpoint", "DDPG": ".ddpg",
         "DDPGConfig": ".config", "LaelapsEnv": ".env", "TrainConfig": ".config",
         "TrainResult": ".train", "UnitActions": ".train", "gym_env_factory": ".train",
         "train": ".train"}

__all__ = [
    "DDPG", "CheckpointError", "DDPGConfig", "LaelapsEnv", "Policy", "TrainConfig",
    "TrainResult", "UnitActions", "export_policy", "gym_env_factory", "load_policy",
    "register_envs", "train",
]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        module = importlib.import_module(_LAZY[name], __name__)
        # bind every public name of that module now: importing agent.train binds the
        # submodule as ``agent.train``, which the function of that name must replace
        for other, where in _LAZY.items():
            if where == _LAZY[name]:
                globals()[other] = getattr(module, other)
        return globals()[name]
    raise AttributeError(f"module 'agent' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
