"""FmuComponent on real FMUs built at test time (C FMUs for FMI 2.0 and 3.0, pythonfmu).

The model in every FMU is the first-order lag dy/dt = k (u - y), stepped exactly with u
held, so each step can be checked against y(t) = u + (y0 - u) exp(-k t).
"""

from __future__ import annotations

import copy
import gc
import math
import os
import pickle
import tempfile
import zipfile
from pathlib import Path

import numpy as np
import pytest

from cosim import Component, LifecycleError, Master, StepFailed, StopRequested, real
from cosim.errors import AlgebraicLoopError, ConfigurationError
from cosim.fmu import FmuComponent, FmuCopyError, FmuError
from tests.cosim import fmu_build


# ---------------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def built(tmp_path_factory) -> dict[str, Path]:
    """The C FMUs, compiled once per module: FMI 2 and 3, with and without FMU states."""
    if fmu_build.c_compiler() is None:
        pytest.skip("building the C test FMUs needs a C compiler")
    root = tmp_path_factory.mktemp("fmus")
    out = {}
    for version in (2, 3):
        library = fmu_build.compile_first_order(version, f"FirstOrder{version}", root / "build")
        out[f"library{version}"] = library
        out[f"fmi{version}"] = fmu_build.build_first_order(root, version, library=library)
        out[f"fmi{version}-nostate"] = fmu_build.build_first_order(
            root / "nostate", version, can_get_and_set_state=False, library=library)
    return out


@pytest.fixture(params=[2, 3], ids=["fmi2", "fmi3"])
def path(request, built) -> Path:
    return built[f"fmi{request.param}"]


@pytest.fixture
def own_tmp(tmp_path, monkeypatch) -> Path:
    """Make tempfile.mkdtemp create its folders in a fresh folder we can inspect."""
    folder = tmp_path / "tmp"
    folder.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(folder))
    return folder


@pytest.fixture
def fmu(path, own_tmp):
    component = FmuComponent(path)
    yield component
    component.terminate()
    assert list(own_tmp.iterdir()) == [], "the extracted FMU was not removed"


def started(component: FmuComponent, **values) -> FmuComponent:
    for name, value in values.items():
        component.set(name, value)
    component.setup_experiment(0.0)
    component.enter_initialization_mode()
    component.exit_initialization_mode()
    return component


def lag(y0: float, u: float, k: float, t: float) -> float:
    return u + (y0 - u) * math.exp(-k * t)


# ---------------------------------------------------------------------- model description
def test_model_description_comes_from_the_fmu(fmu):
    md = fmu.model_description
    assert fmu.fmi_version == ("2.0" if "2" in fmu.path.stem else "3.0")
    assert md.names()[:12] == ["k", "u", "y", "y0", "d", "yu", "z", "fail_time", "steps",
                               "fail_status", "hold", "label"]
    k = md.variable("k")
    assert (k.value_reference, k.causality.value, k.variability.value, k.type, k.start,
            k.unit, k.description) == (0, "parameter", "fixed", "Real", 1.0, "1/s",
                                       "rate of the lag")
    assert md.variable("d").variability.value == "tunable"
    assert md.variable("y").start is None and md.variable("y").causality.value == "output"
    assert (md.variable("steps").type, md.variable("steps").value_reference) == ("Integer", 8)
    assert (md.variable("hold").type, md.variable("hold").start) == ("Boolean", False)
    assert (md.variable("label").type, md.variable("label").start) == ("String",
                                                                       "first order lag")
    assert md.variable("fail_time").unit == "s"
    # ModelStructure: yu lists u; z gives no dependencies (so: all inputs); y, steps none.
    assert md.feedthrough == {"yu": frozenset({"u"}), "z": frozenset({"u", "hold"})}
    assert md.depends_directly("yu", "u") and not md.depends_directly("y", "u")


def with_aliases(**aliases: tuple) -> tuple[fmu_build.Var, ...]:
    """The test model's variables, with extra alias names for some of them."""
    return tuple(fmu_build.Var(**{**v.__dict__, "aliases": aliases[v.name]})
                 if v.name in aliases else v for v in fmu_build.FIRST_ORDER_VARIABLES)


@pytest.mark.parametrize("version", [2, 3])
def test_aliases_and_arrays(built, tmp_path, own_tmp, version):
    variables = with_aliases(y=("y_alias",)) + (
        fmu_build.Var("gains", 20, "Integer", "local", "discrete", None, None,
                      "an Int32 array (not carried)", fmi3_only=True, dimension=3),)
    p = fmu_build.build_first_order(tmp_path, version, library=built[f"library{version}"],
                                    variables=variables)
    fmu = started(FmuComponent(p), u=1.0)
    assert fmu.aliases == {"y_alias": "y"}
    md = fmu.model_description
    assert md.has("y_alias") and "y_alias" not in md.names()
    assert md.variable("y_alias") is md.variable("y")
    assert md.aliases["y_alias"].variable == "y"
    assert fmu.skipped_variables == (["gains"] if version == 3 else [])
    fmu.do_step(0.0, 0.5)
    assert fmu.get("y_alias") == fmu.get("y") == pytest.approx(lag(0.0, 1.0, 1.0, 0.5))
    assert fmu.variable("y_alias").name == "y"
    fmu.terminate()


def test_fmi3_aliases_resolve_everywhere_with_their_display_unit(built, tmp_path, own_tmp):
    variables = with_aliases(y=("level",), u=("command",),
                             fail_time=(("deadline", "ms"), "fail_after"))
    p = fmu_build.build_first_order(tmp_path, 3, library=built["library3"],
                                    variables=variables)
    plant = FmuComponent(p)
    md = plant.model_description
    deadline = md.aliases["deadline"]
    assert (deadline.variable, deadline.display_unit) == ("fail_time", "ms")
    assert md.aliases["fail_after"].display_unit == ""
    assert md.variable("deadline").unit == "s"               # values stay in the unit
    for alias, name in [("level", "y"), ("command", "u"), ("deadline", "fail_time")]:
        assert md.variable(alias).value_reference == md.variable(name).value_reference
        assert plant.value_reference(alias) == plant.value_reference(name)
    assert plant.aliases == {"level": "y", "command": "u", "deadline": "fail_time",
                             "fail_after": "fail_time"}
    master = Master({"plant": plant, "controller": PController(3.0, 1.0)},
                    [("plant.level", "controller.y"), ("controller.u", "plant.command")],
                    step_size=0.1)
    assert [str(c) for c in master.connections] == ["plant.y -> controller.y",
                                                    "controller.u -> plant.u"]
    master.set("plant.deadline", 0.25)
    assert master.get("plant.fail_time") == 0.25
    with pytest.raises(ConfigurationError, match="driven by the connection"):
        master.set("plant.command", 1.0)
    rec = master.add_recorder(["plant.level", "plant.y"])
    master.initialize()
    master.run(0.2)
    data = rec.arrays()
    assert np.array_equal(data["plant.level"], data["plant.y"])
    assert master.get("plant.level") == plant.get("y")
    with pytest.raises(StepFailed):
        master.step()                              # deadline (fail_time) 0.25 s
    master.terminate()


# ---------------------------------------------------------------------- FMI 3 arrays
@pytest.fixture
def array_fmu(built, tmp_path) -> Path:
    """The FMI 3 lag with the arrays y_vec = A u_vec (A 2x2, vectors sized by n)."""
    deps = {**fmu_build.FIRST_ORDER_OUTPUT_DEPENDENCIES, **fmu_build.ARRAY_OUTPUT_DEPENDENCIES}
    return fmu_build.build_first_order(
        tmp_path, 3, library=built["library3"],
        variables=fmu_build.FIRST_ORDER_VARIABLES + fmu_build.ARRAY_VARIABLES,
        dependencies=deps)


def test_fmi3_array_elements_are_variables(array_fmu, own_tmp):
    fmu = FmuComponent(array_fmu)
    md = fmu.model_description
    assert fmu.skipped_variables == []
    names = md.names()
    assert names[names.index("n"):] == ["n", "u_vec[1]", "u_vec[2]", "y_vec[1]", "y_vec[2]",
                                        "A[1,1]", "A[1,2]", "A[2,1]", "A[2,2]"]
    a = fmu.arrays["A"]
    assert (a.shape, a.elements, a.start) == ((2, 2), ("A[1,1]", "A[1,2]", "A[2,1]",
                                                       "A[2,2]"), (1.0, 2.0, 3.0, 4.0))
    assert fmu.arrays["u_vec"].shape == (2,)                 # from the structural n
    refs = [md.variable(n).value_reference for n in md.names()]
    assert len(set(refs)) == len(refs)
    assert md.variable("A[1,2]").start == 2.0
    assert md.variable("u_vec[2]").causality.value == "input"
    assert md.feedthrough["y_vec[1]"] == frozenset({"u_vec[1]", "u_vec[2]"})
    fmu.set("A[1,2]", 5.0)                                   # the other three keep theirs
    assert fmu.get("A[1,2]") == 5.0 and fmu.get("A[2,1]") == 3.0
    started(fmu)
    np.testing.assert_array_equal(
        fmu.get_real([md.variable(f"A[{i},{j}]").value_reference
                      for i in (1, 2) for j in (1, 2)]), [1.0, 5.0, 3.0, 4.0])
    fmu.set("u_vec[1]", 1.0)
    fmu.set("u_vec[2]", 2.0)
    fmu.set("u_vec[1]", 3.0)                                 # u_vec[2] stays 2
    assert (fmu.get("y_vec[1]"), fmu.get("y_vec[2]")) == (1 * 3 + 5 * 2, 3 * 3 + 4 * 2)
    snap = fmu.get_state()
    fmu.set("u_vec[2]", 0.0)
    fmu.set_state(snap)
    fmu.set("u_vec[1]", 1.0)                                 # u_vec[2] is 2 again
    assert fmu.get("y_vec[2]") == 3 * 1 + 4 * 2
    with pytest.raises(LifecycleError, match="'A\\[1,1\\]'.*only be set before"):
        fmu.set("A[1,1]", 0.0)
    with pytest.raises(ConfigurationError, match="'y_vec\\[1\\]' is output"):
        fmu.set("y_vec[1]", 0.0)
    fmu.do_step(0.0, 0.1)
    fmu.terminate()
    assert fmu.get("y_vec[1]") == 1 + 5 * 2                  # read at termination
    assert list(own_tmp.iterdir()) == []


def test_fmi3_array_elements_connect_and_record(array_fmu, own_tmp):
    plant = FmuComponent(array_fmu)
    master = Master({"plant": plant, "controller": PController(3.0, 1.0)},
                    [("plant.y", "controller.y"), ("controller.u", "plant.u_vec[1]")],
                    step_size=0.1)
    assert master.connections[1].input == "u_vec[1]"
    master.set("plant.u_vec[2]", 0.5)
    rec = master.add_recorder(["plant.y_vec*", "controller.u"])
    assert rec.names == ["plant.y_vec[1]", "plant.y_vec[2]", "controller.u"]
    # the master reads "[" in a recorded name as a glob: one element is "name[[]i]"
    one = master.add_recorder(["plant.y_vec[[]2]"])
    assert one.names == ["plant.y_vec[2]"]
    master.initialize()
    master.run(0.3)
    data = rec.arrays()
    u = data["controller.u"]
    # y_vec = A (u, 0.5), u the controller's output moved into u_vec[1] at each step
    np.testing.assert_allclose(data["plant.y_vec[1]"][1:], 1 * u[1:] + 2 * 0.5)
    np.testing.assert_allclose(data["plant.y_vec[2]"][1:], 3 * u[1:] + 4 * 0.5)
    assert np.array_equal(one.arrays()["plant.y_vec[2]"], data["plant.y_vec[2]"])
    assert master.get("plant.u_vec[1]") == u[-1]
    master.terminate()


def test_fmi3_array_sized_by_a_tunable_structural_parameter_has_its_start_size(
        built, tmp_path, own_tmp):
    variables = tuple(fmu_build.Var(**{**v.__dict__, "variability": "tunable"})
                      if v.name == "n" else v for v in fmu_build.ARRAY_VARIABLES)
    p = fmu_build.build_first_order(
        tmp_path, 3, library=built["library3"],
        variables=fmu_build.FIRST_ORDER_VARIABLES + variables,
        dependencies={**fmu_build.FIRST_ORDER_OUTPUT_DEPENDENCIES,
                      **fmu_build.ARRAY_OUTPUT_DEPENDENCIES})
    fmu = FmuComponent(p)
    assert fmu.arrays["u_vec"].shape == fmu.arrays["y_vec"].shape == (2,)
    assert fmu.structural_parameters == {"n": ("u_vec", "y_vec")}
    for _ in range(2):                       # before initialization and in step mode
        with pytest.raises(ConfigurationError) as info:
            fmu.set("n", 3)
        message = str(info.value)
        assert "\n" not in message
        assert "'n' is a structural parameter (tunable)" in message
        assert "sizes 'u_vec', 'y_vec'" in message and "fixed at instantiation" in message
        if fmu.lifecycle.value == "instantiated":
            started(fmu)
    fmu.set("u_vec[1]", 1.0)
    fmu.do_step(0.0, 0.1)
    assert fmu.get("n") == 2
    fmu.terminate()
    assert list(own_tmp.iterdir()) == []


def test_fmi3_has_its_independent_time_variable(built, own_tmp):
    fmu = started(FmuComponent(built["fmi3"]))
    assert fmu.model_description.variable("time").causality.value == "independent"
    fmu.do_step(0.0, 0.25)
    assert fmu.get("time") == 0.25
    fmu.terminate()


# ---------------------------------------------------------------------- life cycle
def test_lifecycle_is_enforced(fmu):
    with pytest.raises(LifecycleError, match=r"do_step\(\) is not allowed in instantiated"):
        fmu.do_step(0.0, 0.1)
    with pytest.raises(LifecycleError, match="exit_initialization_mode.*instantiated"):
        fmu.exit_initialization_mode()
    fmu.setup_experiment(0.0, 10.0)
    fmu.enter_initialization_mode()
    with pytest.raises(LifecycleError, match="setup_experiment.*initialization mode"):
        fmu.setup_experiment(0.0)
    with pytest.raises(LifecycleError, match="do_step.*initialization mode"):
        fmu.do_step(0.0, 0.1)
    fmu.exit_initialization_mode()
    with pytest.raises(LifecycleError, match="enter_initialization_mode.*step mode"):
        fmu.enter_initialization_mode()
    with pytest.raises(LifecycleError, match="current_time=0.5.*t = 0.0"):
        fmu.do_step(0.5, 0.1)
    with pytest.raises(ConfigurationError, match="step_size must be > 0"):
        fmu.do_step(0.0, 0.0)
    fmu.do_step(0.0, 0.1)
    fmu.terminate()
    with pytest.raises(LifecycleError, match="do_step.*terminated"):
        fmu.do_step(0.1, 0.1)
    with pytest.raises(LifecycleError, match="set_real.*terminated"):
        fmu.set("u", 1.0)
    with pytest.raises(LifecycleError, match="get_state.*terminated"):
        fmu.get_state()
    fmu.terminate()  # a second terminate does nothing


def test_reset_returns_to_start_values(fmu):
    started(fmu, u=1.0, y0=0.25)
    for i in range(3):
        fmu.do_step(i * 0.1, 0.1)
    assert fmu.get("steps") == 3
    fmu.reset()
    assert fmu.lifecycle.value == "instantiated" and fmu.time == 0.0
    assert fmu.get("u") == 0.0 and fmu.get("y0") == 0.0  # start values again
    started(fmu)
    assert fmu.get("steps") == 0 and fmu.get("y") == 0.0


# ---------------------------------------------------------------------- values
def test_get_and_set_by_name_every_type(fmu):
    fmu.set("k", 2.0)
    fmu.set("label", "lag one")
    fmu.set("fail_status", 3)
    fmu.set("hold", True)
    # before initialization mode FMI allows no reading: start values and what was set
    assert (fmu.get("k"), fmu.get("y0"), fmu.get("label"), fmu.get("fail_status"),
            fmu.get("hold")) == (2.0, 0.0, "lag one", 3, True)
    with pytest.raises(LifecycleError, match="'y'.*no start value"):
        fmu.get("y")
    fmu.setup_experiment(0.0)
    fmu.enter_initialization_mode()
    assert (fmu.get("k"), fmu.get("label"), fmu.get("fail_status"), fmu.get("hold")) == \
        (2.0, "lag one", 3, True)
    fmu.set("hold", False)
    assert fmu.get("hold") is False
    assert isinstance(fmu.get("steps"), int) and isinstance(fmu.get("k"), float)
    fmu.exit_initialization_mode()
    assert fmu.parameter_values() == {"k": 2.0, "y0": 0.0, "d": 0.5, "fail_time": 1e300,
                                      "fail_status": 3, "label": "lag one",
                                      "stop_time": 1e300}


def test_wrong_values_and_names_are_refused(fmu):
    with pytest.raises(ConfigurationError, match="'fail_status' is Integer; got 2.5"):
        fmu.set("fail_status", 2.5)
    with pytest.raises(ConfigurationError, match="'fail_status' is Int.*647; got 2147483648"):
        fmu.set("fail_status", 2**31)
    with pytest.raises(ConfigurationError, match="'label' is String; got 3"):
        fmu.set("label", 3)
    with pytest.raises(ConfigurationError, match="'hold' is Boolean"):
        fmu.set("hold", "yes")
    with pytest.raises(ConfigurationError, match="'u' is Real; got 'x'"):
        fmu.set("u", "x")
    with pytest.raises(ConfigurationError, match="has no variable 'nope'"):
        fmu.get("nope")
    with pytest.raises(ConfigurationError, match="'y' is output; only inputs and parameters"):
        fmu.set("y", 1.0)
    with pytest.raises(ConfigurationError, match="'steps' is output"):
        fmu.set("steps", 1)
    with pytest.raises(ConfigurationError, match="no Real variable with value reference 99"):
        fmu.get_real([99])
    with pytest.raises(ConfigurationError, match="set_real\\(\\) needs 2 number"):
        fmu.set_real([0, 1], [1.0, 2.0, 3.0])
    started(fmu)
    with pytest.raises(LifecycleError, match="parameter 'k' .* before exit_initialization_mode"):
        fmu.set("k", 3.0)
    with pytest.raises(LifecycleError, match="parameter 'label'"):
        fmu.set("label", "late")
    fmu.set("d", 2.0)  # tunable: allowed in step mode
    assert fmu.get("d") == 2.0


def test_get_set_real_by_value_reference(fmu):
    started(fmu, y0=1.0)
    refs = np.array([1, 4], dtype=np.intp)          # u, d
    fmu.set_real(refs, np.array([3.0, 0.25]))
    np.testing.assert_array_equal(fmu.get_real(refs), [3.0, 0.25])
    np.testing.assert_array_equal(fmu.get_real([2, 5, 6]), [1.0, 1.0 + 0.25 * 3.0, 2.0])
    first = fmu.get_real(refs)
    fmu.set_real([1], [4.0])
    assert first[0] == 3.0, "get_real must return a fresh array"
    assert fmu.get_real([1])[0] == 4.0


# ---------------------------------------------------------------------- stepping
def test_steps_match_the_analytic_solution(fmu):
    k, y0, u, d, h = 2.0, 0.5, 1.5, 0.75, 0.01
    started(fmu, k=k, y0=y0, u=u, d=d)
    for i in range(150):
        fmu.do_step(i * h, h)
        t = (i + 1) * h
        y = lag(y0, u, k, t)
        np.testing.assert_allclose(fmu.get_real([2, 5, 6]), [y, y + d * u, 2 * y],
                                   rtol=1e-13)
    assert fmu.get("steps") == 150 and fmu.time == pytest.approx(1.5)
    fmu.set("hold", True)            # Boolean input: y is frozen
    frozen = fmu.get("y")
    fmu.do_step(fmu.time, h)
    assert fmu.get("y") == frozen


def test_two_instances_of_one_fmu_are_independent(path, own_tmp):
    a, b = started(FmuComponent(path, "a"), u=1.0), started(FmuComponent(path, "b"), u=-1.0)
    assert a.unzip_directory != b.unzip_directory
    a.do_step(0.0, 1.0)
    b.do_step(0.0, 0.5)
    assert a.get("y") == pytest.approx(lag(0.0, 1.0, 1.0, 1.0), rel=1e-14)
    assert b.get("y") == pytest.approx(lag(0.0, -1.0, 1.0, 0.5), rel=1e-14)
    a.terminate()
    b.terminate()
    assert list(own_tmp.iterdir()) == []


# ---------------------------------------------------------------------- state
def run_inputs(fmu: FmuComponent, t0: float, n: int, h: float) -> np.ndarray:
    rows = []
    for i in range(n):
        t = t0 + i * h
        fmu.set("u", math.sin(7.0 * t))
        fmu.do_step(t, h)
        rows.append(fmu.get_real([2, 5, 6]))
    return np.array(rows)


def test_state_rollback_is_bit_for_bit(fmu):
    h = 0.01
    started(fmu, k=3.0, y0=0.2)
    run_inputs(fmu, 0.0, 5, h)
    snap = fmu.get_state()
    assert snap.time == pytest.approx(0.05) and snap.lifecycle.value == "step mode"
    first = run_inputs(fmu, 5 * h, 20, h)
    steps_after = fmu.get("steps")
    fmu.set_state(snap)
    assert fmu.time == snap.time and fmu.get("steps") == 5
    again = run_inputs(fmu, 5 * h, 20, h)
    assert np.array_equal(first, again)                  # bit for bit
    assert fmu.get("steps") == steps_after
    fmu.set_state(copy.deepcopy(snap))                   # copies share the saved state
    assert np.array_equal(run_inputs(fmu, 5 * h, 20, h), first)
    with pytest.raises(FmuCopyError, match="cannot be pickled"):
        pickle.dumps(snap)


def test_state_taken_before_initialization_restores_pending_values(fmu):
    fmu.set("u", 2.0)
    snap = fmu.get_state()
    started(fmu)
    fmu.do_step(0.0, 0.1)
    fmu.set_state(snap)
    assert fmu.lifecycle.value == "instantiated" and fmu.get("u") == 2.0
    started(fmu)
    fmu.do_step(0.0, 1.0)
    assert fmu.get("y") == pytest.approx(lag(0.0, 2.0, 1.0, 1.0), rel=1e-14)


def test_set_state_refuses_foreign_states(built, own_tmp):
    a, b = started(FmuComponent(built["fmi2"], "a")), started(FmuComponent(built["fmi2"], "b"))
    with pytest.raises(ConfigurationError, match="b: set_state\\(\\) needs a state taken from"):
        b.set_state(a.get_state())
    with pytest.raises(ConfigurationError, match="needs a state taken from this component"):
        b.set_state("nonsense")
    a.terminate()
    b.terminate()


def test_fmu_without_state_support_says_so(built, own_tmp):
    for version in (2, 3):
        fmu = started(FmuComponent(built[f"fmi{version}-nostate"]))
        with pytest.raises(FmuError, match="cannot save its state.*canGetAndSetFMUstate"):
            fmu.get_state()
        fmu.do_step(0.0, 0.1)             # stepping still works
        fmu.terminate()


# ---------------------------------------------------------------------- failures
@pytest.mark.parametrize("status, label", [(2, "Discard"), (3, "Error")])
def test_failed_step_raises_step_failed_naming_fmu_and_call(path, own_tmp, status, label,
                                                           caplog):
    fmu = started(FmuComponent(path, "plant"), fail_time=0.5, fail_status=status, u=1.0)
    version = fmu.fmi_version[0]
    for i in range(4):
        fmu.do_step(i * 0.1, 0.1)
    snap = fmu.get_state()
    caplog.set_level("DEBUG", logger="cosim.fmu")
    with pytest.raises(StepFailed) as info:
        fmu.do_step(fmu.time, 0.2)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith("plant: step at t = 0.4 s failed: ")
    assert f"{path.name}: fmi{version}DoStep returned fmi{version}{label}" in message
    assert "passes fail_time = 0.5 s" in message          # what the FMU logged
    assert (info.value.component, info.value.time) == ("plant", pytest.approx(0.4))
    assert "passes fail_time" in caplog.text              # also in the log
    assert fmu.lifecycle.value == "error"
    with pytest.raises(LifecycleError, match="do_step.*error"):
        fmu.do_step(fmu.time, 0.1)
    fmu.set_state(snap)                                    # roll back, retry a shorter step
    assert fmu.lifecycle.value == "step mode"
    fmu.do_step(fmu.time, 0.1)
    assert fmu.time == pytest.approx(0.5)
    assert fmu.get("y") == pytest.approx(lag(0.0, 1.0, 1.0, 0.5), rel=1e-13)
    fmu.terminate()
    assert list(own_tmp.iterdir()) == []


def test_failed_step_without_rollback_can_reset(path, own_tmp):
    fmu = started(FmuComponent(path), fail_time=0.05)
    with pytest.raises(StepFailed):
        fmu.do_step(0.0, 0.1)
    fmu.reset()
    started(fmu)
    fmu.do_step(0.0, 0.1)
    assert fmu.get("steps") == 1
    fmu.terminate()


# ---------------------------------------------------------------------- stop requests
def test_fmu_asking_to_stop_raises_stop_requested(path, own_tmp):
    fmu = started(FmuComponent(path, "plant"), stop_time=0.3, u=1.0)
    version = fmu.fmi_version[0]
    for i in range(3):
        fmu.do_step(i * 0.1, 0.1)
    with pytest.raises(StopRequested) as info:
        fmu.do_step(fmu.time, 0.1)
    stop = info.value
    assert not isinstance(stop, StepFailed)
    assert (stop.component, stop.time) == ("plant", pytest.approx(0.3))
    assert str(stop).startswith("plant asked to stop the simulation at t = 0.3 s: ")
    assert "\n" not in str(stop)
    flag = ("fmi2Discard with fmi2Terminated true" if version == "2"
            else "terminateSimulation")
    assert flag in stop.message and path.name in stop.message
    assert "stop_time = 0.3 s reached" in stop.message     # what the FMU logged
    assert pickle.loads(pickle.dumps(stop)).message == stop.message
    assert fmu.time == pytest.approx(0.3)                   # the step was not taken
    assert not stop.step_taken                              # it reports t = 0.3 s as its
    assert stop.last_successful_time == pytest.approx(0.3)  # last successful time
    assert fmu.lifecycle.value == "error"
    assert fmu.get("steps") == 3
    assert fmu.get("y") == pytest.approx(lag(0.0, 1.0, 1.0, 0.3), rel=1e-13)
    with pytest.raises(LifecycleError, match="do_step.*error"):
        fmu.do_step(fmu.time, 0.1)
    fmu.terminate()                                         # fmi2Terminate / fmi3Terminate
    assert fmu.get("steps") == 3                            # final values kept
    assert list(own_tmp.iterdir()) == []


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_master_ends_the_run_where_an_fmu_asks_to_stop(path, own_tmp, algorithm):
    h = 0.02
    plant = FmuComponent(path)
    master = Master({"plant": plant, "controller": PController(3.0, 1.0)},
                    [("plant.y", "controller.y"), ("controller.u", "plant.u")], step_size=h,
                    algorithm=algorithm)
    master.set("plant.stop_time", 0.1)
    rec = master.add_recorder(["plant.y", "controller.u"])
    master.initialize(0.0, 1.0)
    calls = []
    master.run(1.0, callback=calls.append, callback_every=2)   # returns normally
    assert master.time == pytest.approx(0.1)
    assert master.step_index == 5
    assert len(calls) == 2
    name, t, message = master.stopped_by
    assert (name, t) == ("plant", pytest.approx(0.1))
    assert "stop_time = 0.1 s reached" in message
    data = rec.arrays()
    assert len(data["plant.y"]) == 6                        # t = 0, 0.02, ..., 0.1
    np.testing.assert_allclose(data["time"], np.arange(6) * h, atol=1e-12)
    assert data["plant.y"][-1] == pytest.approx(master.get("plant.y"), rel=1e-13)
    with pytest.raises(LifecycleError, match="plant asked to stop the simulation at t = 0.1"):
        master.step()
    with pytest.raises(LifecycleError, match=r"run\(\) after plant asked to stop"):
        master.run(2.0)
    master.terminate()
    assert list(own_tmp.iterdir()) == []


def test_master_step_raises_the_stop_request_and_restore_goes_on(path, own_tmp):
    plant = FmuComponent(path)
    master = Master({"plant": plant}, step_size=0.1)
    master.set("plant.stop_time", 0.25)
    master.initialize()
    snap = master.snapshot()
    master.step()
    master.step()
    with pytest.raises(StopRequested) as info:
        master.step()
    assert (info.value.component, info.value.time) == ("plant", pytest.approx(0.2))
    assert master.stopped_by[:2] == ("plant", pytest.approx(0.2))
    master.restore(snap)
    assert master.stopped_by is None
    master.step()
    assert master.time == pytest.approx(0.1)
    master.terminate()


def test_discard_without_terminate_stays_step_failed(path, own_tmp):
    plant = FmuComponent(path)
    master = Master({"plant": plant}, step_size=0.1)
    master.set("plant.fail_time", 0.25)          # fail_status 2: fmi2Discard / fmi3Discard
    master.initialize()
    with pytest.raises(StepFailed, match=r"DoStep returned fmi[23]Discard") as info:
        master.run(1.0)
    assert not isinstance(info.value, StopRequested)
    assert master.stopped_by is None
    assert master.time == pytest.approx(0.2)
    master.terminate()


def test_non_finite_output_is_a_failed_step(fmu):
    started(fmu)
    fmu.set("u", float("nan"))
    with pytest.raises(StepFailed, match="non-finite output\\(s\\) y, yu, z"):
        fmu.do_step(0.0, 0.1)


def test_other_failed_calls_raise_fmu_error_naming_the_call(fmu):
    v = fmu.fmi_version[0]
    fmu.set("k", -1.0)
    fmu.setup_experiment(0.0)
    fmu.enter_initialization_mode()
    with pytest.raises(FmuError) as info:
        fmu.exit_initialization_mode()
    assert str(info.value) == (f"{fmu.instance_name} ({fmu.path.name}): "
                               f"fmi{v}ExitInitializationMode returned fmi{v}Error: "
                               "k = -1 must be >= 0")
    assert fmu.lifecycle.value == "error"


# ---------------------------------------------------------------------- bad files
def bad_file(tmp_path: Path, kind: str) -> tuple[Path, str]:
    p = tmp_path / f"{kind}.fmu"
    if kind == "missing":
        return p, "no such file"
    if kind == "folder":
        p.mkdir()
        return p, "is a folder; expected an .fmu file"
    if kind == "not_zip":
        p.write_text("hello")
        return p, "is not a zip archive"
    if kind == "no_xml":
        fmu_build.write_fmu(p, {"readme.txt": "x"})
        return p, "holds no modelDescription.xml"
    if kind == "bad_xml":
        fmu_build.write_fmu(p, {"modelDescription.xml": "<fmiModelDescription"})
        return p, "modelDescription.xml is not XML"
    if kind == "fmi1":
        fmu_build.fmi1_fmu(p)
        return p, "is an FMI 1.0 FMU; FmuComponent supports FMI 2.0 and FMI 3.0"
    if kind == "model_exchange":
        fmu_build.model_exchange_only_fmu(p)
        return p, "offers no co-simulation interface"
    if kind == "invalid_xml":
        xml = fmu_build.model_description_fmi2("X").replace('causality="input"',
                                                           'causality="sideways"')
        fmu_build.write_fmu(p, {"modelDescription.xml": xml})
        return p, "modelDescription.xml is not valid FMI 2.0"
    if kind == "no_binary":
        fmu_build.write_fmu(p, {"modelDescription.xml": fmu_build.model_description_fmi2("X"),
                                "binaries/win64/X.dll": b"MZ"})
        return p, "cannot load its library for this platform.*binaries in the FMU: win64"
    if kind == "broken_binary":
        fmu_build.write_fmu(p, {"modelDescription.xml": fmu_build.model_description_fmi2("X"),
                                "binaries/linux64/X.so": b"not an ELF file"})
        return p, "cannot load its library"
    raise AssertionError(kind)


@pytest.mark.parametrize("kind", ["missing", "folder", "not_zip", "no_xml", "bad_xml", "fmi1",
                                  "model_exchange", "invalid_xml", "no_binary",
                                  "broken_binary"])
def test_unusable_files_give_one_line_errors_and_leak_nothing(tmp_path, own_tmp, kind):
    p, expected = bad_file(tmp_path, kind)
    cwd = os.getcwd()
    with pytest.raises(FmuError, match=expected) as info:
        FmuComponent(p)
    assert "\n" not in str(info.value) and p.name in str(info.value)
    assert list(own_tmp.iterdir()) == [], "a temporary folder was left behind"
    assert os.getcwd() == cwd


def test_missing_fmi_function_is_reported(tmp_path, own_tmp, built):
    """An FMI 2 model description over an FMI 3 library: fmi2* symbols are missing."""
    with zipfile.ZipFile(built["fmi3"]) as zf:
        library = next(zf.read(n) for n in zf.namelist() if n.startswith("binaries/"))
    p = fmu_build.build_first_order(tmp_path, 2, "FirstOrder3", library=library)
    with pytest.raises(FmuError, match="its library lacks an FMI function"):
        FmuComponent(p)
    assert list(own_tmp.iterdir()) == []


# ---------------------------------------------------------------------- resources
def test_extracted_files_are_removed_by_terminate_and_by_garbage_collection(path, own_tmp):
    fmu = FmuComponent(path)
    folder = Path(fmu.unzip_directory)
    assert folder.parent == own_tmp and (folder / "modelDescription.xml").is_file()
    fmu.terminate()
    assert not folder.exists()
    lost = started(FmuComponent(path))
    lost.do_step(0.0, 0.1)
    snap = lost.get_state()
    del lost, snap
    gc.collect()
    assert list(own_tmp.iterdir()) == []


def test_values_stay_readable_after_terminate(fmu):
    started(fmu, u=1.0)
    fmu.do_step(0.0, 1.0)
    y = fmu.get("y")
    saved = fmu.get_state()
    fmu.terminate()
    assert fmu.get("y") == y and fmu.get("steps") == 1 and fmu.get("label") == "first order lag"
    np.testing.assert_array_equal(fmu.get_real([1, 2]), [1.0, y])
    assert not saved.internal.state.alive
    with pytest.raises(LifecycleError):
        fmu.set_state(saved)


def test_copy_and_pickle_are_refused(fmu):
    for attempt in (copy.copy, copy.deepcopy, pickle.dumps):
        with pytest.raises(FmuCopyError, match="cannot be copied or pickled.*FmuComponent"):
            attempt(fmu)


# ---------------------------------------------------------------------- in the master
class PController(Component):
    """u = kp (r - y), sampled: computed in the step from y at t and held over it."""

    def __init__(self, kp: float = 3.0, r: float = 1.0) -> None:
        super().__init__([real("kp", "parameter", kp), real("r", "input", r),
                          real("y", "input"), real("u", "output")],
                         feedthrough={"u": ["y", "r"]})

    def _on_exit_initialization(self) -> None:
        v = self._values
        v[3] = v[0] * (v[1] - v[2])

    def _on_do_step(self, t: float, h: float) -> None:
        v = self._values
        v[3] = v[0] * (v[1] - v[2])


def closed_loop_reference(k: float, kp: float, r: float, h: float, n: int) -> np.ndarray:
    """The sampled loop u_j = kp (r - y_j), y_j+1 = u_j + (y_j - u_j) exp(-k h)."""
    y, out = 0.0, []
    e = math.exp(-k * h)
    for _ in range(n):
        u = kp * (r - y)
        y = u + (y - u) * e
        out.append(y)
    return np.array(out)


def test_fmu_as_plant_in_the_master(path, own_tmp):
    k, kp, r, h, n = 2.0, 3.0, 1.0, 0.02, 200
    plant = FmuComponent(path)
    master = Master({"plant": plant, "controller": PController(kp, r)},
                    [("plant.y", "controller.y"), ("controller.u", "plant.u")], step_size=h)
    assert master.order == ["controller", "plant"]
    master.set("plant.k", k)
    rec = master.add_recorder(["plant.y", "plant.z", "controller.u"])
    master.initialize()
    master.run(until=n * h / 2)
    snap = master.snapshot()
    master.run(until=n * h)
    data = rec.arrays()
    expected = closed_loop_reference(k, kp, r, h, n)
    np.testing.assert_allclose(data["plant.y"][1:], expected, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(data["plant.z"], 2 * data["plant.y"], rtol=1e-15)
    assert data["plant.y"][-1] == pytest.approx(kp * r / (1 + kp), rel=1e-9)  # steady state
    first = data["plant.y"].copy()
    master.restore(snap)
    master.run(until=n * h)
    assert np.array_equal(rec.arrays()["plant.y"], first)   # bit for bit
    assert plant.get("steps") == n
    master.terminate()
    assert list(own_tmp.iterdir()) == []


def test_fmu_feedthrough_is_seen_by_the_master(path, own_tmp):
    plant = FmuComponent(path)
    with pytest.raises(AlgebraicLoopError, match="plant.u -> plant.yu"):
        Master({"plant": plant, "controller": PController()},
               [("plant.yu", "controller.y"), ("controller.u", "plant.u")], step_size=0.01)
    plant.terminate()


# ---------------------------------------------------------------------- pythonfmu (no compiler)
@pytest.fixture(scope="module")
def python_fmu(tmp_path_factory) -> Path:
    return fmu_build.build_python_first_order(tmp_path_factory.mktemp("pythonfmu"))


def test_pythonfmu_fmu_steps_and_rolls_back(python_fmu, own_tmp):
    fmu = FmuComponent(python_fmu, "lag")
    assert fmu.fmi_version == "2.0"
    assert fmu.model_description.feedthrough == {"y": frozenset({"u"})}  # no dependencies given
    started(fmu, k=0.5, u=2.0)
    for i in range(10):
        fmu.do_step(i * 0.1, 0.1)
    assert fmu.get("y") == pytest.approx(lag(0.0, 2.0, 0.5, 1.0), rel=1e-13)
    snap = fmu.get_state()
    fmu.do_step(1.0, 0.5)
    y = fmu.get("y")
    fmu.set_state(snap)
    fmu.do_step(1.0, 0.5)
    assert fmu.get("y") == y
    fmu.terminate()
    assert list(own_tmp.iterdir()) == []


def test_fmu_in_a_scenario_file(built, tmp_path, own_tmp):
    from cosim import load_scenario

    (tmp_path / "lag.fmu").write_bytes(built["fmi3"].read_bytes())
    (tmp_path / "lag.toml").write_text(
        '[simulation]\nstep_size = 0.01\nstop_time = 1.0\n'
        '[components.plant]\nfmu = "lag.fmu"\nparameters = { k = 2.0 }\n'
        '[inputs]\n"plant.u" = 1.0\n'
        '[record]\nvariables = ["plant.y"]\n'
    )
    master = load_scenario(tmp_path / "lag.toml")
    master.initialize(0.0, 1.0)
    master.run(1.0)
    assert master.get("plant.y") == pytest.approx(lag(0.0, 1.0, 2.0, 1.0), rel=1e-13)
    master.terminate()
    assert list(own_tmp.iterdir()) == []


class NativeLag(Component):
    """dx/dt = u - x, exact with u held; y = x has no direct feedthrough."""

    def __init__(self, x0: float = 0.0) -> None:
        super().__init__([real("u", "input"), real("y", "output", x0)])

    def _on_do_step(self, t: float, h: float) -> None:
        v = self._values
        v[1] = v[0] + (v[1] - v[0]) * math.exp(-h)


def test_pythonfmu_fmu_coupled_both_ways_in_the_master(python_fmu, own_tmp):
    """Gauss-Seidel puts the FMU (its y depends on u: no dependencies declared) first."""
    h, n, k = 0.01, 300, 2.0
    fmu = FmuComponent(python_fmu)
    master = Master({"lag": NativeLag(x0=1.0), "fmu": fmu},
                    [("fmu.y", "lag.u"), ("lag.y", "fmu.u")], step_size=h)
    assert master.order == ["fmu", "lag"]
    master.set("fmu.k", k)
    rec = master.add_recorder(["fmu.y", "lag.y"])
    master.initialize()
    snap = master.snapshot()
    master.run(until=n * h)
    y1, y2, expected = 0.0, 1.0, []
    for _ in range(n):                       # the same Gauss-Seidel sweep, by hand
        y1 = y2 + (y1 - y2) * math.exp(-k * h)
        y2 = y1 + (y2 - y1) * math.exp(-h)
        expected.append((y1, y2))
    data = rec.arrays()
    got = np.column_stack([data["fmu.y"][1:], data["lag.y"][1:]])
    np.testing.assert_allclose(got, expected, rtol=1e-12)
    # physics: y1 + k y2 is conserved (= k), so both relax to k / (k + 1)
    assert got[-1] == pytest.approx([k / (k + 1)] * 2, abs=0.02)
    master.restore(snap)
    master.run(until=n * h)
    assert np.array_equal(np.column_stack([rec.arrays()["fmu.y"][1:],
                                           rec.arrays()["lag.y"][1:]]), got)
    master.terminate()
    assert list(own_tmp.iterdir()) == []
