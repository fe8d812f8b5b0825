"""Our exported FMUs in a co-simulation master we did not write: OSP's libcosim.

The controller and the minimal plant, exported with ``laelaps export-fmu``, are coupled in
libcosim (libcosimpy) by its own connections at 1 ms and run for 1 s of the trot up the
10 deg ramp; our Master runs the native components on the same step. libcosim steps all
slaves from the previous step's outputs (a Jacobi step), so it is compared with our
Master's ``algorithm="jacobi"``: the body pose agrees to 1e-9 m and rad (measured 5e-12),
the torques to 1e-5 N.m (measured 1.6e-6: the PID's derivative on the error divides the
pose's round-off by the 1 ms period, and the motors' limits sharpen it).
"""

from __future__ import annotations

import numpy as np
import pytest

from controller import LaelapsController
from cosim import Master
from cosim.master import matching_connections
from laelaps.fmu_export import export_fmu
from laelaps.libcosim_run import run_in_libcosim
from plant import MinimalPlant

libcosim = pytest.importorskip("libcosimpy", reason="libcosimpy (OSP libcosim) is not installed")

OPTIONS = {"terrain": "ramp", "ramp_angle_deg": 10.0, "rolling_toes": True,
           "internal_step": 0.00025}
POSE = ("body.x", "body.y", "body.z", "body.roll", "body.pitch", "body.yaw")
TORQUES = tuple(f"{leg}.{joint}.torque" for leg in ("LF", "RF", "LH", "RH")
                for joint in ("hip", "knee"))
STEP, STEPS = 1e-3, 1000


def run_natively(algorithm: str) -> tuple[np.ndarray, np.ndarray]:
    comps = {"plant": MinimalPlant(**OPTIONS), "controller": LaelapsController()}
    master = Master(comps, matching_connections(comps, "controller", "plant")
                    + matching_connections(comps, "plant", "controller"), step_size=STEP,
                    algorithm=algorithm)
    master.initialize()
    pose, torques = [], []
    for _ in range(STEPS):
        master.step()
        pose.append([master.get(f"plant.{n}") for n in POSE])
        torques.append([master.get(f"controller.{n}") for n in TORQUES])
    master.terminate()
    return np.array(pose), np.array(torques)


def test_libcosim_runs_our_fmus_as_our_jacobi_master_runs_the_components(tmp_path):
    controller_fmu = export_fmu("controller:LaelapsController", {}, tmp_path / "c.fmu")
    plant_fmu = export_fmu("plant:MinimalPlant", OPTIONS, tmp_path / "p.fmu")
    signals, _ = run_in_libcosim({"controller": controller_fmu, "plant": plant_fmu}, None,
                                 [f"plant.{n}" for n in POSE]
                                 + [f"controller.{n}" for n in TORQUES], STEP, STEPS)
    pose, torques = signals[:, :len(POSE)], signals[:, len(POSE):]
    ours_pose, ours_torques = run_natively("jacobi")
    assert ours_pose[:, 2].min() > 0.4 and np.ptp(ours_pose[:, 0]) > 0.02   # it trots
    assert np.abs(pose - ours_pose).max() < 1e-9
    assert np.abs(torques - ours_torques).max() < 1e-5
    # our default Gauss-Seidel step is another coupling: a different (valid) trajectory
    gs_pose, _ = run_natively("gauss-seidel")
    assert np.abs(gs_pose - pose).max() > 1e-6
