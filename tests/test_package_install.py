"""``pip install .`` makes a working package: the wheel carries the shipped scenarios and
policies, and the installed ``laelaps demo`` runs from any folder.

The wheel is built from a clean copy of the checkout's sources and installed, without
its dependencies and without an index, into a fresh virtual environment. That
environment borrows the dependencies (torch, Exudyn, ...) of the interpreter running
the tests through a ``.pth`` file, so nothing is downloaded; the project itself is only
the wheel's copy there (the borrowed folder's own ``.pth`` files, the editable install's
among them, are not run).
"""

from __future__ import annotations

import importlib.util
import json
import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from dataclasses import dataclass
from pathlib import Path

import pytest

import laelaps_data

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("agent", "controller", "cosim", "laelaps", "laelaps_data", "plant")
#: What the copy of the checkout leaves out: nothing of it goes into the wheel.
LEFT_OUT = shutil.ignore_patterns(".git", ".venv", "runs", "build", "*.egg-info",
                                  "__pycache__", ".pytest_cache", ".hypothesis",
                                  ".ruff_cache", "tests", "*.fmu")


@dataclass(frozen=True)
class Installed:
    """The built wheel and the fresh environment it is installed in."""

    wheel: Path
    venv: Path
    site: Path        # the environment's site-packages
    elsewhere: Path   # an empty folder, the commands' working folder
    env: dict[str, str]

    def run(self, argv: list[str], timeout: float = 120) -> subprocess.CompletedProcess:
        return subprocess.run(argv, cwd=self.elsewhere, env=self.env, capture_output=True,
                              text=True, timeout=timeout)

    def python(self, code: str, timeout: float = 120) -> subprocess.CompletedProcess:
        return self.run([str(self.venv / "bin" / "python"), "-c", code], timeout)


def _check(done: subprocess.CompletedProcess, what: str) -> None:
    assert done.returncode == 0, f"{what} failed:\n{done.stdout[-3000:]}\n{done.stderr[-3000:]}"


@pytest.fixture(scope="module")
def installed(tmp_path_factory: pytest.TempPathFactory) -> Installed:
    if importlib.util.find_spec("setuptools") is None:
        pytest.skip("no wheel can be built here: setuptools is not installed in "
                    f"{sys.executable} (the test extra has it: pip install -e '.[test]')")
    tmp = tmp_path_factory.mktemp("install")
    source = tmp / "source"
    shutil.copytree(ROOT, source, ignore=LEFT_OUT)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    env |= {"MPLBACKEND": "Agg", "PYTHONNOUSERSITE": "1", "PIP_DISABLE_PIP_VERSION_CHECK": "1"}
    pip = [sys.executable, "-m", "pip"]
    done = subprocess.run([*pip, "wheel", str(source), "--no-deps", "--no-index",
                           "--no-build-isolation", "-w", str(tmp / "dist")], env=env,
                          capture_output=True, text=True, timeout=300)
    _check(done, "pip wheel")
    (wheel,) = (tmp / "dist").glob("laelaps_cosim-*.whl")
    venv = tmp / "venv"
    _check(subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)],
                          env=env, capture_output=True, text=True, timeout=120), "venv")
    python = venv / "bin" / "python"
    site = Path(subprocess.run([str(python), "-c", "import sysconfig; "
                                "print(sysconfig.get_paths()['purelib'])"], env=env,
                               capture_output=True, text=True, check=True).stdout.strip())
    borrowed = dict.fromkeys(sysconfig.get_paths()[k] for k in ("purelib", "platlib"))
    (site / "borrowed_dependencies.pth").write_text("".join(f"{p}\n" for p in borrowed))
    _check(subprocess.run([*pip, "--python", str(python), "install", "--no-deps",
                           "--no-index", str(wheel)], env=env, capture_output=True, text=True,
                          timeout=300), "pip install")
    elsewhere = tmp / "elsewhere"
    elsewhere.mkdir()
    return Installed(wheel, venv, site.resolve(), elsewhere, env)


def test_the_checkout_finds_its_own_folders_through_the_same_lookup():
    assert laelaps_data.scenarios_dir() == ROOT / "scenarios"
    assert laelaps_data.policies_dir() == ROOT / "policies"
    assert laelaps_data.data_root() == laelaps_data.checkout_root() == ROOT
    assert laelaps_data.preset_path("plant", "minimal") == ROOT / "scenarios/plants/minimal.toml"
    for bad in (("plant", "../ramp_up_10"), ("robot", "minimal")):
        with pytest.raises(ValueError):
            laelaps_data.preset_path(*bad)


def test_the_wheel_holds_every_module_scenario_and_policy(installed):
    names = set(zipfile.ZipFile(installed.wheel).namelist())
    modules = {p.relative_to(ROOT).as_posix() for package in PACKAGES
               for p in (ROOT / package).rglob("*.py") if "__pycache__" not in p.parts}
    assert modules and not modules - names, sorted(modules - names)
    for folder, patterns in (("scenarios", ("*.toml", "*/*.toml", "__init__.py")),
                             ("policies", ("*.pt", "*.toml", "__init__.py"))):
        shipped = {f"laelaps_data/{p.relative_to(ROOT).as_posix()}" for pattern in patterns
                   for p in (ROOT / folder).glob(pattern)}
        assert shipped and not shipped - names, sorted(shipped - names)


def test_the_installed_demo_runs_from_any_folder(installed):
    out = installed.elsewhere / "out"
    done = installed.run([str(installed.venv / "bin" / "laelaps"), "demo", "--plant",
                          "minimal", "--no-progress", "--out", str(out)], timeout=600)
    _check(done, "laelaps demo")
    assert "the shipped policy policies/ramp_up_10.pt" in done.stdout
    folder = Path(done.stdout.strip().splitlines()[-1])
    assert folder.parent == out.resolve() and (folder / "evaluation.json").is_file()
    report = json.loads((folder / "evaluation.json").read_text())
    assert Path(report["scenario"]).is_relative_to(installed.site), report["scenario"]


def test_the_installed_package_reads_its_own_files_and_makes_the_gym_ids(installed):
    done = installed.python(
        "import gymnasium, agent, laelaps_data\n"
        "from agent.resources import policy_path, scenario_path\n"
        "print(scenario_path('ramp_up_10')); print(policy_path('ramp_up_10'))\n"
        "print(laelaps_data.preset_path('plant', 'minimal')); print(agent.__file__)\n"
        "print(laelaps_data.checkout_root())\n"
        "env = gymnasium.make('laelaps/RampUp10-v0', plant='minimal', time_limit=0.5)\n"
        "obs, _ = env.reset(seed=0); print(env.unwrapped.config.ramp_angle_deg)\n"
        "env.step(env.action_space.sample()); env.close()\n", timeout=300)
    _check(done, "the installed package")
    *paths, checkout, angle = done.stdout.split()
    for path in map(Path, paths):
        assert path.is_relative_to(installed.site) and path.is_file(), path
        assert not path.resolve().is_relative_to(ROOT), path
    assert checkout == "None" and float(angle) == 10.0


def test_the_installed_package_refuses_to_write_the_cards(installed):
    done = installed.run([str(installed.venv / "bin" / "laelaps"), "results", "--cards",
                          "--out", str(installed.elsewhere / "results")])
    assert done.returncode == 2 and done.stderr.count("\n") == 1, done.stderr
    assert done.stderr.startswith("laelaps: error: --cards writes the policies' cards in a "
                                  "source checkout")
    assert not (installed.elsewhere / "results").exists()


def test_the_wheel_s_files_are_found_from_a_zip_too(installed):
    # a zip on sys.path (zipimport) gives no real paths: the files are copied out, each
    # folder whole, so that a scenario's extends still finds its base (only laelaps_data
    # comes from the zip: numba caches no function of a module inside one)
    archive = installed.elsewhere.parent / "laelaps_data.zip"
    with zipfile.ZipFile(installed.wheel) as wheel, zipfile.ZipFile(archive, "w") as out:
        for name in wheel.namelist():
            if name.startswith("laelaps_data/"):
                out.writestr(name, wheel.read(name))
    env = installed.env | {"PYTHONPATH": str(archive)}
    done = subprocess.run(
        [str(installed.venv / "bin" / "python"), "-c",
         "import laelaps_data; from cosim.scenario import read_scenario\n"
         "print(laelaps_data.__file__)\n"
         "scenario = read_scenario(laelaps_data.scenario_path('ramp_down_15'),\n"
         "                         [laelaps_data.preset_path('plant', 'minimal')])\n"
         "print(scenario.components['plant'].type, laelaps_data.checkout_root())\n"
         "print(laelaps_data.policy_path('ramp_down_10').stat().st_size)"],
        cwd=installed.elsewhere, env=env, capture_output=True, text=True, timeout=120)
    _check(done, "the zip import")
    origin, kind, checkout, size = done.stdout.split()
    assert origin.startswith(str(archive)) and kind == "plant:MinimalPlant"
    assert checkout == "None" and int(size) == (ROOT / "policies/ramp_down_10.pt").stat().st_size
