"""Export a cosim Component (the controller, a plant) as an FMI 2.0 co-simulation FMU.

:func:`export_fmu` writes an FMU whose slave (a :class:`ComponentSlave`, made with
pythonfmu) builds the component named by its class path (``"module:Class"``) with the
options frozen into the FMU's resources (``component.json``), and forwards every FMI call
to it. The FMU declares what the component's own model description declares: each Real
variable with its name, causality, variability (tunable parameters stay tunable), start
value, unit and description, and the outputs' direct-feedthrough dependencies (so a
master orders the FMU as it orders the component). ``canGetAndSetFMUstate`` is true when
the component can snapshot itself (``get_state`` / ``set_state``, every
:class:`cosim.Component`); ``fmi2GetFMUstate`` then saves its whole state.

What the FMU needs where it runs: it holds no model code, only the class path and the
options, and it runs the project's Python code through pythonfmu's embedded interpreter
(the Python of the process that loads it). That Python must import the project
(``pip install laelaps-cosim``, or this project's virtualenv); where it cannot, the
slave's constructor writes one line, ``this FMU needs the laelaps-cosim package
importable ...``, to stderr (and, with logging on, to the FMU's log), and
``fmi2Instantiate`` fails.

The command ``laelaps export-fmu controller|plant|minimal-plant OUT.fmu`` uses this
module; pythonfmu (the test extras) must be installed to export, not to run the FMU.
"""

from __future__ import annotations

import importlib
import inspect
import json
import sys
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any
from xml.etree.ElementTree import Element, SubElement

from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Real

from cosim.errors import ConfigurationError

CONFIG = "component.json"
"""The file in the FMU's resources that names the component's class and its options."""

PACKAGE = "laelaps-cosim"
"""The distribution the FMU's slave imports (``laelaps``, ``cosim`` and the component's
own package)."""

#: The slave module written into the FMU (``{name}``: its model name). It imports pythonfmu
#: (which the FMU carries) first and the project second, so that an FMU opened where the
#: project is not importable still instantiates its slave, and that slave says so.
SLAVE_SCRIPT = '''\
"""The slave of this FMU: the cosim component that resources/{config} names.

Made by laelaps.fmu_export; it runs where the {package} package is importable.
"""

import sys

from pythonfmu import Fmi2Slave

# pythonfmu 0.7's fmi2Instantiate runs this file again in the module's namespace and then
# releases one reference to that namespace it does not own: each run keeps one more here,
# else the namespace is freed under the module (a second instance fails, or the
# interpreter crashes when it collects it).
_PINS = globals().setdefault("_PINS", [])
_PINS.append(globals())

try:
    from laelaps.fmu_export import ComponentSlave
except ImportError as exc:
    _MISSING = (f"this FMU needs the {package} package importable in the Python that "
                f"runs it (pip install {package}, or the project's virtualenv): {{exc}}")

    class ComponentSlave(Fmi2Slave):
        """Stands in for the missing project: says what is missing, and fails."""

        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            print(_MISSING, file=sys.stderr, flush=True)
            raise ImportError(_MISSING)

        def do_step(self, current_time, step_size):
            return False


class {name}(ComponentSlave):
    """The FMU's slave class (its name is the FMU's model name)."""
'''


# ---------------------------------------------------------------------- components
def import_component_class(kind: str) -> type:
    """The class ``kind`` names (``"module:Class"``).

    Raises
    ------
    ConfigurationError
        When ``kind`` is not ``module:Class`` or does not import.
    """
    module_name, colon, attr = kind.partition(":")
    if not colon or not module_name or not attr:
        raise ConfigurationError(f"component {kind!r}: expected an import path "
                                 "'module:Class' (e.g. 'plant:MinimalPlant')")
    try:
        obj: Any = importlib.import_module(module_name)
        for part in attr.split("."):
            obj = getattr(obj, part)
    except (ImportError, AttributeError) as exc:
        raise ConfigurationError(f"component {kind!r} does not import: {exc}") from None
    if not isinstance(obj, type):
        raise ConfigurationError(f"component {kind!r} is not a class")
    return obj


def accepted_options(cls: type) -> list[str]:
    """The keyword options ``cls(...)`` takes: its named keyword arguments, and those its
    ``**kwargs`` declares in the class attribute ``keyword_options``, sorted."""
    params = inspect.signature(cls).parameters.values()
    named = {p.name for p in params if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)}
    if any(p.kind is p.VAR_KEYWORD for p in params):
        named |= set(getattr(cls, "keyword_options", ()))
    return sorted(named)


def check_options(cls: type, options: Mapping[str, Any]) -> None:
    """Refuse, in one line, the first option ``cls`` does not take, listing those it does.

    A class whose ``**kwargs`` declares no ``keyword_options`` takes any keyword: its
    constructor decides.

    Raises
    ------
    ConfigurationError
        Naming the option and the accepted ones.
    """
    params = inspect.signature(cls).parameters.values()
    if any(p.kind is p.VAR_KEYWORD for p in params) and not hasattr(cls, "keyword_options"):
        return
    accepted = accepted_options(cls)
    for name in options:
        if name not in accepted:
            raise ConfigurationError(f"{cls.__name__} takes no option {name!r}; expected one "
                                     f"of: {', '.join(accepted)}")


def make_component(kind: str, options: Mapping[str, Any]) -> Any:
    """Construct the component ``kind`` (``"module:Class"``) with ``options``."""
    cls = import_component_class(kind)
    check_options(cls, options)
    return cls(**options)


def can_snapshot(component: Any) -> bool:
    """Whether ``component`` (a class or an instance) can save and restore its whole state
    (``get_state`` / ``set_state``; an :class:`cosim.FmuComponent` only where its FMU
    can)."""
    return (callable(getattr(component, "get_state", None))
            and callable(getattr(component, "set_state", None))
            and bool(getattr(component, "can_get_and_set_state", True)))


# ---------------------------------------------------------------------- the slave
class ComponentSlave(Fmi2Slave):
    """An FMI 2.0 slave that runs the cosim Component its FMU's resources name.

    Parameters
    ----------
    **kwargs
        pythonfmu's: ``instance_name``, ``resources`` (the folder holding
        :data:`CONFIG`), ``visible``.
    """

    author = PACKAGE

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        config = json.loads((Path(self.resources) / CONFIG).read_text())
        self.component = make_component(config["type"], config["options"])
        md = self.component.model_description
        self.description = md.description or f"{config['type']} exported with pythonfmu"
        self._refs: list[int] = []  # the component's value reference of each FMU variable
        for v in md.variables:
            if v.type != "Real":
                continue
            causality = Fmi2Causality[v.causality.value]
            # outputs and locals declare their start value (fmpy's validation wants it)
            exact = (causality in (Fmi2Causality.output, Fmi2Causality.local)
                     and v.start is not None)
            self.register_variable(Real(
                v.name, causality=causality, variability=Fmi2Variability[v.variability.value],
                initial=Fmi2Initial.exact if exact else None,
                description=v.description or None,
                getter=lambda ref=v.value_reference: float(self.component.get_real([ref])[0]),
                setter=lambda x, ref=v.value_reference: self.component.set_real([ref], [x])))
            self._refs.append(v.value_reference)

    # ------------------------------------------------------------------ values
    def get_real(self, vrs: list[int]) -> list[float]:
        """The Real values of the FMU's value references ``vrs``, in one call."""
        return [float(x) for x in self.component.get_real([self._refs[vr] for vr in vrs])]

    def set_real(self, vrs: list[int], values: list[float]) -> None:
        """Set the Reals of the FMU's value references ``vrs``, in one call."""
        self.component.set_real([self._refs[vr] for vr in vrs], [float(x) for x in values])

    # ------------------------------------------------------------------ FMI calls
    def setup_experiment(self, start_time: float, stop_time: float | None,
                         tolerance: float | None) -> None:
        self.component.setup_experiment(start_time, stop_time)

    def enter_initialization_mode(self) -> None:
        self.component.enter_initialization_mode()

    def exit_initialization_mode(self) -> None:
        self.component.exit_initialization_mode()

    def do_step(self, current_time: float, step_size: float) -> bool:
        try:
            self.component.do_step(current_time, step_size)
        except Exception as exc:  # noqa: BLE001 - reported to the importer as a failed step
            # raised, not returned False: pythonfmu answers False with fmi2Discard and
            # fmi2Terminated, which an importer reads as a request to stop, and an
            # exception with fmi2Error, a failed step
            self.log(f"step at t = {current_time} s failed: {exc}")
            raise
        return True

    def terminate(self) -> None:
        self.component.terminate()

    def _get_fmu_state(self) -> Any:
        return self.component.get_state()

    def _set_fmu_state(self, state: Any) -> None:
        self.component.set_state(state)

    # ------------------------------------------------------------------ model description
    def to_xml(self, model_options: dict[str, str] | None = None) -> Element:
        """pythonfmu's model description, plus units and the outputs' dependencies."""
        root = super().to_xml(model_options or {})
        md = self.component.model_description
        index = {v.name: i + 1 for i, v in enumerate(self.vars.values())}  # FMI 1-based
        units = sorted({v.unit for v in md.variables if v.unit and v.name in index})
        if units:
            defs = Element("UnitDefinitions")
            for unit in units:
                SubElement(defs, "Unit", name=unit)
            root.insert(list(root).index(root.find("CoSimulation")) + 1, defs)  # schema order
        for scalar in root.find("ModelVariables"):
            unit = md.variable(scalar.get("name")).unit
            if unit:
                scalar.find("Real").set("unit", unit)
        outputs = root.find("ModelStructure/Outputs")
        names = list(index)
        for unknown in [] if outputs is None else outputs:
            deps = md.feedthrough.get(names[int(unknown.get("index")) - 1]) or ()
            unknown.set("dependencies", " ".join(str(index[d]) for d in sorted(
                deps, key=index.__getitem__)))
        return root


# ---------------------------------------------------------------------- the export
def export_fmu(kind: str, options: Mapping[str, Any] | None, out: str | Path,
               model_name: str | None = None) -> Path:
    """Write the FMU of the component ``kind`` built with ``options``.

    Parameters
    ----------
    kind : str
        Import path ``"module:Class"`` of a :class:`cosim.Component` subclass (e.g.
        ``"controller:LaelapsController"``).
    options : mapping or None
        Its constructor's keyword arguments, JSON values (numbers, strings, booleans,
        lists); frozen into the FMU.
    out : str or Path
        The ``.fmu`` file to write, or a folder (made if missing) that receives
        ``<model_name>.fmu``.
    model_name : str, optional
        The FMU's model name and model identifier, a Python identifier (default: the
        class's name).

    Returns
    -------
    Path
        The ``.fmu`` file.

    Raises
    ------
    ConfigurationError
        For a class that does not import, an option it does not take (one line naming it
        and the accepted ones), options that are not JSON values, or a bad model name.
    """
    from pythonfmu.builder import FmuBuilder

    options = dict(options or {})
    cls = import_component_class(kind)
    check_options(cls, options)
    name = model_name or cls.__name__
    if not name.isidentifier():
        raise ConfigurationError(f"model name {name!r}: expected a Python identifier")
    try:
        config = json.dumps({"type": kind, "options": options})
    except (TypeError, ValueError) as exc:
        raise ConfigurationError(f"{kind} options: expected JSON values ({exc})") from None
    can_state = can_snapshot(cls)
    out = Path(out)
    dest = out if out.suffix.lower() == ".fmu" else out / f"{name}.fmu"
    dest.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="laelaps-fmu-") as tmp:
        (Path(tmp) / CONFIG).write_text(config)
        script = Path(tmp) / f"{name}.py"
        script.write_text(SLAVE_SCRIPT.format(name=name, config=CONFIG, package=PACKAGE))
        try:
            path = FmuBuilder.build_FMU(script, dest=dest, project_files=[Path(tmp) / CONFIG],
                                        canGetAndSetFMUstate=can_state)
        finally:  # the builder leaves the script's folder on the path and its module loaded
            while tmp in sys.path:
                sys.path.remove(tmp)
            module = sys.modules.get(name)
            if module is not None and str(getattr(module, "__file__", "")).startswith(tmp):
                del sys.modules[name]
    return Path(path)
