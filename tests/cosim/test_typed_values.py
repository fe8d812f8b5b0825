"""Integer and Boolean variables (FMI 3: Int32, UInt8) kept with their types: FMU
get/set, connections, recording and scenarios, on the counter variables of the C test FMU
(``count = steps + offset``, ``odd``, FMI 3 ``count8 = count mod 256``)."""

from __future__ import annotations

import csv
import tempfile
from pathlib import Path

import fmpy
import numpy as np
import pytest

from cosim import Component, Master, real
from cosim.errors import ConfigurationError
from cosim.fmu import FmuComponent
from cosim.scenario import ScenarioError, load_scenario
from tests.cosim import fmu_build

H = 0.1
N = 12     # steps run


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> dict[int, Path]:
    """The first-order FMU declaring the counter variables, FMI 2 and FMI 3."""
    if fmu_build.c_compiler() is None:
        pytest.skip("building the C test FMUs needs a C compiler")
    root = tmp_path_factory.mktemp("counter")
    variables = fmu_build.FIRST_ORDER_VARIABLES + fmu_build.COUNTER_VARIABLES
    deps = {**fmu_build.FIRST_ORDER_OUTPUT_DEPENDENCIES,
            **fmu_build.COUNTER_OUTPUT_DEPENDENCIES}
    return {v: fmu_build.build_first_order(root, v, f"Counter{v}", variables=variables,
                                           dependencies=deps) for v in (2, 3)}


@pytest.fixture(params=[2, 3], ids=["fmi2", "fmi3"])
def version(request) -> int:
    return request.param


@pytest.fixture
def pair(built, version, tmp_path, monkeypatch):
    """Two instances of the counter FMU of ``version``, terminated afterwards."""
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    a, b = FmuComponent(built[version], "a"), FmuComponent(built[version], "b")
    yield a, b
    for comp in (a, b):
        comp.terminate()


def test_fmu_gets_and_sets_integers_and_booleans_by_value_reference(pair, version):
    a, _ = pair
    md = a.model_description
    count, offset, odd = (md.variable(n).value_reference for n in ("count", "offset", "odd"))
    a.set_integer([offset], [4])
    assert a.get_integer([offset]).tolist() == [4]         # pending, before initialization
    a.setup_experiment(0.0)
    a.enter_initialization_mode()
    a.exit_initialization_mode()
    for k in range(3):
        a.do_step(k * H, H)
    got = a.get_integer([count, offset])
    assert got.dtype == np.int64 and got.tolist() == [7, 4]
    flags = a.get_boolean([odd])
    assert flags.dtype == np.bool_ and flags.tolist() == [True]
    a.set_integer(np.array([offset]), np.array([10]))        # an input, in step mode
    assert a.get("count") == 13 and a.get("odd") is True
    with pytest.raises(ConfigurationError, match="'count' is output"):
        a.set_integer([count], [1])
    with pytest.raises(ConfigurationError, match="needs integers"):
        a.set_integer([offset], [1.5])
    with pytest.raises(ConfigurationError, match=r"'offset' is (Integer|Int32) and holds"):
        a.set_integer([offset], [2**31])
    with pytest.raises(ConfigurationError, match="no Integer variable with value reference"):
        a.get_integer([999])
    if version == 3:
        count8 = md.variable("count8").value_reference
        assert a.get_integer([count8, count]).tolist() == [13, 13]


def test_a_component_without_integer_variables_refuses_clearly():
    comp = Component([real("x", "output")])
    for call, args in (("get_integer", ([0],)), ("set_integer", ([0], [1])),
                       ("get_boolean", ([0],)), ("set_boolean", ([0], [True]))):
        with pytest.raises(ConfigurationError, match=f"{call}.*Real variables only"):
            getattr(comp, call)(*args)


def _reference(path: Path, offset: int, names: list[str]) -> np.ndarray:
    """fmpy's own simulation of one counter with the same step."""
    return fmpy.simulate_fmu(str(path), start_time=0.0, stop_time=N * H, step_size=H,
                             output_interval=H, start_values={"offset": offset},
                             output=names, validate=False)


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_integer_connection_and_exact_integer_and_boolean_columns(pair, built, version,
                                                                  algorithm, tmp_path):
    a, b = pair
    master = Master({"a": a, "b": b}, [("a.count", "b.offset")], step_size=H,
                    algorithm=algorithm)
    extra = ["a.count8"] if version == 3 else []
    rec = master.add_recorder(["a.count", "a.odd", "b.count", "b.offset", "b.odd", "a.y",
                               *extra])
    master.set("a.offset", 5)
    master.initialize(0.0)
    master.run(N * H)
    n = np.arange(N + 1)
    assert rec["a.count"].dtype == np.int64 and rec["a.odd"].dtype == np.bool_
    assert rec["a.count"].tolist() == (n + 5).tolist()
    assert rec["a.odd"].tolist() == (n % 2 == 1).tolist()
    # Gauss-Seidel: b reads a's count of the same macro step; Jacobi: of the step before
    lag = 0 if algorithm == "gauss-seidel" else 1
    offset = np.where(n == 0, 5, n + 5 - lag)
    assert rec["b.offset"].tolist() == offset.tolist()
    assert rec["b.count"].tolist() == (n + offset).tolist()
    if version == 3:
        assert rec["a.count8"].tolist() == ((n + 5) % 256).tolist()
    ref = _reference(built[version], 5, ["count", "odd"])
    assert ref["count"].tolist() == rec["a.count"].tolist()
    assert ref["odd"].astype(bool).tolist() == rec["a.odd"].tolist()

    arrays = np.load(rec.to_npz(tmp_path / "r.npz"))
    assert arrays["b.count"].dtype == np.int64 and arrays["b.odd"].dtype == np.bool_
    assert arrays["a.y"].dtype == np.float64
    assert arrays["b.count"].tolist() == rec["b.count"].tolist()
    with open(rec.to_csv(tmp_path / "r.csv"), newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["a.count"] for r in rows] == [str(x) for x in n + 5]
    assert [r["a.odd"] for r in rows] == [str(int(x)) for x in n % 2 == 1]


def test_an_integer_output_drives_a_real_input_exactly(pair):
    a, b = pair
    master = Master({"a": a, "b": b}, [("a.count", "b.u")], step_size=H)
    rec = master.add_recorder(["a.count", "b.u"])
    master.set("a.offset", 2**31 - 10)
    master.initialize(0.0)
    master.run(3 * H)
    assert rec["b.u"].dtype == np.float64
    assert rec["b.u"].tolist() == [float(x) for x in rec["a.count"]]
    assert rec["b.u"][-1] == 2**31 - 7


@pytest.mark.parametrize("connection, types", [
    (("a.y", "b.offset"), "a.y is Real but b.offset is Integer; a Real output is not "
                          "rounded into an Integer input"),
    (("a.odd", "b.offset"), "a.odd is Boolean but b.offset is Integer"),
    (("a.count", "b.hold"), "a.count is Integer but b.hold is Boolean"),
])
def test_a_mixed_connection_outside_the_rule_is_a_one_line_error(pair, connection, types):
    a, b = pair
    with pytest.raises(ConfigurationError) as info:
        Master({"a": a, "b": b}, [connection], step_size=H)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(f"connection {connection[0]} -> {connection[1]}: {types}")


def test_scenario_sets_integer_and_boolean_inputs_and_parameters_with_their_types(built,
                                                                                  tmp_path):
    def scenario(inputs: str, parameters: str = "fail_status = 3") -> Path:
        path = tmp_path / "s.toml"
        path.write_text(f"""
connections = [["a.count", "b.offset"]]
[simulation]
step_size = {H}
stop_time = {4 * H}
[components.a]
fmu = "{built[3]}"
parameters = {{ {parameters} }}
[components.b]
fmu = "{built[3]}"
[inputs]
{inputs}
[record]
variables = ["a.count", "a.odd", "b.count", "b.hold"]
""")
        return path

    master = load_scenario(scenario('"a.offset" = 7\n"b.hold" = true'))
    try:
        assert master.get("a.offset") == 7 and master.get("b.hold") is True
        assert master.get("a.fail_status") == 3
        master.initialize(0.0, 4 * H)
        master.run(4 * H)
        rec = master.recorder
        assert rec["a.count"].tolist() == [7, 8, 9, 10, 11]
        assert rec["b.count"].tolist() == [7, 9, 11, 13, 15]
        assert rec["b.hold"].tolist() == [True] * 5
    finally:
        master.terminate()
    for inputs, parameters, fragment in (
            ('"a.offset" = 2.5', "fail_status = 3",
             "offset is Integer; got 2.5, expected a TOML integer"),
            ('"b.hold" = 1', "fail_status = 3", "hold is Boolean; got 1, expected true or"),
            ('"a.offset" = true', "fail_status = 3", "offset is Integer; got a boolean True"),
            ("", "fail_status = 2.0", "fail_status is Integer; got 2.0, expected a TOML")):
        with pytest.raises(ScenarioError, match=fragment) as info:
            load_scenario(scenario(inputs, parameters))
        assert "\n" not in str(info.value)


def test_restore_replays_integer_connections_and_columns(pair):
    a, b = pair
    master = Master({"a": a, "b": b}, [("a.count", "b.offset"), ("a.odd", "b.hold")],
                    step_size=H, algorithm="jacobi")
    rec = master.add_recorder(["b.*"])
    assert {"b.count", "b.odd", "b.offset", "b.hold"} <= set(rec.names)
    master.initialize(0.0)
    master.run(3 * H)
    snap = master.snapshot()
    master.run(8 * H)
    first = rec.arrays()
    master.restore(snap)
    master.run(8 * H)
    again = rec.arrays()
    for name in ("b.count", "b.offset", "b.hold", "b.odd"):
        assert again[name].dtype == first[name].dtype
        np.testing.assert_array_equal(again[name], first[name])
    assert again["b.hold"].tolist() == [False, False] + [n % 2 == 0 for n in range(2, 9)]
