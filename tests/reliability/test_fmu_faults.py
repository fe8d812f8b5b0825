"""FMUs that go wrong mid-run: every fault ends the run cleanly, with its data kept.

The faulty first-order lag of ``tests/cosim/fmu_build.py`` (``build_faulty_first_order``,
FMI 2.0 and 3.0, from ``fmu_sources/faulty_first_order.c``) goes wrong at a chosen step
k (:class:`FaultCase`): doStep returns Discard (no stop request), Error or Fatal; the
output y (and so yu and z) becomes NaN or +inf after the step; doStep returns Discard
with a stop request (FMI 2: ``fmi2Terminated`` true; FMI 3: ``terminateSimulation``);
doStep returns Warning; or every ``fmi2GetReal`` / ``fmi3GetFloat64`` fails after the
step. :func:`run_fault_case` runs it in a :class:`cosim.Master` (``via="library"``) or
through ``laelaps run SCENARIO --out DIR`` in-process (``via="cli"``) and classifies
the outcome:

- a failure must be one line naming the component (``lag``), the time of the step that
  failed (``t = k h``) and what failed (the FMI status, or the non-finite outputs); the
  master stays at ``k h`` and the recorded rows up to it are finite; through the CLI it
  is ``laelaps: error: ...`` with exit code 2, and the result folder holds readable
  ``signals.npz`` / ``signals.csv`` of those rows and a ``summary.json`` with status
  ``failed`` and the error (no ``*.tmp`` left);
- a stop request ends the run at ``k h`` normally, with ``Master.stopped_by`` (CLI:
  exit 0, status ``stopped``, the reason printed);
- a warning is an ok step (FMI: "the computation can continue"): the run completes and
  its values are the exact solution.

After each case the same FMU runs again without a fault in a fresh master (the same
process): it must complete with the exact solution (no state leaked from the failure).
"""

from __future__ import annotations

import atexit
import contextlib
import io
import json
import math
import shutil
import tempfile
import traceback
import warnings
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.cosim import fmu_build

CORRECT, ERROR, OTHER = "correct", "one-line error", "other"

#: A failed getReal after a step raises FmuError, not StepFailed, and its message has no
#: time (a finding of docs/reliability.md, not yet fixed in cosim/fmu/component.py).
KNOWN_GETREAL = "other (known: a failed getReal after the step is an FmuError without the time)"

#: ``FmuComponent.do_step`` tests the outputs with ``values.dot(zeros)``, which makes
#: numpy print "RuntimeWarning: invalid value encountered in dot" for an infinite output
#: (inf * 0); through the CLI that warning reaches stderr beside the error line.
KNOWN_INF_WARNING = "other (known: numpy RuntimeWarning for an infinite output)"

#: After fmi2Fatal / fmi3Fatal, ``laelaps run`` writes the resolved scenario first, which
#: reads the FMU's parameters (``cosim/scenario/resolved.py``) and raises FmuError: the
#: result folder stays empty and that error replaces the step failure (a finding).
KNOWN_FATAL = "other (known: laelaps run after a fatal FMU writes an empty result folder)"

NO_COMPILER = "no C compiler ($CC, cc or gcc): the test FMUs cannot be built"

pytestmark = pytest.mark.skipif(fmu_build.c_compiler() is None, reason=NO_COMPILER)

FAULTS = ("discard", "error", "fatal", "nan", "inf", "stop", "warning", "getreal")
FAILURES = ("discard", "error", "fatal", "nan", "inf", "getreal")
STEP, STOP_TIME, K_RATE, U = 0.1, 1.0, 2.0, 1.0
N_STEPS = round(STOP_TIME / STEP)


@dataclass(frozen=True)
class FaultCase:
    """One faulty run: FMI version, the fault (:data:`FAULTS`), the step index k at
    which it happens, and ``via`` ("library": a Master; "cli": ``laelaps run``)."""

    fmi: int
    fault: str
    step: int
    via: str = "library"

    def __repr__(self) -> str:
        return f"fmi{self.fmi}/{self.fault}@{self.step} via {self.via}"


@dataclass
class Outcome:
    """How a case ended: ``kind`` (CORRECT, ERROR or other) and a one-line detail."""

    kind: str
    detail: str = ""


@cache
def _build_dir() -> Path:
    folder = Path(tempfile.mkdtemp(prefix="fmu-faults-build-"))
    atexit.register(shutil.rmtree, folder, ignore_errors=True)
    return folder


@cache
def faulty_fmu(fmi: int) -> Path:
    """The faulty FMI ``fmi`` FMU (compiled once per process)."""
    return fmu_build.build_faulty_first_order(_build_dir() / f"fmi{fmi}", fmi)


def fault_cases(via: str = "library") -> st.SearchStrategy[FaultCase]:
    """Fault kind x step k x FMI version."""
    return st.builds(FaultCase, st.sampled_from((2, 3)), st.sampled_from(FAULTS),
                     st.integers(0, N_STEPS - 1), st.just(via))


def exact(t: np.ndarray) -> np.ndarray:
    """y of the lag from y0 = 0 under the held input U."""
    return U * (1.0 - np.exp(-K_RATE * np.asarray(t)))


def _status_word(case: FaultCase) -> str:
    """What a one-line failure must say failed."""
    if case.fault in ("nan", "inf"):
        return "non-finite output(s) y"
    if case.fault == "getreal":
        return f"fmi{case.fmi}Get" + ("Real" if case.fmi == 2 else "Float64")
    return f"fmi{case.fmi}{case.fault.capitalize()}"


def _names_what_failed(case: FaultCase, message: str, t: float) -> str | None:
    """Why ``message`` is not the one-line failure due (None: it is)."""
    if "\n" in message or "\r" in message:
        return f"multi-line: {message!r}"
    for needed in ("lag", f"t = {t:.6g} s", _status_word(case)):
        if needed not in message:
            return f"does not name {needed!r}: {message}"
    return None


# ------------------------------------------------------------------------ the library
def _master(fmi: int, fault: str, step: int) -> tuple[Any, Any]:
    """A Master of the faulty lag alone (named ``lag``) and its recorder."""
    from cosim import FmuComponent, Master

    fmu = FmuComponent(faulty_fmu(fmi), "lag")
    master = Master({"lag": fmu}, [], step_size=STEP)
    recorder = master.add_recorder(["lag.y", "lag.yu", "lag.z", "lag.steps"])
    fmu.set("k", K_RATE)
    fmu.set("u", U)
    fmu.set("fault", fmu_build.FAULTS[fault])
    fmu.set("fault_step", step)
    return master, recorder


def _check_rows(arrays: dict[str, np.ndarray], rows: int) -> str | None:
    """Why the recorded arrays are not the ``rows`` exact, finite rows (None: they are)."""
    t = arrays["time"]
    if len(t) != rows:
        return f"{len(t)} recorded rows, expected {rows}"
    if not np.allclose(t, np.arange(rows) * STEP, rtol=0, atol=1e-12):
        return f"recorded times {t.tolist()}"
    y = np.asarray(arrays["lag.y"], dtype=float)
    if not np.all(np.isfinite(y)):
        return f"a non-finite recorded y: {y.tolist()}"
    if not np.allclose(y, exact(t), rtol=1e-12, atol=1e-12):
        return "recorded y is not the exact solution"
    return None


def _through_library(case: FaultCase) -> Outcome:
    master, recorder = _master(case.fmi, case.fault, case.step)
    try:
        outcome = _run_library(case, master, recorder)
    finally:
        try:
            master.terminate()
        except Exception as exc:  # noqa: BLE001
            outcome = Outcome(OTHER, f"terminate() raised {type(exc).__name__}: {exc}")
    return outcome


def _run_library(case: FaultCase, master: Any, recorder: Any) -> Outcome:
    from cosim import CosimError, StepFailed

    t_fault = case.step * STEP
    try:
        master.initialize(0.0, STOP_TIME)
        try:
            master.run(STOP_TIME)
        except CosimError as exc:
            if case.fault in ("stop", "warning"):
                return Outcome(OTHER, f"{type(exc).__name__}: {exc}")
            why = _names_what_failed(case, str(exc), t_fault)
            if case.fault == "getreal" and (why or not isinstance(exc, StepFailed)):
                return Outcome(KNOWN_GETREAL, f"{type(exc).__name__}: {exc}")
            if not isinstance(exc, StepFailed):
                return Outcome(OTHER, f"{type(exc).__name__}, not StepFailed: {exc}")
            if why:
                return Outcome(OTHER, why)
            if exc.component != "lag" or not math.isclose(exc.time, t_fault, abs_tol=1e-12):
                return Outcome(OTHER, f"StepFailed of {exc.component!r} at {exc.time}")
            if not math.isclose(master.time, t_fault, abs_tol=1e-12):
                return Outcome(OTHER, f"master at t = {master.time} after the failure")
            bad = _check_rows(recorder.arrays(), case.step + 1)
            return Outcome(OTHER, bad) if bad else Outcome(ERROR, str(exc))
        except Exception as exc:  # noqa: BLE001 - the point: any other exception is a finding
            return Outcome(OTHER, f"traceback {type(exc).__name__}: {exc}")
        if case.fault in FAILURES:
            return Outcome(OTHER, f"ran through to t = {master.time} without an error")
        if case.fault == "stop":
            if master.stopped_by is None:
                return Outcome(OTHER, "stop request: master.stopped_by is None")
            who, at, why = master.stopped_by
            flag = "fmi2Terminated" if case.fmi == 2 else "terminateSimulation"
            if who != "lag" or not math.isclose(at, t_fault, abs_tol=1e-12) or flag not in why:
                return Outcome(OTHER, f"stopped_by {master.stopped_by!r}")
            bad = _check_rows(recorder.arrays(), case.step + 1)
            return Outcome(OTHER, bad) if bad else Outcome(CORRECT, f"stopped: {why}")
        bad = _check_rows(recorder.arrays(), N_STEPS + 1)
        return Outcome(OTHER, bad) if bad else Outcome(CORRECT, "ran through")
    except Exception as exc:  # noqa: BLE001
        return Outcome(OTHER, f"traceback {type(exc).__name__}: {exc}")


def _fresh_run(fmi: int) -> str | None:
    """Run the same FMU without a fault in a fresh master; why it is wrong (None: fine)."""
    master, recorder = _master(fmi, "none", 0)
    try:
        master.initialize(0.0, STOP_TIME)
        master.run(STOP_TIME)
        return _check_rows(recorder.arrays(), N_STEPS + 1)
    except Exception as exc:  # noqa: BLE001
        return f"{type(exc).__name__}: {exc}"
    finally:
        master.terminate()


# ------------------------------------------------------------------------ the CLI
SCENARIO = """\
[simulation]
step_size = {step}
stop_time = {stop}

[components.lag]
fmu = {fmu}
options = {{ validate = false }}
parameters = {{ k = {k}, fault = {fault}, fault_step = {at} }}

[inputs]
"lag.u" = {u}

[record]
variables = ["lag.y", "lag.yu", "lag.z", "lag.steps"]
"""


def write_scenario(case: FaultCase, folder: Path) -> Path:
    """The scenario file of a case, in ``folder``."""
    path = folder / "faulty lag.toml"
    path.write_text(SCENARIO.format(step=STEP, stop=STOP_TIME,
                                    fmu=json.dumps(str(faulty_fmu(case.fmi))),
                                    k=K_RATE, u=U, fault=fmu_build.FAULTS[case.fault],
                                    at=case.step), encoding="utf-8")
    return path


def _read_folder(out: Path) -> tuple[dict | None, dict[str, np.ndarray] | None, str | None]:
    """(summary, signals, why not) of the single result folder in ``out``."""
    left = sorted(p.name for p in out.rglob("*") if p.name.endswith(".tmp"))
    if left:
        return None, None, f"temporary files left: {left}"
    folders = [p for p in out.iterdir() if p.is_dir()] if out.is_dir() else []
    if len(folders) != 1:
        return None, None, f"{len(folders)} result folders"
    folder = folders[0]
    try:
        summary = json.loads((folder / "summary.json").read_text(encoding="utf-8"))
        with np.load(folder / "signals.npz") as npz:
            arrays = {k: npz[k] for k in npz.files}
        csv = np.genfromtxt(folder / "signals.csv", delimiter=",", names=True)
    except Exception as exc:  # noqa: BLE001 - a half-written or missing file is the finding
        return None, None, f"result files unreadable: {type(exc).__name__}: {exc}"
    if np.atleast_1d(csv).shape[0] != len(arrays["time"]):
        return None, None, "signals.csv and signals.npz disagree"
    return summary, arrays, None


def _through_cli(case: FaultCase, folder: Path) -> Outcome:
    from laelaps.cli import main

    scenario = write_scenario(case, folder)
    out = folder / "runs"
    err, stdout = io.StringIO(), io.StringIO()
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(stdout), \
                warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            code = main(["run", str(scenario), "--out", str(out), "--no-progress"])
    except SystemExit as exc:
        return Outcome(OTHER, f"SystemExit {exc.code}: {err.getvalue().strip()[-200:]!r}")
    except Exception as exc:  # noqa: BLE001 - a traceback from the CLI is the finding
        return Outcome(OTHER, f"traceback {type(exc).__name__}: {exc}")
    # Python prints a warning to stderr (once per place and process): count it there.
    shown = [f"{w.category.__name__}: {w.message}" for w in caught]
    lines = [ln for ln in err.getvalue().splitlines()
             if ln.strip() and "[warning] injected fault" not in ln]   # the FMU's own log
    if "Traceback" in err.getvalue():
        return Outcome(OTHER, f"traceback on stderr: {err.getvalue()[-300:]!r}")
    summary, arrays, bad = _read_folder(out)
    t_fault = case.step * STEP
    if case.fault in FAILURES:
        if code != 2 or len(lines) != 1 or not lines[0].startswith("laelaps: error: "):
            return Outcome(OTHER, f"exit {code}, stderr {err.getvalue()[-300:]!r}")
        why = _names_what_failed(case, lines[0], t_fault)
        if case.fault == "fatal" and "after the FMU returned fatal" in lines[0]:
            return Outcome(KNOWN_FATAL, lines[0])
        if case.fault == "getreal" and why:
            return Outcome(KNOWN_GETREAL, lines[0])
        if why:
            return Outcome(OTHER, why)
        if shown:
            known = case.fault == "inf" and all("invalid value" in s for s in shown)
            return Outcome(KNOWN_INF_WARNING if known else OTHER,
                           f"warning on stderr: {shown[0]}")
        if bad:
            return Outcome(OTHER, bad)
        if summary.get("status") != "failed" or "lag" not in (summary.get("error") or ""):
            return Outcome(OTHER, f"summary status {summary.get('status')!r}, "
                           f"error {summary.get('error')!r}")
        bad = _check_rows(arrays, case.step + 1)
        return Outcome(OTHER, bad) if bad else Outcome(ERROR, lines[0])
    if code != 0 or lines or shown:
        return Outcome(OTHER, f"exit {code}, stderr {err.getvalue()[-300:]!r}, "
                       f"warnings {shown}")
    if bad:
        return Outcome(OTHER, bad)
    status = "stopped" if case.fault == "stop" else "completed"
    if summary.get("status") != status:
        return Outcome(OTHER, f"summary status {summary.get('status')!r}, expected {status}")
    if case.fault == "stop" and "stopped: lag asked to stop" not in stdout.getvalue():
        return Outcome(OTHER, f"no stop reason printed: {stdout.getvalue()[-200:]!r}")
    bad = _check_rows(arrays, (case.step if case.fault == "stop" else N_STEPS) + 1)
    return Outcome(OTHER, bad) if bad else Outcome(CORRECT, status)


def run_fault_case(case: FaultCase, folder: Path) -> Outcome:
    """Run the case in ``folder``, then the same FMU once more without a fault; classify.

    The FMU's extracted files go to a temporary folder inside ``folder``, which must be
    empty afterwards.
    """
    folder.mkdir(parents=True, exist_ok=True)
    scratch = folder / "tmp"
    scratch.mkdir(exist_ok=True)
    saved = tempfile.tempdir
    tempfile.tempdir = str(scratch)
    try:
        try:
            outcome = (_through_cli(case, folder) if case.via == "cli"
                       else _through_library(case))
        except Exception as exc:  # noqa: BLE001
            frame = traceback.extract_tb(exc.__traceback__)[-1]
            outcome = Outcome(OTHER, f"harness {type(exc).__name__}: {exc} ({frame.name})")
        again = _fresh_run(case.fmi)
    finally:
        tempfile.tempdir = saved
    if again:
        return Outcome(OTHER, f"the next run in the same process failed: {again} "
                       f"({outcome.kind}: {outcome.detail})")
    left = sorted(p.name for p in scratch.iterdir())
    if left:
        return Outcome(OTHER, f"left behind in the temporary folder: {left}")
    return outcome


# ------------------------------------------------------------------------ tests
@pytest.fixture(scope="module", autouse=True)
def _warm() -> None:
    if fmu_build.c_compiler() is None:
        return
    import laelaps.cli  # noqa: F401

    faulty_fmu(2)
    faulty_fmu(3)


EXPECTED = {"discard": ERROR, "error": ERROR, "fatal": ERROR, "nan": ERROR, "inf": ERROR,
            "stop": CORRECT, "warning": CORRECT, "getreal": ERROR}
def _params() -> list:
    out = []
    for via in ("library", "cli"):
        for fmi in (2, 3):
            for fault in FAULTS:
                out.append(pytest.param(FaultCase(fmi, fault, 3, via),
                                        id=repr(FaultCase(fmi, fault, 3, via))))
    return out


@pytest.mark.parametrize("case", _params())
def test_a_fault_at_step_3(tmp_path: Path, case: FaultCase) -> None:
    outcome = run_fault_case(case, tmp_path)
    assert outcome.kind == EXPECTED[case.fault], outcome.detail


@pytest.mark.parametrize("fmi", [2, 3])
def test_a_fault_free_run_is_exact(fmi: int) -> None:
    assert _fresh_run(fmi) is None


@pytest.mark.parametrize("fmi", [2, 3])
def test_warning_is_an_ok_step_and_logged(fmi: int, caplog: pytest.LogCaptureFixture) -> None:
    outcome = _through_library(FaultCase(fmi, "warning", 2))
    assert outcome.kind == CORRECT, outcome.detail
    assert "injected fault: warning at step 2" in caplog.text


@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize("fault", ["discard", "error", "fatal", "nan", "stop"])
def test_the_same_fmu_runs_again_after_a_fault(tmp_path: Path, fmi: int, fault: str) -> None:
    for _ in range(2):
        outcome = run_fault_case(FaultCase(fmi, fault, 0), tmp_path / fault)
        assert outcome.kind == EXPECTED[fault], outcome.detail


@pytest.mark.parametrize("fmi", [2, 3])
def test_nan_output_is_refused_with_the_names(fmi: int) -> None:
    from cosim import StepFailed

    master, _ = _master(fmi, "nan", 1)
    try:
        master.initialize(0.0, STOP_TIME)
        master.step()
        with pytest.raises(StepFailed, match=r"non-finite output\(s\) y, yu, z after fmi"):
            master.step()
        assert master.get("lag.steps") == 2       # the FMU took the step; the master did not
        assert master.time == pytest.approx(STEP)
    finally:
        master.terminate()


@settings(max_examples=24, deadline=20000, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(case=fault_cases("library") | fault_cases("cli"))
def test_drawn_faults_end_cleanly(tmp_path_factory: pytest.TempPathFactory,
                                  case: FaultCase) -> None:
    outcome = run_fault_case(case, tmp_path_factory.mktemp("case"))
    assert outcome.kind in (CORRECT, ERROR), f"{case!r}: {outcome.detail}"
