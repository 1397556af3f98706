"""The model-based PID controller the paper compares its backstepping with (Table II, ref. [12]).

"A model-based controller cancels the nonlinearities and a PID … handles the linear dynamics"
(paper, section IV). This is that controller on the suite's estimated model
(:class:`~.dp_control.EstimatedModel`: the same model options as the backstepping controller,
same mass error, same observer), so a Table II sweep of ``mass_error`` treats both alike. In the
paper's notation, η = (x, y, ψ), ν = (u, v, r), τ = (F_x, F_y, N_z) in {B}:

    τ_cmd = sat(−ĥ(ν) − b̂_B + M̂·a_des),   ĥ = q̂(ν) (+ ĉ(ν)),   M̂ = (1 + e_m)·diag(m11, m22, m33)

with b̂_B the observer's bias in {B} (only with ``observer`` and ``bias_feedforward`` on) and
a_des a PID on the pose error rotated into {B}, per axis i ∈ {surge, sway, yaw}:

    a_des,i = −k_p,i·ε_i − k_d,i·ε̇_i − w_i,   k_p = ω_n²,  k_d = 2ζω_n,  k_i = ω_n²/T_i

where ε = (R(ψ)ᵀ(x_e, y_e), ψ_e), ψ_e wrapped to (−π, π], and ε̇ = (ν_e,xy + d, r_e) is its
exact rate from the velocities, d = ν_R − R(−ψ_e)ν_R (9c): the derivative acts on the
(measured or estimated) velocity, never on a differenced noisy position. The integral state
is kept in {I} (a steady sea load is constant in {I}, not in {B}): ẇ_xy = R(ψ)·K_i,xy·ε_xy,
ẇ_ψ = k_i,ψ·ψ_e, and enters the law rotated, R(ψ)ᵀw_xy.

With M̂ = M and ĥ = h exactly, each axis closes to ε⃛ + k_d ε̈ + k_p ε̇ + k_i ε = 0, stable for
T_i > 1/(2ζω_n) (Routh), a condition the parameters are checked against. A mass error scales
all three gains by (1 + e_m): the loop stays stable while (1 + e_m)·2ζω_n·T_i > 1.

Anti-windup, three parts: the command saturates at the jets' ideal limits (``force_max`` on
the norm of (F_x, F_y), ``torque_max`` on |N_z|), and a saturated channel (planar force, yaw
torque) does not integrate in the direction that would push it further into saturation; a
channel integrates only within its band (``integral_band`` on ‖ε_xy‖, ``integral_band_psi`` on
|ψ_e|: conditional integration, so a long approach winds nothing up); the integral's own load
is clamped to ``integral_force_max`` (norm, {I}) and ``integral_torque_max``.

:func:`control_step` runs one sample over an explicit, immutable :class:`PidState`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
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
from .errors import Problem
from .kinematics import rotation, wrap_angle
from .parameters import ParamSet, group, inline, param
from .platform import JET_ARMS, THRUST_MAX
from .records import evolve

__all__ = [
    "INITIAL_DEPENDENCIES",
    "AxisGains",
    "PidLaw",
    "PidModel",
    "PidParams",
    "PidState",
    "control_step",
    "controller_init",
    "law",
]

# The jets' ideal limits: all three aligned (3·J_max), or all three turning G the same way.
_FORCE_MAX = 3.0 * THRUST_MAX
_TORQUE_MAX = THRUST_MAX * JET_ARMS


@dataclass(frozen=True)
class AxisGains(ParamSet):
    """PID gains of one axis, as a closed-loop design for the exactly linearised model."""

    omega: float = param(
        0.1, unit="rad/s", gt=0.0, doc="natural frequency omega_n of the PD part: k_p = omega_n^2"
    )
    zeta: float = param(1.0, gt=0.0, doc="relative damping zeta: k_d = 2 zeta omega_n")
    integral_time: float = param(
        100.0, unit="s", gt=0.0, doc="integral time T_i: k_i = omega_n^2 / T_i"
    )

    def k(self) -> tuple[float, float, float]:
        """(k_p [1/s²], k_d [1/s], k_i [1/s³]) on the acceleration a_des."""
        return self.omega**2, 2.0 * self.zeta * self.omega, self.omega**2 / self.integral_time


@dataclass(frozen=True)
class PidParams(ParamSet):
    """Every number of the model-based PID; the model options are the backstepping
    controller's (same names, defaults, ranges and meaning)."""

    _root: ClassVar[bool] = True

    surge: AxisGains = group(AxisGains, "PID gains of surge (x_b)")
    sway: AxisGains = group(AxisGains, "PID gains of sway (y_b)")
    yaw: AxisGains = group(AxisGains, "PID gains of yaw (heading)")
    force_max: float = param(
        _FORCE_MAX,
        unit="N",
        gt=0.0,
        doc="saturation of tau_cmd: norm of (Fx, Fy) (3 J_max, all jets aligned)",
    )
    torque_max: float = param(
        _TORQUE_MAX,
        unit="N.m",
        gt=0.0,
        doc="saturation of tau_cmd: |Nz| (J_max times the sum of the jet arms)",
    )
    integral_force_max: float = param(
        _FORCE_MAX / 3.0,
        unit="N",
        ge=0.0,
        doc="anti-windup clamp: norm of the force the integral may command, one jet's J_max "
        "(0 = no integral action)",
    )
    integral_torque_max: float = param(
        _TORQUE_MAX / 3.0,
        unit="N.m",
        ge=0.0,
        doc="anti-windup clamp: |torque| the integral may command, a third of torque_max "
        "(0 = no integral action)",
    )
    integral_band: float = param(
        5.0,
        unit="m",
        gt=0.0,
        doc="conditional integration: surge and sway integrate only while the position error "
        "is within this distance (the task's circle)",
    )
    integral_band_psi: float = param(
        math.radians(10.0),
        unit="rad",
        gt=0.0,
        display_unit="deg",
        doc="conditional integration: yaw integrates only while |psi_e| is within this angle "
        "(the task's heading tolerance)",
    )
    model: ModelOptions = inline(ModelOptions, "the estimated model and the observer")

    def _cross_checks(self) -> list[Problem]:
        """Each axis must be stable on the exact model: T_i > 1/(2ζω_n) (Routh)."""
        problems = []
        for axis in ("surge", "sway", "yaw"):
            g: AxisGains = getattr(self, axis)
            bound = 1.0 / (2.0 * g.zeta * g.omega)
            if g.integral_time <= bound:
                problems.append(
                    Problem(
                        f"{axis}.integral_time",
                        g.integral_time,
                        f"must be > 1/(2 zeta omega) = {bound:g} s ({axis}.zeta = {g.zeta:g}, "
                        f"{axis}.omega = {g.omega:g}): else the PID is unstable on its own model",
                    )
                )
        return problems


_STIFFNESS = ("surge.omega", "sway.omega", "yaw.omega")
INITIAL_DEPENDENCIES = {
    "tau_cmd": (
        *MEASUREMENTS, *_STIFFNESS, "surge.zeta", "sway.zeta", "yaw.zeta", "force_max",
        "torque_max", *MODEL_KNOWNS,
    ),
    "lyapunov": (*MEASUREMENTS, *_STIFFNESS, "mass_error", "m11", "m22", "m33", "velocity_frame"),
    **INITIAL_ESTIMATE,
}  # fmt: skip
"""What the first sample computes each output from: the PD part and its saturation (the
integral starts at zero, so neither its time constant nor its limits count yet)."""


@dataclass(frozen=True)
class PidModel:
    """Constants derived once from :class:`PidParams`: the estimated model and the gains."""

    params: PidParams
    estimated: EstimatedModel  # M̂, ĥ(ν), the observer: exactly the backstepping's
    k_p: NDArray[np.float64]  # (surge, sway, yaw) [1/s²]
    k_d: NDArray[np.float64]  # [1/s]
    k_i: NDArray[np.float64]  # [1/s³]
    mass: NDArray[np.float64]  # diagonal of M̂ [kg, kg, kg·m²]

    @property
    def options(self) -> ModelOptions:
        """The estimated model's options (frames, observer): the estimated model's."""
        return self.estimated.options

    @classmethod
    def from_params(cls, params: PidParams) -> PidModel:
        """Apply the mass error as the backstepping controller does; ``params`` is valid."""
        estimated = EstimatedModel.from_options(params.model)
        gains = np.array([params.surge.k(), params.sway.k(), params.yaw.k()])  # axis × (p, d, i)
        k_p, k_d, k_i = (gains[:, j].copy() for j in range(3))
        mass = estimated.mass
        return cls(params, estimated, k_p, k_d, k_i, mass)


@dataclass(frozen=True)
class PidState:
    """The controller's memory: the integral and the estimator (observer, last position fix)."""

    integral: NDArray[np.float64]  # w = (w_x, w_y) in {I} [m/s²], w_ψ [rad/s²]
    estimator: Estimator  # the state estimate (observer, last position fix)


def controller_init() -> PidState:
    """The state before the first sample: zero integral; the observer starts at its inputs."""
    return PidState(integral=np.zeros(3), estimator=Estimator())


@dataclass(frozen=True)
class PidLaw:
    """One evaluation of the law; vectors are (surge, sway, yaw) or (F_x, F_y, N_z)."""

    error: NDArray[np.float64]  # (x_e, y_e, ψ_e) in {I} [m, m, rad], ψ_e wrapped
    epsilon: NDArray[np.float64]  # (R(ψ)ᵀ(x_e, y_e), ψ_e): the error the PID acts on
    epsilon_dot: NDArray[np.float64]  # its rate from the velocities [m/s, m/s, rad/s]
    a_des: NDArray[np.float64]  # desired acceleration in {B} [m/s², m/s², rad/s²]
    tau: NDArray[np.float64]  # −ĥ(ν) − b̂_B + M̂·a_des, before saturation
    energy: float  # ½ Σ m̂_i (k_p,i ε_i² + ε̇_i²) [J]: the PD part's error energy


def law(
    model: PidModel,
    integral: NDArray[np.float64],
    eta: NDArray[np.float64],
    nu: NDArray[np.float64],
    eta_r: NDArray[np.float64],
    nu_r: NDArray[np.float64],
    bias_b: NDArray[np.float64] | None = None,
) -> PidLaw:
    """The unsaturated law for one state and integral ``w``.

    Parameters
    ----------
    integral : w, shape (3,): (w_x, w_y) in {I} [m/s²], w_ψ [rad/s²]
    eta, nu : pose in {I} and body velocity, shape (3,)
    eta_r, nu_r : reference pose and body velocity (ν̇_R = 0), shape (3,)
    bias_b : an environmental load in {B} the law cancels (bias feed-forward), or None
    """
    psi = eta[2]
    psi_e = wrap_angle(psi - eta_r[2])
    e = eta[:2] - eta_r[:2]
    rot = rotation(psi)
    nu_e = nu - nu_r
    d = nu_r[:2] - rotation(-psi_e) @ nu_r[:2]
    epsilon = np.array([*(rot.T @ e), psi_e])
    epsilon_dot = np.array([*(nu_e[:2] + d), nu_e[2]])
    w_b = np.array([*(rot.T @ integral[:2]), integral[2]])
    a_des = -model.k_p * epsilon - model.k_d * epsilon_dot - w_b
    tau = -model.estimated.hydro(nu) + model.mass * a_des
    if bias_b is not None:
        tau -= bias_b
    energy = 0.5 * float(model.mass @ (model.k_p * epsilon**2 + epsilon_dot**2))
    return PidLaw(np.array([e[0], e[1], psi_e]), epsilon, epsilon_dot, a_des, tau, energy)


def _saturate(
    params: PidParams, tau: NDArray[np.float64]
) -> tuple[NDArray[np.float64], bool, bool]:
    """τ within the limits (the planar force scaled along itself), and which channel was cut."""
    out = tau.copy()
    norm = math.hypot(tau[0], tau[1])
    planar = norm > params.force_max
    if planar:
        out[:2] *= params.force_max / norm
    yaw = abs(tau[2]) > params.torque_max
    if yaw:
        out[2] = math.copysign(params.torque_max, tau[2])
    return out, planar, yaw


def _clamp(model: PidModel, w: NDArray[np.float64]) -> NDArray[np.float64]:
    """The integral with its load inside the anti-windup clamp."""
    p = model.params
    out = w.copy()
    limit_xy = p.integral_force_max / model.mass[0]
    norm = math.hypot(w[0], w[1])
    if norm > limit_xy:
        out[:2] *= limit_xy / norm
    limit_psi = p.integral_torque_max / model.mass[2]
    out[2] = min(max(w[2], -limit_psi), limit_psi)
    return out


@guarded
def control_step(
    model: PidModel, state: PidState, inputs: ControllerInputs, dt: float
) -> tuple[PidState, ControllerOutputs]:
    """One controller sample ``dt`` after the previous one: τ_cmd for the allocator.

    The integral first takes this sample's error (backward Euler) if the error is within the
    integration band, and is clamped; a saturated channel whose increment would push its
    command further out keeps its previous integral.
    ``inputs.tau_c`` is used only by the observer.

    Raises
    ------
    InputError
        If an input is not finite, or so large that the law overflows; nothing is returned
        and ``state`` is untouched.
    """
    p = model.params
    estimator, est = estimate(model.estimated, state.estimator, inputs, dt)
    bias = bias_in_body(p.model, est.tolist())
    bias_b = None if bias is None else np.array(bias)
    eta, nu = est[:3], est[3:6]
    ref_pose, ref_vel = inputs.reference_pose, inputs.reference_velocity

    # ε before the integral update (the law's ε does not depend on w).
    psi_e = wrap_angle(eta[2] - ref_pose[2])
    eps_xy = rotation(eta[2]).T @ (eta[:2] - ref_pose[:2])
    increment = dt * model.k_i * np.array([*eps_xy, psi_e])
    if math.hypot(eps_xy[0], eps_xy[1]) > p.integral_band:
        increment[:2] = 0.0
    if abs(psi_e) > p.integral_band_psi:
        increment[2] = 0.0
    w_old = state.integral
    w_new = _clamp(model, w_old + np.array([*(rotation(eta[2]) @ increment[:2]), increment[2]]))
    terms = law(model, w_new, eta, nu, ref_pose, ref_vel, bias_b)
    _, planar, yaw = _saturate(p, terms.tau)
    # Conditional integration: the load change the new integral makes, in {B}, is −M̂·Δw_B.
    delta = w_new - w_old
    d_load = -model.mass * np.array([*(rotation(eta[2]).T @ delta[:2]), delta[2]])
    keep_xy = planar and float(d_load[:2] @ terms.tau[:2]) > 0.0
    keep_psi = yaw and float(d_load[2] * terms.tau[2]) > 0.0
    if keep_xy or keep_psi:
        w_new = np.array(
            [*(w_old[:2] if keep_xy else w_new[:2]), w_old[2] if keep_psi else w_new[2]]
        )
        terms = law(model, w_new, eta, nu, ref_pose, ref_vel, bias_b)
    tau_cmd, _, _ = _saturate(p, terms.tau)
    new_state = evolve(state, integral=w_new, estimator=estimator)
    return new_state, ControllerOutputs(tau_cmd, terms.error, terms.energy, est)
