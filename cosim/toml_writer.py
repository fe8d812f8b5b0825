"""Plain data -> TOML text (the inverse of :mod:`tomllib`, which only reads).

Used to write the resolved scenario of every result folder (``scenario.toml``) and by the
scenario tests to generate files.
"""

from __future__ import annotations

import datetime as _dt
import math
import re
from collections.abc import Mapping
from typing import Any

__all__ = ["dump_toml", "toml_key"]

_LINE = 100  # longer arrays are written one item a line
_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+\Z")
_ESCAPES = {'"': '\\"', "\\": "\\\\", "\b": "\\b", "\t": "\\t", "\n": "\\n", "\f": "\\f",
            "\r": "\\r"}


def dump_toml(data: Mapping[str, Any], header: str = "") -> str:
    """Write plain data (tables, arrays, strings, numbers, booleans, dates) as TOML.

    Top-level keys come before the first table, as TOML requires; nested tables become
    ``[a.b]`` sections and arrays of tables ``[[a]]``. ``tomllib.loads`` of the result
    equals ``data``.

    Parameters
    ----------
    data : mapping
        String keys; values of the types :mod:`tomllib` produces.
    header : str
        Comment lines written first (each prefixed with ``# ``).
    """
    lines = [f"# {line}".rstrip() for line in header.splitlines()]
    _emit_table(data, (), lines)
    return "\n".join(lines).lstrip("\n") + "\n"


def _is_table_array(value: Any) -> bool:
    return isinstance(value, list) and bool(value) and all(isinstance(v, dict) for v in value)


def _is_section(value: Any) -> bool:
    """True for what is written as a ``[table]`` or ``[[array]]`` section, not inline."""
    return (isinstance(value, dict) and bool(value)) or _is_table_array(value)


def _emit_table(table: Mapping[str, Any], path: tuple[str, ...], lines: list[str],
                header: str | None = None) -> None:
    inline = [(k, v) for k, v in table.items() if not _is_section(v)]
    if header is not None and (inline or not table or header.startswith("[[")):
        lines += ["", header]  # a table holding only sub-tables needs no header of its own
    for key, value in inline:
        line = f"{toml_key(key)} = {_toml_value(value)}"
        if len(line) > _LINE and isinstance(value, list | tuple):  # one item a line
            items = "".join(f"\n    {_toml_value(v)}," for v in value)
            line = f"{toml_key(key)} = [{items}\n]"
        lines.append(line)
    for key, value in table.items():
        dotted = ".".join(toml_key(k) for k in (*path, key))
        if isinstance(value, dict) and value:
            _emit_table(value, (*path, key), lines, f"[{dotted}]")
    for key, value in table.items():
        dotted = ".".join(toml_key(k) for k in (*path, key))
        if _is_table_array(value):
            for item in value:
                _emit_table(item, (*path, key), lines, f"[[{dotted}]]")


def toml_key(key: str) -> str:
    """A key as TOML writes it: bare when it can be, else a quoted string."""
    if not isinstance(key, str):
        raise TypeError(f"TOML keys are strings, got {key!r}")
    return key if _BARE_KEY.match(key) else _toml_string(key)


def _toml_string(text: str) -> str:
    out = []
    for ch in text:
        if ch in _ESCAPES:
            out.append(_ESCAPES[ch])
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04x}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return _toml_string(value)
    if isinstance(value, _dt.date | _dt.time):  # datetime is a date
        return value.isoformat()
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, Mapping):
        items = ", ".join(f"{toml_key(k)} = {_toml_value(v)}" for k, v in value.items())
        return "{ " + items + " }" if items else "{}"
    raise TypeError(f"cannot write a {type(value).__name__} as TOML: {value!r}")
