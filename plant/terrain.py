"""Terrains: flat ground, a platform followed by a ramp, ramp sequences and stairs.

A terrain is a piecewise-linear height profile z(s) along a heading s, extruded over a
width across it. With heading 0 (the default) s is world x (forward, up the ramp) and
the width is world y; a turned terrain (a side slope) measures s along the heading,
turned about the vertical through the point (``origin``, 0) of world x. It yields the
triangles the toes touch and the height and normal the plant uses for its checks and
its contact-force output, and the length of the path along world x over it.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from cosim.errors import ConfigurationError

RAMP_LENGTH = 3.048
"""Length of a reference ramp along its slope, m (the reference worlds)."""

RAMP_WIDTH = 1.524
"""Width of a reference ramp, m."""

RISER_RUN = 0.002
"""Run of a stair's riser along the profile, m: a riser is steep, not vertical, since the
profile's x must increase strictly."""

STEEP = math.radians(45.0)
"""A face steeper than this (rad) is a riser: the segment under a point is then not the
nearest face, and the plant's checks use the exact distance (:meth:`Terrain.closest`)."""

MAX_RAMP_YAW_DEG = 60.0
"""Largest turn of a terrain about the vertical, deg (the path along world x must cross
the profile's breakpoints)."""

TERRAIN_KINDS = ("flat", "ramp", "ramps", "steps")


@dataclass(frozen=True)
class Terrain:
    """A piecewise-linear ground profile.

    Parameters
    ----------
    x : sequence of float
        Profile breakpoints along world x, increasing, m.
    z : sequence of float
        Ground height at each breakpoint, m.
    width : float
        Extent across the profile (world y from -width/2 to +width/2), m.
    name : str
        For people.
    heading : float
        Direction of the profile's axis s from world x about the vertical, rad, within
        +-60 deg (default 0: s is world x).
    origin : float
        World x of the point on y = 0 about which the profile is turned, m: there s = x.
    """

    x: tuple[float, ...]
    z: tuple[float, ...]
    width: float
    name: str = "terrain"
    heading: float = 0.0
    origin: float = 0.0
    _angles: tuple[float, ...] = field(init=False, repr=False, compare=False)
    _steep: bool = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if len(self.x) != len(self.z) or len(self.x) < 2:
            raise ConfigurationError("terrain: x and z need the same length, at least 2 points")
        if any(b <= a for a, b in zip(self.x, self.x[1:], strict=False)):
            raise ConfigurationError("terrain: profile x must increase strictly")
        if not self.width > 0.0:
            raise ConfigurationError(f"terrain: width must be > 0 m, got {self.width}")
        if not (math.isfinite(self.heading)
                and abs(self.heading) <= math.radians(MAX_RAMP_YAW_DEG) + 1e-12):
            raise ConfigurationError(
                f"terrain: heading must be within +-{MAX_RAMP_YAW_DEG:g} deg, got "
                f"{math.degrees(self.heading)} deg")
        angles = tuple(math.atan2(z1 - z0, x1 - x0) for x0, x1, z0, z1 in
                       zip(self.x, self.x[1:], self.z, self.z[1:], strict=False))
        object.__setattr__(self, "_angles", angles)
        object.__setattr__(self, "_steep", any(abs(a) > STEEP for a in angles))

    def _segment(self, x: float) -> int:
        return min(max(bisect.bisect_right(self.x, x) - 1, 0), len(self.x) - 2)

    # ------------------------------------------------------------------ frame
    @property
    def turned(self) -> bool:
        """Whether the profile is turned about the vertical (a heading other than 0)."""
        return self.heading != 0.0

    @property
    def steep(self) -> bool:
        """Whether a face is steeper than 45 deg (a riser, :data:`STEEP`)."""
        return self._steep

    def along(self, x: float, y: float = 0.0) -> float:
        """Profile coordinate s of the world point (x, y), m (x itself with heading 0)."""
        if not self.turned:
            return x
        return self.origin + (x - self.origin) * math.cos(self.heading) \
            + y * math.sin(self.heading)

    def across(self, x: float, y: float = 0.0) -> float:
        """Coordinate across the profile of the world point (x, y), m (y with heading 0)."""
        if not self.turned:
            return y
        return -(x - self.origin) * math.sin(self.heading) + y * math.cos(self.heading)

    def _to_profile(self, p: np.ndarray) -> tuple[float, float]:
        """(s, z) of a world point, m."""
        return self.along(float(p[0]), float(p[1])), float(p[2])

    def _to_world(self, ns: float, nz: float) -> np.ndarray:
        """A profile-plane direction (s and z components) as a world vector."""
        if not self.turned:
            return np.array([ns, 0.0, nz])
        return np.array([ns * math.cos(self.heading), ns * math.sin(self.heading), nz])

    def world_x(self, s: float, y: float = 0.0) -> float:
        """World x at which the line of world y crosses profile coordinate s, m."""
        if not self.turned:
            return s
        return self.origin + (s - self.origin - y * math.sin(self.heading)) \
            / math.cos(self.heading)

    def within(self, p: np.ndarray) -> bool:
        """Whether world point p is over the terrain's width (else no contact)."""
        return abs(self.across(float(p[0]), float(p[1]))) <= 0.5 * self.width

    # ------------------------------------------------------------------ queries
    def _profile_height(self, s: float) -> float:
        if s <= self.x[0]:
            return float(self.z[0])
        if s >= self.x[-1]:
            return float(self.z[-1])
        i = self._segment(s)
        return self.z[i] + (s - self.x[i]) * math.tan(self._angles[i])

    def height(self, x: float, y: float = 0.0) -> float:
        """Ground height z at world (x, y), m (the end values extend flat beyond the
        profile)."""
        return self._profile_height(self.along(x, y))

    def slope(self, x: float, y: float = 0.0) -> float:
        """Slope angle along the heading at world (x, y), rad (positive uphill along +s;
        along +x with heading 0)."""
        return self._angles[self._segment(self.along(x, y))]

    def normal(self, x: float, y: float = 0.0) -> np.ndarray:
        """Unit upward normal of the ground at world (x, y)."""
        a = self.slope(x, y)
        return self._to_world(-math.sin(a), math.cos(a))

    def surface_rotation(self, x: float, y: float = 0.0) -> np.ndarray:
        """Rotation (body to world) of a frame on the ground at world (x, y): its z along
        the normal, its x in the vertical plane of world x (pitched by the slope)."""
        if not self.turned:
            a = self.slope(x)
            return np.array([[math.cos(a), 0.0, -math.sin(a)], [0.0, 1.0, 0.0],
                             [math.sin(a), 0.0, math.cos(a)]])
        n = self.normal(x, y)
        ex = np.array([n[2], 0.0, -n[0]]) / math.hypot(n[0], n[2])   # normal to n, y = 0
        return np.column_stack([ex, np.cross(n, ex), n])

    def signed_distance(self, p: np.ndarray) -> float:
        """Distance of point p above the ground segment under it, along its normal, m.

        On a terrain with a riser (:attr:`steep`) the exact distance, :meth:`closest`
        (the plane of the segment under p is not the nearest face beside a riser).
        """
        if self.steep:
            return self.closest(p)[0]
        x, z = self._to_profile(p)
        i = self._segment(x)
        a = self._angles[i]
        # distance to the segment's plane through (x_i, z_i)
        return (z - self.z[i]) * math.cos(a) - (x - self.x[i]) * math.sin(a)

    def contact_normal(self, p: np.ndarray) -> np.ndarray:
        """The world normal the plants' checks measure a toe's approach rate along: the
        face's under p (:meth:`normal`), or the closest point's on a terrain with a
        riser."""
        if self.steep:
            _, ns, nz = self.closest(p)
            return self._to_world(ns, nz)
        return self.normal(float(p[0]), float(p[1]))

    def closest(self, p: np.ndarray) -> tuple[float, float, float]:
        """Signed distance of point p from the profile, and the contact normal there.

        The distance in the profile's plane (s, z) from p to the polyline: the segment
        under p and its two neighbours, so that near a concave crease (a ramp's foot, a
        riser's foot) p sees both faces, and above a convex crease (a ramp's top, a
        riser's edge) the crease itself, with the normal pointing from the crease to p.
        Positive above the ground.

        Returns
        -------
        distance : float
            m, negative below the surface.
        nx, nz : float
            Unit normal of the contact: components along the heading s (world x with
            heading 0) and world z.
        """
        x, z = self._to_profile(p)
        i = self._segment(x)
        last = len(self.x) - 2
        a_i = self._angles[i]      # the side: that of the plane of the segment under p
        plane = (z - self.z[i]) * math.cos(a_i) - (x - self.x[i]) * math.sin(a_i)
        side = 1.0 if plane >= 0.0 else -1.0
        best_r, best_nx, best_nz = math.inf, 0.0, 1.0
        for j in (i, i - 1, i + 1):
            if j < 0 or j > last:
                continue
            x0, z0, x1, z1 = self.x[j], self.z[j], self.x[j + 1], self.z[j + 1]
            dx, dz = x1 - x0, z1 - z0
            length2 = dx * dx + dz * dz
            inv = 1.0 / math.sqrt(length2)
            nx, nz = -dz * inv, dx * inv
            t = ((x - x0) * dx + (z - z0) * dz) / length2
            if (0.0 <= t <= 1.0) or (t < 0.0 and j == 0) or (t > 1.0 and j == last):
                r = abs((x - x0) * nx + (z - z0) * nz)  # over the face: the plane distance
            else:                                        # beyond the face: its end point
                cx, cz = (x0, z0) if t < 0.0 else (x1, z1)
                ex, ez = x - cx, z - cz
                r = math.sqrt(ex * ex + ez * ez)
                if side > 0.0 and r > 1e-12:
                    nx, nz = ex / r, ez / r
            if r < best_r:
                best_r, best_nx, best_nz = r, nx, nz
        return side * best_r, best_nx, best_nz

    def path_length(self, x0: float, x1: float, y: float = 0.0) -> float:
        """Length of the ground's path along world x at world y from x0 to x1, m.

        The arc length of the height profile under the line of world y (signed like
        ``x1 - x0``): each stretch's run in x times ``sqrt(1 + (dz/dx)^2)``, with
        ``dz/dx`` its rise per run along the heading times ``cos(heading)``; flat beyond
        the profile's ends.
        """
        lo, hi = (x0, x1) if x1 >= x0 else (x1, x0)
        c = math.cos(self.heading)
        cuts = [lo] + [xb for xb in (self.world_x(s, y) for s in self.x) if lo < xb < hi]
        cuts.append(hi)
        total = 0.0
        for a, b in zip(cuts, cuts[1:], strict=False):
            s = self.along(0.5 * (a + b), y)
            inside = self.x[0] < s < self.x[-1]
            grade = math.tan(self._angles[self._segment(s)]) * c if inside else 0.0
            total += (b - a) * math.sqrt(1.0 + grade * grade)
        return total if x1 >= x0 else -total

    def course_end(self, y: float = 0.0) -> float:
        """World x where the line of world y leaves the profile's last sloped stretch (a
        ramp, a riser) for its final platform, m (the profile's start on flat ground)."""
        for i in range(len(self._angles) - 1, -1, -1):
            if self._angles[i] != 0.0:
                return self.world_x(self.x[i + 1], y)
        return self.world_x(self.x[0], y)

    def _rise(self, i: int) -> float:
        return (self.z[i + 1] - self.z[i]) / (self.x[i + 1] - self.x[i])

    def mesh(self) -> tuple[list[list[float]], list[list[int]]]:
        """Points and triangles (normals up) of the ground surface, world frame, m."""
        points, triangles, _ = self.mesh_with_edges()
        return points, triangles

    def mesh_with_edges(self) -> tuple[list[list[float]], list[list[int]], list[int]]:
        """Points, triangles and, per triangle, which edges take part in contact.

        Each flat stretch of the profile is a quad split along a diagonal. The edge flags
        (1: edge 0, 2: edge 1, 4: edge 2, as Exudyn's ``includeEdges``) leave out every
        diagonal (a toe crossing it would otherwise be pushed twice). A crease between two
        stretches is an edge of a triangle on each side: on a convex crease (a ramp's top)
        only the earlier triangle keeps it, so that a toe on the crease meets it once; on
        a concave crease (a ramp's foot) both keep it, which makes each face's contact
        continuous as the toe leaves the face for the edge (the toe then really touches
        both stretches). Within 3.5 mm after a convex crease a toe pressed into the later
        face is also within its radius of the kept edge, and Exudyn counts both (measured
        in tests/plant/test_contact_laws.py: at most 0.16 mm of height).
        """
        h = 0.5 * self.width
        points: list[list[float]] = []
        for xi, zi in zip(self.x, self.z, strict=True):
            points += [self._mesh_point(xi, -h, zi), self._mesh_point(xi, h, zi)]
        triangles: list[list[int]] = []
        edges: list[int] = []
        for i in range(len(self.x) - 1):
            a, b, c, d = 2 * i, 2 * i + 1, 2 * i + 2, 2 * i + 3
            # (p1 - p0) x (p2 - p0) points up. [a, c, b]: edges a-c (side), c-b (diagonal),
            # b-a (the crease at x_i: kept at the start and on a concave crease)
            concave = i > 0 and self._rise(i) > self._rise(i - 1) + 1e-12
            triangles.append([a, c, b])
            edges.append(1 | (4 if i == 0 or concave else 0))
            # [b, c, d]: edges b-c (diagonal), c-d (the crease at x_{i+1}), d-b (side)
            triangles.append([b, c, d])
            edges.append(2 | 4)
        return points, triangles, edges

    def _mesh_point(self, s: float, t: float, z: float) -> list[float]:
        """World point of profile coordinate s, across-coordinate t and height z, m."""
        if not self.turned:
            return [s, t, z]
        c, n = math.cos(self.heading), math.sin(self.heading)
        ds = s - self.origin
        return [self.origin + ds * c - t * n, ds * n + t * c, z]


def flat(length: float = 60.0, width: float = 20.0, x_start: float = -10.0) -> Terrain:
    """Flat ground at z = 0, m."""
    return Terrain((x_start, x_start + length), (0.0, 0.0), width, "flat")


def _check_ramp_start(ramp_start: float) -> None:
    if not ramp_start > 0.4:
        raise ConfigurationError(
            f"terrain: ramp_start must be > 0.4 m (ahead of the front toes), got {ramp_start}")


def ramps(angles_deg: Sequence[float], ramp_start: float = 0.6, ramp_length: float = RAMP_LENGTH,
          platform_length: float = 1.0, width: float = RAMP_WIDTH, start_length: float = 2.0,
          end_length: float = 3.0, heading_deg: float = 0.0) -> Terrain:
    """A start platform at z = 0, then ramps (with platforms between), then a final platform.

    Parameters
    ----------
    angles_deg : sequence of float
        Slope of each ramp, deg (positive climbs along +x, negative descends).
    ramp_start : float
        World x where the first ramp begins, m (the robot's body starts at x = 0).
    ramp_length : float
        Length of each ramp along its slope, m.
    platform_length : float
        Flat stretch between consecutive ramps, m, >= 0 (0: one ramp's slope changes
        into the next's).
    width : float
        Width of the whole course, m.
    start_length : float
        Start platform behind x = 0, m.
    end_length : float
        Final platform after the last ramp, m.
    heading_deg : float
        Turn of the course about the vertical through (ramp_start, 0), deg, within
        +-60 (0: the ramps' fall line along world x).
    """
    if len(angles_deg) == 0:
        raise ConfigurationError("terrain: ramps needs at least one angle")
    for a in angles_deg:
        if not -45.0 < float(a) < 45.0:
            raise ConfigurationError(f"terrain: ramp angle must be within +-45 deg, got {a}")
    _check_ramp_start(ramp_start)
    if not (math.isfinite(platform_length) and platform_length >= 0.0):
        raise ConfigurationError(
            f"terrain: platform_length must be a number >= 0 m, got {platform_length}")
    xs, zs = [-start_length, ramp_start], [0.0, 0.0]
    for k, a in enumerate(angles_deg):
        rad = math.radians(float(a))
        xs.append(xs[-1] + ramp_length * math.cos(rad))
        zs.append(zs[-1] + ramp_length * math.sin(rad))
        last = k == len(angles_deg) - 1
        if last or platform_length > 0.0:
            xs.append(xs[-1] + (end_length if last else platform_length))
            zs.append(zs[-1])
    name = "ramp " + ", ".join(f"{float(a):+g} deg" for a in angles_deg)
    if heading_deg != 0.0:
        name += f", turned {float(heading_deg):+g} deg"
    return Terrain(tuple(xs), tuple(zs), width, name, math.radians(heading_deg),
                   ramp_start if heading_deg != 0.0 else 0.0)


def steps(step_height: float, step_length: float, step_count: int, ramp_start: float = 0.6,
          width: float = RAMP_WIDTH, start_length: float = 2.0, end_length: float = 3.0,
          heading_deg: float = 0.0) -> Terrain:
    """A start platform at z = 0, a flight of stairs, then a final platform.

    Each stair is a riser of :data:`RISER_RUN` (2 mm) along x that climbs
    ``step_height``, then a tread of ``step_length``; the last riser leads onto the
    final platform.

    Parameters
    ----------
    step_height : float
        Rise of each stair, m, nonzero, at most 0.1 in size (negative: down the stairs).
    step_length : float
        Tread of each stair along x, m, >= 0.05 (the toes, 18 mm in radius, then meet at
        most one riser at a time).
    step_count : int
        Number of stairs, 1 .. 50.
    ramp_start : float
        World x where the first riser begins, m.
    width, start_length, end_length, heading_deg :
        As :func:`ramps`.
    """
    if not (math.isfinite(step_height) and 0.0 < abs(step_height) <= 0.1):
        raise ConfigurationError(
            f"terrain: step_height must be a nonzero number within +-0.1 m, got {step_height}")
    if not (math.isfinite(step_length) and step_length >= 0.05):
        raise ConfigurationError(
            f"terrain: step_length must be a number >= 0.05 m, got {step_length}")
    if isinstance(step_count, bool) or not isinstance(step_count, int) \
            or not 1 <= step_count <= 50:
        raise ConfigurationError(
            f"terrain: step_count must be an integer in 1 .. 50, got {step_count!r}")
    _check_ramp_start(ramp_start)
    xs, zs = [-start_length, ramp_start], [0.0, 0.0]
    for k in range(step_count):
        xs.append(xs[-1] + RISER_RUN)
        zs.append(zs[-1] + step_height)
        xs.append(xs[-1] + (end_length if k == step_count - 1 else step_length))
        zs.append(zs[-1])
    name = (f"{step_count} stairs of {1000.0 * float(step_height):+g} mm, "
            f"{1000.0 * float(step_length):g} mm treads")
    if heading_deg != 0.0:
        name += f", turned {float(heading_deg):+g} deg"
    return Terrain(tuple(xs), tuple(zs), width, name, math.radians(heading_deg),
                   ramp_start if heading_deg != 0.0 else 0.0)


def make_terrain(kind: str = "flat", ramp_angle_deg: float = 10.0,
                 ramp_angles_deg: Sequence[float] | None = None, ramp_start: float = 0.6,
                 platform_length: float = 1.0, ramp_yaw_deg: float = 0.0,
                 ramp_width: float = RAMP_WIDTH, step_height: float = 0.03,
                 step_length: float = 0.3, step_count: int = 5) -> Terrain:
    """Build a terrain from the plant's options.

    Parameters
    ----------
    kind : {"flat", "ramp", "ramps", "steps"}
        Flat ground, one ramp, a sequence of ramps, or a flight of stairs.
    ramp_angle_deg : float
        Slope of the single ramp, deg.
    ramp_angles_deg : sequence of float, optional
        Slopes of a ramp sequence, deg (kind "ramps"; default four ramps of ramp_angle_deg).
    ramp_start : float
        World x where the (first) ramp or stair begins, m.
    platform_length : float
        Flat stretch between consecutive ramps, m, >= 0 (kind "ramps").
    ramp_yaw_deg : float
        Turn of the ramps or stairs about the vertical through (ramp_start, 0), deg,
        within +-60: the robot walking along +x meets a slope whose fall line is at this
        angle to its path (a side slope). 0: none.
    ramp_width : float
        Width of the ramp, ramps or stairs course, m.
    step_height, step_length : float
        Rise (m, negative: down) and tread (m) of each stair (kind "steps").
    step_count : int
        Number of stairs (kind "steps").
    """
    if kind == "flat":
        return flat()
    for name, value in (("platform_length", platform_length), ("ramp_yaw_deg", ramp_yaw_deg),
                        ("ramp_width", ramp_width), ("step_height", step_height),
                        ("step_length", step_length)):
        if isinstance(value, bool) or not isinstance(value, int | float) \
                or not math.isfinite(value):
            raise ConfigurationError(f"terrain: {name} must be a finite number, got {value!r}")
    if abs(ramp_yaw_deg) > MAX_RAMP_YAW_DEG:
        raise ConfigurationError(
            f"terrain: ramp_yaw_deg must be within +-{MAX_RAMP_YAW_DEG:g} deg, got {ramp_yaw_deg}")
    if not ramp_width > 0.0:
        raise ConfigurationError(f"terrain: ramp_width must be > 0 m, got {ramp_width}")
    course = {"ramp_start": ramp_start, "width": float(ramp_width),
              "heading_deg": float(ramp_yaw_deg)}
    if kind == "ramp":
        return ramps([ramp_angle_deg], **course)
    if kind == "ramps":
        angles = list(ramp_angles_deg) if ramp_angles_deg else [ramp_angle_deg] * 4
        return ramps(angles, platform_length=float(platform_length), **course)
    if kind == "steps":
        return steps(float(step_height), float(step_length), step_count, **course)
    raise ConfigurationError(
        f"terrain: unknown kind {kind!r}, expected one of {', '.join(TERRAIN_KINDS)}")
