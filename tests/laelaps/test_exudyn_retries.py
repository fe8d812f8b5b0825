"""A step the Exudyn plant once failed on, made good by the solver's finer retries.

The shipped lateral up-ramp actor at d 20 from seed 9's start (88 ms of neutral trotting):
its first action moves every ellipse centre at once, and with the derivative on the error
the motors kick; the reduced plant's 0.5 ms step, and its quarter, then failed in Exudyn
("discontinuous iteration was not successful") 11 ms into the episode. A sixteenth of the
step completes it (plant/engine.py, IncrementalSolver.advance).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from agent import load_policy
from agent.env import LaelapsEnv

ROOT = Path(__file__).resolve().parents[2]


def test_the_first_agent_step_from_seed_9_at_d20_completes_on_a_finer_retry():
    env = LaelapsEnv(ROOT / "scenarios" / "ramp_up_10_lateral_reference.toml",
                     settings={"controller.pid.d": 20})
    policy = load_policy(ROOT / "policies" / "ramp_up_10_lateral_reference.pt")
    obs, info = env.reset(seed=9)
    assert info["start_steps"] == 88
    plant = env.master.components["plant"]
    before = plant.solver_retries
    obs, reward, terminated, truncated, info = env.step(policy(obs))
    assert info.get("reason") != "plant failure", info
    assert not terminated and not truncated
    assert np.all(np.isfinite(obs))
    # the first attempt and the quarter-step retries failed: index >= 3 was needed
    assert plant.solver_retries - before >= 3
    # one agent period of trotting: the body is up and has moved forward
    assert env.master.get("plant.body.z") > 0.4
    assert 0.0 < env.master.get("plant.body.x") < 1.0
