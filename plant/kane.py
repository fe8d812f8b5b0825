"""Equations of motion of the robot in minimal coordinates (Kane's method), jitted.

The numeric core of :class:`plant.minimal.MinimalPlant`, written as plain loops that
numba compiles to machine code (``NUMBA_DISABLE_JIT=1`` runs it as Python, for
debugging). Nothing here knows about components; all arrays are SI.

Every leg is a planar mechanism in the trunk's sagittal plane, so every body's frame is
the trunk frame turned about the body's -y axis by an angle that is a sum of the leg's
coordinates plus a constant, and every body point is a base point on the trunk plus a
sum of link vectors turned by such angles. A *chain table* (one row per body or point,
``chain_row``) says which: the reduced leg (femur, tibia with the foot fused; 2
coordinates) and the full leg (femur, transmission arm, rod, tibia, hinged foot; 3
coordinates: femur, tibia, ankle) are two tables for the same code. A link turned by
angle a maps its frame's (x, y, z) to the trunk frame's (c x - s y, -z, s x + c y).

Coordinates: trunk CoM ``p`` (world), rotation ``R`` (body to world), the legs' angles
``q`` (per leg: femur and tibia relative to the trunk, then the ankle rotation relative
to the tibia for the full leg). Velocities ``u``: CoM velocity (world), trunk angular
velocity (body frame), the angle rates. Each row's velocity Jacobian (CoM velocity,
angular velocity; body-frame components) and velocity-product accelerations give the mass
matrix ``M = sum J^T diag(m, I) J`` and Kane's generalized forces of gravity, inertia,
the motors and the tendon; the toe rows carry the contact forces. One linearly implicit
Euler step then solves ``(M + h C + h^2 K) du = h Q - h^2 K u``, with C and K the
damping and stiffness of the contact (friction included) and of the tendon, so the stiff
parts are stable at a 0.5-1 ms step.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

NL = 4
"""Legs."""

TERMS = 3
"""At most this many turned link vectors per row."""

ROW = 19 + 8 * TERMS
"""Width of a chain-table row: mass, inertia at zero angle (3x3, trunk frame), base point
(trunk frame, from the trunk CoM), angle offset, leg (-1: the trunk), number of terms,
angle coefficients (3); then per term: link vector (3), angle offset, coefficients (3),
unused."""


def chain_row(mass: float, inertia: np.ndarray, base, angle: tuple, terms: list,
              leg: int) -> np.ndarray:
    """One chain-table row.

    Parameters
    ----------
    mass : float
        kg (0 for a point such as the toe).
    inertia : ndarray
        3x3 inertia about the CoM in the trunk frame at zero angle, kg.m^2.
    base : array_like
        Base point in the trunk frame, from the trunk CoM, m.
    angle : (offset, coefficients)
        The row's frame angle: offset (rad) plus coefficients times the leg's coordinates.
    terms : list of (vector, offset, coefficients)
        Link vectors (link frame, m) turned by offset + coefficients . coordinates.
    leg : int
        Leg index, -1 for the trunk.
    """
    row = np.zeros(ROW)
    row[0] = mass
    row[1:10] = np.asarray(inertia, dtype=float).ravel()
    row[10:13] = base
    row[13] = angle[0]
    row[14] = leg
    row[15] = len(terms)
    row[16:16 + len(angle[1])] = angle[1]
    if len(terms) > TERMS:
        raise ValueError(f"at most {TERMS} link vectors per row")
    for k, (vec, offset, coef) in enumerate(terms):
        o = 19 + 8 * k
        row[o:o + 3] = vec
        row[o + 3] = offset
        row[o + 4:o + 4 + len(coef)] = coef
    return row


@njit(cache=True)
def _skew_into(out: np.ndarray, v: np.ndarray, sign: float) -> None:
    """Write sign * [v]x into the 3x3 view ``out``."""
    out[0, 0] = 0.0
    out[0, 1] = -sign * v[2]
    out[0, 2] = sign * v[1]
    out[1, 0] = sign * v[2]
    out[1, 1] = 0.0
    out[1, 2] = -sign * v[0]
    out[2, 0] = -sign * v[1]
    out[2, 1] = sign * v[0]
    out[2, 2] = 0.0


@njit(cache=True)
def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


@njit(cache=True)
def _mm(A, B):
    """A @ B by loops (BLAS calls cost more than the arithmetic at these sizes)."""
    n, m, q = A.shape[0], A.shape[1], B.shape[1]
    out = np.zeros((n, q))
    for i in range(n):
        for k in range(m):
            a = A[i, k]
            if a != 0.0:
                for j in range(q):
                    out[i, j] += a * B[k, j]
    return out


@njit(cache=True)
def _mtm(A, B):
    """A.T @ B by loops."""
    m, n, q = A.shape[0], A.shape[1], B.shape[1]
    out = np.zeros((n, q))
    for k in range(m):
        for i in range(n):
            a = A[k, i]
            if a != 0.0:
                for j in range(q):
                    out[i, j] += a * B[k, j]
    return out


@njit(cache=True)
def _mv(A, x):
    """A @ x by loops."""
    out = np.zeros(A.shape[0])
    for i in range(A.shape[0]):
        s = 0.0
        for k in range(A.shape[1]):
            s += A[i, k] * x[k]
        out[i] = s
    return out


@njit(cache=True)
def _mtv(A, x):
    """A.T @ x by loops."""
    out = np.zeros(A.shape[1])
    for k in range(A.shape[0]):
        a = x[k]
        if a != 0.0:
            for i in range(A.shape[1]):
                out[i] += A[k, i] * a
    return out


@njit(cache=True)
def terrain_closest(px, pz, tx, tz):
    """Signed distance (m) of (px, pz) from the polyline (tx, tz), and the contact normal.

    The same rule as :meth:`plant.terrain.Terrain.closest`.
    """
    n = tx.shape[0]
    last = n - 2
    i = np.searchsorted(tx, px, side="right") - 1
    i = min(max(i, 0), last)
    a = math.atan2(tz[i + 1] - tz[i], tx[i + 1] - tx[i])
    side = 1.0 if (pz - tz[i]) * math.cos(a) - (px - tx[i]) * math.sin(a) >= 0.0 else -1.0
    best_r, best_nx, best_nz = np.inf, 0.0, 1.0
    for j in (i, i - 1, i + 1):
        if j < 0 or j > last:
            continue
        x0, z0, x1, z1 = tx[j], tz[j], tx[j + 1], tz[j + 1]
        dx, dz = x1 - x0, z1 - z0
        length2 = dx * dx + dz * dz
        inv = 1.0 / math.sqrt(length2)
        nx, nz = -dz * inv, dx * inv
        t = ((px - x0) * dx + (pz - z0) * dz) / length2
        if (0.0 <= t <= 1.0) or (t < 0.0 and j == 0) or (t > 1.0 and j == last):
            r = abs((px - x0) * nx + (pz - z0) * nz)
        else:
            if t < 0.0:
                cx, cz = x0, z0
            else:
                cx, cz = x1, z1
            ex, ez = px - cx, pz - cz
            r = math.sqrt(ex * ex + ez * ez)
            if side > 0.0 and r > 1e-12:
                nx, nz = ex / r, ez / r
        if r < best_r:
            best_r, best_nx, best_nz = r, nx, nz
    return side * best_r, best_nx, best_nz


@njit(cache=True)
def contact(toe_world, toe_vel, toe_omega, tx, tz, half_width, radius, k, c, mu, zone,
            rolling):
    """Toe forces (world), normal forces, gaps, normals, and the damping / stiffness matrices.

    Normal: f_n = max(0, -k gap - c d(gap)/dt). Friction: -mu f_n v_t / zone below the
    friction zone, -mu f_n v_t / |v_t| above it, where v_t is the tangential velocity of
    the toe's centre, or with ``rolling`` (nonzero) of its contact point, which adds the
    toe's spin: ``omega x (-radius n)`` (then the force acts at the contact point, see
    :func:`contact_point_jacobian`). C and K are minus the derivatives of the toe force
    with respect to that velocity and the toe position (3 x 3 per toe).
    """
    F = np.zeros((NL, 3))
    Fn = np.zeros(NL)
    gaps = np.full(NL, np.inf)
    normals = np.zeros((NL, 3))
    C = np.zeros((NL, 3, 3))
    K = np.zeros((NL, 3, 3))
    for i in range(NL):
        if abs(toe_world[i, 1]) > half_width:
            continue
        dist, nx, nz = terrain_closest(toe_world[i, 0], toe_world[i, 2], tx, tz)
        gap = dist - radius
        gaps[i] = gap
        if gap >= 0.0:
            continue
        n = np.array([nx, 0.0, nz])
        v = toe_vel[i]
        rate = v[0] * nx + v[2] * nz
        fn = -k * gap - c * rate
        if fn <= 0.0:
            continue
        Fn[i] = fn
        normals[i] = n
        vt = v - rate * n
        if rolling != 0.0:    # + omega x (-r n) = r n x omega, tangential
            w = toe_omega[i]
            vt[0] += radius * (n[1] * w[2] - n[2] * w[1])
            vt[1] += radius * (n[2] * w[0] - n[0] * w[2])
            vt[2] += radius * (n[0] * w[1] - n[1] * w[0])
        speed = math.sqrt(vt[0] * vt[0] + vt[1] * vt[1] + vt[2] * vt[2])
        if speed < zone:
            gain = mu * fn / zone
            tang = np.zeros(3)
        else:
            gain = mu * fn / speed
            tang = vt / speed
        for a in range(3):
            F[i, a] = fn * n[a] - gain * vt[a]
            for b in range(3):
                nn = n[a] * n[b]
                P = (1.0 if a == b else 0.0) - nn
                K[i, a, b] = k * nn
                C[i, a, b] = c * nn + gain * (P - tang[a] * tang[b])
    return F, Fn, gaps, normals, C, K


@njit(cache=True)
def _turn_rows(a, c, s, origin):
    """Rows of world points (origin: their turn's centre on world x, m) or vectors
    (origin nan) turned about the vertical by the angle of cosine c and sine s."""
    out = a.copy()
    for i in range(a.shape[0]):
        x = a[i, 0] - origin if math.isfinite(origin) else a[i, 0]
        out[i, 0] = c * x - s * a[i, 1]
        out[i, 1] = s * x + c * a[i, 1]
        if math.isfinite(origin):
            out[i, 0] += origin
    return out


@njit(cache=True)
def terrain_contact(toe_world, toe_vel, toe_omega, terrain, model):
    """:func:`contact` on the terrain of ``model``: on a turned terrain (a heading, a
    nonzero ``terrain_sin``) the toes go into the profile's frame (s along the heading,
    across, z) about (``terrain_origin``, 0), and the forces, normals and matrices come
    back to the world's."""
    s = model[32]
    if s == 0.0:
        return contact(toe_world, toe_vel, toe_omega, terrain[0], terrain[1], model[1],
                       model[2], model[3], model[4], model[5], model[6], model[30])
    c, origin = model[31], model[33]
    F, Fn, gaps, normals, C, K = contact(
        _turn_rows(toe_world, c, -s, origin), _turn_rows(toe_vel, c, -s, np.nan),
        _turn_rows(toe_omega, c, -s, np.nan), terrain[0], terrain[1], model[1], model[2],
        model[3], model[4], model[5], model[6], model[30])
    turn = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    for i in range(NL):
        C[i] = _mm(turn, _mm(C[i], turn.T.copy()))
        K[i] = _mm(turn, _mm(K[i], turn.T.copy()))
    return (_turn_rows(F, c, s, np.nan), Fn, gaps, _turn_rows(normals, c, s, np.nan), C, K)


@njit(cache=True)
def terrain_distance(point, terrain, model):
    """Signed distance (m) of a world point from the terrain of ``model`` (as
    :func:`terrain_closest`, in the profile's frame on a turned terrain)."""
    px = point[0]
    s = model[32]
    if s != 0.0:
        px = model[33] + (point[0] - model[33]) * model[31] + point[1] * s
    return terrain_closest(px, point[2], terrain[0], terrain[1])[0]


@njit(cache=True)
def contact_point_jacobian(G, Gw, n, radius):
    """Velocity Jacobian of the contact point, ``G + radius [n]x Gw`` (3 x nd).

    ``G`` maps the generalised speeds to the toe centre's velocity, ``Gw`` to the toe
    body's angular velocity (world); the contact point is ``-radius n`` from the centre.
    """
    sk = np.zeros((3, 3))
    _skew_into(sk, n, radius)
    return G + _mm(sk, Gw)


@njit(cache=True)
def _cholesky_solve(A, b):
    """Solve A x = b for a symmetric positive definite A (small, dense)."""
    n = A.shape[0]
    L = np.zeros((n, n))
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if s <= 0.0:
            return np.full(n, np.nan)
        L[j, j] = math.sqrt(s)
        for i in range(j + 1, n):
            s = A[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / L[j, j]
    y = np.zeros(n)
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= L[i, k] * y[k]
        y[i] = s / L[i, i]
    x = np.zeros(n)
    for i in range(n - 1, -1, -1):
        s = y[i]
        for k in range(i + 1, n):
            s -= L[k, i] * x[k]
        x[i] = s / L[i, i]
    return x


@njit(cache=True)
def rotation_step(w, h):
    """Rotation matrix of a turn at the constant body rate ``w`` (rad/s) over ``h`` (s)."""
    phi = w * h
    angle = math.sqrt(phi[0] * phi[0] + phi[1] * phi[1] + phi[2] * phi[2])
    Kx = np.zeros((3, 3))
    _skew_into(Kx, phi, 1.0)
    out = np.eye(3) + Kx
    if angle < 1e-12:
        return out
    s1 = math.sin(angle) / angle - 1.0
    s2 = (1.0 - math.cos(angle)) / (angle * angle)
    return out + s1 * Kx + s2 * _mm(Kx, Kx)


@njit(cache=True)
def kinematics(R, q, u, chain, nc):
    """Points, joint Jacobians and velocity-product accelerations of every chain row.

    A row's velocity is ``v + R (w x S + Jq dq)`` (world) and its angular velocity
    ``w - (wq . dq) e_y`` (trunk frame), with ``dq`` its leg's angle rates.

    Returns
    -------
    S : (rows, 3) CoM (or point) relative to the trunk CoM, trunk frame, m.
    Jq : (rows, 3, nc) d(S)/d(leg angles), trunk frame, m/rad.
    wq : (rows, nc) the row's frame angle per leg angle (its angular velocity about -y).
    a_bias : (rows, 3) point accelerations at zero du/dt, trunk CoM's excluded, m/s^2.
    omega : (rows, 3) angular velocities, rad/s.
    alpha_bias : (rows, 3) angular accelerations at zero du/dt, rad/s^2.
    angle : (rows,) frame angles, rad.
    """
    rows = chain.shape[0]
    S = np.zeros((rows, 3))
    Jq = np.zeros((rows, 3, nc))
    wq = np.zeros((rows, nc))
    a_bias = np.zeros((rows, 3))
    omega = np.zeros((rows, 3))
    alpha_bias = np.zeros((rows, 3))
    angle = np.zeros(rows)
    w = u[3:6]
    sdot = np.zeros(3)
    sb = np.zeros(3)
    for r in range(rows):
        row = chain[r]
        for i in range(3):
            S[r, i] = row[10 + i]
            omega[r, i] = w[i]
            sdot[i] = 0.0
            sb[i] = 0.0
        leg = int(row[14])
        if leg >= 0:
            o = 6 + nc * leg
            for k in range(int(row[15])):
                t = 19 + 8 * k
                th = row[t + 3]
                thd = 0.0
                for j in range(nc):
                    th += row[t + 4 + j] * q[nc * leg + j]
                    thd += row[t + 4 + j] * u[o + j]
                c, s = math.cos(th), math.sin(th)
                X = c * row[t] - s * row[t + 1]
                Z = s * row[t] + c * row[t + 1]
                S[r, 0] += X
                S[r, 1] -= row[t + 2]
                S[r, 2] += Z
                # d/d(angle) of the turned vector is (-Z, 0, X); d2/d(angle)2 is -(X, 0, Z)
                for j in range(nc):
                    cj = row[t + 4 + j]
                    if cj != 0.0:
                        Jq[r, 0, j] -= cj * Z
                        Jq[r, 2, j] += cj * X
                sdot[0] -= thd * Z
                sdot[2] += thd * X
                sb[0] -= thd * thd * X
                sb[2] -= thd * thd * Z
            th = row[13]
            thd = 0.0
            for j in range(nc):
                cj = row[16 + j]
                th += cj * q[nc * leg + j]
                thd += cj * u[o + j]
                wq[r, j] = cj
            angle[r] = th
            omega[r, 1] -= thd
            # -rate * (w x e_y), with w x e_y = (-w_z, 0, w_x)
            alpha_bias[r, 0] = thd * w[2]
            alpha_bias[r, 2] = -thd * w[0]
        wxs = _cross(w, S[r])
        c1 = _cross(w, wxs)
        c2 = _cross(w, sdot)
        for i in range(3):
            a_bias[r, i] = c1[i] + 2.0 * c2[i] + sb[i]
    return S, Jq, wq, a_bias, omega, alpha_bias, angle


@njit(cache=True)
def jacobians(R, S, Jq, wq, chain, nc):
    """Full velocity Jacobians (rows x 6 x nd: point velocity, angular velocity; trunk
    frame) from :func:`kinematics`' compact ones (for diagnostics, not the step)."""
    rows = S.shape[0]
    J = np.zeros((rows, 6, 6 + NL * nc))
    for r in range(rows):
        for i in range(3):
            for k in range(3):
                J[r, i, k] = R[k, i]
            J[r, 3 + i, 3 + i] = 1.0
        _skew_into(J[r, 0:3, 3:6], S[r], -1.0)
        leg = int(chain[r, 14])
        if leg >= 0:
            o = 6 + nc * leg
            for j in range(nc):
                for i in range(3):
                    J[r, i, o + j] = Jq[r, i, j]
                J[r, 4, o + j] = -wq[r, j]
    return J


@njit(cache=True)
def inertias(chain, angle):
    """Inertia of every row about its CoM, trunk-frame components (rows x 3 x 3).

    ``Ry I0 Ry^T`` with ``Ry`` the turn about the trunk's -y axis, written out (the
    general small-matrix product cost more than everything else in the step).
    """
    rows = chain.shape[0]
    out = np.zeros((rows, 3, 3))
    for r in range(rows):
        if chain[r, 0] == 0.0:
            continue
        c, s = math.cos(angle[r]), math.sin(angle[r])
        xx, xy, xz = chain[r, 1], chain[r, 2], chain[r, 3]
        yy, yz, zz = chain[r, 5], chain[r, 6], chain[r, 9]
        # rows of Ry I0: Ry = [[c, 0, -s], [0, 1, 0], [s, 0, c]]
        a0, a1, a2 = c * xx - s * xz, c * xy - s * yz, c * xz - s * zz
        b0, b2 = s * xx + c * xz, s * xz + c * zz
        out[r, 0, 0] = a0 * c - a2 * s
        out[r, 0, 1] = a1
        out[r, 0, 2] = a0 * s + a2 * c
        out[r, 1, 1] = yy
        out[r, 1, 2] = xy * s + yz * c
        out[r, 2, 2] = b0 * s + b2 * c
        out[r, 1, 0] = out[r, 0, 1]
        out[r, 2, 0] = out[r, 0, 2]
        out[r, 2, 1] = out[r, 1, 2]
    return out


@njit(cache=True)
def tendon(a, rate, model):
    """Tendon of one leg at ankle rotation ``a`` (rad) and rate (rad/s).

    Returns the generalized torque on the ankle (N.m), its stiffness and damping (minus
    its derivatives, N.m/rad and N.m.s/rad) and the extension (m). The law is
    ``plant.leg.tendon_force``: preload + k e, a stop of stiffness k_stop below zero
    extension and beyond the stroke, damping throughout.
    """
    F0, F1, D0, D1, p0, p1 = model[96], model[97], model[98], model[99], model[100], model[101]
    phi = model[102] + a
    c, s = math.cos(phi), math.sin(phi)
    rx, ry = c * p0 - s * p1, s * p0 + c * p1          # foot point from D, tibia frame
    vx, vy = D0 + rx - F0, D1 + ry - F1
    length = math.sqrt(vx * vx + vy * vy)
    dl = (vx * -ry + vy * rx) / length                   # d(length)/d(a), m/rad
    e = length - model[103]
    k, k_stop, stroke = model[104], model[105], model[106]
    f = model[107] + k * e + model[108] * dl * rate
    stiff = k
    if e < 0.0:
        f += (k_stop - k) * e
        stiff = k_stop
    elif e > stroke:
        f += k_stop * (e - stroke)
        stiff = k + k_stop
    return -f * dl, stiff * dl * dl, model[108] * dl * dl, e


# ---------------------------------------------------------------------- packed interface
# Calls from Python cost about 2 us per array argument (numba unboxes each one), more
# than the arithmetic of a step: the component passes a handful of arrays. The model's
# scalar constants are packed into one float vector; these slices say where each one is.
MODEL = {name: slice(a, b) for name, a, b in (
    ("gravity", 0, 1), ("half_width", 1, 2), ("radius", 2, 3), ("k", 3, 4), ("c", 4, 5),
    ("mu", 5, 6), ("zone", 6, 7), ("knee_offset", 7, 8), ("motor_limits", 8, 9),
    ("speed_band", 9, 10), ("torque_limit", 10, 18), ("speed_limit", 18, 26),
    ("trunk_com", 26, 29), ("coordinates_per_leg", 29, 30), ("rolling_toes", 30, 31),
    ("terrain_cos", 31, 32), ("terrain_sin", 32, 33), ("terrain_origin", 33, 34),
    ("hips", 36, 48),
    ("tendon_tibia_point", 96, 98), ("ankle", 98, 100), ("tendon_foot_point", 100, 102),
    ("foot_angle", 102, 103), ("tendon_free_length", 103, 104), ("tendon_k", 104, 105),
    ("tendon_stop_k", 105, 106), ("tendon_stroke", 106, 107), ("tendon_preload", 107, 108),
    ("tendon_damping", 108, 109))}
MODEL_SIZE = 109
OUT_PER_LEG = 9
OUT_SIZE = OUT_PER_LEG * NL + 12 + 8 + NL + 1
"""Outputs per leg (hip angle, hip rate, knee angle, knee rate, toe x, toe y, normal
force, tendon extension, ankle rotation), body (x, y, z, roll, pitch, yaw, wx, wy, wz,
vx, vy, vz), applied torques (8), toe gaps (m) and the height of the body's reference
point above the ground (m)."""


def state_size(nc: int) -> int:
    """Length of the state vector (p, R, q, u) for ``nc`` coordinates per leg."""
    return 3 + 9 + NL * nc + 6 + NL * nc


@njit(cache=True)
def _unpack(state, nc):
    nq = NL * nc
    return (state[0:3], state[3:12].reshape((3, 3)), state[12:12 + nq],
            state[12 + nq:18 + 2 * nq])


@njit(cache=True)
def _motor(command, speed, model):
    """Saturation and speed limit (plant.actuator.applied_torque, the same law)."""
    out = np.empty(8)
    band = model[9]
    for i in range(8):
        limit, vmax = model[10 + i], model[18 + i]
        tau = min(max(command[i], -limit), limit)
        if model[8] != 0.0 and tau * speed[i] > 0.0:
            width = max(band * vmax, 1e-9)
            avail = limit * min(max((vmax - abs(speed[i])) / width, 0.0), 1.0)
            tau = min(max(tau, -avail), avail)
        out[i] = tau
    return out


@njit(cache=True)
def _toes(p, R, u, S, Jq, wq, nc, spin):
    """World positions, velocities and world velocity Jacobians of the toe rows (the
    last NL rows, toe ``leg`` on leg ``leg``): ``G = [I, -R [S]x, R Jq]``; and, when
    ``spin`` is nonzero (else zeros), the angular velocities (world) of the bodies that
    carry the toes and their Jacobians, ``Gw = [0, R, -R e_y wq]``."""
    nd = u.shape[0]
    first = S.shape[0] - NL
    toe_world = np.zeros((NL, 3))
    toe_vel = np.zeros((NL, 3))
    toe_omega = np.zeros((NL, 3))
    G = np.zeros((NL, 3, nd))
    Gw = np.zeros((NL, 3, nd))
    sk = np.zeros((3, 3))
    for leg in range(NL):
        r = first + leg
        o = 6 + nc * leg
        _skew_into(sk, S[r], -1.0)
        Rs = _mm(R, sk)
        RJ = _mm(R, Jq[r])
        for i in range(3):
            G[leg, i, i] = 1.0
            for k in range(3):
                G[leg, i, 3 + k] = Rs[i, k]
            for j in range(nc):
                G[leg, i, o + j] = RJ[i, j]
        toe_world[leg] = p + _mv(R, S[r])
        toe_vel[leg] = _mv(G[leg], u)
        if spin != 0.0:
            for i in range(3):
                for k in range(3):
                    Gw[leg, i, 3 + k] = R[i, k]
                for j in range(nc):
                    Gw[leg, i, o + j] = -wq[r, j] * R[i, 1]
            toe_omega[leg] = _mv(Gw[leg], u)
    return toe_world, toe_vel, toe_omega, G, Gw


@njit(cache=True)
def advance(state, torque, h, substeps, model, chain, terrain):
    """Advance ``state`` in place by ``substeps`` linearly implicit Euler steps of ``h``.

    Returns False when the step's matrix stopped being positive definite or the state
    left the reals (the caller raises StepFailed).
    """
    nc = int(model[29])
    nd = 6 + NL * nc
    p, R, q, u = _unpack(state, nc)
    rows = chain.shape[0]
    g = np.array([0.0, 0.0, -model[0]])
    for _ in range(substeps):
        S, Jq, wq, a_bias, omega, alpha_bias, angle = kinematics(R, q, u, chain, nc)
        inertia = inertias(chain, angle)
        g_body = _mtv(R, g)
        M = np.zeros((nd, nd))
        Q = np.zeros(nd)
        # Kane's sums by blocks (v: CoM velocity, w: trunk rate, L: a leg's angles), the
        # v rows in the trunk frame until the end: J_b = [R^T, -[S]x, Jq; 0, I, -e_y wq]
        m_sum = 0.0
        mS = np.zeros(3)
        f_sum = np.zeros(3)
        vL = np.zeros((3, nd))
        for r in range(rows):
            m = chain[r, 0]
            if m == 0.0:
                continue
            Sr = S[r]
            Ib = inertia[r]
            tau = -(_mv(Ib, alpha_bias[r]) + _cross(omega[r], _mv(Ib, omega[r])))
            f = np.empty(3)
            for i in range(3):
                f[i] = m * (g_body[i] - a_bias[r, i])
                f_sum[i] += f[i]
                mS[i] += m * Sr[i]
            m_sum += m
            ss = Sr[0] * Sr[0] + Sr[1] * Sr[1] + Sr[2] * Sr[2]
            for i in range(3):        # w-w: m ([S]x^T [S]x) + I = m (S.S I - S S^T) + I
                for k in range(3):
                    M[3 + i, 3 + k] += m * ((ss if i == k else 0.0) - Sr[i] * Sr[k]) + Ib[i, k]
            sxf = _cross(Sr, f)
            for i in range(3):
                Q[3 + i] += sxf[i] + tau[i]
            leg = int(chain[r, 14])
            if leg < 0:
                continue
            o = 6 + nc * leg
            for j in range(nc):
                jv = Jq[r, :, j]
                cj = wq[r, j]
                sxj = _cross(Sr, jv)
                for i in range(3):
                    vL[i, o + j] += m * jv[i]
                    M[3 + i, o + j] += m * sxj[i] - cj * Ib[i, 1]
                Q[o + j] += jv[0] * f[0] + jv[1] * f[1] + jv[2] * f[2] - cj * tau[1]
                for k in range(j, nc):
                    M[o + j, o + k] += (m * (jv[0] * Jq[r, 0, k] + jv[1] * Jq[r, 1, k]
                                             + jv[2] * Jq[r, 2, k])
                                        + cj * wq[r, k] * Ib[1, 1])
        # the v rows, turned to the world: v-v m I, v-w -R [mS]x, v-L R (m Jq)
        sk = np.zeros((3, 3))
        _skew_into(sk, mS, -1.0)
        Rsk = _mm(R, sk)
        RvL = _mm(R, vL)
        Rf = _mv(R, f_sum)
        for i in range(3):
            M[i, i] = m_sum
            Q[i] = Rf[i]
            for k in range(3):
                M[i, 3 + k] = Rsk[i, k]
            for j in range(6, nd):
                M[i, j] = RvL[i, j]
        for i in range(nd):           # symmetric: fill the lower triangle
            for k in range(i + 1, nd):
                M[k, i] = M[i, k]
        A = M
        for leg in range(NL):
            o = 6 + nc * leg
            Q[o] += torque[2 * leg]
            Q[o + 1] += torque[2 * leg + 1]
            if nc == 3:
                tau, k_t, c_t, _ = tendon(q[nc * leg + 2], u[o + 2], model)
                Q[o + 2] += tau
                A[o + 2, o + 2] += h * c_t + h * h * k_t
                Q[o + 2] -= h * k_t * u[o + 2]
        toe_world, toe_vel, toe_omega, G, Gw = _toes(p, R, u, S, Jq, wq, nc, model[30])
        F, Fn, gaps, normals, C, K = terrain_contact(toe_world, toe_vel, toe_omega, terrain,
                                                     model)
        rhs = h * Q
        for leg in range(NL):
            if Fn[leg] <= 0.0:
                continue
            if model[30] != 0.0:
                Gl = contact_point_jacobian(G[leg], Gw[leg], normals[leg], model[2])
            else:
                Gl = G[leg]
            rhs += h * _mtv(Gl, F[leg])
            A += _mtm(Gl, _mm(h * C[leg] + h * h * K[leg], Gl))
            rhs -= h * h * _mtv(Gl, _mv(K[leg], _mv(Gl, u)))
        du = _cholesky_solve(A, rhs)
        if not np.all(np.isfinite(du)):
            return False
        u += du
        p += h * u[0:3]
        R[:, :] = _mm(R, rotation_step(u[3:6], h))
        q += h * u[6:]
    # keep R a rotation against round-off (Gram-Schmidt on its columns)
    c0 = R[:, 0] / math.sqrt(R[0, 0] ** 2 + R[1, 0] ** 2 + R[2, 0] ** 2)
    c1 = R[:, 1] - (c0[0] * R[0, 1] + c0[1] * R[1, 1] + c0[2] * R[2, 1]) * c0
    c1 = c1 / math.sqrt(c1[0] ** 2 + c1[1] ** 2 + c1[2] ** 2)
    R[:, 0] = c0
    R[:, 1] = c1
    R[:, 2] = _cross(c0, c1)
    return np.all(np.isfinite(u)) and np.all(np.isfinite(p))


@njit(cache=True)
def outputs(state, model, chain, terrain, torque, out):
    """Write the outputs of ``state`` into ``out`` (layout: ``OUT_SIZE``)."""
    nc = int(model[29])
    p, R, q, u = _unpack(state, nc)
    S, Jq, wq, a_bias, omega, alpha_bias, angle = kinematics(R, q, u, chain, nc)
    rows = chain.shape[0]
    toe_world, toe_vel, toe_omega, G, Gw = _toes(p, R, u, S, Jq, wq, nc, model[30])
    Fn, gaps = terrain_contact(toe_world, toe_vel, toe_omega, terrain, model)[1:3]
    for leg in range(NL):
        o = OUT_PER_LEG * leg
        j = nc * leg
        toe = S[rows - NL + leg]
        out[o] = q[j]
        out[o + 1] = u[6 + j]
        out[o + 2] = q[j + 1] + model[7]
        out[o + 3] = u[7 + j]
        out[o + 4] = toe[0] - model[36 + 3 * leg]
        out[o + 5] = toe[2] - model[38 + 3 * leg]
        out[o + 6] = Fn[leg]
        if nc == 3:
            out[o + 7] = tendon(q[j + 2], u[8 + j], model)[3]
            out[o + 8] = q[j + 2]
        else:
            out[o + 7] = 0.0
            out[o + 8] = 0.0
    b = OUT_PER_LEG * NL
    out[b:b + 3] = p
    out[b + 3] = math.atan2(R[2, 1], R[2, 2])
    out[b + 4] = math.asin(max(-1.0, min(1.0, -R[2, 0])))
    out[b + 5] = math.atan2(R[1, 0], R[0, 0])
    out[b + 6:b + 9] = u[3:6]
    out[b + 9:b + 12] = u[0:3]
    out[b + 12:b + 20] = torque
    out[b + 20:b + 24] = gaps
    body = p - _mv(R, model[26:29])          # the body's reference point (world)
    out[b + 24] = terrain_distance(body, terrain, model)
    return 0


STATUS = ("ok", "the state became NaN or inf (or the step's matrix singular)",
          "an input is not finite", "the body went below the ground",
          "a toe sank more than half its radius into the ground")
"""Meaning of the status codes :func:`step` returns."""


@njit(cache=True)
def step(state, command, model, chain, terrain, h, substeps, out):
    """Motor model, ``substeps`` integration steps of ``h`` s, then the outputs.

    Returns a status code (``STATUS``): 0, or 1 when the state stopped being finite (or
    the step's matrix singular), 2 when a command is not finite (nothing is done), 3
    when the body's reference point is below the ground, 4 when a toe sank more than
    half its radius into it.
    """
    for i in range(8):
        if not math.isfinite(command[i]):
            return 2
    nc = int(model[29])
    u = _unpack(state, nc)[3]
    speed = np.empty(8)
    for leg in range(NL):
        speed[2 * leg] = u[6 + nc * leg]
        speed[2 * leg + 1] = u[7 + nc * leg]
    torque = _motor(command, speed, model)
    if not advance(state, torque, h, substeps, model, chain, terrain):
        return 1
    outputs(state, model, chain, terrain, torque, out)
    b = OUT_PER_LEG * NL
    if out[b + 24] < 0.0:
        return 3
    for leg in range(NL):
        if out[b + 20 + leg] < -0.5 * model[2]:
            return 4
    return 0
