"""The settings of the algorithm and of the training loop, with the paper's defaults.

Plain dataclasses (no torch), so that the command line can build its options from the
fields and their defaults without loading the learning stack; :mod:`agent.ddpg` and
:mod:`agent.train` use them.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields
from typing import Any

import numpy as np

from cosim.errors import ConfigurationError

NOISE_KINDS = ("ou", "gaussian")
WARMUP_ACTIONS = ("policy", "uniform")
COLLECTOR_BACKENDS = ("process", "ray")


@dataclass(frozen=True)
class DDPGConfig:
    """Settings of the algorithm; the defaults are the paper's.

    Parameters
    ----------
    hidden : tuple of int
        Sizes of the two hidden layers of actor and critic (500, 400).
    actor_lr, critic_lr : float
        Adam learning rates (1e-4 both).
    gamma : float
        Discount factor per agent step (0.99).
    batch_size : int
        Transitions per gradient step (128).
    buffer_size : int
        Replay capacity in transitions (10 000); the oldest are overwritten.
    warmup : int
        Transitions stored before the first gradient step (300).
    tau : float
        Soft target update rate (0.001).
    noise : str
        ``"ou"`` (Ornstein-Uhlenbeck, the paper's) or ``"gaussian"`` (uncorrelated).
    ou_theta, ou_sigma, ou_mu : float
        Mean reversion rate, scale and mean of the OU process, in action units
        (0.15, 0.2, 0.0); for ``"gaussian"`` the standard deviation is ``ou_sigma``.
    ou_dt : float
        Time increment of the discretised OU process (1.0, i.e. per agent step).
    warmup_actions : str
        What is done during the warm-up: ``"policy"`` (the noisy actor, as the reference
        implementation) or ``"uniform"`` (uniform random actions in [-1, 1]).
    updates_per_step : int
        Gradient steps per environment step (1).
    actor_delay : int
        Gradient steps of the critic alone before the actor's first step (0, the paper's).
        For training that starts from a trained actor: the new critic is fitted to that
        actor's transitions before its gradient may move the actor.
    seed : int
        Seed of the network initialisation, the noise and the replay sampling.
    """

    hidden: tuple[int, int] = (500, 400)
    actor_lr: float = 1e-4
    critic_lr: float = 1e-4
    gamma: float = 0.99
    batch_size: int = 128
    buffer_size: int = 10_000
    warmup: int = 300
    tau: float = 0.001
    noise: str = "ou"
    ou_theta: float = 0.15
    ou_sigma: float = 0.2
    ou_mu: float = 0.0
    ou_dt: float = 1.0
    warmup_actions: str = "policy"
    updates_per_step: int = 1
    actor_delay: int = 0
    seed: int = 0

    def __post_init__(self) -> None:
        object.__setattr__(self, "hidden", tuple(int(h) for h in self.hidden))
        if len(self.hidden) != 2 or min(self.hidden) < 1:
            raise ConfigurationError(
                f"DDPGConfig.hidden must be two positive layer sizes, got {self.hidden}"
            )
        for name in ("actor_lr", "critic_lr", "tau", "ou_dt"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ConfigurationError(f"DDPGConfig.{name} must be > 0, got {value}")
        for name in ("ou_theta", "ou_sigma"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise ConfigurationError(f"DDPGConfig.{name} must be >= 0, got {value}")
        if not 0.0 < self.tau <= 1.0:
            raise ConfigurationError(f"DDPGConfig.tau must be in (0, 1], got {self.tau}")
        if not 0.0 <= self.gamma <= 1.0:
            raise ConfigurationError(f"DDPGConfig.gamma must be in [0, 1], got {self.gamma}")
        for name in ("batch_size", "buffer_size", "updates_per_step"):
            if int(getattr(self, name)) < 1:
                raise ConfigurationError(
                    f"DDPGConfig.{name} must be >= 1, got {getattr(self, name)}"
                )
        if int(self.actor_delay) < 0:
            raise ConfigurationError(
                f"DDPGConfig.actor_delay must be >= 0, got {self.actor_delay}")
        if self.batch_size > self.buffer_size:
            raise ConfigurationError(
                f"DDPGConfig.batch_size {self.batch_size} exceeds buffer_size {self.buffer_size}"
            )
        if not 0 <= self.warmup <= self.buffer_size:
            raise ConfigurationError(
                f"DDPGConfig.warmup must be in [0, buffer_size={self.buffer_size}], "
                f"got {self.warmup}"
            )
        if self.ou_sigma < 0 or self.ou_theta < 0:
            raise ConfigurationError("DDPGConfig.ou_sigma and ou_theta must be >= 0")
        if self.noise not in NOISE_KINDS:
            raise ConfigurationError(
                f"DDPGConfig.noise must be one of {NOISE_KINDS}, got {self.noise!r}"
            )
        if self.warmup_actions not in WARMUP_ACTIONS:
            raise ConfigurationError(
                f"DDPGConfig.warmup_actions must be one of {WARMUP_ACTIONS}, "
                f"got {self.warmup_actions!r}"
            )

    def to_dict(self) -> dict[str, Any]:
        """Plain-type dictionary (lists for tuples), for JSON and checkpoints."""
        d = asdict(self)
        d["hidden"] = list(self.hidden)
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> DDPGConfig:
        """Inverse of :meth:`to_dict`; unknown keys raise a clear error."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(d) - known)
        if unknown:
            raise ConfigurationError(f"DDPGConfig has no setting(s) {unknown}")
        return cls(**d)


@dataclass(frozen=True)
class TrainConfig:
    """Settings of the training loop (the algorithm's are in ``ddpg``).

    Parameters
    ----------
    total_steps : int
        Agent steps to train for (5000: the paper converged after about 2500 up the
        ramp and 4000 down it).
    eval_interval : int
        Agent steps between evaluations and checkpoints (500, as the paper).
    eval_episodes : int
        Deterministic episodes per evaluation (2, as the paper).
    eval_seed : int
        Seed of the first evaluation episode; episode ``i`` uses ``eval_seed + i`` at
        every evaluation, so evaluations compare policies on the same starts.
    parallel_eval : bool
        Evaluate in a second process while training continues (default True). Needs a
        picklable ``env_fn``; the training itself is identical either way.
    progress : bool or None
        Progress bar on stderr; ``None``: only when stderr is a terminal.
    tensorboard : bool
        Write TensorBoard scalars besides the CSV.
    save_env_state : bool
        Try to pickle the training env into checkpoints, for a bit-exact resume
        mid-episode (skipped silently when the env cannot be pickled or exceeds 32 MiB).
    keep_actors : bool
        Also keep the actor of every evaluation, as ``actor_step_NNNNNN.pt`` (step number),
        to choose the shipped policy afterwards on more episodes than the evaluations ran.
    init_policy : str or None
        Policy file (``laelaps evaluate``'s format) whose weights the actor and its
        target start from, instead of a random initialisation: training that refines a
        trained actor (pair it with ``ddpg.actor_delay``). Hidden and action sizes must
        match; a policy that observes fewer values than the env (by name) gets
        zero-weight inputs for the others (:mod:`agent.warmstart`).
    init_checkpoint : str or None
        Training checkpoint (or a run folder holding one) whose actor, critic and targets
        the networks start from; the replay buffer, optimisers, noise and counters start
        fresh. For a task that differs from the checkpoint's (another reward, more
        observed values, which get zero-weight inputs as with ``init_policy``). Given
        with ``init_policy``: the critic and its target from the checkpoint, the actor
        and its target from the policy (refine a chosen actor of a run with that run's
        trained critic).
    collectors : int
        Environments stepped together to collect experience (default 1). With 2 or more
        they run in other processes (``collector_backend``) while the learner's gradient
        updates run here; every transition is stored and gets ``ddpg.updates_per_step``
        updates, as with one. A run then ends at the first multiple of ``collectors``
        at or past ``total_steps``, and a resume starts fresh episodes.
    collector_backend : {"process", "ray"}
        Where the collectors run: spawned local processes (gymnasium's
        ``AsyncVectorEnv``) or Ray actors.
    ray_address : str or None
        The Ray cluster the collectors join (``auto``, ``ray://host:10001``); None
        starts a local one for the run.
    ddpg : DDPGConfig
        The algorithm's settings (the paper's defaults).
    """

    total_steps: int = 5_000
    eval_interval: int = 500
    eval_episodes: int = 2
    eval_seed: int = 1_000_000
    parallel_eval: bool = True
    progress: bool | None = None
    tensorboard: bool = True
    save_env_state: bool = True
    keep_actors: bool = False
    init_policy: str | None = None
    init_checkpoint: str | None = None
    collectors: int = 1
    collector_backend: str = "process"
    ray_address: str | None = None
    ddpg: DDPGConfig = field(default_factory=DDPGConfig)

    def __post_init__(self) -> None:
        if isinstance(self.ddpg, dict):
            object.__setattr__(self, "ddpg", DDPGConfig.from_dict(self.ddpg))
        if self.collector_backend not in COLLECTOR_BACKENDS:
            raise ConfigurationError(
                f"TrainConfig.collector_backend must be one of {COLLECTOR_BACKENDS}, got "
                f"{self.collector_backend!r}"
            )
        for name in ("total_steps", "eval_interval", "eval_episodes", "collectors"):
            if int(getattr(self, name)) < 1:
                raise ConfigurationError(
                    f"TrainConfig.{name} must be >= 1, got {getattr(self, name)}"
                )

    def to_dict(self) -> dict[str, Any]:
        """Plain-type dictionary, for JSON and checkpoints."""
        d = asdict(self)
        d["ddpg"] = self.ddpg.to_dict()
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> TrainConfig:
        """Inverse of :meth:`to_dict`; unknown keys raise a clear error."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(d) - known)
        if unknown:
            raise ConfigurationError(f"TrainConfig has no setting(s) {unknown}")
        return cls(**d)
