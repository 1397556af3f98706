"""The numerical core of the model-based linear MPC (the paper's Table II, its ref. [13]).

"A model-based controller cancels the nonlinearities and a … linear MPC handles the linear
dynamics" (paper, section IV). The caller cancels the modelled loads, so that each degree of
freedom of η = (x, y, ψ) in {I} is a double integrator driven by a planned acceleration
a = (a_x, a_y, a_ψ) [m/s², m/s², rad/s²], and commands, in {B},

    τ = (m̂11·R(ψ0)ᵀ(a_x, a_y), m̂33·a_ψ) − h0 = T(ψ0)·a − h0,

with R(ψ0) the rotation {B} → {I} at the current heading and h0 [N, N, N·m] a load it holds
over the horizon. This module plans a.

**Prediction model**, per axis, state s = (e, ė, α): the error, its rate and the actual
acceleration α, which lags the planned one through the jets, α̇ = (a − α)/τ1, ë = α.
Exact zero-order hold at the period T_s (:func:`discretise`): s_{k+1} = A·s_k + B·a_k.

**Cost**, per axis, Σ_{k=0}^{N−1} (s_kᵀQs_k + R·a_k² + R_Δ·Δa_k²) + s_Nᵀ·P·s_N,
Q = diag(q_position, q_velocity, 0) (heading: q_heading, q_yaw_rate), Δa_k = a_k − a_{k−1}
with a_{−1} the previously applied acceleration, P the solution of the discrete algebraic
Riccati equation (DARE) of the problem without R_Δ (:func:`riccati`). With no constraint
active and R_Δ = 0 the plan's first move is the LQR's, a_0 = −K·s_0.

**Constraints**, what makes it an MPC: the jets' capacity. f = P_a·τ (6,), P_a =
:func:`~.allocation.pseudo_inverse` over the available jets; jet i's force (f_2i, f_2i+1) lies
in the regular n-gon inscribed in its circle of radius J_max, G·f_i ≤ J_max·cos(π/n), G's rows
(cos θ_k, sin θ_k), θ_k = 2πk/n (n = 16: at most 1.9 % conservative). With T(ψ0) and h0 frozen
these are linear in every a_k: G·P_i·T·a_k ≤ J_max·cos(π/n) + G·P_i·h0, k = 0 … N−1. The
acceleration giving τ = 0 satisfies them all, so the QP is always feasible unless the optional
rate bounds |a_k − a_{k−1}| ≤ Δ_max (per axis, 0 = none, the default) are set. Those slow OSQP
down (a cold solve from 28 m: 225 iterations without, 1075 with 5e-3 m/s² and 2.5e-4 rad/s²
per step, 2275 with 2e-3 m/s² and 1e-4 rad/s²).

**Defaults.** q_position = 1 m⁻² sets the cost's scale. For a double integrator the continuous
LQR has ω_n = (q/r)^¼ and ζ = ½·√(2 + q_v/√(q·r)), which the discrete loop with the lag
reproduces within 0.5 % (:func:`closed_loop_modes`):

======  =============================================  ===========  =====
axis    weights q, q_v, r                              ω_n [rad/s]  ζ
======  =============================================  ===========  =====
x, y    1 m⁻², 200 s²/m², 3·10⁴ s⁴/m²                  0.0762       0.888
ψ       800 rad⁻², 9.6·10⁴ s²/rad², 8·10⁶ s⁴/rad²      0.1005       0.894
======  =============================================  ===========  =====

A position bandwidth of 0.05–0.1 rad/s with ζ ≈ 0.9 reaches the 5 m circle from 28 m without
overshoot; the heading, 20° at most in the task, is a little faster. The lag's own pole stays
at ≈ 0.8 rad/s. The axes share the jets, so the ratio of their weights decides which gets the
thrust when it saturates: the heading's are the position's times (28.3 m)², a heading error
weighing as the displacement it gives a column (d_AG = 27.6 m). The balance serves OSQP too,
whose tolerances are relative to the largest gradient: with heading weights 800 times smaller,
the heading's first move was 1 % off and a cold solve took twice the iterations.
R_Δ = 0 by default: the lag is in the model, so a step of the plan is no surprise to it, and
the loop keeps exactly the ω_n, ζ above; raise R_Δ to smooth the plan against measurement
noise. N = 40 at T_s = 0.25 s looks 10 s ahead, more than the ≈ 3.7 s a jet needs to reverse.

**Solver**: OSQP on the condensed QP (the 3·N accelerations, step-major), built once
(:meth:`MpcSolver.build`): the Hessian is constant; each solve updates q (state, a_{−1}), the
bounds (h0, a_{−1}) and the constraint matrix's values (ψ0, the available jets) on a fixed
sparsity pattern, and warm-starts from the previous plan shifted by one step.

**Status** of a solve (:class:`MpcSolution`): 0 solved (OSQP "solved", or "solved inaccurate":
stopped at ``max_iter`` within 10× the tolerances, then the plan is used), 1 maximum iterations,
2 infeasible (only possible with rate bounds), 3 a non-finite result, 4 any other OSQP status.
On a status > 0 the command is the unconstrained LQR's τ scaled by one factor σ ∈ [0, 1] into
the polygons (direction-preserving; rate bounds are not enforced then). Every published τ,
solved or not, is inside the polygon set (to rounding): a plan's first move that exceeds it by
the solver's tolerance is scaled back the same way (then σ ≥ 1 − O(eps_abs)).

The package is numpy only; this module is the one exception: :class:`MpcSolver` needs ``osqp``
and ``scipy.sparse``, imported lazily (:func:`require_solver`), so importing the module, the
parameters and the design functions works without them.
"""

from __future__ import annotations

import importlib
import math
import time
from dataclasses import dataclass
from types import ModuleType
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .allocation import pseudo_inverse
from .errors import InputError, Problem, all_finite
from .kinematics import rotation
from .parameters import JETS, ParamSet, param
from .platform import THRUST_MAX

__all__ = [
    "AXES",
    "STATE_COLUMNS",
    "STATUS_INFEASIBLE",
    "STATUS_MAX_ITER",
    "STATUS_NON_FINITE",
    "STATUS_OTHER",
    "STATUS_SOLVED",
    "MpcParams",
    "MpcSolution",
    "MpcSolver",
    "SolverUnavailableError",
    "axis_weights",
    "closed_loop_modes",
    "discretise",
    "lqr_gain",
    "polygon",
    "require_solver",
    "riccati",
]

AXES = ("x", "y", "psi")
"""The planned axes, in the order of every (3,) vector and of the rows of a state."""
STATE_COLUMNS = ("e", "e_dot", "alpha")
"""The columns of an axis state: error, its rate, actual acceleration."""

STATUS_SOLVED = 0
"""OSQP solved (or solved inaccurate): the plan's first move is the command."""
STATUS_MAX_ITER = 1
"""OSQP stopped at ``max_iter`` outside 10× its tolerances: fallback."""
STATUS_INFEASIBLE = 2
"""OSQP found the QP primal infeasible (only possible with rate bounds): fallback."""
STATUS_NON_FINITE = 3
"""OSQP returned a non-finite plan or cost: fallback."""
STATUS_OTHER = 4
"""Any other OSQP status (time limit, dual infeasible, non-convex, interrupted): fallback."""

_OSQP_STATUS = {
    "OSQP_SOLVED": STATUS_SOLVED,
    "OSQP_SOLVED_INACCURATE": STATUS_SOLVED,
    "OSQP_MAX_ITER_REACHED": STATUS_MAX_ITER,
    "OSQP_PRIMAL_INFEASIBLE": STATUS_INFEASIBLE,
    "OSQP_PRIMAL_INFEASIBLE_INACCURATE": STATUS_INFEASIBLE,
}

_MISSING = (
    "ModelBasedMpcController needs the Python package {!r} (osqp and its scipy) in the host's "
    "Python: pip install osqp"
)
# OSQP 1.x adapts rho every 50 iterations (OSQP_ADAPTIVE_RHO_UPDATE_ITERATIONS, its default),
# never on a timing: a run is deterministic. Said explicitly, as 0.6's default was timed.
_ADAPTIVE_RHO_ITERATIONS = 1
_ADAPTIVE_RHO_INTERVAL = 50


class SolverUnavailableError(ImportError):
    """The QP solver's packages (``osqp``, ``scipy``) cannot be imported in this Python."""


def _solver_modules() -> tuple[ModuleType, ModuleType]:
    """``(osqp, scipy.sparse)``, imported now (scipy first: osqp needs it)."""
    modules = []
    for name, package in (("scipy.sparse", "scipy"), ("osqp", "osqp")):
        try:
            modules.append(importlib.import_module(name))
        except ImportError as err:
            raise SolverUnavailableError(_MISSING.format(package), name=package) from err
    sparse, osqp = modules
    return osqp, sparse


def require_solver() -> None:
    """Check that OSQP and scipy.sparse can be imported.

    Raises
    ------
    SolverUnavailableError
        Naming the missing package, with the command that installs it.
    """
    _solver_modules()


# ---------------------------------------------------------------- parameters


@dataclass(frozen=True)
class MpcParams(ParamSet):
    """Every number of the MPC's core; nested by the controller as group ``mpc``.

    Not a root set: the controller's root set validates it with its own parameters.
    Weights without a unit in the suite's table give theirs in the description.
    """

    horizon: int = param(
        40, ge=1, le=400, doc="prediction horizon N, in periods (40 x 0.25 s = 10 s ahead)"
    )
    period: float = param(
        0.25, unit="s", gt=0.0, le=10.0, doc="MPC period T_s: re-plan every T_s, hold between"
    )
    lag: float = param(
        1.25,
        unit="s",
        gt=0.0,
        doc="time constant tau_1 of the actual acceleration's lag behind the planned one "
        "(the jets; case A's tau_1)",
    )
    q_position: float = param(
        1.0, gt=0.0, doc="weight of the squared position error e_x, e_y [1/m^2] (cost scale)"
    )
    q_velocity: float = param(
        200.0,
        ge=0.0,
        doc="weight of the squared velocity error [s^2/m^2]: with r_accel, zeta = 0.89",
    )
    q_heading: float = param(
        800.0,
        gt=0.0,
        doc="weight of the squared heading error [1/rad^2]: q_position x (28.3 m)^2, a heading "
        "error weighs as the displacement it gives a column",
    )
    q_yaw_rate: float = param(
        9.6e4, ge=0.0, doc="weight of the squared yaw-rate error [s^2/rad^2]: zeta = 0.89"
    )
    r_accel: float = param(
        3.0e4,
        gt=0.0,
        doc="weight of the squared planned acceleration a_x, a_y [s^4/m^2]: with q_position, "
        "omega_n = 0.076 rad/s",
    )
    r_yaw_accel: float = param(
        8.0e6,
        gt=0.0,
        doc="weight of the squared planned yaw acceleration [s^4/rad^2]: omega_n = 0.10 rad/s",
    )
    r_delta: float = param(
        0.0,
        ge=0.0,
        doc="weight of the squared step of the planned a_x, a_y per period [s^4/m^2] "
        "(0 = none: the lag is modelled)",
    )
    r_yaw_delta: float = param(
        0.0, ge=0.0, doc="weight of the squared step of the planned yaw acceleration [s^4/rad^2]"
    )
    polygon_sides: int = param(
        16,
        ge=3,
        le=360,
        doc="sides n of the polygon inscribed in each jet's thrust circle (16: 1.9 % inside)",
    )
    thrust_max: float = param(THRUST_MAX, unit="N", gt=0.0, doc="jet thrust limit J_max")
    accel_step_max: float = param(
        0.0,
        ge=0.0,
        doc="bound on the step of the planned a_x, a_y per period [m/s^2] (0 = no bound)",
    )
    yaw_accel_step_max: float = param(
        0.0,
        ge=0.0,
        doc="bound on the step of the planned yaw acceleration per period [rad/s^2] (0 = no bound)",
    )
    max_iter: int = param(4000, ge=1, doc="OSQP's maximum number of iterations per solve")
    eps_abs: float = param(
        1e-4,
        gt=0.0,
        doc="OSQP's absolute tolerance (constraint rows are in units of J_max: 1e-4 = 2 N)",
    )
    eps_rel: float = param(1e-4, ge=0.0, doc="OSQP's relative tolerance")


def axis_weights(params: MpcParams) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Per axis x, y, ψ: Q (3, 3, 3) = diag(q_e, q_ė, 0) and R (3,) of the cost."""
    p = params
    q = [(p.q_position, p.q_velocity), (p.q_position, p.q_velocity), (p.q_heading, p.q_yaw_rate)]
    Q = np.array([np.diag([qe, qv, 0.0]) for qe, qv in q])
    return Q, np.array([p.r_accel, p.r_accel, p.r_yaw_accel])


def _delta_weights(params: MpcParams) -> NDArray[np.float64]:
    """R_Δ per axis (3,)."""
    return np.array([params.r_delta, params.r_delta, params.r_yaw_delta])


def _step_bounds(params: MpcParams) -> NDArray[np.float64]:
    """Δ_max per axis (3,) [m/s², m/s², rad/s²]; 0 = no bound."""
    return np.array([params.accel_step_max, params.accel_step_max, params.yaw_accel_step_max])


# ---------------------------------------------------------------- design (numpy only)


def discretise(lag: float, period: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Exact zero-order-hold discretisation of one axis: s_{k+1} = A·s_k + B·a_k.

    Continuous model ë = α, α̇ = (a − α)/τ1 with s = (e, ė, α). With x = T_s/τ1,
    g1 = 1 − e^{−x} and g2 = T_s − τ1·g1 = ∫₀^{T_s} (1 − e^{−t/τ1}) dt:

        A = [[1, T_s, τ1·g2], [0, 1, τ1·g1], [0, 0, e^{−x}]],   B = [T_s²/2 − τ1·g2, g2, g1]

    Parameters
    ----------
    lag : τ1 [s], > 0
    period : T_s [s], > 0

    Returns
    -------
    A : (3, 3)
    B : (3,) [s², s, 1] per unit of a
    """
    x = period / lag
    g1 = -math.expm1(-x)
    g2 = period - lag * g1
    A = np.array([[1.0, period, lag * g2], [0.0, 1.0, lag * g1], [0.0, 0.0, 1.0 - g1]])
    B = np.array([0.5 * period**2 - lag * g2, g2, g1])
    return A, B


def riccati(
    A: NDArray[np.float64],
    B: NDArray[np.float64],
    Q: NDArray[np.float64],
    R: float | NDArray[np.float64],
    *,
    rtol: float = 1e-13,
    max_doublings: int = 60,
) -> NDArray[np.float64]:
    """The stabilising solution P of the DARE P = Q + AᵀPA − AᵀPB(R + BᵀPB)⁻¹BᵀPA.

    The fixed-point iteration P_{j+1} = Q + AᵀP_jA − … converges only linearly, at the rate
    ρ(A − BK)² (0.967 per step for the defaults: ≈ 900 steps); its doubling form (the
    structure-preserving doubling algorithm, Chu, Fan & Lin 2005) jumps from iterate 2^k to
    2^{k+1} in one step, so it converges quadratically in a few dozen steps:

        W = I + G_k·H_k,  A_{k+1} = A_k·W⁻¹·A_k,  G_{k+1} = G_k + A_k·W⁻¹·G_k·A_kᵀ,
        H_{k+1} = H_k + A_kᵀ·H_k·W⁻¹·A_k,  from A_0 = A, G_0 = B·R⁻¹·Bᵀ, H_0 = Q;  H_k → P

    Parameters
    ----------
    A : (n, n)
    B : (n,) or (n, m)
    Q : (n, n), symmetric positive semi-definite, (A, Q) detectable
    R : scalar or (m, m), symmetric positive definite
    rtol : stop when max|H_{k+1} − H_k| ≤ rtol·max|H_{k+1}| (elementwise)
    max_doublings : at most this many doublings (2^60 fixed-point steps)

    Returns
    -------
    P : (n, n), symmetric

    Raises
    ------
    ValueError
        If the iteration has not converged (no stabilising solution: (A, B) not stabilisable).
    """
    B2 = np.reshape(B, (A.shape[0], -1))
    R2 = np.atleast_2d(np.asarray(R, dtype=float))
    Ak = np.array(A, dtype=float)
    G = B2 @ np.linalg.solve(R2, B2.T)
    H = np.array(Q, dtype=float)
    eye = np.eye(A.shape[0])
    with np.errstate(over="ignore", invalid="ignore"):  # a diverging iteration is refused below
        for _ in range(max_doublings):
            W = eye + G @ H
            WA = np.linalg.solve(W, Ak)
            G, H_next = G + Ak @ np.linalg.solve(W, G) @ Ak.T, H + Ak.T @ H @ WA
            Ak = Ak @ WA
            if not np.all(np.isfinite(H_next)):
                break
            if np.max(np.abs(H_next - H)) <= rtol * np.max(np.abs(H_next)):
                return 0.5 * (H_next + H_next.T)
            H = H_next
    raise ValueError("the Riccati iteration diverged or did not converge: is (A, B) stabilisable?")


def lqr_gain(
    A: NDArray[np.float64], B: NDArray[np.float64], R: float, P: NDArray[np.float64]
) -> NDArray[np.float64]:
    """K (3,) of one axis's LQR a = −K·s: K = (R + BᵀPB)⁻¹·BᵀPA, for B (3,) and R scalar."""
    return (B @ P @ A) / (R + B @ P @ B)


_Axis = tuple[NDArray[np.float64], float, NDArray[np.float64], NDArray[np.float64]]


def _design(params: MpcParams) -> tuple[NDArray[np.float64], NDArray[np.float64], list[_Axis]]:
    """(A, B) of an axis, and per axis (Q, R, P, K)."""
    A, B = discretise(params.lag, params.period)
    Q, R = axis_weights(params)
    axes: list[_Axis] = []
    for Qj, Rj in zip(Q, R, strict=True):
        P = riccati(A, B, Qj, Rj)
        axes.append((Qj, float(Rj), P, lqr_gain(A, B, float(Rj), P)))
    return A, B, axes


def closed_loop_modes(params: MpcParams) -> dict[str, tuple[float, float]]:
    """ω_n [rad/s] and ζ of each axis's dominant pole pair of the unconstrained loop (LQR).

    The discrete closed-loop poles z of A − B·K map to s = ln(z)/T_s; the dominant pair is the
    two slowest (smallest |s|), and (s − s1)(s − s2) = s² + 2ζω_n·s + ω_n² gives ω_n = √(s1·s2),
    ζ = −(s1 + s2)/(2ω_n) (for a complex pair ω_n = |s1|; ζ > 1 for two real poles).

    Returns
    -------
    ``{"x": (ω_n, ζ), "y": …, "psi": …}``
    """
    A, B, axes = _design(params)
    modes = {}
    for name, (_, _, _, K) in zip(AXES, axes, strict=True):
        z = np.linalg.eigvals(A - np.outer(B, K)).astype(complex)
        s = np.log(z) / params.period
        s1, s2 = s[np.argsort(np.abs(s))[:2]]
        omega = math.sqrt(abs((s1 * s2).real))
        modes[name] = (omega, float(-(s1 + s2).real / (2.0 * omega)))
    return modes


def polygon(sides: int) -> NDArray[np.float64]:
    """G (sides, 2): the outward normals (cos θ_k, sin θ_k), θ_k = 2πk/n, of the inscribed n-gon.

    A force vector w is inside the n-gon inscribed in the circle of radius J iff
    G·w ≤ J·cos(π/n).
    """
    theta = 2.0 * math.pi * np.arange(sides) / sides
    return np.column_stack([np.cos(theta), np.sin(theta)])


def _prediction(
    A: NDArray[np.float64], B: NDArray[np.float64], horizon: int
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Φ (3N, 3) and Γ (3N, N) with (s_1 … s_N) = Φ·s_0 + Γ·(a_0 … a_{N−1}), one axis."""
    powers = [np.eye(3)]
    for _ in range(horizon):
        powers.append(A @ powers[-1])
    Phi = np.vstack(powers[1:])
    Gamma = np.zeros((3 * horizon, horizon))
    for k in range(1, horizon + 1):
        for i in range(k):
            Gamma[3 * (k - 1) : 3 * k, i] = powers[k - 1 - i] @ B
    return Phi, Gamma


# ---------------------------------------------------------------- the solver


@dataclass(frozen=True)
class _Condensed:
    """The condensed QP's constant parts, per axis j = x, y, ψ (numpy only)."""

    K: NDArray[np.float64]  # (3, 3): row j is the LQR gain K_j
    P: NDArray[np.float64]  # (3, 3, 3): the terminal weights P_j
    F: NDArray[np.float64]  # (3, N, 3): ΓᵀQ̄_jΦ, the plan's gradient per unit s_0
    W: NDArray[np.float64]  # (3, 3, 3): Q_j + ΦᵀQ̄_jΦ, the cost's constant per s_0
    hessian: NDArray[np.float64]  # (3N, 3N): OSQP's P = 2·H, step-major

    @classmethod
    def of(cls, params: MpcParams) -> _Condensed:
        """Condense the horizon of ``params``."""
        N = params.horizon
        A, B, axes = _design(params)
        Phi, Gamma = _prediction(A, B, N)
        D = np.eye(N) - np.eye(N, k=-1)
        F, W = [], []
        hessian = np.zeros((3 * N, 3 * N))
        for j, ((Qj, Rj, Pj, _), rd) in enumerate(zip(axes, _delta_weights(params), strict=True)):
            Qbar = np.kron(np.eye(N), Qj)
            Qbar[-3:, -3:] = Pj
            F.append(Gamma.T @ Qbar @ Phi)
            W.append(Qj + Phi.T @ Qbar @ Phi)
            hessian[j::3, j::3] = 2.0 * (Gamma.T @ Qbar @ Gamma + Rj * np.eye(N) + rd * D.T @ D)
        return cls(
            K=np.array([K for *_, K in axes]),
            P=np.array([P for _, _, P, _ in axes]),
            F=np.array(F),
            W=np.array(W),
            hessian=hessian,
        )


@dataclass(frozen=True)
class MpcSolution:
    """One solve's answer; vectors in the order x, y, ψ (accelerations) or F_x, F_y, N_z."""

    accel: NDArray[np.float64]  # a_0 (3,) in {I} [m/s², m/s², rad/s²]: gives τ
    tau: NDArray[np.float64]  # τ = T(ψ0)·a_0 − h0 (3,) [N, N, N·m] in {B}: the command, finite
    status: int  # 0 solved, > 0 the fallback's reason (STATUS_*)
    iterations: int  # OSQP's iterations
    solve_time: float  # [s] wall time of the whole solve call (time.perf_counter)
    cost: float  # the plan's full cost J (s_0's own stage included), or Σ_j s_jᵀP_js_j


class MpcSolver:
    """The condensed QP of the MPC in an OSQP workspace, built once per run.

    An exception to the project's "pure functions over immutable state": OSQP's workspace
    (the factorised KKT matrix, the iterates) and the warm start (the last plan and its duals)
    are state by nature, kept here and changed by :meth:`solve`; everything else (model,
    weights, gains, pseudo-inverses) is fixed by :meth:`build`. One instance per run, used
    by one thread; a solve that raises leaves the warm start as it was.

    Decision variables x = (a_0, …, a_{N−1}), step-major (x[3k + j] = a_k of axis j). OSQP
    minimises ½xᵀPx + qᵀx subject to l ≤ A·x ≤ u, with P = 2·H, H = blkdiag over the axes of
    ΓᵀQ̄_jΓ + R_j·I + R_Δ,j·DᵀD (Q̄_j = blkdiag(Q_j, …, Q_j, P_j), D the first difference,
    (s_1 … s_N) = Φ·s_0 + Γ·a), and q = 2·(ΓᵀQ̄_jΦ·s_0 − R_Δ,j·a_{−1}·e_0). The rows of A are,
    step by step, the 3n polygon rows (jets A, B, C, n sides each, in units of J_max), then one
    rate row per bounded axis.
    """

    def __init__(
        self,
        params: MpcParams,
        mass: NDArray[np.float64],
        B: NDArray[np.float64],
        osqp: ModuleType,
        sparse: ModuleType,
    ) -> None:
        """Use :meth:`build` (which imports ``osqp`` and ``scipy.sparse`` first)."""
        self.params = params
        self.mass = np.array(mass, dtype=float)
        self.B = np.array(B, dtype=float)
        condensed = _Condensed.of(params)
        self.K, self.P_terminal = condensed.K, condensed.P
        self._condensed = condensed
        bounds = _step_bounds(params)
        self._rate_axes = np.flatnonzero(bounds > 0.0)
        self._rate_bound = bounds[self._rate_axes]
        self._r_delta = _delta_weights(params)
        self._G3 = np.kron(np.eye(len(JETS)), polygon(params.polygon_sides))  # (3n, 6)
        self._limit = math.cos(math.pi / params.polygon_sides)
        self._inverses = [pseudo_inverse(self.B, _pattern(mask)) for mask in range(8)]
        self._rows_per_step = self._G3.shape[0] + self._rate_axes.size
        N, m = params.horizon, self._rows_per_step * params.horizon
        rows, cols, self._values = _constraint_pattern(params)
        self._order = np.lexsort((rows, cols))  # pattern entry of each CSC entry
        # The CSC arrays by hand, so no zero value ever leaves the pattern.
        indptr = np.searchsorted(cols[self._order], np.arange(3 * N + 1))
        A_qp = sparse.csc_matrix(
            (self._values[self._order], rows[self._order], indptr), shape=(m, 3 * N)
        )
        self._workspace = osqp.OSQP()
        self._workspace.setup(
            P=sparse.csc_matrix(np.triu(condensed.hessian)),
            q=np.zeros(3 * N),
            A=A_qp,
            l=np.full(m, -np.inf),
            u=np.full(m, np.inf),
            verbose=False,
            polishing=False,  # OSQP 1.x prints on stdout when polishing finds no active set
            max_iter=params.max_iter,
            eps_abs=params.eps_abs,
            eps_rel=params.eps_rel,
            warm_starting=True,
            adaptive_rho=_ADAPTIVE_RHO_ITERATIONS,
            adaptive_rho_interval=_ADAPTIVE_RHO_INTERVAL,
        )
        self._status_names = {int(s.value): s.name for s in osqp.SolverStatus}
        self._plan = np.zeros(3 * N)
        self._duals = np.zeros(m)

    @classmethod
    def build(
        cls, params: MpcParams, mass: NDArray[np.float64], B: NDArray[np.float64]
    ) -> MpcSolver:
        """Set the QP up once: Hessian, constraint pattern, OSQP settings.

        Parameters
        ----------
        params : validated (by the caller's root set)
        mass : the diagonal of the controller's M̂ (m̂11, m̂22 [kg], m̂33 [kg·m²]), > 0
        B : the control matrix (3, 6) of eq. (2b), :func:`~.geometry.control_matrix`

        Raises
        ------
        SolverUnavailableError
            If ``osqp`` or ``scipy`` cannot be imported.
        """
        osqp, sparse = _solver_modules()
        return cls(params, mass, B, osqp, sparse)

    # ------------------------------------------------------------ helpers of the caller

    def input_matrix(self, psi0: float) -> NDArray[np.float64]:
        """T(ψ0) (3, 3) of τ = T·a − h0: blkdiag(diag(m̂11, m̂22)·R(ψ0)ᵀ, m̂33)."""
        T = np.zeros((3, 3))
        T[:2, :2] = self.mass[:2, None] * rotation(psi0).T
        T[2, 2] = self.mass[2]
        return T

    def inverse(self, available: NDArray[np.bool_]) -> NDArray[np.float64]:
        """P_a (6, 3), :func:`~.allocation.pseudo_inverse` for ``available`` (3,) booleans."""
        return self._inverses[sum(1 << i for i, ok in enumerate(available) if ok)]

    def jet_forces(
        self, tau: NDArray[np.float64], available: NDArray[np.bool_]
    ) -> NDArray[np.float64]:
        """f = P_a·τ [N] (6,), jet i's force (f_2i, f_2i+1), zero for a lost jet; τ (3,)."""
        return self.inverse(available) @ np.asarray(tau, dtype=float)

    def polygon_scale(self, tau: NDArray[np.float64], available: NDArray[np.bool_]) -> float:
        """The largest σ ∈ [0, 1] with σ·τ inside every jet's polygon (τ = 0 always is).

        Every polygon row g = G·P_i·τ/J_max must satisfy σ·g ≤ cos(π/n), so
        σ = min(1, cos(π/n)/max g).
        """
        peak = float(np.max(self._G3 @ self.jet_forces(tau, available))) / self.params.thrust_max
        return 1.0 if peak <= self._limit else self._limit / peak

    def lqr(self, state: NDArray[np.float64]) -> NDArray[np.float64]:
        """The unconstrained first move a = −K_j·s_j per axis (3,), for ``state`` (3, 3)."""
        return -np.einsum("ij,ij->i", self.K, np.asarray(state, dtype=float))

    # ------------------------------------------------------------ the solve

    def solve(
        self,
        state: NDArray[np.float64],
        accel_prev: NDArray[np.float64],
        psi0: float,
        h0: NDArray[np.float64],
        available: NDArray[np.bool_],
    ) -> MpcSolution:
        """Plan the horizon from ``state``; return its first move, or the fallback's.

        Parameters
        ----------
        state : (3, 3), rows x, y, ψ; columns (e, ė, α) [m, m/s, m/s²] ([rad, rad/s, rad/s²])
        accel_prev : a_{−1} (3,), the acceleration applied over the last period
        psi0 : the current heading ψ0 [rad], frozen over the horizon
        h0 : the load (3,) [N, N, N·m] of τ = T(ψ0)·a − h0, held over the horizon
        available : (3,) booleans, jets A, B, C

        Raises
        ------
        InputError
            If an input is not finite, or so large that the command overflows; the warm
            start is left as it was.
        """
        start = time.perf_counter()
        state = np.asarray(state, dtype=float)
        accel_prev = np.asarray(accel_prev, dtype=float)
        h0 = np.asarray(h0, dtype=float)
        available = np.asarray(available, dtype=bool)
        _check_finite(state, accel_prev, psi0, h0)
        N = self.params.horizon
        T = self.input_matrix(psi0)
        rows = self._G3 @ self.inverse(available) / self.params.thrust_max  # (3n, 3) per unit τ
        with np.errstate(over="ignore", invalid="ignore"):
            q, constant = self._linear_cost(state, accel_prev)
            lower, upper = self._bounds(self._limit + rows @ h0, accel_prev)
            values = self._values.copy()
            values[: rows.size * N] = np.tile(rows @ T, (N, 1)).ravel()
            self._workspace.update(q=q, l=lower, u=upper, Ax=values[self._order])
            self._workspace.warm_start(x=self._shift(self._plan, 3), y=self._shift(self._duals))
            result = self._workspace.solve(raise_error=False)
            status = self._status(result)
            if status == STATUS_SOLVED:
                accel = np.array(result.x[:3])
                cost = float(result.info.obj_val) + constant
                plan, duals = np.array(result.x), np.array(result.y)
            else:
                accel = self.lqr(state)
                cost = float(np.einsum("ji,jik,jk->", state, self.P_terminal, state))
            tau = T @ accel - h0
            sigma = self.polygon_scale(tau, available)
            if sigma < 1.0:
                tau = sigma * tau
                accel = np.linalg.solve(T, tau + h0)
        if not (all_finite((tau, accel)) and math.isfinite(cost)):
            raise InputError(
                [Problem("state", state.tolist(), "too large: the MPC's command overflows")],
                kind="input out of range",
            )
        if status != STATUS_SOLVED:  # the next solve starts from the fallback held
            plan, duals = np.tile(accel, N), np.zeros_like(self._duals)
        self._plan, self._duals = plan, duals
        return MpcSolution(
            accel=accel,
            tau=tau,
            status=status,
            iterations=int(result.info.iter),
            solve_time=time.perf_counter() - start,
            cost=cost,
        )

    def _linear_cost(
        self, state: NDArray[np.float64], accel_prev: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], float]:
        """q (3N,) of OSQP's objective, and the constant the objective leaves out."""
        c = self._condensed
        g = np.einsum("jki,ji->kj", c.F, state)  # (N, 3): step-major
        g[0] -= self._r_delta * accel_prev
        constant = float(np.einsum("ji,jik,jk->", state, c.W, state))
        constant += float(self._r_delta @ accel_prev**2)
        return 2.0 * g.ravel(), constant

    def _bounds(
        self, polygon_upper: NDArray[np.float64], accel_prev: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(l, u) of every row: the polygon rows ≤ ``polygon_upper`` (3n,), the rates ±Δ_max."""
        n_poly = polygon_upper.size
        lower = np.full((self.params.horizon, self._rows_per_step), -np.inf)
        upper = np.empty_like(lower)
        upper[:, :n_poly] = polygon_upper
        lower[:, n_poly:] = -self._rate_bound
        upper[:, n_poly:] = self._rate_bound
        lower[0, n_poly:] += accel_prev[self._rate_axes]
        upper[0, n_poly:] += accel_prev[self._rate_axes]
        return lower.ravel(), upper.ravel()

    def _shift(self, vector: NDArray[np.float64], block: int | None = None) -> NDArray[np.float64]:
        """A plan (block 3) or its duals one step on: step 0 dropped, the last step repeated."""
        size = self._rows_per_step if block is None else block
        return np.concatenate([vector[size:], vector[-size:]])

    def _status(self, result: Any) -> int:
        """The solve's ``STATUS_*`` from OSQP's status and the finiteness of its answer."""
        name = self._status_names.get(int(result.info.status_val), "unknown")
        status = _OSQP_STATUS.get(name, STATUS_OTHER)
        finite = all_finite((result.x,)) and math.isfinite(result.info.obj_val)
        return STATUS_NON_FINITE if status == STATUS_SOLVED and not finite else status


def _pattern(mask: int) -> NDArray[np.bool_]:
    """The availability (3,) of bit mask Σ 2^i over the available jets i."""
    return np.array([bool(mask >> i & 1) for i in range(len(JETS))])


def _constraint_pattern(
    params: MpcParams,
) -> tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.float64]]:
    """Rows, columns and initial values of every structural entry of the constraint matrix.

    First the polygon blocks, step by step, each (3n, 3) dense in row-major order (their values
    are set at every solve, zero or not, so the pattern never changes), then the rate rows
    (+1 on a_k, −1 on a_{k−1}: constant).
    """
    N, n_poly = params.horizon, 3 * params.polygon_sides
    rate_axes = np.flatnonzero(_step_bounds(params) > 0.0)
    per_step = n_poly + rate_axes.size
    k, r, j = np.meshgrid(np.arange(N), np.arange(n_poly), np.arange(3), indexing="ij")
    rows = [(k * per_step + r).ravel()]
    cols = [(3 * k + j).ravel()]
    values = [np.zeros(rows[0].size)]
    steps = np.arange(N)
    for b, axis in enumerate(rate_axes):
        rows += [steps * per_step + n_poly + b, steps[1:] * per_step + n_poly + b]
        cols += [3 * steps + axis, 3 * steps[:-1] + axis]
        values += [np.ones(N), -np.ones(N - 1)]
    return np.concatenate(rows), np.concatenate(cols), np.concatenate(values)


def _check_finite(
    state: NDArray[np.float64],
    accel_prev: NDArray[np.float64],
    psi0: float,
    h0: NDArray[np.float64],
) -> None:
    """Raise :class:`InputError` naming every non-finite input (``state.x.e``, ``h0.Nz`` …)."""
    if all_finite((state.ravel(), accel_prev, h0)) and math.isfinite(psi0):
        return
    named = [
        *(
            (f"state.{axis}.{column}", state[i, c])
            for i, axis in enumerate(AXES)
            for c, column in enumerate(STATE_COLUMNS)
        ),
        *((f"accel_prev.{axis}", v) for axis, v in zip(AXES, accel_prev, strict=True)),
        ("psi0", psi0),
        *((f"h0.{name}", v) for name, v in zip(("Fx", "Fy", "Nz"), h0, strict=True)),
    ]
    problems = [Problem(n, float(v), "must be finite") for n, v in named if not math.isfinite(v)]
    raise InputError(problems)
