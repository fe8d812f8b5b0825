"""A picture of the robot on its terrain (matplotlib, no display needed).

Side view (x-z) and top view (x-y) of the body outline and each leg's hip, knee, ankle
and toe, from :meth:`plant.LaelapsPlant.skeleton`, over the terrain profile; optionally
with the body path recorded during a run. Both views are centred on the body wherever
it is (see :func:`frame_views`), with the terrain drawn around it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

LEG_COLOURS = {"LF": "tab:blue", "RF": "tab:orange", "LH": "tab:green", "RH": "tab:red"}
VIEW_SPAN = 1.5  # m, the width of each view's window, centred on the body
VIEW_MARGIN = 0.1  # m, kept around every drawn point of the robot and the ground under it
HEADROOM = 0.3  # m, above the highest point of the robot in the side view


def body_outline(plant) -> np.ndarray:
    """Corners of the body box's mid-plane (world), m, closed (5 x 3)."""
    bp = plant.params.body
    R = plant._rot(plant.trunk)
    p = plant._pos(plant.trunk)
    lx, ly = 0.5 * bp.size[0], 0.5 * bp.size[1]
    corners = [(-lx, -ly), (lx, -ly), (lx, ly), (-lx, ly), (-lx, -ly)]
    return np.array([p + R @ np.array([cx, cy, 0.0]) for cx, cy in corners])


def _around(centre: float, values: np.ndarray, span: float) -> tuple[float, float]:
    """``centre`` +- ``span``/2, widened to hold ``values`` with :data:`VIEW_MARGIN`."""
    low, high = centre - 0.5 * span, centre + 0.5 * span
    if values.size:
        low = min(low, float(values.min()) - VIEW_MARGIN)
        high = max(high, float(values.max()) + VIEW_MARGIN)
    return low, high


def frame_views(centre: np.ndarray, points: np.ndarray,
                ground_z: tuple[float, float] | None = None, span: float = VIEW_SPAN
                ) -> dict[str, tuple[tuple[float, float], tuple[float, float]]]:
    """Axis limits of the side and top views, centred on the body.

    Parameters
    ----------
    centre : ndarray
        The body's position (world x, y, z), m.
    points : ndarray
        Every drawn point of the robot, (n, 3) in m (world); each view is widened to hold
        them all.
    ground_z : tuple of float, optional
        Lowest and highest terrain height under the window, m; the side view holds it.
    span : float
        Width of each view's window, m.

    Returns
    -------
    dict
        ``"side"``: ((x min, x max), (z min, z max)) and ``"top"``: ((x min, x max),
        (y min, y max)), m.
    """
    c = np.asarray(centre, dtype=float).reshape(3)
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    xlim = _around(c[0], pts[:, 0], span)
    ylim = _around(c[1], pts[:, 1], span)
    zs = np.concatenate([pts[:, 2], [c[2]], list(ground_z or ())])
    zlim = (float(zs.min()) - VIEW_MARGIN, float(zs.max()) + HEADROOM)
    return {"side": (xlim, zlim), "top": (xlim, ylim)}


def _ground_profile(terrain, xlim: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """The terrain's profile (x, z) inside ``xlim``, m, with its corners; empty off it."""
    tx = np.asarray(terrain.x, dtype=float)
    low, high = max(xlim[0], tx[0]), min(xlim[1], tx[-1])
    if high <= low:
        return np.array([]), np.array([])
    xs = np.union1d(np.linspace(low, high, 200), tx[(tx > low) & (tx < high)])
    return xs, np.array([terrain.height(x) for x in xs])


def draw_robot(plant, path: str | Path, path_xyz: np.ndarray | None = None,
               title: str | None = None, dpi: int = 110) -> Path:
    """Write a PNG of ``plant`` (a LaelapsPlant) in its current pose.

    Both views frame the body and the terrain around it (:func:`frame_views`), however
    far the robot went.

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

    Returns
    -------
    Path
        The PNG written.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import Rectangle

    fig = Figure(figsize=(10, 4.5))
    FigureCanvasAgg(fig)
    side, top = fig.subplots(1, 2)
    skel = plant.skeleton()
    box = body_outline(plant)
    centre = np.asarray(plant._pos(plant.trunk), dtype=float)
    terrain = plant.terrain
    points = np.vstack([box, *skel.values()])
    rough = frame_views(centre, points)
    xs, zs = _ground_profile(terrain, rough["side"][0])
    limits = frame_views(centre, points, (float(zs.min()), float(zs.max())) if zs.size
                         else None)
    (xlim, zlim), (_, ylim) = limits["side"], limits["top"]
    if xs.size:
        side.fill_between(xs, zs, zlim[0] - 1.0, color="0.85", label="ground")
    side.plot(box[:2, 0], box[:2, 2], "k-", lw=6, solid_capstyle="butt", label="body")
    for leg, pts in skel.items():
        c = LEG_COLOURS.get(leg, "k")
        side.plot(pts[:, 0], pts[:, 2], "-o", color=c, ms=3, label=leg)
        top.plot(pts[:, 0], pts[:, 1], "-o", color=c, ms=3)
    top.plot(box[:, 0], box[:, 1], "k-")
    w = 0.5 * terrain.width
    x0, x1 = float(terrain.x[0]), float(terrain.x[-1])
    top.add_patch(Rectangle((x0, -w), x1 - x0, 2.0 * w, color="0.92", zorder=0))
    for edge in terrain.x[1:-1]:  # where the slope changes
        if xlim[0] < edge < xlim[1]:
            top.axvline(edge, color="0.75", lw=0.8, zorder=0)
    if path_xyz is not None and len(path_xyz):
        side.plot(path_xyz[:, 0], path_xyz[:, 2], ":", color="0.3", label="body path")
        top.plot(path_xyz[:, 0], path_xyz[:, 1], ":", color="0.3")
    for ax, ylabel, lim in ((side, "z [m]", zlim), (top, "y [m]", ylim)):
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel(ylabel)
        ax.set_xlim(*xlim)
        ax.set_ylim(*lim)
    side.legend(loc="best", fontsize=7)
    side.set_title("side")
    top.set_title(f"top (body at x = {centre[0]:.2f} m, y = {centre[1]:.2f} m)")
    fig.suptitle(title or f"{terrain.name}, t = {plant.time:.3f} s")
    out = Path(path)
    fig.savefig(out, dpi=dpi)
    return out
