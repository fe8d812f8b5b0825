"""The ``laelaps`` command line: ``laelaps run SCENARIO``, ``laelaps demo``, ...

Each subcommand is one :func:`register` call: a name, a help line, a function adding
its arguments, and its handler as an import path ``"module:function"`` imported only
when the subcommand runs (so ``laelaps run`` never imports torch). A handler takes the
parsed arguments and returns the exit code; the last line it prints to stdout is the
path of its result folder.

Every expected failure (a bad scenario, a failed step, a missing file) prints
``laelaps: error: <one line>`` to stderr and exits with code 2, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

PROG = "laelaps"
EXIT_ERROR = 2
EXIT_INTERRUPTED = 130
ROOT = Path(__file__).resolve().parent.parent  # the repository / package root
DEMO_SCENARIO = "scenarios/ramp_up_10_open_loop.toml"
DEMO_FALLBACK = "scenarios/controller_servo.toml"  # while DEMO_SCENARIO does not exist
DEFAULT_OUT = "runs"
PRESETS = {"plant": "scenarios/plants", "controller": "scenarios/controllers"}
"""Where ``--plant NAME`` and ``--controller NAME`` find ``NAME.toml``, under ROOT."""


class CliError(Exception):
    """An expected failure of a command, reported as one line without a traceback."""


@dataclass(frozen=True)
class Command:
    """One subcommand: its help line, how it adds its arguments, and its handler."""

    help: str
    add_arguments: Callable[[argparse.ArgumentParser], None]
    handler: str  # "module:function", imported when the command runs


COMMANDS: dict[str, Command] = {}


def register(name: str, help: str, add_arguments: Callable[[argparse.ArgumentParser], None],
             handler: str) -> None:
    """Add the subcommand ``name``; ``handler`` is ``"module:function(args) -> int"``."""
    COMMANDS[name] = Command(help, add_arguments, handler)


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


def preset_names(kind: str, root: Path = ROOT) -> list[str]:
    """The preset names of ``kind`` (``"plant"`` or ``"controller"``), sorted."""
    return sorted(p.stem for p in (root / PRESETS[kind]).glob("*.toml"))


def preset_overlay(kind: str, name: str, root: Path = ROOT) -> str | dict[str, Any]:
    """The overlay that ``--plant NAME`` or ``--controller NAME`` stands for.

    Parameters
    ----------
    kind : {"plant", "controller"}
        The component the overlay changes (its name in the scenario).
    name : str
        A preset name (``root/scenarios/plants/NAME.toml``), an overlay file
        ``FILE.toml`` or an FMU ``FILE.fmu``.
    root : Path
        The project folder holding the presets.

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
    names = preset_names(kind, root)
    if text not in names:
        raise CliError(f"{option} {name}: no such preset; expected one of: "
                       f"{', '.join(names) or '(none)'} (files in {root / PRESETS[kind]}), "
                       "or a FILE.toml or FILE.fmu")
    return str((root / PRESETS[kind] / f"{text}.toml").resolve())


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


# ---------------------------------------------------------------------- run / demo
def _seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of seconds, got {text!r}") from None
    return value


def add_run_options(parser: argparse.ArgumentParser) -> None:
    """Options shared by ``run`` and ``demo``."""
    parser.add_argument("--out", metavar="DIR", default=DEFAULT_OUT,
                        help=f"folder that receives the result folder (default: {DEFAULT_OUT}/)")
    parser.add_argument("--stop-time", metavar="T", type=_seconds, default=None,
                        help="stop at T s instead of the scenario's stop_time")
    parser.add_argument("--no-progress", action="store_true",
                        help="never show the progress bar")


def _add_run_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scenario", metavar="SCENARIO", help="scenario file (TOML)")
    add_run_options(parser)
    add_settings_option(parser)


def demo_scenario(root: Path = ROOT) -> Path:
    """The demo's scenario file: DEMO_SCENARIO, or DEMO_FALLBACK while it does not exist."""
    for candidate in (DEMO_SCENARIO, DEMO_FALLBACK):
        path = root / candidate
        if path.is_file():
            return path
    raise CliError(f"no demo scenario: neither {root / DEMO_SCENARIO} nor "
                   f"{root / DEMO_FALLBACK} exists")


def run_command(args: argparse.Namespace) -> int:
    """``laelaps run SCENARIO``: run a scenario file and write its result folder."""
    return run_scenario(Path(args.scenario), Path(args.out), args.stop_time,
                        progress=not args.no_progress, settings=settings_of(args),
                        overlays=overlays_of(args))


DEMO_POLICY = "policies/ramp_up_10.pt"
DEMO_TASK = "scenarios/ramp_up_10.toml"
DEMO_TIME_LIMIT = 30.0  # s of simulated time for the demo episode


def demo_command(args: argparse.Namespace) -> int:
    """``laelaps demo``: the shipped up-ramp policy climbing, else the open-loop trot.

    With DEMO_POLICY shipped, one evaluation episode of it on its 10 deg up-ramp task
    DEMO_TASK, on the reduced Exudyn plant (``--plant minimal`` for the faster
    minimal-coordinate plant), and its figures; ``--open-loop`` (or no policy) runs
    DEMO_SCENARIO.
    """
    policy = ROOT / DEMO_POLICY
    if policy.is_file() and not args.open_loop and args.stop_time is None:
        from .figures import episode_figures
        from .training import run_evaluation

        plant = args.plant or "exudyn"
        print(f"demo: the shipped policy {DEMO_POLICY} on {DEMO_TASK}, {plant} plant (one "
              f"episode, up to {DEMO_TIME_LIMIT:g} s simulated; --plant minimal is faster, "
              f"--open-loop runs the open-loop trot)", flush=True)
        folder, report = run_evaluation(str(policy), ROOT / DEMO_TASK, episodes=1,
                                        time_limit=DEMO_TIME_LIMIT, start_jitter=0.0,
                                        out=Path(args.out),
                                        overlays=(preset_overlay("plant", plant),))
        pictures = episode_figures({"learned policy": folder}, folder)
        ep = report["episode"][0]
        print(f"  reached the ramp's end: {ep['success']} ({ep['reason']}) at "
              f"{ep['sim_time']:.1f} s, distance {ep['distance']:.3f} m, drift "
              f"{ep['drift']:+.3f} m, max |yaw| {ep['max_yaw']:.3f} rad, max |torque| "
              f"{ep['max_torque']:.1f} N.m")
        print(f"  pictures: {', '.join(p.name for p in pictures)} in the folder below")
        print(folder.resolve())
        return 0
    return run_scenario(demo_scenario(), Path(args.out), args.stop_time,
                        progress=not args.no_progress)


def _add_demo_arguments(parser: argparse.ArgumentParser) -> None:
    add_run_options(parser)
    parser.add_argument("--open-loop", action="store_true",
                        help=f"run {DEMO_SCENARIO} even when a trained policy is shipped")
    parser.add_argument("--plant", metavar="NAME", default=None,
                        help="plant preset for the policy's episode (default exudyn; "
                             "minimal: the faster minimal-coordinate plant)")


def run_scenario(path: Path, out: Path, stop_time: float | None = None,
                 progress: bool = True, settings: dict[str, Any] | None = None,
                 overlays: Sequence[Any] = ()) -> int:
    """Load, run and save one scenario; print a short summary, then the result folder.

    Parameters
    ----------
    path : Path
        The scenario file.
    out : Path
        Folder in which the run's own result folder is created.
    stop_time : float, optional
        Overrides the scenario's stop time, s.
    progress : bool
        Show the progress bar on stderr (only once a run has lasted a few seconds).
    settings : dict, optional
        Component options or parameters changed from the file's (``--set``; see
        :meth:`cosim.scenario.Scenario.with_settings`); the result folder's scenario
        copy holds them.
    overlays : sequence, optional
        Overlay files or tables merged over the scenario before ``settings``
        (``--plant``, ``--controller``; :func:`cosim.scenario.read_scenario`); the
        result folder's scenario copy is the merged one.

    Returns
    -------
    int
        0 when the run completed, 2 when a step failed, 130 when interrupted (the result
        folder is written in every case once the scenario has loaded).
    """
    from cosim import CosimError
    from cosim.scenario import read_scenario

    from .progress import Progress
    from .results import RunOutcome, make_run_folder, write_results

    scenario = read_scenario(path, overlays).with_settings(settings or {})
    if stop_time is not None:
        scenario = scenario.with_stop_time(stop_time, key="--stop-time")
    if out.exists() and not out.is_dir():
        raise CliError(f"--out {out}: is a file, expected a folder")
    master = scenario.build()
    outcome = RunOutcome()
    bar = Progress(scenario.start_time, scenario.stop_time) if progress else None
    began = time.perf_counter()
    try:
        master.initialize(scenario.start_time, scenario.stop_time)
        every = max(1, min(100, scenario.n_steps // 100))
        master.run(scenario.stop_time,
                   callback=(lambda m: bar.update(m.time)) if bar else None,
                   callback_every=every)
    except CosimError as exc:
        outcome = RunOutcome("failed", _one_line(str(exc)))
    except KeyboardInterrupt:
        outcome = RunOutcome("interrupted", f"interrupted at t = {master.time:.6g} s")
    wall = time.perf_counter() - began
    if bar is not None:
        bar.close(master.time)
    try:
        folder = make_run_folder(out, scenario.name)
        summary = write_results(folder, scenario, master, master.recorder, wall, outcome)
    finally:
        master.terminate()
    _print_summary(scenario.name, summary)
    print(folder.resolve())
    if outcome.status == "failed":
        raise CliError(f"{scenario.path}: run stopped: {outcome.error} "
                       f"(partial results in {folder.resolve()})")
    return EXIT_INTERRUPTED if outcome.status == "interrupted" else 0


def _print_summary(name: str, summary: dict) -> None:
    def fmt(key: str, unit: str) -> str:
        value = summary.get(key)
        return "n/a" if value is None else f"{value:.4g} {unit}".rstrip()

    print(f"{name}: {summary['status']}, simulated {fmt('sim_time', 's')} in "
          f"{fmt('wall_time', 's')} ({fmt('realtime_factor', 'x real time')})")
    print(f"  distance {fmt('distance', 'm')}, drift {fmt('drift', 'm')}, max |roll| "
          f"{fmt('max_roll', 'rad')}, |pitch| {fmt('max_pitch', 'rad')}, |yaw| "
          f"{fmt('max_yaw', 'rad')}, max |torque| {fmt('max_torque', 'N.m')}")
    if summary.get("rigs"):
        from .rig_summary import format_rigs

        for line in format_rigs(summary["rigs"]):
            print(line)


register("run", "run a scenario file and write its result folder", _add_run_arguments,
         "laelaps.cli:run_command")
register("demo", f"the shipped policy climbing the 10 deg ramp (else {DEMO_SCENARIO})",
         _add_demo_arguments, "laelaps.cli:demo_command")

from . import figures as _figures  # noqa: E402,F401  (registers figures)
from . import reproduce as _reproduce  # noqa: E402,F401  (registers results)
from . import selection as _selection  # noqa: E402,F401  (registers select)
from . import training as _training  # noqa: E402,F401  (registers train and evaluate)


# ---------------------------------------------------------------------- main
def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every registered subcommand."""
    parser = argparse.ArgumentParser(
        prog=PROG, description="Laelaps II slope-trotting co-simulation.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name, command in COMMANDS.items():
        p = sub.add_parser(name, help=command.help, description=command.help)
        command.add_arguments(p)
        p.set_defaults(handler=command.handler)
    return parser


def _load_handler(path: str) -> Callable[[argparse.Namespace], int]:
    module, _, attr = path.partition(":")
    return getattr(importlib.import_module(module), attr)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``laelaps`` console script; returns the exit code."""
    args = build_parser().parse_args(argv)
    from cosim import CosimError

    previous = _interrupt_on_sigterm()
    try:
        return int(_load_handler(args.handler)(args) or 0)
    except (CliError, CosimError, OSError) as exc:
        print(f"{PROG}: error: {_describe(exc)}", file=sys.stderr)
        return EXIT_ERROR
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _raise_interrupt(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt


def _interrupt_on_sigterm() -> Any:
    """Let a SIGTERM (``kill``, a scheduler's stop) take the Ctrl-C path.

    A command then stops as on Ctrl-C: a training closes its evaluation process and keeps
    its last checkpoint, a run writes what it recorded, and the one-line "interrupted"
    replaces Python's silent death. Returns the handler it replaced (None off the main
    thread, where signals cannot be handled).
    """
    if threading.current_thread() is not threading.main_thread():
        return None
    return signal.signal(signal.SIGTERM, _raise_interrupt)


def _describe(exc: BaseException) -> str:
    if isinstance(exc, OSError) and exc.filename is not None:
        return _one_line(f"{exc.filename}: {exc.strerror or exc}")
    return _one_line(str(exc))


def _one_line(text: str) -> str:
    return " ".join(text.split())


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
