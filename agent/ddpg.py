"""Deep Deterministic Policy Gradient (Lillicrap et al. 2016), as the Laelaps II paper uses it.

One reading of this file shows the whole algorithm:

1. :class:`Actor` ``mu(s)``: obs -> 500 -> 400 -> act, ReLU, ``tanh`` output in [-1, 1].
2. :class:`Critic` ``Q(s, a)``: obs -> 500, then the action is joined, -> 400 -> 1.
3. :class:`OUNoise` (Ornstein-Uhlenbeck, theta 0.15, sigma 0.2) or :class:`GaussianNoise`
   is added to ``mu(s)``; the sum is clipped to [-1, 1] *before* it is stored.
4. :class:`ReplayBuffer` of 10 000 transitions ``(s, a, r, s', terminated)``, sampled
   uniformly in mini-batches of 128 once 300 transitions (the warm-up) are stored.
5. :meth:`DDPG.update`, one gradient step per environment step:

   - critic: minimise ``(Q(s, a) - y)^2`` with
     ``y = r + gamma * (1 - terminated) * Q'(s', mu'(s'))``; a *truncated* episode (time
     limit) is not terminal, so its last transition bootstraps from ``s'``;
   - actor: minimise ``-Q(s, mu(s))``;
   - targets: ``theta' <- tau * theta + (1 - tau) * theta'`` (:func:`soft_update`).

Every setting is a field of :class:`agent.config.DDPGConfig`, whose defaults are the
paper's and its reference implementation's (https://github.com/mastns/Laelaps2_DDPG).
All randomness (network initialisation, noise, replay sampling) comes from the seed, so
a run is reproducible bit for bit on one CPU thread.
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
import torch
from torch import nn

from cosim.errors import ConfigurationError

from .config import DDPGConfig


# ---------------------------------------------------------------------------- networks
class Actor(nn.Module):
    """Deterministic policy ``mu(s)``: obs -> h1 -> h2 -> act, ReLU, tanh output in [-1, 1]."""

    def __init__(self, obs_dim: int, act_dim: int, hidden: tuple[int, int] = (500, 400)):
        super().__init__()
        self.obs_dim, self.act_dim, self.hidden = int(obs_dim), int(act_dim), tuple(hidden)
        self.net = nn.Sequential(
            nn.Linear(obs_dim, hidden[0]), nn.ReLU(),
            nn.Linear(hidden[0], hidden[1]), nn.ReLU(),
            nn.Linear(hidden[1], act_dim), nn.Tanh(),
        )

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.net(obs)


class Critic(nn.Module):
    """Action value ``Q(s, a)``: obs -> h1 (ReLU); [h1, a] -> h2 (ReLU) -> 1."""

    def __init__(self, obs_dim: int, act_dim: int, hidden: tuple[int, int] = (500, 400)):
        super().__init__()
        self.obs_layer = nn.Sequential(nn.Linear(obs_dim, hidden[0]), nn.ReLU())
        self.out = nn.Sequential(
            nn.Linear(hidden[0] + act_dim, hidden[1]), nn.ReLU(), nn.Linear(hidden[1], 1),
        )

    def forward(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        return self.out(torch.cat([self.obs_layer(obs), action], dim=-1)).squeeze(-1)


@torch.no_grad()
def soft_update(target: nn.Module, source: nn.Module, tau: float) -> None:
    """Polyak averaging ``target <- tau * source + (1 - tau) * target``, in place."""
    for t, s in zip(target.parameters(), source.parameters(), strict=True):
        t.mul_(1.0 - tau).add_(s, alpha=tau)


# ---------------------------------------------------------------------------- noise
class OUNoise:
    """Ornstein-Uhlenbeck process ``dx = theta (mu - x) dt + sigma sqrt(dt) N(0, 1)``.

    Temporally correlated exploration noise, one independent process per action
    dimension; it starts at ``mu`` and is reset to ``mu`` at each episode start. Its
    stationary standard deviation is ``sigma / sqrt(theta (2 - theta dt))`` (for the
    discretised process), 0.2 / sqrt(0.2775) = 0.38 with the paper's settings.
    """

    def __init__(self, size: int, rng: np.random.Generator, theta: float = 0.15,
                 sigma: float = 0.2, mu: float = 0.0, dt: float = 1.0) -> None:
        self.size, self.rng = int(size), rng
        self.theta, self.sigma, self.mu, self.dt = theta, sigma, mu, dt
        self.x = np.full(self.size, mu, dtype=np.float64)

    def reset(self) -> None:
        """Put the process back at its mean (start of an episode)."""
        self.x = np.full(self.size, self.mu, dtype=np.float64)

    def sample(self) -> np.ndarray:
        """Advance the process by ``dt`` and return its new value."""
        dx = self.theta * (self.mu - self.x) * self.dt
        dx = dx + self.sigma * np.sqrt(self.dt) * self.rng.standard_normal(self.size)
        self.x = self.x + dx
        return self.x.copy()

    def state_dict(self) -> dict[str, Any]:
        return {"x": self.x.tolist()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.x = np.asarray(state["x"], dtype=np.float64).reshape(self.size)


class GaussianNoise(OUNoise):
    """Uncorrelated ``N(mu, sigma^2)`` noise with the same interface as :class:`OUNoise`."""

    def sample(self) -> np.ndarray:
        self.x = self.mu + self.sigma * self.rng.standard_normal(self.size)
        return self.x.copy()


# ---------------------------------------------------------------------------- replay
class ReplayBuffer:
    """Ring buffer of transitions ``(s, a, r, s', terminated)`` in float32 arrays.

    ``terminated`` is 1.0 only when the episode ended in a terminal state (a fall, the
    goal); a time-limit truncation is stored as 0.0 so that its target bootstraps.
    """

    def __init__(self, capacity: int, obs_dim: int, act_dim: int) -> None:
        self.capacity, self.obs_dim, self.act_dim = int(capacity), int(obs_dim), int(act_dim)
        self.obs = np.zeros((self.capacity, obs_dim), dtype=np.float32)
        self.action = np.zeros((self.capacity, act_dim), dtype=np.float32)
        self.reward = np.zeros(self.capacity, dtype=np.float32)
        self.next_obs = np.zeros((self.capacity, obs_dim), dtype=np.float32)
        self.terminated = np.zeros(self.capacity, dtype=np.float32)
        self.pos = 0      # where the next transition goes
        self.size = 0     # number of valid transitions

    def __len__(self) -> int:
        return self.size

    def add(self, obs: np.ndarray, action: np.ndarray, reward: float, next_obs: np.ndarray,
            terminated: bool) -> None:
        """Store one transition, overwriting the oldest once full."""
        i = self.pos
        self.obs[i], self.action[i], self.reward[i] = obs, action, reward
        self.next_obs[i], self.terminated[i] = next_obs, float(terminated)
        self.pos = (i + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def sample(self, batch_size: int, rng: np.random.Generator) -> dict[str, torch.Tensor]:
        """A uniformly drawn mini-batch (with replacement), as float32 tensors."""
        idx = rng.integers(0, self.size, size=batch_size)
        return {k: torch.from_numpy(getattr(self, k)[idx])
                for k in ("obs", "action", "reward", "next_obs", "terminated")}

    def state_dict(self) -> dict[str, Any]:
        """Only the valid part, as tensors (loadable with ``torch.load(weights_only=True)``)."""
        n = self.size
        d: dict[str, Any] = {"capacity": self.capacity, "pos": self.pos, "size": n}
        for k in ("obs", "action", "reward", "next_obs", "terminated"):
            d[k] = torch.from_numpy(getattr(self, k)[:n].copy())
        return d

    def load_state_dict(self, d: dict[str, Any]) -> None:
        if int(d["capacity"]) != self.capacity:
            raise ConfigurationError(
                f"replay buffer capacity {d['capacity']} in the checkpoint, "
                f"{self.capacity} in this run"
            )
        n = int(d["size"])
        for k in ("obs", "action", "reward", "next_obs", "terminated"):
            arr = getattr(self, k)
            src = d[k].numpy()
            if src.shape[0] != n or src.shape[1:] != arr.shape[1:]:
                raise ConfigurationError(
                    f"replay buffer field {k!r} has shape {tuple(src.shape)}, "
                    f"expected ({n}, {', '.join(map(str, arr.shape[1:]))})"
                )
            arr[:] = 0
            arr[:n] = src
        self.pos, self.size = int(d["pos"]), n


# ---------------------------------------------------------------------------- agent
class DDPG:
    """The DDPG agent: networks, targets, optimisers, noise and replay.

    Parameters
    ----------
    obs_dim : int
        Length of the observation vector.
    act_dim : int
        Length of the action vector; actions live in [-1, 1] (the env maps them).
    config : DDPGConfig, optional
        Settings; the paper's defaults when omitted.

    Examples
    --------
    >>> agent = DDPG(3, 1, DDPGConfig(hidden=(32, 32), seed=1))
    >>> a = agent.act(np.zeros(3, np.float32), explore=True)       # noisy, clipped
    >>> agent.observe(np.zeros(3), a, -1.0, np.ones(3), terminated=False)
    """

    def __init__(self, obs_dim: int, act_dim: int, config: DDPGConfig | None = None) -> None:
        if int(obs_dim) < 1 or int(act_dim) < 1:
            raise ConfigurationError(
                f"DDPG needs obs_dim >= 1 and act_dim >= 1, got {obs_dim}, {act_dim}"
            )
        self.config = cfg = config or DDPGConfig()
        self.obs_dim, self.act_dim = int(obs_dim), int(act_dim)
        torch.manual_seed(cfg.seed)
        self.actor = Actor(obs_dim, act_dim, cfg.hidden)
        self.critic = Critic(obs_dim, act_dim, cfg.hidden)
        self.actor_target = copy.deepcopy(self.actor)
        self.critic_target = copy.deepcopy(self.critic)
        for p in (*self.actor_target.parameters(), *self.critic_target.parameters()):
            p.requires_grad_(False)
        self.actor_opt = torch.optim.Adam(self.actor.parameters(), lr=cfg.actor_lr)
        self.critic_opt = torch.optim.Adam(self.critic.parameters(), lr=cfg.critic_lr)
        self.rng = np.random.Generator(np.random.PCG64(cfg.seed))
        #: One exploration-noise process per collecting environment (see use_collectors).
        self.noises = [self._new_noise()]
        self.buffer = ReplayBuffer(cfg.buffer_size, obs_dim, act_dim)
        self.updates = 0

    def _new_noise(self) -> OUNoise:
        cfg = self.config
        noise_cls = OUNoise if cfg.noise == "ou" else GaussianNoise
        return noise_cls(self.act_dim, self.rng, cfg.ou_theta, cfg.ou_sigma, cfg.ou_mu,
                         cfg.ou_dt)

    @property
    def noise(self) -> OUNoise:
        """The exploration noise of the first (or only) collecting environment."""
        return self.noises[0]

    def use_collectors(self, n: int) -> None:
        """Keep one noise process per environment of ``n`` stepped together.

        Each environment's episodes get their own temporally correlated noise; new
        processes start at the mean and draw from the agent's one random stream.
        """
        while len(self.noises) < n:
            self.noises.append(self._new_noise())
        del self.noises[n:]

    # -------------------------------------------------------------- acting
    @torch.no_grad()
    def act(self, obs: np.ndarray, explore: bool = False, collector: int = 0) -> np.ndarray:
        """Action in [-1, 1] for one observation.

        ``explore=True`` adds the exploration noise of environment ``collector`` (or,
        during the warm-up with ``warmup_actions="uniform"``, draws a uniform action) and
        clips to [-1, 1].
        """
        obs = np.asarray(obs, dtype=np.float32).reshape(self.obs_dim)
        if explore and self.config.warmup_actions == "uniform" and not self.ready:
            return self.rng.uniform(-1.0, 1.0, self.act_dim).astype(np.float32)
        action = self.actor(torch.from_numpy(obs)).numpy().astype(np.float64)
        if explore:
            action = action + self.noises[collector].sample()
        return np.clip(action, -1.0, 1.0).astype(np.float32)

    def begin_episode(self, collector: int = 0) -> None:
        """Reset the exploration noise of environment ``collector`` at its episode's start."""
        self.noises[collector].reset()

    def observe(self, obs: np.ndarray, action: np.ndarray, reward: float,
                next_obs: np.ndarray, terminated: bool) -> None:
        """Store one transition; ``action`` is clipped to [-1, 1] here too."""
        action = np.clip(np.asarray(action, dtype=np.float32).reshape(self.act_dim), -1.0, 1.0)
        self.buffer.add(np.asarray(obs, np.float32).reshape(self.obs_dim), action,
                        float(reward), np.asarray(next_obs, np.float32).reshape(self.obs_dim),
                        bool(terminated))

    @property
    def ready(self) -> bool:
        """True once the warm-up transitions are stored (gradient steps may begin)."""
        return len(self.buffer) >= max(self.config.warmup, self.config.batch_size)

    # -------------------------------------------------------------- learning
    def critic_target_values(self, batch: dict[str, torch.Tensor]) -> torch.Tensor:
        """Bellman targets ``y = r + gamma (1 - terminated) Q'(s', mu'(s'))``."""
        with torch.no_grad():
            q_next = self.critic_target(batch["next_obs"], self.actor_target(batch["next_obs"]))
            return batch["reward"] + self.config.gamma * (1.0 - batch["terminated"]) * q_next

    def update(self, batch: dict[str, torch.Tensor] | None = None) -> dict[str, float]:
        """One gradient step of critic and actor, then the soft target update.

        The actor's step is skipped for the first ``actor_delay`` updates.

        Parameters
        ----------
        batch : dict of tensors, optional
            A mini-batch as :meth:`ReplayBuffer.sample` returns it; drawn from the replay
            buffer when omitted.

        Returns
        -------
        dict
            ``critic_loss`` (mean squared Bellman error before the step), ``actor_loss``
            (``-mean Q(s, mu(s))``) and ``q_mean`` (mean ``Q(s, a)`` of the batch).
        """
        if batch is None:
            batch = self.buffer.sample(self.config.batch_size, self.rng)
        y = self.critic_target_values(batch)
        q = self.critic(batch["obs"], batch["action"])
        critic_loss = torch.mean((q - y) ** 2)
        self.critic_opt.zero_grad()
        critic_loss.backward()
        self.critic_opt.step()

        actor_loss = -self.critic(batch["obs"], self.actor(batch["obs"])).mean()
        if self.updates >= self.config.actor_delay:
            self.actor_opt.zero_grad()
            actor_loss.backward()
            self.actor_opt.step()

        soft_update(self.critic_target, self.critic, self.config.tau)
        soft_update(self.actor_target, self.actor, self.config.tau)
        self.updates += 1
        loss = float(critic_loss.detach())
        if not np.isfinite(loss):
            raise FloatingPointError(
                f"DDPG critic loss became {loss} at update {self.updates}; lower the learning "
                "rates or check the rewards and observations for NaN/inf"
            )
        return {"critic_loss": loss, "actor_loss": float(actor_loss.detach()),
                "q_mean": float(q.detach().mean())}

    def step(self) -> dict[str, float] | None:
        """The per-environment-step learning: ``updates_per_step`` updates once ready."""
        if not self.ready:
            return None
        out: dict[str, float] = {}
        for _ in range(self.config.updates_per_step):
            out = self.update()
        return out

    # -------------------------------------------------------------- state
    def state_dict(self) -> dict[str, Any]:
        """Everything needed to continue learning exactly (a deep copy: nothing is shared)."""
        return copy.deepcopy({
            "obs_dim": self.obs_dim, "act_dim": self.act_dim,
            "config": self.config.to_dict(),
            "actor": self.actor.state_dict(), "critic": self.critic.state_dict(),
            "actor_target": self.actor_target.state_dict(),
            "critic_target": self.critic_target.state_dict(),
            "actor_opt": self.actor_opt.state_dict(), "critic_opt": self.critic_opt.state_dict(),
            "buffer": self.buffer.state_dict(), "noise": self.noise.state_dict(),
            "more_noises": [n.state_dict() for n in self.noises[1:]],
            "rng": self.rng.bit_generator.state, "updates": self.updates,
        })

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore :meth:`state_dict`; shapes must match this agent's."""
        if (int(state["obs_dim"]), int(state["act_dim"])) != (self.obs_dim, self.act_dim):
            raise ConfigurationError(
                f"agent state is for obs_dim {state['obs_dim']}, act_dim {state['act_dim']}; "
                f"this agent has {self.obs_dim}, {self.act_dim}"
            )
        for name in ("actor", "critic", "actor_target", "critic_target"):
            getattr(self, name).load_state_dict(state[name])
        self.actor_opt.load_state_dict(state["actor_opt"])
        self.critic_opt.load_state_dict(state["critic_opt"])
        self.buffer.load_state_dict(state["buffer"])
        self.noise.load_state_dict(state["noise"])
        more = state.get("more_noises", [])
        self.use_collectors(1 + len(more))
        for noise, saved in zip(self.noises[1:], more, strict=True):
            noise.load_state_dict(saved)
        self.rng.bit_generator.state = state["rng"]
        self.updates = int(state["updates"])
