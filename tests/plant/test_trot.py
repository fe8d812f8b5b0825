"""Open-loop trot (fixed ellipse centres) through the master with the controller.

Flat ground and the 10 deg ramp: the run completes and the result folder holds the
body path, roll/pitch/yaw, the motor torques and a picture of the robot.
"""

from __future__ import annotations

import numpy as np
import pytest

from controller import LaelapsController
from cosim.master import Master, matching_connections
from plant import LaelapsPlant
from plant.laelaps import LEGS
from plant.render import draw_robot

SECONDS = 0.6


def trot(plant: LaelapsPlant, seconds: float = SECONDS):
    comps = {"plant": plant, "controller": LaelapsController()}
    conns = (matching_connections(comps, "controller", "plant")
             + matching_connections(comps, "plant", "controller"))
    master = Master(comps, conns, step_size=1e-3)
    for leg in LEGS:
        master.set(f"controller.{leg}.toe.xc", 0.0)
        master.set(f"controller.{leg}.toe.yc", -0.55)
    rec = master.add_recorder(["plant.body.*", "controller.*.torque", "plant.*.contact_force"])
    master.initialize(0.0)
    master.run(seconds)
    return master, rec


@pytest.mark.parametrize("options", [dict(terrain="flat"),
                                     dict(terrain="ramp", ramp_angle_deg=10.0, start_x=0.3)],
                         ids=["flat", "ramp10"])
def test_open_loop_trot_runs_and_writes_results(options, tmp_path):
    plant = LaelapsPlant(**options)
    master, rec = trot(plant)
    assert master.time == pytest.approx(SECONDS)
    data = rec.arrays()
    path = np.column_stack([data["plant.body.x"], data["plant.body.y"], data["plant.body.z"]])
    rec.to_npz(tmp_path / "signals.npz")
    rec.to_csv(tmp_path / "signals.csv")
    draw_robot(plant, tmp_path / "robot.png", path_xyz=path)
    saved = np.load(tmp_path / "signals.npz")
    for name in ("plant.body.x", "plant.body.roll", "plant.body.pitch", "plant.body.yaw",
                 "controller.LF.hip.torque", "controller.RH.knee.torque"):
        assert name in saved.files
    assert (tmp_path / "robot.png").stat().st_size > 10_000
    # it trots: feet alternate (each toe both loaded and lifted), it stays upright
    for leg in LEGS:
        force = data[f"plant.{leg}.toe.contact_force"][200:]
        assert force.max() > 100.0 and force.min() == 0.0
    assert np.max(np.abs(data["plant.body.roll"])) < 0.2
    assert data["plant.body.z"].min() > 0.4
    assert np.max(np.abs(data["controller.LF.hip.torque"])) <= 50.0 + 1e-9


def test_master_snapshot_restore_replays_the_trot_exactly():
    """An episode reset through the master: the replay is bit-for-bit the original."""
    comps = {"plant": LaelapsPlant(reduced=True), "controller": LaelapsController()}
    conns = (matching_connections(comps, "controller", "plant")
             + matching_connections(comps, "plant", "controller"))
    master = Master(comps, conns, step_size=1e-3)
    master.initialize(0.0)
    master.run(0.05)
    snap = master.snapshot()
    names = ["plant.body.x", "plant.body.yaw", "plant.LF.toe.contact_force",
             "controller.RH.knee.torque"]
    first = []
    for _ in range(40):
        master.step()
        first.append([master.get(n) for n in names])
    master.restore(snap)
    assert master.time == pytest.approx(0.05)
    again = []
    for _ in range(40):
        master.step()
        again.append([master.get(n) for n in names])
    assert np.array_equal(np.array(first), np.array(again))
