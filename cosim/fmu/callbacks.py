"""The FMU's log messages: each instance's sink, and the ctypes callbacks that feed it.

Messages go to the ``cosim.fmu`` logger (warnings as WARNING, the rest as DEBUG) and the
latest are kept, so that an error can quote what the FMU said just before it failed.
FMI 2 passes a ``componentEnvironment`` to its logger: one shared set of callbacks
routes each message to the sink registered under that token. FMI 3 gets a logger
bound to its own sink.
"""

from __future__ import annotations

import ctypes
import itertools
import logging
from collections import deque
from typing import Any

log = logging.getLogger("cosim.fmu")

#: FMI status codes 0..5, as named in messages (``fmi2Discard``, ``fmi3Error``...).
STATUS = ("ok", "warning", "discard", "error", "fatal", "pending")


class LogSink:
    """The FMU's log messages: forwarded to :mod:`logging`, the latest kept for errors.

    Parameters
    ----------
    label : str
        Names the FMU in each logged line.
    """

    def __init__(self, label: str) -> None:
        self.label = label
        self.count = 0
        self.recent: deque[tuple[int, int, str]] = deque(maxlen=16)

    def add(self, status: int, category: bytes | None, message: bytes | None) -> None:
        """Log one message of the FMU (FMI status ``status``) and keep it."""
        text = (message or b"").decode("utf-8", "replace").strip()
        self.count += 1
        self.recent.append((self.count, status, text))
        level = logging.WARNING if status == 1 else logging.DEBUG
        log.log(level, "%s [%s] %s", self.label,
                STATUS[status] if 0 <= status < len(STATUS) else status, text)

    def since(self, count: int, least: int = 1) -> str:
        """Messages of status ``least`` (default warning) or worse logged after message
        number ``count``."""
        texts = [t for n, s, t in self.recent if n > count and s >= least and t]
        return "; ".join(texts[-3:])


_SINKS: dict[int, LogSink] = {}           # FMI 2 routing: componentEnvironment -> sink
_TOKENS = itertools.count(1)
_FMI2_CALLBACKS: Any = None               # one set of callbacks (fmpy's proxy is global)


def register(sink: LogSink) -> int:
    """Route FMI 2 messages to ``sink``; the token to pass as ``componentEnvironment``."""
    token = next(_TOKENS)
    _SINKS[token] = sink
    return token


def unregister(token: int) -> None:
    """Stop routing messages to the sink registered under ``token`` (0: none)."""
    _SINKS.pop(token, None)


def _fmi2_logger(env, instance_name, status, category, message) -> None:
    sink = _SINKS.get(env or 0)
    if sink is not None:
        sink.add(status, category, message)
    else:  # an FMU opened elsewhere through fmpy's default callbacks
        text = (message or b"").decode("utf-8", "replace")
        log.debug("%s: %s", (instance_name or b"").decode("utf-8", "replace"), text)


def _fmi2_shared_callbacks() -> Any:
    """FMI 2 callbacks whose logger routes each FMU's messages to its own sink."""
    global _FMI2_CALLBACKS
    if _FMI2_CALLBACKS is None:
        from fmpy import calloc, free
        from fmpy.fmi2 import (
            fmi2CallbackAllocateMemoryTYPE,
            fmi2CallbackFreeMemoryTYPE,
            fmi2CallbackFunctions,
            fmi2CallbackLoggerTYPE,
        )

        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(_fmi2_logger)
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        try:  # formats the printf-style message in C (ctypes cannot take varargs)
            from fmpy.logging import addLoggerProxy

            addLoggerProxy(ctypes.byref(callbacks))
        except Exception as exc:  # noqa: BLE001 - messages arrive unformatted then
            log.debug("fmpy logger proxy unavailable: %s", exc)
        _FMI2_CALLBACKS = callbacks
    return _FMI2_CALLBACKS


def fmi2_callbacks(token: int) -> Any:
    """An ``fmi2CallbackFunctions`` whose messages reach the sink registered as ``token``."""
    from fmpy.fmi2 import fmi2CallbackFunctions

    shared = _fmi2_shared_callbacks()
    callbacks = fmi2CallbackFunctions()
    ctypes.memmove(ctypes.byref(callbacks), ctypes.byref(shared),  # same proxied logger
                   ctypes.sizeof(callbacks))
    callbacks.componentEnvironment = token
    return callbacks


def fmi3_callbacks(sink: LogSink) -> tuple[Any, Any]:
    """The FMI 3 log-message callback writing to ``sink``, and an empty intermediate-update
    callback; keep both alive as long as the instance."""
    from fmpy.fmi3 import fmi3IntermediateUpdateCallback, fmi3LogMessageCallback

    def logger(env, status, category, message) -> None:
        sink.add(status, category, message)

    return fmi3LogMessageCallback(logger), fmi3IntermediateUpdateCallback()
