"""plant.readout: rotation matrices and angular velocities from Euler parameters."""

from __future__ import annotations

import numpy as np

from plant.readout import BodyFrames


def frames_for(e: np.ndarray, e_t: np.ndarray) -> BodyFrames:
    """BodyFrames over n bodies whose coordinates are [0, 0, 0, e] each (zero reference)."""
    n = len(e)
    q = np.concatenate([np.concatenate([np.zeros(3), e[i]]) for i in range(n)])
    q_t = np.concatenate([np.concatenate([np.zeros(3), e_t[i]]) for i in range(n)])
    fr = BodyFrames({b: np.arange(7 * b, 7 * b + 7) for b in range(n)}, np.zeros(7 * n))
    fr.update(q, q_t)
    return fr


def test_rotations_are_proper_and_match_the_axis_angle_formula():
    rng = np.random.default_rng(3)
    axis = rng.normal(size=(20, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    angle = rng.uniform(-np.pi, np.pi, 20)
    e = np.column_stack([np.cos(angle / 2), axis * np.sin(angle / 2)[:, None]])
    R = frames_for(e, np.zeros_like(e)).rotation
    for k in range(20):
        K = np.array([[0, -axis[k, 2], axis[k, 1]], [axis[k, 2], 0, -axis[k, 0]],
                      [-axis[k, 1], axis[k, 0], 0]])
        rodrigues = np.eye(3) + np.sin(angle[k]) * K + (1 - np.cos(angle[k])) * K @ K
        np.testing.assert_allclose(R[k], rodrigues, atol=1e-12)
        np.testing.assert_allclose(R[k].T @ R[k], np.eye(3), atol=1e-12)
        assert np.linalg.det(R[k]) > 0


def test_angular_velocity_is_the_rate_of_the_rotation():
    """skew(omega) = dR/dt R^T, with dR/dt by central differences along e + t de/dt."""
    rng = np.random.default_rng(4)
    e = rng.normal(size=(10, 4))
    e /= np.linalg.norm(e, axis=1, keepdims=True)
    e_t = rng.normal(size=(10, 4))
    e_t -= np.sum(e_t * e, axis=1, keepdims=True) * e  # keep |e| = 1 to first order
    h = 1e-6

    def rot(x):
        return frames_for(x, np.zeros_like(x)).rotation

    R_t = (rot(e + h * e_t) - rot(e - h * e_t)) / (2 * h)
    fr = frames_for(e, e_t)
    for k in range(10):
        W = R_t[k] @ fr.rotation[k].T
        np.testing.assert_allclose([W[2, 1], W[0, 2], W[1, 0]], fr.omega[k], atol=1e-7)
