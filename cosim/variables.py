"""Model variables and the model description, after FMI 2.0 (``fmi2ModelDescription``)."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from enum import StrEnum

from .errors import ConfigurationError


class Causality(StrEnum):
    """How a variable is visible from outside (FMI ``causality``)."""

    PARAMETER = "parameter"
    CALCULATED_PARAMETER = "calculatedParameter"
    INPUT = "input"
    OUTPUT = "output"
    LOCAL = "local"
    INDEPENDENT = "independent"


class Variability(StrEnum):
    """When a variable may change its value (FMI ``variability``)."""

    CONSTANT = "constant"
    FIXED = "fixed"
    TUNABLE = "tunable"
    DISCRETE = "discrete"
    CONTINUOUS = "continuous"


@dataclass(frozen=True)
class Variable:
    """One scalar variable of a component.

    Parameters
    ----------
    name : str
        Dotted structured name, FMI style (``"LF.hip.angle"``).
    value_reference : int
        Handle used by ``get_real`` / ``set_real``; unique per type within a component.
    causality : Causality
        ``parameter``, ``input``, ``output`` or ``local``.
    variability : Variability
        ``fixed``/``tunable`` for parameters, ``continuous``/``discrete`` for signals.
    type : str
        ``"Real"``, ``"Integer"``, ``"Boolean"`` or ``"String"``.
    start : float or None
        Start value; the value a component holds before anything sets it.
    unit : str
        FMI unit string (``"m"``, ``"rad"``, ``"rad/s"``, ``"N.m"``, ``"N"``, ``"s"``),
        ``""`` for dimensionless.
    description : str
        One line for people.
    """

    name: str
    value_reference: int
    causality: Causality = Causality.LOCAL
    variability: Variability = Variability.CONTINUOUS
    type: str = "Real"
    start: float | int | bool | str | None = None
    unit: str = ""
    description: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "causality", Causality(self.causality))
        object.__setattr__(self, "variability", Variability(self.variability))


@dataclass
class ModelDescription:
    """The variables of a component and which outputs depend directly on which inputs.

    Parameters
    ----------
    model_name : str
        Name of the model (the class or the FMU's ``modelName``).
    variables : list of Variable
        All variables; names must be unique.
    feedthrough : mapping of str to iterable of str, optional
        For each output with *direct feedthrough*, the inputs it depends on within the
        same step (FMI ``ModelStructure/Outputs`` dependencies). An output missing here
        depends only on the component's state. ``None`` in place of the inputs means
        "all inputs".
    description : str
        One line for people.
    """

    model_name: str
    variables: list[Variable]
    feedthrough: Mapping[str, Iterable[str] | None] = field(default_factory=dict)
    description: str = ""

    def __post_init__(self) -> None:
        self._by_name: dict[str, Variable] = {}
        self._by_ref: dict[tuple[str, int], Variable] = {}
        for v in self.variables:
            if v.name in self._by_name:
                raise ConfigurationError(
                    f"{self.model_name}: variable name {v.name!r} is declared twice"
                )
            key = (v.type, v.value_reference)
            if key in self._by_ref:
                raise ConfigurationError(
                    f"{self.model_name}: value reference {v.value_reference} of type {v.type} "
                    f"is used by both {self._by_ref[key].name!r} and {v.name!r}"
                )
            self._by_name[v.name] = v
            self._by_ref[key] = v
        inputs = [v.name for v in self.variables if v.causality is Causality.INPUT]
        resolved: dict[str, frozenset[str]] = {}
        for out, deps in dict(self.feedthrough).items():
            var = self.variable(out)
            if var.causality is not Causality.OUTPUT:
                raise ConfigurationError(
                    f"{self.model_name}: feedthrough declared for {out!r}, which is a "
                    f"{var.causality.value}, expected an output"
                )
            names = inputs if deps is None else list(deps)
            for name in names:
                if self.variable(name).causality is not Causality.INPUT:
                    raise ConfigurationError(
                        f"{self.model_name}: output {out!r} is declared to depend on "
                        f"{name!r}, which is not an input"
                    )
            resolved[out] = frozenset(names)
        self.feedthrough = resolved

    def variable(self, name: str) -> Variable:
        """Return the variable called ``name``; unknown names raise a clear error."""
        try:
            return self._by_name[name]
        except KeyError:
            raise ConfigurationError(
                f"{self.model_name} has no variable {name!r} "
                f"(it has {len(self._by_name)}: {_preview(self._by_name)})"
            ) from None

    def has(self, name: str) -> bool:
        """True when a variable called ``name`` exists."""
        return name in self._by_name

    def by_reference(self, value_reference: int, type: str = "Real") -> Variable:
        """Return the variable with this value reference and type."""
        try:
            return self._by_ref[(type, int(value_reference))]
        except KeyError:
            raise ConfigurationError(
                f"{self.model_name} has no {type} variable with value reference {value_reference}"
            ) from None

    def names(self, causality: Causality | str | None = None) -> list[str]:
        """Names of all variables, or of those with the given causality, in declaration order."""
        if causality is None:
            return [v.name for v in self.variables]
        c = Causality(causality)
        return [v.name for v in self.variables if v.causality is c]

    def depends_directly(self, output: str, input: str) -> bool:
        """True when ``output`` depends on ``input`` within the same step."""
        return input in self.feedthrough.get(output, ())

    @property
    def has_feedthrough(self) -> bool:
        """True when any output depends directly on an input."""
        return any(self.feedthrough.values())


def _preview(names: Iterable[str], n: int = 6) -> str:
    items = list(names)
    text = ", ".join(items[:n])
    return text + (", ..." if len(items) > n else "")
