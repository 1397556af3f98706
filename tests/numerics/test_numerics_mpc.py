"""The MPC's numerical core: exact discretisation, Riccati, the LQR identity, the jets' polygon
constraints, a receding-horizon closed loop on the exact prediction model, the fallback, the
warm start, a missing solver and bad parameters.

Design: ``docs/controllers.md`` ("The model-based MPC"). Per axis s = (e, ė, α), ë = α,
α̇ = (a − α)/τ1 (ZOH at T_s); τ = T(ψ0)·a − h0 with T = blkdiag(m̂11·R(ψ0)ᵀ, m̂33); jet i's
f_i = P_i·τ in the n-gon G·f_i ≤ J_max·cos(π/n).
"""

from __future__ import annotations

import math
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace
from typing import Any, ClassVar

import numpy as np
import osqp
import pytest
import scipy.linalg
import scipy.sparse

from fmus.fmi.units import UNITS
from fmus.numerics.allocation import pseudo_inverse
from fmus.numerics.errors import InputError, ParameterError
from fmus.numerics.geometry import control_matrix
from fmus.numerics.mpc import (
    STATUS_INFEASIBLE,
    STATUS_MAX_ITER,
    STATUS_NON_FINITE,
    STATUS_SOLVED,
    MpcParams,
    MpcSolution,
    MpcSolver,
    SolverUnavailableError,
    axis_weights,
    closed_loop_modes,
    discretise,
    polygon,
    require_solver,
    riccati,
)
from fmus.numerics.parameters import ParamSet, from_flat, group, specs
from fmus.numerics.plant import PlantModel, PlantParams

DEG = math.pi / 180.0
ROOT = Path(__file__).resolve().parents[2]
ALL = np.array([True, True, True])
B_LOST = np.array([True, False, True])
_PLANT = PlantParams()
_MODEL = PlantModel.from_params(_PLANT)
M11, M33 = _MODEL.m11, _MODEL.m33  # 765 t, 3.48e8 kg·m²
MASS = np.array([M11, M11, M33])
B = control_matrix(_PLANT.d_AG, _PLANT.d_DG, _PLANT.d_DC)
J_MAX = _PLANT.thrust_max
LIMIT = J_MAX * math.cos(math.pi / 16)  # the 16-gon's edges: 19 616 N


def _solver(**params: Any) -> MpcSolver:
    return MpcSolver.build(MpcParams(**params), MASS, B)


def _state(x: float, y: float, psi: float) -> np.ndarray:
    """Errors (x, y, ψ) [m, m, rad] at rest."""
    s = np.zeros((3, 3))
    s[:, 0] = (x, y, psi)
    return s


def _polygon_rows(solver: MpcSolver, tau: np.ndarray, available: np.ndarray) -> np.ndarray:
    """G·f_i [N] of every jet and side, (3, 16)."""
    f = solver.jet_forces(tau, available).reshape(3, 2)
    return f @ polygon(16).T


def _thrusts(solver: MpcSolver, tau: np.ndarray, available: np.ndarray) -> np.ndarray:
    f = solver.jet_forces(tau, available)
    return np.hypot(f[0::2], f[1::2])


# ---------------------------------------------------------------- design


@pytest.mark.parametrize(("lag", "period"), [(1.25, 0.25), (1.0, 0.1), (0.7, 2.0), (5.0, 0.05)])
def test_discretise_is_the_exact_zero_order_hold(lag: float, period: float) -> None:
    """A, B = the blocks of expm([[A_c, B_c], [0, 0]]·T_s) (Van Loan)."""
    Ac = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, -1.0 / lag]])
    M = np.zeros((4, 4))
    M[:3, :3], M[2, 3] = Ac * period, period / lag
    E = scipy.linalg.expm(M)
    A, Bd = discretise(lag, period)
    np.testing.assert_allclose(A, E[:3, :3], rtol=1e-10, atol=1e-15)
    np.testing.assert_allclose(Bd, E[:3, 3], rtol=1e-9, atol=1e-15)


def test_riccati_matches_scipy() -> None:
    A, Bd = discretise(1.25, 0.25)
    Q, R = axis_weights(MpcParams())
    cases = [(Qj, float(Rj)) for Qj, Rj in zip(Q, R, strict=True)]
    cases += [(np.diag([1e-3, 0.0, 0.0]), 1e6), (np.diag([1.0, 1.0, 1.0]), 1e-4)]
    for Qj, Rj in cases:
        P = riccati(A, Bd, Qj, Rj)
        expected = scipy.linalg.solve_discrete_are(A, Bd[:, None], Qj, np.array([[Rj]]))
        np.testing.assert_allclose(P, expected, rtol=1e-8)


def test_riccati_refuses_an_unstabilisable_pair() -> None:
    """An unstable mode the input cannot reach: no stabilising P."""
    with pytest.raises(ValueError, match="stabilisable"):
        riccati(np.diag([2.0, 1.0]), np.array([0.0, 1.0]), np.eye(2), 1.0)


def test_default_modes_have_the_specified_bandwidth_and_damping() -> None:
    """x, y: ω_n ∈ [0.05, 0.1] rad/s, ζ ∈ [0.8, 1]. Measured: x, y (0.0762, 0.888), ψ (0.1005,
    0.894), the continuous double-integrator LQR's ω_n = (q/r)^¼, ζ = ½√(2 + q_v/√(q·r)) within
    0.5 %: the lag (τ1 = 1.25 s, pole ≈ 0.8 rad/s) barely moves the dominant pair."""
    p = MpcParams()
    modes = closed_loop_modes(p)
    print(f"\nclosed-loop modes (omega_n [rad/s], zeta): {modes}")
    for axis in ("x", "y"):
        omega, zeta = modes[axis]
        assert 0.05 <= omega <= 0.1
        assert 0.8 <= zeta <= 1.0
    assert modes["x"] == modes["y"]
    for axis, (q, qv, r) in {
        "x": (p.q_position, p.q_velocity, p.r_accel),
        "psi": (p.q_heading, p.q_yaw_rate, p.r_yaw_accel),
    }.items():
        omega, zeta = modes[axis]
        assert omega == pytest.approx((q / r) ** 0.25, rel=5e-3)
        assert zeta == pytest.approx(0.5 * math.sqrt(2.0 + qv / math.sqrt(q * r)), rel=5e-3)


# ---------------------------------------------------------------- one solve


def test_unconstrained_first_move_is_the_lqr_move() -> None:
    """No constraint active, R_Δ = 0, terminal P from the DARE: the finite-horizon plan's first
    move is the infinite-horizon LQR's −K·s, and its cost is the LQR's cost-to-go sᵀPs.

    Hand check: the DARE's P makes s_Nᵀ·P·s_N the exact cost of every step after N under
    a = −K·s, so the N-step problem is the infinite one. Measured: τ equal within 2e-6
    relative (0.3 N·m of 2e5 N·m in yaw: OSQP's tolerance), the cost within 1e-13.
    """
    solver = _solver()
    state = np.array([[2.0, -0.05, 0.001], [-1.5, 0.02, -0.0005], [2.0 * DEG, 5e-4, 0.0]])
    psi0, h0 = 0.4, np.array([3e3, -2e3, 5e4])
    sol = solver.solve(state, np.zeros(3), psi0, h0, ALL)
    assert sol.status == STATUS_SOLVED
    assert _polygon_rows(solver, sol.tau, ALL).max() < 0.5 * LIMIT  # far from any constraint
    tau_lqr = solver.input_matrix(psi0) @ solver.lqr(state) - h0
    np.testing.assert_allclose(sol.tau, tau_lqr, rtol=1e-4, atol=1.0)
    np.testing.assert_allclose(sol.accel, solver.lqr(state), rtol=1e-4, atol=1e-9)
    cost_to_go = sum(s @ P @ s for s, P in zip(state, solver.P_terminal, strict=True))
    assert sol.cost == pytest.approx(cost_to_go, rel=1e-6)


def _literal_cost(
    plan: np.ndarray, s: np.ndarray, a_prev: float, axis: int, p: MpcParams, P: np.ndarray
) -> float:
    """The spec's cost of one axis, term by term: Σ_k (s_kᵀQs_k + R·a_k² + R_Δ·Δa_k²) + s_NᵀPs_N."""
    A, Bd = discretise(p.lag, p.period)
    Q, R = (w[axis] for w in axis_weights(p))
    rd = (p.r_delta, p.r_delta, p.r_yaw_delta)[axis]
    J = 0.0
    for a in plan:
        J += s @ Q @ s + R * a**2 + rd * (a - a_prev) ** 2
        s, a_prev = A @ s + Bd * a, a
    return float(J + s @ P @ s)


def test_a_short_horizon_with_step_weights_minimises_the_literal_cost() -> None:
    """N = 3, R_Δ > 0, unconstrained: the first move and the cost are those of the minimiser of
    the spec's cost written out term by term (a quadratic: its gradient and Hessian read off
    exactly from its values at ±h and pairs of unit plans)."""
    p = MpcParams(horizon=3, r_delta=3e5, r_yaw_delta=2e5)
    solver = MpcSolver.build(p, MASS, B)
    state = np.array([[1.0, -0.02, 0.001], [-0.5, 0.01, 0.0], [0.01, 0.0, -1e-5]])
    a_prev = np.array([0.004, -0.003, 5e-5])
    sol = solver.solve(state, a_prev, 0.2, np.zeros(3), ALL)
    assert sol.status == STATUS_SOLVED
    A, Bd = discretise(p.lag, p.period)
    cost = 0.0
    for j, (Qj, Rj) in enumerate(zip(*axis_weights(p), strict=True)):
        P = scipy.linalg.solve_discrete_are(A, Bd[:, None], Qj, np.array([[Rj]]))

        def J(plan: np.ndarray, j: int = j, P: np.ndarray = P) -> float:
            return _literal_cost(plan, state[j], float(a_prev[j]), j, p, P)

        h = 0.01 * np.eye(3)
        g = np.array([(J(h[i]) - J(-h[i])) / 0.02 for i in range(3)])
        H = np.array(
            [
                [(J(h[i] + h[k]) - J(h[i]) - J(h[k]) + J(0 * h[0])) / 1e-4 for k in range(3)]
                for i in range(3)
            ]
        )
        best = -np.linalg.solve(H, g)
        assert sol.accel[j] == pytest.approx(best[0], rel=1e-3)
        cost += J(best)
    assert sol.cost == pytest.approx(cost, rel=1e-6)


def test_lqr_is_minus_k_s_with_the_dare_gain() -> None:
    solver = _solver()
    A, Bd = discretise(1.25, 0.25)
    state = np.array([[1.0, 0.1, 0.01], [-2.0, 0.0, 0.0], [0.1, -0.01, 0.0]])
    for j, (Qj, Rj) in enumerate(zip(*axis_weights(MpcParams()), strict=True)):
        P = scipy.linalg.solve_discrete_are(A, Bd[:, None], Qj, np.array([[Rj]]))
        K = (Bd @ P @ A) / (Rj + Bd @ P @ Bd)
        assert solver.lqr(state)[j] == pytest.approx(-K @ state[j], rel=1e-8)


def test_jet_forces_realise_tau_with_the_allocators_pseudo_inverse() -> None:
    solver = _solver()
    tau = np.array([12e3, -7e3, 3e5])
    for available in (ALL, B_LOST):
        f = solver.jet_forces(tau, available)
        np.testing.assert_array_equal(f, pseudo_inverse(B, available) @ tau)
        np.testing.assert_allclose(B @ f, tau, rtol=1e-12)
    assert np.all(solver.jet_forces(tau, B_LOST)[2:4] == 0.0)


def _reference_first_move(
    state: np.ndarray, psi0: float, h0: np.ndarray, available: np.ndarray
) -> np.ndarray:
    """τ of an independently built QP's first move (default parameters, a_{−1} = 0, R_Δ = 0).

    Axis-major variables, the prediction by stepping (s_{k+1} = A·s_k + B·a_k with A, B from
    scipy's expm), P from scipy's DARE, the constraint matrix given once at setup (never
    updated), solved by a fresh OSQP to 1e-8.
    """
    p, N = MpcParams(), MpcParams().horizon
    E = scipy.linalg.expm(
        np.array([[0, 1, 0, 0], [0, 0, 1, 0], [0, 0, -1 / p.lag, 1 / p.lag], [0, 0, 0, 0]])
        * p.period
    )
    A, Bd = E[:3, :3], E[:3, 3]
    H, g = np.zeros((3 * N, 3 * N)), np.zeros(3 * N)
    for j, (Qj, Rj) in enumerate(zip(*axis_weights(p), strict=True)):
        P = scipy.linalg.solve_discrete_are(A, Bd[:, None], Qj, np.array([[Rj]]))
        Phi, Gamma = np.eye(3), np.zeros((3, N))  # s_k = Phi·s_0 + Gamma·a_j
        Hj, gj = Rj * np.eye(N), np.zeros(N)
        for k in range(N):
            Phi, Gamma = A @ Phi, A @ Gamma
            Gamma[:, k] += Bd
            W = P if k == N - 1 else Qj
            Hj, gj = Hj + Gamma.T @ W @ Gamma, gj + Gamma.T @ W @ Phi @ state[j]
        H[j * N : (j + 1) * N, j * N : (j + 1) * N], g[j * N : (j + 1) * N] = Hj, gj
    c, s = math.cos(psi0), math.sin(psi0)
    T = np.diag([M11, M11, M33])
    T[:2, :2] = M11 * np.array([[c, s], [-s, c]])  # m̂11·R(ψ0)ᵀ
    rows = np.kron(np.eye(3), polygon(16)) @ pseudo_inverse(B, available)  # G·P_i per unit τ
    C = np.zeros((rows.shape[0] * N, 3 * N))
    for k in range(N):
        for j in range(3):
            C[k * rows.shape[0] : (k + 1) * rows.shape[0], j * N + k] = (rows @ T)[:, j]
    upper = np.tile(LIMIT + rows @ h0, N)
    qp = osqp.OSQP()
    qp.setup(
        P=scipy.sparse.csc_matrix(np.triu(2.0 * H)),
        q=2.0 * g,
        A=scipy.sparse.csc_matrix(C),
        l=np.full(upper.size, -np.inf),
        u=upper,
        verbose=False,
        eps_abs=1e-8,
        eps_rel=1e-8,
        max_iter=200_000,
    )
    result = qp.solve(raise_error=True)
    return T @ result.x[::N] - h0


@pytest.mark.parametrize(
    ("psi0", "h0", "available"),
    [
        pytest.param(0.0, (0.0, 0.0, 0.0), ALL, id="psi0=0"),
        pytest.param(0.7, (8e3, -5e3, 2e5), ALL, id="psi0=0.7,h0"),
        pytest.param(0.7, (8e3, -5e3, 2e5), B_LOST, id="psi0=0.7,h0,B lost"),
    ],
)
def test_a_large_error_saturates_the_polygons_not_more(
    psi0: float, h0: tuple[float, float, float], available: np.ndarray
) -> None:
    """28 m and 20° off: the LQR would ask for more than the jets have; the MPC's first move
    is the constrained optimum (an independent QP's, to 0.2 % of J_max per jet force), puts at
    least one jet on its polygon and none outside (so |f_i| ≤ J_max)."""
    solver = _solver()
    state = _state(-20.0, -20.0, -20.0 * DEG)
    h = np.array(h0)
    sol = solver.solve(state, np.zeros(3), psi0, h, available)
    assert sol.status == STATUS_SOLVED
    assert np.all(np.isfinite(sol.tau))
    tau_lqr = solver.input_matrix(psi0) @ solver.lqr(state) - h
    assert _polygon_rows(solver, tau_lqr, available).max() > 1.5 * LIMIT  # LQR: infeasible
    rows = _polygon_rows(solver, sol.tau, available)
    assert rows.max() <= LIMIT * (1.0 + 1e-12)
    assert rows.max() >= LIMIT * (1.0 - 1e-3)  # active: a jet on its polygon
    thrust = _thrusts(solver, sol.tau, available)
    assert np.all(thrust <= J_MAX * (1.0 + 1e-12))
    assert np.all(thrust[~available] == 0.0)
    reference = _reference_first_move(state, psi0, h, available)
    np.testing.assert_allclose(
        solver.jet_forces(sol.tau, available),
        solver.jet_forces(reference, available),
        rtol=0.0,
        atol=0.002 * J_MAX,
    )
    # τ = T·a − h0 holds for the published pair.
    np.testing.assert_allclose(sol.tau, solver.input_matrix(psi0) @ sol.accel - h, atol=1e-6)


def test_updates_of_the_constraint_values_keep_the_pattern() -> None:
    """One workspace, its constraint values updated in place: ψ0 = 0 (zeros in the rotation),
    ψ0 = 0.7, jet B lost (zero rows), all jets at ψ0 = 0 again. Each first move is the
    independent QP's (to 0.2 % of J_max per jet force) and on the polygon."""
    solver = _solver()
    state = _state(-20.0, -20.0, -20.0 * DEG)
    h0 = np.array([2e3, 1e3, -1e5])
    for psi0, available in ((0.0, ALL), (0.7, ALL), (0.7, B_LOST), (0.0, ALL)):
        sol = solver.solve(state, np.zeros(3), psi0, h0, available)
        assert sol.status == STATUS_SOLVED
        np.testing.assert_allclose(
            solver.jet_forces(sol.tau, available),
            solver.jet_forces(_reference_first_move(state, psi0, h0, available), available),
            rtol=0.0,
            atol=0.002 * J_MAX,
        )
        assert _polygon_rows(solver, sol.tau, available).max() >= LIMIT * (1.0 - 1e-3)


def test_rate_bounds_limit_the_step_of_the_plan() -> None:
    """Steps of a jet's full acceleration in ≈ 4 s (0.077 m/s², 4e-3 rad/s²): 5e-3 m/s² and
    2.5e-4 rad/s² per 0.25 s. Measured: 1075 iterations cold (tighter bounds need more: 2275
    at 2e-3 m/s² and 1e-4 rad/s²)."""
    step = np.array([5e-3, 5e-3, 2.5e-4])
    solver = _solver(accel_step_max=step[0], yaw_accel_step_max=step[2])
    state = _state(-20.0, -20.0, -20.0 * DEG)
    a_prev = np.array([0.01, -0.01, 0.0])
    sol = solver.solve(state, a_prev, 0.3, np.zeros(3), ALL)
    assert sol.status == STATUS_SOLVED
    assert np.all(np.abs(sol.accel - a_prev) <= step * (1.0 + 1e-3))
    assert np.any(np.abs(sol.accel - a_prev) >= step * (1.0 - 1e-3))  # the bound binds


# ---------------------------------------------------------------- receding horizon


@dataclass(frozen=True)
class _Run:
    times: np.ndarray  # [s] after each period
    states: np.ndarray  # (steps, 3, 3)
    solutions: list[MpcSolution]
    worst_row: float  # max G·f_i / (J_max cos(π/n)) over every applied command


def _closed_loop(solver: MpcSolver, state: np.ndarray, duration: float) -> _Run:
    """The exact prediction model, re-planned every T_s, a_0 held over the period (ZOH)."""
    p = solver.params
    A, Bd = discretise(p.lag, p.period)
    a_prev = np.zeros(3)
    states, solutions, worst = [], [], 0.0
    for _ in range(round(duration / p.period)):
        sol = solver.solve(state, a_prev, float(state[2, 0]), np.zeros(3), ALL)
        worst = max(worst, float(_polygon_rows(solver, sol.tau, ALL).max()) / LIMIT)
        a_prev = sol.accel
        state = state @ A.T + np.outer(sol.accel, Bd)
        states.append(state)
        solutions.append(sol)
    times = p.period * np.arange(1, len(states) + 1)
    return _Run(times, np.array(states), solutions, worst)


def test_closed_loop_reaches_the_circle_without_overshoot() -> None:
    """From (−20 m, −20 m, −20°) at rest (28.3 m off): every solve is solved, every command
    inside the polygons; the 5 m circle is entered once and never left, the origin reached to
    0.05 m. Measured (defaults): entry at 41.25 s, within 0.05 m at 77.75 s; overshoot past
    the target 0.045 m in x and in y, 0.037° in heading; top speed 0.82 m/s; iterations 225
    for the cold first solve, then median 25 (OSQP's termination check interval), p99 50;
    solve time median 1.3 ms, p99 3 ms (a shared machine; printed with ``-s``)."""
    solver = _solver()
    run = _closed_loop(solver, _state(-20.0, -20.0, -20.0 * DEG), duration=120.0)
    statuses = {s.status for s in run.solutions}
    assert statuses == {STATUS_SOLVED}
    assert run.worst_row <= 1.0 + 1e-12
    distance = np.hypot(run.states[:, 0, 0], run.states[:, 1, 0])
    inside = distance < 5.0
    assert np.count_nonzero(np.diff(inside.astype(int))) == 1  # one crossing: in, never out
    entry = run.times[np.argmax(inside)]
    assert 30.0 < entry < 60.0
    assert distance[-1] < 0.05
    assert abs(run.states[-1, 2, 0]) < 0.05 * DEG
    assert run.states[:, :2, 0].max() < 0.2  # [m]: past the target by a damped ζ = 0.89 only
    assert run.states[:, 2, 0].max() < 0.5 * DEG  # the heading does not overshoot either
    times = np.array([s.solve_time for s in run.solutions])
    iters = np.array([s.iterations for s in run.solutions])
    print(
        f"\nclosed loop: entry {entry:.2f} s, within 0.05 m at "
        f"{run.times[np.argmax(distance < 0.05)]:.2f} s, overshoot x, y, psi "
        f"{run.states[:, 0, 0].max():.3f} m, {run.states[:, 1, 0].max():.3f} m, "
        f"{run.states[:, 2, 0].max() / DEG:.3f} deg; solve time median "
        f"{1e3 * np.median(times):.2f} ms, p99 {1e3 * np.percentile(times, 99):.2f} ms, "
        f"max {1e3 * times.max():.2f} ms; iterations first {iters[0]}, median "
        f"{np.median(iters):.0f}, p99 {np.percentile(iters, 99):.0f}, max {iters.max()}"
    )


# ---------------------------------------------------------------- failures


def _assert_fallback(
    solver: MpcSolver, sol: MpcSolution, state: np.ndarray, psi0: float, h0: np.ndarray
) -> float:
    """The published τ is σ·τ_LQR, σ ∈ (0, 1], inside the polygons; returns σ."""
    tau_lqr = solver.input_matrix(psi0) @ solver.lqr(state) - h0
    assert np.all(np.isfinite(sol.tau))
    sigma = float(sol.tau @ tau_lqr / (tau_lqr @ tau_lqr))
    assert 0.0 < sigma <= 1.0
    np.testing.assert_allclose(sol.tau, sigma * tau_lqr, rtol=1e-12, atol=1e-9)
    rows = _polygon_rows(solver, sol.tau, ALL)
    assert rows.max() <= LIMIT * (1.0 + 1e-12)
    if sigma < 1.0:
        assert rows.max() == pytest.approx(LIMIT, rel=1e-12)  # the largest σ
    cost_to_go = sum(s @ P @ s for s, P in zip(state, solver.P_terminal, strict=True))
    assert sol.cost == pytest.approx(cost_to_go, rel=1e-12)
    return sigma


def test_maximum_iterations_fall_back_to_the_scaled_lqr() -> None:
    """max_iter = 1: OSQP stops honestly. Measured σ = 0.38 for this state."""
    solver = _solver(max_iter=1)
    state, psi0, h0 = _state(-20.0, -20.0, -20.0 * DEG), 0.3, np.array([5e3, 0.0, 0.0])
    sol = solver.solve(state, np.zeros(3), psi0, h0, ALL)
    assert sol.status == STATUS_MAX_ITER
    assert sol.iterations == 1
    assert _assert_fallback(solver, sol, state, psi0, h0) < 1.0
    np.testing.assert_allclose(sol.tau, solver.input_matrix(psi0) @ sol.accel - h0, atol=1e-6)


def test_infeasible_rate_bounds_fall_back() -> None:
    """a_{−1} = 0.5 m/s² (far beyond what the jets give) with steps of 1e-3 m/s²: no a_0 meets
    both the rate bound and the polygons."""
    solver = _solver(accel_step_max=1e-3, yaw_accel_step_max=1e-5)
    state = _state(-20.0, -20.0, -20.0 * DEG)
    sol = solver.solve(state, np.array([0.5, 0.0, 0.0]), 0.3, np.zeros(3), ALL)
    assert sol.status == STATUS_INFEASIBLE
    _assert_fallback(solver, sol, state, 0.3, np.zeros(3))


def test_a_non_finite_result_falls_back(monkeypatch: pytest.MonkeyPatch) -> None:
    """A "solved" answer with a NaN in it is not used (OSQP replaced by a stub that says so)."""
    solver = _solver()
    n = 3 * solver.params.horizon
    info = SimpleNamespace(status_val=1, iter=7, obj_val=math.nan)
    answer = SimpleNamespace(x=np.full(n, math.nan), y=np.zeros(1), info=info)
    monkeypatch.setattr(solver._workspace, "solve", lambda raise_error: answer)
    state = _state(-20.0, -20.0, -20.0 * DEG)
    sol = solver.solve(state, np.zeros(3), 0.0, np.zeros(3), ALL)
    assert sol.status == STATUS_NON_FINITE
    assert sol.iterations == 7
    _assert_fallback(solver, sol, state, 0.0, np.zeros(3))


def test_non_finite_inputs_are_refused_by_name() -> None:
    solver = _solver()
    state = _state(1.0, math.nan, 0.0)
    with pytest.raises(InputError, match=r"state\.y\.e") as err:
        solver.solve(state, np.array([0.0, math.inf, 0.0]), 0.0, np.zeros(3), ALL)
    assert [p.name for p in err.value.problems] == ["state.y.e", "accel_prev.y"]
    with pytest.raises(InputError, match="psi0"):
        solver.solve(_state(1.0, 0.0, 0.0), np.zeros(3), math.nan, np.zeros(3), ALL)


# ---------------------------------------------------------------- warm start


def test_warm_start_saves_iterations() -> None:
    """Two identical solves: the second starts from the first plan shifted by one step.
    Measured: 250 iterations cold, 175 warm (multiples of OSQP's check interval 25); over the
    closed loop's 480 solves the shifted primal-dual warm start needs 12 325 iterations in all,
    the unshifted plan 13 400, the shifted plan with zero duals 16 725."""
    solver = _solver()
    state, h0 = _state(-20.0, -20.0, -20.0 * DEG), np.array([1e3, 2e3, 1e4])
    first = solver.solve(state, np.zeros(3), 0.7, h0, ALL)
    second = solver.solve(state, np.zeros(3), 0.7, h0, ALL)
    print(f"\nwarm start: {first.iterations} iterations cold, {second.iterations} warm")
    assert first.status == second.status == STATUS_SOLVED
    assert second.iterations < first.iterations
    np.testing.assert_allclose(
        solver.jet_forces(second.tau, ALL),
        solver.jet_forces(first.tau, ALL),
        rtol=0.0,
        atol=0.002 * J_MAX,
    )


def test_a_run_is_deterministic() -> None:
    """The same calls on two workspaces give bit-identical commands (OSQP's rho adapts on an
    iteration count, never on a timing): the co-simulation's determinism check relies on it."""
    runs = [_closed_loop(_solver(), _state(-20.0, -20.0, -20.0 * DEG), 5.0) for _ in range(2)]
    for a, b in zip(*(r.solutions for r in runs), strict=True):
        assert np.array_equal(a.tau, b.tau)
        assert (a.iterations, a.status, a.cost) == (b.iterations, b.status, b.cost)


# ---------------------------------------------------------------- the solver's packages


@pytest.mark.parametrize(("module", "package"), [("osqp", "osqp"), ("scipy.sparse", "scipy")])
def test_a_missing_solver_is_one_clear_error(
    monkeypatch: pytest.MonkeyPatch, module: str, package: str
) -> None:
    monkeypatch.setitem(sys.modules, module, None)  # import now raises ImportError
    with pytest.raises(SolverUnavailableError, match=f"'{package}'") as err:
        require_solver()
    assert isinstance(err.value, ImportError)
    assert "pip install osqp" in str(err.value)
    assert err.value.name == package
    with pytest.raises(SolverUnavailableError):
        MpcSolver.build(MpcParams(), MASS, B)


def test_the_module_imports_without_the_solver() -> None:
    """Only :class:`MpcSolver` needs osqp and scipy: the parameters and the design do not."""
    code = (
        "import sys; sys.modules['osqp'] = sys.modules['scipy'] = None\n"
        "from fmus.numerics import mpc\n"
        "print(mpc.closed_loop_modes(mpc.MpcParams())['x'][0])\n"
        "try:\n    mpc.require_solver()\nexcept mpc.SolverUnavailableError as e:\n    print(e)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT
    )
    omega, message = out.stdout.splitlines()
    assert float(omega) == pytest.approx(0.0762, abs=1e-4)
    assert "'scipy'" in message


# ---------------------------------------------------------------- parameters


@dataclass(frozen=True)
class _Root(ParamSet):
    """A root set nesting the MPC's as the controller does."""

    _root: ClassVar[bool] = True
    mpc: MpcParams = group(MpcParams, "the MPC")


@pytest.mark.parametrize(
    ("name", "value", "allowed"),
    [
        ("horizon", 0, ">= 1"),
        ("horizon", 2.5, "integer"),
        ("period", 0.0, "> 0"),
        ("period", -0.25, "> 0"),
        ("period", math.nan, "finite"),
        ("lag", 0.0, "> 0"),
        ("polygon_sides", 2, ">= 3"),
        ("q_position", 0.0, "> 0"),
        ("q_velocity", -1.0, ">= 0"),
        ("r_accel", 0.0, "> 0"),
        ("r_yaw_delta", -1.0, ">= 0"),
        ("thrust_max", 0.0, "> 0"),
        ("accel_step_max", -1e-3, ">= 0"),
        ("max_iter", 0, ">= 1"),
        ("eps_abs", 0.0, "> 0"),
    ],
)
def test_bad_parameters_are_refused_by_name(name: str, value: object, allowed: str) -> None:
    with pytest.raises(ParameterError) as err:
        from_flat(_Root, {f"mpc.{name}": value})
    [problem] = err.value.problems
    assert problem.name == f"mpc.{name}"
    assert allowed in problem.allowed


def test_all_bad_parameters_are_listed_at_once() -> None:
    with pytest.raises(ParameterError) as err:
        _Root().replace(**{"mpc.horizon": 0, "mpc.period": -1.0, "mpc.polygon_sides": 2})
    assert {p.name for p in err.value.problems} == {
        "mpc.horizon",
        "mpc.period",
        "mpc.polygon_sides",
    }


def test_defaults_are_valid_and_units_are_the_suites() -> None:
    root = _Root()
    assert root.mpc == MpcParams()
    for spec in specs(_Root):
        assert spec.unit is None or spec.unit in UNITS, spec.name
        assert spec.doc
