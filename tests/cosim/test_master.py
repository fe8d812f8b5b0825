import math

import numpy as np
import pytest
from scipy.linalg import expm

from cosim import AlgebraicLoopError, ConfigurationError, LifecycleError, Master, StopRequested
from cosim.master import matching_connections
from tests.cosim.components import FirstOrder, Gain, Sink

# x1' = -a1 x1 + b1 x2 ,  x2' = -a2 x2 + b2 x1 : a coupled pair with an exact solution
A1, B1, A2, B2 = 1.0, 2.0, 3.0, -2.0
X0 = np.array([1.0, 0.5])


def coupled(h: float, algorithm: str, rates=None) -> Master:
    m = Master(
        {"A": FirstOrder(A1, B1, X0[0]), "B": FirstOrder(A2, B2, X0[1])},
        [("A.y", "B.u"), ("B.y", "A.u")],
        step_size=h, algorithm=algorithm, rates=rates,
    )
    m.initialize()
    return m


def error_at(T: float, h: float, algorithm: str) -> float:
    m = coupled(h, algorithm)
    m.run(T)
    exact = expm(np.array([[-A1, B1], [B2, -A2]]) * T) @ X0
    return float(np.linalg.norm([m.get("A.y") - exact[0], m.get("B.y") - exact[1]]))


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_coupled_pair_converges_at_first_order(algorithm):
    errors = [error_at(2.0, h, algorithm) for h in (0.04, 0.02, 0.01, 0.005)]
    ratios = [e0 / e1 for e0, e1 in zip(errors, errors[1:], strict=False)]
    # a zero-order hold of the coupling gives a first-order method: halving h halves the error
    assert all(1.8 < r < 2.2 for r in ratios), ratios
    assert errors[-1] < 5e-3


def test_gauss_seidel_beats_jacobi_on_the_coupled_pair():
    assert error_at(2.0, 0.01, "gauss-seidel") < 0.75 * error_at(2.0, 0.01, "jacobi")


def test_feedthrough_component_goes_first_and_loop_matches_the_discrete_recursion():
    plant, ctrl = FirstOrder(a=1.0, b=1.0, x0=1.0), Gain(k=-3.0)
    m = Master({"plant": plant, "ctrl": ctrl}, [("plant.y", "ctrl.u"), ("ctrl.y", "plant.u")],
               step_size=0.01)
    assert m.order == ["ctrl", "plant"]
    m.initialize()
    m.run(1.0)
    e = np.exp(-0.01)
    y = 1.0
    for _ in range(100):
        y = y * e + (1.0 - e) * (-3.0 * y)
    assert m.get("plant.y") == pytest.approx(y, rel=1e-12, abs=1e-15)


def test_jacobi_delays_the_feedthrough_by_one_step():
    m = Master({"plant": FirstOrder(x0=1.0), "ctrl": Gain(k=-3.0)},
               [("plant.y", "ctrl.u"), ("ctrl.y", "plant.u")], step_size=0.01,
               algorithm="jacobi")
    m.initialize()
    m.run(0.5)
    e = np.exp(-0.01)
    y, u = 1.0, 0.0  # the gain's output starts at 0
    for _ in range(50):
        y, u = y * e + (1.0 - e) * u, -3.0 * y
    assert m.get("plant.y") == pytest.approx(y, rel=1e-12)


def test_algebraic_loop_is_reported_with_its_variables():
    comps = {"g1": Gain(), "g2": Gain()}
    with pytest.raises(AlgebraicLoopError) as info:
        Master(comps, [("g1.y", "g2.u"), ("g2.y", "g1.u")], step_size=0.1)
    assert all(v in str(info.value) for v in ("g1.u", "g1.y", "g2.u", "g2.y"))
    Master(comps, [("g1.y", "g2.u"), ("g2.y", "g1.u")], step_size=0.1, algorithm="jacobi")


def test_multirate_slow_component_steps_every_nth_base_step_and_holds():
    m = coupled(0.01, "gauss-seidel", rates={"B": 5})
    rec = m.add_recorder(["B.y"])
    m.run(1.0)
    assert m.components["A"].steps == 100 and m.components["B"].steps == 20
    yb = rec["B.y"]
    assert np.all(yb[1:6] == yb[1]) and yb[6] != yb[5]  # held between its own steps
    exact = expm(np.array([[-A1, B1], [B2, -A2]]) * 1.0) @ X0
    assert abs(m.get("A.y") - exact[0]) < 0.05


def test_time_is_t0_plus_k_h_not_a_sum():
    m = Master({"A": FirstOrder()}, [], step_size=0.1)
    m.initialize(start_time=1.0)
    m.run(1.0 + 0.1 * 1000)
    assert m.step_index == 1000 and m.time == 1.0 + 1000 * 0.1


def test_snapshot_restore_reproduces_the_trajectory_bit_for_bit():
    m = coupled(0.01, "gauss-seidel", rates={"B": 3})
    m.run(0.37)
    snap = m.snapshot()
    rec = m.add_recorder(["A.y", "B.y", "A.u"])
    m.run(1.5)
    first = rec.arrays()
    m.restore(snap)
    assert m.time == pytest.approx(0.37)
    rec.clear()
    rec.sample(m.time)
    m.run(1.5)
    second = rec.arrays()
    for name in first:
        assert np.array_equal(first[name], second[name]), name


@pytest.mark.parametrize(
    "connections, message",
    [
        ([("C.y", "B.u")], "no component 'C'"),
        ([("A.z", "B.u")], "has no variable 'z'"),
        ([("A.u", "B.u")], "A.u is a input, expected an output"),
        ([("A.y", "B.y")], "B.y is a output, expected an input"),
        ([("A.y", "B.u"), ("G.y", "B.u")], "already driven by A.y"),
        ([("Ay", "B.u")], "component.variable"),
        ([("A.y",)], "must be a pair"),
    ],
)
def test_bad_connections_name_both_ends(connections, message):
    comps = {"A": FirstOrder(), "B": FirstOrder(), "G": Gain()}
    with pytest.raises(ConfigurationError, match=message):
        Master(comps, connections, step_size=0.1)


def test_unit_mismatch_is_refused():
    comps = {"A": FirstOrder(), "S": Sink()}
    expected = "unit mismatch, A.y is in 'm' but S.theta expects 'rad'"
    with pytest.raises(ConfigurationError, match=expected):
        Master(comps, [("A.y", "S.theta")], step_size=0.1)
    Master(comps, [("A.y", "S.y")], step_size=0.1)


def test_bad_settings_are_refused():
    with pytest.raises(ConfigurationError, match="step_size"):
        Master({"A": FirstOrder()}, [], step_size=-1.0)
    with pytest.raises(ConfigurationError, match="algorithm"):
        Master({"A": FirstOrder()}, [], step_size=0.1, algorithm="newton")
    with pytest.raises(ConfigurationError, match="rate of 'A'"):
        Master({"A": FirstOrder()}, [], step_size=0.1, rates={"A": 0})
    with pytest.raises(ConfigurationError, match="without dots"):
        Master({"a.b": FirstOrder()}, [], step_size=0.1)


def test_set_and_get_through_the_master():
    m = Master({"A": FirstOrder(), "B": FirstOrder()}, [("A.y", "B.u")], step_size=0.1)
    m.set("A.a", 4.0)
    with pytest.raises(ConfigurationError, match="driven by the connection"):
        m.set("B.u", 1.0)
    with pytest.raises(LifecycleError, match="before master.initialize"):
        m.step()
    m.initialize()
    m.set("A.u", 1.0)
    m.run(10.0)
    assert m.get("A.y") == pytest.approx(0.25, rel=1e-6)  # steady state b u / a
    with pytest.raises(LifecycleError, match="parameter 'a'"):
        m.set("A.a", 1.0)


def test_matching_connections_pairs_same_names():
    comps = {"A": FirstOrder(), "S": Sink()}
    assert matching_connections(comps, "A", "S") == [("A.y", "S.y")]
    with pytest.raises(ConfigurationError, match="no output of 'A'"):
        matching_connections(comps, "A", "A")


def test_recorder_decimation_csv_and_npz(tmp_path):
    m = coupled(0.01, "gauss-seidel")
    rec = m.add_recorder(["*.y"], decimation=10)
    m.run(1.0)
    assert len(rec) == 11 and rec.names == ["A.y", "B.y"]
    assert np.allclose(rec.time, np.linspace(0.0, 1.0, 11))
    npz = np.load(rec.to_npz(tmp_path / "sig.npz"))
    assert np.array_equal(npz["B.y"], rec["B.y"])
    lines = rec.to_csv(tmp_path / "sig.csv").read_text().splitlines()
    assert lines[0] == "time,A.y,B.y" and len(lines) == 12
    assert float(lines[-1].split(",")[1]) == rec["A.y"][-1]
    with pytest.raises(ConfigurationError, match="matches no variable"):
        m.add_recorder(["Z.*"])


class CompletesThenStops(FirstOrder):
    """A FirstOrder that asks to stop in the step ending at ``stop_at``, which it completes
    (``taken``) or, not ``taken``, leaves untaken."""

    def __init__(self, stop_at: float, taken: bool = True, **kw) -> None:
        super().__init__(**kw)
        self.stop_at = stop_at
        self.taken = taken

    def do_step(self, current_time: float, step_size: float) -> None:
        end = current_time + step_size
        if end < self.stop_at - 1e-9:
            super().do_step(current_time, step_size)
            return
        if self.taken:
            super().do_step(current_time, step_size)
        raise StopRequested(self.instance_name, end if self.taken else current_time,
                            "stop_at reached", self.taken,
                            end if self.taken else current_time)


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_a_stop_in_a_completed_step_finishes_that_macro_step(algorithm):
    h = 0.1
    master = Master({"A": CompletesThenStops(0.3, a=1.0, b=1.0, x0=1.0), "G": Gain(2.0)},
                    [("A.y", "G.u")], step_size=h, algorithm=algorithm)
    assert master.order == ["A", "G"]
    rec = master.add_recorder(["A.y", "G.y"])
    master.initialize()
    master.run(1.0)
    assert master.step_index == 3 and master.time == pytest.approx(0.3)
    name, t, message = master.stopped_by
    assert (name, t, message) == ("A", master.time, "stop_at reached")
    data = rec.arrays()
    np.testing.assert_allclose(data["time"], [0.0, 0.1, 0.2, 0.3], atol=1e-12)
    assert data["A.y"][-1] == master.get("A.y") == pytest.approx(math.exp(-0.3))
    # G stepped too in the last macro step, on A.y at t = 0.3 (Gauss-Seidel) or 0.2 (Jacobi)
    assert master.components["G"].time == pytest.approx(0.3)
    fed = data["A.y"][-1] if algorithm == "gauss-seidel" else data["A.y"][-2]
    assert data["G.y"][-1] == 2.0 * fed
    with pytest.raises(LifecycleError, match="A asked to stop the simulation at t = 0.3"):
        master.step()


def test_step_raises_the_completed_stop_with_the_end_of_the_step():
    master = Master({"A": CompletesThenStops(0.2)}, step_size=0.1)
    master.initialize()
    master.step()
    with pytest.raises(StopRequested) as info:
        master.step()
    assert info.value.step_taken and info.value.time == master.time == pytest.approx(0.2)
    assert master.step_index == 2


def test_a_stop_before_the_end_of_a_step_keeps_the_master_at_its_start():
    master = Master({"A": CompletesThenStops(0.3, taken=False)}, step_size=0.1)
    rec = master.add_recorder(["A.y"])
    master.initialize()
    master.run(1.0)
    assert master.step_index == 2 and master.stopped_by[1] == pytest.approx(0.2)
    assert len(rec.arrays()["time"]) == 3


def test_an_untaken_stop_after_a_completed_one_ends_the_run_at_the_step_start():
    master = Master({"A": CompletesThenStops(0.2), "B": CompletesThenStops(0.2, taken=False)},
                    step_size=0.1)
    master.initialize()
    master.run(1.0)
    assert master.step_index == 1
    assert master.stopped_by[:2] == ("B", pytest.approx(0.1))
