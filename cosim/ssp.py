"""SSP 1.0 system structures: a system of FMUs, as a scenario for our Master.

An ``.ssp`` file is a zip holding ``SystemStructure.ssd`` (the components, their
connectors, the connections between them, parameter values) and the FMUs it names.
:func:`ssp_to_data` reads one (checked against the standard's schema by fmpy's SSP
reader) into the plain data of a scenario file, so :func:`cosim.scenario.read_scenario`
and ``laelaps run system.ssp`` run it like any scenario: every component an
:class:`cosim.FmuComponent`, the connections as the SSD lists them. The master's step
and algorithm, which SSP 1.0 does not describe, come from this project's annotation
(:data:`ANNOTATION`) on the default experiment when present, else 1 ms Gauss-Seidel.

:func:`write_ssp` writes the inverse: an SSD for given components, connectors,
connections and parameter values, zipped with the FMUs. Connector units are declared in
the SSD's unit table (SI base-unit exponents, :func:`si_exponents`).

Supported: components that are FMUs inside the package, Real connectors, connections
without transformations, inline Real parameter values. Anything else (nested systems,
signal dictionaries, linear transformations, parameter files) is a one-line error.
"""

from __future__ import annotations

import atexit
import math
import re
import shutil
import tempfile
import zipfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any
from xml.etree import ElementTree as ET

from .errors import ConfigurationError

NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
      "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues"}
#: The annotation type that carries the master's step (s) and algorithm.
ANNOTATION = "org.laelaps-cosim.master"
DEFAULT_STEP = 1e-3
#: SI base-unit exponents of the unit symbols an FMI unit string may combine with "."
#: (product), "/" (quotient) and parentheses (SSP's ssc:BaseUnit attributes).
SYMBOLS: dict[str, dict[str, int]] = {
    "m": {"m": 1}, "kg": {"kg": 1}, "s": {"s": 1}, "rad": {"rad": 1}, "A": {"A": 1},
    "K": {"K": 1}, "mol": {"mol": 1}, "cd": {"cd": 1}, "N": {"kg": 1, "m": 1, "s": -2},
    "deg": {"rad": 1}, "1": {},
}
#: The factor to SI of the symbols that are not SI units themselves (1 for the others).
FACTORS: dict[str, float] = {"deg": math.pi / 180.0}

Definition = tuple[dict[str, int], float]
"""SI base-unit exponents and the factor to them."""


def si_exponents(unit: str) -> dict[str, int]:
    """The SI base-unit exponents of an FMI unit string (``"N.m/(rad.s)"``).

    Raises
    ------
    SspError
        A symbol not in :data:`SYMBOLS`, or a malformed string.
    """
    return si_definition(unit)[0]


def si_definition(unit: str) -> Definition:
    """The SI base-unit exponents of an FMI unit string and its factor to them
    (``"deg"``: ``({"rad": 1}, pi / 180)``; SSP's ``ssc:BaseUnit`` attributes).

    Raises
    ------
    SspError
        A symbol not in :data:`SYMBOLS`, or a malformed string.
    """
    tokens = [t for t in re.split(r"([./()])", unit.replace(" ", "")) if t]
    pos = 0

    def add(a: Definition, b: Definition, sign: int) -> Definition:
        out = dict(a[0])
        for k, e in b[0].items():
            out[k] = out.get(k, 0) + sign * e
        return {k: e for k, e in out.items() if e}, a[1] * b[1] ** sign

    def factor() -> Definition:
        nonlocal pos
        if pos >= len(tokens):
            raise SspError(f"unit {unit!r}: ends too early")
        tok = tokens[pos]
        pos += 1
        if tok == "(":
            inner = expr()
            if pos >= len(tokens) or tokens[pos] != ")":
                raise SspError(f"unit {unit!r}: a '(' is not closed")
            pos += 1
            return inner
        if tok not in SYMBOLS:
            raise SspError(f"unit {unit!r}: the symbol {tok!r} has no SI definition here; "
                           f"expected products and quotients of {', '.join(SYMBOLS)}")
        return dict(SYMBOLS[tok]), FACTORS.get(tok, 1.0)

    def term() -> Definition:
        nonlocal pos
        out = factor()
        while pos < len(tokens) and tokens[pos] == ".":
            pos += 1
            out = add(out, factor(), 1)
        return out

    def expr() -> Definition:
        nonlocal pos
        out = term()
        while pos < len(tokens) and tokens[pos] == "/":
            pos += 1
            out = add(out, term(), -1)
        return out

    result = expr()
    if pos != len(tokens):
        raise SspError(f"unit {unit!r}: unexpected {tokens[pos]!r}")
    return result


class SspError(ConfigurationError):
    """An SSP file that cannot be read or written as a system of FMUs (one line)."""


def _fail(path: str | Path, reason: str) -> SspError:
    return SspError(f"{path}: {reason}")


def ssp_to_data(path: str | Path) -> dict[str, Any]:
    """The scenario data (as a scenario TOML file would give) of an SSP file.

    The package is extracted once per process into a temporary folder (removed at
    exit), so its FMUs are files the scenario names by absolute path.

    Raises
    ------
    SspError
        A file that is not a zip, has no valid ``SystemStructure.ssd``, names an FMU it
        does not hold, a connector a component does not list, a unit it does not
        define, or uses a feature listed in the module docstring as unsupported.
    """
    from fmpy.ssp.ssd import read_ssd

    path = Path(path)
    if not zipfile.is_zipfile(path):
        raise _fail(path, "not an SSP file (expected a zip with SystemStructure.ssd)")
    with zipfile.ZipFile(path) as zf:
        if "SystemStructure.ssd" not in zf.namelist():
            raise _fail(path, "no SystemStructure.ssd in the package")
        try:
            root = ET.fromstring(zf.read("SystemStructure.ssd"))
        except ET.ParseError as exc:
            raise _fail(path, f"SystemStructure.ssd is not valid SSP 1.0: {exc}") from None
    try:
        ssd = read_ssd(str(path), validate=True)
    except Exception as exc:  # noqa: BLE001 - lxml/fmpy raise many kinds; report one line
        text = " ".join(str(exc).split())
        raise _fail(path, f"SystemStructure.ssd is not valid SSP 1.0: {text}") from None
    folder = _extracted(path)
    units = {u.get("name") for u in root.findall("ssd:Units/ssc:Unit", NS)}
    system = ssd.system
    components: dict[str, Any] = {}
    connectors: dict[str, set[str]] = {}
    for element in system.elements:
        if type(element).__name__ != "Component":
            raise _fail(path, f"element {element.name!r} is a {type(element).__name__}; "
                              "only FMU components are supported")
        if element.type not in (None, "application/x-fmu-sharedlibrary"):
            raise _fail(path, f"component {element.name!r} is of type {element.type}; "
                              "expected an FMU")
        fmu = folder / element.source
        if not element.source or not fmu.is_file():
            raise _fail(path, f"component {element.name!r}: its FMU {element.source!r} is "
                              "not in the package")
        spec: dict[str, Any] = {"fmu": str(fmu)}
        parameters = _parameters(path, element)
        if parameters:
            spec["parameters"] = parameters
        components[element.name] = spec
        connectors[element.name] = {c.name for c in element.connectors}
    for unit in _connector_units(root):
        if unit not in units:
            raise _fail(path, f"connector unit {unit!r} is not defined in the SSD's Units")
    connections = []
    for c in system.connections:
        if getattr(c, "linearTransformation", None) is not None:
            raise _fail(path, f"connection {c.startElement}.{c.startConnector} -> "
                              f"{c.endElement}.{c.endConnector}: transformations are not "
                              "supported")
        for element, connector in ((c.startElement, c.startConnector),
                                   (c.endElement, c.endConnector)):
            if element not in connectors:
                raise _fail(path, f"a connection names the element {element!r}, which the "
                                  "system does not hold")
            if connector not in connectors[element]:
                raise _fail(path, f"a connection names {element}.{connector}, a connector "
                                  f"{element!r} does not list")
        connections.append([f"{c.startElement}.{c.startConnector}",
                            f"{c.endElement}.{c.endConnector}"])
    step, algorithm = _master_settings(root)
    experiment = root.find("ssd:DefaultExperiment", NS)
    start = float(experiment.get("startTime", 0.0)) if experiment is not None else 0.0
    stop = experiment.get("stopTime") if experiment is not None else None
    simulation: dict[str, Any] = {"step_size": step, "start_time": start,
                                  "algorithm": algorithm,
                                  # SSP may leave the end open: one second of the system
                                  "stop_time": float(stop) if stop is not None else start + 1.0}
    return {"description": f"SSP system {system.name or path.stem} ({path.name})",
            "simulation": simulation, "components": components, "connections": connections}


def _extracted(path: Path, _cache: dict[Path, Path] = {}) -> Path:  # noqa: B006
    key = path.resolve()
    if key not in _cache:
        folder = Path(tempfile.mkdtemp(prefix="ssp-"))
        atexit.register(shutil.rmtree, folder, True)
        with zipfile.ZipFile(path) as zf:
            for member in zf.namelist():
                target = (folder / member).resolve()
                if folder.resolve() not in target.parents and target != folder.resolve():
                    raise _fail(path, f"member {member!r} leaves the package's folder")
            zf.extractall(folder)
        _cache[key] = folder
    return _cache[key]


def _parameters(path: Path, element: Any) -> dict[str, float]:
    values: dict[str, float] = {}
    for binding in element.parameterBindings:
        if binding.source is not None or binding.parameterMapping:
            raise _fail(path, f"component {element.name!r}: parameter files and mappings "
                              "are not supported; give the values inline")
        for parameter_set in binding.parameterValues:
            for p in parameter_set.parameters:
                if getattr(p, "type", None) != "Real":
                    raise _fail(path, f"parameter {element.name}.{p.name}: only Real "
                                      "values are supported")
                values[p.name] = float(p.value)
    return values


def _connector_units(root: ET.Element) -> set[str]:
    units = set()
    for real in root.iter(f"{{{NS['ssc']}}}Real"):
        if real.get("unit"):
            units.add(real.get("unit"))
    return units


def _master_settings(root: ET.Element) -> tuple[float, str]:
    for annotation in root.findall("ssd:DefaultExperiment/ssd:Annotations/ssc:Annotation", NS):
        if annotation.get("type") == ANNOTATION:
            master = annotation.find("master")
            if master is not None:
                return (float(master.get("step_size", DEFAULT_STEP)),
                        master.get("algorithm", "gauss-seidel"))
    return DEFAULT_STEP, "gauss-seidel"


def write_ssp(out: str | Path, name: str, components: Mapping[str, Path],
              connectors: Mapping[str, Sequence[tuple[str, str, str]]],
              connections: Sequence[tuple[str, str]],
              parameters: Mapping[str, Mapping[str, float]] | None = None,
              start_time: float = 0.0, stop_time: float | None = None,
              step_size: float = DEFAULT_STEP, algorithm: str = "gauss-seidel") -> Path:
    """Write an SSP 1.0 package of FMUs.

    Parameters
    ----------
    out : path
        The ``.ssp`` file to write (atomically).
    name : str
        The system's name.
    components : mapping of str to Path
        Component name -> its FMU file (copied into ``resources/<name>.fmu``).
    connectors : mapping of str to sequence of (name, kind, unit)
        Per component, its connectors: kind ``input``, ``output`` or ``parameter``; the
        unit an FMI unit string over :data:`SYMBOLS` (or "").
    connections : sequence of (str, str)
        ``("component.connector", "component.connector")``, output to input.
    parameters : mapping, optional
        Per component, Real parameter values bound inline.
    start_time, stop_time, step_size : float
        The default experiment (s) and the master's step (s, in the annotation).
    algorithm : str
        The master's coupling (annotation; "gauss-seidel" or "jacobi").
    """
    from .files import write_atomic_with

    ET.register_namespace("ssd", NS["ssd"])
    ET.register_namespace("ssc", NS["ssc"])
    ET.register_namespace("ssv", NS["ssv"])
    d, c, v = (f"{{{NS[k]}}}" for k in ("ssd", "ssc", "ssv"))
    root = ET.Element(d + "SystemStructureDescription", version="1.0", name=name)
    system = ET.SubElement(root, d + "System", name=name)
    elements = ET.SubElement(system, d + "Elements")
    used_units: set[str] = set()
    for comp in components:
        element = ET.SubElement(elements, d + "Component", name=comp,
                                source=f"resources/{comp}.fmu")
        box = ET.SubElement(element, d + "Connectors")
        for cname, kind, unit in connectors.get(comp, ()):
            connector = ET.SubElement(box, d + "Connector", name=cname, kind=kind)
            real = ET.SubElement(connector, c + "Real")
            if unit:
                try:
                    si_exponents(unit)
                except SspError as exc:
                    raise SspError(f"{out}: {comp}.{cname}: {exc}") from None
                real.set("unit", unit)
                used_units.add(unit)
        values = (parameters or {}).get(comp)
        if values:
            bindings = ET.SubElement(element, d + "ParameterBindings")
            binding = ET.SubElement(bindings, d + "ParameterBinding")
            holder = ET.SubElement(binding, d + "ParameterValues")
            pset = ET.SubElement(holder, v + "ParameterSet", version="1.0", name=comp)
            plist = ET.SubElement(pset, v + "Parameters")
            for pname, value in values.items():
                p = ET.SubElement(plist, v + "Parameter", name=pname)
                ET.SubElement(p, v + "Real", value=repr(float(value)))
    links = ET.SubElement(system, d + "Connections")
    for src, dst in connections:
        (se, _, sc), (de, _, dc) = src.partition("."), dst.partition(".")
        ET.SubElement(links, d + "Connection", startElement=se, startConnector=sc,
                      endElement=de, endConnector=dc)
    if used_units:
        units = ET.SubElement(root, d + "Units")
        for unit in sorted(used_units):
            u = ET.SubElement(units, c + "Unit", name=unit)
            exponents, to_si = si_definition(unit)
            base = {k: str(e) for k, e in exponents.items()}
            if to_si != 1.0:
                base["factor"] = repr(to_si)
            ET.SubElement(u, c + "BaseUnit", base)
    experiment = ET.SubElement(root, d + "DefaultExperiment", startTime=repr(start_time))
    if stop_time is not None:
        experiment.set("stopTime", repr(float(stop_time)))
    notes = ET.SubElement(experiment, d + "Annotations")
    note = ET.SubElement(notes, c + "Annotation", type=ANNOTATION)
    ET.SubElement(note, "master", step_size=repr(float(step_size)), algorithm=algorithm)
    xml = ET.tostring(root, xml_declaration=True, encoding="UTF-8")

    def write(fh) -> None:
        with zipfile.ZipFile(fh, "w", zipfile.ZIP_DEFLATED) as zf:
            zf.writestr("SystemStructure.ssd", xml)
            for comp, fmu in components.items():
                zf.write(fmu, f"resources/{comp}.fmu")

    return write_atomic_with(out, write)
