"""What every DP controller of the suite shares: its inputs and outputs, the input guard, the
estimated model and the state estimate.

The backstepping controller (:mod:`.backstepping`), the model-based PID (:mod:`.pid`) and the
model-based MPC (:mod:`.model_based_mpc`) read the same inputs (:class:`ControllerInputs`: the
measured pose and velocity, the actual control load τ_c, the reference), publish the same
outputs (:class:`ControllerOutputs`), assume the same model of the platform
(:class:`ModelOptions` → :class:`EstimatedModel`: M̂ = (1 + e_m)·diag(m11, m22, m33), the
Morison drag q̂ with zero current, an optional linear damping, the Coriolis load ĉ; see
:mod:`.vessel_model`) and estimate the state the same way
(:func:`estimate`: the measurements, or the EKF of :mod:`.observer`). A controller step is a
function ``step(model, state, inputs, dt) -> (state, outputs)`` wrapped by :func:`guarded`.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Protocol, TypeVar

import numpy as np
from numpy.typing import NDArray

from ..interfaces import CONTROLLER_INPUTS
from .errors import InputError, Problem, all_finite
from .geometry import column_positions
from .kinematics import rotation
from .observer import ObserverModel, ObserverParams, ObserverState, observer_init, observer_step
from .parameters import ParamSet, group, param
from .platform import D_AG, D_DC, D_DG, DRAG, M11, M33
from .records import evolve
from .vessel_model import VesselModel

__all__ = [
    "BODY",
    "EARTH",
    "MEASUREMENTS",
    "MODEL_KNOWNS",
    "ControllerInputs",
    "ControllerOutputs",
    "EstimatedModel",
    "Estimator",
    "ModelOptions",
    "bias_in_body",
    "command_out",
    "estimate",
    "guarded",
    "inputs_in_body",
]


BODY, EARTH = 0, 1
"""The frames a controller's loads and velocities may come and go in (``force_frame``,
``velocity_frame``): the law works in the body frame {B}; an earth-frame signal is rotated by
the heading on the way in and out (another vendor's allocator or observer may work in {I})."""

MODEL_KNOWNS = (
    "mass_error", "m11", "m22", "m33", "d11", "d22", "d33", "drag", "d_AG", "d_DG", "d_DC",
    "coriolis", "force_frame", "velocity_frame",
)  # fmt: skip
"""The estimated model's parameters (:class:`ModelOptions`) a law's first command is computed
through; the observer's do not count at initialization (it starts at the first step's inputs)."""

MEASUREMENTS = ("pose_meas.*", "velocity_meas.*", "reference.*")
"""The inputs every law's first command is computed from (the MPC and backstepping add tau_c)."""


@dataclass(frozen=True)
class ModelOptions(ParamSet):
    """The controller's model of the platform and its state estimate; every controller inlines
    these (same names, defaults, ranges and meaning), so a Table II sweep of ``mass_error``
    treats them alike."""

    mass_error: float = param(
        0.0, gt=-1.0, doc="relative error e_m of the mass estimate: m_hat = (1 + e_m) m"
    )
    m11: float = param(M11, unit="kg", gt=0.0, doc="nominal surge mass m + 3 m_a")
    m22: float = param(
        0.0,
        unit="kg",
        ge=0.0,
        doc="nominal sway mass (mass plus sway added mass); 0 = the same as m11 (Vereniki)",
    )
    m33: float = param(M33, unit="kg.m2", gt=0.0, doc="nominal yaw inertia I_zz + m_a sum r^2")
    d11: float = param(0.0, unit="N.s/m", ge=0.0, doc="linear surge damping (0: none)")
    d22: float = param(0.0, unit="N.s/m", ge=0.0, doc="linear sway damping (0: none)")
    d33: float = param(0.0, unit="N.m.s", ge=0.0, doc="linear yaw damping (0: none)")
    drag: float = param(
        DRAG,
        unit="N.s2/m2",
        ge=0.0,
        doc="nominal Morison drag constant k_d of one column (0: no Morison term)",
    )
    d_AG: float = param(D_AG, unit="m", gt=0.0, doc="distance from G to column A (drag model)")
    d_DG: float = param(D_DG, unit="m", gt=0.0, doc="distance from G to D (drag model)")
    d_DC: float = param(D_DC, unit="m", gt=0.0, doc="distance from D to B, C (drag model)")
    coriolis: bool = param(True, doc="the model (and the law) include the Coriolis load c(nu)")
    observer: int = param(0, ge=0, le=1, doc="0 = measurements straight to the law, 1 = EKF")
    force_frame: int = param(
        BODY,
        ge=0,
        le=1,
        doc="frame of tau_cmd (out) and tau_c (in): 0 = body {B}, 1 = earth {I} (Fx north, "
        "Fy east; rotated by the measured heading)",
    )
    velocity_frame: int = param(
        BODY,
        ge=0,
        le=1,
        doc="frame of velocity_meas and reference.u/v/r: 0 = body velocity (u, v, r), 1 = earth "
        "rates (dx/dt, dy/dt, dpsi/dt; rotated by the measured, resp. the reference, heading)",
    )
    bias_feedforward: bool = param(
        True, doc="with the observer on, cancel its bias estimate in tau_des"
    )
    ekf: ObserverParams = group(ObserverParams, "observer (EKF) noise settings")


@dataclass(frozen=True)
class EstimatedModel:
    """Constants derived once from :class:`ModelOptions`: the estimated model."""

    options: ModelOptions
    m11: float  # m̂11 = (1 + e_m)·m11 [kg]
    m22: float  # m̂22 = (1 + e_m)·m22 (m11 when m22 = 0) [kg]
    m33: float  # m̂33 = (1 + e_m)·m33 [kg·m²]
    positions: NDArray[np.float64]  # column positions in {B} [m], (3, 2)
    vessel: VesselModel  # M̂, the damping, the drag and ĉ
    observer: ObserverModel

    @classmethod
    def from_options(cls, options: ModelOptions) -> EstimatedModel:
        """Apply the mass error; ``options`` was validated on construction."""
        scale = 1.0 + options.mass_error
        positions = column_positions(options.d_AG, options.d_DG, options.d_DC)
        m11, m33 = scale * options.m11, scale * options.m33
        m22 = scale * (options.m22 or options.m11)
        vessel = VesselModel(
            m11,
            m22,
            m33,
            (options.d11, options.d22, options.d33),
            options.drag,
            positions.tolist(),
            options.coriolis,
        )
        return cls(options, m11, m22, m33, positions, vessel, ObserverModel(options.ekf, vessel))

    @property
    def mass(self) -> NDArray[np.float64]:
        """The diagonal of M̂ (3,) [kg, kg, kg·m²]."""
        return self.vessel.mass

    def hydro(self, nu: NDArray[np.float64]) -> NDArray[np.float64]:
        """h(ν) = q̂(ν) − D ν (+ ĉ(ν)): the modelled load, zero current [N, N, N·m]."""
        return self.vessel.load(nu)

    def hydro_jacobian(self, nu: NDArray[np.float64]) -> NDArray[np.float64]:
        """∂h/∂ν, analytic."""
        return self.vessel.jacobian(nu)


@dataclass(frozen=True)
class ControllerInputs:
    """What a controller reads at a sample: measurements, actual τ_c, reference."""

    pose_meas: NDArray[np.float64]
    velocity_meas: NDArray[np.float64]
    tau_c: NDArray[np.float64]
    reference_pose: NDArray[np.float64]
    reference_velocity: NDArray[np.float64]
    gnss_ok: bool = True

    def vectors(self) -> tuple[NDArray[np.float64], ...]:
        """The input vectors, in the order of :meth:`named`."""
        return (
            self.pose_meas,
            self.velocity_meas,
            self.tau_c,
            self.reference_pose,
            self.reference_velocity,
        )

    def named(self) -> list[tuple[str, float]]:
        """Every input as (name, value): ``pose_meas.x``, …, ``reference.r``."""
        return [
            (name, float(value))
            for signals, values in zip(CONTROLLER_INPUTS, self.vectors(), strict=True)
            for name, value in zip(signals.names, values, strict=True)
        ]

    def check(self) -> None:
        """Raise :class:`InputError` naming every non-finite input."""
        if all_finite(self.vectors()):  # the common case, fast
            return
        problems = [
            Problem(name, value, "must be finite")
            for name, value in self.named()
            if not math.isfinite(value)
        ]
        if problems:
            raise InputError(problems)

    def largest(self) -> tuple[str, float]:
        """The input of largest magnitude, (name, value)."""
        return max(self.named(), key=lambda item: abs(item[1]))


@dataclass(frozen=True)
class ControllerOutputs:
    """What a controller publishes."""

    tau_cmd: NDArray[np.float64]
    error: NDArray[np.float64]
    lyapunov: float
    estimate: NDArray[np.float64]  # (x, y, ψ, u, v, r, b_x, b_y, b_n)

    def finite(self) -> bool:
        """Every output is finite."""
        vectors = (self.tau_cmd, self.error, self.estimate)
        return math.isfinite(self.lyapunov) and all_finite(vectors)


class _HasOptions(Protocol):
    @property
    def options(self) -> ModelOptions: ...


StateT = TypeVar("StateT")
ModelT = TypeVar("ModelT", bound=_HasOptions)
OutputsT = TypeVar("OutputsT", bound=ControllerOutputs)


def _planar(vector: NDArray[np.float64], psi: float) -> NDArray[np.float64]:
    """(x, y) of ``vector`` turned by R(ψ) (:func:`~.kinematics.rotation`), its third
    component kept."""
    x, y = rotation(psi) @ vector[:2]
    return np.array([x, y, float(vector[2])])


def inputs_in_body(options: ModelOptions, inputs: ControllerInputs) -> ControllerInputs:
    """The inputs in the body frame the laws work in, from the frames ``options`` names: an
    earth-frame ``tau_c`` or velocity rotated by R(ψ)ᵀ (the reference velocity by the
    reference heading)."""
    if options.force_frame == BODY and options.velocity_frame == BODY:
        return inputs
    psi = float(inputs.pose_meas[2])
    earth_velocity = options.velocity_frame == EARTH
    return replace(
        inputs,
        tau_c=_planar(inputs.tau_c, -psi) if options.force_frame == EARTH else inputs.tau_c,
        velocity_meas=(
            _planar(inputs.velocity_meas, -psi) if earth_velocity else inputs.velocity_meas
        ),
        reference_velocity=(
            _planar(inputs.reference_velocity, -float(inputs.reference_pose[2]))
            if earth_velocity
            else inputs.reference_velocity
        ),
    )


def command_out(options: ModelOptions, outputs: OutputsT, psi: float) -> OutputsT:
    """``outputs`` with ``tau_cmd`` in the frame ``options`` names (R(ψ)·τ in {I})."""
    if options.force_frame == BODY:
        return outputs
    return replace(outputs, tau_cmd=_planar(outputs.tau_cmd, psi))


Step = Callable[[ModelT, StateT, ControllerInputs, float], tuple[StateT, OutputsT]]


def guarded(step: Step[ModelT, StateT, OutputsT]) -> Step[ModelT, StateT, OutputsT]:
    """A controller step that refuses bad inputs before and after the law, never mid-way.

    Non-finite inputs are refused first; inputs so large that the law overflows (|error| ≳ 1e150
    squared in the Lyapunov function) are refused after it, naming the largest input, instead
    of publishing inf. Either way :class:`InputError` is raised and no state is returned.
    """

    @functools.wraps(step)
    def run(
        model: ModelT, state: StateT, inputs: ControllerInputs, dt: float
    ) -> tuple[StateT, OutputsT]:
        inputs.check()
        options = model.options
        with np.errstate(over="ignore", invalid="ignore"):
            new_state, outputs = step(model, state, inputs_in_body(options, inputs), dt)
            outputs = command_out(options, outputs, float(inputs.pose_meas[2]))
        if not outputs.finite():
            name, value = inputs.largest()
            raise InputError(
                [Problem(name, value, "too large: the control law overflows (outputs not finite)")],
                kind="input out of range",
            )
        return new_state, outputs

    return run


@dataclass(frozen=True)
class Estimator:
    """The state estimate's memory: the observer and the last position fix it fused."""

    observer: ObserverState | None = None
    last_fix: tuple[float, float] | None = None


def estimate(
    model: EstimatedModel, state: Estimator, inputs: ControllerInputs, dt: float
) -> tuple[Estimator, NDArray[np.float64]]:
    """The pose, velocity and bias (9,) the law uses: the observer's, or the measurements
    (zero bias) with ``observer`` off."""
    if not model.options.observer:
        return state, np.concatenate([inputs.pose_meas, inputs.velocity_meas, np.zeros(3)])
    fix = (float(inputs.pose_meas[0]), float(inputs.pose_meas[1]))
    # A repeated position is no new fix: a held GNSS output (dropout) is not fused again.
    new_fix = inputs.gnss_ok and fix != state.last_fix
    if state.observer is None:
        obs = observer_init(model.observer, inputs.pose_meas, inputs.velocity_meas)
    else:
        obs = observer_step(
            model.observer,
            state.observer,
            inputs.pose_meas,
            inputs.velocity_meas,
            inputs.tau_c,
            dt,
            position_valid=new_fix,
        )
    return evolve(state, observer=obs, last_fix=fix), obs.x.copy()


def bias_in_body(options: ModelOptions, est: list[float]) -> list[float] | None:
    """R(ψ)ᵀ(b_x, b_y) and b_n of an estimate (as a list), the load a law cancels when the
    observer and its bias feed-forward are on; None otherwise."""
    if not (options.observer and options.bias_feedforward):
        return None
    c, s = math.cos(est[2]), math.sin(est[2])
    return [c * est[6] + s * est[7], -s * est[6] + c * est[7], est[8]]
