"""Terrains: flat ground, a platform followed by a ramp, and ramp sequences.

A terrain is a piecewise-linear height profile z(x) (world x forward, up the ramp; z up),
extruded over a width in y. It yields the triangles the toes touch and the height and
normal the plant uses for its checks and its contact-force output.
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

TERRAIN_KINDS = ("flat", "ramp", "ramps")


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
    """

    x: tuple[float, ...]
    z: tuple[float, ...]
    width: float
    name: str = "terrain"
    _angles: tuple[float, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if len(self.x) != len(self.z) or len(self.x) < 2:
            raise ConfigurationError("terrain: x and z need the same length, at least 2 points")
        if any(b <= a for a, b in zip(self.x, self.x[1:], strict=False)):
            raise ConfigurationError("terrain: profile x must increase strictly")
        if not self.width > 0.0:
            raise ConfigurationError(f"terrain: width must be > 0 m, got {self.width}")
        angles = tuple(math.atan2(z1 - z0, x1 - x0) for x0, x1, z0, z1 in
                       zip(self.x, self.x[1:], self.z, self.z[1:], strict=False))
        object.__setattr__(self, "_angles", angles)

    def _segment(self, x: float) -> int:
        return min(max(bisect.bisect_right(self.x, x) - 1, 0), len(self.x) - 2)

    # ------------------------------------------------------------------ queries
    def height(self, x: float) -> float:
        """Ground height z at world x, m (the end values extend flat beyond the profile)."""
        if x <= self.x[0]:
            return float(self.z[0])
        if x >= self.x[-1]:
            return float(self.z[-1])
        i = self._segment(x)
        return self.z[i] + (x - self.x[i]) * math.tan(self._angles[i])

    def slope(self, x: float) -> float:
        """Slope angle at world x, rad (positive uphill along +x)."""
        return self._angles[self._segment(x)]

    def normal(self, x: float) -> np.ndarray:
        """Unit upward normal of the ground at world x."""
        a = self.slope(x)
        return np.array([-math.sin(a), 0.0, math.cos(a)])

    def signed_distance(self, p: np.ndarray) -> float:
        """Distance of point p above the ground segment under it, along its normal, m."""
        x, z = float(p[0]), float(p[2])
        i = self._segment(x)
        a = self._angles[i]
        # distance to the segment's plane through (x_i, z_i)
        return (z - self.z[i]) * math.cos(a) - (x - self.x[i]) * math.sin(a)

    def closest(self, p: np.ndarray) -> tuple[float, float, float]:
        """Signed distance of point p from the profile, and the contact normal there.

        The distance in the x-z plane from p to the polyline: the segment under p and
        its two neighbours, so that near a concave crease (a ramp's foot) p sees both
        faces, and above a convex crease (a ramp's top) the crease itself, with the
        normal pointing from the crease to p. Positive above the ground.

        Returns
        -------
        distance : float
            m, negative below the surface.
        nx, nz : float
            Unit normal of the contact (world x and z components).
        """
        x, z = float(p[0]), float(p[2])
        i = self._segment(x)
        last = len(self.x) - 2
        side = 1.0 if self.signed_distance(p) >= 0.0 else -1.0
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
            points += [[xi, -h, zi], [xi, h, zi]]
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


def flat(length: float = 60.0, width: float = 20.0, x_start: float = -10.0) -> Terrain:
    """Flat ground at z = 0, m."""
    return Terrain((x_start, x_start + length), (0.0, 0.0), width, "flat")


def ramps(angles_deg: Sequence[float], ramp_start: float = 0.6, ramp_length: float = RAMP_LENGTH,
          platform_length: float = 1.0, width: float = RAMP_WIDTH, start_length: float = 2.0,
          end_length: float = 3.0) -> Terrain:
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
        Flat stretch between consecutive ramps, m.
    width : float
        Width of the whole course, m.
    start_length : float
        Start platform behind x = 0, m.
    end_length : float
        Final platform after the last ramp, m.
    """
    if len(angles_deg) == 0:
        raise ConfigurationError("terrain: ramps needs at least one angle")
    for a in angles_deg:
        if not -45.0 < float(a) < 45.0:
            raise ConfigurationError(f"terrain: ramp angle must be within +-45 deg, got {a}")
    if not ramp_start > 0.4:
        raise ConfigurationError(
            f"terrain: ramp_start must be > 0.4 m (ahead of the front toes), got {ramp_start}")
    xs, zs = [-start_length, ramp_start], [0.0, 0.0]
    for k, a in enumerate(angles_deg):
        rad = math.radians(float(a))
        xs.append(xs[-1] + ramp_length * math.cos(rad))
        zs.append(zs[-1] + ramp_length * math.sin(rad))
        last = k == len(angles_deg) - 1
        xs.append(xs[-1] + (end_length if last else platform_length))
        zs.append(zs[-1])
    name = "ramp " + ", ".join(f"{float(a):+g} deg" for a in angles_deg)
    return Terrain(tuple(xs), tuple(zs), width, name)


def make_terrain(kind: str = "flat", ramp_angle_deg: float = 10.0,
                 ramp_angles_deg: Sequence[float] | None = None, ramp_start: float = 0.6
                 ) -> Terrain:
    """Build a terrain from the plant's options.

    Parameters
    ----------
    kind : {"flat", "ramp", "ramps"}
        Flat ground, one ramp, or a sequence of ramps.
    ramp_angle_deg : float
        Slope of the single ramp, deg.
    ramp_angles_deg : sequence of float, optional
        Slopes of a ramp sequence, deg (kind "ramps"; default four ramps of ramp_angle_deg).
    ramp_start : float
        World x where the (first) ramp begins, m.
    """
    if kind == "flat":
        return flat()
    if kind == "ramp":
        return ramps([ramp_angle_deg], ramp_start=ramp_start)
    if kind == "ramps":
        angles = list(ramp_angles_deg) if ramp_angles_deg else [ramp_angle_deg] * 4
        return ramps(angles, ramp_start=ramp_start)
    raise ConfigurationError(
        f"terrain: unknown kind {kind!r}, expected one of {', '.join(TERRAIN_KINDS)}")
