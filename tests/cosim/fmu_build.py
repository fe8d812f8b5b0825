"""Build the test FMUs of :mod:`cosim.fmu` at test time, without the internet.

Two kinds, both of the first-order lag ``dy/dt = k (u - y)`` described in
``fmu_sources/first_order_model.h``:

- C FMUs (FMI 2.0 and FMI 3.0 co-simulation), compiled with the system C compiler
  against the FMI headers that ship with fmpy, in the ``binaries/linux64`` layout;
- a pythonfmu FMU (FMI 2.0), which needs no compiler (pythonfmu ships its binaries).

Also small broken archives for the error tests. Nothing here is committed as a binary:
every FMU is built into a directory the caller gives (a pytest tmp dir).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import uuid
import zipfile
from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import quoteattr

import fmpy

SOURCES = Path(__file__).resolve().parent / "fmu_sources"


@dataclass(frozen=True)
class Var:
    """One variable of the first-order test model (value references as in the C header)."""

    name: str
    vr: int
    type: str            # FMI 2 type name: Real, Integer, Boolean, String
    causality: str
    variability: str
    start: str | None = None
    unit: str | None = None
    description: str = ""
    fmi3_only: bool = False
    aliases: tuple[str | tuple[str, str], ...] = ()   # other names: name or (name, displayUnit)
    dimension: int | None = None        # FMI 3 array of this length (FMI 2 leaves it out)
    shape: tuple[int | str, ...] = ()   # FMI 3 array: a length, or a structural parameter
    fmi3_type: str | None = None        # FMI 3 type name where not the default of `type`


FIRST_ORDER_VARIABLES: tuple[Var, ...] = (
    Var("k", 0, "Real", "parameter", "fixed", "1.0", "1/s", "rate of the lag"),
    Var("u", 1, "Real", "input", "continuous", "0.0", "", "input"),
    Var("y", 2, "Real", "output", "continuous", None, "", "state of the lag"),
    Var("y0", 3, "Real", "parameter", "fixed", "0.0", "", "initial value of y"),
    Var("d", 4, "Real", "parameter", "tunable", "0.5", "", "feedthrough gain of yu"),
    Var("yu", 5, "Real", "output", "continuous", None, "", "y + d u"),
    Var("z", 6, "Real", "output", "continuous", None, "", "2 y"),
    Var("fail_time", 7, "Real", "parameter", "fixed", "1e300", "s",
        "a step ending after this time fails"),
    Var("steps", 8, "Integer", "output", "discrete", None, None, "completed steps"),
    Var("fail_status", 9, "Integer", "parameter", "fixed", "2", None,
        "status of a failing step: 2 discard, 3 error"),
    Var("hold", 10, "Boolean", "input", "discrete", "false", None, "freeze y"),
    Var("label", 11, "String", "parameter", "fixed", "first order lag", None, "a name"),
    Var("time", 12, "Real", "independent", "continuous", None, "s", "simulation time",
        fmi3_only=True),
    Var("stop_time", 13, "Real", "parameter", "fixed", "1e300", "s",
        "a step ending after this time asks the importer to stop the simulation"),
)

#: FMI 3 arrays the C model also serves: y_vec = A u_vec, A fixed 2x2 (row-major start
#: 1 2 3 4), both vectors sized by the structural parameter n (= 2).
ARRAY_VARIABLES: tuple[Var, ...] = (
    Var("n", 17, "Integer", "structuralParameter", "fixed", "2", None, "vector length",
        fmi3_only=True, fmi3_type="UInt64"),
    Var("u_vec", 14, "Real", "input", "continuous", "0 0", None, "input vector",
        fmi3_only=True, shape=("n",)),
    Var("y_vec", 15, "Real", "output", "continuous", None, None, "A u_vec",
        fmi3_only=True, shape=("n",)),
    Var("A", 16, "Real", "parameter", "fixed", "1 2 3 4", None, "gain matrix",
        fmi3_only=True, shape=(2, 2)),
)
#: Counter variables the C model also serves, declared only by the counter tests:
#: count = steps + offset, odd = steps is odd, count8 = count mod 256 (FMI 3 UInt8).
COUNTER_VARIABLES: tuple[Var, ...] = (
    Var("offset", 18, "Integer", "input", "discrete", "0", None, "added to count"),
    Var("count", 19, "Integer", "output", "discrete", None, None, "steps + offset"),
    Var("odd", 20, "Boolean", "output", "discrete", None, None, "steps is odd"),
    Var("count8", 21, "Integer", "output", "discrete", None, None, "count mod 256",
        fmi3_only=True, fmi3_type="UInt8"),
)
COUNTER_OUTPUT_DEPENDENCIES: dict[str, tuple[str, ...] | None] = {
    "count": (), "odd": (), "count8": (),
}
ARRAY_OUTPUT_DEPENDENCIES: dict[str, tuple[str, ...] | None] = {"y_vec": ("u_vec",)}

# ModelStructure outputs: name -> names of the inputs it depends on; None = attribute left
# out (FMI: "depends on all"), () = declared independent of everything.
FIRST_ORDER_OUTPUT_DEPENDENCIES: dict[str, tuple[str, ...] | None] = {
    "y": (), "yu": ("u",), "z": None, "steps": (),
}


def c_compiler() -> str | None:
    """Path of a C compiler ($CC, cc or gcc), or None when there is none."""
    for name in (os.environ.get("CC"), "cc", "gcc"):
        if name and (found := shutil.which(name)):
            return found
    return None


def fmi_include_dir() -> Path:
    """The FMI 2.0 / 3.0 headers that ship with fmpy."""
    return Path(fmpy.__file__).resolve().parent / "c-code"


def _attrs(**items: object) -> str:
    return " ".join(f"{k}={quoteattr(str(v))}" for k, v in items.items() if v is not None)


def _alias(alias: str | tuple[str, str]) -> tuple[str, str | None]:
    """An alias's name and display unit (None: none given)."""
    return (alias, None) if isinstance(alias, str) else alias


def _units(variables: list[Var]) -> str:
    units = sorted({v.unit for v in variables if v.unit})
    if not units:
        return ""
    shown: dict[str, set[str]] = {}
    for v in variables:
        for alias in v.aliases:
            display = _alias(alias)[1]
            if display and v.unit:
                shown.setdefault(v.unit, set()).add(display)
    body = ""
    for u in units:
        displays = "".join(f"      <DisplayUnit {_attrs(name=d, factor=1000)}/>\n"
                           for d in sorted(shown.get(u, ())))
        body += (f"    <Unit name={quoteattr(u)}>\n{displays}    </Unit>\n" if displays
                 else f"    <Unit name={quoteattr(u)}/>\n")
    return f"  <UnitDefinitions>\n{body}  </UnitDefinitions>\n"


def model_description_fmi2(
    model_identifier: str,
    can_get_and_set_state: bool = True,
    co_simulation: bool = True,
    model_exchange: bool = False,
    variables: tuple[Var, ...] = FIRST_ORDER_VARIABLES,
    dependencies: dict[str, tuple[str, ...] | None] = FIRST_ORDER_OUTPUT_DEPENDENCIES,
) -> str:
    """The FMI 2.0 ``modelDescription.xml`` of the first-order lag."""
    vars2 = [v for v in variables
             if not v.fmi3_only and v.dimension is None and not v.shape]
    vars2 += [Var(_alias(a)[0], v.vr, v.type, "local", v.variability, None, v.unit,
                  f"alias of {v.name}")
              for v in list(vars2) for a in v.aliases]   # FMI 2 aliases share a reference
    index = {v.name: i + 1 for i, v in enumerate(vars2)}
    interfaces = ""
    if model_exchange:
        interfaces += f"  <ModelExchange {_attrs(modelIdentifier=model_identifier)}/>\n"
    if co_simulation:
        interfaces += "  <CoSimulation " + _attrs(
            modelIdentifier=model_identifier,
            canHandleVariableCommunicationStepSize="true",
            canGetAndSetFMUstate="true" if can_get_and_set_state else "false",
            canSerializeFMUstate="true" if can_get_and_set_state else "false",
        ) + "/>\n"
    scalars = []
    for v in vars2:
        element = f"<{v.type} {_attrs(start=v.start, unit=v.unit or None)}/>"
        scalars.append(
            f"    <ScalarVariable {_attrs(name=v.name, valueReference=v.vr, causality=v.causality, variability=v.variability, description=v.description or None)}>\n"  # noqa: E501
            f"      {element}\n    </ScalarVariable>\n"
        )
    dependencies = {n: d for n, d in dependencies.items() if n in index}   # FMI 3-only left out
    outputs = []
    for name, deps in dependencies.items():
        dep = None if deps is None else " ".join(str(index[d]) for d in deps)
        outputs.append(f"      <Unknown {_attrs(index=index[name], dependencies=dep)}/>\n")
    initial = "".join(
        f"      <Unknown {_attrs(index=index[name])}/>\n" for name in dependencies
    )
    return (
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        "<fmiModelDescription "
        + _attrs(fmiVersion="2.0", modelName=model_identifier, guid="{" + str(uuid.uuid4()) + "}",
                 description="first-order lag dy/dt = k (u - y), a test FMU",
                 generationTool="tests/cosim/fmu_build.py", variableNamingConvention="structured")
        + ">\n" + interfaces + _units(vars2)
        + "  <ModelVariables>\n" + "".join(scalars) + "  </ModelVariables>\n"
        + "  <ModelStructure>\n    <Outputs>\n" + "".join(outputs) + "    </Outputs>\n"
        + "    <InitialUnknowns>\n" + initial + "    </InitialUnknowns>\n"
        + "  </ModelStructure>\n</fmiModelDescription>\n"
    )


_FMI3_TYPES = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean", "String": "String"}


def model_description_fmi3(
    model_identifier: str,
    can_get_and_set_state: bool = True,
    variables: tuple[Var, ...] = FIRST_ORDER_VARIABLES,
    dependencies: dict[str, tuple[str, ...] | None] = FIRST_ORDER_OUTPUT_DEPENDENCIES,
) -> str:
    """The FMI 3.0 ``modelDescription.xml`` of the first-order lag."""
    vr = {v.name: v.vr for v in variables}
    items = []
    for v in variables:
        tag = v.fmi3_type or _FMI3_TYPES[v.type]
        common = dict(name=v.name, valueReference=v.vr, causality=v.causality,
                      variability=v.variability, description=v.description or None)
        shape = v.shape or ((v.dimension,) if v.dimension is not None else ())
        children = "".join(
            f"      <Dimension {_attrs(valueReference=vr[d])}/>\n" if isinstance(d, str)
            else f"      <Dimension {_attrs(start=d)}/>\n" for d in shape)
        children += "".join(
            f"      <Alias {_attrs(name=_alias(a)[0], displayUnit=_alias(a)[1])}/>\n"
            for a in v.aliases)
        if v.type == "String":
            items.append(f"    <String {_attrs(**common)}>\n"
                         f"      <Start {_attrs(value=v.start)}/>\n{children}    </String>\n")
        elif children:
            items.append(f"    <{tag} {_attrs(**common, start=v.start, unit=v.unit or None)}>\n"
                         f"{children}    </{tag}>\n")
        else:
            items.append(f"    <{tag} {_attrs(**common, start=v.start, unit=v.unit or None)}/>\n")
    outputs = []
    for name, deps in dependencies.items():
        dep = None if deps is None else " ".join(str(vr[d]) for d in deps)
        outputs.append(f"    <Output {_attrs(valueReference=vr[name], dependencies=dep)}/>\n")
    initial = "".join(f"    <InitialUnknown {_attrs(valueReference=vr[n])}/>\n"
                      for n in dependencies)
    co_simulation = "  <CoSimulation " + _attrs(
        modelIdentifier=model_identifier,
        canHandleVariableCommunicationStepSize="true",
        canGetAndSetFMUState="true" if can_get_and_set_state else "false",
        canSerializeFMUState="true" if can_get_and_set_state else "false",
    ) + "/>\n"
    return (
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        "<fmiModelDescription "
        + _attrs(fmiVersion="3.0", modelName=model_identifier,
                 instantiationToken="{" + str(uuid.uuid4()) + "}",
                 description="first-order lag dy/dt = k (u - y), a test FMU",
                 generationTool="tests/cosim/fmu_build.py", variableNamingConvention="structured")
        + ">\n" + co_simulation + _units(list(variables))
        + "  <ModelVariables>\n" + "".join(items) + "  </ModelVariables>\n"
        + "  <ModelStructure>\n" + "".join(outputs) + initial
        + "  </ModelStructure>\n</fmiModelDescription>\n"
    )


def write_fmu(path: Path, files: dict[str, bytes | str]) -> Path:
    """Zip ``files`` (archive name -> content) into the FMU ``path``; return ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
        for name, content in files.items():
            zf.writestr(name, content)
    return path


def compile_first_order(fmi_version: int, model_identifier: str, directory: Path) -> bytes:
    """Compile the FMI ``fmi_version`` wrapper into a shared library; return its bytes."""
    cc = c_compiler()
    if cc is None:
        raise RuntimeError("no C compiler found (set $CC, or install cc/gcc)")
    source = SOURCES / f"first_order_fmi{fmi_version}.c"
    library = Path(directory) / f"{model_identifier}{fmpy.sharedLibraryExtension}"
    library.parent.mkdir(parents=True, exist_ok=True)
    command = [cc, "-std=c11", "-shared", "-fPIC", "-O2", "-Wall", f"-I{fmi_include_dir()}",
               f"-I{SOURCES}", str(source), "-o", str(library), "-lm"]
    done = subprocess.run(command, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise RuntimeError(f"compiling {source.name} failed:\n{done.stderr}")
    return library.read_bytes()


def build_first_order(
    directory: Path,
    fmi_version: int = 2,
    model_identifier: str | None = None,
    can_get_and_set_state: bool = True,
    library: bytes | None = None,
    variables: tuple[Var, ...] = FIRST_ORDER_VARIABLES,
    dependencies: dict[str, tuple[str, ...] | None] = FIRST_ORDER_OUTPUT_DEPENDENCIES,
) -> Path:
    """Build the first-order-lag C FMU into ``directory``; return the ``.fmu`` path.

    Parameters
    ----------
    directory : Path
        Where the FMU (and the compiler's output) go.
    fmi_version : {2, 3}
        FMI 2.0 or FMI 3.0 co-simulation.
    model_identifier : str, optional
        Names the FMU file and its library; default ``FirstOrder<fmi_version>``.
    can_get_and_set_state : bool
        What the model description says about ``get/setFMUstate``.
    library : bytes, optional
        A library compiled earlier by :func:`compile_first_order` (saves a compile).
    variables : tuple of Var
        The model description's variables (extra aliases or arrays for some tests); the
        C model knows those of :data:`FIRST_ORDER_VARIABLES` and, in FMI 3, the arrays
        of :data:`ARRAY_VARIABLES`.
    dependencies : dict
        ModelStructure outputs: name -> the inputs it depends on (None: all).
    """
    if fmi_version not in (2, 3):
        raise ValueError(f"fmi_version must be 2 or 3, got {fmi_version!r}")
    directory = Path(directory)
    model_identifier = model_identifier or f"FirstOrder{fmi_version}"
    if library is None:
        library = compile_first_order(fmi_version, model_identifier, directory / "build")
    if fmi_version == 2:
        xml = model_description_fmi2(model_identifier, can_get_and_set_state,
                                     variables=variables, dependencies=dependencies)
        binary = f"binaries/{fmpy.platform}/{model_identifier}{fmpy.sharedLibraryExtension}"
    else:
        xml = model_description_fmi3(model_identifier, can_get_and_set_state,
                                     variables=variables, dependencies=dependencies)
        binary = (f"binaries/{fmpy.platform_tuple}/"
                  f"{model_identifier}{fmpy.sharedLibraryExtension}")
    return write_fmu(directory / f"{model_identifier}.fmu",
                     {"modelDescription.xml": xml, binary: library})


def build_python_first_order(directory: Path) -> Path:
    """Build the pythonfmu (FMI 2.0) version of the lag into ``directory``; return its path."""
    from pythonfmu.builder import FmuBuilder

    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    return Path(FmuBuilder.build_FMU(SOURCES / "first_order_slave.py", dest=directory,
                                     canGetAndSetFMUstate=True))


def model_exchange_only_fmu(path: Path) -> Path:
    """An FMI 2.0 FMU that offers model exchange only (no co-simulation interface)."""
    xml = model_description_fmi2("MeOnly", co_simulation=False, model_exchange=True)
    return write_fmu(path, {"modelDescription.xml": xml})


def fmi1_fmu(path: Path) -> Path:
    """A valid FMI 1.0 co-simulation model description, packed as an FMU."""
    xml = (
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        '<fmiModelDescription fmiVersion="1.0" modelName="Old" modelIdentifier="Old" '
        'guid="{8c4e810f-3df3-4a00-8276-176fa3c9f000}" numberOfContinuousStates="0" '
        'numberOfEventIndicators="0">\n'
        "  <ModelVariables/>\n"
        "  <Implementation><CoSimulation_StandAlone>"
        "<Capabilities canHandleVariableCommunicationStepSize=\"true\"/>"
        "</CoSimulation_StandAlone></Implementation>\n"
        "</fmiModelDescription>\n"
    )
    return write_fmu(path, {"modelDescription.xml": xml})


#: The fault parameters of the faulty first-order lag (``fmu_sources/faulty_first_order.c``).
FAULT_VARIABLES: tuple[Var, ...] = (
    Var("fault", 30, "Integer", "parameter", "fixed", "0", None,
        "fault injected: 0 none, 1 discard, 2 error, 3 fatal, 4 nan, 5 inf, 6 stop, "
        "7 warning, 8 getreal"),
    Var("fault_step", 31, "Integer", "parameter", "fixed", "0", None,
        "index of the step (0-based) at which the fault happens"),
)
#: ``fault`` codes of the faulty first-order lag, by name.
FAULTS: dict[str, int] = {"none": 0, "discard": 1, "error": 2, "fatal": 3, "nan": 4, "inf": 5,
                          "stop": 6, "warning": 7, "getreal": 8}


def build_faulty_first_order(directory: Path, fmi_version: int = 2,
                             model_identifier: str | None = None) -> Path:
    """Build the faulty first-order lag (FMI 2.0 or 3.0) into ``directory``; its path.

    The C FMU of :func:`build_first_order` with two more Integer parameters, ``fault``
    (a code of :data:`FAULTS`) and ``fault_step`` (the 0-based index of the step that goes
    wrong); see ``fmu_sources/faulty_first_order.c``. Default identifier
    ``Faulty<fmi_version>``.
    """
    if fmi_version not in (2, 3):
        raise ValueError(f"fmi_version must be 2 or 3, got {fmi_version!r}")
    cc = c_compiler()
    if cc is None:
        raise RuntimeError("no C compiler found (set $CC, or install cc/gcc)")
    directory = Path(directory)
    model_identifier = model_identifier or f"Faulty{fmi_version}"
    source = SOURCES / "faulty_first_order.c"
    build = directory / "build"
    build.mkdir(parents=True, exist_ok=True)
    library = build / f"{model_identifier}{fmpy.sharedLibraryExtension}"
    command = [cc, "-std=c11", "-shared", "-fPIC", "-O2", "-Wall",
               f"-DFAULTY_FMI={fmi_version}", f"-I{fmi_include_dir()}", f"-I{SOURCES}",
               str(source), "-o", str(library), "-lm"]
    done = subprocess.run(command, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise RuntimeError(f"compiling {source.name} failed:\n{done.stderr}")
    return build_first_order(directory, fmi_version, model_identifier,
                             library=library.read_bytes(),
                             variables=FIRST_ORDER_VARIABLES + FAULT_VARIABLES)
