"""Component classes named in scenarios: importing ``"module:Class"``, and which keyword
arguments a class's constructor takes (the ``options`` of a component)."""

from __future__ import annotations

import importlib
import inspect
import re
from typing import TYPE_CHECKING, Any

from ..component import Component
from .sources import origin
from .text import describe, toml_key

if TYPE_CHECKING:  # pragma: no cover
    from .model import ComponentSpec, Fail, Scenario

_DOTTED = r"[A-Za-z_]\w*(?:\.[A-Za-z_]\w*)*"
_IMPORT_PATH = re.compile(rf"({_DOTTED}):({_DOTTED})\Z")


def import_class(fail: Fail, path: str | None, key: str) -> type:
    """The :class:`cosim.Component` subclass ``path`` (``"module:Class"``) names."""
    m = _IMPORT_PATH.match(path or "")
    if m is None:
        fail(key, f'got {path!r}, expected an import path "module:Class" '
             '(e.g. "plant.servo:JointServo")')
    module_name, attr = m.groups()
    try:
        module = importlib.import_module(module_name)
    except Exception as exc:  # noqa: BLE001 - any import failure is reported, one line
        fail(key, f"cannot import module {module_name!r} ({type(exc).__name__}: {exc}); "
             "expected an importable module")
    obj: Any = module
    for part in attr.split("."):
        if not hasattr(obj, part):
            fail(key, f"module {module_name!r} has no {attr!r}; expected a cosim.Component "
                 "subclass defined there")
        obj = getattr(obj, part)
    if not (isinstance(obj, type) and issubclass(obj, Component)):
        fail(key, f"{path} is {describe(obj)}, expected a subclass of cosim.Component")
    return obj


def factory_of(fail: Fail, spec: ComponentSpec, key: str) -> Any:
    """What constructs the component ``spec``: its class, or FmuComponent for an FMU."""
    if spec.fmu is not None:
        from ..fmu import FmuComponent

        return FmuComponent
    return import_class(fail, spec.type, key)


def source_key(spec: ComponentSpec) -> str:
    """The key that says what the component is: ``"fmu"`` or ``"type"``."""
    return "fmu" if spec.fmu is not None else "type"


def takes_keyword(factory: Any, name: str) -> bool:
    """Whether ``factory(...)`` has a keyword argument ``name``: a named one, or one its
    ``**kwargs`` declares in the class attribute ``keyword_options`` (a set of names)."""
    try:
        params = inspect.signature(factory).parameters
    except (TypeError, ValueError):  # pragma: no cover - builtins without signatures
        return False
    p = params.get(name)
    if p is not None:
        return p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)
    return (any(q.kind is q.VAR_KEYWORD for q in params.values())
            and name in getattr(factory, "keyword_options", ()))


def check_options(scenario: Scenario, spec: ComponentSpec, factory: Any, what: str) -> None:
    """Name the first option ``factory`` does not take, and where it came from."""
    try:
        params = inspect.signature(factory).parameters.values()
    except (TypeError, ValueError):  # pragma: no cover - builtins without signatures
        return
    var_keyword = [p.name for p in params if p.kind is p.VAR_KEYWORD]
    named = getattr(factory, "keyword_options", None)
    if var_keyword and named is None:
        return      # takes any keyword: its constructor decides
    also = f" (its **{var_keyword[0]}: {', '.join(sorted(named))})" if var_keyword else ""
    key = f"components.{spec.name}"
    for opt in spec.options:
        if takes_keyword(factory, opt):
            continue
        opt_key = f"{key}.options.{toml_key(opt)}"
        hint = ""
        came_from = origin(scenario.sources, scenario.path, opt_key)
        type_from = origin(scenario.sources, scenario.path, f"{key}.{source_key(spec)}")
        if came_from != type_from:
            hint = (f" (the option is written in {came_from}, the {source_key(spec)} "
                    f"in {type_from}: merging keeps options that suit another type)")
        scenario._fail(opt_key, f"unexpected keyword argument {opt!r}: {what} takes no such "
                       f"option{hint}; expected the keyword arguments of "
                       f"{signature(factory)}{also}")


def signature(factory: Any) -> str:
    """``Class(a=1.0, b, **kw)``: the constructor's arguments, for messages."""
    name = getattr(factory, "__qualname__", repr(factory))
    try:
        params = inspect.signature(factory).parameters.values()
    except (TypeError, ValueError):  # pragma: no cover - builtins without signatures
        return name
    shown = []
    for p in params:
        if p.kind is p.VAR_POSITIONAL:
            shown.append(f"*{p.name}")
        elif p.kind is p.VAR_KEYWORD:
            shown.append(f"**{p.name}")
        else:
            shown.append(p.name if p.default is p.empty else f"{p.name}={p.default!r}")
    return f"{name}({', '.join(shown)})"
