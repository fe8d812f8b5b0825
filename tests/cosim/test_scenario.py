"""Scenario files: loading, building, the resolved form, and one-line errors for every mistake."""

from __future__ import annotations

import copy
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
import tomli_w
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from cosim import Component, ConfigurationError, Master, real
from cosim.scenario import (
    ScenarioError,
    compose_scenario,
    load_scenario,
    parse_setting,
    read_scenario,
    toml_key,
)

HERE = __name__  # the import path of this module, for "module:Class" in scenarios
PROPERTY = settings(max_examples=60, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.function_scoped_fixture])


# ---------------------------------------------------------------------- real components
class Source(Component):
    """A constant signal ``u`` = ``level`` (a parameter), no inputs."""

    def __init__(self, level: float = 1.0) -> None:
        super().__init__([real("level", "parameter", level, "m"), real("u", "output", level, "m")])

    def _on_exit_initialization(self) -> None:
        self._values[1] = self._values[0]


class Lag(Component):
    """tau dy/dt = gain u - y, with u held over each step (integrated exactly)."""

    def __init__(self, tau: float = 0.5, gain: float = 1.0) -> None:
        if not tau > 0.0:
            raise ValueError(f"tau must be > 0 s, got {tau}")
        super().__init__([
            real("tau", "parameter", tau, "s"),
            real("gain", "parameter", gain),
            real("u", "input", 0.0, "m"),
            real("y", "output", 0.0, "m"),
            real("y_local", "local", 0.0, "m"),
        ])

    def _on_do_step(self, t: float, h: float) -> None:
        v = self._values
        e = math.exp(-h / v[0])
        v[3] = v[3] * e + v[1] * v[2] * (1.0 - e)
        v[4] = v[3]


class NotAComponent:
    """A class that is not a cosim Component."""


def write(tmp_path: Path, text: str, name: str = "s.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


BASE = f"""
[simulation]
step_size = 0.01
stop_time = 1.0

[components.source]
type = "{HERE}:Source"
parameters = {{ level = 2.0 }}

[components.lag]
type = "{HERE}:Lag"
options = {{ tau = 0.25 }}

[[connect]]
from = "source"
to = "lag"

[record]
variables = ["lag.y", "source.u"]
"""


def base_doc() -> dict:
    """The BASE scenario as data, for mutation."""
    return tomllib.loads(BASE)


def expect_error(path: Path, *fragments: str) -> ScenarioError:
    """Loading ``path`` fails with one line naming the file and every fragment."""
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    msg = str(info.value)
    assert "\n" not in msg
    assert msg.startswith(str(path)) or msg.startswith(str(path.resolve())), msg
    for fragment in fragments:
        assert fragment in msg, msg
    return info.value


# ---------------------------------------------------------------------- loading and running
def test_scenario_runs_and_matches_the_analytic_step_response(tmp_path):
    master = load_scenario(write(tmp_path, BASE))
    assert isinstance(master, Master)
    sc = master.scenario
    assert (sc.step_size, sc.stop_time, sc.start_time, sc.algorithm) == (0.01, 1.0, 0.0,
                                                                          "gauss-seidel")
    master.initialize(sc.start_time, sc.stop_time)
    master.run(sc.stop_time)
    arrays = master.recorder.arrays()
    t = arrays["time"]
    assert len(t) == sc.n_steps + 1 == 101
    # a constant input of 2 through an exact lag: y(t) = 2 (1 - exp(-t / 0.25))
    np.testing.assert_allclose(arrays["lag.y"], 2.0 * (1.0 - np.exp(-t / 0.25)), atol=1e-12)
    assert master.time == pytest.approx(1.0)


def test_defaults_are_filled_in(tmp_path):
    sc = read_scenario(write(tmp_path, BASE))
    assert sc.components["lag"].rate == 1 and sc.components["lag"].parameters == {}
    assert sc.decimation == 1 and sc.plots == () and sc.inputs == {}
    assert sc.path == (tmp_path / "s.toml").resolve() and sc.name == "s"


def test_record_defaults_to_every_output_and_adds_plot_variables(tmp_path):
    text = BASE.replace('[record]\nvariables = ["lag.y", "source.u"]\n', "") + """
[[plots]]
title = "Lag"
variables = ["lag.y_local"]
"""
    master = load_scenario(write(tmp_path, text))
    assert master.recorder.names == ["source.u", "lag.y", "lag.y_local"]


def test_explicit_connections_inputs_parameters_rate_and_jacobi(tmp_path):
    text = f"""
connections = [["source.u", "lag.u"]]
[simulation]
step_size = 0.01
stop_time = 0.5
start_time = 0.2
algorithm = "jacobi"
[components.source]
type = "{HERE}:Source"
[components.lag]
type = "{HERE}:Lag"
rate = 5
parameters.gain = 3.0
[inputs]
source.level = 0.5
[record]
variables = ["lag.*"]
decimation = 5
"""
    master = load_scenario(write(tmp_path, text))
    sc = master.scenario
    assert master.algorithm == "jacobi" and master.rates["lag"] == 5
    master.initialize(sc.start_time, sc.stop_time)
    master.run(sc.stop_time)
    rec = master.recorder.arrays()
    assert master.recorder.names == ["lag.tau", "lag.gain", "lag.u", "lag.y", "lag.y_local"]
    np.testing.assert_allclose(rec["time"], [0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5])
    # the lag steps every 5 h = 0.05 s from the source's constant 0.5: y = 3 * 0.5 (1 - e^-t/tau)
    t = rec["time"] - 0.2
    np.testing.assert_allclose(rec["lag.y"], 1.5 * (1.0 - np.exp(-t / 0.5)), atol=1e-12)


def test_settings_come_back_after_a_master_reset(tmp_path):
    text = BASE + '[inputs]\n"lag.gain" = 4.0\n'
    master = load_scenario(write(tmp_path, text))
    sc = master.scenario
    master.initialize(sc.start_time, sc.stop_time)
    master.run(0.5)
    master.reset()
    assert master.get("source.level") == 1.0 and master.get("lag.gain") == 1.0  # start values
    sc.apply_settings(master)
    assert master.get("source.level") == 2.0 and master.get("lag.gain") == 4.0
    master.initialize(sc.start_time, sc.stop_time)
    master.run(sc.stop_time)
    assert master.get("lag.y") == pytest.approx(8.0 * (1.0 - math.exp(-4.0)), rel=1e-12)


def test_fmu_path_resolves_against_the_scenario_folder(tmp_path):
    (tmp_path / "sub").mkdir()
    path = write(tmp_path / "sub", """
[simulation]
step_size = 0.01
stop_time = 1.0
[components.plant]
fmu = "../models/plant.fmu"
""")
    err = expect_error(path, "components.plant.fmu", str(tmp_path / "models" / "plant.fmu"))
    assert "scenario's folder" in err.reason


def test_with_stop_time_checks_like_the_file(tmp_path):
    sc = read_scenario(write(tmp_path, BASE))
    assert sc.with_stop_time(2.5).stop_time == 2.5 and sc.with_stop_time(2.5).n_steps == 250
    with pytest.raises(ScenarioError, match="--stop-time: got -1.0 s, expected a time after"):
        sc.with_stop_time(-1.0, key="--stop-time")
    # a stop time of 1e300 s is a typo, not a run: refused before the solver meets it
    with pytest.raises(ScenarioError, match=r"1e\+302 steps of 0.01 s; expected at most 1e\+09"):
        sc.with_stop_time(1e300, key="--stop-time")


class Offset(Component):
    """shifted = y + offset; ``offset`` is a parameter that the constructor does not take."""

    def __init__(self) -> None:
        super().__init__([real("offset", "parameter", 0.0, "m"), real("y", "input", 0.0, "m"),
                          real("shifted", "output", 0.0, "m")])

    def _on_do_step(self, t: float, h: float) -> None:
        self._values[2] = self._values[1] + self._values[0]


def test_with_settings_sets_options_by_keyword_and_parameters_otherwise(tmp_path):
    text = BASE + f"""
[components.shift]
type = "{HERE}:Offset"

[[connect]]
from = "lag"
to = "shift"
"""
    sc = read_scenario(write(tmp_path, text))
    changed = sc.with_settings({"lag.tau": 0.5, "lag.gain": 3, "shift.offset": 1})
    assert changed.components["lag"].options == {"tau": 0.5, "gain": 3}   # Lag(tau, gain)
    assert changed.components["shift"].parameters == {"offset": 1.0}      # no such keyword
    assert sc.components["lag"].options == {"tau": 0.25}                  # the original kept
    master = changed.build()
    master.initialize(0.0, 1.0)
    master.run(1.0)
    arrays = master.recorder.arrays()
    t, y = arrays["time"], arrays["lag.y"]
    np.testing.assert_allclose(y, 2.0 * 3.0 * (1.0 - np.exp(-t / 0.5)), atol=1e-12)
    assert master.get("shift.shifted") == pytest.approx(master.get("lag.y") + 1.0, abs=1e-12)
    assert changed.resolved()["components"]["shift"]["parameters"] == {"offset": 1.0}


@pytest.mark.parametrize("settings, fragments", [
    ({"lag": 1.0}, ["--set lag", "expected COMPONENT.NAME=VALUE"]),
    ({"pump.tau": 1.0}, ["--set pump.tau", "names no component 'pump'", "source, lag"]),
    ({"source.lvl": True}, ["--set source.lvl", "got True", "Source(level=1.0) takes no option",
                            "finite number"]),
    ({"source.lvl": math.nan}, ["--set source.lvl", "finite number"]),
])
def test_bad_settings_are_one_line_errors(tmp_path, settings, fragments):
    sc = read_scenario(write(tmp_path, BASE))
    with pytest.raises(ScenarioError) as info:
        sc.with_settings(settings)
    msg = str(info.value)
    assert "\n" not in msg and msg.startswith(str(sc.path))
    for fragment in fragments:
        assert fragment in msg, msg


def test_an_unknown_parameter_setting_is_refused_when_built(tmp_path):
    sc = read_scenario(write(tmp_path, BASE)).with_settings({"source.lvl": 2.0})
    with pytest.raises(ScenarioError, match="source has no variable 'lvl'"):
        sc.build()


@pytest.mark.parametrize("text, expected", [
    ("plant.rolling_toes=true", ("plant.rolling_toes", True)),
    ("controller.pid.d = 20", ("controller.pid.d", 20)),
    ("plant.internal_step=2.5e-4", ("plant.internal_step", 2.5e-4)),
    ("plant.terrain=flat", ("plant.terrain", "flat")),
    ('plant.terrain="ramp"', ("plant.terrain", "ramp")),
    ("plant.ramp_angles_deg=[10, -10]", ("plant.ramp_angles_deg", [10, -10])),
    ("plant.when=1979-05-27", ("plant.when", "1979-05-27")),   # a TOML date: as written
])
def test_parse_setting_reads_toml_values(text, expected):
    assert parse_setting(text) == expected


@pytest.mark.parametrize("text", ["plant.rolling_toes", "plant=1", "=1", "plant.x=", ".x=1"])
def test_parse_setting_refuses_what_is_not_a_setting(text):
    with pytest.raises(ConfigurationError, match="expected COMPONENT.NAME=VALUE"):
        parse_setting(text)


def test_task_table_is_kept_as_written_and_ignored_by_the_master(tmp_path):
    doc = base_doc()
    doc["task"] = {"agent_period": 0.5, "observe": ["roll", "y"], "flag": True, "name": "a"}
    scenario = read_scenario(write(tmp_path, tomli_w.dumps(doc)))
    assert scenario.task == doc["task"]
    assert scenario.resolved()["task"] == doc["task"]
    assert read_scenario(write(tmp_path, BASE, "plain.toml")).task == {}
    assert "task" not in read_scenario(write(tmp_path, BASE, "plain.toml")).resolved()
    master = scenario.build()
    master.initialize()
    master.step()  # the task table changes nothing about the system


def test_scenario_error_is_a_configuration_error():
    err = ScenarioError("x.toml", "simulation.step_size", "bad\nvalue")
    assert isinstance(err, ConfigurationError) and str(err) == "x.toml: simulation.step_size: " \
        "bad value"


# ---------------------------------------------------------------------- every mistake
def _set(doc: dict, dotted: list[str], value) -> dict:
    doc = copy.deepcopy(doc)
    target = doc
    for k in dotted[:-1]:
        target = target[k] if not isinstance(target, list) else target[int(k)]
    if isinstance(target, list):
        target[int(dotted[-1])] = value
    else:
        target[dotted[-1]] = value
    return doc


def _del(doc: dict, dotted: list[str]) -> dict:
    doc = copy.deepcopy(doc)
    target = doc
    for k in dotted[:-1]:
        target = target[k] if not isinstance(target, list) else target[int(k)]
    del target[dotted[-1]]
    return doc


MISTAKES = [
    # (mutation of the base document, fragments the message must contain)
    (lambda d: _set(d, ["simulation", "step_size"], -0.01),
     ["simulation.step_size", "expected a number > 0"]),
    (lambda d: _set(d, ["simulation", "step_size"], 0),
     ["simulation.step_size", "expected a number > 0"]),
    (lambda d: _set(d, ["simulation", "stop_time"], 0.0),
     ["simulation.stop_time", "expected a time after start_time"]),
    (lambda d: _set(d, ["simulation", "start_time"], 2.0),
     ["simulation.stop_time", "expected a time after start_time = 2.0"]),
    (lambda d: _set(d, ["simulation", "stop_time"], 1.005),
     ["simulation.stop_time", "whole number of 0.01 s steps"]),
    (lambda d: _set(d, ["simulation", "algorithm"], "euler"),
     ["simulation.algorithm", '"gauss-seidel", "jacobi"']),
    (lambda d: _set(d, ["simulation", "step_size"], "1 ms"),
     ["simulation.step_size", "got a string '1 ms', expected a number > 0 (s)"]),
    (lambda d: _del(d, ["simulation", "stop_time"]), ["simulation.stop_time", "missing"]),
    (lambda d: _del(d, ["simulation"]), ["simulation: is missing"]),
    (lambda d: _del(d, ["components"]), ["components: is missing"]),
    (lambda d: _set(d, ["components"], {}), ["components: is empty"]),
    (lambda d: _set(d, ["simulaton"], {}), ["simulaton: unknown key", "simulation"]),
    (lambda d: _set(d, ["simulation", "stepsize"], 1), ["simulation.stepsize: unknown key"]),
    (lambda d: _set(d, ["components", "lag", "parms"], {}),
     ["components.lag.parms: unknown key", "parameters"]),
    (lambda d: _set(d, ["components", "lag", "type"], "nowhere_at_all:Lag"),
     ["components.lag.type", "cannot import module 'nowhere_at_all'"]),
    (lambda d: _set(d, ["components", "lag", "type"], "tests.cosim.test_scenario"),
     ["components.lag.type", 'expected an import path "module:Class"']),
    (lambda d: _set(d, ["components", "lag", "type"], f"{HERE}:Lagg"),
     ["components.lag.type", "has no 'Lagg'"]),
    (lambda d: _set(d, ["components", "lag", "type"], f"{HERE}:NotAComponent"),
     ["components.lag.type", "expected a subclass of cosim.Component"]),
    (lambda d: _set(d, ["components", "lag", "fmu"], "x.fmu"),
     ["components.lag", "exactly one of 'type'", "got both"]),
    (lambda d: _set(d, ["components", "lag", "rate"], 0),
     ["components.lag.rate", "expected an integer >= 1"]),
    (lambda d: _set(d, ["components", "lag", "rate"], 2.0),
     ["components.lag.rate", "got a number 2.0, expected an integer >= 1"]),
    (lambda d: _set(d, ["components", "lag", "options"], {"tau": -1.0}),
     ["components.lag.options", "ValueError: tau must be > 0 s, got -1.0"]),
    (lambda d: _set(d, ["components", "lag", "options"], {"taus": 1.0}),
     ["components.lag.options", "unexpected keyword argument 'taus'", "Lag(tau=0.5, gain=1.0)"]),
    (lambda d: _set(d, ["components", "lag", "parameters"], {"tauu": 1.0}),
     ["components.lag.parameters.tauu", "has no variable 'tauu'", "tau, gain"]),
    (lambda d: _set(d, ["components", "lag", "parameters"], {"u": 1.0}),
     ["components.lag.parameters.u", "is an input, expected a parameter"]),
    (lambda d: _set(d, ["components", "lag", "parameters"], {"tau": True}),
     ["components.lag.parameters.tau", "got a boolean True, expected a number"]),
    (lambda d: _set(d, ["components", "lag", "parameters"], {"tau": math.inf}),
     ["components.lag.parameters.tau", "expected a finite number"]),
    (lambda d: _set(d, ["components", "a.b"], {"type": f"{HERE}:Lag"}),
     ['components."a.b"', "without dots"]),
    (lambda d: _set(d, ["connect"], {"from": "source", "to": "lag"}),
     ["connect: got a table", "expected an array of tables"]),
    (lambda d: _set(d, ["connect", "0", "to"], "lagg"),
     ["connect[0].to", "no component 'lagg'", "source, lag"]),
    (lambda d: _set(d, ["connect", "0"], {"from": "lag", "to": "source"}),
     ["connect[0]", "no output of 'lag' has the name of an input of 'source'"]),
    (lambda d: _set(d, ["connect", "0"], {"from": "lag", "to": "lag"}),
     ["connect[0]", "to itself"]),
    (lambda d: _set(d, ["connect", "0", "too"], "lag"), ["connect[0].too: unknown key"]),
    (lambda d: _set(d, ["connections"], [["source.u", "lag.u"]]),
     ["connections[0]", "input lag.u is already connected by connect[0]"]),
    (lambda d: _set(_del(d, ["connect"]), ["connections"], [["source.u"]]),
     ["connections[0]", "expected a pair"]),
    (lambda d: _set(_del(d, ["connect"]), ["connections"], [["source.v", "lag.u"]]),
     ["connections[0][0]", "component 'source' has no variable 'v'"]),
    (lambda d: _set(_del(d, ["connect"]), ["connections"], [["source.u", "lag.y"]]),
     ["connections[0][1]", "lag.y is an output, expected an input"]),
    (lambda d: _set(_del(d, ["connect"]), ["connections"], [["lag.u", "source.level"]]),
     ["connections[0][0]", "lag.u is an input, expected an output"]),
    (lambda d: _set(_del(d, ["connect"]), ["connections"], [["sorce.u", "lag.u"]]),
     ["connections[0][0]", "names no component 'sorce'"]),
    (lambda d: _set(_del(d, ["connect"]), ["connections"], "source.u -> lag.u"),
     ["connections: got a string", "before the first [table]"]),
    (lambda d: _set(d, ["inputs"], {"lag.u": 1.0}),
     ['inputs."lag.u"', "driven by a connection, expected a free input"]),
    (lambda d: _set(d, ["inputs"], {"lag.y": 1.0}),
     ['inputs."lag.y"', "is an output, expected a free input or a parameter"]),
    (lambda d: _set(d, ["inputs"], {"lag.nothing": 1.0}),
     ['inputs."lag.nothing"', "has no variable 'nothing'"]),
    (lambda d: _set(d, ["inputs"], {"lag": 1.0}),
     ["inputs.lag", "expected a variable name 'component.variable'"]),
    (lambda d: _set(d, ["inputs"], {"source.level": "high"}),
     ['inputs."source.level"', "expected a number"]),
    (lambda d: _set(d, ["record", "variables"], ["lag.yy"]),
     ["record.variables[0]", "has no variable 'yy'"]),
    (lambda d: _set(d, ["record", "variables"], ["lag.*z"]),
     ["record.variables[0]", "pattern 'lag.*z' matches no variable"]),
    (lambda d: _set(d, ["record", "variables"], []),
     ["record.variables", "expected a non-empty array"]),
    (lambda d: _set(d, ["record", "variables"], "lag.y"),
     ["record.variables", "got a string 'lag.y', expected a non-empty array"]),
    (lambda d: _set(d, ["record", "decimation"], 0),
     ["record.decimation", "expected an integer >= 1"]),
    (lambda d: _set(d, ["record", "every"], 2), ["record.every: unknown key"]),
    (lambda d: _set(d, ["plots"], [{"title": "x"}]), ["plots[0].variables: is missing"]),
    (lambda d: _set(d, ["plots"], [{"title": "x", "variables": ["lag.q?"]}]),
     ["plots[0].variables[0]", "matches no variable"]),
    (lambda d: _set(d, ["plots"], [{"title": "", "variables": ["lag.y"]}]),
     ["plots[0].title", "expected a non-empty title"]),
    (lambda d: _set(d, ["plots"], [{"title": "x", "variables": ["lag.y"], "ylim": 1}]),
     ["plots[0].ylim: unknown key"]),
    (lambda d: _set(d, ["description"], 3), ["description: got an integer 3"]),
    (lambda d: _set(d, ["task"], {"period": {"value": 1.0}}),
     ["task.period", "got a table", "expected a number, string, boolean or an array"]),
    (lambda d: _set(d, ["task"], {"period": [1.0, {"a": 1}]}),
     ["task.period", "expected a number, string, boolean or an array"]),
    (lambda d: _set(d, ["task"], "fast"), ["task: got a string 'fast', expected a table"]),
]


@pytest.mark.parametrize("mutate, fragments", MISTAKES,
                         ids=[f[1][0].split(":")[0] + f"-{i}" for i, f in enumerate(MISTAKES)])
def test_every_mistake_is_one_line_naming_file_key_and_expectation(tmp_path, mutate, fragments):
    path = write(tmp_path, tomli_w.dumps(mutate(base_doc())))
    expect_error(path, *fragments)


def test_toml_syntax_error_names_its_line(tmp_path):
    text = BASE.replace("stop_time = 1.0", "stop_time = 1.0 s")
    line = text.splitlines().index("stop_time = 1.0 s") + 1
    expect_error(write(tmp_path, text), f"line {line}: TOML syntax error")


def test_unterminated_string_at_end_names_the_last_line(tmp_path):
    text = BASE + 'title = "open'
    expect_error(write(tmp_path, text), f"line {text.count(chr(10)) + 1}: TOML syntax error")


def test_missing_file_folder_and_binary(tmp_path):
    expect_error(tmp_path / "none.toml", "no such file")
    expect_error(tmp_path, "is a folder")
    bad = tmp_path / "b.toml"
    bad.write_bytes(b"# ok\n\xff\xfe")
    expect_error(bad, "line 2: is not UTF-8 text")


class AngleSink(Component):
    """An input in rad, to provoke a unit mismatch."""

    def __init__(self) -> None:
        super().__init__([real("u", "input", 0.0, "rad"), real("y", "output", 0.0, "rad")])


CONNECTED = f"""
connections = [["source.u", "lag.u"], ["lag.y", "other.TARGET"]]
[simulation]
step_size = 0.01
stop_time = 1.0
[components.source]
type = "{HERE}:Source"
[components.lag]
type = "{HERE}:Lag"
[components.other]
type = "{HERE}:CLASS"
"""


def test_master_error_is_reported_with_the_connection_key(tmp_path):
    """A unit mismatch is caught by the Master's own check and re-raised with the key."""
    text = CONNECTED.replace("TARGET", "u").replace("CLASS", "AngleSink")
    expect_error(write(tmp_path, text), "connections[1]: connection lag.y -> other.u: unit "
                 "mismatch")


class Feedthrough(Component):
    """y = 2 u within the step (direct feedthrough)."""

    def __init__(self) -> None:
        super().__init__([real("u", "input", 0.0, "m"), real("y", "output", 0.0, "m")],
                         feedthrough={"y": ["u"]})

    def _on_do_step(self, t: float, h: float) -> None:
        self._values[1] = 2.0 * self._values[0]


def test_an_algebraic_loop_is_reported_with_a_connection_key(tmp_path):
    text = f"""
connections = [["a.y", "b.u"], ["b.y", "a.u"]]
[simulation]
step_size = 0.01
stop_time = 1.0
[components.a]
type = "{HERE}:Feedthrough"
[components.b]
type = "{HERE}:Feedthrough"
"""
    err = expect_error(write(tmp_path, text), "algebraic loop")
    assert err.key in ("connections[0]", "connections[1]")
    # Jacobi reads only the previous outputs: no order to find, the same file loads
    jacobi = text.replace("stop_time = 1.0", 'stop_time = 1.0\nalgorithm = "jacobi"')
    assert load_scenario(write(tmp_path, jacobi, "jacobi.toml")).algorithm == "jacobi"


def test_connecting_a_parameter_is_refused_with_its_key(tmp_path):
    text = CONNECTED.replace("TARGET", "gain").replace("CLASS", "Lag")
    expect_error(write(tmp_path, text), "connections[1][1]", "other.gain is a parameter")


def test_failed_build_terminates_what_it_constructed(tmp_path):
    made: list[Component] = []

    class Tracking(Lag):
        def __init__(self, **kw):
            super().__init__(**kw)
            made.append(self)

    globals()["Tracking"] = Tracking
    try:
        text = BASE.replace(f"{HERE}:Lag", f"{HERE}:Tracking").replace(
            '"lag.y", "source.u"', '"lag.y", "source.nothing"')
        expect_error(write(tmp_path, text), "record.variables[1]")
        assert made and all(c.lifecycle.value == "terminated" for c in made)
    finally:
        del globals()["Tracking"]


# ---------------------------------------------------------------------- property tests
_TYPED_LEAVES = {
    # path: (kind, allowed)  kinds: number, positive, integer, string, strings
    ("simulation", "step_size"): "positive",
    ("simulation", "stop_time"): "number",
    ("simulation", "start_time"): "number",
    ("simulation", "algorithm"): "string",
    ("components", "lag", "type"): "string",
    ("components", "lag", "rate"): "integer",
    ("components", "lag", "options"): "table",
    ("components", "lag", "parameters"): "table",
    ("components", "source"): "table",
    ("connect", "0", "from"): "string",
    ("record", "variables"): "strings",
    ("record", "decimation"): "integer",
    ("record",): "table",
    ("simulation",): "table",
}

_toml_scalars = st.one_of(
    st.booleans(), st.integers(-10**6, 10**6),
    st.floats(allow_nan=False, allow_infinity=False, width=32),
    st.text(st.characters(blacklist_categories=("Cs",)), max_size=8),
)
_toml_values = st.recursive(
    _toml_scalars,
    lambda inner: st.one_of(st.lists(inner, max_size=3),
                            st.dictionaries(st.text("abc_", min_size=1, max_size=4), inner,
                                            max_size=3)),
    max_leaves=6,
)


def _is_kind(value, kind: str) -> bool:
    number = isinstance(value, int | float) and not isinstance(value, bool)
    return {
        "number": number,
        "positive": number,
        "integer": isinstance(value, int) and not isinstance(value, bool),
        "string": isinstance(value, str),
        "strings": isinstance(value, list) and bool(value)
        and all(isinstance(v, str) for v in value),
        "table": isinstance(value, dict),
    }[kind]


@PROPERTY
@given(leaf=st.sampled_from(sorted(_TYPED_LEAVES)), value=_toml_values)
def test_property_a_value_of_the_wrong_type_is_named(tmp_path_factory, leaf, value):
    kind = _TYPED_LEAVES[leaf]
    assume(not _is_kind(value, kind))  # the right type: other tests check values
    doc = _set(base_doc(), list(leaf), value)
    path = write(tmp_path_factory.mktemp("wrong"), tomli_w.dumps(doc))
    key = ".".join(leaf).replace(".0.", "[0].")
    err = expect_error(path, key)
    assert "expected" in err.reason


_ALLOWED = {
    (): {"extends", "description", "connections", "simulation", "components", "connect",
         "inputs", "record", "plots"},
    ("simulation",): {"step_size", "stop_time", "start_time", "algorithm"},
    ("components", "lag"): {"type", "fmu", "rate", "options", "parameters"},
    ("connect", "0"): {"from", "to"},
    ("record",): {"variables", "decimation"},
    ("plots", "0"): {"title", "variables"},
}


@PROPERTY
@given(table=st.sampled_from(sorted(_ALLOWED)),
       key=st.text(st.characters(blacklist_categories=("Cs",)), min_size=1, max_size=10),
       value=_toml_values)
def test_property_an_unknown_key_anywhere_is_named(tmp_path_factory, table, key, value):
    assume(key not in _ALLOWED[table])
    doc = base_doc()
    doc["plots"] = [{"title": "y", "variables": ["lag.y"]}]
    doc = _set(doc, [*table, key], value)
    path = write(tmp_path_factory.mktemp("unknown"), tomli_w.dumps(doc))
    err = expect_error(path, "unknown key")
    prefix = ".".join(table).replace(".0", "[0]")
    assert err.key == (f"{prefix}." if prefix else "") + toml_key(key)


_LAG_VARIABLES = {"tau", "gain", "u", "y", "y_local"}


@PROPERTY
@given(var=st.text("abcdefgilnoprstuy_.", min_size=1, max_size=8),
       where=st.sampled_from(["record", "inputs", "plots", "connections"]))
def test_property_an_unknown_variable_is_named_wherever_it_is_used(tmp_path_factory, var,
                                                                    where):
    assume(var not in _LAG_VARIABLES)
    name = f"lag.{var}"
    doc = base_doc()
    if where == "record":
        doc["record"]["variables"] = ["lag.y", name]
        key = "record.variables[1]"
    elif where == "inputs":
        doc["inputs"] = {name: 1.0}
        key = f"inputs.{toml_key(name)}"
    elif where == "plots":
        doc["plots"] = [{"title": "t", "variables": [name]}]
        key = "plots[0].variables[0]"
    else:
        del doc["connect"]
        doc["connections"] = [["source.u", name]]
        key = "connections[0][1]"
    err = expect_error(write(tmp_path_factory.mktemp("var"), tomli_w.dumps(doc)), key)
    assert err.key == key and f"has no variable {var!r}" in err.reason


@PROPERTY
@given(step=st.floats(-1.0, 0.0), rate=st.integers(-5, 0), decimation=st.integers(-5, 0),
       back=st.floats(0.0, 10.0), which=st.sampled_from(["step", "rate", "decimation", "stop"]))
def test_property_out_of_range_numbers_are_refused(tmp_path_factory, step, rate, decimation,
                                                   back, which):
    doc = base_doc()
    if which == "step":
        doc["simulation"]["step_size"], key = step, "simulation.step_size"
    elif which == "rate":
        doc["components"]["lag"]["rate"], key = rate, "components.lag.rate"
    elif which == "decimation":
        doc["record"]["decimation"], key = decimation, "record.decimation"
    else:
        doc["simulation"]["stop_time"], key = -back, "simulation.stop_time"
    expect_error(write(tmp_path_factory.mktemp("range"), tomli_w.dumps(doc)), key)


@PROPERTY
@given(cut=st.integers(0, len(BASE)), junk=st.sampled_from(["", "=", "[", "]]", '"', "x", "\n[a"]))
def test_property_a_damaged_file_loads_or_fails_in_one_line(tmp_path_factory, cut, junk):
    path = write(tmp_path_factory.mktemp("cut"), BASE[:cut] + junk + BASE[cut:][:5])
    try:
        master = load_scenario(path)
    except ScenarioError as err:
        assert "\n" not in str(err) and str(path) in str(err)
    else:
        assert isinstance(master, Master)


@PROPERTY
@given(step=st.sampled_from([0.001, 0.002, 0.01]), steps=st.integers(1, 50),
       start=st.sampled_from([0.0, 0.5, -1.0]), rate=st.integers(1, 4),
       decimation=st.integers(1, 4), level=st.floats(-5, 5), tau=st.floats(0.01, 5),
       algorithm=st.sampled_from(["gauss-seidel", "jacobi"]))
def test_property_the_resolved_form_reads_back_to_the_same_system(
        tmp_path_factory, step, steps, start, rate, decimation, level, tau, algorithm):
    doc = base_doc()
    doc["simulation"].update(step_size=step, stop_time=start + steps * step, start_time=start,
                             algorithm=algorithm)
    doc["components"]["lag"].update(rate=rate, options={"tau": tau})
    doc["components"]["source"]["parameters"] = {"level": level}
    doc["record"]["decimation"] = decimation
    folder = tmp_path_factory.mktemp("resolved")
    master = load_scenario(write(folder, tomli_w.dumps(doc)))
    resolved = master.scenario.resolved(master)
    again = load_scenario(write(folder, tomli_w.dumps(resolved), "again.toml"))
    a, b = master.scenario, again.scenario
    assert (a.step_size, a.stop_time, a.start_time, a.algorithm, a.decimation) == \
        (b.step_size, b.stop_time, b.start_time, b.algorithm, b.decimation)
    assert again.recorder.names == master.recorder.names
    assert [c for c in again.connections] == [c for c in master.connections]
    assert b.components["source"].parameters == {"level": level}
    assert b.components["lag"].parameters == {"tau": tau, "gain": 1.0}
    assert again.scenario.resolved(again) == resolved


def test_the_resolved_scenario_written_with_a_header_reads_back_equal(tmp_path):
    doc = base_doc()
    doc["description"] = 'quotes " and a\ttab'
    doc["components"]["lag"]["options"]["gain"] = 1.5
    doc["task"] = {"seed": 3, "randomize_parameters": {"source.level": [1.0, 2.0]}}
    master = load_scenario(write(tmp_path, tomli_w.dumps(doc)))
    resolved = master.scenario.resolved(master)
    text = "# a header comment\n# on two lines\n" + tomli_w.dumps(resolved)
    assert tomllib.loads(text) == resolved
    again = load_scenario(write(tmp_path, text, "again.toml"))
    assert again.scenario.resolved(again) == resolved
    assert (again.scenario.description, again.scenario.task) == \
        (master.scenario.description, master.scenario.task)


# ---------------------------------------------------------------------- an FMU in a scenario
def test_an_fmu_with_a_relative_path_runs_in_a_scenario(tmp_path):
    fmu_build = pytest.importorskip("tests.cosim.fmu_build")
    if fmu_build.c_compiler() is None:
        pytest.skip("no C compiler to build the test FMU")
    fmu_build.build_first_order(tmp_path / "models", fmi_version=2, model_identifier="Lag2")
    (tmp_path / "scen").mkdir()
    path = write(tmp_path / "scen", f"""
connections = [["source.u", "lag.u"]]
[simulation]
step_size = 0.05
stop_time = 1.0
[components.source]
type = "{HERE}:Source"
parameters = {{ level = 3.0 }}
[components.lag]
fmu = "../models/Lag2.fmu"
options = {{ validate = false }}
parameters = {{ k = 2.0 }}
[record]
variables = ["lag.y", "lag.z"]
[[plots]]
title = "lag"
variables = ["lag.*"]
""")
    master = load_scenario(path)
    try:
        sc = master.scenario
        assert sc.components["lag"].fmu == (tmp_path / "models" / "Lag2.fmu").resolve()
        changed = sc.with_settings({"lag.k": 3, "lag.validate": True}).components["lag"]
        assert changed.parameters == {"k": 3.0} and changed.options == {"validate": True}
        names = master.recorder.names
        assert names[:2] == ["lag.y", "lag.z"] and "lag.yu" in names and "lag.k" in names
        # the glob takes the FMU's Integer and Boolean variables too, but not its String
        assert {"lag.steps", "lag.fail_status", "lag.hold"} <= set(names)
        assert "lag.label" not in names
        master.initialize(sc.start_time, sc.stop_time)
        master.run(sc.stop_time)
        rec = master.recorder.arrays()
        np.testing.assert_allclose(rec["lag.y"], 3.0 * (1.0 - np.exp(-2.0 * rec["time"])),
                                   rtol=1e-12, atol=1e-12)
        resolved = sc.resolved(master)
        assert resolved["components"]["lag"]["fmu"] == str(sc.components["lag"].fmu)
        assert resolved["components"]["lag"]["parameters"]["k"] == 2.0
        assert "label" not in resolved["components"]["lag"]["parameters"]  # a String
    finally:
        master.terminate()
    text = path.read_text().replace('variables = ["lag.y", "lag.z"]', 'variables = ["lag.label"]')
    path.write_text(text)
    expect_error(path, "record.variables[0]",
                 "lag.label is a String; expected a Real, Integer or Boolean variable")


# ---------------------------------------------------------------------- extends and overlays
def test_extends_merges_tables_key_by_key_and_replaces_values_and_arrays(tmp_path):
    (tmp_path / "base").mkdir()
    write(tmp_path / "base", BASE + """
[[plots]]
title = "both"
variables = ["lag.y", "source.u"]

[task]
angles = [1, 2]
randomize_parameters = { "lag.tau" = [0.1, 0.2] }
""", "base.toml")
    path = write(tmp_path, f"""
extends = "base/base.toml"
description = "top"

[simulation]
stop_time = 2.0

[components.lag]
options = {{ gain = 3.0 }}
parameters = {{ gain = 3.0 }}

[components.extra]
type = "{HERE}:Source"

[[plots]]
title = "lag"
variables = ["lag.y"]

[task]
angles = [3]
""")
    data = compose_scenario(path)
    assert "extends" not in data and data["description"] == "top"
    assert data["simulation"] == {"step_size": 0.01, "stop_time": 2.0}
    # inline tables merge into the base's, new components join the base's
    assert data["components"]["lag"]["options"] == {"tau": 0.25, "gain": 3.0}
    assert data["components"]["source"]["parameters"] == {"level": 2.0}
    assert list(data["components"]) == ["source", "lag", "extra"]
    # arrays and arrays of tables replace; [[connect]] not given stays the base's
    assert data["plots"] == [{"title": "lag", "variables": ["lag.y"]}]
    assert data["connect"] == [{"from": "source", "to": "lag"}]
    assert data["task"] == {"angles": [3], "randomize_parameters": {"lag.tau": [0.1, 0.2]}}
    sc = read_scenario(path)
    assert sc.path == path.resolve() and sc.name == "s" and sc.stop_time == 2.0
    assert sc.components["lag"].options == {"tau": 0.25, "gain": 3.0}
    assert "extends" not in sc.resolved()


def test_a_list_of_bases_applies_in_order_each_with_its_own_extends(tmp_path):
    write(tmp_path, BASE, "root.toml")
    write(tmp_path, 'extends = "root.toml"\n[components.lag]\noptions = { tau = 0.5 }\n',
          "slow.toml")
    write(tmp_path, '[components.lag]\noptions = { tau = 0.75, gain = 2.0 }\n'
          '[simulation]\nstop_time = 3.0\n', "slower.toml")
    path = write(tmp_path, 'extends = ["slow.toml", "slower.toml"]\n'
                 '[components.lag.options]\ngain = 4.0\n')
    sc = read_scenario(path)
    assert sc.components["lag"].options == {"tau": 0.75, "gain": 4.0}
    assert (sc.step_size, sc.stop_time) == (0.01, 3.0)
    assert read_scenario(write(tmp_path, 'extends = ["slower.toml", "slow.toml"]\n', "b.toml")
                         ).components["lag"].options == {"tau": 0.5, "gain": 2.0}


def test_a_cycle_of_extends_is_one_line_naming_the_chain(tmp_path):
    write(tmp_path, 'extends = "b.toml"\n', "a.toml")
    write(tmp_path, 'extends = ["c.toml", "a.toml"]\n', "b.toml")
    write(tmp_path, BASE, "c.toml")
    with pytest.raises(ScenarioError) as info:
        read_scenario(tmp_path / "a.toml")
    assert str(info.value) == (f"{tmp_path / 'b.toml'}: extends[1]: extends form a cycle: "
                               "a.toml -> b.toml -> a.toml; expected bases that do not extend "
                               "their own extenders")
    with pytest.raises(ScenarioError, match=r"a\.toml: extends: extends form a cycle: "
                       r"b\.toml -> a\.toml -> b\.toml;"):
        read_scenario(tmp_path / "b.toml")
    expect_error(write(tmp_path, 'extends = "self.toml"\n', "self.toml"),
                 "self.toml -> self.toml")
    # two bases sharing one base is not a cycle
    write(tmp_path, 'extends = "c.toml"\n', "d.toml")
    write(tmp_path, 'extends = "c.toml"\n', "e.toml")
    read_scenario(write(tmp_path, 'extends = ["d.toml", "e.toml"]\n', "f.toml"))


def test_a_missing_or_bad_base_is_one_line_naming_who_asked(tmp_path):
    path = write(tmp_path, 'extends = "bases/none.toml"\n')
    err = expect_error(path, "extends: no such file", str(tmp_path / "bases" / "none.toml"))
    assert err.path == str(path)
    expect_error(write(tmp_path, "extends = 3\n"), "extends: got an integer 3, expected the "
                 "path of a scenario file")
    expect_error(write(tmp_path, 'extends = ["", 1]\n'), "extends[0]: got a string ''")
    # a base's own mistakes name the base
    write(tmp_path, BASE.replace("stop_time = 1.0", "stop_time = 1.0 s"), "broken.toml")
    with pytest.raises(ScenarioError, match=r"broken\.toml: line \d+: TOML syntax error"):
        read_scenario(write(tmp_path, 'extends = "broken.toml"\n'))


def test_a_key_one_base_wrote_is_reported_in_that_base(tmp_path):
    (tmp_path / "lib").mkdir()
    base = write(tmp_path / "lib", BASE.replace("tau = 0.25", "tau = 0.25, taus = 1.0"),
                 "base.toml")
    path = write(tmp_path, 'extends = "lib/base.toml"\n[simulation]\nstop_time = 2.0\n')
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert info.value.path == str(base) and info.value.key == "components.lag.options.taus"
    assert "unexpected keyword argument 'taus'" in str(info.value)
    # a key the file itself writes names the file
    path.write_text('extends = "lib/base.toml"\n[simulation]\nstop_time = -2.0\n')
    err = expect_error(path, "simulation.stop_time")
    assert err.path == str(path)
    # an option of another class's: both files are named
    path.write_text(f'extends = "lib/base.toml"\n[components.lag]\ntype = "{HERE}:Source"\n')
    base.write_text(BASE)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert info.value.path == str(base) and info.value.key == "components.lag.options.tau"
    assert f"the type in {path.resolve()}" in str(info.value)


def test_fmu_paths_of_a_base_resolve_against_its_folder_and_an_fmu_replaces_a_type(tmp_path):
    (tmp_path / "lib" / "models").mkdir(parents=True)
    write(tmp_path / "lib", BASE + '[components.plant]\nfmu = "models/p.fmu"\n', "base.toml")
    data = compose_scenario(write(tmp_path, 'extends = "lib/base.toml"\n'))
    assert data["components"]["plant"] == {"fmu": str(tmp_path / "lib" / "models" / "p.fmu")}
    data = compose_scenario(tmp_path / "s.toml",
                            [{"components": {"lag": {"fmu": "/abs/lag.fmu"}}}])
    assert data["components"]["lag"] == {"fmu": "/abs/lag.fmu"}
    assert data["connect"] == [{"from": "source", "to": "lag"}]


def test_overlays_merge_in_order_over_the_resolved_scenario(tmp_path):
    path = write(tmp_path, BASE)
    write(tmp_path, "[components.lag]\noptions = { gain = 2.0 }\n", "base_overlay.toml")
    one = write(tmp_path, 'extends = "base_overlay.toml"\n'
                '[components.lag]\noptions = { tau = 0.5 }\n', "one.toml")
    two = write(tmp_path, "[components.lag.options]\ntau = 0.125\n", "two.toml")
    sc = read_scenario(path, [one, two])
    assert sc.components["lag"].options == {"tau": 0.125, "gain": 2.0}
    assert sc.path == path.resolve()
    assert read_scenario(path, [two, one]).components["lag"].options == {"tau": 0.5,
                                                                          "gain": 2.0}
    # the resolved form is the merged one: it rebuilds without the overlay files
    master = sc.build()
    resolved = sc.resolved(master)
    again = read_scenario(write(tmp_path, tomli_w.dumps(resolved), "again.toml"))
    assert again.components["lag"].options == {"tau": 0.125, "gain": 2.0}
    assert read_scenario(path).components["lag"].options == {"tau": 0.25}
    with pytest.raises(ScenarioError, match="none.toml: no such file"):
        read_scenario(path, [tmp_path / "none.toml"])
    with pytest.raises(ScenarioError, match="extends: is in an overlay table given directly"):
        read_scenario(path, [{"extends": "one.toml"}])


def test_settings_after_overlays_name_the_scenario_not_the_overlay(tmp_path):
    path = write(tmp_path, BASE)
    over = write(tmp_path, "[components.lag]\nparameters = { gain = 2.0 }\n", "over.toml")
    sc = read_scenario(path, [over]).with_settings({"lag.nope": 1.0})
    with pytest.raises(ScenarioError) as info:
        sc.build()
    assert info.value.path == str(path.resolve()), info.value


@pytest.mark.parametrize("text", ["x = " + "[" * 5000 + "]" * 5000,
                                  "x = " + "{a = " * 5000 + "1" + "}" * 5000])
def test_a_file_nested_too_deeply_is_one_line(tmp_path, text):
    expect_error(write(tmp_path, text), "nested too deeply")
    path = write(tmp_path, BASE)
    with pytest.raises(ScenarioError, match="nested too deeply"):
        read_scenario(path, [write(tmp_path, text, "deep.toml")])
