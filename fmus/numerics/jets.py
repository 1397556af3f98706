"""The pump-jets: first-order thrust and angle responses with limits (paper eq. 6)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

__all__ = ["angle_rate", "angle_rate1", "thrust_rate", "thrust_rate1", "wrap1", "wrap_array"]


def wrap_array(angle: NDArray[np.float64]) -> NDArray[np.float64]:
    """Angles wrapped to (−π, π] [rad], elementwise."""
    wrapped = np.pi - np.mod(np.pi - angle, 2.0 * np.pi)
    # np.mod rounds a tiny negative π − angle up to 2π: that lands on −π, which is excluded.
    return np.where(wrapped <= -np.pi, wrapped + 2.0 * np.pi, wrapped)


def wrap1(angle: float) -> float:
    """:func:`wrap_array` of one angle, on Python floats (``%`` is ``np.mod``: floor division)."""
    wrapped = math.pi - (math.pi - angle) % (2.0 * math.pi)
    if wrapped <= -math.pi:  # as wrap_array: −π is excluded
        wrapped += 2.0 * math.pi
    return wrapped


def thrust_rate(
    thrust: NDArray[np.float64], command: NDArray[np.float64], thrust_max: float, tau: float
) -> NDArray[np.float64]:
    """J̇ = (sat(J_cmd) − J)/τ_J, sat to [0, J_max] [N/s]."""
    return np.array(
        [thrust_rate1(j, c, thrust_max, tau) for j, c in zip(thrust, command, strict=True)]
    )


def thrust_rate1(thrust: float, command: float, thrust_max: float, tau: float) -> float:
    """:func:`thrust_rate` of one jet, on Python floats."""
    return (min(max(command, 0.0), thrust_max) - thrust) / tau


def angle_rate(
    angle: NDArray[np.float64], command: NDArray[np.float64], tau: float, rate_max: float
) -> NDArray[np.float64]:
    """φ̇ = clamp(wrap(φ_cmd − φ)/τ_φ, ±rate_max) [rad/s]: a jet turns the short way."""
    return np.array([angle_rate1(a, c, tau, rate_max) for a, c in zip(angle, command, strict=True)])


def angle_rate1(angle: float, command: float, tau: float, rate_max: float) -> float:
    """:func:`angle_rate` of one jet, on Python floats."""
    return min(max(wrap1(command - angle) / tau, -rate_max), rate_max)
