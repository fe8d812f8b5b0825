"""The wording shared by scenario messages: TOML keys as written, short value descriptions."""

from __future__ import annotations

from typing import Any

import tomli_w


def toml_key(key: str) -> str:
    """A key as TOML writes it in a dotted path: bare when it can be, else quoted."""
    return tomli_w.dumps({key: 0})[: -len(" = 0\n")]


def join(prefix: str, key: str) -> str:
    """``key`` (quoted as needed) under the table ``prefix``, or alone at the top level."""
    return toml_key(key) if prefix == "(top level)" else f"{prefix}.{toml_key(key)}"


def describe(value: Any) -> str:
    """A short description of a TOML value, for messages."""
    kinds = {bool: "a boolean", int: "an integer", float: "a number", str: "a string",
             list: "an array", dict: "a table"}
    for t, word in kinds.items():
        if type(value) is t:
            text = repr(value)
            return f"{word} {text}" if len(text) <= 40 else word
    if isinstance(value, type):
        return f"the class {value.__qualname__}"
    return f"a {type(value).__name__}"


def preview(names: list[str], n: int = 8) -> str:
    """The first ``n`` of ``names``, comma-separated (``"(none)"`` when empty)."""
    return ", ".join(names[:n]) + (", ..." if len(names) > n else "") if names else "(none)"


def article(word: str) -> str:
    """``"an input"``, ``"a parameter"``."""
    return f"{'an' if word[:1].lower() in 'aeiou' else 'a'} {word}"


def one_line(text: str) -> str:
    """``text`` with every run of white space (newlines included) made one space."""
    return " ".join(str(text).split())
