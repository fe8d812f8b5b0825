"""Pieces the ``laelaps`` commands share: the one-line error, and the options that several
commands take (``--episodes``, ``--set``, ``--plant``, ``--controller``, ``--out``).

Imports nothing heavy (no torch, no Exudyn), so building the parser stays fast; the
presets are found by :mod:`laelaps_data`, which imports the standard library only.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import laelaps_data

DEFAULT_OUT = "runs"

PRESETS = {kind: f"scenarios/{folder}" for kind, folder in laelaps_data.PRESET_FOLDERS.items()}
"""Where ``--plant NAME`` and ``--controller NAME`` find ``NAME.toml``, below
:func:`laelaps_data.data_root` (the checkout's root, or the installed package)."""


class CliError(Exception):
    """An expected failure of a command, reported as one line without a traceback."""


#: ``--episodes all``: one episode from each start the task's start jitter can draw.
ALL = "all"


def episodes_arg(text: str) -> int | str:
    """``--episodes``: a whole number, or ``all`` (one episode from each distinct start)."""
    if text.strip().lower() == ALL:
        return ALL
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected a whole number or 'all', got {text!r}") from None


def setting_arg(text: str) -> tuple[str, Any]:
    """``--set COMPONENT.NAME=VALUE``: the name and the value (read as TOML, else a string)."""
    from cosim.errors import ConfigurationError
    from cosim.scenario import parse_setting

    try:
        return parse_setting(text)
    except ConfigurationError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def add_settings_option(parser: argparse.ArgumentParser) -> None:
    """``--set``, repeatable: change a scenario component's option or parameter."""
    parser.add_argument("--set", dest="settings", action="append", type=setting_arg,
                        default=[], metavar="COMPONENT.NAME=VALUE",
                        help="change one option (a constructor keyword) or parameter of a "
                             "scenario component, repeatable: e.g. plant.rolling_toes=true, "
                             "controller.pid.d=20")
    add_preset_options(parser)


def add_preset_options(parser: argparse.ArgumentParser) -> None:
    """``--plant`` and ``--controller``: swap a scenario's plant or controller."""
    plants = ", ".join(preset_names("plant")) or "none"
    controllers = ", ".join(preset_names("controller")) or "none"
    parser.add_argument("--plant", metavar="NAME|FILE.toml|FILE.fmu", default=None,
                        help=f"swap the scenario's plant: a preset of scenarios/plants ({plants}), "
                             "an overlay file merged key by key (the task's terrain options "
                             "stay), or an FMU that replaces the plant component wholly")
    parser.add_argument("--controller", metavar="NAME|FILE.toml", default=None,
                        help="change the scenario's controller: a preset of "
                             f"scenarios/controllers ({controllers}) or an overlay file, "
                             "merged key by key")


def preset_names(kind: str) -> list[str]:
    """The shipped preset names of ``kind`` (``"plant"`` or ``"controller"``), sorted."""
    return laelaps_data.preset_names(kind)


def preset_overlay(kind: str, name: str) -> str | dict[str, Any]:
    """The overlay that ``--plant NAME`` or ``--controller NAME`` stands for.

    Parameters
    ----------
    kind : {"plant", "controller"}
        The component the overlay changes (its name in the scenario).
    name : str
        A preset name (``scenarios/plants/NAME.toml``, :func:`laelaps_data.preset_path`),
        an overlay file ``FILE.toml`` or an FMU ``FILE.fmu``.

    Returns
    -------
    str or dict
        The absolute path of the overlay file, or for an FMU the table
        ``{"components": {kind: {"fmu": absolute path}}}``, which replaces the component
        wholly (its connections stay those of the scenario).

    Raises
    ------
    CliError
        For an unknown preset name (listing the known ones) or a missing file.
    """
    option = f"--{kind}"
    text = name.strip()
    suffix = Path(text).suffix.lower()
    if suffix in (".toml", ".fmu") or "/" in text or "\\" in text:
        path = Path(text).expanduser()
        if not path.is_file():
            raise CliError(f"{option} {name}: no such file; expected a preset name or an "
                           "existing .toml overlay or .fmu file")
        if suffix == ".fmu":
            return {"components": {kind: {"fmu": str(path.resolve())}}}
        return str(path.resolve())
    names = preset_names(kind)
    if text not in names:
        folder = laelaps_data.scenarios_dir() / laelaps_data.PRESET_FOLDERS[kind]
        raise CliError(f"{option} {name}: no such preset; expected one of: "
                       f"{', '.join(names) or '(none)'} (files in {folder}), "
                       "or a FILE.toml or FILE.fmu")
    return str(laelaps_data.preset_path(kind, text))


def overlays_of(args: argparse.Namespace) -> tuple[str | dict[str, Any], ...]:
    """The overlays of ``--plant`` and ``--controller`` (in that order), for
    :func:`cosim.scenario.read_scenario`."""
    return tuple(preset_overlay(kind, value) for kind in ("plant", "controller")
                 if (value := getattr(args, kind, None)) is not None)


def settings_of(args: argparse.Namespace) -> dict[str, Any]:
    """The ``--set`` pairs as a dict; a name given twice is refused."""
    out: dict[str, Any] = {}
    for name, value in getattr(args, "settings", []) or []:
        if name in out:
            raise CliError(f"--set {name}: given twice ({out[name]!r} and {value!r})")
        out[name] = value
    return out


def seconds_arg(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of seconds, got {text!r}") from None
    return value


def add_run_options(parser: argparse.ArgumentParser) -> None:
    """Options shared by ``run`` and ``demo``."""
    parser.add_argument("--out", metavar="DIR", default=DEFAULT_OUT,
                        help=f"folder that receives the result folder (default: {DEFAULT_OUT}/)")
    parser.add_argument("--stop-time", metavar="T", type=seconds_arg, default=None,
                        help="stop at T s instead of the scenario's stop_time")
    parser.add_argument("--no-progress", action="store_true",
                        help="never show the progress bar")




def one_line(text: str) -> str:
    """``text`` with its whitespace runs (newlines too) as single spaces."""
    return " ".join(text.split())


def add_policy_task_arguments(parser: argparse.ArgumentParser) -> None:
    """POLICY, [SCENARIO], ``--time-limit`` and ``--start-jitter``: what every command that
    runs a policy's episodes takes (``evaluate``, ``sweep``)."""
    parser.add_argument("policy", metavar="POLICY",
                        help="trained actor (.pt), or 'baseline' for fixed ellipse centres")
    parser.add_argument("scenario", metavar="SCENARIO", nargs="?", default=None,
                        help="scenario file of the task (TOML; default: the task named in "
                             "the policy's card)")
    parser.add_argument("--time-limit", type=float, default=None,
                        help="episode time limit, s (default: the scenario's [task] "
                             "time_limit, else 30)")
    parser.add_argument("--start-jitter", type=float, default=0.21, metavar="S",
                        help="seeded random start, 0..S s of neutral trotting before each "
                             "episode (default 0.21 s, one gait cycle; 0: identical starts)")


def add_backend_options(parser: argparse.ArgumentParser) -> None:
    """``--workers``, ``--ray``, ``--out`` and ``--no-progress`` of the commands that run
    many seeded episodes as one job list (``laelaps sweep``, ``laelaps robustness``)."""
    parser.add_argument("--workers", type=int, default=1, metavar="N",
                        help="processes of the local pool, or CPUs of the local Ray "
                             "cluster (default 1); the tables are the same for any number")
    parser.add_argument("--ray", nargs="?", const="local", default=None, metavar="ADDRESS",
                        help="run the episodes as Ray tasks: on a local cluster started "
                             "for the run (--ray alone), or on the cluster at ADDRESS "
                             "(--ray=auto, --ray=ray://host:10001); needs pip install .[ray]")
    parser.add_argument("--out", metavar="DIR", default="runs",
                        help="folder that receives the result folder (default: runs/)")
    parser.add_argument("--no-progress", action="store_true",
                        help="no progress on stderr")
