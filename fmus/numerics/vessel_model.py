"""The controllers' (and the EKF's) model of the vessel they drive, in calm water.

    M̂ ν̇ = h(ν) + τ,   M̂ = diag(m11, m22, m33),
    h(ν) = q̂(ν) − D ν (+ ĉ(ν)),   D = diag(d11, d22, d33),
    ĉ(ν) = [m22 v r, −m11 u r, (m11 − m22) u v]

- q̂ is the Morison drag of the platform's three columns at zero current (k_d = ``drag``; 0
  turns it off, for a vessel that is not three columns);
- D ν is a linear damping, zero by default (Vereniki has none; a ship's hull has);
- ĉ is the rigid-body plus added-mass Coriolis and centripetal load of a diagonal M̂ (Fossen
  2011, eq. 6.43 with −C(ν)ν on the right). With m22 ≠ m11 it carries the Munk moment
  (m11 − m22) u v, which turns a ship broadside to its motion. With m22 = m11 (Vereniki, whose
  three columns are symmetric) it is the plant's own c(ν), and the moment vanishes.

One model serves every law: the backstepping law cancels h and ḣ, the PID and the MPC cancel
h, the EKF predicts with it. The scalar core :meth:`VesselModel.load_rows` runs at every sample;
:meth:`load` and :meth:`jacobian` are its array form.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .hydrodynamics import drag_jacobian_rows, drag_load

__all__ = ["VesselModel"]


@dataclass(frozen=True)
class VesselModel:
    """M̂, D, the Morison drag and whether ĉ is modelled (see the module)."""

    m11: float  # [kg]
    m22: float  # [kg]
    m33: float  # [kg·m²]
    damping: tuple[float, float, float]  # (d11 [N·s/m], d22 [N·s/m], d33 [N·m·s])
    drag: float  # k_d of one column [N·s²/m²]
    position_rows: list[list[float]]  # the columns' positions in {B} [m], (3, 2) as rows
    coriolis: bool

    @property
    def mass(self) -> NDArray[np.float64]:
        """The diagonal of M̂ (3,)."""
        return np.array([self.m11, self.m22, self.m33])

    def load_rows(
        self, u: float, v: float, r: float
    ) -> tuple[tuple[float, float, float], list[list[float]]]:
        """h(ν) and the rows of ∂h/∂ν, on Python floats (the laws' per-sample path)."""
        h0, h1, h2 = drag_load(self.drag, self.position_rows, u, v, r, 0.0, 0.0)
        jac = drag_jacobian_rows(self.drag, self.position_rows, u, v, r, 0.0, 0.0)
        d11, d22, d33 = self.damping
        h0, h1, h2 = h0 - d11 * u, h1 - d22 * v, h2 - d33 * r
        jac[0][0] -= d11
        jac[1][1] -= d22
        jac[2][2] -= d33
        if self.coriolis:
            m11, m22 = self.m11, self.m22
            munk = m11 - m22
            h0, h1, h2 = h0 + m22 * v * r, h1 - m11 * u * r, h2 + munk * u * v
            for row, add in zip(
                jac,
                ((0.0, m22 * r, m22 * v), (-m11 * r, 0.0, -m11 * u), (munk * v, munk * u, 0.0)),
                strict=True,
            ):
                row[:] = [a + b for a, b in zip(row, add, strict=True)]
        return (h0, h1, h2), jac

    def load(self, nu: NDArray[np.float64]) -> NDArray[np.float64]:
        """h(ν) [N, N, N·m]."""
        u, v, r = (float(x) for x in nu)
        return np.array(self.load_rows(u, v, r)[0])

    def jacobian(self, nu: NDArray[np.float64]) -> NDArray[np.float64]:
        """∂h/∂ν (3, 3), analytic."""
        u, v, r = (float(x) for x in nu)
        return np.array(self.load_rows(u, v, r)[1])
