"""Scenarios as SSP 1.0 packages: export, the round trip into our Master, another master
(OSP libcosim) reading the same package, and one-line errors for malformed packages."""

from __future__ import annotations

import math
import zipfile
from pathlib import Path

import numpy as np
import pytest

from cosim import load_scenario
from cosim.scenario import ScenarioError, read_scenario
from cosim.ssp import SspError, si_definition, si_exponents
from laelaps.cli import main

ROOT = Path(__file__).resolve().parents[2]
TASK = [str(ROOT / "scenarios" / "ramp_up_10.toml"), "--plant", "minimal"]
SIGNALS = [f"plant.body.{n}" for n in ("x", "y", "z", "roll", "pitch", "yaw")] + [
    f"controller.{leg}.{joint}.torque" for leg in ("LF", "RF", "LH", "RH")
    for joint in ("hip", "knee")]
STEPS = 300


@pytest.fixture(scope="module")
def package(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("ssp") / "task.ssp"
    assert main(["export-ssp", *TASK[:1], str(out), *TASK[1:]]) == 0
    return out


def trajectory(master) -> np.ndarray:
    master.initialize(0.0)
    rows = []
    for _ in range(STEPS):
        master.step()
        rows.append([master.get(name) for name in SIGNALS])
    master.terminate()
    return np.array(rows)


def test_the_package_is_valid_ssp_and_runs_in_our_master_bit_for_bit(package):
    from fmpy.ssp.ssd import read_ssd

    ssd = read_ssd(str(package), validate=True)          # the standard's schema
    assert sorted(e.name for e in ssd.system.elements) == ["controller", "plant"]
    assert len(ssd.system.connections) == 24
    with zipfile.ZipFile(package) as zf:
        assert {"resources/plant.fmu", "resources/controller.fmu"} <= set(zf.namelist())
    through = trajectory(load_scenario(package))
    native = trajectory(read_scenario(TASK[0], [ROOT / "scenarios" / "plants" /
                                                "minimal.toml"]).build())
    assert np.array_equal(through, native)
    scenario = read_scenario(package)
    assert scenario.step_size == 1e-3 and scenario.stop_time == 30.0


def test_libcosim_reads_the_package_and_runs_it_as_our_jacobi_master(package, tmp_path):
    pytest.importorskip("libcosimpy", reason="libcosimpy (OSP libcosim) is not installed")
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.ERROR)
    zipfile.ZipFile(package).extractall(tmp_path)
    execution = CosimExecution.from_ssp_file(ssp_path=str(tmp_path), step_size=10**6)
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    index = {"plant": execution.slave_index_from_instance_name("plant"),
             "controller": execution.slave_index_from_instance_name("controller")}
    refs = {comp: {v.name.decode(): v.reference for v in execution.slave_variables(i)}
            for comp, i in index.items()}
    rows = []
    for _ in range(STEPS):
        execution.step()
        row = []
        for name in SIGNALS:
            comp, _, var = name.partition(".")
            row += observer.last_real_values(index[comp], [refs[comp][var]])
        rows.append(row)
    theirs = np.array(rows)
    ours = trajectory(read_scenario(TASK[0], [ROOT / "scenarios" / "plants" / "minimal.toml",
                                              {"simulation": {"algorithm": "jacobi"}}]
                                    ).build(record=False))
    assert np.abs(theirs[:, :6] - ours[:, :6]).max() < 1e-9
    assert np.abs(theirs[:, 6:] - ours[:, 6:]).max() < 1e-5


def test_a_scenario_with_inputs_is_refused_in_one_line(tmp_path, capsys):
    assert main(["export-ssp", str(ROOT / "scenarios" / "flat_trot.toml"),
                 str(tmp_path / "x.ssp")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "[inputs]" in err[0] and "SSP 1.0" in err[0]


def rewrite(package: Path, out: Path, edit) -> Path:
    with zipfile.ZipFile(package) as src, zipfile.ZipFile(out, "w") as dst:
        for item in src.namelist():
            data = src.read(item)
            if item == "SystemStructure.ssd":
                data = edit(data.decode()).encode()
            dst.writestr(item, data)
    return out


@pytest.mark.parametrize("edit, message", [
    (lambda x: x.replace('source="resources/plant.fmu"', 'source="resources/none.fmu"'),
     "its FMU 'resources/none.fmu' is not in the package"),
    (lambda x: x.replace('endConnector="LF.hip.torque"', 'endConnector="LF.hip.moment"', 1),
     "a connector 'plant' does not list"),
    (lambda x: x.replace('unit="N.m"', 'unit="lbf.ft"', 1),
     "is not defined in the SSD's Units"),
    (lambda x: x.replace("<ssd:Elements>", "<ssd:Elementz>", 1), "is not valid SSP 1.0"),
])
def test_a_malformed_package_is_a_one_line_error(package, tmp_path, capsys, edit, message):
    bad = rewrite(package, tmp_path / "bad.ssp", edit)
    with pytest.raises(ScenarioError, match=message):
        read_scenario(bad)
    assert main(["run", str(bad), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(bad) in err[0]


def test_not_a_zip_and_units_are_checked(tmp_path):
    (tmp_path / "x.ssp").write_text("hello")
    with pytest.raises(ScenarioError, match="not an SSP file"):
        read_scenario(tmp_path / "x.ssp")
    assert si_exponents("N.m/(rad.s)") == {"kg": 1, "m": 2, "s": -3, "rad": -1}
    assert si_exponents("rad/s") == {"rad": 1, "s": -1} and si_exponents("1") == {}
    exponents, to_si = si_definition("deg/s")       # a unit with a factor to SI
    assert exponents == {"rad": 1, "s": -1} and to_si == pytest.approx(math.pi / 180, rel=1e-15)
    assert si_definition("N.m")[1] == 1.0 and si_definition("s/deg")[1] == pytest.approx(
        180 / math.pi, rel=1e-15)
    with pytest.raises(SspError, match="the symbol 'ft' has no SI definition"):
        si_exponents("lbf.ft".replace("lbf.", ""))
