"""laelaps.fmu_export and ``laelaps export-fmu``: our components as FMI 2.0 co-simulation
FMUs, checked against the components they wrap.

Every FMU is built at test time (pythonfmu, a test extra). Each one passes fmpy's
validation, runs standalone under ``fmpy.simulate_fmu``, declares the native component's
model description, and, imported back through :class:`cosim.FmuComponent`, runs the
closed-loop trot up the 10 deg ramp bit for bit as the all-native system does (the minimal
plant over 1 s, the reduced Exudyn plant over 0.3 s), snapshots included.
"""

from __future__ import annotations

import json
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pythonfmu", reason="exporting FMUs needs pythonfmu (test extras)")

from controller import LaelapsController  # noqa: E402
from cosim import Component, FmuComponent, Master  # noqa: E402
from cosim.errors import ConfigurationError  # noqa: E402
from cosim.master import matching_connections  # noqa: E402
from laelaps import cli  # noqa: E402
from laelaps.fmu_export import CONFIG, export_fmu  # noqa: E402
from plant import LaelapsPlant, MinimalPlant  # noqa: E402

RAMP = {"terrain": "ramp", "ramp_angle_deg": 10.0}
MINIMAL = {**RAMP, "rolling_toes": True, "internal_step": 0.00025}  # the minimal preset
EXUDYN = {**RAMP, "reduced": True}                                  # the exudyn preset
LEGS = ("LF", "RF", "LH", "RH")
POSE = [f"plant.body.{q}" for q in ("x", "y", "z", "roll", "pitch", "yaw")]
JOINTS = [f"plant.{leg}.{j}.angle" for leg in LEGS for j in ("hip", "knee")]
TORQUES = [f"controller.{leg}.{j}.torque" for leg in LEGS for j in ("hip", "knee")]
RECORDED = POSE + JOINTS + TORQUES
CLASSES = {"controller": LaelapsController, "minimal": MinimalPlant, "exudyn": LaelapsPlant}
KINDS = {"controller": ("controller:LaelapsController", {}),
         "minimal": ("plant:MinimalPlant", MINIMAL),
         "exudyn": ("plant:LaelapsPlant", EXUDYN)}


@pytest.fixture(scope="module")
def fmus(tmp_path_factory) -> dict[str, Path]:
    """The controller, the minimal plant and the reduced Exudyn plant, each as an FMU."""
    folder = tmp_path_factory.mktemp("fmus")
    return {name: export_fmu(kind, options, folder / f"{name}.fmu")
            for name, (kind, options) in KINDS.items()}


def native(name: str) -> Component:
    kind, options = KINDS[name]
    return CLASSES[name](**options)


def trot(controller: Component, plant: Component, seconds: float,
         snapshot_at: float | None = None) -> dict[str, np.ndarray]:
    """The closed-loop trot at 1 kHz: pose, joint angles and torques at every step.

    With ``snapshot_at``, the master snapshots there, runs to the end, restores and runs
    to the end again: the second half is what is returned.
    """
    components = {"plant": plant, "controller": controller}
    links = (matching_connections(components, "controller", "plant")
             + matching_connections(components, "plant", "controller"))
    master = Master(components, links, step_size=1e-3)
    recorder = master.add_recorder(RECORDED)
    master.initialize(0.0, seconds)
    try:
        if snapshot_at is None:
            master.run(seconds)
            return recorder.arrays()
        master.run(snapshot_at)
        snap = master.snapshot()
        master.run(seconds)
        first = recorder.arrays()
        master.restore(snap)
        master.run(seconds)
        second = recorder.arrays()
        for name in first:
            assert np.array_equal(first[name], second[name]), name  # the replay: exact
        return second
    finally:
        master.terminate()


def assert_identical(got: dict[str, np.ndarray], want: dict[str, np.ndarray]) -> None:
    assert list(got) == list(want)
    for name in want:
        assert got[name].shape == want[name].shape, name
        assert np.array_equal(got[name], want[name]), (
            f"{name}: largest gap {np.abs(got[name] - want[name]).max():.3g}")


# ---------------------------------------------------------------------- the FMUs themselves
@pytest.mark.parametrize("name", list(KINDS))
def test_the_fmu_validates_and_declares_the_native_model_description(fmus, name):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(fmus[name])) == []
    fmu = FmuComponent(fmus[name])
    try:
        got, want = fmu.model_description, native(name).model_description
        assert got.model_name == CLASSES[name].__name__
        assert fmu.can_get_and_set_state and not fmu.skipped_variables
        assert [(v.name, v.causality, v.variability, v.start, v.unit, v.description)
                for v in got.variables] == [
            (v.name, v.causality, v.variability, v.start, v.unit, v.description)
            for v in want.variables]
        assert ({k: frozenset(v or ()) for k, v in got.feedthrough.items() if v}
                == {k: frozenset(v or ()) for k, v in want.feedthrough.items() if v})
    finally:
        fmu.terminate()
    with zipfile.ZipFile(fmus[name]) as z:  # the class and its options, frozen in
        assert json.loads(z.read(f"resources/{CONFIG}")) == {
            "type": KINDS[name][0], "options": KINDS[name][1]}


@pytest.mark.parametrize(("name", "given", "output"), [
    ("controller", "LF.hip.angle", "LF.hip.torque"),
    ("minimal", "LF.hip.torque", "body.z"),
    ("exudyn", "LF.hip.torque", "body.z"),
])
def test_fmpy_simulates_the_fmu_alone_with_a_given_input(fmus, name, given, output):
    from fmpy import simulate_fmu

    signal = np.array([(0.0, 0.1), (0.02, 0.1)], dtype=[("time", float), (given, float)])
    result = simulate_fmu(str(fmus[name]), stop_time=0.02, output_interval=1e-3,
                          input=signal, output=[output])
    assert len(result) == 21 and np.isfinite(result[output]).all()
    # the same input on the native component gives the same output, bit for bit
    comp = native(name)
    comp.setup_experiment(0.0, 0.02)
    comp.enter_initialization_mode()
    comp.set(given, 0.1)
    comp.exit_initialization_mode()
    want = [comp.get(output)]
    for k in range(20):
        comp.set(given, 0.1)
        comp.do_step(k * 1e-3, 1e-3)
        want.append(comp.get(output))
    comp.terminate()
    assert np.array_equal(result[output], want)


# ---------------------------------------------------------------------- closed loop
@pytest.fixture(scope="module")
def minimal_native() -> dict[str, np.ndarray]:
    return trot(LaelapsController(), MinimalPlant(**MINIMAL), 1.0)


@pytest.mark.parametrize(("controller_fmu", "plant_fmu"),
                         [(True, False), (False, True), (True, True)])
def test_the_trot_on_the_minimal_plant_matches_the_native_run_bit_for_bit(
        fmus, minimal_native, controller_fmu, plant_fmu):
    controller = FmuComponent(fmus["controller"]) if controller_fmu else native("controller")
    plant = FmuComponent(fmus["minimal"]) if plant_fmu else native("minimal")
    got = trot(controller, plant, 1.0)
    assert_identical(got, minimal_native)
    assert 0.4 < got["plant.body.z"].min()            # trotting on its toes, not fallen
    assert np.abs(got["plant.body.yaw"]).max() < 0.15


def test_the_trot_on_the_exudyn_plant_and_its_snapshot_match_bit_for_bit(fmus):
    seconds, at = 0.3, 0.15
    controller, plant = (lambda: FmuComponent(fmus["controller"]),
                         lambda: FmuComponent(fmus["exudyn"]))
    want = trot(native("controller"), native("exudyn"), seconds)
    assert_identical(trot(controller(), native("exudyn"), seconds), want)
    assert_identical(trot(native("controller"), plant(), seconds), want)
    assert_identical(trot(controller(), plant(), seconds), want)
    # a snapshot and its replay: the same through the FMU states as natively
    assert_identical(trot(controller(), plant(), seconds, snapshot_at=at),
                     trot(native("controller"), native("exudyn"), seconds, snapshot_at=at))


def test_a_snapshot_through_the_fmu_states_replays_the_minimal_trot_exactly(
        fmus, minimal_native):
    got = trot(FmuComponent(fmus["controller"]), FmuComponent(fmus["minimal"]), 1.0,
               snapshot_at=0.5)
    assert_identical(got, minimal_native)


# ---------------------------------------------------------------------- errors, the command
def test_an_option_the_component_does_not_take_is_one_line_naming_it(tmp_path):
    with pytest.raises(ConfigurationError) as info:
        export_fmu("plant:MinimalPlant", {"rolling_toe": True}, tmp_path / "p.fmu")
    text = str(info.value)
    assert "\n" not in text and "'rolling_toe'" in text and "rolling_toes" in text
    with pytest.raises(ConfigurationError, match="takes no option 'gains'.*derivative"):
        export_fmu("controller:LaelapsController", {"gains": 1}, tmp_path / "c.fmu")
    assert not list(tmp_path.iterdir())


def test_the_command_writes_the_fmu_and_prints_its_path_last(tmp_path, capsys):
    out = tmp_path / "sub" / "plant.fmu"
    assert cli.main(["export-fmu", "minimal-plant", str(out), "--option", "terrain=ramp",
                     "--option", "ramp_angle_deg=10"]) == 0
    assert capsys.readouterr().out.splitlines()[-1] == str(out.resolve())
    with zipfile.ZipFile(out) as z:        # the preset's options, then --option's
        assert json.loads(z.read(f"resources/{CONFIG}"))["options"] == MINIMAL
    assert cli.main(["export-fmu", "controller", str(tmp_path / "c.fmu"),
                     "--option", "gains=1"]) == 2
    assert capsys.readouterr().err.startswith(
        "laelaps: error: LaelapsController takes no option 'gains'; expected one of: a, b,")
    assert cli.main(["export-fmu", "plant", str(tmp_path / "p.fmu"),
                     "--option", "rolling_toes=true"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "takes no option 'rolling_toes'" in err
    assert "reduced" in err and not (tmp_path / "p.fmu").exists()
    assert cli.main(["export-fmu", "controller", str(tmp_path / "c.zip")]) == 2
    assert "ending in .fmu" in capsys.readouterr().err


def test_an_fmu_opened_where_the_project_is_not_importable_says_so(fmus, tmp_path):
    # no site processing (-S): the venv's packages on the path, but not the project's
    # editable-install finder (a .pth file); the working folder is elsewhere
    code = ("import sys; sys.path.append(sys.argv[1]); import fmpy\n"
            "try:\n"
            "    import laelaps\n"
            "    print('laelaps importable')\n"
            "except ImportError:\n"
            "    pass\n"
            "try:\n"
            "    fmpy.simulate_fmu(sys.argv[2], stop_time=0.01, output_interval=1e-3)\n"
            "except Exception as exc:\n"
            "    print(f'failed: {exc}')\n")
    run = subprocess.run([sys.executable, "-I", "-S", "-c", code,
                          sysconfig.get_paths()["purelib"], str(fmus["controller"])],
                         cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip() == "failed: Failed to instantiate model"
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(
        "this FMU needs the laelaps-cosim package importable in the Python that runs it")
    assert "No module named 'laelaps'" in lines[0]
