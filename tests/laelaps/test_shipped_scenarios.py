"""Every scenario shipped in scenarios/ loads, initialises and takes a step."""

from __future__ import annotations

from pathlib import Path

import pytest

from cosim import load_scenario

SCENARIOS = sorted((Path(__file__).resolve().parents[2] / "scenarios").glob("*.toml"))


def test_there_are_shipped_scenarios():
    assert len(SCENARIOS) >= 10


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_shipped_scenario_initialises_and_steps(path):
    master = load_scenario(path)
    master.initialize(0.0)
    master.step()
    assert master.time == pytest.approx(master.step_size)
