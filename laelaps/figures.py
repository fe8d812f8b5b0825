"""``laelaps figures``: the paper's figures re-made from training and evaluation runs.

Reads a training run's ``progress.csv`` (Fig. 11, 12: training and evaluation reward) and
evaluation folders written by ``laelaps evaluate`` (their ``episode-<seed>.npz``): CoM
path with and without the learned layer (Fig. 7, 10), roll and yaw (Fig. 9), the phase
plane of roll and pitch (Fig. 8), paths on different slopes (Fig. 13) and the right hind
leg's hip and knee torques (Fig. 14, 15). Each figure is one PNG in the output folder.
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

import numpy as np

from .options import CliError


def _figure(nrows: int = 1, ncols: int = 1, size: tuple[float, float] = (7.0, 4.0)):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size)
    FigureCanvasAgg(fig)
    return fig, fig.subplots(nrows, ncols, squeeze=False)


def _save(fig, path: Path) -> Path:
    import io

    from cosim.files import write_atomic

    buf = io.BytesIO()
    fig.tight_layout()
    fig.savefig(buf, format="png", dpi=110)
    write_atomic(path, buf.getvalue())
    return path


def training_curves(progress_csv: Path, out: Path, title: str) -> Path:
    """Episode reward and evaluation reward against agent steps (paper Fig. 11, 12)."""
    rows = list(csv.DictReader(progress_csv.open()))
    if not rows:
        raise CliError(f"{progress_csv}: no rows yet")

    def series(key: str) -> tuple[np.ndarray, np.ndarray]:
        pts = [(float(r["step"]), float(r[key])) for r in rows if r.get(key) not in ("", None)]
        return (np.array([p[0] for p in pts]), np.array([p[1] for p in pts])) if pts else \
            (np.array([]), np.array([]))

    fig, ax = _figure()
    ax = ax[0, 0]
    s, r = series("episode_reward")
    ax.plot(s, r, ".", ms=3, alpha=0.5, label="training episode reward")
    s, r = series("eval_reward")
    ax.plot(s, r, "o-", label="evaluation reward (2 deterministic episodes)")
    ax.axhline(3.0, color="0.5", ls=":", label="ramp's end (paper: about 3)")
    ax.set(xlabel="agent step", ylabel="reward", title=title)
    ax.legend(fontsize=8)
    return _save(fig, out)


def _episodes(folder: Path) -> list[dict[str, np.ndarray]]:
    files = sorted(folder.glob("episode-*.npz"))
    if not files:
        raise CliError(f"{folder}: no episode-*.npz (write them with laelaps evaluate)")
    return [dict(np.load(f)) for f in files]


def episode_figures(runs: dict[str, Path], out: Path) -> list[Path]:
    """Path, attitude, phase plane and torques of each labelled evaluation folder."""
    data = {label: _episodes(folder) for label, folder in runs.items()}
    written = []
    fig, ax = _figure(1, 2, (11, 4))
    for k, (label, eps) in enumerate(data.items()):
        colour = f"C{k}"
        for i, e in enumerate(eps):
            kw = {"label": f"{label} ({len(eps)} episodes)"} if i == 0 else {}
            ax[0, 0].plot(e["plant.body.x"], e["plant.body.y"], lw=1, color=colour, **kw)
            ax[0, 1].plot(e["plant.body.x"], e["plant.body.z"], lw=1, color=colour)
    ax[0, 0].set(xlabel="x [m]", ylabel="y [m]", title="CoM path, top view (Fig. 7, 10, 13)")
    ax[0, 1].set(xlabel="x [m]", ylabel="z [m]", title="CoM path, side view")
    ax[0, 0].legend(fontsize=8)
    written.append(_save(fig, out / "com_path.png"))

    fig, ax = _figure(2, 1, (7, 6))
    for label, eps in data.items():
        e = eps[0]
        ax[0, 0].plot(e["time"], e["plant.body.roll"], label=label)
        ax[1, 0].plot(e["time"], e["plant.body.yaw"], label=label)
    ax[0, 0].set(ylabel="roll [rad]", title="Roll and yaw, first episode (Fig. 9)")
    ax[1, 0].set(xlabel="t [s]", ylabel="yaw [rad]")
    ax[0, 0].legend(fontsize=8)
    written.append(_save(fig, out / "roll_yaw.png"))

    fig, ax = _figure(1, 2, (11, 4))
    for label, eps in data.items():
        e = eps[0]
        ax[0, 0].plot(e["plant.body.roll"], e["plant.body.wx"], lw=0.6, label=label)
        ax[0, 1].plot(e["plant.body.pitch"], e["plant.body.wy"], lw=0.6, label=label)
    ax[0, 0].set(xlabel="roll [rad]", ylabel="wx [rad/s]", title="Phase plane (Fig. 8)")
    ax[0, 1].set(xlabel="pitch [rad]", ylabel="wy [rad/s]")
    ax[0, 0].legend(fontsize=8)
    written.append(_save(fig, out / "phase_plane.png"))

    fig, ax = _figure(2, 1, (7, 6))
    for label, eps in data.items():
        e = eps[0]
        ax[0, 0].plot(e["time"], e["controller.RH.hip.torque"], lw=0.6, label=label)
        ax[1, 0].plot(e["time"], e["controller.RH.knee.torque"], lw=0.6, label=label)
    for a, name in ((ax[0, 0], "hip"), (ax[1, 0], "knee")):
        a.axhline(50, color="0.5", ls=":", label="motor limit, +-50 N.m")
        a.axhline(-50, color="0.5", ls=":")
        a.set(ylabel=f"RH (paper toe 1) {name} torque [N.m]")
    ax[0, 0].set(title="Right hind motor torques, first episode (Fig. 14, 15)")
    ax[1, 0].set(xlabel="t [s]")
    ax[0, 0].legend(fontsize=8)
    written.append(_save(fig, out / "torques.png"))
    return written


def figures_command(args: argparse.Namespace) -> int:
    """Draw every figure the given runs allow; print the output folder last."""
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for run in map(Path, args.train):
        progress = run / "progress.csv"
        if not progress.is_file():
            raise CliError(f"--train {run}: no progress.csv there")
        written.append(training_curves(progress, out / f"training_{run.name}.png", run.name))
    runs = {}
    for item in args.eval:
        label, sep, folder = item.partition("=")
        if not sep or not label or not folder:
            raise CliError(f"--eval {item!r}: expected LABEL=FOLDER")
        runs[label] = Path(folder)
    if runs:
        written.extend(episode_figures(runs, out))
    if not written:
        raise CliError("nothing to draw: give --train and/or --eval")
    for path in written:
        print(path)
    print(out.resolve())
    return 0
