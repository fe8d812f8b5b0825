"""``laelaps animate RUN``: an animation of a recorded run or evaluation episode.

Reads a result folder, either a run's (``signals.npz`` and the resolved
``scenario.toml``, see :mod:`laelaps.results`) or an evaluation's (``episode-<seed>.npz``
and ``evaluation.json``, whose ``scenario``, ``overlays`` and ``settings`` rebuild the
terrain), and writes a GIF (or, where ffmpeg is installed, an MP4) drawn headless with
matplotlib's Agg backend. Each frame shows a side view (world x-z) and a top view
(world x-y) centred on the body: the terrain, the body box turned by the recorded roll,
pitch and yaw, the legs hip -> knee -> toe when the motor angles were recorded, the
centre-of-mass trail so far and the time.

The geometry lives in pure functions of arrays (:func:`rotation_matrix`,
:func:`body_corners`, :func:`leg_points`, :func:`frame_indices`, :func:`frame_geometry`),
the drawing in :func:`make_figure` and :func:`draw_frame`.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from plant.laelaps import LEGS, BodyParameters
from plant.terrain import Terrain, make_terrain

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

VIEWS = ("side", "top", "both")
DEFAULT_FPS = 20.0
DEFAULT_SPEED = 1.0
WINDOW = 1.5
"""Width and height of each view's window, centred on the body, m."""
TICK = 0.5
"""Spacing of the views' axis ticks, m (few labels: each frame redraws them)."""

RUN_SIGNALS = "signals.npz"
RUN_SCENARIO = "scenario.toml"
EVALUATION_REPORT = "evaluation.json"
EPISODE_FILE = re.compile(r"episode-(-?\d+)\.npz")
POSE = ("x", "y", "z", "roll", "pitch", "yaw")
"""The body signals an animation needs (``<component>.body.<name>``)."""

LEG_COLOURS = {"LF": "tab:blue", "RF": "tab:orange", "LH": "tab:green", "RH": "tab:red"}

# the 12 edges of a box whose corners are numbered by (x, y, z) sign bits, see body_corners
BOX_EDGES: tuple[tuple[int, int], ...] = (
    (0, 1), (2, 3), (4, 5), (6, 7),   # along x
    (0, 2), (1, 3), (4, 6), (5, 7),   # along y
    (0, 4), (1, 5), (2, 6), (3, 7),   # along z
)
FRONT_CORNERS: tuple[int, ...] = (1, 3, 5, 7)
"""The corners at +x (the body's front), which :func:`draw_frame` marks."""


# ---------------------------------------------------------------------- geometry
def rotation_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Body-to-world rotation for intrinsic z-y-x angles, as the plants report them.

    Parameters
    ----------
    roll, pitch, yaw : float
        Rotation about the body's x, y and z axes, rad (``R = Rz(yaw) Ry(pitch) Rx(roll)``;
        a positive pitch lowers the body's front, since y points left).

    Returns
    -------
    numpy.ndarray
        The 3 x 3 matrix taking body-frame vectors to world vectors.
    """
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def body_origin(com: Sequence[float], rotation: np.ndarray,
                body: BodyParameters | None = None) -> np.ndarray:
    """World position of the body's reference point (hips and box are placed from it), m.

    Parameters
    ----------
    com : sequence of 3 float
        The recorded ``body.x``, ``body.y``, ``body.z``: the trunk's centre of mass, m.
    rotation : numpy.ndarray
        Body-to-world rotation (:func:`rotation_matrix`).
    body : BodyParameters, optional
        The trunk (default: Laelaps II's); its ``com_x`` is the CoM's offset along the
        body's x axis from the reference point, m.
    """
    body = body or BodyParameters()
    return np.asarray(com, dtype=float) - rotation @ np.array([body.com_x, 0.0, 0.0])


def body_corners(com: Sequence[float], rotation: np.ndarray,
                 body: BodyParameters | None = None) -> np.ndarray:
    """The eight corners of the body box in the world, m.

    Parameters
    ----------
    com : sequence of 3 float
        The trunk's centre of mass (the recorded body position), m.
    rotation : numpy.ndarray
        Body-to-world rotation (:func:`rotation_matrix`).
    body : BodyParameters, optional
        The trunk; the box of ``size`` (length, width, depth, m) is centred on the body's
        reference point.

    Returns
    -------
    numpy.ndarray
        ``(8, 3)``; corner ``k`` lies at ``+x`` when bit 0 of ``k`` is set, ``+y`` for
        bit 1 and ``+z`` for bit 2 (so corners 1, 3, 5, 7 form the front face).
    """
    body = body or BodyParameters()
    half = 0.5 * np.asarray(body.size, dtype=float)
    signs = np.array([[1 if k & 1 else -1, 1 if k & 2 else -1, 1 if k & 4 else -1]
                      for k in range(8)], dtype=float)
    return body_origin(com, rotation, body) + (signs * half) @ rotation.T


def box_segments(corners: np.ndarray) -> np.ndarray:
    """The 12 edges of a box from its :func:`body_corners`, ``(12, 2, 3)``, m."""
    corners = np.asarray(corners, dtype=float)
    return np.array([[corners[a], corners[b]] for a, b in BOX_EDGES])


def leg_points(com: Sequence[float], rotation: np.ndarray, leg: str, hip_angle: float,
               knee_angle: float, l1: float, l2: float,
               body: BodyParameters | None = None) -> np.ndarray:
    """Hip, knee and toe of the virtual two-link leg in the world, m.

    Parameters
    ----------
    com : sequence of 3 float
        The trunk's centre of mass, m.
    rotation : numpy.ndarray
        Body-to-world rotation.
    leg : str
        ``"LF"``, ``"RF"``, ``"LH"`` or ``"RH"``: where the hip sits on the body.
    hip_angle, knee_angle : float
        The recorded motor angles, rad (controller IK convention).
    l1, l2 : float
        Virtual femur (hip -> knee) and tibia (knee -> toe) lengths, m.
    body : BodyParameters, optional
        The trunk (hip positions, CoM offset).

    Returns
    -------
    numpy.ndarray
        ``(3, 3)``: hip, knee and toe. The leg plane is the body's x-z plane through the
        hip: its x is the body's x, its y the body's z (:func:`controller.kinematics.forward`).
    """
    from controller.kinematics import forward, knee_position

    body = body or BodyParameters()
    hip = body.hip_position(leg)
    kx, ky = knee_position(hip_angle, l1)
    tx, ty = forward(hip_angle, knee_angle, l1, l2)
    local = np.array([hip, hip + [float(kx), 0.0, float(ky)], hip + [float(tx), 0.0, float(ty)]])
    return body_origin(com, rotation, body) + local @ rotation.T


def frame_indices(time: np.ndarray, fps: float, speed: float) -> np.ndarray:
    """The recorded sample shown in each frame.

    Frames are ``speed / fps`` simulated seconds apart, from the first recorded time to
    the last; each shows the sample nearest its time (frames closer together than the
    samples show some samples twice, and a GIF keeps such a repeated frame once, with
    the durations added).

    Parameters
    ----------
    time : numpy.ndarray
        Recorded times, increasing, s.
    fps : float
        Frames per wall-clock second of the animation, 1/s.
    speed : float
        Simulated seconds per wall-clock second.

    Returns
    -------
    numpy.ndarray
        Integer indices into ``time``, one per frame (at least one).
    """
    time = np.asarray(time, dtype=float)
    step = speed / fps
    n = int(math.floor(float(time[-1] - time[0]) / step + 1e-9)) + 1
    if len(time) == 1:
        return np.zeros(n, dtype=int)
    wanted = time[0] + step * np.arange(n)
    right = np.clip(np.searchsorted(time, wanted), 1, len(time) - 1)
    left = right - 1
    nearer_left = np.abs(wanted - time[left]) <= np.abs(time[right] - wanted)
    return np.where(nearer_left, left, right).astype(int)


@dataclass(frozen=True)
class Recording:
    """What an animation draws, read from a result folder.

    Attributes
    ----------
    time : numpy.ndarray
        ``(n,)`` recorded times, s.
    com : numpy.ndarray
        ``(n, 3)`` the trunk's centre of mass, world, m.
    attitude : numpy.ndarray
        ``(n, 3)`` roll, pitch, yaw (z-y-x), rad.
    joints : dict of str to numpy.ndarray
        Per leg with recorded motor angles, ``(n, 2)`` hip and knee angle, rad.
    terrain : Terrain
        The ground the run walked on.
    title : str
        What the frames are titled with.
    """

    time: np.ndarray
    com: np.ndarray
    attitude: np.ndarray
    joints: dict[str, np.ndarray] = field(default_factory=dict)
    terrain: Terrain = field(default_factory=lambda: make_terrain("flat"))
    title: str = ""


def recording_from_arrays(arrays: Mapping[str, np.ndarray], terrain: Terrain | None = None,
                          title: str = "", component: str | None = None) -> Recording:
    """A :class:`Recording` from recorded signals by full name.

    Parameters
    ----------
    arrays : mapping of str to numpy.ndarray
        ``"time"`` and ``"<component>.body.x"`` ... (as ``Recorder.arrays()`` or an
        ``.npz`` file), optionally ``"<component>.<leg>.hip.angle"`` and ``.knee.angle``.
    terrain : Terrain, optional
        The ground (default flat).
    title : str
        Frame title.
    component : str, optional
        The body's component (default: the first with a recorded ``body.x``).

    Raises
    ------
    ValueError
        When the body pose (x, y, z, roll, pitch, yaw) or ``time`` was not recorded, or
        nothing was; the message is one line.
    """
    component = component or body_component(arrays)
    if component is None:
        raise ValueError("no recorded body pose (no <component>.body.x signal)")
    missing = [n for n in POSE if f"{component}.body.{n}" not in arrays]
    if missing:
        names = ", ".join(f"{component}.body.{n}" for n in missing)
        raise ValueError(f"no recorded body pose: {names} not recorded")
    if "time" not in arrays:
        raise ValueError("no recorded time")
    time = np.asarray(arrays["time"], dtype=float)
    if len(time) == 0:
        raise ValueError("the recording holds no samples")
    pose = np.column_stack([np.asarray(arrays[f"{component}.body.{n}"], dtype=float)
                            for n in POSE])
    joints = {}
    for leg in LEGS:
        names = [f"{component}.{leg}.{joint}.angle" for joint in ("hip", "knee")]
        if all(n in arrays for n in names):
            joints[leg] = np.column_stack([np.asarray(arrays[n], dtype=float) for n in names])
    return Recording(time, pose[:, :3], pose[:, 3:], joints,
                     terrain if terrain is not None else make_terrain("flat"), title)


def body_component(arrays: Mapping[str, Any]) -> str | None:
    """The first component with a recorded ``body.x``, or None."""
    for name in arrays:
        if name.endswith(".body.x"):
            return name[: -len(".body.x")]
    return None


@dataclass(frozen=True)
class FrameGeometry:
    """The world geometry of one frame, m (see :func:`frame_geometry`)."""

    time: float
    com: np.ndarray
    box: np.ndarray
    legs: dict[str, np.ndarray]
    trail: np.ndarray


def frame_geometry(rec: Recording, index: int, l1: float | None = None, l2: float | None = None,
                   body: BodyParameters | None = None) -> FrameGeometry:
    """The body box, legs and CoM trail at recorded sample ``index``.

    Parameters
    ----------
    rec : Recording
        The recording.
    index : int
        The sample.
    l1, l2 : float, optional
        Virtual leg lengths, m (default: the controller's,
        :class:`controller.parameters.ControllerParameters`).
    body : BodyParameters, optional
        The trunk (default: Laelaps II's).

    Returns
    -------
    FrameGeometry
        ``time`` (s); ``com`` (3,); ``box`` (8, 3) from :func:`body_corners`; ``legs``
        per leg with recorded angles, (3, 3) hip, knee, toe; ``trail`` (index + 1, 3),
        the CoM so far.
    """
    if l1 is None or l2 is None:
        from controller.parameters import ControllerParameters

        cp = ControllerParameters()
        l1 = cp.l1 if l1 is None else l1
        l2 = cp.l2 if l2 is None else l2
    body = body or BodyParameters()
    com = rec.com[index]
    R = rotation_matrix(*rec.attitude[index])
    legs = {leg: leg_points(com, R, leg, float(a[index, 0]), float(a[index, 1]), l1, l2, body)
            for leg, a in rec.joints.items()}
    return FrameGeometry(float(rec.time[index]), com, body_corners(com, R, body), legs,
                         rec.com[: index + 1])


def terrain_profile(terrain: Terrain, margin: float = 5.0) -> np.ndarray:
    """The ground line of the side view, ``(n, 2)`` world x and z, m.

    The terrain's breakpoints, extended flat by ``margin`` (m) at both ends (as
    :meth:`plant.terrain.Terrain.height` extends them).
    """
    xs = [terrain.x[0] - margin, *terrain.x, terrain.x[-1] + margin]
    zs = [terrain.z[0], *terrain.z, terrain.z[-1]]
    return np.column_stack([xs, zs]).astype(float)


def window(centre: Sequence[float], size: float = WINDOW) -> tuple[tuple[float, float],
                                                                    tuple[float, float]]:
    """Axis limits of a ``size`` (m) square view centred on ``centre`` (two coordinates, m)."""
    h = 0.5 * size
    return ((float(centre[0]) - h, float(centre[0]) + h),
            (float(centre[1]) - h, float(centre[1]) + h))


# ---------------------------------------------------------------------- drawing
@dataclass
class _View:
    """One axes of a :class:`Scene` and its moving artists."""

    ax: Any
    axes: tuple[int, int]          # world coordinates drawn (0: x, 1: y, 2: z)
    box: Any = None
    front: Any = None
    legs: dict[str, Any] = field(default_factory=dict)
    trail: Any = None


@dataclass
class Scene:
    """A figure and its moving artists, made by :func:`make_figure`."""

    figure: Figure
    views: list[_View]
    clock: Any
    decimals: int = 2
    """Decimals of the time shown, s."""


def make_figure(rec: Recording, view: str = "both", dpi: float = 80.0) -> Scene:
    """The figure (Agg canvas, no display) with the static terrain and empty moving parts.

    Parameters
    ----------
    rec : Recording
        Its terrain, legs and title are drawn.
    view : {"side", "top", "both"}
        Side view (x-z), top view (x-y), or both side by side.
    dpi : float
        Resolution, dots per inch.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.collections import LineCollection
    from matplotlib.figure import Figure
    from matplotlib.ticker import MultipleLocator

    if view not in VIEWS:
        raise ValueError(f"view must be one of {', '.join(VIEWS)}, got {view!r}")
    names = ("side", "top") if view == "both" else (view,)
    fig = Figure(figsize=(5.0 * len(names), 5.0), dpi=dpi)
    FigureCanvasAgg(fig)
    axs = fig.subplots(1, len(names), squeeze=False)[0]
    views = []
    profile = terrain_profile(rec.terrain)
    for name, ax in zip(names, axs, strict=True):
        v = _View(ax, (0, 2) if name == "side" else (0, 1))
        if name == "side":
            bottom = float(profile[:, 1].min()) - 10.0
            ax.fill_between(profile[:, 0], profile[:, 1], bottom, color="0.85", lw=0)
            ax.plot(profile[:, 0], profile[:, 1], "-", color="0.45", lw=1)
            ax.set_ylabel("z [m]")
        else:
            _draw_terrain_top(ax, rec.terrain)
            ax.set_ylabel("y [m]")
        ax.set_title(name)
        ax.set_xlabel("x [m]")
        ax.set_aspect("equal", adjustable="box")
        ax.xaxis.set_major_locator(MultipleLocator(TICK))
        ax.yaxis.set_major_locator(MultipleLocator(TICK))
        v.trail, = ax.plot([], [], ":", color="0.3", lw=1.2)
        v.box = LineCollection([], colors="k", linewidths=1.5)
        ax.add_collection(v.box)
        v.front, = ax.plot([], [], "k-", lw=3.5, solid_capstyle="butt")
        for leg in rec.joints:
            v.legs[leg], = ax.plot([], [], "-o", color=LEG_COLOURS.get(leg, "k"), ms=3,
                                   lw=2, label=leg)
        views.append(v)
    if rec.joints:
        views[0].ax.legend(loc="upper right", fontsize=7)
    clock = fig.suptitle(rec.title)
    fig.subplots_adjust(left=0.09, right=0.97, bottom=0.1, top=0.86, wspace=0.25)
    return Scene(fig, views, clock)


def _draw_terrain_top(ax: Axes, terrain: Terrain) -> None:
    """The course seen from above: its width, the sloped stretches darker, the creases."""
    h = 0.5 * terrain.width
    ax.fill_between([terrain.x[0], terrain.x[-1]], -h, h, color="0.92", lw=0)
    for i in range(len(terrain.x) - 1):
        if abs(terrain.z[i + 1] - terrain.z[i]) > 1e-12:
            ax.fill_between([terrain.x[i], terrain.x[i + 1]], -h, h, color="0.8", lw=0)
    for x in terrain.x[1:-1]:
        ax.plot([x, x], [-h, h], "-", color="0.55", lw=0.8)


def draw_frame(scene: Scene, rec: Recording, geometry: FrameGeometry) -> list[Any]:
    """Move the scene's artists to ``geometry`` and centre every view on the body.

    Returns the artists changed (for :class:`matplotlib.animation.FuncAnimation`).
    """
    changed: list[Any] = [scene.clock]
    segments = box_segments(geometry.box)
    front = geometry.box[list(FRONT_CORNERS)]
    for v in scene.views:
        a, b = v.axes
        v.box.set_segments(segments[:, :, [a, b]])
        # the front face's outline (its projection: the corners in their cyclic order)
        ring = front[[0, 1, 3, 2, 0]]
        v.front.set_data(ring[:, a], ring[:, b])
        v.trail.set_data(geometry.trail[:, a], geometry.trail[:, b])
        for leg, line in v.legs.items():
            pts = geometry.legs.get(leg)
            if pts is None:
                line.set_data([], [])
            else:
                line.set_data(pts[:, a], pts[:, b])
        centre = (geometry.com[a], geometry.com[b])
        if np.all(np.isfinite(centre)):  # a failed run's last samples may be NaN
            xlim, ylim = window(centre)
            v.ax.set_xlim(*xlim)
            v.ax.set_ylim(*ylim)
        changed += [v.box, v.front, v.trail, *v.legs.values()]
    head = f"{rec.title}, " if rec.title else ""
    scene.clock.set_text(f"{head}t = {geometry.time:.{scene.decimals}f} s")
    return changed


def write_animation(rec: Recording, out: str | os.PathLike, fps: float = DEFAULT_FPS,
                    speed: float = DEFAULT_SPEED, view: str = "both", dpi: float = 80.0
                    ) -> tuple[Path, int]:
    """Write the animation of ``rec`` to ``out`` (``.gif``, or ``.mp4`` with ffmpeg).

    The file is written beside ``out`` under a temporary name, then renamed over it.

    Parameters
    ----------
    rec : Recording
        What to draw.
    out : path
        The file; its suffix picks the writer.
    fps : float
        Frames per second of the animation, 1/s.
    speed : float
        Simulated seconds shown per second of animation.
    view : {"side", "top", "both"}
        Which views.
    dpi : float
        Resolution, dots per inch.

    Returns
    -------
    path : Path
        ``out``.
    frames : int
        Frames written.
    """
    from matplotlib import animation

    out = Path(out)
    suffix = out.suffix.lower()
    indices = frame_indices(rec.time, fps, speed)
    if suffix == ".mp4":
        writer: Any = animation.FFMpegWriter(fps=fps)
    else:
        writer = _canvas_pillow_writer(fps)
    scene = make_figure(rec, view, dpi)
    # enough decimals that consecutive frames differ (a GIF merges identical frames)
    scene.decimals = max(2, math.ceil(-math.log10(speed / fps) - 1e-9))
    geometry = [frame_geometry(rec, int(i)) for i in indices]

    def update(k: int) -> list[Any]:
        return draw_frame(scene, rec, geometry[k])

    anim = animation.FuncAnimation(scene.figure, update, frames=len(indices),
                                   init_func=lambda: update(0), blit=False, repeat=False,
                                   cache_frame_data=False)
    out.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{out.stem}.", suffix=suffix, dir=out.parent)
    os.close(fd)
    try:
        anim.save(tmp, writer=writer, dpi=dpi)
        mask = os.umask(0o022)
        os.umask(mask)
        os.chmod(tmp, 0o666 & ~mask)  # the usual permissions, not mkstemp's 0600
        os.replace(tmp, out)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return out, len(indices)


def _canvas_pillow_writer(fps: float) -> Any:
    """A :class:`matplotlib.animation.PillowWriter` that takes each frame from the canvas.

    :meth:`matplotlib.animation.FuncAnimation.save` draws every frame on the canvas
    before it asks the writer for it, and ``PillowWriter`` then draws it once more into
    its own buffer; this writer reads the canvas instead, which halves the drawing time.
    It falls back on ``PillowWriter``'s own drawing when the figure changed after the
    last draw (``fig.stale``) or the canvas has another size than the frames.
    """
    from matplotlib.animation import PillowWriter
    from PIL import Image

    class CanvasPillowWriter(PillowWriter):
        def grab_frame(self, **savefig_kwargs: Any) -> None:
            canvas = self.fig.canvas
            size = canvas.get_width_height(physical=True)
            if self.fig.stale or savefig_kwargs or tuple(size) != tuple(self.frame_size):
                super().grab_frame(**savefig_kwargs)
                return
            image = Image.frombuffer("RGBA", size, bytes(canvas.buffer_rgba()), "raw",
                                     "RGBA", 0, 1)
            self._frames.append(image.convert("RGB"))

    return CanvasPillowWriter(fps=fps)


# ---------------------------------------------------------------------- result folders
def _terrain_of(scenario: Any, component: str) -> Terrain:
    """The terrain ``component``'s options in ``scenario`` build (as the plants do)."""
    spec = scenario.components.get(component)
    options = dict(spec.options) if spec is not None else {}
    kwargs = {k: options[k] for k in ("ramp_angle_deg", "ramp_angles_deg", "ramp_start",
                                      "platform_length", "ramp_yaw_deg", "ramp_width",
                                      "step_height", "step_length", "step_count")
              if options.get(k) is not None}
    return make_terrain(str(options.get("terrain", "flat")), **kwargs)


def _load_npz(path: Path) -> dict[str, np.ndarray]:
    with np.load(path) as data:
        return {name: data[name] for name in data.files}


def episode_seeds(folder: Path) -> list[int]:
    """The seeds of the ``episode-<seed>.npz`` files in ``folder``, sorted."""
    seeds = []
    for p in folder.glob("episode-*.npz"):
        m = EPISODE_FILE.fullmatch(p.name)
        if m:
            seeds.append(int(m.group(1)))
    return sorted(seeds)


def load_folder(folder: str | os.PathLike, episode: int | None = None
                ) -> tuple[Recording, Path]:
    """The recording of a run folder, or of one episode of an evaluation folder.

    Parameters
    ----------
    folder : path
        A run's result folder (``signals.npz``, ``scenario.toml``) or an evaluation's
        (``evaluation.json``, ``episode-<seed>.npz``).
    episode : int, optional
        The episode's seed (evaluation folders only; default: the report's first
        episode, else the lowest seed on disk).

    Returns
    -------
    recording : Recording
        The signals and the terrain.
    source : Path
        The ``.npz`` file read.

    Raises
    ------
    laelaps.options.CliError
        A missing folder, a folder with neither kind of recording, an episode that is
        not there, or a recording without the body pose; one line each.
    """
    from cosim.errors import ConfigurationError
    from cosim.scenario import read_scenario

    from .options import CliError

    folder = Path(folder)
    if not folder.is_dir():
        raise CliError(f"{folder}: no such folder; expected a result folder of "
                       "'laelaps run' or 'laelaps evaluate'")
    signals = folder / RUN_SIGNALS
    report_path = folder / EVALUATION_REPORT
    seeds = episode_seeds(folder)
    if signals.is_file():
        if episode is not None:
            raise CliError(f"--episode {episode}: {folder} is a run's folder ({RUN_SIGNALS}), "
                           "not an evaluation's; leave --episode out")
        source, title = signals, folder.name

        def scenario() -> Any:
            path = folder / RUN_SCENARIO
            if not path.is_file():
                raise CliError(f"{path}: no such file; the run folder lacks its scenario")
            return read_scenario(path)
    elif seeds or report_path.is_file():
        report: dict[str, Any] = {}
        if report_path.is_file():
            try:
                report = json.loads(report_path.read_text(encoding="utf-8"))
            except (OSError, ValueError) as exc:
                raise CliError(f"{report_path}: unreadable ({' '.join(str(exc).split())})"
                               ) from None
        if episode is None:
            listed = [e.get("seed") for e in report.get("episode", [])
                      if isinstance(e, dict) and e.get("seed") in seeds]
            if listed:
                episode = int(listed[0])
            elif seeds:
                episode = seeds[0]
            else:
                raise CliError(f"{folder}: no episode-<seed>.npz files to animate")
        if episode not in seeds:
            have = ", ".join(str(s) for s in seeds) or "none"
            raise CliError(f"--episode {episode}: no episode-{episode}.npz in {folder} "
                           f"(episodes: {have})")
        source, title = folder / f"episode-{episode}.npz", f"{folder.name}, episode {episode}"

        def scenario() -> Any:
            if not report.get("scenario"):
                raise CliError(f"{report_path}: names no scenario, so the terrain is unknown")
            return read_scenario(report["scenario"], report.get("overlays") or ()
                                 ).with_settings(report.get("settings") or {})
    else:
        raise CliError(f"{folder}: neither {RUN_SIGNALS} nor {EVALUATION_REPORT} with "
                       "episode-<seed>.npz files; expected a result folder of 'laelaps run' "
                       "or 'laelaps evaluate'")
    try:
        arrays = _load_npz(source)
    except (OSError, ValueError) as exc:
        raise CliError(f"{source}: unreadable ({' '.join(str(exc).split())})") from None
    component = body_component(arrays)
    try:
        rec = recording_from_arrays(arrays, None, title, component)
    except ValueError as exc:
        raise CliError(f"{source}: {exc}") from None
    try:
        terrain = _terrain_of(scenario(), component or "plant")
    except ConfigurationError as exc:
        raise CliError(f"terrain of {source.name}: {' '.join(str(exc).split())}") from None
    return Recording(rec.time, rec.com, rec.attitude, rec.joints, terrain, title), source


# ---------------------------------------------------------------------- command
def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {text!r}") from None
    if not (math.isfinite(value) and value > 0.0):
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {text!r}")
    return value


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of ``laelaps animate``: RUN, ``--episode``, ``--out``, ``--fps``,
    ``--speed``, ``--view``."""
    parser.add_argument("run", metavar="RUN",
                        help="result folder of 'laelaps run' or 'laelaps evaluate'")
    parser.add_argument("--episode", type=int, default=None, metavar="SEED",
                        help="the episode of an evaluation folder (default: its first)")
    parser.add_argument("--out", metavar="FILE", default=None,
                        help="the animation: .gif, or .mp4 where ffmpeg is installed "
                             "(default: RUN/animation.gif; RUN/episode-<seed>.gif for an "
                             "evaluation)")
    parser.add_argument("--fps", type=_positive, default=DEFAULT_FPS,
                        help=f"frames per second (default {DEFAULT_FPS:g})")
    parser.add_argument("--speed", type=_positive, default=DEFAULT_SPEED,
                        help="simulated seconds per second of animation "
                             f"(default {DEFAULT_SPEED:g}: real time)")
    parser.add_argument("--view", choices=VIEWS, default="both",
                        help="side (x-z), top (x-y) or both (default)")


def animate_command(args: argparse.Namespace) -> int:
    """``laelaps animate RUN``: write the animation; print its path last. Returns 0."""
    from matplotlib import animation

    from .options import CliError

    rec, source = load_folder(args.run, getattr(args, "episode", None))
    fps = float(getattr(args, "fps", DEFAULT_FPS))
    speed = float(getattr(args, "speed", DEFAULT_SPEED))
    view = getattr(args, "view", "both")
    for name, value in (("--fps", fps), ("--speed", speed)):
        if not (math.isfinite(value) and value > 0.0):
            raise CliError(f"{name} must be a number > 0, got {value!r}")
    if view not in VIEWS:
        raise CliError(f"--view must be one of {', '.join(VIEWS)}, got {view!r}")
    if getattr(args, "out", None):
        out = Path(args.out)
    else:
        name = "animation.gif" if source.name == RUN_SIGNALS else f"{source.stem}.gif"
        out = Path(args.run) / name
    suffix = out.suffix.lower()
    if suffix == ".mp4":
        if not animation.writers.is_available("ffmpeg"):
            raise CliError(f"--out {out}: ffmpeg is not installed, so no .mp4; write a "
                           f".gif instead (--out {out.with_suffix('.gif')})")
    elif suffix != ".gif":
        raise CliError(f"--out {out}: expected a .gif file (or .mp4 where ffmpeg is installed)")
    if out.is_dir():
        raise CliError(f"--out {out}: is a folder, expected a .gif or .mp4 file")
    if not rec.joints:
        print(f"no motor angles (<plant>.<leg>.hip.angle, .knee.angle) in {source.name}: "
              "drawing the body without legs")
    path, frames = write_animation(rec, out, fps, speed, view)
    print(f"{frames} frames at {fps:g} fps, {speed:g} simulated s per s, from {source}")
    print(path.resolve())
    return 0
