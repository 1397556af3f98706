"""Static DP capability: the strongest sea whose mean load the available jets can balance.

The DP capability convention (DNV-ST-0111, levels 1 and 2): wind, waves and current come from
one direction and scale together with the mean wind speed U (the plant's ``sea_state``: the
wave drift with the WMO wave height squared, the current at its site value), and the platform
holds heading 0 at rest. The environment's mean load τ_env(U, θ) (:func:`~.plant.
mean_environment_load`) must be balanced by the jets: there must be jet force vectors f_i,
‖f_i‖ ≤ J_max for the available jets and f_i = 0 for a lost one, with B·f = −τ_env.

The **utilisation** of a load, u(τ) = min over f with B_a·f = τ of max_i ‖f_i‖/J_max, is a small
second-order cone programme: with f = f0 + N·z (f0 = B_a⁺τ, N a basis of B_a's null space: z
has 3 components with three jets, 1 with two) it is min_z max_i ‖f0_i + N_i·z‖. It is solved
exactly (to 1e-9 in u) by a log-barrier interior-point method on (z, t): Newton steps on
s·t − Σ log(t² − ‖f0_i + N_i z‖²) for a growing s, numpy only. The load is attainable iff u ≤ 1.
With one jet left B_a has rank 2: a load is attainable only in its range (least squares
otherwise: u is then inf).

The **static limit** in a direction is the largest U with u(τ_env(U, θ)) ≤ 1, found by bisection
on U in [0, 24.4 m/s] (Beaufort 9, where the WMO table ends) to ``tolerance``; u grows with U as
every load does (they come from one direction). It bounds what any controller can hold in the
time domain: dynamics, gusts and noise only take away.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .environment import WMO_BEAUFORT, wmo_wave_height
from .geometry import control_matrix
from .parameters import JETS
from .plant import (
    REFERENCE_WAVE_HEIGHT,
    PlantModel,
    PlantParams,
    mean_environment_parts,
)

__all__ = [
    "FAILURE_CASES",
    "StaticLimit",
    "available_jets",
    "environment_load",
    "static_limit",
    "utilisation",
]

FAILURE_CASES = ("intact", *JETS)
"""The failure cases: all jets, or one jet (A, B or C) lost."""

_U_MAX = WMO_BEAUFORT[-1][1]  # [m/s] the top of the WMO table


def available_jets(case: str) -> NDArray[np.bool_]:
    """The jets available in a failure case: ``intact``, or the name of the jet lost."""
    if case not in FAILURE_CASES:
        raise ValueError(f"unknown failure case {case!r}: one of {', '.join(FAILURE_CASES)}")
    return np.array([case != jet for jet in JETS])


def environment_load(params: PlantParams, wind_speed: float, from_direction: float) -> NDArray:
    """τ_env [N, N, N·m] of the sea that ``wind_speed`` [m/s] sets from ``from_direction`` [rad]
    (gusts aside), on the platform at rest at heading 0 (``params``' other settings kept)."""
    return _load_of_speed(params, from_direction)(wind_speed)


def _load_of_speed(
    params: PlantParams, from_direction: float
) -> Callable[[float], NDArray[np.float64]]:
    """U ↦ τ_env(U) from one direction: U²·(the wind's per (m/s)²) + the drift's, scaled with
    H(U)², + the current's (the parts computed once: the sum of
    :func:`~.plant.mean_environment_load` for each U without a model per U)."""
    sea = params.replace(**{"sea_state.enabled": True, "sea_state.from_direction": from_direction})
    wind, drift, current = mean_environment_parts(PlantModel.from_params(sea))
    drift_mean = params.waves.drift_mean  # at the reference wave height

    def load(speed: float) -> NDArray[np.float64]:
        scale = (wmo_wave_height(speed) / REFERENCE_WAVE_HEIGHT) ** 2
        return speed * speed * wind + drift_mean * scale * drift + current

    return load


def _null_space(B_a: NDArray[np.float64]) -> tuple[NDArray[np.float64], int]:
    """An orthonormal basis of B_a's null space (columns) and B_a's rank."""
    _, singular, vt = np.linalg.svd(B_a)
    rank = int(np.sum(singular > 1e-12 * singular[0]))
    return vt[rank:].T, rank


def utilisation(
    B: NDArray[np.float64],
    tau: NDArray[np.float64],
    available: NDArray[np.bool_],
    thrust_max: float,
    start: NDArray[np.float64] | None = None,
) -> tuple[float, NDArray[np.float64]]:
    """(u, f): the least max_i ‖f_i‖/J_max of jet forces f (6,) with B·f = ``tau``, lost jets 0.

    ``B`` (3, 6) of eq. (2b), ``tau`` (3,) [N, N, N·m], ``available`` (3,) booleans, ``thrust_max``
    J_max [N]; ``start`` jet forces (6,) [N] near the answer (a warm start: a neighbouring load's
    f), or None. u = inf (f the least-squares answer) when no jet forces give ``tau`` at all.
    """
    cols = np.flatnonzero(np.repeat(np.asarray(available, dtype=bool), 2))
    f = np.zeros(B.shape[1])
    if cols.size == 0:
        return (0.0 if not np.any(tau) else math.inf), f
    B_a, target = B[:, cols], np.asarray(tau, dtype=float) / thrust_max  # f in units of J_max
    if not np.any(target):
        return 0.0, f  # no load: no force (the barrier's optimum t = 0 is degenerate)
    f0, *_ = np.linalg.lstsq(B_a, target, rcond=None)
    null, rank = _null_space(B_a)
    if rank < B.shape[0] and np.linalg.norm(B_a @ f0 - target) > 1e-9 * (
        1.0 + np.linalg.norm(target)
    ):
        f[cols] = f0 * thrust_max
        return math.inf, f
    z0 = None if start is None else null.T @ (np.asarray(start)[cols] / thrust_max - f0)
    jets = np.asarray(f0, dtype=np.float64).reshape(-1, 2)
    z = _minimax(jets, null.reshape(-1, 2, null.shape[1]), z0)
    f_a = f0 + null @ z
    f[cols] = f_a * thrust_max
    return float(np.max(np.hypot(f_a[0::2], f_a[1::2]))), f


def _minimax(
    a: NDArray[np.float64], M: NDArray[np.float64], z0: NDArray[np.float64] | None = None
) -> NDArray[np.float64]:
    """z minimising max_i ‖a_i + M_i z‖ (a (m, 2), M (m, 2, k)), from ``z0`` (or 0).

    One free component (two jets): a golden-section search on the convex function of z, to
    1e-12. More: a log-barrier interior point on x = (z, t), minimising s·t − Σ_i log D_i,
    D_i = t² − ‖r_i‖², r_i = a_i + M_i z, by Newton steps (fraction-to-boundary, then
    backtracking), s growing until the duality gap 2m/s is below 1e-9 (in units of J_max).
    """
    m, k = a.shape[0], M.shape[2]
    if k == 0:
        return np.zeros(0)
    z = np.zeros(k) if z0 is None else np.array(z0, dtype=float)
    if k == 1:
        return np.array([_golden(a, M[:, :, 0], float(z[0]))])
    mtm = np.einsum("ijk,ijl->ikl", M, M)  # M_iᵀM_i, (m, k, k)
    r = a + M @ z
    t = float(np.max(np.hypot(r[:, 0], r[:, 1]))) * 1.01 + 1e-3
    s = 2.0 * m / t
    while 2.0 * m / s > 1e-9:
        for _ in range(50):
            r = a + M @ z
            d = t * t - np.einsum("ij,ij->i", r, r)
            g_d = np.concatenate(
                [-2.0 * np.einsum("ijk,ij->ik", M, r), 2.0 * t * np.ones((m, 1))], 1
            )
            grad = np.array([*np.sum(-g_d[:, :k] / d[:, None], 0), s - np.sum(g_d[:, k] / d)])
            hess = np.einsum("i,ij,il->jl", 1.0 / d**2, g_d, g_d)  # Σ ∇D∇Dᵀ/D²
            hess[:k, :k] += 2.0 * np.einsum("i,ijk->jk", 1.0 / d, mtm)  # −∇²D/D, zz part
            hess[k, k] -= 2.0 * np.sum(1.0 / d)  # tt part
            step = np.linalg.solve(hess, -grad)
            decrement = float(-grad @ step)
            if decrement < 1e-10:
                break
            dz, dt = step[:k], float(step[k])
            alpha = min(1.0, 0.95 * _to_boundary(r, t, M @ dz, dt))
            value = s * t - float(np.sum(np.log(d)))
            while alpha > 1e-12:
                z_new, t_new = z + alpha * dz, t + alpha * dt
                r_new = a + M @ z_new
                d_new = t_new * t_new - np.einsum("ij,ij->i", r_new, r_new)
                if np.all(d_new > 0.0) and s * t_new - np.sum(np.log(d_new)) <= value - (
                    0.25 * alpha * decrement
                ):
                    break
                alpha *= 0.5
            z, t = z + alpha * dz, t + alpha * dt
        s *= 50.0
    return z


def _to_boundary(r: NDArray[np.float64], t: float, dr: NDArray[np.float64], dt: float) -> float:
    """The largest α with every (t + α·dt)² − ‖r_i + α·dr_i‖² still ≥ 0 (inf if none binds)."""
    qa = dt * dt - np.einsum("ij,ij->i", dr, dr)
    qb = 2.0 * (t * dt - np.einsum("ij,ij->i", r, dr))
    qc = t * t - np.einsum("ij,ij->i", r, r)  # > 0
    best = math.inf
    for a2, b1, c0 in zip(qa.tolist(), qb.tolist(), qc.tolist(), strict=True):
        if abs(a2) < 1e-300:
            if b1 < 0.0:
                best = min(best, -c0 / b1)
            continue
        disc = b1 * b1 - 4.0 * a2 * c0
        if disc < 0.0:
            continue
        roots = ((-b1 - math.sqrt(disc)) / (2.0 * a2), (-b1 + math.sqrt(disc)) / (2.0 * a2))
        positive = [x for x in roots if x > 0.0]
        if positive:
            best = min(best, *positive)
    return best


def _golden(a: NDArray[np.float64], m: NDArray[np.float64], z: float) -> float:
    """The z minimising max_i ‖a_i + m_i·z‖ (a, m (n, 2)): golden-section search, bracketed."""

    def value(x: float) -> float:
        r = a + m * x
        return float(np.max(np.einsum("ij,ij->i", r, r)))

    scale = float(np.max(np.hypot(a[:, 0], a[:, 1]))) + 1.0
    norm = float(np.min(np.hypot(m[:, 0], m[:, 1]))) or 1.0
    low, high = z - 4.0 * scale / norm, z + 4.0 * scale / norm
    ratio = (math.sqrt(5.0) - 1.0) / 2.0
    x1, x2 = high - ratio * (high - low), low + ratio * (high - low)
    f1, f2 = value(x1), value(x2)
    while high - low > 1e-12 * (1.0 + abs(low)):
        if f1 < f2:
            high, x2, f2 = x2, x1, f1
            x1 = high - ratio * (high - low)
            f1 = value(x1)
        else:
            low, x1, f1 = x1, x2, f2
            x2 = low + ratio * (high - low)
            f2 = value(x2)
    return 0.5 * (low + high)


@dataclass(frozen=True)
class StaticLimit:
    """The static capability in one direction and failure case."""

    from_direction: float  # [rad] where the sea comes from, relative to the bow
    case: str  # "intact" or the jet lost
    wind_speed: float  # [m/s] the largest mean wind whose sea the jets balance
    utilisation: float  # u at that wind speed (1 at the limit; < 1 if the table's top is held)
    forces: NDArray[np.float64]  # the jet forces f (6,) that balance it [N]


def static_limit(
    params: PlantParams,
    from_direction: float,
    case: str = "intact",
    tolerance: float = 0.01,
    near: float | None = None,
) -> StaticLimit:
    """The largest mean wind speed [m/s] from ``from_direction`` [rad] whose mean load the jets
    left in ``case`` can balance, to ``tolerance`` [m/s] (bisection; u grows with U; each
    utilisation warm-started from the last one's forces).

    ``near`` (the limit of a neighbouring direction: the limit is continuous in direction) first
    tries the bracket ``near`` ± 0.5 m/s: two solves that, when they bracket the limit, save
    five halvings of the whole range; the answer is within ``tolerance`` of the limit either way."""
    available = available_jets(case)
    B = control_matrix(params.d_AG, params.d_DG, params.d_DC)

    load = _load_of_speed(params, from_direction)

    last: list[NDArray[np.float64]] = []

    def load_use(speed: float) -> tuple[float, NDArray[np.float64]]:
        u, f = utilisation(
            B, -load(speed), available, params.thrust_max, last[-1] if last else None
        )
        if math.isfinite(u):
            last.append(f)
        return u, f

    u_top, f_top = load_use(_U_MAX)
    if u_top <= 1.0:
        return StaticLimit(from_direction, case, _U_MAX, u_top, f_top)
    low, high = 0.0, _U_MAX
    u_low, f_low = load_use(low)
    if u_low > 1.0:  # the current alone is too much
        return StaticLimit(from_direction, case, 0.0, u_low, f_low)
    if near is not None and 0.5 < near < _U_MAX - 0.5:
        u_a, f_a = load_use(near - 0.5)
        if u_a <= 1.0:
            low, u_low, f_low = near - 0.5, u_a, f_a
            if load_use(near + 0.5)[0] > 1.0:
                high = near + 0.5
        else:
            high = near - 0.5
    while high - low > tolerance:
        middle = 0.5 * (low + high)
        u_mid, f_mid = load_use(middle)
        if u_mid <= 1.0:
            low, u_low, f_low = middle, u_mid, f_mid
        else:
            high = middle
    return StaticLimit(from_direction, case, low, u_low, f_low)
