"""Steps the Exudyn plant once failed on, made good by the solver's last retries.

Two trained lateral up-ramp actors (tests/data/actor_up_10_lateral*.pt), from given seeds:
their first action moves every ellipse centre at once, and with the derivative on the error
the motors kick. The reduced plant's 0.5 ms step, its quarter and Exudyn's own halving down to
1/64 of it then failed ("discontinuous iteration was not successful") 11 and 18 ms into
the episode. A sixteenth of the step completes the first; the second needs Exudyn's
halving to go further, to 1/1024 (plant/engine.py, IncrementalSolver.advance).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from agent import load_policy
from agent.env import LaelapsEnv

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("policy, settings, seed, start_steps, needed", [
    ("tests/data/actor_up_10_lateral.pt", {"controller.pid.d": 20}, 9, 88, 3),
    ("tests/data/actor_up_10_lateral_drift5.pt", {}, 4, 153, 5),
], ids=["sixteenth-of-the-step", "deeper-halving"])
def test_the_first_agent_step_completes_on_a_retry(policy, settings, seed, start_steps,
                                                   needed):
    env = LaelapsEnv(ROOT / "scenarios" / "ramp_up_10.toml",
                     settings=settings)
    actor = load_policy(ROOT / policy)
    obs, info = env.reset(seed=seed)
    assert info["start_steps"] == start_steps
    plant = env.master.components["plant"]
    before = plant.solver_retries
    obs, reward, terminated, truncated, info = env.step(actor(obs))
    assert info.get("reason") != "plant failure", info
    assert not terminated and not truncated
    assert np.all(np.isfinite(obs))
    # attempts up to index `needed` - 1 failed on some step (plant/engine.py)
    assert plant.solver_retries - before >= needed
    # one agent period of trotting: the body is up and has moved forward
    assert env.master.get("plant.body.z") > 0.4
    assert 0.0 < env.master.get("plant.body.x") < 1.0
