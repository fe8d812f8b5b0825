import numpy as np
import pytest

from cosim import Causality, ConfigurationError, LifecycleError, ModelDescription, State, Variable
from tests.cosim.components import FirstOrder, TunedGain


def started(**kw) -> FirstOrder:
    c = FirstOrder(**kw)
    c.setup_experiment(0.0)
    c.enter_initialization_mode()
    c.exit_initialization_mode()
    return c


def test_lifecycle_in_order():
    c = FirstOrder(a=2.0, x0=1.0)
    assert c.lifecycle is State.INSTANTIATED
    c.setup_experiment(start_time=0.5)
    c.enter_initialization_mode()
    assert c.lifecycle is State.INITIALIZATION_MODE
    c.set("a", 3.0)
    c.exit_initialization_mode()
    assert c.lifecycle is State.STEP_MODE
    c.do_step(0.5, 0.1)
    assert c.time == pytest.approx(0.6)
    assert c.get("y") == pytest.approx(np.exp(-0.3))
    c.terminate()
    assert c.lifecycle is State.TERMINATED


@pytest.mark.parametrize(
    "call, state",
    [
        (lambda c: c.do_step(0.0, 0.1), "instantiated"),
        (lambda c: c.exit_initialization_mode(), "instantiated"),
    ],
)
def test_out_of_order_calls_name_the_state(call, state):
    c = FirstOrder()
    with pytest.raises(LifecycleError, match=state):
        call(c)


def test_setup_twice_and_step_after_terminate_are_refused():
    c = started()
    with pytest.raises(LifecycleError, match="setup_experiment.*step mode"):
        c.setup_experiment(0.0)
    c.terminate()
    with pytest.raises(LifecycleError, match="terminated"):
        c.do_step(0.0, 0.1)
    with pytest.raises(LifecycleError, match="terminated"):
        c.set("u", 1.0)


def test_parameters_frozen_after_initialization_inputs_not():
    c = started()
    c.set("u", 2.0)
    with pytest.raises(LifecycleError, match="parameter 'a'"):
        c.set("a", 5.0)
    with pytest.raises(ConfigurationError, match="output"):
        c.set("y", 5.0)


def test_get_and_set_by_reference_and_name_agree():
    c = started()
    ref = c.value_reference("u")
    c.set_real([ref], [1.5])
    assert c.get("u") == 1.5
    assert c.get_real([ref, c.value_reference("a")]).tolist() == [1.5, 1.0]
    with pytest.raises(ConfigurationError, match="no variable 'nope'"):
        c.get("nope")


def test_do_step_checks_the_communication_point():
    c = started()
    c.do_step(0.0, 0.1)
    with pytest.raises(LifecycleError, match="at t = 0.1"):
        c.do_step(0.0, 0.1)
    with pytest.raises(ConfigurationError, match="step_size"):
        c.do_step(0.1, 0.0)


def test_state_round_trip_is_exact_and_reset_restores_start_values():
    c = started(x0=1.0)
    c.set("u", 0.3)
    c.do_step(0.0, 0.1)
    snap = c.get_state()
    for k in range(1, 6):
        c.do_step(0.1 * k, 0.1)
    after = (c.get("y"), c.steps, c.time)
    c.set_state(snap)
    assert c.time == pytest.approx(0.1) and c.steps == 1
    for k in range(1, 6):
        c.do_step(0.1 * k, 0.1)
    assert (c.get("y"), c.steps, c.time) == after
    c.reset()
    assert c.lifecycle is State.INSTANTIATED and c.get("u") == 0.0 and c.get("y") == 1.0


def test_model_description_rejects_duplicates_and_bad_feedthrough():
    v = [Variable("x", 0, Causality.INPUT), Variable("x", 1, Causality.OUTPUT)]
    with pytest.raises(ConfigurationError, match="declared twice"):
        ModelDescription("m", v)
    v = [Variable("u", 0, Causality.INPUT), Variable("y", 1, Causality.OUTPUT)]
    with pytest.raises(ConfigurationError, match="expected an output"):
        ModelDescription("m", v, feedthrough={"u": ["y"]})
    md = ModelDescription("m", v, feedthrough={"y": None})
    assert md.depends_directly("y", "u") and md.has_feedthrough


def test_a_tunable_parameter_changes_in_step_mode_from_the_next_step():
    c = TunedGain(k=2.0)
    c.setup_experiment(0.0)
    c.enter_initialization_mode()
    c.exit_initialization_mode()
    c.set("u", 1.0)
    c.do_step(0.0, 0.1)
    assert c.get("y") == 4.0
    c.set("k", 3.0)
    assert c.tuned == 1
    c.do_step(0.1, 0.1)
    assert c.get("y") == 9.0


def test_a_refused_tunable_value_leaves_the_old_one():
    c = TunedGain(k=2.0)
    c.setup_experiment(0.0)
    c.enter_initialization_mode()
    c.exit_initialization_mode()
    with pytest.raises(ConfigurationError, match="k must be > 0"):
        c.set("k", -1.0)
    assert c.get("k") == 2.0 and c.k_squared == 4.0


def test_restoring_a_snapshot_restores_what_a_tunable_parameter_drives():
    c = TunedGain(k=2.0)
    c.setup_experiment(0.0)
    c.enter_initialization_mode()
    c.exit_initialization_mode()
    snap = c.get_state()
    c.set("k", 5.0)
    c.set_state(snap)
    assert c.get("k") == 2.0 and c.k_squared == 4.0
    c.set("u", 1.0)
    c.do_step(0.0, 0.1)
    assert c.get("y") == 4.0


def test_a_fixed_parameter_in_step_mode_is_refused_naming_its_variability():
    c = started()
    with pytest.raises(LifecycleError, match="'a' is fixed.*only tunable parameters"):
        c.set("a", 5.0)
