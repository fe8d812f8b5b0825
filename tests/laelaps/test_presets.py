"""``--plant`` and ``--controller``: preset overlays that swap a scenario's plant or controller."""

from __future__ import annotations

import math
import os
import pickle
from pathlib import Path

import pytest

from cosim.scenario import ScenarioError, compose_scenario, read_scenario
from laelaps import cli, options
from laelaps.tasks import scenario_env

ROOT = Path(__file__).resolve().parents[2]

TASK = """
[simulation]
step_size = 0.001
stop_time = 0.004

[components.plant]
type = "plant:LaelapsPlant"
options = { terrain = "ramp", ramp_angle_deg = -10.0, ramp_start = 0.5, reduced = true }

[components.controller]
type = "controller:LaelapsController"
options = { d = 20.0 }

[[connect]]
from = "controller"
to = "plant"

[[connect]]
from = "plant"
to = "controller"
"""


@pytest.fixture
def task(tmp_path: Path) -> Path:
    path = tmp_path / "task.toml"
    path.write_text(TASK)
    return path


def overlays(*argv: str) -> tuple:
    return options.overlays_of(cli.build_parser().parse_args([str(a) for a in argv]))


def test_plant_minimal_builds_a_minimal_plant_on_the_tasks_ramp(task):
    from plant import MinimalPlant

    scenario = read_scenario(task, overlays("run", task, "--plant", "minimal"))
    spec = scenario.components["plant"]
    assert spec.type == "plant:MinimalPlant"
    assert spec.options == {"terrain": "ramp", "ramp_angle_deg": -10.0, "ramp_start": 0.5,
                            "reduced": True, "rolling_toes": True, "internal_step": 0.00025}
    master = scenario.build(record=False)
    try:
        plant = master.components["plant"]
        assert isinstance(plant, MinimalPlant)
        assert plant.terrain.slope(1.0) == pytest.approx(math.radians(-10.0))
        assert plant.terrain.slope(0.0) == 0.0
    finally:
        master.terminate()
    # the resolved form is the merged one
    resolved = scenario.resolved()
    assert resolved["components"]["plant"]["type"] == "plant:MinimalPlant"
    assert resolved["components"]["controller"]["options"] == {"d": 20.0}


def test_presets_name_their_files_and_every_command_takes_them(task):
    assert options.preset_names("plant") == ["exudyn", "exudyn-full", "minimal"]
    assert options.preset_names("controller") == ["printed"]
    for kind, name in (("plant", "exudyn"), ("plant", "exudyn-full"), ("plant", "minimal"),
                       ("controller", "printed")):
        path = Path(options.preset_overlay(kind, name))
        assert path == ROOT / options.PRESETS[kind] / f"{name}.toml" and path.is_file()
        assert list(compose_scenario(task, [path])["components"]) == ["plant", "controller"]
    full = compose_scenario(task, overlays("evaluate", "baseline", task, "--plant",
                                           "exudyn-full", "--controller", "printed"))
    assert full["components"]["plant"]["options"]["reduced"] is False
    assert full["components"]["controller"]["options"] == {
        "d": 20.0, "convention": "paper", "derivative": "velocity"}
    for argv in (["run", task], ["train", task], ["evaluate", "baseline", task],
                 ["select", "RUN", task]):
        assert overlays(*argv, "--plant", "minimal", "--controller", "printed") == (
            options.preset_overlay("plant", "minimal"),
            options.preset_overlay("controller", "printed"))
        assert overlays(*argv) == ()


def test_an_unknown_preset_is_one_line_listing_the_names(task, capsys):
    code = cli.main(["run", str(task), "--plant", "nosuch", "--out", str(task.parent)])
    err = capsys.readouterr().err
    assert code == cli.EXIT_ERROR and err.count("\n") == 1
    assert err.startswith("laelaps: error: --plant nosuch: no such preset; expected one of: "
                          "exudyn, exudyn-full, minimal")
    with pytest.raises(options.CliError, match="--controller fast: no such preset; expected one "
                                           "of: printed"):
        options.preset_overlay("controller", "fast")
    with pytest.raises(options.CliError, match="--plant none.toml: no such file"):
        options.preset_overlay("plant", "none.toml")


def test_a_plant_fmu_replaces_the_plant_and_keeps_the_connections(task, tmp_path):
    fmu = tmp_path / "plant.fmu"
    fmu.write_bytes(b"")
    overlay = options.preset_overlay("plant", str(fmu))
    assert overlay == {"components": {"plant": {"fmu": str(fmu.resolve())}}}
    data = compose_scenario(task, [overlay])
    assert data["components"]["plant"] == {"fmu": str(fmu.resolve())}
    assert data["connect"] == [{"from": "controller", "to": "plant"},
                               {"from": "plant", "to": "controller"}]


def test_an_option_the_swapped_plant_does_not_take_names_both_files(tmp_path):
    minimal_task = tmp_path / "minimal.toml"
    minimal_task.write_text(TASK.replace('"plant:LaelapsPlant"', '"plant:MinimalPlant"')
                            .replace("reduced = true", "rolling_toes = true"))
    scenario = read_scenario(minimal_task, [options.preset_overlay("plant", "exudyn")])
    with pytest.raises(ScenarioError) as info:
        scenario.build()
    msg = str(info.value)
    assert "\n" not in msg and info.value.key == "components.plant.options.rolling_toes"
    assert "plant:LaelapsPlant takes no such option" in msg
    assert f"the type in {ROOT / 'scenarios' / 'plants' / 'exudyn.toml'}" in msg


def test_the_env_factory_reads_the_overlays_in_its_workers(task, monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)
    relative = os.path.relpath(options.preset_overlay("plant", "minimal"), tmp_path)
    scenario, env_fn = scenario_env(task, None, None, {"plant.internal_step": 0.0005},
                                    [relative])
    assert scenario.components["plant"].type == "plant:MinimalPlant"
    assert env_fn.overlays == (str(ROOT / "scenarios" / "plants" / "minimal.toml"),)
    assert env_fn.config.ramp_angle_deg == pytest.approx(-10.0)
    again = pickle.loads(pickle.dumps(env_fn))
    assert again == env_fn
    env = again()
    try:
        assert type(env.master.components["plant"]).__name__ == "MinimalPlant"
        assert env.master.scenario.components["plant"].options["internal_step"] == 0.0005
    finally:
        env.close()
