"""The FMI project's Reference FMUs (github modelica/Reference-FMUs) through our Master.

Every co-simulation model of the Reference FMUs, FMI 2.0 and FMI 3.0, runs once in a
:class:`cosim.Master` (one :class:`cosim.FmuComponent`, the model's default experiment)
and once under ``fmpy.simulate_fmu`` on the same step; every output is compared at every
communication point. The source of the Reference FMUs is not part of this repository and
not on the package index, so these tests run only where a checkout is named:

    REFERENCE_FMUS_SOURCE=/path/to/Reference-FMUs pytest tests/cosim/test_reference_fmus.py

They are built here with cmake and the system C compiler (no network). Without the
variable, cmake or a C compiler every test skips. ``benchmarks/reference_fmus.py`` prints
the same comparison as a table.
"""

from __future__ import annotations

import math
import os
import shutil
import subprocess
from dataclasses import dataclass, field
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy import read_model_description

from cosim import ConfigurationError, Master
from cosim.fmu import FmuComponent, FmuError
from tests.cosim.fmu_build import c_compiler

SOURCE_ENV = "REFERENCE_FMUS_SOURCE"
HOW_TO_RUN = ("set REFERENCE_FMUS_SOURCE to a checkout of modelica/Reference-FMUs: "
              "REFERENCE_FMUS_SOURCE=/path/to/Reference-FMUs "
              "pytest tests/cosim/test_reference_fmus.py")

#: The models each FMI version builds (the Reference FMUs' CMakeLists.txt).
MODELS: dict[int, tuple[str, ...]] = {
    2: ("BouncingBall", "Dahlquist", "Feedthrough", "Resource", "Stair", "VanDerPol"),
    3: ("BouncingBall", "Dahlquist", "Feedthrough", "Resource", "Stair", "VanDerPol",
        "StateSpace", "Roberts", "Clocks"),
}

#: Models FmuComponent refuses when the file is opened, with the start of its message.
UNSUPPORTED: dict[tuple[str, int], str] = {
    ("Clocks", 3): ("FMU 'Clocks.fmu' offers no co-simulation interface (only scheduled "
                    "execution); FmuComponent needs an FMI co-simulation FMU"),
}

#: Experiments other than the model's DefaultExperiment: (start, stop, step) in s.
#: Roberts' default runs from 1e-5 s to 1e8 s on an internal Euler step of 1e-6 s. Its
#: step here is a power of two: fmpy asks for steps of (k + 1) h - k h, our Master for h,
#: and with h = 0.01 those differ in the last bit, which moves Roberts' internal grid by
#: one Euler step (4e-8 in y1); with h = 2**-7 both ask for the same steps.
EXPERIMENTS: dict[str, tuple[float, float, float]] = {"Roberts": (0.0, 1.0, 2.0**-7)}

#: Models that end the simulation themselves (Stair: terminateSimulation once counter
#: reaches 10, at t = 9 s).
SELF_STOPPING = ("Stair",)

DEFAULT_STEP = 0.01     # s, where the DefaultExperiment gives no stepSize


def missing_tools(source: str | os.PathLike | None) -> str | None:
    """Why the Reference FMUs cannot be built here (one line), or None."""
    if not source:
        return f"no Reference FMUs source: {HOW_TO_RUN}"
    if not (Path(source) / "CMakeLists.txt").is_file():
        return f"{SOURCE_ENV}={source} holds no CMakeLists.txt: {HOW_TO_RUN}"
    if shutil.which("cmake") is None:
        return f"building the Reference FMUs needs cmake: {HOW_TO_RUN}"
    if c_compiler() is None:
        return f"building the Reference FMUs needs a C compiler: {HOW_TO_RUN}"
    return None


def build_reference_fmus(source: str | os.PathLike, build: str | os.PathLike,
                         jobs: int = 2) -> dict[int, Path]:
    """Build the FMUs of both FMI versions; returns ``{version: folder of the .fmu files}``.

    Only the model targets are built (not the import examples); nothing is downloaded.
    """
    source, build = Path(source).resolve(), Path(build).resolve()
    out = {}
    for version, models in MODELS.items():
        folder = build / f"fmi{version}"
        env = {**os.environ, "CC": c_compiler() or "cc"}
        for command in (
            ["cmake", "-S", str(source), "-B", str(folder), f"-DFMI_VERSION={version}"],
            ["cmake", "--build", str(folder), "--parallel", str(jobs), "--target", *models],
        ):
            done = subprocess.run(command, capture_output=True, text=True, env=env,
                                  check=False)
            if done.returncode != 0:
                raise RuntimeError(f"{' '.join(command)} failed ({done.returncode}):\n"
                                   f"{done.stdout[-3000:]}\n{done.stderr[-3000:]}")
        out[version] = folder / "fmus"
    return out


@dataclass
class Comparison:
    """One model run in our Master and under fmpy.simulate_fmu."""

    model: str
    fmi: int
    step: float = math.nan
    stop_time: float = math.nan
    steps: int = 0                   # our Master's completed steps
    ours_points: int = 0             # communication points recorded (with the start)
    fmpy_points: int = 0
    outputs: list[str] = field(default_factory=list)        # compared
    not_compared: list[str] = field(default_factory=list)   # String outputs
    values: int = 0                  # output values compared (outputs x points)
    max_abs_diff: float = math.nan
    bit_equal: bool = False
    ours_end: float = math.nan       # master.time at the end
    fmpy_end: float = math.nan       # last time in fmpy's result
    stopped_by: tuple[str, float, str] | None = None
    final: dict[str, object] = field(default_factory=dict)   # our last recorded row
    error: str | None = None         # what our FmuComponent raised
    mismatch: str | None = None      # first disagreement at a common point, if any

    @property
    def outcome(self) -> str:
        if self.error is not None:
            return self.error
        if self.stopped_by is not None:
            return f"stopped at t = {self.stopped_by[1]:.6g} s by the FMU"
        return "ran to stop time"


def experiment(path: Path) -> tuple[float, float, float]:
    """(start, stop, step) in s: the DefaultExperiment, or EXPERIMENTS for the model."""
    md = read_model_description(str(path), validate=False)
    de = md.defaultExperiment
    start = float(de.startTime) if de is not None and de.startTime is not None else 0.0
    stop = float(de.stopTime) if de is not None and de.stopTime is not None else 1.0
    step = float(de.stepSize) if de is not None and de.stepSize is not None else DEFAULT_STEP
    return EXPERIMENTS.get(path.stem, (start, stop, step))


def compare(path: Path, version: int) -> Comparison:
    """Run ``path`` in our Master and under fmpy on the same step; compare every output."""
    result = Comparison(path.stem, version)
    start, stop, step = experiment(path)
    result.step, result.stop_time = step, stop
    try:
        fmu = FmuComponent(path, path.stem)
    except FmuError as error:
        result.error = f"{type(error).__name__}: {error}"
        return result
    try:
        md = fmu.model_description
        outputs = [n for n in md.names() if md.variable(n).causality == "output"]
        result.outputs = [n for n in outputs if md.variable(n).type != "String"]
        result.not_compared = [n for n in outputs if md.variable(n).type == "String"]
        fmi_names = {e: (a.name, i) for a in fmu.arrays.values()
                     for i, e in enumerate(a.elements)}
        master = Master({result.model: fmu}, step_size=step)
        rec = master.add_recorder([f"{result.model}.{n}" for n in result.outputs])
        master.initialize(start, stop)
        master.run(stop)
        result.steps = master.step_index
        result.ours_end = master.time
        result.stopped_by = master.stopped_by
        ours = rec.arrays()
    finally:
        fmu.terminate()
    asked = list(dict.fromkeys(fmi_names.get(n, (n, None))[0] for n in result.outputs))
    result_fmpy = fmpy.simulate_fmu(str(path), fmi_type="CoSimulation", start_time=start,
                                    stop_time=stop, step_size=step, output_interval=step,
                                    output=asked, validate=False)
    theirs = fmpy_columns(result_fmpy, result.outputs, fmi_names)
    result.fmpy_end = float(theirs["time"][-1])
    result.final = {n: ours[f"{result.model}.{n}"][-1].item() for n in result.outputs}
    _compare_columns(result, ours, theirs)
    return result


def fmpy_columns(theirs: np.ndarray, outputs: list[str],
                 fmi_names: dict[str, tuple[str, int]]) -> dict[str, np.ndarray]:
    """fmpy's result by our names: an array output (one field of shape ``(n, ...)``)
    gives a column per element, ``y[1]``, ``A[1,2]``, ... (row-major, as ours)."""
    out = {"time": np.asarray(theirs["time"])}
    for name in outputs:
        if name in fmi_names:
            array, i = fmi_names[name]
            values = np.asarray(theirs[array])
            out[name] = values.reshape(len(values), -1)[:, i]
        else:
            out[name] = np.asarray(theirs[name])
    return out


def _compare_columns(result: Comparison, ours: dict[str, np.ndarray],
                     theirs: dict[str, np.ndarray]) -> None:
    """Compare at the communication points both have (the first min(n_ours, n_fmpy))."""
    result.ours_points, result.fmpy_points = len(ours["time"]), len(theirs["time"])
    n = min(result.ours_points, result.fmpy_points)
    worst, equal = 0.0, result.ours_points == result.fmpy_points
    for name in ["time", *result.outputs]:
        a = np.asarray(ours["time" if name == "time" else f"{result.model}.{name}"][:n])
        b = np.asarray(theirs[name][:n])
        diff = np.abs(a.astype(np.float64) - b.astype(np.float64))
        same = a == b
        if not same.all():
            equal = False
            i = int(np.argmax(~same))
            if result.mismatch is None:
                result.mismatch = (f"{name} at t = {ours['time'][i]:.6g} s: ours {a[i]!r}, "
                                   f"fmpy {b[i]!r}")
        if name != "time":
            result.values += n
            worst = max(worst, float(diff.max(initial=0.0)))
    result.max_abs_diff, result.bit_equal = worst, equal


# ---------------------------------------------------------------------- tests
@pytest.fixture(scope="module")
def reference_fmus(tmp_path_factory) -> dict[int, Path]:
    """The Reference FMUs of FMI 2 and FMI 3, built once per test module."""
    source = os.environ.get(SOURCE_ENV)
    if (why := missing_tools(source)) is not None:
        pytest.skip(why)
    return build_reference_fmus(source, tmp_path_factory.mktemp("reference-fmus"))


CASES = [pytest.param(model, version, id=f"{model}-fmi{version}")
         for version, models in MODELS.items() for model in models
         if (model, version) not in UNSUPPORTED]


class _Comparisons(dict):
    """``(model, version) -> Comparison``, each run once, when a test first asks."""

    def __init__(self, fmus: dict[int, Path]):
        super().__init__()
        self.fmus = fmus

    def __missing__(self, key: tuple[str, int]) -> Comparison:
        model, version = key
        self[key] = found = compare(self.fmus[version] / f"{model}.fmu", version)
        return found


@pytest.fixture(scope="module")
def comparisons(reference_fmus) -> _Comparisons:
    """Each supported model compared once (several tests read the same run)."""
    return _Comparisons(reference_fmus)


@pytest.mark.parametrize(("model", "version"), CASES)
def test_reference_fmu_matches_fmpy_at_every_communication_point(comparisons, model,
                                                                 version):
    """Every output equal bit for bit (no tolerance) at every point both runs have."""
    result = comparisons[model, version]
    assert result.error is None, result.error
    assert result.mismatch is None, result.mismatch
    assert result.max_abs_diff == 0.0
    assert result.values > 0 and result.outputs
    if model in SELF_STOPPING:
        return              # its last point: test_self_stopping_fmu_stops_where_fmpy_stops
    assert result.stopped_by is None
    assert result.bit_equal
    assert result.ours_points == result.fmpy_points == result.steps + 1
    assert result.ours_end == result.fmpy_end == pytest.approx(result.stop_time, abs=1e-9)


@pytest.mark.parametrize("version", [2, 3], ids=["fmi2", "fmi3"])
def test_resource_reads_its_file_from_the_resources_folder(comparisons, version):
    """Resource's y is the first byte of resources/y.txt (``a``: 97)."""
    first = (Path(os.environ[SOURCE_ENV]) / "Resource" / "y.txt").read_bytes()[0]
    result = comparisons["Resource", version]
    assert result.error is None and result.mismatch is None
    assert result.final == {"y": first} and first == ord("a")


SELF_STOPPING_CASES = [pytest.param(m, v, id=f"{m}-fmi{v}")
                       for v in MODELS for m in SELF_STOPPING]


@pytest.mark.parametrize(("model", "version"), SELF_STOPPING_CASES)
def test_self_stopping_fmu_ends_the_run_cleanly_with_its_reason(comparisons, model,
                                                                version):
    result = comparisons[model, version]
    assert result.error is None
    assert result.stopped_by is not None, "the FMU did not stop the run"
    name, t, message = result.stopped_by
    assert name == model and t == result.ours_end < result.stop_time
    flag = "fmi2Terminated true" if version == 2 else "terminateSimulation"
    assert flag in message and f"{model}.fmu" in message


@pytest.mark.parametrize(("model", "version"), SELF_STOPPING_CASES)
def test_self_stopping_fmu_stops_where_fmpy_stops(comparisons, model, version):
    """Stair asks to stop in the step [8.8, 9] s and completes it (FMI 2: fmi2Discard,
    fmi2Terminated true, fmi2LastSuccessfulTime 9 s; FMI 3: terminateSimulation,
    lastSuccessfulTime 9 s): the step counts as taken, the run ends at 9 s with that
    row recorded, as fmpy's."""
    result = comparisons[model, version]
    assert result.stopped_by is not None
    assert result.stopped_by[1] == result.ours_end == result.fmpy_end == 9.0
    assert result.ours_points == result.fmpy_points == result.steps + 1 == 46
    assert result.bit_equal
    assert result.final == {"counter": 10}


def test_state_space_compares_every_output_element(comparisons):
    """StateSpace (FMI 3): y[1]..y[3], sized by the tunable structural parameter r, each
    equal to fmpy's at every communication point."""
    result = comparisons["StateSpace", 3]
    assert result.error is None, result.error
    assert result.outputs == ["y[1]", "y[2]", "y[3]"]
    assert result.values == 3 * result.fmpy_points == 3 * 1001
    assert result.bit_equal and result.mismatch is None and result.max_abs_diff == 0.0


def test_state_space_sizes_are_fixed_at_instantiation(reference_fmus):
    fmu = FmuComponent(reference_fmus[3] / "StateSpace.fmu")
    try:
        assert fmu.structural_parameters["n"] == ("A", "B", "C", "x0", "x", "der(x)")
        assert fmu.arrays["A"].shape == (3, 3) and fmu.arrays["y"].shape == (3,)
        for when in ("instantiated", "step mode"):
            with pytest.raises(ConfigurationError) as info:
                fmu.set("n", 2)
            message = str(info.value)
            assert "\n" not in message and "'n' is a structural parameter" in message
            assert "fixed at instantiation" in message, when
            if when == "instantiated":
                fmu.setup_experiment(0.0, 1.0)
                fmu.enter_initialization_mode()
                fmu.exit_initialization_mode()
        with pytest.raises(ConfigurationError, match="'m' is a structural parameter"):
            fmu.set_integer([fmu.value_reference("m")], [2])
        fmu.do_step(0.0, 0.01)
        assert fmu.get("n") == 3
    finally:
        fmu.terminate()


@pytest.mark.parametrize(("model", "version"), [pytest.param(m, v, id=f"{m}-fmi{v}")
                                                for m, v in UNSUPPORTED])
def test_unsupported_reference_fmu_is_refused_in_one_line(reference_fmus, model, version):
    with pytest.raises(FmuError) as info:
        FmuComponent(reference_fmus[version] / f"{model}.fmu")
    assert str(info.value).startswith(UNSUPPORTED[model, version])
    assert "\n" not in str(info.value)
