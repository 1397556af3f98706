"""Sensor noise: GNSS position, heading, Doppler velocity and yaw rate (docs/model.md, Sensors)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["draw_noise"]


def draw_noise(
    position: float, heading: float, velocity: float, yaw_rate: float, rng: np.random.Generator
) -> NDArray[np.float64]:
    """One sample of (n_x, n_y, n_ψ, n_u, n_v, n_r).

    Position and heading noise are uniform on ±``position`` [m] and ±``heading`` [rad] (the
    paper's "±1 m", "±1°"); velocity and yaw-rate noise are Gaussian with standard deviations
    ``velocity`` [m/s] and ``yaw_rate`` [rad/s]. Draws three uniforms then three normals.
    """
    u_x, u_y, u_psi = rng.uniform(-1.0, 1.0, size=3).tolist()
    n_u, n_v, n_r = rng.standard_normal(3).tolist()
    return np.array(
        [
            u_x * position,
            u_y * position,
            u_psi * heading,
            n_u * velocity,
            n_v * velocity,
            n_r * yaw_rate,
        ]
    )
