"""World frames of all rigid bodies at once, read from Exudyn's coordinate vectors.

Every body of the plants is a rigid body on an Euler-parameter node, so its position,
rotation matrix, velocity and angular velocity follow from seven coordinates and their
rates. Reading the two coordinate vectors once and evaluating the formulas for all bodies
in a few numpy operations costs a fraction of one Exudyn output call per body and
quantity (and of a Python loop over the bodies).
"""

from __future__ import annotations

import numpy as np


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
        e0, e1, e2, e3 = q[self._ep_idx].T
        d0, d1, d2, d3 = q_t[self._ep_idx].T
        R = np.empty((len(e0), 3, 3))
        R[:, 0, 0] = e0 * e0 + e1 * e1 - e2 * e2 - e3 * e3
        R[:, 0, 1] = 2.0 * (e1 * e2 - e0 * e3)
        R[:, 0, 2] = 2.0 * (e1 * e3 + e0 * e2)
        R[:, 1, 0] = 2.0 * (e1 * e2 + e0 * e3)
        R[:, 1, 1] = e0 * e0 - e1 * e1 + e2 * e2 - e3 * e3
        R[:, 1, 2] = 2.0 * (e2 * e3 - e0 * e1)
        R[:, 2, 0] = 2.0 * (e1 * e3 - e0 * e2)
        R[:, 2, 1] = 2.0 * (e2 * e3 + e0 * e1)
        R[:, 2, 2] = e0 * e0 - e1 * e1 - e2 * e2 + e3 * e3
        self.rotation = R
        # world angular velocity 2 G(e) de/dt
        self.omega = 2.0 * np.stack([-e1 * d0 + e0 * d1 - e3 * d2 + e2 * d3,
                                     -e2 * d0 + e3 * d1 + e0 * d2 - e1 * d3,
                                     -e3 * d0 - e2 * d1 + e1 * d2 + e0 * d3], axis=1)

    def frame(self, body: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Position, rotation, velocity and angular velocity of one body (world)."""
        i = self.row[body]
        return self.position[i], self.rotation[i], self.velocity[i], self.omega[i]
