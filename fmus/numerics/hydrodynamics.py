"""Mass, Coriolis and Morison drag of the three columns (docs/model.md; paper eqs. 4–5)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "coriolis",
    "coriolis_load",
    "drag_jacobian_rows",
    "drag_load",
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


def coriolis_load(m11: float, u: float, v: float, r: float) -> tuple[float, float]:
    """(c_x, c_y) = (m11·v·r, −m11·u·r) [N]: the planar part of c(ν), on Python floats."""
    return m11 * v * r, -m11 * u * r


def coriolis(m11: float, nu: NDArray[np.float64]) -> NDArray[np.float64]:
    """c(ν) = [m11·v·r, −m11·u·r, 0], the rigid-body plus added-mass Coriolis load [N, N, N·m]."""
    u, v, r = nu
    return np.array([*coriolis_load(m11, u, v, r), 0.0])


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
    u, v, r = (float(a) for a in nu)
    return np.array(
        drag_load(k_d, positions.tolist(), u, v, r, float(current_b[0]), float(current_b[1]))
    )


def drag_load(
    k_d: float, positions: list[list[float]], u: float, v: float, r: float, u_c: float, v_c: float
) -> tuple[float, float, float]:
    """:func:`morison_drag` on Python floats (the plant's derivative calls it 4 times a step)."""
    fx = fy = n = 0.0
    for xi, yi in positions:
        rel_x = u - r * yi - u_c
        rel_y = v + r * xi - v_c
        speed = math.hypot(rel_x, rel_y)
        f_x = -k_d * speed * rel_x
        f_y = -k_d * speed * rel_y
        fx += f_x
        fy += f_y
        n += xi * f_y - yi * f_x
    return fx, fy, n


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
    u, v, r = (float(a) for a in nu)
    u_c, v_c = float(current_b[0]), float(current_b[1])
    return np.array(drag_jacobian_rows(k_d, positions.tolist(), u, v, r, u_c, v_c))


def drag_jacobian_rows(
    k_d: float, positions: list[list[float]], u: float, v: float, r: float, u_c: float, v_c: float
) -> list[list[float]]:
    """:func:`morison_drag_jacobian` on Python floats, as rows."""
    j00 = j01 = j02 = j10 = j11 = j12 = j20 = j21 = j22 = 0.0
    for xi, yi in positions:
        rel_x, rel_y = u - r * yi - u_c, v + r * xi - v_c
        speed = math.hypot(rel_x, rel_y)
        if speed == 0.0:
            continue
        # ∂f_i/∂v_i = [[a, b], [b, c]]; times ∂v_i/∂ν, then the lever [[1, 0], [0, 1], [−y_i, x_i]]
        a = -k_d * (speed + rel_x * rel_x / speed)
        b = -k_d * (rel_x * rel_y / speed)
        c = -k_d * (speed + rel_y * rel_y / speed)
        a2, b2 = -yi * a + xi * b, -yi * b + xi * c  # the third entries of rows 0 and 1
        j00, j01, j02 = j00 + a, j01 + b, j02 + a2
        j10, j11, j12 = j10 + b, j11 + c, j12 + b2
        j20, j21, j22 = j20 + a2, j21 + b2, j22 + (-yi * a2 + xi * b2)
    return [[j00, j01, j02], [j10, j11, j12], [j20, j21, j22]]
