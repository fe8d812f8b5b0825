"""Motor model: torque saturation and the speed limit (torque falls to zero at the limit speed).

Applied once per communication step from the commanded torque and the motor speed at
the start of the step (sampled data, as the real drive would see it).
"""

from __future__ import annotations

import numpy as np


def applied_torque(command: np.ndarray, speed: np.ndarray, torque_limit: np.ndarray,
                   speed_limit: np.ndarray, speed_band: float) -> np.ndarray:
    """Torque the motors deliver, N.m.

    Parameters
    ----------
    command : ndarray
        Commanded torques, N.m.
    speed : ndarray
        Motor speeds, rad/s.
    torque_limit : ndarray
        Saturation, N.m.
    speed_limit : ndarray
        Speed at which the driving torque reaches zero, rad/s.
    speed_band : float
        Fraction of the speed limit over which the available driving torque falls
        linearly to zero; braking torque (opposing the motion) is only saturated.

    Returns
    -------
    ndarray
        The applied torques, N.m.
    """
    tau = np.clip(command, -torque_limit, torque_limit)
    band = np.maximum(speed_band * speed_limit, 1e-9)
    available = torque_limit * np.clip((speed_limit - np.abs(speed)) / band, 0.0, 1.0)
    driving = tau * speed > 0.0
    limited = np.clip(tau, -available, available)
    return np.where(driving, limited, tau)
