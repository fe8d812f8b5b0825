"""Where the shipped scenarios and policies are: the one place that locates them.

Today both resolve in the source tree (``scenarios/``, ``policies/`` beside the
packages); every user (:data:`agent.env.DEFAULT_SCENARIO`, the gymnasium registration)
goes through these helpers, so that packaging the files changes this module alone.
"""

from __future__ import annotations

from pathlib import Path

#: The folder that holds ``scenarios/`` and ``policies/``.
ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"
POLICIES = ROOT / "policies"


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
    return _shipped(SCENARIOS, name, ".toml", "scenario")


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
    return _shipped(POLICIES, name, ".pt", "policy")
