"""Extended Kalman filter for DP: pose, velocity and a slowly varying environmental load.

Beyond the paper (which feeds raw ±1 m GNSS positions to its law); Fossen (2011), ch. 11.
State X = (η, ν, b), b = (b_x, b_y) [N] in {I} and b_n [N·m]:

    η̇ = R(ψ) ν,   M̂ ν̇ = τ_c + q̂(ν) + ĉ(ν) + R₃(ψ)ᵀ b + w_ν,   ḃ = −b / T_b + w_b

measured: η (x, y only when a new GNSS fix is there) and ν (Doppler, gyro) when enabled.
Discrete: one RK4 step of the mean per sample with τ_c held from the previous sample, the
covariance propagated with Φ = I + AΔt + (AΔt)²/2, a Joseph-form update, heading innovation
and heading estimate wrapped to (−π, π].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .kinematics import wrap_angle
from .parameters import ParamSet, param
from .vessel_model import VesselModel

__all__ = ["ObserverModel", "ObserverParams", "ObserverState", "observer_init", "observer_step"]

_DEG = math.pi / 180.0


@dataclass(frozen=True)
class ObserverParams(ParamSet):
    """Noise settings of the EKF; measurement defaults match the plant's sensor noise."""

    position_std: float = param(
        1.0 / math.sqrt(3.0), unit="m", gt=0.0, doc="GNSS position noise std (uniform ±1 m)"
    )
    heading_std: float = param(
        _DEG / math.sqrt(3.0),
        unit="rad",
        gt=0.0,
        display_unit="deg",
        doc="heading noise std (uniform ±1 deg)",
    )
    velocity_std: float = param(0.05, unit="m/s", gt=0.0, doc="Doppler u, v noise std")
    yaw_rate_std: float = param(
        0.1 * _DEG, unit="rad/s", gt=0.0, display_unit="deg/s", doc="gyro noise std"
    )
    use_velocity: bool = param(True, doc="fuse the measured body velocity")
    accel_noise: float = param(
        0.005, gt=0.0, doc="process noise on surge/sway acceleration [m/s^2/sqrt(Hz)]"
    )
    yaw_accel_noise: float = param(
        5e-5, gt=0.0, doc="process noise on yaw acceleration [rad/s^2/sqrt(Hz)]"
    )
    bias_std: float = param(5000.0, unit="N", gt=0.0, doc="stationary std of the bias force")
    bias_moment_std: float = param(
        50_000.0, unit="N.m", gt=0.0, doc="stationary std of the bias moment"
    )
    bias_time_constant: float = param(
        1000.0, unit="s", gt=0.0, doc="time constant T_b of the bias model"
    )


@dataclass(frozen=True)
class ObserverModel:
    """The EKF's model: the controller's model of the vessel."""

    params: ObserverParams
    vessel: VesselModel

    def derivative(self, x: NDArray[np.float64], tau_c: NDArray[np.float64]) -> NDArray[np.float64]:
        """Ẋ of the model, without noise."""
        psi, nu, b = x[2], x[3:6], x[6:9]
        c, s = math.cos(psi), math.sin(psi)
        load = self.vessel.load(nu) + tau_c
        load[0] += c * b[0] + s * b[1]
        load[1] += -s * b[0] + c * b[1]
        load[2] += b[2]
        dx = np.empty(9)
        dx[0] = c * nu[0] - s * nu[1]
        dx[1] = s * nu[0] + c * nu[1]
        dx[2] = nu[2]
        dx[3:6] = load / self.vessel.mass
        dx[6:9] = -b / self.params.bias_time_constant
        return dx

    def jacobian(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """A = ∂Ẋ/∂X, analytic, shape (9, 9)."""
        psi, nu, b = x[2], x[3:6], x[6:9]
        c, s = math.cos(psi), math.sin(psi)
        inv_m = 1.0 / self.vessel.mass
        a = np.zeros((9, 9))
        a[0, 2] = -s * nu[0] - c * nu[1]
        a[1, 2] = c * nu[0] - s * nu[1]
        a[0:2, 3:5] = [[c, -s], [s, c]]
        a[2, 5] = 1.0
        h_jac = self.vessel.jacobian(nu)
        a[3:6, 3:6] = inv_m[:, None] * h_jac
        a[3, 2] = inv_m[0] * (-s * b[0] + c * b[1])
        a[4, 2] = inv_m[1] * (-c * b[0] - s * b[1])
        a[3:5, 6:8] = inv_m[:2, None] * np.array([[c, s], [-s, c]])
        a[5, 8] = inv_m[2]
        a[6:9, 6:9] = -np.eye(3) / self.params.bias_time_constant
        return a

    def process_noise(self) -> NDArray[np.float64]:
        """Spectral densities of the process noise, diagonal of Q (per second)."""
        p = self.params
        q_b = 2.0 / p.bias_time_constant
        return np.array(
            [
                0.0,
                0.0,
                0.0,
                p.accel_noise**2,
                p.accel_noise**2,
                p.yaw_accel_noise**2,
                q_b * p.bias_std**2,
                q_b * p.bias_std**2,
                q_b * p.bias_moment_std**2,
            ]
        )


@dataclass(frozen=True)
class ObserverState:
    """Estimate ``x`` (9,), covariance ``P`` (9, 9) and the τ_c of the last sample."""

    x: NDArray[np.float64]
    P: NDArray[np.float64]
    tau_c: NDArray[np.float64]


def observer_init(
    model: ObserverModel, pose: NDArray[np.float64], velocity: NDArray[np.float64]
) -> ObserverState:
    """Start at the first measurement, zero bias, covariance from the sensor noise."""
    p = model.params
    x = np.concatenate([pose, velocity, np.zeros(3)])
    x[2] = wrap_angle(x[2])
    var = (
        np.array(
            [
                p.position_std,
                p.position_std,
                p.heading_std,
                p.velocity_std,
                p.velocity_std,
                p.yaw_rate_std,
                p.bias_std,
                p.bias_std,
                p.bias_moment_std,
            ]
        )
        ** 2
    )
    return ObserverState(x=x, P=np.diag(var), tau_c=np.zeros(3))


def observer_step(
    model: ObserverModel,
    state: ObserverState,
    pose: NDArray[np.float64],
    velocity: NDArray[np.float64],
    tau_c: NDArray[np.float64],
    dt: float,
    position_valid: bool = True,
) -> ObserverState:
    """Predict over ``dt`` under the previous τ_c, then fuse this sample's measurements."""
    p = model.params
    x = state.x
    if dt > 0.0:
        k1 = model.derivative(x, state.tau_c)
        k2 = model.derivative(x + 0.5 * dt * k1, state.tau_c)
        k3 = model.derivative(x + 0.5 * dt * k2, state.tau_c)
        k4 = model.derivative(x + dt * k3, state.tau_c)
        x_pred = x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        a_dt = model.jacobian(x) * dt
        phi = np.eye(9) + a_dt + 0.5 * a_dt @ a_dt
        cov = phi @ state.P @ phi.T + np.diag(model.process_noise() * dt)
    else:
        x_pred, cov = x.copy(), state.P
    x_pred[2] = wrap_angle(x_pred[2])

    rows: list[int] = ([0, 1] if position_valid else []) + [2]
    stds = ([p.position_std] * 2 if position_valid else []) + [p.heading_std]
    meas: list[float] = ([pose[0], pose[1]] if position_valid else []) + [pose[2]]
    if p.use_velocity:
        rows += [3, 4, 5]
        stds += [p.velocity_std, p.velocity_std, p.yaw_rate_std]
        meas += list(velocity)
    h = np.zeros((len(rows), 9))
    h[np.arange(len(rows)), rows] = 1.0
    innovation = np.array(meas) - x_pred[rows]
    innovation[rows.index(2)] = wrap_angle(innovation[rows.index(2)])
    r_cov = np.diag(np.array(stds) ** 2)
    s_cov = h @ cov @ h.T + r_cov
    gain = np.linalg.solve(s_cov, h @ cov).T
    x_new = x_pred + gain @ innovation
    x_new[2] = wrap_angle(x_new[2])
    i_kh = np.eye(9) - gain @ h
    cov_new = i_kh @ cov @ i_kh.T + gain @ r_cov @ gain.T
    return ObserverState(x=x_new, P=0.5 * (cov_new + cov_new.T), tau_c=np.array(tau_c, float))
