"""Equations of motion of the reduced robot in minimal coordinates (Kane's method), jitted.

The numeric core of :class:`plant.minimal.MinimalPlant`, written as plain loops that
numba compiles to machine code (set ``NUMBA_DISABLE_JIT=1`` to run it as Python, for
debugging). Nothing here knows about components; all arrays are SI.

Bodies (9): the trunk, the four femurs, the four tibias (legs in ``plant.LEGS``
order). Coordinates: trunk CoM ``p`` (world), rotation ``R`` (body to world), link
angles ``ang`` (femur, tibia per leg, relative to the trunk, toe forward positive).
Velocities ``u`` (14): CoM velocity (world), trunk angular velocity (body frame),
link angle rates. A link turned by angle a maps its frame's (x, y, z) to the body
frame's (c x - s y, -z, s x + c y): it rotates about the body's -y axis.

Each body's velocity Jacobian ``J[b]`` (6 x 14: linear velocity of its CoM and angular
velocity, body-frame components) and velocity-product accelerations give the mass
matrix ``M = sum J^T diag(m, I) J`` and the generalized forces of gravity, inertia and
the motors; the toe Jacobians carry the contact forces. One linearly implicit Euler
step then solves ``(M + h C + h^2 K) du = h Q - h^2 K u`` with C and K the contact's
damping and stiffness matrices (friction included), so the stiff contact is stable at
a 1 ms step.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

NB = 9      # bodies
ND = 14     # degrees of freedom
NL = 4      # legs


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
def kinematics(R, ang, u, hips, femur_com, tibia_com, toe2, l1):
    """Body CoM points, Jacobians and velocity-product accelerations (body frame).

    Returns
    -------
    S : (9, 3) CoM of each body relative to the trunk CoM, m.
    J : (9, 6, 14) velocity Jacobians (CoM velocity, angular velocity).
    a_bias : (9, 3) CoM accelerations at zero du/dt (trunk CoM acceleration excluded), m/s^2.
    omega : (9, 3) angular velocities, rad/s.
    alpha_bias : (9, 3) angular accelerations at zero du/dt, rad/s^2.
    toe : (4, 3) toe centres relative to the trunk CoM, m.
    toe_J : (4, 3, 14) toe velocity Jacobians.
    knee : (4, 3) knee pivots relative to the trunk CoM, m.
    """
    S = np.zeros((NB, 3))
    J = np.zeros((NB, 6, ND))
    a_bias = np.zeros((NB, 3))
    omega = np.zeros((NB, 3))
    alpha_bias = np.zeros((NB, 3))
    toe = np.zeros((NL, 3))
    toe_J = np.zeros((NL, 3, ND))
    knee = np.zeros((NL, 3))
    w = u[3:6]
    for b in range(NB):
        for i in range(3):
            for k in range(3):
                J[b, i, k] = R[k, i]
            J[b, 3 + i, 3 + i] = 1.0
            omega[b, i] = w[i]
    fa = np.zeros(3)
    ka = np.zeros(3)
    ta = np.zeros(3)
    oa = np.zeros(3)
    for leg in range(NL):
        ah, at = ang[2 * leg], ang[2 * leg + 1]
        rh, rt = u[6 + 2 * leg], u[7 + 2 * leg]
        ch, sh, ct, st = math.cos(ah), math.sin(ah), math.cos(at), math.sin(at)
        fa[0] = ch * femur_com[0] - sh * femur_com[1]
        fa[1] = -femur_com[2]
        fa[2] = sh * femur_com[0] + ch * femur_com[1]
        ka[0] = l1 * sh
        ka[1] = 0.0
        ka[2] = -l1 * ch
        ta[0] = ct * tibia_com[0] - st * tibia_com[1]
        ta[1] = -tibia_com[2]
        ta[2] = st * tibia_com[0] + ct * tibia_com[1]
        oa[0] = ct * toe2[0] - st * toe2[1]
        oa[1] = 0.0
        oa[2] = st * toe2[0] + ct * toe2[1]
        f, t = 1 + leg, 1 + NL + leg
        ch_col, ck_col = 6 + 2 * leg, 7 + 2 * leg
        for i in range(3):
            knee[leg, i] = hips[leg, i] + ka[i]
            S[f, i] = hips[leg, i] + fa[i]
            S[t, i] = knee[leg, i] + ta[i]
            toe[leg, i] = knee[leg, i] + oa[i]
        _skew_into(J[f, 0:3, 3:6], S[f], -1.0)
        _skew_into(J[t, 0:3, 3:6], S[t], -1.0)
        # d/da of a turned vector v is (-v_z, 0, v_x); d2/da2 is -v
        J[f, 0, ch_col], J[f, 2, ch_col] = -fa[2], fa[0]
        J[t, 0, ch_col], J[t, 2, ch_col] = -ka[2], ka[0]
        J[t, 0, ck_col], J[t, 2, ck_col] = -ta[2], ta[0]
        J[f, 4, ch_col] = -1.0
        J[t, 4, ck_col] = -1.0
        sdot_f = np.array([-fa[2] * rh, 0.0, fa[0] * rh])
        sdot_t = np.array([-ka[2] * rh - ta[2] * rt, 0.0, ka[0] * rh + ta[0] * rt])
        for b, sdot, sb in ((f, sdot_f, -fa * rh * rh),
                            (t, sdot_t, -ka * rh * rh - ta * rt * rt)):
            wxs = _cross(w, S[b])
            c1 = _cross(w, wxs)
            c2 = _cross(w, sdot)
            for i in range(3):
                a_bias[b, i] = c1[i] + 2.0 * c2[i] + sb[i]
        omega[f, 1] -= rh
        omega[t, 1] -= rt
        # -rate * (w x e_y), with w x e_y = (-w_z, 0, w_x)
        alpha_bias[f, 0], alpha_bias[f, 2] = rh * w[2], -rh * w[0]
        alpha_bias[t, 0], alpha_bias[t, 2] = rt * w[2], -rt * w[0]
        for i in range(3):
            for k in range(3):
                toe_J[leg, i, k] = R[k, i]
        _skew_into(toe_J[leg, :, 3:6], toe[leg], -1.0)
        toe_J[leg, 0, ch_col], toe_J[leg, 2, ch_col] = -ka[2], ka[0]
        toe_J[leg, 0, ck_col], toe_J[leg, 2, ck_col] = -oa[2], oa[0]
    return S, J, a_bias, omega, alpha_bias, toe, toe_J, knee


@njit(cache=True)
def inertias(ang, trunk_I, femur_I0, tibia_I0):
    """Inertia of each body about its CoM, body-frame components (9 x 3 x 3)."""
    out = np.zeros((NB, 3, 3))
    out[0] = trunk_I
    Ry = np.zeros((3, 3))
    for leg in range(NL):
        for b, a, I0 in ((1 + leg, ang[2 * leg], femur_I0),
                         (1 + NL + leg, ang[2 * leg + 1], tibia_I0)):
            c, s = math.cos(a), math.sin(a)
            Ry[0, 0], Ry[0, 2], Ry[1, 1], Ry[2, 0], Ry[2, 2] = c, -s, 1.0, s, c
            out[b] = _mm(_mm(Ry, I0), Ry.T)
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
def contact(toe_world, toe_vel, tx, tz, half_width, radius, k, c, mu, zone):
    """Toe forces (world), normal forces, gaps, and the damping / stiffness matrices.

    Normal: f_n = max(0, -k gap - c d(gap)/dt). Friction: -mu f_n v_t / zone below the
    friction zone, -mu f_n v_t / |v_t| above it. C and K are minus the derivatives of
    the toe force with respect to the toe velocity and position (3 x 3 per toe).
    """
    F = np.zeros((NL, 3))
    Fn = np.zeros(NL)
    gaps = np.full(NL, np.inf)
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
        vt = v - rate * n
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
    return F, Fn, gaps, C, K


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
def advance(p, R, ang, u, torque, h, substeps, gravity, mass, trunk_I, femur_I0, tibia_I0,
            hips, femur_com, tibia_com, toe2, l1, tx, tz, half_width, radius, k, c, mu, zone):
    """Advance the state in place by ``substeps`` linearly implicit Euler steps of ``h``.

    Returns False when the linear system stopped being positive definite or the state
    left the reals (the caller raises StepFailed).
    """
    g = np.array([0.0, 0.0, -gravity])
    for _ in range(substeps):
        S, J, a_bias, omega, alpha_bias, toe, toe_J, knee = kinematics(
            R, ang, u, hips, femur_com, tibia_com, toe2, l1)
        I = inertias(ang, trunk_I, femur_I0, tibia_I0)
        g_body = _mtv(R, g)
        M = np.zeros((ND, ND))
        Q = np.zeros(ND)
        cols = np.zeros(8, dtype=np.int64)
        Jc = np.zeros((6, 8))
        fb = np.zeros(6)
        for b in range(NB):
            # the body's nonzero Jacobian columns: trunk 0..5, then its leg's angles
            nc = 6
            for j in range(6):
                cols[j] = j
            if b > 0:
                leg = (b - 1) % NL
                cols[6] = 6 + 2 * leg
                nc = 7
                if b > NL:
                    cols[7] = 7 + 2 * leg
                    nc = 8
            for i in range(6):
                for j in range(nc):
                    Jc[i, j] = J[b, i, cols[j]]
            Ib = I[b]
            Iw = _mv(Ib, omega[b])
            Ia = _mv(Ib, alpha_bias[b])
            gyro = Ia + _cross(omega[b], Iw)
            for i in range(3):
                fb[i] = mass[b] * (g_body[i] - a_bias[b, i])
                fb[3 + i] = -gyro[i]
            # diag(m, I) @ Jc
            MJ = np.zeros((6, nc))
            for j in range(nc):
                for i in range(3):
                    MJ[i, j] = mass[b] * Jc[i, j]
                    MJ[3 + i, j] = (Ib[i, 0] * Jc[3, j] + Ib[i, 1] * Jc[4, j]
                                    + Ib[i, 2] * Jc[5, j])
            for a in range(nc):
                qa = 0.0
                for i in range(6):
                    qa += Jc[i, a] * fb[i]
                Q[cols[a]] += qa
                for c2 in range(nc):
                    s = 0.0
                    for i in range(6):
                        s += Jc[i, a] * MJ[i, c2]
                    M[cols[a], cols[c2]] += s
        for i in range(ND - 6):
            Q[6 + i] += torque[i]
        toe_world = np.zeros((NL, 3))
        G = np.zeros((NL, 3, ND))
        toe_vel = np.zeros((NL, 3))
        for leg in range(NL):
            G[leg] = _mm(R, toe_J[leg])
            toe_world[leg] = p + _mv(R, toe[leg])
            toe_vel[leg] = _mv(G[leg], u)
        F, Fn, gaps, C, K = contact(toe_world, toe_vel, tx, tz, half_width, radius, k, c,
                                    mu, zone)
        A = M.copy()
        rhs = h * Q
        for leg in range(NL):
            if Fn[leg] <= 0.0:
                continue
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
        ang += h * u[6:]
    # keep R a rotation against round-off (Gram-Schmidt on its columns)
    c0 = R[:, 0] / math.sqrt(R[0, 0] ** 2 + R[1, 0] ** 2 + R[2, 0] ** 2)
    c1 = R[:, 1] - (c0[0] * R[0, 1] + c0[1] * R[1, 1] + c0[2] * R[2, 1]) * c0
    c1 = c1 / math.sqrt(c1[0] ** 2 + c1[1] ** 2 + c1[2] ** 2)
    R[:, 0] = c0
    R[:, 1] = c1
    R[:, 2] = _cross(c0, c1)
    return np.all(np.isfinite(u)) and np.all(np.isfinite(p))


# ---------------------------------------------------------------------- packed interface
# Calls from Python cost about 2 us per array argument (numba unboxes each one), more
# than the arithmetic of a step: the component passes three arrays. The model's
# constants are packed into one float vector; these slices say where each one is.
MODEL = {name: slice(a, b) for name, a, b in (
    ("mass", 0, 9), ("trunk_I", 9, 18), ("femur_I0", 18, 27), ("tibia_I0", 27, 36),
    ("hips", 36, 48), ("femur_com", 48, 51), ("tibia_com", 51, 54), ("toe2", 54, 56),
    ("l1", 56, 57), ("gravity", 57, 58), ("half_width", 58, 59), ("radius", 59, 60),
    ("k", 60, 61), ("c", 61, 62), ("mu", 62, 63), ("zone", 63, 64),
    ("torque_limit", 64, 72), ("speed_limit", 72, 80), ("speed_band", 80, 81),
    ("motor_limits", 81, 82), ("knee_offset", 82, 83), ("trunk_com", 83, 86))}
MODEL_SIZE = 86
STATE = {"p": slice(0, 3), "R": slice(3, 12), "ang": slice(12, 20), "u": slice(20, 34)}
STATE_SIZE = 34
OUT_SIZE = 7 * NL + 12 + 8 + NL + 1
"""Outputs per leg (hip angle, hip rate, knee angle, knee rate, toe x, toe y, normal
force), body (x, y, z, roll, pitch, yaw, wx, wy, wz, vx, vy, vz), applied torques (8),
toe gaps (m) and the body reference point's height above the ground (m)."""


@njit(cache=True)
def _unpack_state(state):
    return (state[0:3], state[3:12].reshape((3, 3)), state[12:20], state[20:34])


@njit(cache=True)
def _motor(command, speed, model):
    """Saturation and speed limit (plant.actuator.applied_torque, the same law)."""
    out = np.empty(8)
    limit, vmax, band = model[64:72], model[72:80], model[80]
    for i in range(8):
        tau = min(max(command[i], -limit[i]), limit[i])
        if model[81] != 0.0 and tau * speed[i] > 0.0:
            width = max(band * vmax[i], 1e-9)
            avail = limit[i] * min(max((vmax[i] - abs(speed[i])) / width, 0.0), 1.0)
            tau = min(max(tau, -avail), avail)
        out[i] = tau
    return out


@njit(cache=True)
def outputs(state, model, terrain, torque, out):
    """Write the outputs of ``state`` into ``out`` (layout: ``OUT_SIZE``)."""
    p, R, ang, u = _unpack_state(state)
    hips = model[36:48].reshape((NL, 3))
    S, J, a_bias, omega, alpha_bias, toe, toe_J, knee = kinematics(
        R, ang, u, hips, model[48:51], model[51:54], model[54:56], model[56])
    toe_world = np.zeros((NL, 3))
    toe_vel = np.zeros((NL, 3))
    for leg in range(NL):
        toe_world[leg] = p + _mv(R, toe[leg])
        toe_vel[leg] = _mv(R, _mv(toe_J[leg], u))
    F, Fn, gaps, C, K = contact(toe_world, toe_vel, terrain[0], terrain[1], model[58],
                                model[59], model[60], model[61], model[62], model[63])
    for leg in range(NL):
        o = 7 * leg
        out[o] = ang[2 * leg]
        out[o + 1] = u[6 + 2 * leg]
        out[o + 2] = ang[2 * leg + 1] + model[82]
        out[o + 3] = u[7 + 2 * leg]
        out[o + 4] = toe[leg, 0] - hips[leg, 0]
        out[o + 5] = toe[leg, 2] - hips[leg, 2]
        out[o + 6] = Fn[leg]
    b = 7 * NL
    out[b:b + 3] = p
    out[b + 3] = math.atan2(R[2, 1], R[2, 2])
    out[b + 4] = math.asin(max(-1.0, min(1.0, -R[2, 0])))
    out[b + 5] = math.atan2(R[1, 0], R[0, 0])
    out[b + 6:b + 9] = u[3:6]
    out[b + 9:b + 12] = u[0:3]
    out[b + 12:b + 20] = torque
    out[b + 20:b + 24] = gaps
    body = p - _mv(R, model[83:86])          # the body's reference point (world)
    out[b + 24] = terrain_closest(body[0], body[2], terrain[0], terrain[1])[0]
    return 0


@njit(cache=True)
def step(state, command, model, terrain, h, substeps, out):
    """Motor model, ``substeps`` integration steps of ``h`` s, then the outputs.

    Returns 0, or 1 when the state stopped being finite (or the step's matrix singular).
    """
    p, R, ang, u = _unpack_state(state)
    speed = np.empty(8)
    for i in range(8):
        speed[i] = u[6 + i]
    torque = _motor(command, speed, model)
    ok = advance(p, R, ang, u, torque, h, substeps, model[57], model[0:9],
                 model[9:18].reshape((3, 3)), model[18:27].reshape((3, 3)),
                 model[27:36].reshape((3, 3)), model[36:48].reshape((NL, 3)), model[48:51],
                 model[51:54], model[54:56], model[56], terrain[0], terrain[1], model[58],
                 model[59], model[60], model[61], model[62], model[63])
    outputs(state, model, terrain, torque, out)
    return 0 if ok else 1
