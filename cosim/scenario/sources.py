"""Where each key of a composed scenario was written, so that errors name that file.

A :data:`Sources` maps a key path (a tuple of names) to the base or overlay file that
alone wrote it, or to None for the scenario file itself, a table given in Python, or a
table merged from several of them.
"""

from __future__ import annotations

import re
import tomllib
from pathlib import Path
from typing import Any

Sources = dict[tuple[str, ...], "Path | None"]

_KEY_PART = re.compile(r'([A-Za-z0-9_-]+|"(?:[^"\\]|\\.)*")((?:\[\d+\])*)(\.|\Z)')


def every_node(data: dict[str, Any], source: Path, prefix: tuple[str, ...] = ()) -> Sources:
    """Every key path of ``data`` (tables and values) -> ``source``."""
    out: Sources = {}
    for key, value in data.items():
        p = (*prefix, key)
        out[p] = source
        if isinstance(value, dict):
            out.update(every_node(value, source, p))
    return out


def overwritten(sources: Sources, path: tuple[str, ...]) -> None:
    """Record that the key ``path`` was set outside the files: it and its tables are mixed."""
    n = len(path)
    for q in [q for q in sources if q[:n] == path]:
        del sources[q]
    for i in range(1, n):
        if path[:i] in sources:
            sources[path[:i]] = None


def key_path(key: str | None) -> tuple[str, ...]:
    """``'components.plant.options."a b"'`` -> ``("components", "plant", "options", "a b")``;
    stops at an array index (arrays replace as a whole) or at what is not a key."""
    parts: list[str] = []
    pos = 0
    while key and pos < len(key):
        m = _KEY_PART.match(key, pos)
        if m is None:
            break
        part = m.group(1)
        if part.startswith('"'):
            try:
                part = tomllib.loads(f"k = {part}")["k"]
            except tomllib.TOMLDecodeError:
                break
        parts.append(part)
        if m.group(2) or not m.group(3):
            break
        pos = m.end()
    return tuple(parts)


def origin(sources: Sources, default: Path, key: str | None) -> Path:
    """The file that wrote ``key`` (or its closest table) alone, else ``default``."""
    parts = key_path(key)
    for i in range(len(parts), 0, -1):
        if parts[:i] in sources:
            return sources[parts[:i]] or default
    return default
