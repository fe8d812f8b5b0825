"""What an opened FMU holds and must free: its extracted files, library, instance, states.

:class:`Resources` is kept apart from the component so that a ``weakref.finalize`` can
free everything without keeping the component alive.
"""

from __future__ import annotations

import os
import shutil
import weakref
import zipfile
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .callbacks import log, unregister
from .calls import FmiCalls
from .errors import FmuError

if TYPE_CHECKING:  # pragma: no cover
    from .state import FmuState


class Resources:
    """The extracted files, the loaded library and instance, and the saved FMU states.

    Parameters
    ----------
    unzip_dir : str
        An empty folder to extract the FMU into (removed by :meth:`release`).
    label : str
        Names the FMU in messages (``"FMU 'x.fmu'"``).

    Attributes
    ----------
    calls : FmiCalls or None
        The loaded library's calls (None until :meth:`load` succeeds).
    instantiated, fatal, released : bool
        Whether the instance exists, has returned fatal, and everything was freed.
    token : int
        Routes the FMU's FMI 2 log messages to its sink (0: none).
    states : weakref.WeakSet of FmuState
        The saved states still alive, freed with the instance.
    """

    def __init__(self, unzip_dir: str, label: str) -> None:
        self.unzip_dir = unzip_dir
        self.label = label
        self.calls: FmiCalls | None = None
        self.instantiated = False
        self.fatal = False
        self.released = False
        self.token = 0
        self.states: weakref.WeakSet[FmuState] = weakref.WeakSet()

    def extract(self, path: Path) -> None:
        """Extract the FMU file ``path`` into :attr:`unzip_dir`."""
        from fmpy import extract

        try:
            extract(str(path), self.unzip_dir)
        except Exception as exc:  # noqa: BLE001 - zip members fmpy refuses
            raise FmuError(f"{self.label} cannot be extracted: {exc}") from None

    def load(self, calls_type: type[FmiCalls], md: Any, instance_name: str,
             path: Path) -> FmiCalls:
        """Load the extracted FMU's library for co-simulation; FmuError if it cannot be."""
        cwd = os.getcwd()  # fmpy changes into the binaries folder while loading
        try:
            self.calls = calls_type.load(guid=md.guid, unzipDirectory=self.unzip_dir,
                                         modelIdentifier=md.coSimulation.modelIdentifier,
                                         instanceName=instance_name)
        except AttributeError as exc:
            raise FmuError(f"{self.label}: its library lacks an FMI function ({exc})") from None
        except Exception as exc:  # noqa: BLE001 - fmpy raises plain Exceptions
            raise FmuError(f"{self.label}: cannot load its library for this platform: {exc} "
                           f"(binaries in the FMU: {binaries(path) or 'none'})") from None
        finally:
            os.chdir(cwd)
        return self.calls

    def free_state(self, pointer: Any) -> None:
        """Free a saved FMU state, where the instance still exists (best effort)."""
        if self.released or self.fatal or not self.instantiated or self.calls is None:
            return
        try:
            self.calls.free_state(pointer)
        except Exception as exc:  # noqa: BLE001 - freeing is best effort
            log.debug("%s: %s failed: %s", self.label, self.calls.free_state_name, exc)

    def release(self) -> None:
        """Free the FMU states, the instance and the library; remove the extracted files."""
        if self.released:
            return
        try:
            for state in list(self.states):
                state._free()
            if self.calls is not None:
                if self.instantiated and not self.fatal:
                    self.calls.free_instance()
                self.instantiated = False
                try:
                    self.calls.free_library()
                except Exception as exc:  # noqa: BLE001 - unloading is best effort
                    log.debug("%s: unloading the library failed: %s", self.label, exc)
        finally:
            self.released = True
            unregister(self.token)
            shutil.rmtree(self.unzip_dir, ignore_errors=True)


def binaries(path: Path) -> str:
    """The platforms the FMU file ``path`` has binaries for, comma-separated."""
    with zipfile.ZipFile(path) as zf:
        found = {n.split("/")[1] for n in zf.namelist()
                 if n.startswith("binaries/") and n.count("/") >= 2 and not n.endswith("/")}
    return ", ".join(sorted(found))
