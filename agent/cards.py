"""Policy cards: what a shipped actor is for, how it was made and what it achieves.

A card is a TOML file beside its policy (``policies/ramp_up_10.toml`` for
``policies/ramp_up_10.pt``) and the same facts inside the policy file's metadata
(``metadata["card"]``), so the ``.pt`` file alone says which task it runs on::

    name = "ramp_up_10"
    task = "ramp_up_10"                 # scenarios/ramp_up_10.toml, its own task
    observation = ["roll", "pitch", ...]
    agent_period = 1.0                  # s
    summary = "..."
    [training]                          # how it was made: stages, settings, selection
    [[evaluation]]                      # one entry per (task, plant): counts and seeds

The card's ``observation`` and ``agent_period`` are what a scenario must match for the
policy to run on it (:func:`check_fits`). Cards are written with tomli-w (comments are
not kept: the card's text lives in its ``summary`` and ``notes`` fields).
"""

from __future__ import annotations

import json
import math
import os
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import tomli_w

from cosim.errors import ConfigurationError
from cosim.files import write_atomic

#: Keys every card has.
REQUIRED = ("name", "task", "observation", "agent_period", "summary")


class CardError(ConfigurationError):
    """A policy card that is missing, malformed, or does not match its policy."""


@dataclass(frozen=True)
class PolicyCard:
    """The facts of one shipped policy.

    Parameters
    ----------
    name : str
        The policy's name, the stem of its ``.pt`` and card files.
    task : str
        Its own task: the stem of a scenario in the project's ``scenarios/`` folder.
    observation : tuple of str
        What it observes, in order (``[task] observe`` of a fitting scenario).
    agent_period : float
        How long each action is held, s (``[task] agent_period`` of a fitting scenario).
    summary : str
        One paragraph for people.
    also : tuple of str
        Other tasks it is reported on (e.g. the 15 deg ramp for a 10 deg policy).
    training : dict
        How it was made: ``stages`` (commands, in order), settings, ``selection``.
    evaluation : tuple of dict
        Measured figures, one entry per task and plant (see ``laelaps results``).
    """

    name: str
    task: str
    observation: tuple[str, ...]
    agent_period: float
    summary: str
    also: tuple[str, ...] = ()
    training: dict[str, Any] = field(default_factory=dict)
    evaluation: tuple[dict[str, Any], ...] = ()

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], source: str = "card") -> PolicyCard:
        """A card from plain data; a missing or mistyped key is a one-line CardError."""
        if not isinstance(data, Mapping):
            raise CardError(f"{source}: expected a table, got {type(data).__name__}")
        missing = [k for k in REQUIRED if k not in data]
        if missing:
            raise CardError(f"{source}: missing {', '.join(missing)} (a card needs "
                            f"{', '.join(REQUIRED)})")
        unknown = sorted(set(data) - {f for f in cls.__dataclass_fields__})
        if unknown:
            raise CardError(f"{source}: unknown key {', '.join(unknown)}")
        observation = data["observation"]
        if not (isinstance(observation, Sequence) and not isinstance(observation, str)
                and observation and all(isinstance(o, str) for o in observation)):
            raise CardError(f"{source}: observation must be a list of names")
        period = data["agent_period"]
        if not _is_period(period):
            raise CardError(f"{source}: agent_period must be a number > 0 (s), got {period!r}")
        for key in ("name", "task", "summary"):
            if not isinstance(data[key], str) or not data[key]:
                raise CardError(f"{source}: {key} must be a non-empty string")
        evaluation = data.get("evaluation", ())
        if not isinstance(evaluation, Sequence) or not all(
                isinstance(e, Mapping) for e in evaluation):
            raise CardError(f"{source}: evaluation must be a list of tables")
        also, training = data.get("also", ()), data.get("training", {})
        if not _is_names(also, empty=True):
            raise CardError(f"{source}: also must be a list of task names")
        if not isinstance(training, Mapping):
            raise CardError(f"{source}: training must be a table")
        return cls(name=data["name"], task=data["task"], observation=tuple(observation),
                   agent_period=float(period), summary=data["summary"],
                   also=tuple(also), training=dict(training),
                   evaluation=tuple(dict(e) for e in evaluation))

    def to_dict(self) -> dict[str, Any]:
        """Plain data (lists, not tuples), as written to TOML and to the policy file."""
        d = asdict(self)
        d["observation"] = list(self.observation)
        d["also"] = list(self.also)
        d["evaluation"] = [dict(e) for e in self.evaluation]
        return d

    def tasks(self) -> tuple[str, ...]:
        """Its own task first, then the others it is reported on."""
        return (self.task, *self.also)


def card_path(policy_path: str | os.PathLike) -> Path:
    """The card file beside a policy file (same stem, ``.toml``)."""
    return Path(policy_path).with_suffix(".toml")


def read_card(path: str | os.PathLike) -> PolicyCard:
    """Read a card file; a missing or malformed file is a one-line CardError."""
    path = Path(path)
    if not path.is_file():
        raise CardError(f"policy card {path} does not exist")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError, RecursionError) as exc:
        raise CardError(f"policy card {path} is not valid TOML: {exc}") from None
    return PolicyCard.from_dict(data, str(path))


def write_card(card: PolicyCard, path: str | os.PathLike) -> Path:
    """Write ``card`` as TOML, atomically, with a one-line header."""
    header = (f"# Policy card of {card.name}.pt (also stored in that file's metadata).\n"
              f"# Written by `laelaps results --cards`; edit the non-measured fields here.\n")
    return write_atomic(path, (header + tomli_w.dumps(card.to_dict())).encode("utf-8"))


def card_of(metadata: Mapping[str, Any], source: str) -> PolicyCard | None:
    """The card stored in a policy's metadata, or None for a policy without one."""
    data = metadata.get("card")
    return None if data is None else PolicyCard.from_dict(data, f"{source} (its card)")


def check_fits(card_or_metadata: PolicyCard | Mapping[str, Any], observe: Sequence[str],
               agent_period: float, source: str) -> None:
    """Refuse a task whose observation or agent period is not the policy's.

    ``card_or_metadata`` is a card or a policy's metadata (``observation`` and, where
    recorded, ``agent_period``). Raises a one-line CardError naming both sides.
    """
    if isinstance(card_or_metadata, PolicyCard):
        have, period = card_or_metadata.observation, card_or_metadata.agent_period
    else:
        card = card_of(card_or_metadata, source)
        have = card.observation if card else card_or_metadata.get("observation")
        period = card.agent_period if card else card_or_metadata.get("agent_period")
        if have is not None and not _is_names(have):
            raise CardError(f"policy {source} records the observation {_short(have)}; "
                            "expected a list of names")
        if period is not None and not _is_period(period):
            raise CardError(f"policy {source} records the agent period {_short(period)}; "
                            "expected a number > 0 (s)")
    if have is not None and tuple(have) != tuple(observe):
        raise CardError(f"policy {source} observes {', '.join(have)}; this task observes "
                        f"{', '.join(observe)} (set [task] observe to match)")
    if period is not None and abs(float(period) - float(agent_period)) > 1e-12:
        raise CardError(f"policy {source} acts every {float(period):g} s; this task's "
                        f"agent period is {float(agent_period):g} s (set [task] "
                        f"agent_period to match)")


def _is_names(value: Any, empty: bool = False) -> bool:
    """Whether ``value`` is a list (or tuple) of strings, non-empty unless ``empty``."""
    return (isinstance(value, Sequence) and not isinstance(value, str)
            and (empty or bool(value)) and all(isinstance(v, str) for v in value))


def _is_period(value: Any) -> bool:
    """Whether ``value`` is a finite number > 0 (an agent period, s)."""
    return (not isinstance(value, bool) and isinstance(value, int | float)
            and math.isfinite(value) and value > 0)


def _short(value: Any) -> str:
    """``repr(value)``, cut to one short line for a message."""
    text = " ".join(repr(value).split())
    return text if len(text) <= 60 else text[:57] + "..."


def embed_card(policy_path: str | os.PathLike, card: PolicyCard) -> Path:
    """Store ``card`` in the policy file's metadata (atomically; the weights unchanged)."""
    from .checkpoint import export_policy, load_policy

    policy = load_policy(policy_path)
    if tuple(policy.metadata.get("observation", card.observation)) != card.observation:
        raise CardError(f"card {card.name}: observation {', '.join(card.observation)} is "
                        f"not the policy's {', '.join(policy.metadata['observation'])}")
    # plain JSON types only: a policy file is read with torch.load(weights_only=True),
    # which refuses numpy scalars and other objects
    metadata = dict(policy.metadata) | {"observation": list(card.observation),
                                        "agent_period": card.agent_period,
                                        "card": json.loads(json.dumps(card.to_dict()))}
    path = export_policy(policy.actor, policy_path, metadata)
    load_policy(path)   # refuse now, not at the next load
    return path
