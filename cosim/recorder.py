"""Recording chosen variables of a running master, at a decimation, to numpy / CSV / npz."""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from .errors import ConfigurationError
from .files import write_atomic_with


class Recorder:
    """Samples of chosen variables, one row per recorded communication point.

    Made by :meth:`cosim.Master.add_recorder`; the master calls :meth:`sample`.

    Parameters
    ----------
    names : sequence of str
        Full variable names ``"component.variable"``, already resolved.
    readers : sequence of (callable, numpy.ndarray)
        Per source component: a ``get_real`` function and the columns it fills.
    refs : sequence of numpy.ndarray
        Value references to read from each source, aligned with ``readers``.
    decimation : int
        Record every ``decimation``-th base step (1 = every step).
    """

    _CHUNK = 4096

    def __init__(
        self,
        names: Sequence[str],
        readers: Sequence[tuple[Callable[[np.ndarray], np.ndarray], np.ndarray]],
        refs: Sequence[np.ndarray],
        decimation: int = 1,
    ) -> None:
        if int(decimation) != decimation or decimation < 1:
            raise ConfigurationError(
                f"recorder decimation must be an integer >= 1, got {decimation}"
            )
        self.names = list(names)
        self.decimation = int(decimation)
        self._readers = [(get, cols, r) for (get, cols), r in zip(readers, refs, strict=True)]
        self._data = np.empty((self._CHUNK, len(self.names) + 1))
        self._n = 0

    def __len__(self) -> int:
        return self._n

    def sample(self, time: float) -> None:
        """Append one row: the time (s) and every recorded variable's current value."""
        if self._n == self._data.shape[0]:
            grown = np.empty((2 * self._data.shape[0], self._data.shape[1]))
            grown[: self._n] = self._data[: self._n]
            self._data = grown
        row = self._data[self._n]
        row[0] = time
        for get, cols, refs in self._readers:
            row[cols] = get(refs)
        self._n += 1

    def truncate(self, n: int) -> None:
        """Forget every row after the first ``n`` (used by :meth:`Master.restore`)."""
        self._n = min(self._n, int(n))

    def clear(self) -> None:
        """Forget every row."""
        self._n = 0

    @property
    def time(self) -> np.ndarray:
        """Recorded communication points, s."""
        return self._data[: self._n, 0].copy()

    def arrays(self) -> dict[str, np.ndarray]:
        """Every recorded signal by name, plus ``"time"``; each a copy of length ``len(self)``."""
        out = {"time": self._data[: self._n, 0].copy()}
        for i, name in enumerate(self.names):
            out[name] = self._data[: self._n, i + 1].copy()
        return out

    def __getitem__(self, name: str) -> np.ndarray:
        if name == "time":
            return self.time
        try:
            i = self.names.index(name)
        except ValueError:
            recorded = ", ".join(self.names)
            raise KeyError(f"{name!r} is not recorded (recorded: {recorded})") from None
        return self._data[: self._n, i + 1].copy()

    def to_npz(self, path: str | os.PathLike) -> Path:
        """Write every signal to a compressed ``.npz`` file, atomically. Returns the path."""
        path = Path(path)

        return write_atomic_with(path, lambda fh: np.savez_compressed(fh, **self.arrays()))

    def to_csv(self, path: str | os.PathLike) -> Path:
        """Write a CSV with a header row ``time,<names>``, atomically. Returns the path."""
        path = Path(path)

        def write(fh) -> None:
            text = io.TextIOWrapper(fh, encoding="utf-8", newline="")
            writer = csv.writer(text)
            writer.writerow(["time", *self.names])
            for row in self._data[: self._n]:
                writer.writerow([repr(float(x)) for x in row])
            text.flush()
            text.detach()

        return write_atomic_with(path, write)
