"""The nominal platform Vereniki: the numbers every model of the suite starts from.

The plant's parameters default to these (``docs/model.md``); the controllers' estimated model
(m̂11, m̂33 before the mass error, the drag, the column geometry) and the allocator's geometry
and thrust limit default to the same values, derived here once, so that changing the platform
is one edit.
"""

from __future__ import annotations

import numpy as np

from .geometry import column_positions
from .hydrodynamics import mass_diagonal

__all__ = [
    "ADDED_MASS",
    "DRAG",
    "D_AG",
    "D_DC",
    "D_DG",
    "INERTIA_ZZ",
    "JET_ARMS",
    "M11",
    "M33",
    "MASS",
    "THRUST_MAX",
]

MASS = 425_000.0
"""[kg] platform mass m."""
ADDED_MASS = 0.8 * MASS / 3.0
"""[kg] added mass of one column, C_a ρ V_col (C_a 0.8, V_col = m/3ρ)."""
INERTIA_ZZ = 1.49e8
"""[kg·m²] yaw moment of inertia I_zz."""
D_AG, D_DG, D_DC = 27.64, 13.82, 17.50
"""[m] G to column A; G to D, the midpoint of B and C; D to columns B and C."""
DRAG = 11_316.0
"""[N·s²/m²] Morison drag constant k_d = ½ρ C_d A_p of one column."""
THRUST_MAX = 20_000.0
"""[N] each jet's thrust limit J_max."""

M11, M33 = mass_diagonal(MASS, ADDED_MASS, INERTIA_ZZ, column_positions(D_AG, D_DG, D_DC))
"""[kg], [kg·m²] the surge/sway mass m + 3 m_a and the yaw inertia I_zz + m_a Σ r_i²."""

JET_ARMS = float(np.hypot(*column_positions(D_AG, D_DG, D_DC).T).sum())
"""[m] the sum of the jets' distances from G: the most torque is J_max times this."""
