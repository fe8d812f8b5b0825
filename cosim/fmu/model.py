"""Reading an FMU's ``modelDescription.xml`` into our :class:`~cosim.ModelDescription`.

The FMI version is read from the zip first (to refuse anything but 2.0 and 3.x with a
clear message), then fmpy reads and optionally validates the whole file, and
:func:`describe` turns its variables into ours: one per (type, value reference), FMI
alias names set apart, arrays and the types we cannot carry skipped, and direct
feedthrough taken from ``ModelStructure``.
"""

from __future__ import annotations

import zipfile
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from xml.etree import ElementTree

import numpy as np

from ..errors import ConfigurationError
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


@dataclass(frozen=True)
class Alias:
    """Another name of a variable: an FMI 3 ``<Alias>``, or an FMI 2 variable sharing
    another's value reference.

    Parameters
    ----------
    name : str
        The alias name; ``get``/``set``/connections/recorders accept it.
    variable : str
        Name of the variable it stands for (same value reference, same value, same unit).
    display_unit : str
        The alias's ``displayUnit`` (FMI 3), ``""`` when it gives none; values are always
        exchanged in the variable's ``unit``.
    description : str
        The alias's own description, ``""`` when it gives none.
    """

    name: str
    variable: str
    display_unit: str = ""
    description: str = ""


@dataclass
class FmuModelDescription(ModelDescription):
    """A :class:`cosim.ModelDescription` whose :meth:`variable` and :meth:`has` also
    accept FMI alias names.

    Parameters
    ----------
    aliases : dict of str to Alias
        Alias name -> :class:`Alias`; :meth:`names` lists no alias.
    """

    aliases: dict[str, Alias] = field(default_factory=dict)

    def __post_init__(self) -> None:
        super().__post_init__()
        for name, alias in self.aliases.items():
            if name in self._by_name:
                raise ConfigurationError(f"{self.model_name}: alias {name!r} is also the "
                                         "name of a variable")
            if alias.variable not in self._by_name:
                raise ConfigurationError(f"{self.model_name}: alias {name!r} stands for "
                                         f"{alias.variable!r}, which is not a variable")

    def variable(self, name: str) -> Variable:
        """The variable called ``name``, or the one the alias ``name`` stands for."""
        alias = self.aliases.get(name)
        return super().variable(alias.variable if alias is not None else name)

    def has(self, name: str) -> bool:
        """True when ``name`` is a variable or an alias of one."""
        return name in self.aliases or super().has(name)


#: FMI 3 array types whose elements become variables of their own.
ARRAY_TYPES = ("Float64", "Float32")


@dataclass(frozen=True)
class ArrayVariable:
    """An FMI 3 array variable (``<Dimension>`` children) seen as its elements.

    Its elements are Real variables named ``name[i]`` (1-D) or ``name[i,j,...]``, indices
    1-based as the FMI documentation writes them, in row-major order (the order of the
    FMU's own buffer). Each element gets a value reference of its own, chosen above the
    FMU's largest; only FmuComponent knows it, it is not an FMI value reference.

    Parameters
    ----------
    name : str
        The FMU's name of the array.
    value_reference : int
        Its FMI value reference.
    fmi_type : str
        ``"Float64"`` or ``"Float32"``.
    shape : tuple of int
        Its size, fixed at instantiation: a dimension's ``start``, or the start value of
        the structural parameter (fixed or tunable) a dimension names. Configuration and
        reconfiguration mode are not offered, so a structural parameter is never set
        and the size cannot change.
    elements : tuple of str
        The element names, row-major.
    refs : tuple of int
        The elements' value references, as used by ``get_real``/``set_real``.
    start : tuple of float or None
        The start values, row-major (None: none given).
    """

    name: str
    value_reference: int
    fmi_type: str
    shape: tuple[int, ...]
    elements: tuple[str, ...]
    refs: tuple[int, ...]
    start: tuple[float, ...] | None = None

    @property
    def size(self) -> int:
        """Number of elements."""
        return len(self.elements)


def element_names(name: str, shape: tuple[int, ...]) -> tuple[str, ...]:
    """``("y[1]", "y[2]")``, ``("A[1,1]", "A[1,2]", ...)``: row-major and 1-based."""
    return tuple(f"{name}[{','.join(str(i + 1) for i in index)}]"
                 for index in np.ndindex(*shape))


def _array_shape(v: Any) -> tuple[int, ...]:
    """The size of the array ``v`` at instantiation: dimension starts and the start
    values of the structural parameters (fixed or tunable) or constants its dimensions
    name. ConfigurationError when a dimension names anything else."""
    for dim in v.dimensions:
        if dim.valueReference is None:
            continue
        sp = dim.variable
        if sp is None or not (sp.causality == "structuralParameter"
                              or sp.variability == "constant"):
            what = (f"{sp.name!r} ({sp.causality}, {sp.variability})" if sp is not None
                    else f"value reference {dim.valueReference}")
            raise ConfigurationError(
                f"array {v.name!r}: its size is given by {what}, which is neither a "
                "structural parameter nor a constant; FMI 3 sizes arrays by those only")
    return tuple(int(n) for n in v.shape)


def _array_start(text: str | None, size: int) -> tuple[float, ...] | None:
    if text is None:
        return None
    try:
        values = [float(x) for x in text.split()]
    except ValueError:
        return None
    if len(values) == 1:
        values *= size
    return tuple(values) if len(values) == size else None


@dataclass
class FmuVariables:
    """What :func:`describe` makes of an fmpy model description.

    Attributes
    ----------
    model_description : FmuModelDescription
        Our variables, with the feedthrough of each output and the aliases.
    fmi_types : dict of (str, int) to str
        The FMI type name of each variable by (our type, value reference).
    aliases : dict of str to str
        FMI alias names and the variable each stands for.
    skipped : list of str
        Variables we cannot carry (arrays other than Float64/Float32, Binary, Clock).
    arrays : dict of str to ArrayVariable
        The FMI 3 Float64/Float32 arrays, by name; their elements are variables.
    structural : dict of str to tuple of str
        The FMI 3 structural parameters by name, each with the arrays it sizes (any
        array, also those skipped); they keep their start values.
    """

    model_description: FmuModelDescription
    fmi_types: dict[tuple[str, int], str]
    aliases: dict[str, str]
    skipped: list[str]
    arrays: dict[str, ArrayVariable] = field(default_factory=dict)
    structural: dict[str, tuple[str, ...]] = field(default_factory=dict)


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
    except (zlib.error, EOFError, RuntimeError, NotImplementedError, ValueError) as exc:
        # a corrupt or encrypted member: zipfile raises these, not BadZipFile
        text = " ".join(str(exc).split())
        raise FmuError(f"{label}: its modelDescription.xml cannot be unpacked ({text}); "
                       "expected an intact FMU zip") from None
    try:
        version = ElementTree.fromstring(xml).get("fmiVersion")
    except ElementTree.ParseError as exc:
        raise FmuError(f"{label}: modelDescription.xml is not XML ({exc})") from None
    if version is None or not (version == "2.0" or version.startswith("3.")):
        if version is None or not version.strip():
            raise FmuError(f"{label}: its modelDescription.xml names no fmiVersion; "
                           "expected an FMI 2.0 or 3.0 FMU")
        shown = version if version.isprintable() and " " not in version else repr(version)
        raise FmuError(f"{label} is an FMI {shown} FMU; FmuComponent supports FMI 2.0 and "
                       "FMI 3.0 co-simulation")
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
    arrays: dict[str, ArrayVariable] = {}
    next_ref = 1 + max((int(v.valueReference) for v in md.modelVariables), default=-1)
    sizes: dict[str, list[str]] = {v.name: [] for v in md.modelVariables
                                   if v.causality == "structuralParameter"}
    for v in md.modelVariables:
        if not (v.dimensions or getattr(v, "shape", None)):
            continue
        for dim in v.dimensions:
            sp = getattr(dim, "variable", None)
            if sp is not None and sp.name in sizes and v.name not in sizes[sp.name]:
                sizes[sp.name].append(v.name)
        if v.type in ARRAY_TYPES and getattr(v, "alias", None) is None:
            shape = _array_shape(v)
            names = element_names(v.name, shape)
            refs = tuple(range(next_ref, next_ref + len(names)))
            next_ref += len(names)
            arrays[v.name] = ArrayVariable(v.name, int(v.valueReference), v.type, shape,
                                           names, refs, _array_start(v.start, len(names)))
        else:
            skipped_list.append(v.name)
        skipped.add(v.name)
    for v in sorted(md.modelVariables, key=lambda v: priority.get(v.causality, 2)):
        if v.name in skipped:
            continue
        if v.type not in COSIM_TYPE:
            skipped_list.append(v.name)
            skipped.add(v.name)
            continue
        key = (COSIM_TYPE[v.type], int(v.valueReference))
        chosen.setdefault(key, v)
    keep = {id(v) for v in chosen.values()}
    variables: list[Variable] = []
    aliases: dict[str, str] = {}
    records: dict[str, Alias] = {}
    fmi_types: dict[tuple[str, int], str] = {}
    for v in md.modelVariables:
        array = arrays.get(v.name)
        if array is not None:
            unit = v.unit or (v.declaredType.unit if v.declaredType is not None else None)
            causality, variability = _kinds(v, "Real")
            for i, (name, ref) in enumerate(zip(array.elements, array.refs, strict=True)):
                variables.append(Variable(
                    name, ref, Causality(causality), Variability(variability), "Real",
                    None if array.start is None else array.start[i], unit or "",
                    v.description or ""))
                fmi_types[("Real", ref)] = v.type
            continue
        if v.name in skipped:
            continue
        key = (COSIM_TYPE[v.type], int(v.valueReference))
        canonical = chosen[key]
        if id(v) not in keep:
            aliases[v.name] = canonical.name
            records.setdefault(v.name, Alias(v.name, canonical.name,
                                             getattr(v, "displayUnit", None) or "",
                                             v.description or ""))
            continue
        for alias in getattr(v, "aliases", None) or ():
            aliases[alias.name] = v.name
            records[alias.name] = Alias(alias.name, v.name, alias.displayUnit or "",
                                        alias.description or "")
        unit = v.unit or (v.declaredType.unit if v.declaredType is not None else None)
        causality, variability = _kinds(v, key[0])
        variables.append(Variable(v.name, key[1], Causality(causality),
                                  Variability(variability), key[0],
                                  parse_start(v.type, v.start), unit or "",
                                  v.description or ""))
        fmi_types[key] = v.type
    expand = {a.name: list(a.elements) for a in arrays.values()}
    feedthrough = _feedthrough(md, variables, aliases, expand)
    model = FmuModelDescription(md.modelName, variables, feedthrough, md.description or "",
                                records)
    structural = {name: tuple(found) for name, found in sizes.items()}
    return FmuVariables(model, fmi_types, aliases, skipped_list, arrays, structural)


def _kinds(v: Any, cosim_type: str) -> tuple[str, str]:
    """Our causality and variability of the fmpy variable ``v``."""
    causality = {"structuralParameter": "calculatedParameter"}.get(
        v.causality or "local", v.causality or "local")
    variability = v.variability or ("continuous" if cosim_type == "Real" else "discrete")
    return causality, variability


def _feedthrough(md: Any, variables: list[Variable], aliases: dict[str, str],
                 expand: dict[str, list[str]]) -> dict[str, list[str] | None]:
    """The inputs each output depends on (None: all, FMI's default), from ModelStructure.

    An array stands for all its elements (``expand``), as output and as dependency.
    """
    inputs = {v.name for v in variables if v.causality is Causality.INPUT}
    outputs = {v.name for v in variables if v.causality is Causality.OUTPUT}
    feedthrough: dict[str, list[str] | None] = {name: None for name in outputs}
    for unknown in md.outputs:
        name = aliases.get(unknown.variable.name, unknown.variable.name)
        names = [n for n in expand.get(name, [name]) if n in outputs]
        if not names or unknown.dependencies is None:
            continue                   # not declared: depends on all inputs (FMI)
        deps = [e for d in unknown.dependencies
                for e in expand.get(aliases.get(d.name, d.name), [aliases.get(d.name, d.name)])]
        for n in names:
            feedthrough[n] = [d for d in dict.fromkeys(deps) if d in inputs]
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
