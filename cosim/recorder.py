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
        Per source component and type: a ``get_real`` (``get_integer``, ``get_boolean``)
        function and the columns it fills; all of one reader's columns have one type.
    refs : sequence of numpy.ndarray
        Value references to read from each source, aligned with ``readers``.
    decimation : int
        Record every ``decimation``-th base step (1 = every step).
    types : sequence of str, optional
        Per name: ``"Real"`` (float64 column), ``"Integer"`` (int64) or ``"Boolean"``
        (bool); default all Real. Readers of Integer and Boolean columns return those.
    """

    _CHUNK = 4096

    def __init__(
        self,
        names: Sequence[str],
        readers: Sequence[tuple[Callable[[np.ndarray], np.ndarray], np.ndarray]],
        refs: Sequence[np.ndarray],
        decimation: int = 1,
        types: Sequence[str] | None = None,
    ) -> None:
        if int(decimation) != decimation or decimation < 1:
            raise ConfigurationError(
                f"recorder decimation must be an integer >= 1, got {decimation}"
            )
        self.names = list(names)
        self.types = list(types) if types is not None else ["Real"] * len(self.names)
        unknown = sorted(set(self.types) - {"Real", "Integer", "Boolean"})
        if len(self.types) != len(self.names) or unknown:
            raise ConfigurationError(
                f"recorder types must be one of Real, Integer, Boolean per name, got "
                f"{self.types!r}")
        self.decimation = int(decimation)
        self._readers = []
        for (get, cols), r in zip(readers, refs, strict=True):
            exact = bool(len(cols)) and self.types[int(cols[0]) - 1] != "Real"
            self._readers.append((get, cols, r, exact))
        self._exact = any(t != "Real" for t in self.types)
        self._data = np.empty((self._CHUNK, len(self.names) + 1))
        # Integer and Boolean columns, kept exact (same column numbers as _data)
        self._idata = np.zeros((self._CHUNK if self._exact else 0, len(self.names) + 1),
                               dtype=np.int64)
        self._n = 0

    def __len__(self) -> int:
        return self._n

    def sample(self, time: float) -> None:
        """Append one row: the time (s) and every recorded variable's current value."""
        if self._n == self._data.shape[0]:
            grown = np.empty((2 * self._data.shape[0], self._data.shape[1]))
            grown[: self._n] = self._data[: self._n]
            self._data = grown
            if self._exact:
                igrown = np.zeros(grown.shape, dtype=np.int64)
                igrown[: self._n] = self._idata[: self._n]
                self._idata = igrown
        row = self._data[self._n]
        row[0] = time
        irow = self._idata[self._n] if self._exact else None
        for get, cols, refs, exact in self._readers:
            if exact:
                irow[cols] = get(refs)
            else:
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
            out[name] = self._column(i)
        return out

    def _column(self, i: int) -> np.ndarray:
        """A copy of the ``i``-th recorded signal: float64, int64 or bool after its type."""
        kind = self.types[i]
        if kind == "Real":
            return self._data[: self._n, i + 1].copy()
        column = self._idata[: self._n, i + 1]
        return column.astype(bool) if kind == "Boolean" else column.copy()

    def __getitem__(self, name: str) -> np.ndarray:
        if name == "time":
            return self.time
        try:
            i = self.names.index(name)
        except ValueError:
            recorded = ", ".join(self.names)
            raise KeyError(f"{name!r} is not recorded (recorded: {recorded})") from None
        return self._column(i)

    def to_npz(self, path: str | os.PathLike) -> Path:
        """Write every signal to a compressed ``.npz`` file, atomically. Returns the path."""
        path = Path(path)

        return write_atomic_with(path, lambda fh: np.savez_compressed(fh, **self.arrays()))

    def to_csv(self, path: str | os.PathLike) -> Path:
        """Write a CSV with a header row ``time,<names>``, atomically. Returns the path.

        Real columns are written as floats (``repr``), Integer columns as integers and
        Boolean columns as 0 and 1.
        """
        path = Path(path)
        exact = [0] + [int(t != "Real") for t in self.types]

        def write(fh) -> None:
            text = io.TextIOWrapper(fh, encoding="utf-8", newline="")
            writer = csv.writer(text)
            writer.writerow(["time", *self.names])
            for k in range(self._n):
                row, irow = self._data[k], (self._idata[k] if self._exact else None)
                writer.writerow([str(int(irow[j])) if e else repr(float(row[j]))
                                 for j, e in enumerate(exact)])
            text.flush()
            text.detach()

        return write_atomic_with(path, write)
