"""World frames of all rigid bodies at once, read from Exudyn's coordinate vectors.

Every body of the plants is a rigid body on an Euler-parameter node, so its position,
rotation matrix, velocity and angular velocity follow from seven coordinates and their
rates. Reading the two coordinate vectors once and evaluating the formulas for all bodies
in a few numpy operations costs a fraction of one Exudyn output call per body and
quantity (and of a Python loop over the bodies).
"""

from __future__ import annotations

import numpy as np


def _bilinear_maps() -> tuple[np.ndarray, np.ndarray]:
    """Coefficients of R (row-major) in e_i e_j and of omega in e_i de_j/dt (index 4 i + j).

    R = [[e0²+e1²-e2²-e3², 2(e1e2-e0e3), 2(e1e3+e0e2)],
         [2(e1e2+e0e3), e0²-e1²+e2²-e3², 2(e2e3-e0e1)],
         [2(e1e3-e0e2), 2(e2e3+e0e1), e0²-e1²-e2²+e3²]],
    omega = 2 G de/dt, G = [[-e1, e0, -e3, e2], [-e2, e3, e0, -e1], [-e3, -e2, e1, e0]].
    """
    rot = np.zeros((16, 9))
    terms = {  # entry of R (row-major) -> (i, j, coefficient of e_i e_j)
        0: [(0, 0, 1), (1, 1, 1), (2, 2, -1), (3, 3, -1)],
        1: [(1, 2, 2), (0, 3, -2)], 2: [(1, 3, 2), (0, 2, 2)], 3: [(1, 2, 2), (0, 3, 2)],
        4: [(0, 0, 1), (1, 1, -1), (2, 2, 1), (3, 3, -1)],
        5: [(2, 3, 2), (0, 1, -2)], 6: [(1, 3, 2), (0, 2, -2)], 7: [(2, 3, 2), (0, 1, 2)],
        8: [(0, 0, 1), (1, 1, -1), (2, 2, -1), (3, 3, 1)],
    }
    for k, entry in terms.items():
        for i, j, c in entry:
            rot[4 * i + j, k] = c
    g = [[(1, -1), (0, 1), (3, -1), (2, 1)],    # row r of G: (index of e, sign) per column k
         [(2, -1), (3, 1), (0, 1), (1, -1)],
         [(3, -1), (2, -1), (1, 1), (0, 1)]]
    omega = np.zeros((16, 3))
    for r, row in enumerate(g):
        for k, (m, sign) in enumerate(row):
            omega[4 * m + k, r] = 2.0 * sign
    return rot, omega


_ROTATION, _OMEGA = _bilinear_maps()


class BodyFrames:
    """Frames of a fixed set of Euler-parameter bodies, updated from the coordinates.

    Parameters
    ----------
    ltg : dict[int, numpy.ndarray]
        Body number -> its node's 7 ODE2 coordinate indices (position x, y, z, then the
        Euler parameters e0..e3), as Exudyn's ``GetNodeLTGODE2`` gives them.
    q_ref : numpy.ndarray
        Reference ODE2 coordinates (Exudyn's coordinates are displacements from them).

    Attributes
    ----------
    position, velocity, omega : numpy.ndarray
        ``(n, 3)`` world position of each body frame (m), its velocity (m/s) and the
        body's angular velocity (rad/s), rows in the order of ``bodies``.
    rotation : numpy.ndarray
        ``(n, 3, 3)`` body-to-world rotation matrices.
    """

    def __init__(self, ltg: dict[int, np.ndarray], q_ref: np.ndarray) -> None:
        self.bodies = list(ltg)
        self.row = {b: i for i, b in enumerate(self.bodies)}
        idx = np.array([np.asarray(ltg[b], dtype=int)[:7] for b in self.bodies])
        self._pos_idx = idx[:, :3]
        self._ep_idx = idx[:, 3:7]
        self._q_ref = np.asarray(q_ref, dtype=float)
        n = len(self.bodies)
        self.position = np.zeros((n, 3))
        self.velocity = np.zeros((n, 3))
        self.omega = np.zeros((n, 3))
        self.rotation = np.tile(np.eye(3), (n, 1, 1))

    def update(self, q: np.ndarray, q_t: np.ndarray) -> None:
        """Recompute every frame from the ODE2 displacements ``q`` and velocities ``q_t``."""
        q = self._q_ref + q
        self.position = q[self._pos_idx]
        self.velocity = q_t[self._pos_idx]
        e = q[self._ep_idx]
        n = len(e)
        # both are bilinear: R in (e, e), omega = 2 G(e) de/dt in (e, de/dt)
        self.rotation = ((e[:, :, None] * e[:, None, :]).reshape(n, 16)
                         @ _ROTATION).reshape(n, 3, 3)
        self.omega = (e[:, :, None] * q_t[self._ep_idx][:, None, :]).reshape(n, 16) @ _OMEGA

    def frame(self, body: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Position, rotation, velocity and angular velocity of one body (world)."""
        i = self.row[body]
        return self.position[i], self.rotation[i], self.velocity[i], self.omega[i]
