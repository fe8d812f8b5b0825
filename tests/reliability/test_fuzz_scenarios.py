"""Fuzzing scenario files: every outcome is a correct build or a one-line error naming the file.

A case (:class:`ScenarioCase`) is a set of TOML files written into a fresh folder: the
main scenario, derived from a valid two-component scenario (the joint servos and the
controller, cheap to build) by mutations (wrong values, wrong types, extreme numbers
including ``nan``, ``inf``, ``-0.0`` and ``1e300``, unicode names, missing and extra
tables and keys, a line of TOML syntax noise), split over ``extends`` bases (chains,
cycles, missing bases), plus ``--set`` strings. :func:`run_scenario_case` reads it,
applies the settings, builds it without a recorder and takes one master step; it
classifies the outcome (:class:`Outcome`). The test asserts that no case ends in any
other outcome; ``benchmarks/reliability.py`` runs the same generator at full count.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cosim.errors import ConfigurationError, CosimError

#: The outcome kinds: a correct build (and step), a one-line error naming the file, or
#: anything else (a traceback of another type, a multi-line message, a message that does
#: not name the file, a hang, a file left half-written).
CORRECT, ERROR, OTHER = "correct", "one-line error", "other"

BASE: dict[str, Any] = {
    "description": "servo and controller, fuzzed",
    "simulation": {"step_size": 0.001, "stop_time": 0.01, "algorithm": "gauss-seidel"},
    "components": {
        "plant": {"type": "plant.servo:JointServo", "options": {"reflected_rotor": False}},
        "controller": {"type": "controller:LaelapsController",
                       "parameters": {"pid.p": 700.0, "pid.d": 10.0}},
    },
    "connect": [{"from": "controller", "to": "plant"}, {"from": "plant", "to": "controller"}],
    "inputs": {"controller.LF.toe.yc": -0.525},
    "record": {"variables": ["plant.*.angle"], "decimation": 1},
    "plots": [{"title": "LF hip", "variables": ["plant.LF.hip.angle"]}],
    "task": {"observe": ["roll", "pitch"], "agent_period": 1.0},
}

#: Keys a mutation may add (known keys in the wrong place, unknown and unicode keys).
EXTRA_KEYS = ("step_size", "type", "fmu", "rate", "options", "parameters", "extends",
              "variables", "from", "to", "décimation", "名前", "x y", "", "🦿", "pid.p")

#: File names of the main scenario and its bases (spaces, accents, other scripts).
FILE_NAMES = ("scenario.toml", "scénario ü.toml", "場景.toml", "base-1.toml", "a b.toml")

EXTREME_FLOATS = (math.nan, math.inf, -math.inf, -0.0, 0.0, 1e300, -1e300, 5e-324, 1e-300,
                  0.001, 1e9, 0.1, 2.0)


def toml_values(depth: int = 2) -> st.SearchStrategy[Any]:
    """Values TOML can hold: extreme numbers, unicode strings, booleans, arrays, tables."""
    scalars = st.one_of(
        st.sampled_from(EXTREME_FLOATS),
        st.floats(allow_nan=True, allow_infinity=True),
        st.integers(min_value=-(2**63), max_value=2**63 - 1),
        st.sampled_from((0, 1, -1, 2, 10**9, 10**18)),
        st.booleans(),
        st.text(max_size=12),
        st.sampled_from(("plant", "controller", "plant.servo:JointServo", "jacobi",
                         "controller.*.torque", "plant.LF.hip.angle", "x:Y", "os:path",
                         "cosim:Component", "  ", "missing.fmu", "[", "*")),
    )
    if depth <= 0:
        return scalars
    inner = toml_values(depth - 1)
    return st.one_of(scalars, st.lists(inner, max_size=3),
                     st.dictionaries(st.sampled_from(EXTRA_KEYS + ("a", "b")), inner,
                                     max_size=3))


def _paths(data: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    """Every key path of ``data`` (dict keys and list indices), tables first."""
    out: list[tuple[Any, ...]] = []
    items = (data.items() if isinstance(data, dict)
             else enumerate(data) if isinstance(data, list) else ())
    for k, v in items:
        out.append((*prefix, k))
        out.extend(_paths(v, (*prefix, k)))
    return out


def _parent(data: Any, path: tuple[Any, ...]) -> Any:
    for k in path[:-1]:
        data = data[k]
    return data


@st.composite
def mutated_data(draw: st.DrawFn) -> dict[str, Any]:
    """The base scenario with a few mutations applied."""
    data = copy.deepcopy(BASE)
    for _ in range(draw(st.sampled_from((0, 0, 1, 1, 1, 2, 3, 4)))):
        paths = _paths(data)
        op = draw(st.sampled_from(("set", "set", "delete", "add", "rename")))
        if not paths:
            op = "add"
        if op == "add":
            tables = [()] + [p for p in paths if isinstance(_parent(data, p + (0,)), dict)]
            table = draw(st.sampled_from(tables))
            target = _parent(data, table + (0,))
            target[draw(st.sampled_from(EXTRA_KEYS))] = draw(toml_values())
            continue
        path = draw(st.sampled_from(paths))
        parent = _parent(data, path)
        if op == "set":
            parent[path[-1]] = draw(toml_values())
        elif op == "delete":
            del parent[path[-1]]
        elif isinstance(parent, dict):      # rename: a unicode or odd key
            value = parent.pop(path[-1])
            parent[draw(st.sampled_from(EXTRA_KEYS) | st.text(min_size=1, max_size=6))] = value
    return data


@dataclass(frozen=True)
class ScenarioCase:
    """Files to write (name -> text), the main one, and ``--set`` strings to apply."""

    files: dict[str, str]
    main: str
    settings: tuple[str, ...] = ()
    note: str = ""

    def __repr__(self) -> str:  # short, for the benchmark's examples
        return f"ScenarioCase({self.note}; files={list(self.files)}, settings={self.settings})"


SETTING_NAMES = ("plant.reflected_rotor", "controller.pid.p", "controller.convention",
                 "controller.trajectory.omega", "plant.bogus", "ghost.x", "plant.", ".x",
                 "plant", "contrôleur.pid.p", "controller.LF.toe.yc")
SETTING_VALUES = ("true", "20", "1e-3", "nan", "inf", "-inf", "-0.0", "1e300", '"flat"',
                  "[10, -10]", "{a = 1}", "1979-05-27", "flat", "ü", "", "[nan]", "0x10",
                  '"unterminated', "[1, [2]]")


@st.composite
def setting_texts(draw: st.DrawFn) -> str:
    """A ``--set`` string: known and unknown names, TOML and non-TOML values, noise."""
    pick = draw(st.integers(0, 9))
    if pick == 0:
        return draw(st.text(max_size=20))
    if pick <= 4:
        return draw(st.sampled_from(VALID_SETTINGS))
    return (draw(st.sampled_from(SETTING_NAMES)) + draw(st.sampled_from(("=", " = ", "", "==")))
            + draw(st.sampled_from(SETTING_VALUES)))


VALID_SETTINGS = ("plant.reflected_rotor=true", "controller.pid.p=20",
                  "controller.pid.d = 1e-3", "controller.trajectory.omega=30",
                  "controller.pid.i=-0.0")

NOISE = ("[", "]]", "= 1", 'x = "', "[simulation]", "[[components]]", "a = 1\na = 2",
         "\x00", "x = 1979-05-27T07:32:00", "x = [1, 'a',]", "inf = nan", "[task]\n[task]")


@st.composite
def scenario_cases(draw: st.DrawFn) -> ScenarioCase:
    """A main scenario file, its ``extends`` bases and settings."""
    data = draw(mutated_data())
    names = list(draw(st.permutations(FILE_NAMES)))
    main, bases = names[0], names[1:1 + draw(st.sampled_from((0, 0, 1, 1, 2, 3)))]
    contents: dict[str, dict[str, Any]] = {n: {} for n in [main, *bases]}
    for key, value in data.items():          # each top-level key to one or two files
        contents[draw(st.sampled_from([main, *bases]))][key] = value
        if bases and draw(st.booleans()):
            contents[draw(st.sampled_from(bases))][key] = copy.deepcopy(value)
    bad_links = ["missing.toml", "sub/none.toml", main, ""]
    notes = []
    for i, name in enumerate([main, *bases]):  # extends: chains, cycles and missing bases
        later = bases[i:]                     # a chain main -> bases[0] -> bases[1] ...
        links = later * 6 + bad_links + bases if later else bad_links + bases
        k = draw(st.integers(0, 2)) if name == main or draw(st.integers(0, 3)) == 3 else 0
        if name == main and bases and k == 0:
            k = 1
        chosen = [draw(st.sampled_from(links)) for _ in range(k)]
        if chosen:
            contents[name] = {"extends": chosen[0] if len(chosen) == 1 and draw(st.booleans())
                              else chosen, **contents[name]}
            notes.append(f"{name} extends {chosen}")
    if draw(st.integers(0, 9)) == 9:
        contents[main]["extends"] = draw(toml_values(1))
        notes.append("odd extends")
    files = {}
    for name, content in contents.items():
        try:
            text = tomli_w.dumps(content)
        except (TypeError, ValueError):       # e.g. a key tomli_w cannot write
            text = ""
        if draw(st.integers(0, 19)) == 19:
            text += "\n" + draw(st.sampled_from(NOISE)) + "\n"
            notes.append(f"noise in {name}")
        files[name] = text
    set_strings = tuple(draw(st.lists(setting_texts(), max_size=3)) if draw(st.booleans())
                        else ())
    return ScenarioCase(files, main, set_strings, "; ".join(notes))


@dataclass
class Outcome:
    """How a case ended: ``kind`` (CORRECT, ERROR or OTHER) and a one-line detail."""

    kind: str
    detail: str = ""


def one_line_naming(message: str, names: list[str]) -> bool:
    """Whether ``message`` is one line and names one of ``names`` (file paths or names)."""
    return "\n" not in message and "\r" not in message and any(n in message for n in names)


def run_scenario_case(case: ScenarioCase, folder: Path) -> Outcome:
    """Write the case's files into ``folder``, read, set, build and step once; classify.

    Returns
    -------
    Outcome
        CORRECT for a build (and a step) that gives a Master of the scenario's
        components; ERROR for a ScenarioError naming one of the case's files, a
        ConfigurationError of a ``--set`` string naming that string, or a one-line
        cosim error of the single step; OTHER for anything else.
    """
    from cosim import Master
    from cosim.scenario import ScenarioError, parse_setting, read_scenario

    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for name, text in case.files.items():
        path = folder / name
        path.write_text(text, encoding="utf-8")
        written.append(str(path))
    main = folder / case.main
    names = written + [str(Path(p).resolve()) for p in written]
    try:
        settings_map = {}
        for text in case.settings:
            try:
                name, value = parse_setting(text)
            except ConfigurationError as exc:
                if isinstance(exc, ScenarioError) or not one_line_naming(str(exc),
                                                                         [repr(text)]):
                    return Outcome(OTHER, f"--set {text!r}: {type(exc).__name__}: {exc}")
                continue                     # the CLI refuses it before reading the file
            settings_map[name] = value
        scenario = read_scenario(main).with_settings(settings_map)
        master = scenario.build(record=False)
    except ScenarioError as exc:
        if one_line_naming(str(exc), names):
            return Outcome(ERROR, str(exc))
        return Outcome(OTHER, f"ScenarioError not one line naming the file: {exc!r}")
    except ConfigurationError as exc:
        if one_line_naming(str(exc), names):
            return Outcome(ERROR, str(exc))
        return Outcome(OTHER, f"{type(exc).__name__} not naming the file: {exc!r}")
    except Exception as exc:  # noqa: BLE001 - the point: any other exception is a finding
        return Outcome(OTHER, f"{type(exc).__name__}: {_first_line(exc)}")
    try:
        if not isinstance(master, Master) or set(master.components) != set(
                scenario.components):
            return Outcome(OTHER, f"build gave {master!r}, not a Master of the components")
        try:
            master.initialize(scenario.start_time, scenario.stop_time)
            master.step()
        except CosimError as exc:
            message = str(exc)
            if "\n" in message:
                return Outcome(OTHER, f"multi-line {type(exc).__name__}: {message!r}")
            return Outcome(ERROR, f"step: {message}")
        except Exception as exc:  # noqa: BLE001
            return Outcome(OTHER, f"step: {type(exc).__name__}: {_first_line(exc)}")
        return Outcome(CORRECT, f"built {len(master.components)} components")
    finally:
        try:
            master.terminate()
        except Exception:  # noqa: BLE001 - a master that was never initialised
            pass


def _first_line(exc: BaseException) -> str:
    lines = str(exc).strip().splitlines()
    return lines[0] if lines else repr(exc)


@pytest.fixture(scope="module", autouse=True)
def _warm(tmp_path_factory: pytest.TempPathFactory) -> None:
    """Import the component classes once, outside the per-example deadline."""
    case = ScenarioCase({"scenario.toml": tomli_w.dumps(BASE)}, "scenario.toml")
    run_scenario_case(case, tmp_path_factory.mktemp("warm"))


def test_the_base_scenario_builds(tmp_path: Path) -> None:
    case = ScenarioCase({"scenario.toml": tomli_w.dumps(BASE)}, "scenario.toml")
    outcome = run_scenario_case(case, tmp_path)
    assert outcome.kind == CORRECT, outcome.detail


@pytest.mark.parametrize("files, main", [
    ({"a.toml": 'extends = "b.toml"\n', "b.toml": 'extends = "a.toml"\n'}, "a.toml"),
    ({"a.toml": 'extends = "a.toml"\n'}, "a.toml"),
    ({"a.toml": 'extends = ["missing.toml"]\n'}, "a.toml"),
    ({"a.toml": "[simulation]\nstep_size = nan\nstop_time = inf\n"}, "a.toml"),
    ({"a.toml": "[simulation]\nstep_size = 1e300\nstop_time = 1e300\n"}, "a.toml"),
    ({"a.toml": "[simulation]\nstep_size = -0.0\nstop_time = 1\n"}, "a.toml"),
])
def test_known_bad_files_are_one_line_errors(tmp_path: Path, files: dict[str, str],
                                             main: str) -> None:
    outcome = run_scenario_case(ScenarioCase(files, main), tmp_path)
    assert outcome.kind == ERROR, outcome.detail


@settings(max_examples=400, deadline=5000, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture,
                                 HealthCheck.data_too_large])
@given(case=scenario_cases())
def test_fuzzed_scenarios_build_or_fail_in_one_line(tmp_path_factory: pytest.TempPathFactory,
                                                     case: ScenarioCase) -> None:
    folder = tmp_path_factory.mktemp("case")
    outcome = run_scenario_case(case, folder)
    assert outcome.kind in (CORRECT, ERROR), f"{outcome.detail}\n{case!r}\n{case.files}"
