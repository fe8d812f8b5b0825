"""The errors an FMU raises besides :class:`cosim.StepFailed` and the cosim errors."""

from __future__ import annotations

from ..errors import CosimError


class FmuError(CosimError):
    """An FMU that cannot be used, or an FMI call that failed (not during a step)."""


class FmuCopyError(CosimError, TypeError):
    """An FmuComponent (or a saved FMU state) was deep-copied or pickled."""
