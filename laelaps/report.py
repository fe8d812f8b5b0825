"""One page per result folder: ``report.html``, to look at rather than read.

:func:`write_report` builds the page from the files in the folder alone, so it remakes
the page of an old folder too (``laelaps report RUN``). The page is self-contained (no
network, every figure embedded as a base64 PNG) and holds

* a run folder (``summary.json``, ``scenario.toml``): the summary table, the resolved
  scenario and every PNG of the folder;
* an evaluation folder (``evaluation.json``): the summary table, the evaluation's
  settings, one row per episode (seed, start, outcome and reason, distance, drift,
  simulated time) and the figures;
* a training folder (``progress.csv``, ``config.json``): the training curves (drawn into
  the folder as ``training-curves.png``, :func:`laelaps.figures.training_curves`), the
  last logged row and the configuration.
"""

from __future__ import annotations

import base64
import csv
import datetime as _dt
import html
import json
import math
import os
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from cosim.files import write_atomic

from .options import CliError

REPORT_NAME = "report.html"
TRAINING_CURVES = "training-curves.png"
UNITS = {"distance": "m", "drift": "m", "max_roll": "rad", "max_pitch": "rad",
         "max_yaw": "rad", "max_torque": "N.m", "sim_time": "s", "wall_time": "s",
         "realtime_factor": "simulated s per wall s", "time_limit": "s", "start_jitter": "s"}
EPISODE_COLUMNS = (("seed", "seed", ""), ("start_steps", "start", "master steps"),
                   ("success", "outcome", ""), ("reason", "reason", ""),
                   ("distance", "distance", "m"), ("drift", "drift", "m"),
                   ("sim_time", "time", "s"))
SETTING_KEYS = ("policy_label", "scenario", "overlays", "settings", "time_limit",
                "start_jitter", "all_starts")
STYLE = """
body { font-family: sans-serif; margin: 1.5em auto; max-width: 70em; color: #222; }
h1 { font-size: 1.5em; } h2 { font-size: 1.2em; margin-top: 1.6em; }
table { border-collapse: collapse; margin: 0.5em 0; }
th, td { border: 1px solid #ccc; padding: 0.2em 0.6em; text-align: left; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
tr.fail td { background: #fdecec; } tr.ok td { background: #ecf8ec; }
pre { background: #f6f6f6; padding: 0.8em; overflow-x: auto; font-size: 0.85em; }
figure { margin: 1em 0; } figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption { font-size: 0.85em; color: #555; }
"""


# ---------------------------------------------------------------------- reading the folder
def folder_kind(folder: Path) -> str:
    """``"evaluation"``, ``"training"`` or ``"run"``: what wrote ``folder``.

    Raises
    ------
    CliError
        When ``folder`` is no folder, or holds none of ``evaluation.json``,
        ``progress.csv``, ``config.json`` and ``summary.json``.
    """
    if not folder.is_dir():
        raise CliError(f"{folder}: no such folder (expected a run, evaluation or training "
                       "folder)")
    if (folder / "evaluation.json").is_file():
        return "evaluation"
    if (folder / "progress.csv").is_file() or (folder / "config.json").is_file():
        return "training"
    if (folder / "summary.json").is_file():
        return "run"
    raise CliError(f"{folder}: not a result folder (no summary.json, evaluation.json or "
                   "progress.csv)")


def _json(path: Path) -> Any:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise CliError(f"{path}: unreadable ({exc})") from None


def _figures(folder: Path) -> list[Path]:
    """Every PNG of ``folder``: the robot pictures first, then by name."""
    return sorted(folder.glob("*.png"), key=lambda p: (not p.name.startswith("robot-"),
                                                       p.name))


# ---------------------------------------------------------------------- HTML pieces
def _esc(value: Any) -> str:
    return html.escape(str(value), quote=True)


def _value(value: Any) -> tuple[str, bool]:
    """A value as HTML, and whether it is a number (right-aligned)."""
    if value is None:
        return "&ndash;", False
    if isinstance(value, bool):
        return ("yes" if value else "no"), False
    if isinstance(value, int):
        return _esc(value), True
    if isinstance(value, float):
        return (_esc(f"{value:.4g}") if math.isfinite(value) else _esc(value)), True
    if isinstance(value, list | tuple) and all(isinstance(v, int | float) and
                                               not isinstance(v, bool) for v in value):
        return " &ndash; ".join(_value(v)[0] for v in value), True
    if isinstance(value, list | tuple):
        return _esc(", ".join(str(v) for v in value)) or "&ndash;", False
    if isinstance(value, Mapping):
        return f"<pre>{_esc(json.dumps(value, indent=2))}</pre>" if value else "&ndash;", False
    return _esc(value), False


def _cell(value: Any) -> str:
    text, number = _value(value)
    return f'<td class="num">{text}</td>' if number else f"<td>{text}</td>"


def _table(rows: Iterable[tuple[str, Any, str]], what: str = "quantity") -> str:
    """A table of name (headed ``what``), value and unit rows."""
    body = "".join(f"<tr><th>{_esc(name)}</th>{_cell(value)}<td>{_esc(unit)}</td></tr>"
                   for name, value, unit in rows)
    return (f"<table><tr><th>{_esc(what)}</th><th>value</th><th>unit</th></tr>{body}"
            "</table>")


def _summary_table(summary: Mapping[str, Any]) -> str:
    return _table((key, value, UNITS.get(key, "")) for key, value in summary.items())


def _episode_table(episodes: Sequence[Mapping[str, Any]]) -> str:
    head = "".join(f"<th>{_esc(title)}{f' [{unit}]' if unit else ''}</th>"
                   for _, title, unit in EPISODE_COLUMNS)
    rows = []
    for e in episodes:
        cells = []
        for key, _, _ in EPISODE_COLUMNS:
            value = e.get(key)
            if key == "success":
                value = "success" if value else "failure"
            cells.append(_cell(value))
        rows.append(f'<tr class="{"ok" if e.get("success") else "fail"}">{"".join(cells)}'
                    "</tr>")
    return f"<table><tr>{head}</tr>{''.join(rows)}</table>"


def _figure_html(path: Path) -> str:
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    return (f'<figure><img src="data:image/png;base64,{data}" alt="{_esc(path.name)}">'
            f"<figcaption>{_esc(path.name)}</figcaption></figure>")


def _pre(text: str) -> str:
    return f"<pre>{_esc(text)}</pre>"


# ---------------------------------------------------------------------- the sections
def _run_sections(folder: Path) -> list[tuple[str, str]]:
    summary = _json(folder / "summary.json")
    sections = [("Summary", _summary_table(summary))]
    scenario = folder / "scenario.toml"
    if scenario.is_file():
        sections.append(("Scenario (resolved)", _pre(scenario.read_text())))
    return sections


def _evaluation_sections(folder: Path) -> list[tuple[str, str]]:
    report = _json(folder / "evaluation.json")
    summary_file = folder / "summary.json"
    summary = _json(summary_file) if summary_file.is_file() else {
        k: report.get(k) for k in ("episodes", "success_rate", "success_interval",
                                   "mean_distance")}
    settings = _table(((k, report.get(k), UNITS.get(k, "")) for k in SETTING_KEYS
                       if k in report), "setting")
    episodes = report.get("episode") or []
    return [("Summary", _summary_table(summary)), ("Evaluation", settings),
            (f"Episodes ({len(episodes)})", _episode_table(episodes))]


def _training_sections(folder: Path) -> list[tuple[str, str]]:
    from .figures import training_curves

    sections = []
    progress = folder / "progress.csv"
    if progress.is_file():
        try:
            training_curves(progress, folder / TRAINING_CURVES, folder.name)
        except CliError as exc:
            sections.append(("Training curves", f"<p>{_esc(exc)}</p>"))
        with progress.open(newline="") as fh:
            rows = list(csv.DictReader(fh))
        if rows:
            last = {k: _number(v) for k, v in rows[-1].items()}
            sections.insert(0, (f"Last logged row (of {len(rows)})",
                                _table(((k, v, "") for k, v in last.items()), "column")))
    for name, title in (("config.json", "Configuration"), ("settings.json", "Settings")):
        if (folder / name).is_file():
            sections.append((title, _pre(json.dumps(_json(folder / name), indent=2))))
    return sections


def _number(text: str | None) -> Any:
    if text in (None, ""):
        return None
    try:
        value = float(text)
    except ValueError:
        return text
    return int(value) if value.is_integer() and "." not in text else value


# ---------------------------------------------------------------------- the page
def write_report(folder: str | os.PathLike) -> Path:
    """Write ``folder``/report.html from the files in ``folder``; return its path.

    Parameters
    ----------
    folder : path
        A run folder (``laelaps run``), an evaluation folder (``laelaps evaluate``) or a
        training folder (``laelaps train``).

    Returns
    -------
    Path
        The page written.

    Raises
    ------
    CliError
        When ``folder`` is not such a folder or a file of it is unreadable.
    """
    folder = Path(folder)
    kind = folder_kind(folder)
    sections = {"run": _run_sections, "evaluation": _evaluation_sections,
                "training": _training_sections}[kind](folder)
    figures = _figures(folder)
    if figures:
        sections.append(("Figures", "".join(_figure_html(p) for p in figures)))
    when = _dt.datetime.now().isoformat(timespec="seconds")
    body = "".join(f"<h2>{_esc(title)}</h2>\n{content}\n" for title, content in sections)
    page = (f'<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
            f"<title>{_esc(folder.name)}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n"
            f"<h1>{_esc(folder.name)}</h1>\n<p>{_esc(kind)} folder {_esc(folder.resolve())}"
            f"; page written by laelaps on {_esc(when)}</p>\n{body}</body>\n</html>\n")
    return write_atomic(folder / REPORT_NAME, page)
