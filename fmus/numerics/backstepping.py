"""The backstepping controller of the paper, section III (``docs/controllers.md``).

Case A models the force response as first order (7a), case B as second order (7b). The law
is written in the paper's notation: η = (x, y, ψ), ν = (u, v, r), τ = (F_x, F_y, N_z) in {B}.

The derivatives the law needs (τ̇_des in case A, ṗ_des in case B) are taken along the model,
never by differencing the noisy measurements: τ_des changes by ≈ 0.77 MN per metre of position
error, so a numerical derivative would differentiate the GNSS noise. Only two smooth signals are
differentiated numerically, by first-order filters that start at their input (no start-up
kick): the measured τ_c (p = τ̇_c, case B) and the analytic τ̇_des (τ̈_des, case B).

:func:`law` evaluates τ_des, its derivative and the Lyapunov function for one state;
:func:`control_step` runs one sample of the controller (observer, filters, law) over an
explicit, immutable :class:`ControllerState`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, NamedTuple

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
from .kinematics import wrap_angle
from .observer import ObserverState
from .parameters import ParamSet, group, inline, param
from .records import evolve

__all__ = [
    "INITIAL_DEPENDENCIES",
    "ControllerInputs",
    "ControllerModel",
    "ControllerOutputs",
    "ControllerParams",
    "ControllerState",
    "GainsA",
    "GainsB",
    "LawTerms",
    "control_step",
    "controller_init",
    "guarded",
    "law",
]


def _gain(default: float, doc: str) -> Any:
    return param(default, gt=0.0, doc=doc)


@dataclass(frozen=True)
class GainsA(ParamSet):
    """Case A gains; defaults are the paper's (section V), τ1 the slower jet lag."""

    k: float = _gain(0.07, "position gain k of (11)")
    k1: float = _gain(0.07, "position gain k1 of (11)")
    c_u: float = _gain(0.07, "surge velocity-error gain c_u")
    c_v: float = _gain(0.07, "sway velocity-error gain c_v")
    c_psi: float = _gain(1.2, "heading gain c_psi of (31)")
    c_r: float = _gain(0.7, "yaw-rate error gain c_r")
    c_Fx: float = _gain(0.07, "force-error gain c_Fx")
    c_Fy: float = _gain(0.07, "force-error gain c_Fy")
    c_Nz: float = _gain(0.7, "torque-error gain c_Nz")
    lambda_p: float = _gain(1.0, "Lyapunov weight of V1 (1 = the paper)")
    lambda_psi: float = _gain(1.0, "Lyapunov weight of psi_e^2/2 (1 = the paper)")
    tau1: float = param(1.25, unit="s", gt=0.0, doc="time constant of the force model (7a)")


@dataclass(frozen=True)
class GainsB(ParamSet):
    """Case B gains; defaults are the paper's (section V); τ2 gives a ζ = 0.6 response."""

    k: float = _gain(0.5, "position gain k of (11)")
    k1: float = _gain(0.5, "position gain k1 of (11)")
    c_u: float = _gain(2.0, "surge velocity-error gain c_u")
    c_v: float = _gain(2.0, "sway velocity-error gain c_v")
    c_psi: float = _gain(4.0, "heading gain c_psi of (31)")
    c_r: float = _gain(2.0, "yaw-rate error gain c_r")
    c_Fx: float = _gain(0.5, "force-error gain c_Fx")
    c_Fy: float = _gain(0.5, "force-error gain c_Fy")
    c_Nz: float = _gain(1.0, "torque-error gain c_Nz")
    c_px: float = _gain(1.0, "force-rate error gain c_px")
    c_py: float = _gain(1.0, "force-rate error gain c_py")
    c_pz: float = _gain(1.0, "torque-rate error gain c_pz")
    lambda_p: float = _gain(1.0, "Lyapunov weight of V1 (1 = the paper)")
    lambda_psi: float = _gain(1.0, "Lyapunov weight of psi_e^2/2 (1 = the paper)")
    tau2: float = param(0.7, unit="s", gt=0.0, doc="time constant of the force model (7b)")


@dataclass(frozen=True)
class ControllerParams(ParamSet):
    """Every number of the controller; defaults are the paper's case A, observer off."""

    _root: ClassVar[bool] = True

    variant: int = param(1, ge=1, le=2, doc="1 = case A (7a), 2 = case B (7b)")
    gains_a: GainsA = group(GainsA, "case A gains")
    gains_b: GainsB = group(GainsB, "case B gains")
    derivative_filter_time: float = param(
        0.5, unit="s", gt=0.0, doc="time constant T_d of the filtered derivatives (case B)"
    )
    model: ModelOptions = inline(ModelOptions, "the estimated model and the observer")

    @property
    def gains(self) -> GainsA | GainsB:
        """The gains of the selected case."""
        return self.gains_a if self.variant == 1 else self.gains_b


_COMMAND_KNOWNS = (
    *MEASUREMENTS, "tau_c.*", "variant", "gains_a.*", "gains_b.*", *MODEL_KNOWNS
)  # fmt: skip
_LYAPUNOV_GAINS = (
    *(
        f"gains_{case}.{gain}"
        for case in "ab"
        for gain in ("k", "k1", "c_u", "c_v", "c_psi", "c_r", "lambda_p", "lambda_psi")
    ),
    "gains_b.c_Fx", "gains_b.c_Fy", "gains_b.c_Nz",  # case B's V_f weighs the load error
)  # fmt: skip
INITIAL_DEPENDENCIES = {
    "tau_cmd": _COMMAND_KNOWNS,
    "lyapunov": (*MEASUREMENTS, "tau_c.*", "variant", *_LYAPUNOV_GAINS, *MODEL_KNOWNS),
    **INITIAL_ESTIMATE,
}
"""What the first sample (:func:`control_step` with dt = 0) computes each output from: the
measurements, the actual load, the chosen case's gains and the estimated model; the derivative
filter starts at its input."""


@dataclass(frozen=True)
class ControllerModel(EstimatedModel):
    """Constants derived once from :class:`ControllerParams`: the estimated model, the gains."""

    params: ControllerParams

    @classmethod
    def from_params(cls, params: ControllerParams) -> ControllerModel:
        """Apply the mass error; ``params`` was validated on construction."""
        estimated = EstimatedModel.from_options(params.model)
        return cls(**estimated.__dict__, params=params)


@dataclass(frozen=True)
class LawTerms:
    """One evaluation of the law; vectors are (x, y, ψ) or (F_x, F_y, N_z)."""

    error: NDArray[np.float64]  # (x_e, y_e, ψ_e) [m, m, rad], ψ_e wrapped
    rho: NDArray[np.float64]  # R(ψ)ᵀ (x_e, y_e)
    z: NDArray[np.float64]  # (z_u, z_v, z_r) [m/s, m/s, rad/s]
    tau_des: NDArray[np.float64]  # (21), (33)
    tau_des_dot: NDArray[np.float64]  # along the model
    zeta: NDArray[np.float64]  # (z_u/m̂11, z_v/m̂11, z_r/m̂33)
    zeta_dot: NDArray[np.float64]
    nu_dot: NDArray[np.float64]  # model acceleration M̂⁻¹(h + τ_c + b_B)
    lyapunov_pose: float  # λ_p ½‖ρ‖² + ½(z_u² + z_v²) + λ_ψ ½ψ_e² + ½z_r²


def law(
    model: ControllerModel,
    eta: NDArray[np.float64],
    nu: NDArray[np.float64],
    tau_c: NDArray[np.float64],
    eta_r: NDArray[np.float64],
    nu_r: NDArray[np.float64],
    bias_b: NDArray[np.float64] | None = None,
) -> LawTerms:
    """τ_des (21, 33) and its derivative along the model, for a constant reference velocity.

    Parameters
    ----------
    eta, nu : pose in {I} and body velocity, shape (3,)
    tau_c : the actual control load on G in {B}, shape (3,)
    eta_r, nu_r : the reference pose and body velocity (ν̇_R = 0), shape (3,)
    bias_b : an environmental load in {B} the law cancels (bias feed-forward), or None

    Notes
    -----
    With S = k + k1, e = (x_e, y_e), ρ = R(ψ)ᵀe, d = R(ψ)ᵀδ = ν_R − R(−ψ_e)ν_R (9c):
    z = ν_e + Sρ and τ_des,xy = −h_xy + m̂11(−(S + C)ν_e − S d − (λ_p + C S)ρ); z_r = r_e + c_ψψ_e
    and N_des = −h_z − m̂33((c_ψ + c_r) r_e + (λ_ψ + c_r c_ψ)ψ_e). Along the model
    ν̇ = M̂⁻¹(h + τ_c + b), ρ̇ = ν_e + d + r(ρ₂, −ρ₁), ḋ = r_e R(−ψ_e) J ν_R.
    """
    terms = _law(
        model,
        eta.tolist(),
        nu.tolist(),
        tau_c.tolist(),
        eta_r.tolist(),
        nu_r.tolist(),
        None if bias_b is None else bias_b.tolist(),
    )
    return LawTerms(
        error=np.array(terms.error),
        rho=np.array(terms.rho),
        z=np.array(terms.z),
        tau_des=np.array(terms.tau_des),
        tau_des_dot=np.array(terms.tau_des_dot),
        zeta=np.array(terms.zeta),
        zeta_dot=np.array(terms.zeta_dot),
        nu_dot=np.array(terms.nu_dot),
        lyapunov_pose=terms.lyapunov_pose,
    )


class _Terms(NamedTuple):
    """:class:`LawTerms` on Python floats (lists), as :func:`_law` computes them."""

    error: list[float]
    rho: list[float]
    z: list[float]
    tau_des: list[float]
    tau_des_dot: list[float]
    zeta: list[float]
    zeta_dot: list[float]
    nu_dot: list[float]
    lyapunov_pose: float


def _law(
    model: ControllerModel,
    eta: list[float],
    nu: list[float],
    tau_c: list[float],
    eta_r: list[float],
    nu_r: list[float],
    bias_b: list[float] | None,
) -> _Terms:
    """:func:`law` on Python floats (it runs at every sample)."""
    g = model.params.gains
    s_gain = g.k + g.k1
    c_u, c_v = g.c_u, g.c_v
    m11, m22, m33 = model.m11, model.m22, model.m33
    x, y, psi = eta
    u, v, r = nu
    x_r, y_r, psi_r = eta_r
    u_r, v_r, r_r = nu_r
    # On Python floats: the law runs at every sample. Vector notation of the docstring:
    psi_e = wrap_angle(psi - psi_r)
    e_x, e_y = x - x_r, y - y_r
    c, s = math.cos(psi), math.sin(psi)
    rho0, rho1 = c * e_x + s * e_y, -s * e_x + c * e_y  # R(ψ)ᵀ e
    ue, ve, re = u - u_r, v - v_r, r - r_r  # ν_e
    cb, sb = math.cos(-psi_e), math.sin(-psi_e)  # R(−ψ_e)
    d0, d1 = u_r - (cb * u_r - sb * v_r), v_r - (sb * u_r + cb * v_r)
    z_u, z_v = ue + s_gain * rho0, ve + s_gain * rho1
    z_r = re + g.c_psi * psi_e

    (h0, h1, h2), jac = model.vessel.load_rows(u, v, r)  # ĥ(ν) and ∂ĥ/∂ν
    t0, t1, t2 = tau_c
    b0, b1, b2 = (0.0, 0.0, 0.0) if bias_b is None else bias_b
    if bias_b is None:
        load = (h0 + t0, h1 + t1, h2 + t2)
    else:
        load = (h0 + t0 + b0, h1 + t1 + b1, h2 + t2 + b2)
    nd0, nd1, nd2 = load[0] / m11, load[1] / m22, load[2] / m33  # ν̇ along the model
    k_r, k_psi = g.c_psi + g.c_r, g.lambda_psi + g.c_r * g.c_psi
    lp_u, lp_v = g.lambda_p + c_u * s_gain, g.lambda_p + c_v * s_gain
    tau_des = [
        -h0 + m11 * (-(s_gain + c_u) * ue - s_gain * d0 - lp_u * rho0),
        -h1 + m22 * (-(s_gain + c_v) * ve - s_gain * d1 - lp_v * rho1),
        -h2 - m33 * (k_r * re + k_psi * psi_e),
    ]
    rd0, rd1 = ue + d0 + r * rho1, ve + d1 + r * -rho0  # ρ̇
    dd0, dd1 = re * (cb * -v_r - sb * u_r), re * (sb * -v_r + cb * u_r)  # ḋ
    hd0, hd1, hd2 = (row[0] * nd0 + row[1] * nd1 + row[2] * nd2 for row in jac)  # ḣ
    tau_des_dot = [
        -hd0 + m11 * (-(s_gain + c_u) * nd0 - s_gain * dd0 - lp_u * rd0),
        -hd1 + m22 * (-(s_gain + c_v) * nd1 - s_gain * dd1 - lp_v * rd1),
        -hd2 - m33 * (k_r * nd2 + k_psi * re),
    ]
    if bias_b is not None:
        tau_des = [tau_des[0] - b0, tau_des[1] - b1, tau_des[2] - b2]
        # b is constant in {I}: in {B} it turns with the platform, d/dt R3(ψ)ᵀ b = r·J'·b_B.
        tau_des_dot[0] -= r * b1
        tau_des_dot[1] -= r * -b0
    lyap = 0.5 * (
        (g.lambda_p * rho0 * rho0 + g.lambda_p * rho1 * rho1)
        + (z_u * z_u + z_v * z_v)
        + g.lambda_psi * psi_e**2
        + z_r * z_r  # not **: a Python float's ** raises OverflowError, * gives inf
    )
    return _Terms(
        error=[e_x, e_y, psi_e],
        rho=[rho0, rho1],
        z=[z_u, z_v, z_r],
        tau_des=tau_des,
        tau_des_dot=tau_des_dot,
        zeta=[z_u / m11, z_v / m22, z_r / m33],
        zeta_dot=[
            (nd0 + s_gain * rd0) / m11,
            (nd1 + s_gain * rd1) / m22,
            (nd2 + g.c_psi * re) / m33,
        ],
        nu_dot=[nd0, nd1, nd2],
        lyapunov_pose=lyap,
    )


# ---------------------------------------------------------------- one controller sample


@dataclass(frozen=True)
class Filter:
    """Filtered derivative s/(T s + 1), backward Euler: y_k = (T y_{k−1} + Δu)/(T + Δt).

    Per axis, on Python floats.
    """

    u: tuple[float, ...]
    y: tuple[float, ...]

    @classmethod
    def start(cls, u: list[float]) -> Filter:
        """A filter resting at input ``u`` (derivative 0: no start-up kick)."""
        return cls(u=tuple(u), y=(0.0,) * len(u))

    def update(self, u: list[float], time_constant: float, dt: float) -> Filter:
        """The filter after input ``u`` a time ``dt`` after the previous one."""
        y = tuple(
            (time_constant * y + (a - b)) / (time_constant + dt)
            for y, a, b in zip(self.y, u, self.u, strict=True)
        )
        return Filter(u=tuple(u), y=y)


@dataclass(frozen=True)
class ControllerState:
    """The controller's memory: derivative filters (case B) and the state estimate."""

    force_rate: Filter | None = None  # p = τ̇_c
    tau_des_rate: Filter | None = None  # τ̈_des
    estimator: Estimator = Estimator()

    @property
    def observer(self) -> ObserverState | None:
        """The observer's state (None with the observer off, or before the first sample)."""
        return self.estimator.observer


def controller_init() -> ControllerState:
    """The state before the first sample: the filters start at the first inputs they see."""
    return ControllerState()


@guarded
def control_step(
    model: ControllerModel, state: ControllerState, inputs: ControllerInputs, dt: float
) -> tuple[ControllerState, ControllerOutputs]:
    """One controller sample ``dt`` after the previous one: τ_cmd for the allocator (7c).

    Raises
    ------
    InputError
        If an input is not finite, or so large that the law overflows; nothing is returned
        and ``state`` is untouched.
    """
    p = model.params
    estimator, est = estimate(model, state.estimator, inputs, dt)
    state = evolve(state, estimator=estimator)
    # On Python floats, per axis (F_x, F_y, N_z), in the order of the vector formulas.
    e = est.tolist()
    bias_b = bias_in_body(p.model, e)
    tau_c = inputs.tau_c.tolist()
    terms = _law(
        model,
        e[:3],
        e[3:6],
        tau_c,
        inputs.reference_pose.tolist(),
        inputs.reference_velocity.tolist(),
        bias_b,
    )
    error, tau_des, tau_des_dot, zeta = terms.error, terms.tau_des, terms.tau_des_dot, terms.zeta
    lyap_pose = terms.lyapunov_pose
    g = p.gains
    c_f = (g.c_Fx, g.c_Fy, g.c_Nz)
    z_f = [a - b for a, b in zip(tau_c, tau_des, strict=True)]
    p_des = _minus_gain(tau_des_dot, zeta, c_f, z_f)  # τ̇_des − ζ − c_F·z_F
    if isinstance(g, GainsA):
        tau_cmd = [a + g.tau1 * b for a, b in zip(tau_c, p_des, strict=True)]
        lyap = lyap_pose + 0.5 * _square(z_f)
        return state, _outputs(tau_cmd, error, lyap, est)
    t_d = p.derivative_filter_time
    if state.force_rate is None or state.tau_des_rate is None:
        force_rate, tau_des_rate = Filter.start(tau_c), Filter.start(tau_des_dot)
    else:
        force_rate = state.force_rate.update(tau_c, t_d, dt)
        tau_des_rate = state.tau_des_rate.update(tau_des_dot, t_d, dt)
    rate = force_rate.y
    z_p = [a - b for a, b in zip(rate, p_des, strict=True)]
    z_f_dot = [a - b for a, b in zip(rate, tau_des_dot, strict=True)]
    p_des_dot = _minus_gain(tau_des_rate.y, terms.zeta_dot, c_f, z_f_dot)
    c_p = (g.c_px, g.c_py, g.c_pz)
    tau_cmd = [
        a + b + g.tau2 * (c - z - k * w)  # τ_c + p + τ2 (ṗ_des − z_F − c_p·z_p)
        for a, b, c, z, k, w in zip(tau_c, rate, p_des_dot, z_f, c_p, z_p, strict=True)
    ]
    lyap = lyap_pose + 0.5 * (_square(z_f) + _square(z_p))
    new_state = evolve(state, force_rate=force_rate, tau_des_rate=tau_des_rate)
    return new_state, _outputs(tau_cmd, error, lyap, est)


def _minus_gain(
    a: Sequence[float], b: Sequence[float], gain: Sequence[float], z: Sequence[float]
) -> list[float]:
    """a − b − gain·z, per axis."""
    return [ai - bi - k * zi for ai, bi, k, zi in zip(a, b, gain, z, strict=True)]


def _square(z: list[float]) -> float:
    """zᵀz of a 3-vector, in order."""
    return z[0] * z[0] + z[1] * z[1] + z[2] * z[2]


def _outputs(
    tau_cmd: list[float], error: list[float], lyapunov: float, estimate: NDArray[np.float64]
) -> ControllerOutputs:
    return ControllerOutputs(np.array(tau_cmd), np.array(error), lyapunov, estimate)
