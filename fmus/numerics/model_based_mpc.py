"""The model-based linear MPC controller, the paper's reference [13] (Table II's last row).

"A model-based controller cancels the nonlinearities and a … linear MPC handles the linear
dynamics" (paper, section IV). On the suite's estimated model (:class:`~.dp_control.
EstimatedModel`: the same model options, mass error and observer as the other controllers):

1. **Feedback linearisation.** For a planned acceleration a = (a_x, a_y) of G in {I} and a_ψ,
   the body-frame command is

       τ = M̂·(R(ψ)ᵀa_xy − r·J·ν_xy, a_ψ) − q̂(ν) − ĉ(ν) − R(ψ)ᵀb̂ = M̂·(R(ψ)ᵀa_xy, a_ψ) − h,

   J = [[0, −1], [1, 0]], b̂ the observer's bias with its feed-forward on. Then, on the model,
   the inertial acceleration of G is exactly a: d/dt(R(ψ)ν) = R(ψ)(ν̇ + r·J·ν). The transport
   term r·J·ν is what turns a body acceleration into an inertial one; with the Coriolis load
   modelled (``coriolis`` on) it cancels ĉ exactly for m̂11 = m̂22 (then ĉ = −M̂·r·J·ν), so
   h = q̂(ν) − Dν + R(ψ)ᵀb̂; with m̂22 ≠ m̂11 the difference (the Munk moment among it) stays
   in h. The spec's τ = M̂·a_B − q̂ − ĉ with a_B = R(ψ₀)ᵀa leaves that term out,
   an error of r·|ν| (≈ 0.01 m/s² at 1 m/s and 0.6°/s, an eighth of what the jets give): this
   module keeps it.
2. **Linear MPC** (:mod:`.mpc`) on the double integrator with the jets' lag per axis, state
   (e, ė, α): the error in {I}, its rate and the actual acceleration α = R(ψ)(τ_c + h)/m̂
   (what the measured τ_c gives on the model), ψ and h held over the horizon, the jets'
   capacity as polygon constraints through the allocator's pseudo-inverse over the available
   jets (``jet_ok``: all of them when the inputs are left unconnected).
3. **Receding horizon.** The QP is solved every ``mpc.period`` (the first sample solves), its
   first move is applied and the command is held until the next solve.
4. **A failed solve** never publishes NaN: the solver falls back to the saturated LQR command;
   the first failure of a run of failures gives one warning with the solver's status, and
   every failed solve is counted.

:func:`control_step` runs one sample over an explicit, immutable :class:`MpcState`; the QP
solver's workspace (:class:`~.mpc.MpcSolver`, warm-started) lives in the :class:`MpcModel` built
once per run: the one stateful object of the numerics, by the nature of OSQP.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from ..interfaces import INITIAL_ESTIMATE
from .dp_control import (
    MEASUREMENTS,
    MODEL_KNOWNS,
    ControllerInputs,
    ControllerOutputs,
    EstimatedModel,
    Estimator,
    ModelOptions,
    bias_in_body,
    estimate,
    guarded,
)
from .errors import InputError, Problem
from .geometry import control_matrix
from .kinematics import wrap_angle
from .mpc import MpcParams, MpcSolver
from .parameters import ParamSet, group, inline
from .records import evolve

__all__ = [
    "INITIAL_DEPENDENCIES",
    "STATUS_TEXT",
    "MpcControllerParams",
    "MpcInputs",
    "MpcModel",
    "MpcOutputs",
    "MpcState",
    "control_step",
    "controller_init",
    "mpc_state",
]

STATUS_TEXT = {
    0: "solved",
    1: "maximum iterations reached",
    2: "infeasible",
    3: "non-finite result",
    4: "other solver status",
}
"""``mpc.status``: 0 solved, > 0 the reason the saturated LQR command was used instead."""

_EPS_T = 1e-9  # [s] two instants closer than this are one (times are t0 + k·h)


@dataclass(frozen=True)
class MpcControllerParams(ParamSet):
    """Every number of the model-based MPC; the model options are the other controllers'."""

    _root: ClassVar[bool] = True

    mpc: MpcParams = group(MpcParams, "the linear MPC: horizon, period, weights, constraints")
    model: ModelOptions = inline(ModelOptions, "the estimated model and the observer")


_SOLVE_KNOWNS = (*MEASUREMENTS, "tau_c.*", "jet_ok.*", "mpc.*", *MODEL_KNOWNS)
INITIAL_DEPENDENCIES = {
    "tau_cmd": _SOLVE_KNOWNS,
    "lyapunov": _SOLVE_KNOWNS,
    "mpc": _SOLVE_KNOWNS,
    **INITIAL_ESTIMATE,
}
"""What the first sample computes each output from: the first QP is solved at initialization
(its status, iterations and wall time are outputs of that solve)."""


@dataclass(frozen=True)
class MpcModel(EstimatedModel):
    """The estimated model, and the MPC's QP solver built once for it."""

    params: MpcControllerParams = field(kw_only=True)
    solver: MpcSolver = field(kw_only=True)

    @classmethod
    def from_params(cls, params: MpcControllerParams) -> MpcModel:
        """Apply the mass error and build the QP (raises SolverUnavailableError without osqp)."""
        estimated = EstimatedModel.from_options(params.model)
        o = params.model
        solver = MpcSolver.build(params.mpc, estimated.mass, control_matrix(o.d_AG, o.d_DG, o.d_DC))
        return cls(**estimated.__dict__, params=params, solver=solver)


@dataclass(frozen=True)
class MpcInputs(ControllerInputs):
    """The controller inputs, and which jets the MPC may plan with."""

    jet_ok: tuple[bool, bool, bool] = (True, True, True)


@dataclass(frozen=True)
class MpcState:
    """The controller's memory: the estimate, the held command, the solver's record."""

    estimator: Estimator = Estimator()
    since_solve: float = math.inf  # [s] time since the last solve (inf: solve at once)
    accel: tuple[float, float, float] = (0.0, 0.0, 0.0)  # the applied first move a_0
    tau_cmd: tuple[float, float, float] = (0.0, 0.0, 0.0)  # the held command [N, N, N·m]
    cost: float = 0.0  # the plan's cost at the last solve (the LQR cost-to-go on a fallback)
    status: int = 0
    iterations: int = 0
    failures: int = 0
    solve_time: float = 0.0  # [s] wall time of the last solve


@dataclass(frozen=True)
class MpcOutputs(ControllerOutputs):
    """The controller outputs, the solver's record, and a warning to log once."""

    status: int = 0
    iterations: int = 0
    failures: int = 0
    solve_time: float = 0.0
    warning: str | None = None


def controller_init() -> MpcState:
    """The state before the first sample: the first sample solves."""
    return MpcState()


def mpc_state(
    model: MpcModel,
    est: list[float],
    tau_c: list[float],
    reference: list[float],
    ref_vel: list[float],
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The MPC's state (3, 3) — rows x, y, ψ; columns (e, ė, α) in {I} — and the held load h.

    ``est`` the estimate (x, y, ψ, u, v, r, b_x, b_y, b_n), ``reference`` (x_R, y_R, ψ_R) and
    ``ref_vel`` (u_R, v_R, r_R), the reference's body velocity (its acceleration is taken 0).
    """
    x, y, psi, u, v, r = est[:6]
    c, s = math.cos(psi), math.sin(psi)
    c_r, s_r = math.cos(reference[2]), math.sin(reference[2])
    h = model.hydro(np.array([u, v, r]))
    h[0] += -model.m11 * r * v  # M̂·r·J·ν: body → inertial acceleration
    h[1] += model.m22 * r * u
    bias = bias_in_body(model.options, est)
    if bias is not None:
        h += np.array(bias)
    # The actual acceleration the measured τ_c gives on the model, in {I}.
    a_bx, a_by = (tau_c[0] + h[0]) / model.m11, (tau_c[1] + h[1]) / model.m22
    state = np.array(
        [
            [
                x - reference[0],
                c * u - s * v - (c_r * ref_vel[0] - s_r * ref_vel[1]),
                c * a_bx - s * a_by,
            ],
            [
                y - reference[1],
                s * u + c * v - (s_r * ref_vel[0] + c_r * ref_vel[1]),
                s * a_bx + c * a_by,
            ],
            [wrap_angle(psi - reference[2]), r - ref_vel[2], (tau_c[2] + h[2]) / model.m33],
        ]
    )
    return state, h


@guarded
def control_step(
    model: MpcModel, state: MpcState, inputs: ControllerInputs, dt: float
) -> tuple[MpcState, MpcOutputs]:
    """One controller sample ``dt`` after the previous one: τ_cmd for the allocator.

    Solves the QP when ``mpc.period`` has passed since the last solve (and at the first
    sample), else holds the last command. ``inputs`` may be :class:`MpcInputs` (which jets are
    available) or plain controller inputs (all jets).

    Raises
    ------
    InputError
        If an input is not finite, or so large that the law overflows; nothing is returned
        and ``state`` is untouched.
    """
    estimator, est = estimate(model, state.estimator, inputs, dt)
    e = est.tolist()
    reference = inputs.reference_pose.tolist()
    error = [e[0] - reference[0], e[1] - reference[1], wrap_angle(e[2] - reference[2])]
    since = state.since_solve + dt
    warning = None
    if since >= model.params.mpc.period - _EPS_T:
        s, h = mpc_state(
            model, e, inputs.tau_c.tolist(), reference, inputs.reference_velocity.tolist()
        )
        jet_ok = inputs.jet_ok if isinstance(inputs, MpcInputs) else (True, True, True)
        available = np.array(jet_ok, dtype=bool)
        try:
            solution = model.solver.solve(s, np.array(state.accel), e[2], h, available)
        except InputError:  # the QP's vectors overflow: name the input to blame, as the guard
            name, value = inputs.largest()
            raise InputError(
                [Problem(name, value, "too large: the MPC's command overflows")],
                kind="input out of range",
            ) from None
        failed = solution.status != 0
        if failed and state.status == 0:
            warning = (
                f"MPC solve failed ({STATUS_TEXT.get(solution.status, solution.status)}): "
                "using the saturated LQR command until a solve succeeds"
            )
        state = evolve(
            state,
            since_solve=0.0,
            accel=tuple(solution.accel.tolist()),
            tau_cmd=tuple(solution.tau.tolist()),
            cost=solution.cost,
            status=solution.status,
            iterations=solution.iterations,
            failures=state.failures + failed,
            solve_time=solution.solve_time,
        )
    else:
        state = evolve(state, since_solve=since)
    state = evolve(state, estimator=estimator)
    out = MpcOutputs(
        tau_cmd=np.array(state.tau_cmd),
        error=np.array(error),
        lyapunov=state.cost,
        estimate=est,
        status=state.status,
        iterations=state.iterations,
        failures=state.failures,
        solve_time=state.solve_time,
        warning=warning,
    )
    return state, out
