"""Column and jet geometry, and the control matrix B of the paper's eq. (2b)."""

from __future__ import annotations

import math
import operator

import numpy as np
from numpy.typing import NDArray

__all__ = ["column_positions", "control_matrix", "jet_forces", "jet_load", "tau_from_jets"]


def column_positions(d_AG: float, d_DG: float, d_DC: float) -> NDArray[np.float64]:
    """Positions of the columns (and jets) A, B, C in {B} [m], shape (3, 2).

    A = (d_AG, 0) is the apex; B = (−d_DG, +d_DC) to starboard; C = (−d_DG, −d_DC).
    """
    return np.array([[d_AG, 0.0], [-d_DG, d_DC], [-d_DG, -d_DC]])


def control_matrix(d_AG: float, d_DG: float, d_DC: float) -> NDArray[np.float64]:
    """B of eq. (2b), shape (3, 6): τ_c = B·f_c, f_c = [J_A sφ_A, J_A cφ_A, J_B sφ_B, …]."""
    return np.array(
        [
            [1.0, 0.0, 1.0, 0.0, 1.0, 0.0],
            [0.0, -1.0, 0.0, -1.0, 0.0, -1.0],
            [0.0, -d_AG, -d_DC, d_DG, d_DC, d_DG],
        ]
    )


def jet_forces(thrust: NDArray[np.float64], angle: NDArray[np.float64]) -> NDArray[np.float64]:
    """f_c of eq. (2b), shape (6,): ``[J_i sin φ_i, J_i cos φ_i]`` for i = A, B, C.

    A jet's force in {B} is J·(sin φ, −cos φ): φ = 0 pushes toward −y_b.
    """
    f = np.empty(6)
    f[0::2] = thrust * np.sin(angle)
    f[1::2] = thrust * np.cos(angle)
    return f


def tau_from_jets(
    B: NDArray[np.float64], thrust: NDArray[np.float64], angle: NDArray[np.float64]
) -> NDArray[np.float64]:
    """τ_c = B·f_c [N, N, N·m] (eq. 2a) for jet thrusts [N] and angles [rad], shapes (3,)."""
    return B @ jet_forces(thrust, angle)


def jet_load(
    B_rows: list[list[float]], thrust: list[float], angle: list[float]
) -> tuple[float, float, float]:
    """:func:`tau_from_jets` on Python floats (``B_rows`` = ``B.tolist()``)."""
    f = []
    for j, phi in zip(thrust, angle, strict=True):
        f += [j * math.sin(phi), j * math.cos(phi)]
    fx, fy, n = (sum(map(operator.mul, row, f)) for row in B_rows)  # in order, as B @ f
    return fx, fy, n
