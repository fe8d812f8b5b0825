"""Composing a scenario's TOML data: its ``extends`` bases and the overlays, merged key
by key, with :data:`~cosim.scenario.sources.Sources` saying which file wrote each key."""

from __future__ import annotations

import copy
import os
import re
import tomllib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from .model import ScenarioError
from .sources import Sources, every_node
from .text import describe

Overlay = str | os.PathLike | Mapping[str, Any]
"""An overlay of :func:`read_scenario`: a TOML file's path, or a table given directly."""

TOO_DEEP = "tables or arrays nested too deeply; expected a scenario of a few levels"

_TOML_AT = re.compile(r"\s*\(at line (\d+), column (\d+)\)\s*\Z")


def compose_scenario(path: str | Path, overlays: Sequence[Overlay] = ()) -> dict[str, Any]:
    """The TOML data of a scenario file with its bases and ``overlays`` merged in.

    A file's top-level ``extends`` (a path relative to that file, or an array of such
    paths) names the files it starts from: each is composed first (its own ``extends``
    before it), in order, then the file is merged over them; the overlays are composed
    the same way and merged over the result, in order. Merging goes key by key: a table
    (inline ones such as ``options = {...}`` included) merges into the table it
    meets, any other value (a number, string, array, an array of tables such as
    ``[[connect]]``) replaces what was there. A component table with ``fmu`` meeting
    one with ``type`` (or the reverse) replaces it wholly. The result has no ``extends``;
    relative FMU paths in it are made absolute against the folder of the file that
    wrote them (those of a table given directly start at ``path``'s folder).

    Parameters
    ----------
    path : str or Path
        The scenario file.
    overlays : sequence of path or mapping
        Files, or tables given directly, merged over the scenario in order.

    Raises
    ------
    ScenarioError
        One line: a file that cannot be read or parsed, a non-string ``extends``, a
        missing base (naming the file that asked for it), a cycle (naming the chain), or
        tables nested too deeply.
    """
    return compose(Path(path), overlays)[0]


def compose(path: Path, overlays: Sequence[Overlay]) -> tuple[dict[str, Any], Sources]:
    """:func:`compose_scenario`'s data, and where each of its keys was written."""
    if isinstance(overlays, str | os.PathLike | Mapping):
        overlays = (overlays,)      # one overlay, not a sequence of characters or keys
    try:
        data, sources = _resolve(path, (), top=True)
        for overlay in overlays:
            if isinstance(overlay, Mapping):
                over: dict[str, Any] = copy.deepcopy(dict(overlay))
                if "extends" in over:
                    raise ScenarioError(path, "extends", "is in an overlay table given "
                                        "directly; expected it in an overlay file")
                _merge(data, sources, over, {}, ())
            else:
                over_path = Path(overlay)
                over, over_sources = _resolve(over_path, (), top=False)
                _merge(data, sources, over, over_sources, ())
    except RecursionError:
        raise ScenarioError(path, None, TOO_DEEP) from None
    return data, sources


def _resolve(path: Path, chain: tuple[Path, ...], top: bool) -> tuple[dict[str, Any], Sources]:
    """``path``'s data over its bases; ``chain``: the files that led here, for cycles."""
    here = path.resolve()
    data = load_toml(path)
    bases = _extends_paths(path, data.pop("extends", None))
    out: dict[str, Any] = {}
    sources: Sources = {}
    for key, base in bases:
        if base in chain or base == here:
            names = [_short(p, chain[0] if chain else here) for p in (*chain, here, base)]
            raise ScenarioError(path, key, f"extends form a cycle: {' -> '.join(names)}; "
                                "expected bases that do not extend their own extenders")
        if not base.exists():
            raise ScenarioError(path, key, f"no such file {str(base)!r}; expected a scenario "
                                "TOML file (relative paths start at this file's folder)")
        base_data, base_sources = _resolve(base, (*chain, here), top=False)
        _merge(out, sources, base_data, base_sources, ())
    _absolute_fmus(data, here.parent)
    _merge(out, sources, data, {} if top else every_node(data, here), ())
    return out, sources


def _extends_paths(path: Path, value: Any) -> list[tuple[str, Path]]:
    """``extends`` as (key, absolute path) pairs; a value of the wrong kind is an error."""
    if value is None:
        return []
    items = [("extends", value)] if isinstance(value, str) else (
        [(f"extends[{i}]", v) for i, v in enumerate(value)] if isinstance(value, list) else None)
    if items is None:
        raise ScenarioError(path, "extends", f"got {describe(value)}, expected the path of a "
                            "scenario file to start from, or an array of such paths")
    folder = path.resolve().parent
    out = []
    for key, text in items:
        if not isinstance(text, str) or not text.strip():
            raise ScenarioError(path, key, f"got {describe(text)}, expected the path of a "
                                "scenario file (relative to this file's folder)")
        out.append((key, (folder / Path(text).expanduser()).resolve()))
    return out


def _absolute_fmus(data: dict[str, Any], folder: Path) -> None:
    """Make the relative ``fmu`` paths of ``data``'s components absolute, against ``folder``."""
    comps = data.get("components")
    if not isinstance(comps, dict):
        return
    for spec in comps.values():
        if isinstance(spec, dict) and isinstance(spec.get("fmu"), str) and spec["fmu"].strip():
            spec["fmu"] = str((folder / Path(spec["fmu"]).expanduser()).resolve())


def _merge(base: dict[str, Any], base_sources: Sources, over: dict[str, Any],
           over_sources: Sources, prefix: tuple[str, ...]) -> None:
    """Merge ``over`` into ``base`` in place, key by key, and their sources likewise."""
    for key, value in over.items():
        p = (*prefix, key)
        old = base.get(key)
        if isinstance(old, dict) and isinstance(value, dict) and not _switches_kind(p, old, value):
            _merge(old, base_sources, value, over_sources, p)
            if base_sources.get(p) != over_sources.get(p):
                base_sources[p] = None
            continue
        n = len(p)
        for q in [q for q in base_sources if q[:n] == p]:
            del base_sources[q]
        base_sources.update((q, s) for q, s in over_sources.items() if q[:n] == p)
        base[key] = value


def _switches_kind(path: tuple[str, ...], old: dict[str, Any], new: dict[str, Any]) -> bool:
    """Whether a component table goes from ``type`` to ``fmu`` or back (then it replaces)."""
    return (len(path) == 2 and path[0] == "components"
            and (("fmu" in new and "type" in old) or ("type" in new and "fmu" in old)))


def _short(path: Path, start: Path) -> str:
    """``path`` relative to ``start``'s folder, for a chain of files in a message."""
    try:
        return os.path.relpath(path, start.parent)
    except ValueError:  # pragma: no cover - another drive on Windows
        return str(path)


def load_toml(path: Path) -> dict[str, Any]:
    """The TOML data of one file; a ScenarioError (with the line) if it cannot be read.

    An ``.ssp`` file (an SSP 1.0 system of FMUs) gives the same data, read by
    :func:`cosim.ssp.ssp_to_data`."""
    if path.suffix.lower() == ".ssp" and path.is_file():
        from ..ssp import SspError, ssp_to_data

        try:
            return ssp_to_data(path)
        except SspError as exc:
            raise ScenarioError(path, None, str(exc).removeprefix(f"{path}: ")) from None
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise ScenarioError(path, None, "no such file; expected a scenario TOML file") from None
    except IsADirectoryError:
        raise ScenarioError(path, None, "is a folder; expected a scenario TOML file") from None
    except OSError as exc:
        raise ScenarioError(path, None, f"cannot be read ({exc.strerror})") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        raise ScenarioError(path, f"line {line}", "is not UTF-8 text; expected a TOML file"
                            ) from None
    try:
        return tomllib.loads(text)
    except RecursionError:
        raise ScenarioError(path, None, TOO_DEEP) from None
    except tomllib.TOMLDecodeError as exc:
        msg = str(exc)
        m = _TOML_AT.search(msg)
        if m:
            line, msg = m.group(1), msg[: m.start()] + f" (column {m.group(2)})"
        else:
            line = str(text.count("\n") + 1)
            msg = msg.replace("(at end of document)", "(at the end of the file)")
        raise ScenarioError(path, f"line {line}", f"TOML syntax error: {msg}") from None
