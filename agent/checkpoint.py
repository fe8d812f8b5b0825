"""Checkpoints and exported policies: atomic writes, integrity checks, clear refusals.

Two kinds of file:

``checkpoint.pt`` (training state)
    ``MAGIC`` line, the SHA-256 of the payload in hex and a newline, then the payload as
    written by ``torch.save``: actor, critic, targets, optimisers, replay buffer, noise
    state, RNG states, counters and the configuration. Loaded with
    ``torch.load(weights_only=True)`` after the digest is checked, so a truncated or
    altered file is refused before anything is unpickled.

policy ``.pt`` (a trained actor, small)
    A plain ``torch.save`` dictionary ``{"format": POLICY_FORMAT, "version": 1, "obs_dim",
    "act_dim", "hidden", "state_dict", "sha256", "metadata"}``; ``sha256`` covers the
    weights. :func:`load_policy` returns a callable ``obs -> action in [-1, 1]``.

Both are written to a temporary file in the same folder, flushed, synced and renamed
over the destination (``os.replace``), so a kill leaves the old file or the new one,
never half of one.
"""

from __future__ import annotations

import hashlib
import io
import os
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch

from cosim.errors import ConfigurationError
from cosim.files import write_atomic

from .ddpg import Actor

#: File name of a run folder's training checkpoint.
CHECKPOINT_NAME = "checkpoint.pt"
SB3_CHECKPOINT_NAME = "sb3_checkpoint.json"
"""The checkpoint record of a Stable-Baselines3 run (:mod:`agent.sb3_learner`)."""
CHECKPOINT_MAGIC = b"LAELAPS-DDPG-CHECKPOINT\n"
CHECKPOINT_VERSION = 1
POLICY_FORMAT = "laelaps-ddpg-policy"
POLICY_VERSION = 1


class CheckpointError(ConfigurationError):
    """A checkpoint or policy file that is missing, corrupt, truncated or does not fit."""


# ---------------------------------------------------------------------------- atomic io
def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (temporary file + fsync + ``os.replace``)."""
    return write_atomic(path, data)


def _torch_bytes(obj: Any) -> bytes:
    buf = io.BytesIO()
    torch.save(obj, buf)
    return buf.getvalue()


# ---------------------------------------------------------------------------- checkpoints
def save_checkpoint(path: str | os.PathLike, payload: Mapping[str, Any]) -> Path:
    """Write a training checkpoint atomically.

    Parameters
    ----------
    path : path-like
        Destination file (conventionally ``<run>/checkpoint.pt``).
    payload : mapping
        Tensors, numbers, strings, bytes and nested lists/dicts of them (what
        ``torch.load(weights_only=True)`` accepts); a ``version`` key is added.
    """
    body = _torch_bytes({**payload, "version": CHECKPOINT_VERSION})
    digest = hashlib.sha256(body).hexdigest().encode("ascii")
    return atomic_write_bytes(path, CHECKPOINT_MAGIC + digest + b"\n" + body)


def load_checkpoint(path: str | os.PathLike) -> dict[str, Any]:
    """Read and verify a checkpoint written by :func:`save_checkpoint`.

    Raises
    ------
    CheckpointError
        When the file is missing, not a checkpoint, truncated or corrupt (digest
        mismatch), unreadable, or of another format version.
    """
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise CheckpointError(f"cannot read checkpoint {path}: {exc.strerror}") from None
    if not raw.startswith(CHECKPOINT_MAGIC):
        raise CheckpointError(
            f"{path} is not a DDPG checkpoint (expected it to start with "
            f"{CHECKPOINT_MAGIC.strip().decode()!r})"
        )
    head = len(CHECKPOINT_MAGIC)
    digest, body = raw[head:head + 64], raw[head + 65:]
    if len(raw) < head + 65 or raw[head + 64:head + 65] != b"\n":
        raise CheckpointError(f"checkpoint {path} is truncated (no digest line)")
    if hashlib.sha256(body).hexdigest().encode("ascii") != digest:
        raise CheckpointError(
            f"checkpoint {path} is corrupt or truncated ({len(raw)} bytes; its SHA-256 "
            "does not match the one recorded when it was written)"
        )
    try:
        payload = _weights_only_load(io.BytesIO(body), map_location=None)
    except Exception as exc:  # noqa: BLE001 - any unpickling failure means unreadable
        raise CheckpointError(f"checkpoint {path} is unreadable: {_first_line(exc)}") from None
    if not isinstance(payload, dict) or not _equals(payload.get("version"), CHECKPOINT_VERSION):
        version = payload.get("version") if isinstance(payload, dict) else None
        raise CheckpointError(
            f"checkpoint {path} has format version {_short(version)}, expected "
            f"{CHECKPOINT_VERSION}"
        )
    return payload


def load_training_state(path: str | os.PathLike,
                        keys: tuple[str, ...] = ()) -> tuple[dict[str, Any], dict[str, Any]]:
    """Read a training checkpoint; return (payload, its agent state).

    Raises
    ------
    CheckpointError
        As :func:`load_checkpoint`, and when the file is not a DDPG training checkpoint
        or its agent state lacks one of ``keys``.
    """
    payload = load_checkpoint(path)
    state = payload.get("agent") if _equals(payload.get("kind"), "ddpg-training") else None
    if not isinstance(state, Mapping) or not all(k in state for k in keys):
        raise CheckpointError(f"{path} is not a DDPG training checkpoint")
    return payload, dict(state)


def check_compatible(path: str | os.PathLike, payload: Mapping[str, Any], obs_dim: int,
                     act_dim: int, hidden: tuple[int, ...]) -> None:
    """Refuse a checkpoint made for other observation/action sizes or network sizes."""
    try:
        sizes = payload["config"]["hidden"]
        if not isinstance(sizes, list | tuple):   # a tensor here would be indexed, not read
            raise TypeError(f"config.hidden is a {type(sizes).__name__}, expected a list")
        have = (int(payload["obs_dim"]), int(payload["act_dim"]),
                tuple(int(h) for h in sizes))
    except (KeyError, IndexError, TypeError, ValueError, RuntimeError, OverflowError) as exc:
        raise CheckpointError(f"checkpoint {path} does not record its network sizes (obs_dim, "
                              f"act_dim, config.hidden): {_first_line(exc)}") from None
    check_sizes(f"checkpoint {path}", have, obs_dim, act_dim, hidden)


def check_sizes(source: str, have: tuple[int, int, tuple[int, ...]], obs_dim: int | None,
                act_dim: int, hidden: tuple[int, ...]) -> None:
    """Refuse, naming ``source``, networks of sizes ``have`` = (obs_dim, act_dim, hidden)
    that are not those wanted; ``obs_dim=None`` leaves the observation size unchecked (a
    source whose inputs are matched by name instead)."""
    have = (int(have[0]), int(have[1]), tuple(int(h) for h in have[2]))
    want = (None if obs_dim is None else int(obs_dim), int(act_dim),
            tuple(int(h) for h in hidden))
    if have[1:] != want[1:] or (want[0] is not None and have[0] != want[0]):
        obs = want[0] is not None
        raise CheckpointError(
            f"{source} has {f'obs_dim {have[0]}, ' if obs else ''}act_dim {have[1]}, hidden "
            f"{list(have[2])}; this run needs {f'obs_dim {want[0]}, ' if obs else ''}act_dim "
            f"{want[1]}, hidden {list(want[2])}"
        )


# ---------------------------------------------------------------------------- policies
def _weights_digest(state_dict: Mapping[str, torch.Tensor]) -> str:
    h = hashlib.sha256()
    for name in sorted(state_dict):
        t = state_dict[name].detach().to(torch.float32).contiguous().cpu()
        h.update(name.encode())
        h.update(str(tuple(t.shape)).encode())
        h.update(t.numpy().tobytes())
    return h.hexdigest()


def export_policy(actor: Actor, path: str | os.PathLike,
                  metadata: Mapping[str, Any] | None = None) -> Path:
    """Save a trained actor as a small self-describing ``.pt`` file (atomically).

    Parameters
    ----------
    actor : Actor
        The network; its ``obs_dim``, ``act_dim`` and ``hidden`` are recorded.
    path : path-like
        Destination, e.g. ``policies/ramp_up_10.pt``.
    metadata : mapping, optional
        Plain values for people (training step, evaluation reward, scenario, ...).
    """
    state = {k: v.detach().clone().cpu() for k, v in actor.state_dict().items()}
    blob = {
        "format": POLICY_FORMAT, "version": POLICY_VERSION,
        "obs_dim": actor.obs_dim, "act_dim": actor.act_dim, "hidden": list(actor.hidden),
        "state_dict": state, "sha256": _weights_digest(state),
        "metadata": dict(metadata or {}),
    }
    return atomic_write_bytes(path, _torch_bytes(blob))


class Policy:
    """A loaded actor: call it with an observation, get an action in [-1, 1].

    Accepts one observation of shape ``(obs_dim,)`` or a batch ``(n, obs_dim)`` and
    returns float32 actions of shape ``(act_dim,)`` or ``(n, act_dim)``.
    """

    def __init__(self, actor: Actor, metadata: dict[str, Any], path: Path) -> None:
        self.actor = actor.eval()
        self.obs_dim, self.act_dim, self.hidden = actor.obs_dim, actor.act_dim, actor.hidden
        self.metadata = metadata
        self.path = path

    @torch.no_grad()
    def __call__(self, obs: np.ndarray) -> np.ndarray:
        x = np.asarray(obs, dtype=np.float32)
        if x.shape[-1:] != (self.obs_dim,) or x.ndim > 2:
            raise ConfigurationError(
                f"policy {self.path.name} expects observations of shape ({self.obs_dim},) or "
                f"(n, {self.obs_dim}), got {x.shape}"
            )
        if not np.all(np.isfinite(x)):
            raise ConfigurationError(f"policy {self.path.name} got a non-finite observation {x}")
        return self.actor(torch.from_numpy(x)).numpy()

    def __repr__(self) -> str:
        return (f"<Policy {self.path.name}: obs {self.obs_dim} -> act {self.act_dim}, "
                f"hidden {list(self.hidden)}>")


def load_policy(path: str | os.PathLike) -> Policy:
    """Load a policy written by :func:`export_policy`; bad files are refused clearly.

    Raises
    ------
    CheckpointError
        Missing, truncated or corrupt file, another format or version, inconsistent
        sizes, altered or non-finite weights.
    """
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"policy file {path} does not exist")
    try:
        blob = _weights_only_load(path, map_location="cpu")
    except Exception as exc:  # noqa: BLE001 - any unpickling failure means unreadable
        raise CheckpointError(
            f"policy file {path} is unreadable (truncated or not a torch file): "
            f"{_first_line(exc)}"
        ) from None
    if not isinstance(blob, dict) or not _equals(blob.get("format"), POLICY_FORMAT):
        raise CheckpointError(
            f"{path} is not a DDPG policy file (expected format {POLICY_FORMAT!r})"
        )
    if not _equals(blob.get("version"), POLICY_VERSION):
        raise CheckpointError(
            f"policy {path} has format version {_short(blob.get('version'))}, "
            f"expected {POLICY_VERSION}"
        )
    try:
        obs_dim, act_dim = int(blob["obs_dim"]), int(blob["act_dim"])
        hidden = tuple(int(h) for h in blob["hidden"])
        state = blob["state_dict"]
        _check_actor_shapes(obs_dim, act_dim, hidden, state)  # before allocating anything
        actor = Actor(obs_dim, act_dim, hidden)
        actor.load_state_dict(state)
    except (KeyError, IndexError, TypeError, ValueError, RuntimeError, OverflowError) as exc:
        raise CheckpointError(
            f"policy {path} does not describe a consistent actor: {_first_line(exc)}"
        ) from None
    if not _equals(blob.get("sha256"), _weights_digest(state)):
        raise CheckpointError(f"policy {path} is corrupt: its weights do not match their SHA-256")
    if not all(torch.isfinite(t).all() for t in state.values()):
        raise CheckpointError(f"policy {path} has non-finite weights")
    metadata = blob.get("metadata")
    metadata = {} if metadata is None else metadata
    if not isinstance(metadata, Mapping):
        raise CheckpointError(f"policy {path} has metadata of type {type(metadata).__name__}, "
                              "expected a table")
    return Policy(actor, dict(metadata), path)


def _check_actor_shapes(obs_dim: int, act_dim: int, hidden: tuple[int, ...],
                        state: Any) -> None:
    """Refuse sizes that are not those of a two-hidden-layer :class:`Actor`, and a
    ``state_dict`` whose tensors are not of those sizes (ValueError or TypeError)."""
    if len(hidden) != 2 or min(obs_dim, act_dim, *hidden) < 1:
        raise ValueError(f"obs_dim {obs_dim}, act_dim {act_dim}, hidden {list(hidden)}: "
                         "expected sizes >= 1 and two hidden layers")
    if not isinstance(state, Mapping) or not all(isinstance(t, torch.Tensor)
                                                 for t in state.values()):
        raise TypeError("state_dict is not a table of tensors")
    h0, h1 = hidden
    want = {"net.0.weight": (h0, obs_dim), "net.0.bias": (h0,), "net.2.weight": (h1, h0),
            "net.2.bias": (h1,), "net.4.weight": (act_dim, h1), "net.4.bias": (act_dim,)}
    have = {k: tuple(t.shape) for k, t in state.items()}
    if have != want:
        bad = sorted((k for k in set(want) | set(have) if have.get(k) != want.get(k)),
                     key=str)[0]
        raise ValueError(f"state_dict {bad} has shape {have.get(bad)}, expected "
                         f"{want.get(bad)} (obs_dim {obs_dim}, act_dim {act_dim}, hidden "
                         f"{list(hidden)})")


def _weights_only_load(source: Any, map_location: str | None) -> Any:
    """``torch.load(source, weights_only=True, map_location=...)`` without torch's warning
    about the pickle protocol of a foreign file (the refusal that follows says it in one
    line)."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Detected pickle protocol")
        return torch.load(source, weights_only=True, map_location=map_location)


def _equals(value: Any, expected: int | str) -> bool:
    """``value == expected`` for a value of ``expected``'s own type only (a tensor or a
    boolean read from a file is never equal, and never ambiguous)."""
    return type(value) is type(expected) and value == expected


def _short(value: Any) -> str:
    """``repr(value)`` on one short line, for a message."""
    text = " ".join(repr(value).split())
    return text if len(text) <= 60 else text[:57] + "..."


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0] if text else ''}"
