"""Mass, Coriolis and Morison drag of the three columns (platform.md; paper eqs. 4–5)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "coriolis",
    "coriolis_jacobian",
    "mass_diagonal",
    "morison_drag",
    "morison_drag_jacobian",
]


def mass_diagonal(
    mass: float, added_mass: float, inertia_zz: float, positions: NDArray[np.float64]
) -> tuple[float, float]:
    """(m11 = m22, m33) of M, eq. (5b) with the sign corrected [kg, kg·m²].

    ``added_mass`` is the positive added mass of one column (Fossen's −X_u̇): the paper's
    ``m − 3 m_a`` uses the negative hydrodynamic derivative. m11 = m + 3 m_a and
    m33 = I_zz + m_a Σ r_i², r_i the distance of column i from G.
    """
    m11 = mass + 3.0 * added_mass
    m33 = inertia_zz + added_mass * float(np.sum(positions**2))
    return m11, m33


def coriolis(m11: float, nu: NDArray[np.float64]) -> NDArray[np.float64]:
    """c(ν) = [m11·v·r, −m11·u·r, 0], the rigid-body plus added-mass Coriolis load [N, N, N·m]."""
    u, v, r = nu
    return np.array([m11 * v * r, -m11 * u * r, 0.0])


def morison_drag(
    k_d: float,
    positions: NDArray[np.float64],
    nu: NDArray[np.float64],
    current_b: NDArray[np.float64],
) -> NDArray[np.float64]:
    """q(ν, ν_c): quadratic drag of every column, relative to the current [N, N, N·m].

    Column i at (x_i, y_i) moves through the water at v_i = (u − r y_i − u_c, v + r x_i − v_c)
    and feels f_i = −k_d ‖v_i‖ v_i; q sums the forces and their moments about G.

    Parameters
    ----------
    k_d : ½ ρ C_d A_p [N·s²/m²]
    positions : (3, 2) column positions in {B} [m]
    nu : (u, v, r) [m/s, m/s, rad/s]
    current_b : (u_c, v_c), the current velocity in {B} [m/s]
    """
    u, v, r = nu
    rel_x = u - r * positions[:, 1] - current_b[0]
    rel_y = v + r * positions[:, 0] - current_b[1]
    speed = np.hypot(rel_x, rel_y)
    fx = -k_d * speed * rel_x
    fy = -k_d * speed * rel_y
    return np.array([fx.sum(), fy.sum(), float(positions[:, 0] @ fy - positions[:, 1] @ fx)])


def morison_drag_jacobian(
    k_d: float,
    positions: NDArray[np.float64],
    nu: NDArray[np.float64],
    current_b: NDArray[np.float64],
) -> NDArray[np.float64]:
    """∂q/∂ν of :func:`morison_drag`, shape (3, 3), analytic.

    For f_i = −k_d ‖v_i‖ v_i, ∂f_i/∂v_i = −k_d (‖v_i‖ I + v_i v_iᵀ/‖v_i‖) (zero at v_i = 0, where
    the drag is C¹), and ∂v_i/∂ν = [[1, 0, −y_i], [0, 1, x_i]].
    """
    u, v, r = nu
    jac = np.zeros((3, 3))
    for xi, yi in positions:
        rel = np.array([u - r * yi - current_b[0], v + r * xi - current_b[1]])
        speed = float(np.hypot(rel[0], rel[1]))
        if speed == 0.0:
            continue
        d_f = -k_d * (speed * np.eye(2) + np.outer(rel, rel) / speed)
        g = np.array([[1.0, 0.0, -yi], [0.0, 1.0, xi]])
        lever = np.array([[1.0, 0.0], [0.0, 1.0], [-yi, xi]])
        jac += lever @ d_f @ g
    return jac


def coriolis_jacobian(m11: float, nu: NDArray[np.float64]) -> NDArray[np.float64]:
    """∂c/∂ν of :func:`coriolis`, shape (3, 3)."""
    u, v, r = nu
    return np.array([[0.0, m11 * r, m11 * v], [-m11 * r, 0.0, -m11 * u], [0.0, 0.0, 0.0]])
