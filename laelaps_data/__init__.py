"""The shipped scenarios and policies, and the one place that locates them.

The files live once, in the checkout's top-level folders ``scenarios/`` and ``policies/``.
pyproject.toml maps those folders onto the subpackages ``laelaps_data.scenarios`` and
``laelaps_data.policies`` (setuptools ``package-dir``, their files ``package-data``), so

* a wheel (``pip install .``) carries them inside this package:
  ``site-packages/laelaps_data/scenarios/ramp_up_10.toml``,
  ``site-packages/laelaps_data/policies/ramp_up_10.pt``;
* an editable install (``pip install -e .``, what ``make`` does) maps the same package
  names onto the checkout's folders, so edits to them take effect at once.

Both are found by one code path, :func:`importlib.resources.files` of the subpackage;
the helpers return real paths (Exudyn, fmpy and :mod:`tomllib` read files by name, and a
scenario's ``extends`` names a file beside it).

Why a package of its own rather than a module of :mod:`agent`: importing :mod:`agent`
loads torch, and the command line's parser, which lists the plant and controller
presets in its help, must stay free of it. This package imports the standard library
only; :mod:`agent.resources` re-exports its helpers for the learning layer.
"""

from __future__ import annotations

import atexit
import functools
import shutil
import tempfile
from importlib.resources import files
from importlib.resources.abc import Traversable
from pathlib import Path

__all__ = [
    "PRESET_FOLDERS", "checkout_root", "data_root", "policies_dir", "policy_path",
    "preset_names", "preset_path", "scenario_path", "scenarios_dir",
]

#: The folders of ``scenarios/`` that hold the presets ``--plant NAME`` and
#: ``--controller NAME`` (and ``gymnasium.make(..., plant=NAME)``) stand for.
PRESET_FOLDERS = {"plant": "plants", "controller": "controllers"}


@functools.cache
def _folder(name: str) -> Path:
    """The real folder of the data subpackage ``name`` (``"scenarios"``, ``"policies"``)."""
    package = f"{__name__}.{name}"
    try:
        found = files(package)
    except ModuleNotFoundError:
        raise FileNotFoundError(
            f"the shipped {name} are not installed ({package} cannot be imported): "
            "install the project with pip install . (in a checkout: pip install -e . "
            "or make)") from None
    return _real_folder(found, name)


def _real_folder(found: Traversable, name: str) -> Path:
    """``found`` as a folder of the file system.

    An installed wheel is unpacked, and an editable install points at the checkout, so
    ``found`` is a :class:`pathlib.Path` already. Package data inside a zip archive (a
    zip on ``sys.path``) is copied, the folder whole (a scenario's ``extends`` names a
    file beside it; :func:`importlib.resources.as_file` takes single files on Python
    3.11), into a temporary folder that lasts as long as the process.
    """
    if isinstance(found, Path):
        return found.resolve()
    target = _extraction_folder() / name
    _copy_tree(found, target)
    return target


@functools.cache
def _extraction_folder() -> Path:
    folder = Path(tempfile.mkdtemp(prefix="laelaps_data-"))
    atexit.register(shutil.rmtree, folder, ignore_errors=True)
    return folder


def _copy_tree(source: Traversable, target: Path) -> None:
    target.mkdir(parents=True, exist_ok=True)
    for entry in source.iterdir():
        if entry.is_dir():
            if entry.name != "__pycache__":
                _copy_tree(entry, target / entry.name)
        else:
            (target / entry.name).write_bytes(entry.read_bytes())


def scenarios_dir() -> Path:
    """The folder of the shipped scenarios (``scenarios/`` of a checkout).

    Returns
    -------
    Path
        An absolute path: the checkout's ``scenarios/`` under an editable install,
        ``site-packages/laelaps_data/scenarios`` under an installed wheel.

    Raises
    ------
    FileNotFoundError
        The data package is not installed (a checkout on ``sys.path`` that was never
        installed, or an editable install older than this package).
    """
    return _folder("scenarios")


def policies_dir() -> Path:
    """The folder of the shipped policies and their cards (``policies/`` of a checkout).

    Returns
    -------
    Path
        An absolute path, beside :func:`scenarios_dir`.

    Raises
    ------
    FileNotFoundError
        The data package is not installed.
    """
    return _folder("policies")


def data_root() -> Path:
    """The folder that holds ``scenarios/`` and ``policies/``.

    Names such as ``"scenarios/ramp_up_10.toml"`` (what the documentation and the
    command line's messages quote) are relative to it.

    Returns
    -------
    Path
        The checkout's root under an editable install, ``site-packages/laelaps_data``
        under an installed wheel.

    Raises
    ------
    FileNotFoundError
        The data package is not installed, or its two folders are not side by side.
    """
    root = scenarios_dir().parent
    if policies_dir().parent != root:
        raise FileNotFoundError(f"the shipped scenarios ({scenarios_dir()}) and policies "
                                f"({policies_dir()}) are not in one folder")
    return root


def checkout_root() -> Path | None:
    """The source checkout whose ``scenarios/`` and ``policies/`` are the shipped ones.

    What writes the shipped files (``laelaps results --cards``) writes there; an
    installed wheel's copies are not the project's sources.

    Returns
    -------
    Path or None
        The checkout's root (the folder with ``pyproject.toml`` beside the two data
        folders) under an editable install, None under an installed wheel.
    """
    root = data_root()
    return root if (root / "pyproject.toml").is_file() else None


def _shipped(folder: Path, name: str, suffix: str, what: str) -> Path:
    relative = Path(name)
    if relative.is_absolute() or ".." in relative.parts or not relative.parts:
        raise ValueError(f"{what} name must be a relative name inside {folder.name}/, "
                         f"got {name!r}")
    path = folder / (name if name.endswith(suffix) else name + suffix)
    if not path.is_file():
        raise FileNotFoundError(f"no shipped {what} {name!r}: {path} does not exist")
    return path


def scenario_path(name: str) -> Path:
    """The shipped scenario file of a name.

    Parameters
    ----------
    name : str
        The file's stem inside ``scenarios/``, e.g. ``"ramp_up_10"``, or a path below it,
        e.g. ``"plants/minimal"`` for a plant preset (a ``.toml`` suffix may be given).

    Returns
    -------
    Path
        The absolute path of ``scenarios/<name>.toml``.

    Raises
    ------
    FileNotFoundError
        No such shipped scenario.
    ValueError
        A name that is absolute or leaves the folder.
    """
    return _shipped(scenarios_dir(), name, ".toml", "scenario")


def policy_path(name: str) -> Path:
    """The shipped policy file of a name.

    Parameters
    ----------
    name : str
        The file's stem inside ``policies/``, e.g. ``"ramp_up_10"`` (a ``.pt`` suffix may
        be given). Its card is the same stem with ``.toml``.

    Returns
    -------
    Path
        The absolute path of ``policies/<name>.pt``.

    Raises
    ------
    FileNotFoundError
        No such shipped policy.
    ValueError
        A name that is absolute or leaves the folder.
    """
    return _shipped(policies_dir(), name, ".pt", "policy")


def _preset_folder(kind: str) -> Path:
    if kind not in PRESET_FOLDERS:
        raise ValueError(f"preset kind must be one of {', '.join(PRESET_FOLDERS)}, "
                         f"got {kind!r}")
    return scenarios_dir() / PRESET_FOLDERS[kind]


def preset_names(kind: str) -> list[str]:
    """The shipped presets of a kind.

    Parameters
    ----------
    kind : {"plant", "controller"}
        The component the presets change.

    Returns
    -------
    list of str
        The stems of ``scenarios/plants/*.toml`` (or ``controllers/``), sorted.

    Raises
    ------
    ValueError
        An unknown kind.
    """
    return sorted(p.stem for p in _preset_folder(kind).glob("*.toml"))


def preset_path(kind: str, name: str) -> Path:
    """The file of a shipped preset.

    Parameters
    ----------
    kind : {"plant", "controller"}
        The component the preset changes.
    name : str
        The preset's name, e.g. ``"minimal"``.

    Returns
    -------
    Path
        The absolute path of ``scenarios/plants/<name>.toml`` (or ``controllers/``).

    Raises
    ------
    FileNotFoundError
        No such preset.
    ValueError
        An unknown kind, or a name that is not a plain name.
    """
    folder = _preset_folder(kind)
    if not name or Path(name).name != name:
        raise ValueError(f"a {kind} preset name must be a plain name, got {name!r}")
    return _shipped(scenarios_dir(), f"{folder.name}/{name}", ".toml", f"{kind} preset")
