"""Training logs: a CSV file and TensorBoard scalars.

The progress shown on stderr is :class:`agent.progress.StepProgress`.

The CSV (``progress.csv``) has one row per finished training episode and one per
evaluation, with the columns :data:`CSV_COLUMNS` (blank where a row has no value):
``step`` (agent steps so far), ``episode`` (training episodes finished),
``episode_reward``, ``eval_reward`` (mean over the evaluation episodes),
``critic_loss``, ``actor_loss``, ``q_mean`` (means over the gradient steps since the
previous row), ``steps_per_s`` (agent steps per wall-clock second over that span) and
``wall_s`` (the run's training wall time so far, s, resumes included; on an evaluation
row, when its actor was taken).
The same values go to TensorBoard under ``train/``, ``eval/``, ``loss/`` and ``perf/``.

On resume the rows (and TensorBoard events) written after the checkpoint's step are
discarded, so the logs describe one consistent run.
"""

from __future__ import annotations

import csv
import io
import math
import os
from pathlib import Path
from typing import Any

from .checkpoint import atomic_write_bytes

CSV_COLUMNS = ("step", "episode", "episode_reward", "eval_reward", "critic_loss",
               "actor_loss", "q_mean", "steps_per_s", "wall_s")
TB_TAGS = {
    "episode_reward": "train/episode_reward", "eval_reward": "eval/reward",
    "critic_loss": "loss/critic", "actor_loss": "loss/actor", "q_mean": "train/q_mean",
    "steps_per_s": "perf/steps_per_s",
}


class RunLogger:
    """CSV + TensorBoard writer of one training run.

    Parameters
    ----------
    out_dir : path-like
        The run folder; writes ``progress.csv`` and ``tensorboard/``.
    resume_step : int, optional
        When resuming: drop CSV rows and TensorBoard events after this step.
    tensorboard : bool
        Write TensorBoard event files too (default True).
    """

    def __init__(self, out_dir: str | os.PathLike, resume_step: int | None = None,
                 tensorboard: bool = True) -> None:
        self.out_dir = Path(out_dir)
        self.out_dir.mkdir(parents=True, exist_ok=True)
        self.csv_path = self.out_dir / "progress.csv"
        if resume_step is not None and self.csv_path.exists():
            _truncate_csv(self.csv_path, resume_step)
        new = not self.csv_path.exists() or self.csv_path.stat().st_size == 0
        self._file = open(self.csv_path, "a", newline="", encoding="utf-8")  # noqa: SIM115
        self._csv = csv.writer(self._file)
        if new:
            self._csv.writerow(CSV_COLUMNS)
            self._file.flush()
        self._tb = None
        if tensorboard:
            from torch.utils.tensorboard import SummaryWriter

            purge = None if resume_step is None else resume_step + 1
            self._tb = SummaryWriter(str(self.out_dir / "tensorboard"), purge_step=purge)

    def log(self, step: int, **values: float | int | None) -> None:
        """Write one row (``values`` keyed by :data:`CSV_COLUMNS`) and its scalars."""
        unknown = set(values) - set(CSV_COLUMNS)
        if unknown:
            raise KeyError(f"RunLogger.log got unknown columns {sorted(unknown)}")
        row = {"step": int(step), **values}
        self._csv.writerow(_fmt(row.get(c)) for c in CSV_COLUMNS)
        self._file.flush()
        if self._tb is not None:
            for key, tag in TB_TAGS.items():
                v = values.get(key)
                if v is not None and math.isfinite(float(v)):
                    self._tb.add_scalar(tag, float(v), int(step))

    def close(self) -> None:
        """Flush and close the files."""
        if not self._file.closed:
            self._file.close()
        if self._tb is not None:
            self._tb.close()
            self._tb = None

    def __enter__(self) -> RunLogger:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def _fmt(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return f"{v:.10g}"
    return str(v)


def _truncate_csv(path: Path, last_step: int) -> None:
    with open(path, newline="", encoding="utf-8") as f:
        rows = list(csv.reader(f))
    width = len(rows[0]) if rows else 0     # a log written before a column was added
    ours = width > 0 and tuple(rows[0]) == CSV_COLUMNS[:width]   # foreign: start afresh
    kept = [list(CSV_COLUMNS)] + [r + [""] * (len(CSV_COLUMNS) - width) for r in rows[1:]
                                  if ours and r and r[0].isdigit() and int(r[0]) <= last_step]
    buf = io.StringIO()
    csv.writer(buf).writerows(kept)
    atomic_write_bytes(path, buf.getvalue().encode("utf-8"))


def read_csv(path: str | os.PathLike) -> dict[str, list[float]]:
    """Read ``progress.csv`` back as columns of floats (NaN where blank)."""
    with open(path, newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    return {c: [float(r[c]) if r.get(c) not in ("", None) else math.nan for r in rows]
            for c in CSV_COLUMNS}

