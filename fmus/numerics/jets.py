"""The pump-jets: first-order thrust and angle responses with limits (paper eq. 6)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["angle_rate", "thrust_rate", "wrap_array"]


def wrap_array(angle: NDArray[np.float64]) -> NDArray[np.float64]:
    """Angles wrapped to (−π, π] [rad], elementwise."""
    wrapped = np.pi - np.mod(np.pi - angle, 2.0 * np.pi)
    # np.mod rounds a tiny negative π − angle up to 2π: that lands on −π, which is excluded.
    return np.where(wrapped <= -np.pi, wrapped + 2.0 * np.pi, wrapped)


def thrust_rate(
    thrust: NDArray[np.float64], command: NDArray[np.float64], thrust_max: float, tau: float
) -> NDArray[np.float64]:
    """J̇ = (sat(J_cmd) − J)/τ_J, sat to [0, J_max] [N/s]."""
    return (np.clip(command, 0.0, thrust_max) - thrust) / tau


def angle_rate(
    angle: NDArray[np.float64], command: NDArray[np.float64], tau: float, rate_max: float
) -> NDArray[np.float64]:
    """φ̇ = clamp(wrap(φ_cmd − φ)/τ_φ, ±rate_max) [rad/s]: a jet turns the short way."""
    return np.clip(wrap_array(command - angle) / tau, -rate_max, rate_max)
