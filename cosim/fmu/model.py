"""Reading an FMU's ``modelDescription.xml`` into our :class:`~cosim.ModelDescription`.

The FMI version is read from the zip first (to refuse anything but 2.0 and 3.x with a
clear message), then fmpy reads and optionally validates the whole file, and
:func:`describe` turns its variables into ours: one per (type, value reference), FMI
alias names set apart, arrays and the types we cannot carry skipped, and direct
feedthrough taken from ``ModelStructure``.
"""

from __future__ import annotations

import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from xml.etree import ElementTree

from ..variables import Causality, ModelDescription, Variability, Variable
from .errors import FmuError

#: FMI type names -> our type.
COSIM_TYPE = {
    "Real": "Real", "Float64": "Real", "Float32": "Real",
    "Integer": "Integer", "Enumeration": "Integer",
    "Int8": "Integer", "UInt8": "Integer", "Int16": "Integer", "UInt16": "Integer",
    "Int32": "Integer", "UInt32": "Integer", "Int64": "Integer", "UInt64": "Integer",
    "Boolean": "Boolean", "String": "String",
}


@dataclass
class FmuVariables:
    """What :func:`describe` makes of an fmpy model description.

    Attributes
    ----------
    model_description : ModelDescription
        Our variables, with the feedthrough of each output.
    fmi_types : dict of (str, int) to str
        The FMI type name of each variable by (our type, value reference).
    aliases : dict of str to str
        FMI alias names and the variable each stands for.
    skipped : list of str
        Variables we cannot carry (arrays, Binary, Clock).
    """

    model_description: ModelDescription
    fmi_types: dict[tuple[str, int], str]
    aliases: dict[str, str]
    skipped: list[str]


def read_fmi_version(path: Path, label: str) -> str:
    """The ``fmiVersion`` of the FMU file ``path``; FmuError unless it is 2.0 or 3.x."""
    if not path.exists():
        raise FmuError(f"{label}: no such file {str(path)!r}; expected an .fmu file")
    if path.is_dir():
        raise FmuError(f"{label}: {str(path)!r} is a folder; expected an .fmu file")
    try:
        with zipfile.ZipFile(path) as zf:
            xml = zf.read("modelDescription.xml")
    except zipfile.BadZipFile:
        raise FmuError(f"{label} is not a zip archive; an FMU is a zip file "
                       "holding modelDescription.xml") from None
    except KeyError:
        raise FmuError(f"{label} holds no modelDescription.xml; "
                       "expected an FMI 2.0 or 3.0 FMU") from None
    except OSError as exc:
        raise FmuError(f"{label} cannot be read ({exc.strerror or exc})") from None
    try:
        version = ElementTree.fromstring(xml).get("fmiVersion")
    except ElementTree.ParseError as exc:
        raise FmuError(f"{label}: modelDescription.xml is not XML ({exc})") from None
    if version is None or not (version == "2.0" or version.startswith("3.")):
        raise FmuError(f"{label} is an FMI {version} FMU; FmuComponent supports "
                       "FMI 2.0 and FMI 3.0 co-simulation")
    return version


def read_model_description(path: Path, fmi_version: str, validate: bool, label: str) -> Any:
    """fmpy's model description of ``path``, checked against the FMI schema if ``validate``."""
    from fmpy import read_model_description as fmpy_read
    from fmpy.model_description import ValidationError

    try:
        return fmpy_read(str(path), validate=validate)
    except ValidationError as exc:
        problems = "; ".join(str(p) for p in list(exc.problems)[:3])
        raise FmuError(f"{label}: modelDescription.xml is not valid FMI {fmi_version}: "
                       f"{problems} (validate=False skips this check)") from None
    except Exception as exc:  # noqa: BLE001 - fmpy raises plain Exceptions
        raise FmuError(f"{label}: cannot read modelDescription.xml: {exc}") from None


def describe(md: Any) -> FmuVariables:
    """Our variables from fmpy's model description ``md``.

    Raises
    ------
    ConfigurationError
        When the variables do not make a valid :class:`ModelDescription`.
    """
    priority = {"input": 0, "output": 0, "parameter": 1}
    chosen: dict[tuple[str, int], Any] = {}
    skipped_list: list[str] = []
    skipped: set[str] = set()
    for v in sorted(md.modelVariables, key=lambda v: priority.get(v.causality, 2)):
        if v.type not in COSIM_TYPE or v.dimensions or getattr(v, "shape", None):
            skipped_list.append(v.name)
            skipped.add(v.name)
            continue
        key = (COSIM_TYPE[v.type], int(v.valueReference))
        chosen.setdefault(key, v)
    keep = {id(v) for v in chosen.values()}
    variables: list[Variable] = []
    aliases: dict[str, str] = {}
    fmi_types: dict[tuple[str, int], str] = {}
    for v in md.modelVariables:
        if v.name in skipped:
            continue
        key = (COSIM_TYPE[v.type], int(v.valueReference))
        canonical = chosen[key]
        if id(v) not in keep:
            aliases[v.name] = canonical.name
            continue
        for alias in getattr(v, "aliases", None) or ():
            aliases[alias.name] = v.name
        unit = v.unit or (v.declaredType.unit if v.declaredType is not None else None)
        causality = {"structuralParameter": "calculatedParameter"}.get(
            v.causality or "local", v.causality or "local")
        variability = v.variability or ("continuous" if key[0] == "Real" else "discrete")
        variables.append(Variable(v.name, key[1], Causality(causality),
                                  Variability(variability), key[0],
                                  parse_start(v.type, v.start), unit or "",
                                  v.description or ""))
        fmi_types[key] = v.type
    feedthrough = _feedthrough(md, variables, aliases)
    model = ModelDescription(md.modelName, variables, feedthrough, md.description or "")
    return FmuVariables(model, fmi_types, aliases, skipped_list)


def _feedthrough(md: Any, variables: list[Variable],
                 aliases: dict[str, str]) -> dict[str, list[str] | None]:
    """The inputs each output depends on (None: all, FMI's default), from ModelStructure."""
    inputs = {v.name for v in variables if v.causality is Causality.INPUT}
    outputs = {v.name for v in variables if v.causality is Causality.OUTPUT}
    feedthrough: dict[str, list[str] | None] = {name: None for name in outputs}
    for unknown in md.outputs:
        name = aliases.get(unknown.variable.name, unknown.variable.name)
        if name not in outputs:
            continue
        if unknown.dependencies is None:
            continue                   # not declared: depends on all inputs (FMI)
        deps = [aliases.get(d.name, d.name) for d in unknown.dependencies]
        feedthrough[name] = [d for d in dict.fromkeys(deps) if d in inputs]
    feedthrough = {k: v for k, v in feedthrough.items() if v is None or v}
    if not inputs:
        feedthrough = {}
    return feedthrough


def parse_start(fmi_type: str, text: str | None) -> Any:
    """The ``start`` attribute as a Python value of the variable's type (None if absent)."""
    if text is None:
        return None
    cosim_type = COSIM_TYPE[fmi_type]
    try:
        if cosim_type == "Real":
            return float(text)
        if cosim_type == "Integer":
            return int(text)
        if cosim_type == "Boolean":
            return text.strip().lower() in ("true", "1")
    except ValueError:
        return None
    return text
