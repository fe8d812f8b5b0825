"""cosim.sources.Steps: piecewise-constant outputs at the right times, through a scenario."""

from __future__ import annotations

import pytest

from cosim import ConfigurationError, Master
from cosim.scenario import read_scenario
from cosim.sources import Steps

from .components import FirstOrder


def test_steps_hold_each_value_from_its_row_time() -> None:
    src = Steps({"u": [[0.0, 1.0], [0.5, 3.0], [1.0, -2.0]], "v": [[0.2, 7.0]]},
                units={"u": "m"})
    assert src.value_at(-1.0) == [1.0, 7.0]       # before the first row: its value
    assert src.value_at(0.499) == [1.0, 7.0]
    assert src.value_at(0.5) == [3.0, 7.0]
    assert src.value_at(0.1 + 0.2 + 0.2) == [3.0, 7.0]   # 0.5000000000000001
    assert src.value_at(7.0) == [-2.0, 7.0]
    assert src.model_description.variable("u").unit == "m"
    assert src.model_description.names("output") == ["u", "v"]


def test_a_step_reaches_a_connected_input_at_its_time() -> None:
    src = Steps({"u": [[0.0, 0.0], [0.3, 2.0]]})
    lag = FirstOrder(a=1.0, b=1.0)
    master = Master({"src": src, "lag": lag}, [("src.u", "lag.u")], 0.1)
    rec = master.add_recorder(["src.u", "lag.y"])
    master.initialize()
    master.run(0.6)
    data = rec.arrays()
    assert data["src.u"].tolist() == [0.0, 0.0, 0.0, 2.0, 2.0, 2.0, 2.0]
    # Gauss-Seidel: the lag steps after the source, so from 0.2 it integrates u(0.3)
    assert data["lag.y"][2] == 0.0 and data["lag.y"][3] > 0.0


def test_a_scenario_schedules_a_step_with_a_source(tmp_path) -> None:
    path = tmp_path / "step.toml"
    path.write_text("""
[simulation]
step_size = 0.1
stop_time = 0.5

[components.setpoint]
type = "cosim.sources:Steps"
options = { steps = { u = [[0.0, 1.0], [0.2, 4.0]] } }

[components.lag]
type = "tests.cosim.components:FirstOrder"

[[connect]]
from = "setpoint"
to = "lag"
""")
    master = read_scenario(path).build()
    master.initialize(0.0, 0.5)
    master.run(0.5)
    data = master.recorder.arrays()
    assert data["setpoint.u"].tolist() == [1.0, 1.0, 4.0, 4.0, 4.0, 4.0]


@pytest.mark.parametrize("steps, units, match", [
    ({}, None, "at least one output"),
    ({"u": []}, None, "non-empty array"),
    ({"u": [[0.0]]}, None, "two finite numbers"),
    ({"u": [[0.0, float("nan")]]}, None, "two finite numbers"),
    ({"u": [[0.0, 1.0], [0.0, 2.0]]}, None, "increase"),
    ({"u": [[0.0, 1.0]]}, {"w": "m"}, "units given for w"),
])
def test_bad_tables_are_refused(steps, units, match) -> None:
    with pytest.raises(ConfigurationError, match=match):
        Steps(steps, units=units)
