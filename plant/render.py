"""A picture of the robot on its terrain (matplotlib, no display needed).

Side view (x-z) and top view (x-y) of the body outline and each leg's hip, knee, ankle
and toe, from :meth:`plant.LaelapsPlant.skeleton`, over the terrain profile; optionally
with the body path recorded during a run.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

LEG_COLOURS = {"LF": "tab:blue", "RF": "tab:orange", "LH": "tab:green", "RH": "tab:red"}


def body_outline(plant) -> np.ndarray:
    """Corners of the body box's mid-plane (world), m, closed (5 x 3)."""
    bp = plant.params.body
    R = plant._rot(plant.trunk)
    p = plant._pos(plant.trunk)
    lx, ly = 0.5 * bp.size[0], 0.5 * bp.size[1]
    corners = [(-lx, -ly), (lx, -ly), (lx, ly), (-lx, ly), (-lx, -ly)]
    return np.array([p + R @ np.array([cx, cy, 0.0]) for cx, cy in corners])


def draw_robot(plant, path: str | Path, path_xyz: np.ndarray | None = None,
               title: str | None = None, dpi: int = 110) -> Path:
    """Write a PNG of ``plant`` (a LaelapsPlant) in its current pose.

    Parameters
    ----------
    plant : LaelapsPlant
        The plant, after initialisation.
    path : str or Path
        Where the PNG goes.
    path_xyz : ndarray, optional
        Body path to draw, (n, 3) in m (world).
    title : str, optional
        Figure title (default: the terrain's name and the plant's time).
    dpi : int
        Resolution.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 4.5))
    FigureCanvasAgg(fig)
    side, top = fig.subplots(1, 2)
    skel = plant.skeleton()
    box = body_outline(plant)
    centre = plant._pos(plant.trunk)
    xs = np.linspace(centre[0] - 1.5, centre[0] + 1.5, 200)
    side.fill_between(xs, [plant.terrain.height(x) for x in xs], min(plant.terrain.z) - 0.2,
                      color="0.85", label="ground")
    side.plot(box[:2, 0], box[:2, 2], "k-", lw=6, solid_capstyle="butt", label="body")
    for leg, pts in skel.items():
        c = LEG_COLOURS.get(leg, "k")
        side.plot(pts[:, 0], pts[:, 2], "-o", color=c, ms=3, label=leg)
        top.plot(pts[:, 0], pts[:, 1], "-o", color=c, ms=3)
    top.plot(box[:, 0], box[:, 1], "k-")
    w = 0.5 * plant.terrain.width
    top.axhspan(-w, w, color="0.92")
    if path_xyz is not None and len(path_xyz):
        side.plot(path_xyz[:, 0], path_xyz[:, 2], ":", color="0.3", label="body path")
        top.plot(path_xyz[:, 0], path_xyz[:, 1], ":", color="0.3")
    for ax, ylabel in ((side, "z [m]"), (top, "y [m]")):
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel(ylabel)
        ax.set_xlim(centre[0] - 1.0, centre[0] + 1.0)
    side.set_ylim(centre[2] - 0.9, centre[2] + 0.4)
    top.set_ylim(-0.8, 0.8)
    side.legend(loc="upper right", fontsize=7)
    side.set_title("side")
    top.set_title("top")
    fig.suptitle(title or f"{plant.terrain.name}, t = {plant.time:.3f} s")
    out = Path(path)
    fig.savefig(out, dpi=dpi)
    return out
