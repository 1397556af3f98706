"""Planar kinematics (paper eq. 1; Fossen 2011, eq. 2.26 reduced to 3 DOF)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

__all__ = ["rotation", "wrap_angle", "wrap_angles"]


def wrap_angle(angle: float) -> float:
    """``angle`` wrapped to (−π, π] [rad]."""
    wrapped = math.remainder(angle, 2.0 * math.pi)  # in [−π, π]
    return math.pi if wrapped == -math.pi else wrapped


def wrap_angles(angles: NDArray[np.float64]) -> NDArray[np.float64]:
    """:func:`wrap_angle` of each element [rad]."""
    return np.array([wrap_angle(float(a)) for a in angles])


def rotation(psi: float) -> NDArray[np.float64]:
    """R(ψ), the 2×2 rotation from {B} to {I}: a vector v_B is R·v_B in {I}."""
    c, s = math.cos(psi), math.sin(psi)
    return np.array([[c, -s], [s, c]])
