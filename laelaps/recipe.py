"""A task's training recipe: the scenario file's ``[train]`` table.

``laelaps train SCENARIO`` with no further flags runs the recipe of the file: the plant
it trains on, ``--set`` settings, changes to the ``[task]`` table that hold for training
only (reward weights, randomised parameters), the length of the run, every DDPG setting
(the paper's where the table is silent) and how the actor to ship is chosen among the
run's kept actors. A flag given on the command line wins over the table's value.

.. code-block:: toml

    [train]
    learner = "ddpg"           # or "td3", "sac" (Stable-Baselines3, an optional extra)
    plant = "minimal"          # a plant preset or overlay file; evaluation keeps the file's own
    steps = 10000              # agent steps
    eval_interval = 500        # agent steps between evaluations (and kept actors)

    [train.set]                # --set settings while training
    "plant.internal_step" = 0.00025

    [train.task]               # [task] settings changed for training only
    w_drift = 5.0
    [train.task.randomize_parameters]
    "plant.knee_torque_limit" = [42.0, 50.0]

    [train.ddpg]               # agent.config.DDPGConfig fields
    ou_sigma = 0.2

    [train.select]             # choose the shipped actor: the last kept actors, ranked
    last = 6                   # on seeded episodes of the file's own task, on the
    episodes = 10              # training plant (seeds 100-109: apart from the reported)
    seed = 100

    [train.refine]             # a second stage (DDPG), from the first stage's choice
    steps = 4000
    eval_interval = 250
    [train.refine.task]        # merged over [train.task]
    w_drift = 10.0
    [train.refine.ddpg]        # merged over [train.ddpg]
    actor_delay = 1000         # the critic learns the new reward before the actor moves
    ou_sigma = 0.1
    [train.refine.select]      # default: [train.select]
    last = 8

The chosen actor is copied to ``RUN/policy.pt``; the ranking is ``RUN/selection.json``.
With a ``[train.refine]`` table the first stage's choice goes to ``RUN/stage-1.pt`` and
the second stage trains in ``RUN/refine/`` (a run folder of its own: config, progress,
kept actors, ``selection.json``) with that actor as its start (``--init-policy``: a
fresh critic, which ``actor_delay`` lets learn first; ``critic = "first-stage"``: the
first stage's); its choice, among its last kept actors and its start (ranked as step
0, first among equals), is ``RUN/policy.pt``.
``RUN/policy.pt`` exists only once the whole recipe has run.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Any

from .options import CliError

RECIPE_KEYS = ("learner", "plant", "controller", "steps", "eval_interval", "set", "task",
               "ddpg", "select", "refine")
REFINE_KEYS = ("steps", "eval_interval", "set", "task", "ddpg", "select", "critic")
"""The keys of ``[train.refine]``: a stage on the first one's plant, learner and seed."""
REFINE_CRITICS = ("fresh", "first-stage")
"""``[train.refine] critic``: the stage's critic starts afresh, or from the first
stage's trained critic and targets (its checkpoint, ``--init-checkpoint``)."""
LEARNERS = ("ddpg", "td3", "sac")
"""Our DDPG, and Stable-Baselines3's TD3 and SAC (:mod:`agent.sb3_learner`) on the same
settings where they have them."""
POLICY_NAME = "policy.pt"
"""The run folder's chosen actor, when the recipe selects one."""
STAGE1_NAME = "stage-1.pt"
"""The first stage's chosen actor, where a refinement stage follows (its start)."""
REFINE_DIR = "refine"
"""The refinement stage's run folder, inside the recipe's."""
START_STEP = 0
"""The step under which a refinement stage's start (``stage-1.pt``) is ranked with the
stage's kept actors: its choice keeps the start unless an actor beats it."""


@dataclass(frozen=True)
class Selection:
    """How a recipe chooses the actor to ship among the run's kept actors.

    Parameters
    ----------
    last : int
        The run's last ``last`` kept actors are ranked (6).
    episodes : int
        Seeded episodes per actor (10).
    seed : int
        Seed of the first episode (100; the reported figures use seeds from 1000).
    drift_limit : float
        Lateral drift, m, within which an end counts on target (0.05).
    rank_by : str
        ``"on-target"`` (ends within the drift limit first) or ``"end"``.
    """

    last: int = 6
    episodes: int = 10
    seed: int = 100
    drift_limit: float = 0.05
    rank_by: str = "on-target"

    def seeds(self) -> list[int]:
        return list(range(self.seed, self.seed + self.episodes))


@dataclass(frozen=True)
class Recipe:
    """A scenario's ``[train]`` table, checked (the module's docstring shows one)."""

    learner: str = "ddpg"
    plant: str | None = None
    controller: str | None = None
    steps: int | None = None
    eval_interval: int | None = None
    settings: dict[str, Any] = field(default_factory=dict)
    task: dict[str, Any] = field(default_factory=dict)
    ddpg: dict[str, Any] = field(default_factory=dict)
    select: Selection | None = None
    refine: Recipe | None = None
    critic: str = "fresh"

    @classmethod
    def from_table(cls, table: dict[str, Any], where: str, prefix: str = "") -> Recipe:
        """Check ``table`` (a scenario's ``[train]``); ``where`` names the file in errors.

        ``prefix`` is ``"refine."`` for the ``[train.refine]`` table (its keys are
        :data:`REFINE_KEYS`; ``steps`` is required there).

        Raises
        ------
        CliError
            One line naming the key and what was expected.
        """
        from agent.config import DDPGConfig

        def fail(key: str, expected: str, got: Any) -> None:
            raise CliError(f"{where}: [train] {prefix}{key}: got {got!r}, expected {expected}")

        allowed = REFINE_KEYS if prefix else RECIPE_KEYS
        for key in table:
            if key not in allowed:
                fail(key, f"one of the keys {', '.join(allowed)}", key)
        if prefix and "steps" not in table:
            fail("steps", "the refinement stage's agent steps (a whole number >= 1)", None)
        if table.get("critic", "fresh") not in REFINE_CRITICS:
            fail("critic", " or ".join(f'"{c}"' for c in REFINE_CRITICS), table["critic"])
        if table.get("learner", "ddpg") not in LEARNERS:
            fail("learner", f"one of {', '.join(LEARNERS)}", table["learner"])
        for key in ("plant", "controller"):
            if key in table and not isinstance(table[key], str):
                fail(key, "a preset name or an overlay file", table[key])
        for key in ("steps", "eval_interval"):
            value = table.get(key)
            if value is not None and (isinstance(value, bool) or not isinstance(value, int)
                                      or value < 1):
                fail(key, "a whole number of agent steps >= 1", value)
        for key in ("set", "task", "ddpg", "select", "refine"):
            if not isinstance(table.get(key, {}), dict):
                fail(key, "a table", table[key])
        known = {f.name for f in fields(DDPGConfig)}
        for name in table.get("ddpg", {}):
            if name not in known:
                fail(f"ddpg.{name}", f"a DDPG setting ({', '.join(sorted(known))})", name)
        select = None
        if "select" in table:
            given = table["select"]
            allowed = {f.name: f.type for f in fields(Selection)}
            for name, value in given.items():
                if name not in allowed:
                    fail(f"select.{name}", f"one of {', '.join(allowed)}", name)
                if name == "rank_by":
                    if value not in ("on-target", "end"):
                        fail("select.rank_by", '"on-target" or "end"', value)
                elif name == "drift_limit":
                    if isinstance(value, bool) or not isinstance(value, int | float) \
                            or not value > 0:
                        fail("select.drift_limit", "a distance > 0 m", value)
                elif isinstance(value, bool) or not isinstance(value, int) or \
                        value < (0 if name == "seed" else 1):
                    fail(f"select.{name}", "a whole number" + (" >= 0" if name == "seed"
                                                               else " >= 1"), value)
            select = Selection(**given)
        refine = (cls.from_table(table["refine"], where, "refine.") if "refine" in table
                  else None)
        return cls(table.get("learner", "ddpg"), table.get("plant"), table.get("controller"),
                   table.get("steps"),
                   table.get("eval_interval"), dict(table.get("set", {})),
                   dict(table.get("task", {})), dict(table.get("ddpg", {})), select, refine,
                   table.get("critic", "fresh"))
