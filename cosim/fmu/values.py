"""Value blocks: fixed sets of value references read and written through ctypes buffers.

A :class:`Block` holds the references of one FMI type and calls that type's get and set
functions through function objects of its own without ``argtypes``, every argument a
ctypes object made once: the cheapest ctypes call. A :class:`RealBlock` is what
``get_real``/``set_real`` are given, split into blocks by FMI type (Float64, Float32).
The conversions and checks of single values are here too.
"""

from __future__ import annotations

import ctypes
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..errors import ConfigurationError
from ..variables import Causality, ModelDescription, Variability, Variable
from .calls import FmiCalls
from .model import COSIM_TYPE, ArrayVariable


class Block:
    """A fixed set of value references of one FMI type, with its ctypes buffers.

    Parameters
    ----------
    refs : sequence of int
        The value references.
    fmi_type : str
        Their FMI type name (``"Float64"``, ``"Integer"``, ...).
    calls : FmiCalls
        The loaded FMU's calls.
    component : ctypes pointer
        The instance.
    """

    __slots__ = ("get_fn", "set_fn", "args", "c_refs", "c_values", "n", "values",
                 "get_name", "set_name", "is_string")

    def __init__(self, refs: Sequence[int], fmi_type: str, calls: FmiCalls,
                 component: Any) -> None:
        self.get_name, self.set_name, ctype = calls.value_functions(fmi_type)
        self.get_fn = calls.value_function(self.get_name)
        self.set_fn = calls.value_function(self.set_name)
        self.n = len(refs)
        self.c_refs = (ctypes.c_uint * self.n)(*refs)
        self.c_values = (ctype * self.n)()
        count = ctypes.c_size_t(self.n)
        self.args = calls.value_args(ctypes.c_void_p(component), self.c_refs, count,
                                     self.c_values)
        self.is_string = ctype is ctypes.c_char_p
        real = ctype is ctypes.c_double or ctype is ctypes.c_float
        self.values = np.ctypeslib.as_array(self.c_values) if real else None

    def read(self) -> int:
        """Read the values into the buffer; the FMI status."""
        return self.get_fn(*self.args)

    def write(self) -> int:
        """Write the buffer's values; the FMI status."""
        return self.set_fn(*self.args)


class ArrayStore:
    """The last values written to each settable FMI 3 array, whole.

    FMI 3 reads and writes an array only whole, so setting some elements writes the
    others as they were: inputs and parameters change only when set from outside, so
    their start values and what was written since are what the FMU holds.

    Parameters
    ----------
    arrays : mapping of str to ArrayVariable
        The FMU's arrays.
    """

    def __init__(self, arrays: Mapping[str, ArrayVariable]) -> None:
        self.arrays = {a.value_reference: a for a in arrays.values()}
        self.elements = {ref: (a, i) for a in arrays.values() for i, ref in enumerate(a.refs)}
        self.current: dict[int, np.ndarray] = {}
        self.reset()

    def reset(self) -> None:
        """Back to the start values (zero where none is given)."""
        self.current = {vr: np.array(a.start if a.start is not None else [0.0] * a.size)
                        for vr, a in self.arrays.items()}


class ElementBlock:
    """Elements of FMI 3 arrays of one type, read and written through their arrays.

    The same interface as :class:`Block` (``read``, ``write``, ``values``, ``n``,
    ``c_refs`` holding the elements' own value references).
    """

    __slots__ = ("get_fn", "set_fn", "args", "c_refs", "n", "values", "get_name",
                 "set_name", "is_string", "_full", "_idx", "_slices", "_store")

    def __init__(self, refs: Sequence[int], fmi_type: str, store: ArrayStore,
                 calls: FmiCalls, component: Any) -> None:
        self.get_name, self.set_name, ctype = calls.value_functions(fmi_type)
        self.get_fn = calls.value_function(self.get_name)
        self.set_fn = calls.value_function(self.set_name)
        self.n = len(refs)
        self.c_refs = list(refs)
        self._store = store
        arrays: dict[int, int] = {}          # array value reference -> offset in _full
        total = 0
        for ref in refs:
            array = store.elements[ref][0]
            if array.value_reference not in arrays:
                arrays[array.value_reference] = total
                total += array.size
        self._slices = [(vr, slice(off, off + store.arrays[vr].size))
                        for vr, off in arrays.items()]
        self._idx = np.array([arrays[store.elements[r][0].value_reference]
                              + store.elements[r][1] for r in refs], dtype=np.intp)
        c_vrs = (ctypes.c_uint * len(arrays))(*arrays)
        c_full = (ctype * total)()
        self._full = np.ctypeslib.as_array(c_full)
        self.args = (ctypes.c_void_p(component), c_vrs, ctypes.c_size_t(len(arrays)),
                     c_full, ctypes.c_size_t(total))
        self.values = np.zeros(self.n)
        self.is_string = False

    def read(self) -> int:
        """Read the arrays and pick the elements into ``values``; the FMI status."""
        status = self.get_fn(*self.args)
        if status <= 1:
            self.values[:] = self._full[self._idx]
        return status

    def write(self) -> int:
        """Write the arrays: ``values`` into their elements, the rest as last written."""
        current = self._store.current
        for vr, where in self._slices:
            self._full[where] = current[vr]
        self._full[self._idx] = self.values
        status = self.set_fn(*self.args)
        if status <= 1:
            for vr, where in self._slices:
                current[vr] = self._full[where].astype(float)
        return status


class RealBlock:
    """Real value references as given to get_real/set_real, split by FMI type.

    Parameters
    ----------
    parts : list of (ndarray, Block)
        The positions in the given order of each block's references, and the block.
    n : int
        How many references there are.
    settable_any, settable_step : int or None
        The first reference that cannot be set before step mode / in step mode (None:
        all can).
    """

    __slots__ = ("parts", "single", "settable_any", "settable_step", "n")

    def __init__(self, parts: list[tuple[np.ndarray, Block]], n: int,
                 settable_any: int | None, settable_step: int | None) -> None:
        self.parts = parts
        self.n = n
        self.single = parts[0][1] if len(parts) == 1 else None
        self.settable_any = settable_any
        self.settable_step = settable_step


def real_block(refs: Sequence[int] | np.ndarray, fmi_types: Mapping[tuple[str, int], str],
               md: ModelDescription, calls: FmiCalls, component: Any,
               owner: str, store: ArrayStore | None = None) -> RealBlock:
    """The RealBlock of ``refs``; ConfigurationError naming ``owner`` for a reference
    that is no Real variable. Array elements (in ``store``) go to an ElementBlock."""
    elements = store.elements if store is not None else {}
    refs = [int(r) for r in np.atleast_1d(np.asarray(refs))]
    groups: dict[str, list[int]] = {}
    settable_any = settable_step = None
    for pos, ref in enumerate(refs):
        if ("Real", ref) not in fmi_types:
            raise ConfigurationError(f"{owner} has no Real variable with value reference {ref}")
        groups.setdefault(("[]" if ref in elements else "") + fmi_types[("Real", ref)],
                          []).append(pos)
        var = md.by_reference(ref)
        if settable_any is None and not settable(var, step_mode=False):
            settable_any = ref
        if settable_step is None and not settable(var, step_mode=True):
            settable_step = ref
    parts: list[tuple[np.ndarray, Any]] = []
    for group, pos in groups.items():
        these = [refs[p] for p in pos]
        block = (ElementBlock(these, group[2:], store, calls, component)
                 if group.startswith("[]") and store is not None
                 else Block(these, group, calls, component))
        parts.append((np.asarray(pos, dtype=np.intp), block))
    return RealBlock(parts, len(refs), settable_any, settable_step)


def settable(var: Variable, step_mode: bool) -> bool:
    """Whether ``var`` may be set before step mode (``step_mode`` False) or in it."""
    if var.causality is Causality.INPUT:
        return True
    if var.causality is Causality.PARAMETER:
        if var.variability is Variability.CONSTANT:
            return False
        return not step_mode or var.variability is Variability.TUNABLE
    return False


def to_python(fmi_type: str, raw: Any) -> Any:
    """A value read from a buffer as float, int, bool or str after its FMI type."""
    cosim_type = COSIM_TYPE[fmi_type]
    if cosim_type == "Real":
        return float(raw)
    if cosim_type == "Integer":
        return int(raw)
    if cosim_type == "Boolean":
        return bool(raw)
    return raw.decode("utf-8") if isinstance(raw, bytes) else ("" if raw is None else str(raw))


def convert(owner: str, var: Variable, value: Any) -> Any:
    """``value`` as the Python type of the Integer, Boolean or String ``var``, or a
    ConfigurationError naming ``owner``."""
    ok = True
    if var.type == "Integer":
        ok = isinstance(value, (int, np.integer)) and not isinstance(value, bool)
        if isinstance(value, float) and value.is_integer():
            value, ok = int(value), True
        value = int(value) if ok else value
    elif var.type == "Boolean":
        ok = isinstance(value, (bool, np.bool_)) or value in (0, 1)
        value = bool(value) if ok else value
    elif var.type == "String":
        ok = isinstance(value, str)
    if not ok:
        raise ConfigurationError(f"{owner}: {var.name!r} is {var.type}; got {value!r}")
    return value


def check_range(component: str, name: str, fmi_type: str, ctype: Any, value: int) -> None:
    """Refuse an integer the FMI type cannot hold (ctypes would wrap it silently)."""
    bits = 8 * ctypes.sizeof(ctype)
    signed = ctype(-1).value == -1
    low, high = (-(1 << (bits - 1)), (1 << (bits - 1)) - 1) if signed else (0, (1 << bits) - 1)
    if not low <= value <= high:
        raise ConfigurationError(f"{component}: {name!r} is {fmi_type} and holds "
                                 f"{low}..{high}; got {value}")


class TypedBlock:
    """Integer or Boolean value references as given to ``get_integer``/``set_integer``/
    ``get_boolean``/``set_boolean``, split by FMI type (Int8 ... UInt64, Boolean).

    Parameters
    ----------
    parts : list of (ndarray, Block, ndarray, int, int)
        Per FMI type: the positions in the given order, the block, a numpy view of its
        ctypes buffer and the lowest and highest value the type holds.
    n : int
        How many references there are.
    settable_any, settable_step : int or None
        The first reference that cannot be set before step mode / in step mode (None:
        all can).
    """

    __slots__ = ("parts", "n", "settable_any", "settable_step")

    def __init__(self, parts: list[tuple[np.ndarray, Block, np.ndarray, int, int]], n: int,
                 settable_any: int | None, settable_step: int | None) -> None:
        self.parts = parts
        self.n = n
        self.settable_any = settable_any
        self.settable_step = settable_step


def typed_block(refs: Sequence[int] | np.ndarray, cosim_type: str,
                fmi_types: Mapping[tuple[str, int], str], md: ModelDescription,
                calls: FmiCalls, component: Any, owner: str) -> TypedBlock:
    """The TypedBlock of the ``cosim_type`` (``"Integer"`` or ``"Boolean"``) ``refs``;
    ConfigurationError naming ``owner`` for a reference that is no such variable."""
    refs = [int(r) for r in np.atleast_1d(np.asarray(refs))]
    groups: dict[str, list[int]] = {}
    settable_any = settable_step = None
    for pos, ref in enumerate(refs):
        fmi_type = fmi_types.get((cosim_type, ref))
        if fmi_type is None:
            raise ConfigurationError(
                f"{owner} has no {cosim_type} variable with value reference {ref}")
        groups.setdefault(fmi_type, []).append(pos)
        var = md.by_reference(ref, cosim_type)
        if settable_any is None and not settable(var, step_mode=False):
            settable_any = ref
        if settable_step is None and not settable(var, step_mode=True):
            settable_step = ref
    parts = []
    for fmi_type, pos in groups.items():
        block = Block([refs[p] for p in pos], fmi_type, calls, component)
        ctype = block.c_values._type_
        view = np.ctypeslib.as_array(block.c_values)
        if cosim_type == "Integer":
            bits = 8 * ctypes.sizeof(ctype)
            signed = ctype(-1).value == -1
            low, high = ((-(1 << (bits - 1)), (1 << (bits - 1)) - 1) if signed
                         else (0, (1 << bits) - 1))
        else:
            low, high = 0, 1
        parts.append((np.asarray(pos, dtype=np.intp), block, view, low, high))
    return TypedBlock(parts, len(refs), settable_any, settable_step)
