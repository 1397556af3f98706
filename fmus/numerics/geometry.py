"""Column and jet geometry, and the control matrix B of the paper's eq. (2b)."""

from __future__ import annotations

import math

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
    return np.array(jet_load(B.tolist(), np.asarray(thrust).tolist(), np.asarray(angle).tolist()))


def jet_load(
    B_rows: list[list[float]], thrust: list[float], angle: list[float]
) -> tuple[float, float, float]:
    """:func:`tau_from_jets` on Python floats (``B_rows`` = ``B.tolist()``)."""
    (j0, j1, j2), (p0, p1, p2) = thrust, angle
    f0, f1, f2 = j0 * math.sin(p0), j0 * math.cos(p0), j1 * math.sin(p1)
    f3, f4, f5 = j1 * math.cos(p1), j2 * math.sin(p2), j2 * math.cos(p2)
    fx, fy, n = (  # each row in order, as B @ f
        b0 * f0 + b1 * f1 + b2 * f2 + b3 * f3 + b4 * f4 + b5 * f5
        for b0, b1, b2, b3, b4, b5 in B_rows
    )
    return fx, fy, n
