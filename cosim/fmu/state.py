"""Saved FMU states: :class:`FmuState` (in the FMU's memory) and :class:`FmuSnapshot`."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from .errors import FmuCopyError

if TYPE_CHECKING:  # pragma: no cover
    from .resources import Resources


class FmuState:
    """An FMU state saved by :meth:`FmuComponent.get_state`.

    It lives in the FMU's memory: it is freed when no longer referenced or when its
    component terminates, cannot be pickled, and copies of a snapshot share it (restoring
    never changes it).
    """

    __slots__ = ("_resources", "_pointer", "__weakref__")

    def __init__(self, resources: Resources, pointer: Any) -> None:
        self._resources = resources
        self._pointer = pointer
        resources.states.add(self)

    @property
    def alive(self) -> bool:
        """False once freed (its component terminated)."""
        return self._pointer is not None and not self._resources.released

    def _free(self) -> None:
        pointer, self._pointer = self._pointer, None
        if pointer is not None:
            self._resources.free_state(pointer)

    def __del__(self) -> None:
        self._free()

    def __copy__(self) -> FmuState:
        return self

    def __deepcopy__(self, memo: dict) -> FmuState:
        return self

    def __reduce_ex__(self, protocol: Any):
        raise FmuCopyError(
            f"{self._resources.label}: a saved FMU state lives in the FMU's memory and "
            "cannot be pickled"
        )


@dataclass(frozen=True)
class FmuSnapshot:
    """The ``internal`` part of an FmuComponent's :class:`cosim.ComponentState`."""

    state: FmuState
    pending: dict[tuple[str, int], Any] = field(default_factory=dict)
