"""The pump-jets: first-order thrust and angle responses with limits (paper eq. 6)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .kinematics import wrap_angle, wrap_angles

__all__ = [
    "angle_rate",
    "angle_rate_scalar",
    "thrust_rate",
    "thrust_rate_scalar",
    "wrap1",
    "wrap_array",
]

wrap_array = wrap_angles
"""Jet angles wrapped to (−π, π] [rad], elementwise (:func:`~.kinematics.wrap_angles`)."""
wrap1 = wrap_angle
"""One jet angle wrapped to (−π, π] (:func:`~.kinematics.wrap_angle`, the one scalar core)."""


def thrust_rate(
    thrust: NDArray[np.float64], command: NDArray[np.float64], thrust_max: float, tau: float
) -> NDArray[np.float64]:
    """J̇ = (sat(J_cmd) − J)/τ_J, sat to [0, J_max] [N/s]."""
    return np.array(
        [thrust_rate_scalar(j, c, thrust_max, tau) for j, c in zip(thrust, command, strict=True)]
    )


def thrust_rate_scalar(thrust: float, command: float, thrust_max: float, tau: float) -> float:
    """:func:`thrust_rate` of one jet, on Python floats."""
    return (min(max(command, 0.0), thrust_max) - thrust) / tau


def angle_rate(
    angle: NDArray[np.float64], command: NDArray[np.float64], tau: float, rate_max: float
) -> NDArray[np.float64]:
    """φ̇ = clamp(wrap(φ_cmd − φ)/τ_φ, ±rate_max) [rad/s]: a jet turns the short way."""
    return np.array(
        [angle_rate_scalar(a, c, tau, rate_max) for a, c in zip(angle, command, strict=True)]
    )


def angle_rate_scalar(angle: float, command: float, tau: float, rate_max: float) -> float:
    """:func:`angle_rate` of one jet, on Python floats."""
    return min(max(wrap_angle(command - angle) / tau, -rate_max), rate_max)
